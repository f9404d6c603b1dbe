"""The link fault scenario, run on the control host (`twokpi-hosts exec control -- ...`)
of a realtime graph started by `twokpi-graph --hosts`:

swing_up; hold_up for HOLD s; HOLD_BEFORE s into the hold the link goes down for OUTAGE
wall s and comes back; once the hold has ended, with `recover`: /reset, wait for the
pendulum controller's idle_down, and a new swing_up. Prints one JSON line with what
happened; what the arm did is judged by the test from the control host's bag.

    python linkfault.py RUN_ID HOLD HOLD_BEFORE OUTAGE [recover]
"""

from __future__ import annotations

import functools
import json
import sys
import time

import rclpy
from faultprobe import FaultProbe
from std_srvs.srv import Trigger
from twokpi import testing
from twokpi.nodes.convert import NS, stamp_to_ns
from twokpi.nodes.runner import make_executor
from twokpi.nodes.swing_client import SwingClient
from twokpi_bringup import hosts as netns

#: Wall seconds at the end of the outage in which the probe must hear no new sim time
#: (before them, what was already on its way when the link went down has arrived).
TAIL = 0.2


def main() -> int:
    run_id, hold, before, outage = sys.argv[1], *map(float, sys.argv[2:5])
    recover = sys.argv[5:] == ["recover"]
    hosts = netns.Hosts(run_id)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = make_executor(context)
    probe = FaultProbe(context)
    executor.add_node(probe)

    spin_until = functools.partial(testing.spin_until, executor)

    def swing(maneuver: str, **kw) -> SwingClient:
        client = testing.request_swing(executor, context, maneuver, **kw)
        spin_until(lambda: client.done, 120.0, f"the end of {maneuver}")
        testing.retire(executor, client)
        return client

    def reset() -> Trigger.Response:
        client = probe.triggers["/reset"]
        spin_until(client.service_is_ready, 30.0, "/reset")
        future = client.call_async(Trigger.Request())
        spin_until(future.done, 30.0, "an answer from /reset")
        return future.result()

    out: dict = {}
    try:
        # Judged as it comes: a drive that trips before the scenario (a deadline missed
        # at start-up) refuses this, and the test says so; it is not reset and retried.
        out["swing_up"] = swing("swing_up").summary()
        if not out["swing_up"].get("success"):
            raise AssertionError(f"the swing-up before the outage failed: {out['swing_up']}")
        holding = testing.request_swing(executor, context, "hold_up", hold_time=hold)
        start = stamp_to_ns(holding.response.start_time)
        spin_until(lambda: probe.now_ns >= start + int(before * NS), 60.0, "the hold")
        out["link_down_sim_ns"] = probe.now_ns  # the probe's time: a lower bound
        hosts.set_link(False)
        down = time.monotonic()
        # The outage itself: the link stays unplugged for this long, whatever happens.
        # The probe's time once what was on its way has arrived (it trails the simulator
        # by up to 0.2 s under load), and at the end: equal if nothing crossed meanwhile.
        late = down + max(outage - TAIL, 0.0)
        spin_until(lambda: time.monotonic() >= late, outage + 5.0, "the outage")
        drained = probe.now_ns
        spin_until(lambda: time.monotonic() >= down + outage, outage + 5.0, "the outage")
        out["outage_sim_ns"] = [drained, probe.now_ns]  # as the probe heard them
        hosts.set_link(True)
        out["outage_wall_s"] = time.monotonic() - down
        spin_until(lambda: holding.done, 120.0, "the end of the hold")
        out["hold"] = holding.summary()
        testing.retire(executor, holding)
        out["diagnostic_errors"] = sorted({f"{s.name}: {s.message}" for s in probe.statuses
                                           if s.level == 2})
        if not recover:
            return 0
        released = reset()
        out["reset"] = {"success": released.success, "message": released.message}
        t_reset = probe.now_ns
        spin_until(lambda: probe.mode == "idle_down" and probe.modes[-1][0] > t_reset, 180.0,
                   "idle_down after the reset")
        out["swing_up_after"] = swing("swing_up").summary()
    except (AssertionError, TimeoutError) as err:
        out["error"] = str(err)
    finally:
        print(json.dumps(out), flush=True)
        context.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
