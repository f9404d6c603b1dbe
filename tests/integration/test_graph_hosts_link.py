"""The link between the robot and control hosts unplugged for 0.5 s during a hold.

Lockstep: the simulator waits for the commands that cannot come, and the hold goes on
once the link is back, nothing lost. Real time: the drive's watchdog on the robot host
brakes the arm on its own, and once the link is back and /reset called, a new swing-up
succeeds.

`twokpi-graph --hosts --mode realtime` as a user runs it; the scenario runs on the
control host (tests/support/linkfault.py); the arm is judged from the simulator's ground
truth in the control host's bag (reliable streams: what was sent while the link was down
is delivered once it is back). Relies on the simulated drive's command watchdog (docs/faults.md).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from capabilities import fifo_refused, netns_refused
from splitgraph import SplitGraph
from twokpi.nodes.convert import NS, stamp_to_ns
from twokpi_bringup import hosts as netns

pytestmark = [
    pytest.mark.ros, pytest.mark.slow,
    pytest.mark.skipif(bool(netns_refused()), reason=netns_refused()),
]

HOLD, BEFORE, OUTAGE = 6.0, 1.5, 0.5
#: The arm's limits in the WINDOW after the drive's trip: the brakes close at the trip, so
#: it barely travels (docs/multi-host.md: 0.005 rad), but the pendulum, uncontrolled from
#: the trip, falls and pulls on the braked arm: peak 0.197 rad/s in docs/multi-host.md,
#: 0.438 once with the machine loaded by a second test run, 0.49 in the faults tests'
#: holds. 0.8 rad/s is that and a half; the travel, four times what is measured, is what
#: catches a drive that never braked (the faults issue's 0.25 rad would not).
MAX_SPEED, MAX_TRAVEL, WINDOW_NS = 0.8, 0.02, 4 * NS
N_ARM = 3
LINKFAULT = Path(__file__).parents[1] / "support" / "linkfault.py"


def realtime(test):
    """A realtime test: judged with the chain under SCHED_FIFO, as `--mode realtime` runs
    it where allowed; skipped where FIFO is refused, not run at normal priority, where
    a busy machine makes the drive brake for no fault of the link (docs/faults.md)."""
    return pytest.mark.realtime(pytest.mark.skipif(
        bool(fifo_refused()), reason=f"the realtime graph's chain needs SCHED_FIFO: "
        f"{fifo_refused()}")(test))


def _scenario(tmp, mode: str, *extra: str):
    graph = SplitGraph(tmp / "graph.log", "--mode", mode, "--record", "link",
                       "--bag-dir", str(tmp), "--timeout", "150")
    try:
        graph.wait_for(r"twokpi-graph: ready", 200.0)
        scenario = graph.exec(netns.CONTROL, sys.executable, str(LINKFAULT), graph.run_id,
                              str(HOLD), str(BEFORE), str(OUTAGE), *extra)
        out, _ = scenario.communicate(timeout=900)
    finally:
        code, _ = graph.stop()
    result = json.loads(out.strip().splitlines()[-1])
    print(json.dumps(result, indent=1))
    return result, tmp / "link", code, graph.log


@pytest.fixture(scope="module")
def lockstep(tmp_path_factory):
    return _scenario(tmp_path_factory.mktemp("hosts_link_lockstep"), "lockstep")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return _scenario(tmp_path_factory.mktemp("hosts_link_realtime"), "realtime", "recover")


def test_lockstep_the_simulator_waits_out_the_outage_and_the_hold_goes_on(lockstep):
    result, bag, code, log = lockstep
    assert "error" not in result, (result, log)
    assert result["outage_wall_s"] >= OUTAGE
    # The commands could not cross: the lockstep simulator stood still. The probe, on
    # the control host, heard no new instant in the outage's last linkfault.TAIL
    # seconds (judging its hearing right at the link's fall measured its lag instead:
    # 180 ms once, with one core busy).
    t0, t1 = result["outage_sim_ns"]
    assert t1 == t0
    assert result["hold"]["success"], result["hold"]
    stamps = sorted(stamp_to_ns(m.header.stamp) for m in _read(bag, "/encoders"))
    assert stamps == list(range(0, stamps[-1] + 1, 4_000_000))
    assert _trips(bag) == []  # 0.5 s is well within lockstep_timeout (5 s wall)
    assert code == 0, log


def _read(bag, topic):
    from mcap_ros2.reader import read_ros2_messages

    return [m.ros_msg for m in read_ros2_messages(str(next(bag.glob("*.mcap"))),
                                                  topics=[topic])]


def _trips(bag) -> list[int]:
    """Sim times of every drive trip of the run, from the simulator's own record."""
    return sorted({int(v.get("drive_fault_at_ns") or -1) for v in _statuses(bag, "sim")} - {-1})


