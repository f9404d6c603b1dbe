"""Speed of the simulator node in lockstep, beside raw pybullet on the same model.

The node runs in one process with a minimal controller that answers every control
instant at once with the rest gravity torque, over real DDS: what is measured is the
node's own cost (physics, encoders, /clock, /encoders, ground truth, /tf, lockstep
handshake), not the controllers'. Prints simulated seconds per wall second of both.

    .venv/bin/python bench/bench_sim_node.py [--sim-seconds 10] [--smoke]
"""

from __future__ import annotations

import time

import benchlib

benchlib.ros_environment()  # loopback discovery, a ROS_DOMAIN_ID of our own

import rclpy  # noqa: E402
from bench_plant import raw_steps_per_second  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from twokpi.core.model import load_robot_model  # noqa: E402
from twokpi.core.planner.maneuvers import plan  # noqa: E402
from twokpi.nodes.convert import stamp_to_ns  # noqa: E402
from twokpi.nodes.params import overrides_from_yaml  # noqa: E402
from twokpi.nodes.qos import STREAM  # noqa: E402
from twokpi.nodes.sim import SimNode  # noqa: E402
from twokpi_bringup import params_file  # noqa: E402
from twokpi_interfaces.msg import EncoderState  # noqa: E402


class RestController(Node):
    """Answers each control-instant measurement with the hanging rest torque, as the
    joint controller (the name the simulator takes efforts from)."""

    def __init__(self, context, control_ns: int, effort):
        super().__init__("joint_controller", context=context)
        self.control_ns, self.effort = control_ns, list(map(float, effort))
        self.names = list(load_robot_model().actuated_names)
        self.pub = self.create_publisher(JointState, "/joint_efforts", STREAM)
        self.create_publisher(JointState, "/joint_velocity_setpoint", STREAM)
        self.create_subscription(EncoderState, "/encoders", self._on, STREAM)

    def _on(self, msg: EncoderState) -> None:
        if stamp_to_ns(msg.header.stamp) % self.control_ns == 0:
            out = JointState(name=self.names, effort=self.effort)
            out.header.stamp = msg.header.stamp
            self.pub.publish(out)


def sim_node_factor(sim_seconds: float) -> float:
    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    sim = SimNode(context=context, parameter_overrides=overrides_from_yaml(params_file(), "sim"))
    rest = plan("hold_down", hold_time=0.004).effort[0]
    ctrl = RestController(context, sim.measurement_ns * sim.measurements_per_control, rest)
    for node in (sim, ctrl):
        executor.add_node(node)
    try:
        while not sim.started:
            executor.spin_once(timeout_sec=0.1)
        t0_wall, t0_sim = time.perf_counter(), sim.t_ns
        while sim.t_ns - t0_sim < sim_seconds * 1e9:
            executor.spin_once(timeout_sec=1.0)
        return (sim.t_ns - t0_sim) / 1e9 / (time.perf_counter() - t0_wall)
    finally:
        for node in (sim, ctrl):
            executor.remove_node(node)
        sim.close()
        context.try_shutdown()


NAME = "sim_node"


def main(argv=None) -> int:
    parser = benchlib.parser(NAME, __doc__.split("\n\n")[0])
    parser.add_argument("--sim-seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    sim_seconds = 1.0 if args.smoke else args.sim_seconds
    steps = 2000 if args.smoke else 20000
    model = load_robot_model()
    raw = raw_steps_per_second(model, steps)
    node = sim_node_factor(sim_seconds)
    result = {"raw_pybullet_steps_per_s": raw, "raw_pybullet_real_time_factor": raw / 1000.0,
              "sim_node_lockstep_real_time_factor": node, "raw_steps": steps,
              "sim_seconds": sim_seconds}
    path = benchlib.write_results(NAME, args, result)
    print(f"raw pybullet, 1 ms steps:          {raw / 1000.0:7.1f} simulated s per wall s")
    print(f"sim node, lockstep, real DDS:      {node:7.1f} simulated s per wall s")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
