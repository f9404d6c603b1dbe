"""The fail-safe logic without ROS: watchdogs, safe stop, encoder fallback, the
manoeuvre supervisor and the swing damper (core/safety.py, core/damping.py)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from twokpi.core.damping import SwingDamper
from twokpi.core.joint_control import hold_setpoint
from twokpi.core.model import load_robot_model
from twokpi.core.planner.maneuvers import plan
from twokpi.core.safety import (
    ABORTED,
    DAMPING,
    HANDOVER_AMPLITUDE,
    RELAPSE_AMPLITUDE,
    REST_SPEED,
    SETTLE_TIME,
    SETTLED_POSITION,
    SETTLING,
    START_AMPLITUDE,
    CountFallback,
    ManeuverSupervisor,
    SafeStop,
    Watchdog,
    held_arm_torque,
)
from twokpi.harness.reduced_model import run_reduced
from twokpi.sim.nominal_dynamics import nominal_dynamics

MS = 1_000_000


@pytest.fixture(scope="module")
def model():
    return load_robot_model()


def test_watchdog_is_stale_beyond_its_threshold_and_before_any_message():
    dog = Watchdog(50 * MS)
    assert dog.stale(0) and not dog.seen
    dog.feed(100 * MS)
    dog.feed(90 * MS)  # an older stamp does not make the input fresher or staler
    assert dog.seen and not dog.stale(150 * MS) and dog.stale(150 * MS + 1)


def _run_stop(stop: SafeStop, q0, qd0, duration=1.0, dt=0.012):
    """A perfect velocity loop following the stop's set-points: (t, q, q̇) rows."""
    q, qd = np.array(q0, float), np.array(qd0, float)
    stop.engage(0.0, q, qd)
    rows = []
    for k in range(int(duration / dt) + 1):
        qd_set, qdd_set = stop.setpoint(k * dt, q)
        rows.append((k * dt, q.copy(), qd_set, qdd_set))
        q = q + dt * qd_set
    return rows


def test_safe_stop_ramps_each_speed_down_at_the_deceleration_then_holds(model):
    stop = SafeStop(40.0, model.position_lower, model.position_upper)
    rows = _run_stop(stop, model.q_rest, [2.0, -1.2, 0.0])
    t, _, qd_set, qdd_set = rows[1]
    np.testing.assert_allclose(qd_set, [2.0 - 40.0 * t, -1.2 + 40.0 * t, 0.0])
    np.testing.assert_allclose(qdd_set, [-40.0, 40.0, 0.0])
    assert not np.any(np.isnan(stop.q_hold))  # every joint held
    t, q_end, qd_set, qdd_set = rows[-1]
    np.testing.assert_allclose(qd_set, 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd_set, 0.0)
    # each joint is held where its own ramp ended: moved v0²/(2a) at most
    np.testing.assert_allclose(q_end - model.q_rest, [0.05, -0.018, 0.0], atol=0.012 * 2.0)
    pushed = q_end + [0.1, 0.0, 0.0]
    np.testing.assert_allclose(stop.setpoint(2.0, pushed)[0], hold_setpoint(pushed, q_end))


def test_safe_stop_brakes_harder_to_stay_inside_a_position_limit(model):
    stop = SafeStop(40.0, model.position_lower, model.position_upper)
    q0 = model.q_rest.copy()
    q0[2] = model.position_upper[2] - 0.2   # theta3 0.2 rad below its limit at 12 rad/s
    rows = _run_stop(stop, q0, [0.0, 0.0, 12.0], dt=0.001)
    assert stop.rate[2] == pytest.approx(12.0 ** 2 / (2 * 0.2))  # 40 rad/s² would need 1.8 rad
    assert max(q[2] for _, q, _, _ in rows) <= model.position_upper[2] + 0.012
    beyond = q0.copy()
    beyond[0] = model.position_lower[0] - 0.01  # already past it, still moving out: stop now
    stop.engage(0.0, beyond, [-1.0, 0.0, 0.0])
    assert stop.setpoint(0.0, beyond)[0][0] == 0.0


def test_safe_stop_refuses_a_zero_deceleration(model):
    with pytest.raises(ValueError):
        SafeStop(0.0, model.position_lower, model.position_upper)