def _trip(bag, since_ns: int) -> tuple[int, int]:
    """(the newest command the drive had, the drive's trip) of its first fault from
    `since_ns` on, from the simulator's /diagnostics: the commands that stopped coming
    were sent before the link went down and delivered after it came back, so the
    drive's own record is what says when it last heard its controller."""
    return min((int(v["drive_last_command_ns"]), int(v["drive_fault_at_ns"]))
               for v in _statuses(bag, "sim")
               if int(v.get("drive_fault_at_ns") or -1) >= since_ns)


@realtime
def test_the_scenario_ran_to_its_end(run):
    result, bag, code, log = run
    assert "error" not in result, (result, log)
    assert result["swing_up"]["success"], (result["swing_up"], _trips(bag))
    assert result["outage_wall_s"] >= OUTAGE
    assert code == 0, log


@realtime
def test_the_drive_tripped_once_for_the_outage_and_never_before(run):
    result, bag, _, _ = run
    trips = _trips(bag)
    print(f"drive trips at {trips} ns; link down at {result.get('link_down_sim_ns')} ns")
    # (the probe's link-down time is a lower bound of the true one, which the trip follows)
    assert len(trips) == 1 and trips[0] > result["link_down_sim_ns"], trips


@realtime
def test_with_the_link_down_the_drive_brakes_the_arm_on_its_own(run):
    result, bag, _, _ = run
    held = result["swing_up"].get("success") and "hold" in result
    assert held and not result["hold"].get("refused"), \
        f"the link never went down during a hold: {result}"
    t_fault, _ = _trip(bag, result["link_down_sim_ns"])
    truth = [(stamp_to_ns(m.header.stamp), np.asarray(m.position[:N_ARM]),
              np.abs(np.asarray(m.velocity[:N_ARM])))
             for m in _read(bag, "/ground_truth/joint_states")]
    window = sorted((t, q, v) for t, q, v in truth if t_fault <= t <= t_fault + WINDOW_NS)
    # Every 4 ms sample of the window is there (sent while the link was down, delivered
    # after): the judgement covers the whole of it.
    assert [t for t, _, _ in window] == list(range(window[0][0], t_fault + WINDOW_NS + 1,
                                                   4_000_000))
    q0 = window[0][1]
    speed = np.max([v for _, _, v in window], axis=0)
    travel = np.max([np.abs(q - q0) for _, q, _ in window], axis=0)
    print(f"link down {OUTAGE} s: in the {WINDOW_NS / NS:g} s after the last command, peak "
          f"|q̇| {speed.round(3)} rad/s, travel {travel.round(3)} rad; errors reported: "
          f"{result['diagnostic_errors']}")
    assert speed.max() <= MAX_SPEED
    assert travel.max() <= MAX_TRAVEL


@realtime
def test_the_drive_fault_is_reported_within_50_ms_of_the_last_command(run):
    result, bag, _, _ = run
    last_command, tripped = _trip(bag, result["link_down_sim_ns"])
    print(f"drive fault at {tripped} ns, last command {last_command} ns, link down at "
          f"{result['link_down_sim_ns']} ns or later")
    assert last_command >= result["link_down_sim_ns"] - NS // 2  # not an earlier trip's
    assert 0 < tripped - last_command <= NS // 20


def _statuses(bag, name):
    """The key-values of every /diagnostics status of node `name` in the bag."""
    return [{kv.key: kv.value for kv in s.values} for m in _read(bag, "/diagnostics")
            for s in m.status if s.name == name]


@realtime
def test_after_the_link_is_back_and_reset_a_new_swing_up_succeeds(run):
    result, _, _, _ = run
    assert result["reset"]["success"], result["reset"]
    after = result["swing_up_after"]
    print(f"swing-up after the reset: {after}")
    assert after["success"], after
