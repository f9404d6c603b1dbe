"""The declared parameters of every node: type, description with units, range, choices.

One table per node, read by `twokpi.nodes.params.declare`, which gives each parameter
an rcl_interfaces ParameterDescriptor (so `ros2 param describe` shows all of this) and
refuses a value outside its range or choices at start-up. Values live in the graph's
parameters YAML (twokpi_bringup/config/twokpi.yaml), not here; the recorder, started
on its own, takes its values from its command line.

Every node reads its parameters once, at start: they are read-only, and a set through
the parameter service (`ros2 param set /sim mass_scale 2.0`) is refused with a reason
instead of being accepted and ignored. A value several nodes read (SHARED) has one
description here and one value in the YAML's `/**` section.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rclpy.parameter import Parameter

DOUBLE = Parameter.Type.DOUBLE
INTEGER = Parameter.Type.INTEGER
BOOL = Parameter.Type.BOOL
STRING = Parameter.Type.STRING
DOUBLE_ARRAY = Parameter.Type.DOUBLE_ARRAY
STRING_ARRAY = Parameter.Type.STRING_ARRAY


@dataclass(frozen=True)
class Spec:
    """One parameter. `bounds` (inclusive) applies to a number or to each array element."""

    name: str
    type: Parameter.Type
    description: str
    bounds: tuple[float, float] | None = None
    choices: tuple[str, ...] = ()
    length: int | None = None  # of an array
    read_only: bool = True


#: Read by several nodes: one value, in the YAML's /** section.
SHARED = {spec.name: spec for spec in (
    Spec("control_period", DOUBLE, "period of the control instants (s); a multiple of the "
         "robot's measurement period (robot.yaml)", (0.001, 1.0)),
)}

SIM = (
    Spec("mode", STRING, "lockstep: physics waits for the command of each control instant; "
         "realtime: physics paced by the wall clock", choices=("lockstep", "realtime")),
    Spec("physics_dt", DOUBLE, "pybullet step (s); divides the measurement period",
         (1e-4, 0.01)),
    SHARED["control_period"],
    Spec("lockstep_timeout", DOUBLE, "wall time to wait for a command before holding the "
         "last one (s)", (0.01, 600.0)),
    Spec("wait_for_controller", BOOL, "physics starts once the control chain is connected"),
    Spec("start_paused", BOOL, "physics starts once /sim/start (std_srvs/Trigger) is called"),
    Spec("tf_period", DOUBLE, "period of the moving links' /tf (s)", (0.001, 10.0)),
    Spec("clock_period", DOUBLE, "period of /clock (s): a multiple of the measurement "
         "period; the nodes act on measurement stamps and judge them against their /clock "
         "with a 20 ms tolerance", (0.001, 0.024)),
    Spec("initial_phi", DOUBLE_ARRAY, "Cardan angles phi1, phi2 of the pendulum at start "
         "(rad)", (-math.pi, math.pi), length=2),
    Spec("mass_scale", DOUBLE, "factor on the manipulator masses, in the simulator only, "
         "for robustness studies (no unit)", (0.1, 10.0)),
    Spec("joint_friction", DOUBLE, "viscous friction on the actuated joints (N·m·s/rad)",
         (0.0, 10.0)),
    Spec("command_timeout", DOUBLE, "sim time after the newest effort command at which the "
         "drive faults: torque off, brakes on (s); more than control_period", (0.002, 10.0)),
    Spec("brake_torque", DOUBLE_ARRAY, "holding brakes' largest torque per arm joint (N·m)",
         (0.1, 1000.0), length=3),
    Spec("brake_stiffness", DOUBLE, "stiffness of the brake pads' grip (N·m/rad)",
         (1.0, 1e6)),
    Spec("brake_damping", DOUBLE, "damping of the brake pads' grip (N·m·s/rad)",
         (0.0, 1e4)),
)

DERIVATOR = (
    Spec("tau", DOUBLE, "derivator time constant (s)", (1e-4, 1.0)),
)

PENDULUM_CONTROLLER = (
    SHARED["control_period"],
    Spec("law", STRING, "pendulum law (§5.2's place): an entry point of "
         "twokpi.pendulum_laws (paper, a user's) or module:Class (docs/extending.md)"),
    *(Spec(f"tau{i}", DOUBLE, f"time constant |sigma{i}|/g of the pendulum loop (s)",
           (1e-3, 10.0)) for i in (1, 2, 3)),
    Spec("stale_after", DOUBLE, "sim time without /joint_states before the input is "
         "stale (s)", (1e-3, 10.0)),
    Spec("abort_angle", DOUBLE, "angle between u and u^r beyond which the manoeuvre is "
         "aborted (rad)", (0.01, 3.1)),
)

JOINT_CONTROLLER = (
    Spec("mode", STRING, "the simulator's timing: realtime answers every control instant "
         "by the next measurement, lockstep waits for its inputs",
         choices=("lockstep", "realtime")),
    SHARED["control_period"],
    Spec("loop_time_constant", DOUBLE, "time constant of the high-gain joint velocity loop "
         "(s)", (1e-3, 10.0)),
    Spec("velocity_loop", STRING, "joint velocity loop: an entry point of "
         "twokpi.velocity_loops (paper, robust, a user's) or module:Class "
         "(docs/extending.md)"),
    Spec("stale_after", DOUBLE, "sim time without a set-point or joint state before the "
         "arm is stopped (s)", (1e-3, 10.0)),
    Spec("answer_timeout", DOUBLE, "lockstep: wall time before a control instant is "
         "answered without its inputs (s)", (1e-3, 600.0)),
    Spec("stop_deceleration", DOUBLE, "deceleration of each joint in a safe stop (rad/s²)",
         (0.1, 1000.0)),
)

PLANNER = (
    Spec("sample_period", DOUBLE, "sampling of the published reference (s)", (1e-4, 0.1)),
    Spec("default_start_delay", DOUBLE, "time from the answer to the start of the manoeuvre "
         "when the request gives none (s)", (0.0, 3600.0)),
    Spec("min_start_delay", DOUBLE, "shortest start delay accepted: time for the reference "
         "to reach the controllers (s)", (0.0, 3600.0)),
    Spec("max_start_delay", DOUBLE, "longest start delay accepted (s)", (0.0, 3600.0)),
    Spec("max_radius", DOUBLE, "largest radius of a requested manoeuvre (m)", (0.01, 10.0)),
    Spec("max_hold_time", DOUBLE, "longest requested hold (s)", (0.0, 3600.0)),
)

RECORDER = (
    Spec("name", STRING, "bag name (empty: twokpi_<date>-<time>)"),
    Spec("output_root", STRING, "folder holding the bags"),
    Spec("topics", STRING_ARRAY, "topics to record (empty: every topic with a publisher)"),
    Spec("exclude", STRING, "when recording everything, skip topics matching this regex"),
    Spec("chunk_size", INTEGER, "uncompressed MCAP chunk size (bytes)", (1024, 2**31 - 1)),
    Spec("queue_depth", INTEGER, "DDS queue depth of each subscription (messages)",
         (1, 100_000)),
    Spec("poll_period", DOUBLE, "period of taking what has arrived (s)", (1e-3, 1.0)),
    Spec("discovery_period", DOUBLE, "period of looking for new topics (s)", (0.01, 60.0)),
    Spec("progress_period", DOUBLE, "period of the progress line (s)", (0.01, 3600.0)),
    Spec("flush_period", DOUBLE, "longest time before written chunks are handed to the OS "
         "(s)", (0.01, 3600.0)),
)

#: The tables by node name.
NODES = {"sim": SIM, "derivator": DERIVATOR, "pendulum_controller": PENDULUM_CONTROLLER,
         "joint_controller": JOINT_CONTROLLER, "planner": PLANNER, "recorder": RECORDER}