def test_held_arm_torque_gives_the_arm_its_acceleration_whatever_the_pendulum_does(model):
    dynamics = nominal_dynamics(model)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = np.concatenate([model.q_rest + rng.normal(0, 0.2, 3), rng.uniform(-3, 3, 2)])
        qd = rng.normal(0, 3.0, 5)
        qdd_arm = rng.normal(0, 10.0, 3)
        m, h = dynamics.mass_matrix(q), dynamics.bias_torque(q, qd)
        tau = held_arm_torque(m, h, qdd_arm)
        qdd = np.linalg.solve(m, np.concatenate([tau, [0.0, 0.0]]) - h)
        np.testing.assert_allclose(qdd[:3], qdd_arm, atol=1e-9)
    np.testing.assert_allclose(dynamics.bias_torque(q, np.zeros(5)),
                               dynamics.gravity_torque(q))


def test_count_fallback_measures_angle_and_speed_from_counts_alone(model):
    resolution = model.encoder_resolution
    fallback = CountFallback(resolution, 12 * MS)
    speed = np.array([0.5, -1.0, 2.0, 0.0, 3.0])
    q0 = np.array([0.1, 0.9, -1.9, 0.0, 0.2])
    fallback.update(0, np.floor(q0 / resolution))
    assert np.all(fallback.state()[1] == 0.0)  # one measurement: no speed yet
    for k in range(1, 20):
        t = k * 0.004
        fallback.update(k * 4 * MS, np.floor((q0 + speed * t) / resolution))
    q, qd = fallback.state()
    np.testing.assert_allclose(q, q0 + speed * t, atol=0.5 * resolution.max() + 1e-12)
    np.testing.assert_allclose(qd, speed, atol=resolution.max() / 0.012)
    assert len(fallback.samples) == 4  # the window: 12 ms of measurements


def _step(sup, **kw):
    args = dict(t=0.0, emergency_stop=False, angle_error=0.0, amplitude=0.0,
                position_error=0.0, s_speed=0.0)
    args.update(kw)
    return sup.step(**args)


def test_supervisor_aborts_damps_settles_and_returns_to_normal():
    sup = ManeuverSupervisor(abort_angle=0.35)
    assert not _step(sup, angle_error=0.34, upright=True)
    assert sup.mode == "normal" and sup.following
    assert not _step(sup, angle_error=0.8)  # hanging or swinging: not judged here
    assert _step(sup, angle_error=0.36, upright=True, s_speed=1.0) and sup.mode == ABORTED
    assert "20.6°" in sup.reason and not sup.following
    assert not _step(sup, s_speed=2 * REST_SPEED, amplitude=2.0) and sup.mode == ABORTED
    assert _step(sup, s_speed=0.5 * REST_SPEED, amplitude=2.0) and sup.mode == DAMPING
    assert not _step(sup, amplitude=1.01 * HANDOVER_AMPLITUDE) and sup.mode == DAMPING
    assert _step(sup, amplitude=0.99 * HANDOVER_AMPLITUDE, position_error=0.1)
    assert sup.mode == SETTLING and sup.following
    assert not _step(sup, amplitude=0.99 * RELAPSE_AMPLITUDE) and sup.mode == SETTLING
    assert _step(sup, amplitude=1.01 * RELAPSE_AMPLITUDE) and sup.mode == DAMPING
    _step(sup, amplitude=0.5 * HANDOVER_AMPLITUDE, position_error=0.1)
    assert not _step(sup, t=1.0, amplitude=0.001, position_error=2 * SETTLED_POSITION)
    # at rest from t = 2 s on, but out of it again at 2.5 s: the clock starts again
    for t, p in ((2.0, 0.5), (2.5, 2.0), (2.6, 0.5), (2.6 + 0.99 * SETTLE_TIME, 0.5)):
        assert not _step(sup, t=t, amplitude=0.001, position_error=p * SETTLED_POSITION), t
    assert _step(sup, t=2.6 + SETTLE_TIME, amplitude=0.001,
                 position_error=0.5 * SETTLED_POSITION)
    assert sup.mode == "normal" and sup.reason == ""


