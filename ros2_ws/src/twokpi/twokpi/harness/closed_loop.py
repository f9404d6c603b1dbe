"""The pure control modules against the pybullet plant, with no ROS transport.

The order of the real graph (docs/design.md, "Timing"; paper §6.1), on sim time:
- physics every 1 ms; encoders read every 4 ms → derivator → joint angles and speeds;
- at every measurement the pendulum controller integrates ξ, ζ from H, V_H, S (through
  the kinematics and l_H) and gives the Cartesian set-point V;
- every 12 ms the joint velocity set-points (J⁺ with the reference joint speeds as
  feedforward) and the torques τ^r + K(q̇_set − q̇) (plus the robust loop's terms) are
  computed from that instant's measurement and applied at once, held until the next
  control instant, with τ^r taken at the middle of that period
  (core/joint_control.held_reference_sample).
The controllers keep the nominal model whatever the plant's mass_scale.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from twokpi.core.derivator import Derivator
from twokpi.core.high_level_loop import PendulumLoop
from twokpi.core.joint_control import held_reference_sample, make_velocity_loop, velocity_gains
from twokpi.core.kinematics import cardan_angles, forward_s, inverse_s, pendulum_direction
from twokpi.core.model import RobotModel, load_robot_model
from twokpi.core.pendulum_control import PAPER_TAU
from twokpi.core.reference import Reference
from twokpi.sim.nominal_dynamics import nominal_dynamics, nominal_inertia_diagonal
from twokpi.sim.plant import PybulletPlant

from .log import ManeuverLog
from .reduced_model import tilted_down


def run_maneuver(reference: Reference, *, model: RobotModel | None = None,
                 initial_tilt=(0.0, 0.0), initial_phi=None,
                 initial_arm_offset=(0.0, 0.0, 0.0),
                 plant_kwargs: dict | None = None, t_before: float = 0.5,
                 t_after: float = 1.0, tau=PAPER_TAU, derivator_tau: float = 0.004,
                 control_period: float = 0.012, physics_dt: float = 0.001,
                 loop_tau: float = 0.066, command_latency: float = 0.0,
                 velocity_loop: str = "robust", pendulum_law: str = "paper") -> ManeuverLog:
    """Rest for t_before, the manoeuvre, rest for t_after; one log row per control instant.

    The arm starts with S displaced by `initial_arm_offset` (m) from the reference's
    rest position, the pendulum hanging tilted by `initial_tilt` = (towards +x, in the
    plane of the swing; towards +y, out of it) in rad, or at the Cardan angles
    `initial_phi` if given; all at rest. In the log, H and u are the plant's true
    state (ground truth) and extra["h_measured"] what the controller saw; V_H is the
    measured one.

    `command_latency` (s, rounded to whole physics steps) delays each torque command
    from its measurement instant to its application, as the sensor-to-torque latency
    of the real graph does; 0 applies it at once (the lockstep graph). extra["torque"]
    is the command in force at each control instant, extra["torque_command"] the one
    computed there. `velocity_loop` names the joint velocity loop ("robust" like the
    graph's YAML, "paper" for the paper's proportional loop) and `pendulum_law` the
    pendulum law (the nodes' `velocity_loop` and `law`: an entry point of
    core.plugins.VELOCITY_LOOPS / PENDULUM_LAWS or module:Class, docs/extending.md).
    """
    model = model or load_robot_model()
    n_act = len(model.actuated_names)
    ref0 = reference.sample(-t_before)
    arm0 = inverse_s(model, ref0.s + np.asarray(initial_arm_offset, float), ref0.q[:n_act])
    if initial_phi is None:
        initial_phi = cardan_angles(model, arm0, tilted_down(*initial_tilt))
    gains = velocity_gains(nominal_inertia_diagonal(model)[:n_act], loop_tau)
    joints = make_velocity_loop(velocity_loop, gains, model.effort_limit, control_period,
                                nominal_dynamics(model))
    plant = PybulletPlant(model, physics_dt, initial_arm=arm0, initial_phi=initial_phi,
                          **(plant_kwargs or {}))
    derivator = Derivator(model.encoder_resolution, tau=derivator_tau,
                          clock=model.transition_clock)
    loop = PendulumLoop(model, tau, model.measurement_period, law=pendulum_law)
    n_meas = int(round(model.measurement_period / physics_dt))
    n_ctrl = int(round(control_period / model.measurement_period))
    n_total = int(np.ceil((t_before + reference.duration + t_after) / model.measurement_period))
    n_latency = int(round(command_latency / physics_dt))
    if n_latency < 0:
        raise ValueError("command_latency must be >= 0")
    pending: deque = deque()  # (physics step at which to apply, torques)
    step = 0
    keys = ("t", "h", "h_ref", "v_h", "v_h_ref", "u", "xi", "zeta", "v_set", "h_measured",
            "torque", "torque_command", "q_dot", "q_dot_set", "q_dot_true", "q_true")
    rows = {k: [] for k in keys}
    try:
        for k in range(n_total + 1):
            t_rel = plant.time - t_before
            r = plant.encoders()
            q, qd = derivator.update(plant.time, r.counts, r.last_transition, r.last_direction)
            ref = reference.sample(t_rel)
            v_set, diag = loop.update(q, qd, ref)
            if k % n_ctrl == 0:
                qd_set = loop.joint_setpoint(q, v_set, ref)
                motion = held_reference_sample(reference, t_rel, control_period)
                tau_cmd = joints.torque(qd[:n_act], qd_set, motion.effort, (q, qd), motion)
                if n_latency:
                    pending.append((step + n_latency, tau_cmd))
                else:
                    plant.set_torques(tau_cmd)
                q_t, qd_t = plant.true_state()
                u_t = pendulum_direction(model, q_t[:n_act], q_t[n_act:])
                h_t = forward_s(model, q_t[:n_act]) + model.l_h * u_t
                for key, val in (("t", t_rel), ("h", h_t), ("h_ref", ref.h), ("v_h", diag.v_h),
                                 ("v_h_ref", ref.h_d1), ("u", u_t), ("xi", diag.xi),
                                 ("zeta", diag.zeta), ("v_set", v_set), ("h_measured", diag.h),
                                 ("torque", plant.applied_torques),
                                 ("torque_command", tau_cmd), ("q_dot", qd),
                                 ("q_dot_set", qd_set), ("q_dot_true", qd_t), ("q_true", q_t)):
                    rows[key].append(val)
                if not np.all(np.isfinite(h_t)) or np.linalg.norm(h_t - ref.h) > 1.0:
                    break  # lost: the log ends here and says so
            if n_latency:
                for _ in range(n_meas):
                    while pending and pending[0][0] <= step:
                        plant.set_torques(pending.popleft()[1])
                    plant.step()
                    step += 1
            else:
                plant.advance(n_meas)
                step += n_meas
    finally:
        plant.close()
    arr = {k: np.array(v) for k, v in rows.items()}
    return ManeuverLog(reference=reference, t=arr.pop("t"), h=arr.pop("h"),
                       h_ref=arr.pop("h_ref"), v_h=arr.pop("v_h"), v_h_ref=arr.pop("v_h_ref"),
                       u=arr.pop("u"), xi=arr.pop("xi"), zeta=arr.pop("zeta"),
                       v_set=arr.pop("v_set"), extra=arr)
