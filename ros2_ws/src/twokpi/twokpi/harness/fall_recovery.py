"""A pendulum fallen from upright, damped back to hanging: the swing damper on the pybullet
plant, with no ROS transport (as a respawned pendulum controller meets it).

The arm holds its pose of the hold upright while the pendulum, tilted `tilt` off upright
towards the azimuth `direction`, falls for `fall_time`; then the damper runs as the
pendulum controller's damping mode does (core/damping.SwingDamper: V, then its joint
speeds every 12 ms), the joint controller's loop of recoveries under it (the paper's,
its gains capped at the measured pose) with the hanging rest's torques, each command
applied `command_latency` after its measurement (the graph's sensor-to-torque latency,
longer on a loaded machine).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twokpi.core.damping import SwingDamper
from twokpi.core.derivator import Derivator
from twokpi.core.joint_control import (
    JointVelocityController,
    held_reference_sample,
    hold_setpoint,
    velocity_gains,
)
from twokpi.core.kinematics import cardan_angles, jacobian_s, pendulum_state
from twokpi.core.model import RobotModel, load_robot_model
from twokpi.core.planner.maneuvers import plan
from twokpi.sim.nominal_dynamics import nominal_dynamics, nominal_inertia_diagonal
from twokpi.sim.plant import PybulletPlant

CONTROL_PERIOD = 0.012  # s


@dataclass(frozen=True)
class Recovery:
    """What the damping did, from the plant's true state."""

    peak_speed: np.ndarray  # rad/s, per arm joint, from the damping's start on
    peak_setpoint: np.ndarray  # rad/s, per arm joint
    final_amplitude: float  # rad, the swing left at the end
    smallest_singular_value: float  # m, of ∂S/∂q_arm along the way


def recover_from_fall(direction: float, fall_time: float, *, tilt: float = math.radians(3.0),
                      damping_time: float = 4.0, command_latency: float = 0.008,
                      physics_dt: float = 0.001, model: RobotModel | None = None) -> Recovery:
    """The fall, then `damping_time` s of damping (angles in rad, times in s)."""
    model = model or load_robot_model()
    n = len(model.actuated_names)
    arm0 = np.asarray(plan("hold_up", hold_time=1.0).sample(0.0).q[:n], float)
    hanging = plan("hold_down", hold_time=CONTROL_PERIOD)
    s_home = hanging.sample(0.0).s
    effort = held_reference_sample(hanging, 0.0, CONTROL_PERIOD).effort
    u0 = np.array([math.sin(tilt) * math.cos(direction), math.sin(tilt) * math.sin(direction),
                   math.cos(tilt)])
    plant = PybulletPlant(model, physics_dt, initial_arm=arm0,
                          initial_phi=cardan_angles(model, arm0, u0))
    derivator = Derivator(model.encoder_resolution, tau=0.004, clock=model.transition_clock)
    loop = JointVelocityController(velocity_gains(nominal_inertia_diagonal(model)[:n]),
                                   model.effort_limit, CONTROL_PERIOD, nominal_dynamics(model))
    damper = SwingDamper(model.l_h, model.g, float(min(model.velocity_limit[:n])))
    per_measurement = int(round(model.measurement_period / physics_dt))
    per_control = int(round(CONTROL_PERIOD / model.measurement_period))
    latency = int(round(command_latency / physics_dt))
    pending: list[tuple[int, np.ndarray]] = []  # (physics step to apply at, torques)
    peak, peak_set, smallest = np.zeros(n), np.zeros(n), math.inf
    step = k = 0
    try:
        while plant.time < fall_time + damping_time:
            r = plant.encoders()
            q, qd = derivator.update(plant.time, r.counts, r.last_transition, r.last_direction)
            if k % per_control == 0:
                if plant.time < fall_time:
                    qd_set = hold_setpoint(q[:n], arm0)
                else:
                    s, _, h, _ = pendulum_state(model, q, qd)
                    jacobian = jacobian_s(model, q[:n])
                    qd_set = damper.joint_setpoint(jacobian, damper.setpoint(h, s, s_home))
                    peak_set = np.maximum(peak_set, np.abs(qd_set))
                    smallest = min(smallest, float(np.linalg.svd(jacobian, compute_uv=False)[-1]))
                pending.append((step + latency, loop.torque(qd[:n], qd_set, effort, (q, qd))))
            for _ in range(per_measurement):
                while pending and pending[0][0] <= step:
                    plant.set_torques(pending.pop(0)[1])
                plant.step()
                step += 1
            if plant.time >= fall_time:
                peak = np.maximum(peak, np.abs(plant.true_state()[1][:n]))
            k += 1
        q_t, qd_t = plant.true_state()
    finally:
        plant.close()
    s, _, h, v_h = pendulum_state(model, q_t, qd_t)
    amplitude = damper.amplitude(h, v_h, s, jacobian_s(model, q_t[:n]) @ qd_t[:n])
    return Recovery(peak, peak_set, amplitude, smallest)