def test_a_supervisor_that_starts_on_a_wide_swing_damps_it_first():
    """A controller started again after the pendulum fell must not run the hanging-rest
    law on a swing it cannot recover (it drove the arm to 77 rad/s)."""
    sup = ManeuverSupervisor(abort_angle=0.35)
    assert _step(sup, amplitude=1.01 * START_AMPLITUDE, s_speed=1.0) and sup.mode == ABORTED
    assert "started with the pendulum swinging 58° from hanging" in sup.reason
    assert _step(sup, amplitude=3.0) and sup.mode == DAMPING
    calm = ManeuverSupervisor(abort_angle=0.35)
    assert not _step(calm, amplitude=0.99 * START_AMPLITUDE) and calm.mode == "normal"
    assert not _step(calm, amplitude=3.0) and calm.mode == "normal"  # only the first instant


def test_supervisor_aborts_a_manoeuvre_whose_measurements_were_interrupted():
    sup = ManeuverSupervisor(abort_angle=0.35)
    assert _step(sup, input_lost="no joint states for 3 s") and sup.mode == ABORTED
    assert sup.reason == "no joint states for 3 s"
    sup.mode = DAMPING  # recovering already: nothing to abort
    assert not _step(sup, amplitude=1.0, input_lost="no joint states for 1 s")
    assert sup.mode == DAMPING


def test_supervisor_goes_on_after_an_interruption_while_the_pendulum_hangs_at_rest():
    """Nothing to abort while idle hanging at rest (a gap in a graph's first second); a
    manoeuvre, or a pendulum left swinging, is aborted as before."""
    lost = "no joint states for 0.056 s"
    sup = ManeuverSupervisor(abort_angle=0.35)
    assert not _step(sup, amplitude=0.001, input_lost=lost, hanging_idle=True)
    assert sup.mode == "normal" and sup.following
    assert _step(sup, amplitude=0.001, input_lost=lost)  # a manoeuvre in force
    assert sup.mode == ABORTED
    swinging = ManeuverSupervisor(abort_angle=0.35)
    assert not _step(swinging, amplitude=0.001)
    assert _step(swinging, amplitude=START_AMPLITUDE + 0.1, input_lost=lost, hanging_idle=True)
    assert swinging.mode == ABORTED


def test_supervisor_holds_the_abort_while_the_emergency_stop_is_active():
    sup = ManeuverSupervisor(abort_angle=0.35)
    for mode_before in ("normal", DAMPING, SETTLING):
        sup.mode = mode_before
        assert _step(sup, emergency_stop=True) and sup.mode == ABORTED
        assert sup.reason == "emergency stop"
        assert not _step(sup, emergency_stop=True) and sup.mode == ABORTED
    assert _step(sup) and sup.mode == DAMPING
    with pytest.raises(ValueError):
        ManeuverSupervisor(abort_angle=4.0)


def test_supervisor_aborts_for_good_once_the_pendulum_law_failed():
    sup = ManeuverSupervisor(abort_angle=0.35)
    why = "pendulum law 'mine' raised ZeroDivisionError: float division by zero"
    assert _step(sup, law_fault=why) and sup.mode == ABORTED and sup.reason == why
    for _ in range(3):  # the arm at rest, no swing: still not run again
        assert not _step(sup, law_fault=why) and not sup.following


def test_swing_energy_and_amplitude(model):
    damper = SwingDamper(model.l_h, model.g, min(model.velocity_limit[:3]))
    s, zero = np.zeros(3), np.zeros(3)
    down, up = np.array([0, 0, -model.l_h]), np.array([0, 0, model.l_h])
    assert damper.energy(down, zero, s, zero) == pytest.approx(0.0, abs=1e-12)
    assert damper.energy(up, zero, s, zero) == pytest.approx(2 * model.g * model.l_h)
    assert damper.amplitude(up, zero, s, zero) == pytest.approx(math.pi)
    a = 0.7
    tilted = model.l_h * np.array([math.sin(a), 0.0, -math.cos(a)])
    assert damper.amplitude(tilted, zero, s, zero) == pytest.approx(a)
    v = math.sqrt(2 * model.g * model.l_h * (1 - math.cos(a)))  # through the bottom
    moving_s = np.array([0.3, 0.1, 0.0])  # the same swing seen from a moving S
    assert damper.amplitude(down, np.array([v, 0, 0]) + moving_s, s, moving_s) == \
        pytest.approx(a)


