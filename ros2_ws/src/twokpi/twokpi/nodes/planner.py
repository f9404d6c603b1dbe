"""The planner node: the `/plan` service (PlanManeuver) and the `/reference` topic (paper §4).

A request is planned and validated completely before anything is published; a bad
one gets success=false with the reason, and the previous plan stands. The reference
is published transient-local, so a controller that starts (or restarts) late gets it.
"""

from __future__ import annotations

from rclpy.node import Node

from twokpi.core.model import load_robot_model
from twokpi.core.planner.maneuvers import plan
from twokpi.core.planner.validate import PlanError
from twokpi.nodes.convert import NS, ns_to_stamp, reference_to_msg, seconds_to_ns
from twokpi.nodes.health import Health
from twokpi.nodes.params import require
from twokpi.nodes.runner import parse_node_args, spin_node
from twokpi.nodes.qos import LATCHED
from twokpi_interfaces.msg import ReferenceTrajectory
from twokpi_interfaces.srv import PlanManeuver



class PlannerNode(Node):
    def __init__(self, context=None, parameter_overrides=None):
        super().__init__("planner", context=context, parameter_overrides=parameter_overrides)
        self.sample_period = require(self, "sample_period", float, "reference grid (s)")
        self.default_start_delay = require(self, "default_start_delay", float, "s")
        self.model = load_robot_model()
        self.side = -1  # the pendulum hangs when the graph starts
        self.running_until_ns = -1
        self.plans_published = 0
        self.pub = self.create_publisher(ReferenceTrajectory, "/reference", LATCHED)
        self.create_service(PlanManeuver, "/plan", self._on_plan)
        self.health = Health(self, values=lambda: {"plans_published": self.plans_published})

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_plan(self, request: PlanManeuver.Request, response: PlanManeuver.Response):
        response.success = False
        try:
            maneuver = request.maneuver
            self._check_not_running()
            start_delay = request.start_delay or self.default_start_delay
            ref = plan(maneuver, radius=request.radius or None, hold_time=request.hold_time,
                       sample_period=self.sample_period, start_delay=start_delay,
                       model=self.model)
            self._check_start_side(maneuver, side(ref.u[0]))
        except PlanError as err:
            response.message = str(err)
            self.get_logger().warning(f"plan refused: {err}")
            return response
        now_ns = self._now_ns()
        start_ns = now_ns + seconds_to_ns(start_delay)
        self.pub.publish(reference_to_msg(ref, start_ns, now_ns))
        self.plans_published += 1
        self.side = side(ref.u[-1])
        self.running_until_ns = start_ns + seconds_to_ns(ref.duration)
        response.success = True
        response.duration = ref.duration
        response.s_c = ref.s_c
        response.t_c = ref.t_c[0] if ref.t_c else 0.0
        response.start_time = ns_to_stamp(start_ns)
        response.message = (f"{maneuver}: {ref.duration:.3f} s starting at "
                            f"t = {start_ns / NS:.3f} s (sim time)")
        self.get_logger().info(response.message)
        return response

    def _check_not_running(self) -> None:
        now_ns = self._now_ns()
        if now_ns < self.running_until_ns:
            raise PlanError(f"a plan is running until t = {self.running_until_ns / NS:.3f} s "
                            f"(now {now_ns / NS:.3f} s); wait for it to end")

    def _check_start_side(self, maneuver: str, starts: int) -> None:
        if starts != self.side:
            name = {1: "upright", -1: "hanging"}
            raise PlanError(f"{maneuver} starts with the pendulum {name[starts]}, but it is "
                            f"{name[self.side]} at the end of the last plan")


def side(u) -> int:
    """+1 for a pendulum direction pointing up, -1 for one pointing down."""
    return 1 if u[2] > 0.0 else -1


def main(argv=None) -> int:
    _, rclpy_args = parse_node_args(
        "twokpi-planner", "planner",
        "Flatness-based manoeuvre planner (paper §4): serves /plan (PlanManeuver) and "
        "publishes the whole reference on /reference.", argv)
    return spin_node(lambda ctx: PlannerNode(context=ctx), rclpy_args)