class _DamperAsController:
    """The damper where harness.reduced_model expects a PendulumController."""

    def __init__(self, damper):
        self.damper = damper

    def update(self, dt, h, v_h, s, ref):
        u = (h - s) / np.linalg.norm(h - s)
        return self.damper.setpoint(h, s, ref.s), SimpleNamespace(u=u, xi=1.0, zeta=0.0)


def test_rest_law_loses_a_large_swing_that_the_damper_brings_back_to_rest(model):
    """Reduced model (exact pendulum, 66 ms velocity loop, 12 ms hold): released at rest
    1.5 rad from hanging, the §5.2 law on the hanging rest diverges; the damper, with
    only g and l_H, brings it below 3° of swing within 5 s, S staying near home and its
    set-point within the damper's bound. From 3 rad (fell from upright) too."""
    rest = plan("hold_down", hold_time=5.0, model=model)
    tilted = np.array([math.sin(1.5), 0.0, -math.cos(1.5)])
    lost = run_reduced(rest, initial_u=tilted, t_before=0.0, t_after=0.0)
    assert np.linalg.norm(lost.h[-1] - lost.h_ref[-1]) > 1.0
    damper = SwingDamper(model.l_h, model.g, min(model.velocity_limit[:3]))
    for angle, out_of_plane in ((1.5, 0.0), (3.0, 0.3)):
        u0 = np.array([math.sin(angle), out_of_plane, -math.cos(angle)])
        log = run_reduced(rest, initial_u=u0, t_before=0.0, t_after=0.0,
                          controller=_DamperAsController(damper))
        from_down = np.degrees(np.arccos(np.clip(-log.u[:, 2], -1, 1)))
        assert log.t[-1] == pytest.approx(rest.duration, abs=0.02)
        assert from_down[log.t > 4.0].max() < 3.0, (angle, from_down[log.t > 4.0].max())
        assert np.abs(log.extra["s"]).max() < 0.35
        assert np.linalg.norm(log.v_set, axis=1).max() <= damper.max_speed + 1e-12


def test_damping_set_points_stay_within_the_joints_speed_limits_at_any_pose(model):
    """The damper's joint speeds for its Cartesian set-point at the poses it meets, S
    swept over its reach around home and the pendulum in every direction, and at the
    elbow's stops (stretched: singular, σ_min = 0; folded: σ_min 0.05 to 0.08 m): within
    SPEED_SHARE of each joint's limit, where the manoeuvres' lightly damped inverse asks
    for more; and J J⁺ never turns S against V."""
    from twokpi.core.damping import SPEED_SHARE
    from twokpi.core.kinematics import jacobian_s
    from twokpi.core.velocity_map import joint_velocity_setpoint

    damper = SwingDamper(model.l_h, model.g, min(model.velocity_limit[:3]))
    limit = model.velocity_limit[:3]
    rng = np.random.default_rng(7)
    poses = [rng.uniform(model.position_lower[:3], model.position_upper[:3])
             for _ in range(2000)]
    poses += [np.array([q1, q2, q3]) for q1 in (0.0, 1.0) for q2 in (0.0, 1.2)
              for q3 in (0.0, -2.9)]
    faster = 0
    for q_arm in poses:
        u = rng.normal(size=3)
        s = rng.normal(size=3) * 0.3
        v = damper.setpoint(s + model.l_h * u / np.linalg.norm(u), s, np.zeros(3))
        jacobian = jacobian_s(model, q_arm)
        qd = damper.joint_setpoint(jacobian, v)
        assert (np.abs(qd) <= SPEED_SHARE * limit + 1e-9).all(), (q_arm, qd)
        assert (jacobian @ qd) @ v >= -1e-12
        faster += (np.abs(joint_velocity_setpoint(jacobian, v, np.zeros(3)))
                   > SPEED_SHARE * limit).any()
    assert faster > 0  # some poses do ask for more through the manoeuvres' inverse
