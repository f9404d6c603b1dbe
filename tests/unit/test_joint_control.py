"""The low-level joint velocity loop (paper §5, §6.1: 12 ms, 66 ms time constant)."""

import numpy as np
import pytest
from twokpi.core.derivator import Derivator
from twokpi.core.joint_control import (
    LOOP_TAU,
    MAX_PERIOD_GAIN,
    JointVelocityController,
    capped_gains,
    held_reference_effort,
    hold_setpoint,
    velocity_gains,
)
from twokpi.core.kinematics import jacobian_s
from twokpi.core.model import load_robot_model
from twokpi.core.planner.maneuvers import plan
from twokpi.core.reference import Reference
from twokpi.core.velocity_map import joint_velocity_setpoint
from twokpi.sim.nominal_dynamics import nominal_dynamics, nominal_inertia_diagonal
from twokpi.sim.plant import PybulletPlant


@pytest.fixture(scope="module")
def model():
    return load_robot_model()


@pytest.fixture(scope="module")
def dynamics(model):
    return nominal_dynamics(model)


def test_gains_are_nominal_inertia_over_66_ms(model, dynamics):
    q5 = np.concatenate([model.q_rest, [0.0, 0.0]])
    m = dynamics.mass_matrix(q5)
    np.testing.assert_allclose(m, m.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(m) > 0.0)
    diag = nominal_inertia_diagonal(model)
    assert diag.shape == (5,)
    np.testing.assert_allclose(diag, np.diag(m))
    np.testing.assert_allclose(velocity_gains(diag[:3]) * LOOP_TAU, diag[:3])


def test_gravity_torque_matches_the_planned_rest_torque(model, dynamics):
    # the planner's reference torque at rest is the same inverse dynamics at rest
    q5 = np.concatenate([model.q_rest, [0.0, 0.0]])
    tau = dynamics.gravity_torque(q5)
    assert abs(tau[0]) < 1e-9 and tau[1] > 1.0  # yaw carries no weight; the shoulder does
    np.testing.assert_allclose(tau[3:], 0.0, atol=1e-9)  # hanging: no torque on the Cardan


def test_torque_law_and_clipping():
    ctrl = JointVelocityController([2.0, 3.0, 1.0], [30.0, 40.0, 25.0])
    tau = ctrl.torque([0.0, 1.0, 0.0], [0.5, 0.0, 0.0], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(tau, [2.0, -1.0, 3.0])
    tau = ctrl.torque([0.0, 0.0, 0.0], [100.0, -100.0, 0.0], [0.0, 0.0, 30.0])
    np.testing.assert_allclose(tau, [30.0, -40.0, 25.0])


def test_gains_are_capped_where_a_joint_moves_a_small_inertia(model, dynamics):
    """With the arm straight up (θ2 1.6, θ3 −0.1 rad) the yaw joint moves a fourteenth of
    its inertia at rest: the rest's K would correct 7 times its speed error in a 12 ms
    period (divergent). Capped to MAX_PERIOD_GAIN there (the elbow's too); the shoulder,
    moving the whole arm, keeps its K."""
    gains, period = velocity_gains(nominal_inertia_diagonal(model)[:3]), 0.012
    q = np.array([0.0, 1.6, -0.1, 0.0, 0.0])
    m = dynamics.mass_matrix(q)
    inertia = 1.0 / np.diag(np.linalg.inv(m))[:3]  # every other joint giving way
    assert gains[0] * period / inertia[0] > 5.0
    capped = capped_gains(gains, m, period)
    np.testing.assert_allclose((capped * period / inertia)[[0, 2]], MAX_PERIOD_GAIN)
    assert capped[1] == gains[1]
    # a loop given the model uses them at the measured pose; without the pose, K as given
    ctrl = JointVelocityController(gains, model.effort_limit, period, dynamics)
    e = np.array([0.1, 0.1, 0.1])
    np.testing.assert_allclose(ctrl.torque(np.zeros(3), e, np.zeros(3), (q, np.zeros(5))),
                               capped * e)
    np.testing.assert_allclose(ctrl.torque(np.zeros(3), e, np.zeros(3)), gains * e)


@pytest.mark.parametrize("maneuver", ["swing_up", "hold_up", "swing_down", "hold_down"])
def test_the_gain_cap_leaves_the_planned_manoeuvres_alone(model, dynamics, maneuver):
    """Along the plans K_i T / m_i stays below 0.43: the paper's 66 ms loop is untouched."""
    gains = velocity_gains(nominal_inertia_diagonal(model)[:3])
    ref = plan(maneuver, **({"hold_time": 1.0} if maneuver.startswith("hold") else {}))
    for t in np.linspace(ref.t[0], ref.t[-1], 50):
        m = dynamics.mass_matrix(np.asarray(ref.sample(t).q, float))
        np.testing.assert_array_equal(capped_gains(gains, m, 0.012), gains)


def test_held_reference_torque_is_the_plans_at_mid_period():
    t = np.arange(0.0, 1.0001, 0.002)
    z3, z5 = np.zeros((len(t), 3)), np.zeros((len(t), 5))
    ref = Reference(maneuver="x", sample_period=0.002, radius=0.35, l_h=0.35, g=9.81,
                    t_c=(), s_c=0.0, t=t, h=z3, h_d1=z3, h_d2=z3, h_d3=z3, h_d4=z3,
                    u=np.tile([0.0, 0.0, -1.0], (len(t), 1)),
                    u_d1=z3, s_r_dot=-9.81 + 0 * t, s=z3, v_s=z3, a_s=z3,
                    joint_names=("a",) * 5, q=z5, q_d1=z5, q_d2=z5,
                    effort_joint_names=("a",) * 3, effort=np.column_stack([t, 2 * t, -t]))
    np.testing.assert_allclose(held_reference_effort(ref, 0.5, 0.012), [0.506, 1.012, -0.506])


def test_hold_setpoint_pulls_back_slowly():
    np.testing.assert_allclose(hold_setpoint([1.0, 2.0], [1.0, 2.0]), 0.0)
    v = hold_setpoint([1.01, 2.0], [1.0, 2.0])
    assert v[0] < 0.0 and abs(v[0]) < 0.02


def test_velocity_map_is_exact_where_the_jacobian_is_regular(model):
    j = jacobian_s(model, model.q_rest)
    q_dot_ref = np.array([0.3, -0.2, 0.5])
    v = np.array([0.1, -0.05, 0.2])
    # the damping (0.01 m against σ_min ≈ 0.2 m) costs (d/σ_min)² ≈ 0.3 % of the correction
    correction = np.linalg.norm(v - j @ q_dot_ref)
    np.testing.assert_allclose(j @ joint_velocity_setpoint(j, v, q_dot_ref), v,
                               atol=0.005 * correction)
    # on the plan (V = J q̇^r) the feedforward passes unchanged, whatever the damping
    np.testing.assert_allclose(joint_velocity_setpoint(j, j @ q_dot_ref, q_dot_ref), q_dot_ref)


def test_velocity_map_is_bounded_at_a_singularity():
    # arm stretched: the third direction is lost; the correction along it is damped
    j = np.array([[0.6, 0.3, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.6]])
    q_dot = joint_velocity_setpoint(j, np.array([0.0, 0.1, 0.0]), np.zeros(3))
    assert np.all(np.isfinite(q_dot)) and np.max(np.abs(q_dot)) < 1e-9


def run_joint_loop(model, dynamics, duration, setpoint, initial_phi=(0.0, 0.0),
                   mass_scale=1.0):
    """The joint loop alone on the plant: 4 ms derivator, 12 ms torque, ZOH.

    `setpoint(t, q)` gives (q̇_set, held pose for the gravity torque)."""
    q_hold = model.q_rest
    plant = PybulletPlant(model, initial_arm=q_hold, initial_phi=initial_phi,
                          mass_scale=mass_scale)
    der = Derivator(model.encoder_resolution, clock=model.transition_clock)
    ctrl = JointVelocityController(velocity_gains(nominal_inertia_diagonal(model)[:3]),
                                   model.effort_limit)
    tau_g = dynamics.gravity_torque(np.concatenate([q_hold, initial_phi]))[:3]
    out = []
    try:
        for k in range(int(round(duration / 0.004))):
            r = plant.encoders()
            q, qd = der.update(plant.time, r.counts, r.last_transition, r.last_direction)
            if k % 3 == 0:
                plant.set_torques(ctrl.torque(qd[:3], setpoint(plant.time, q[:3]), tau_g))
            q_t, qd_t = plant.true_state()
            out.append((plant.time, *q_t[:3], *qd_t[:3]))
            plant.advance(4)
    finally:
        plant.close()
    a = np.array(out)
    return a[:, 0], a[:, 1:4], a[:, 4:7]


def test_holds_still_without_a_plan(model, dynamics):
    # velocity set-point 0 + weak position correction, gravity torque at the held pose;
    # the pendulum starts 10° off and swings under the arm
    t, q, qd = run_joint_loop(model, dynamics, 2.0,
                              lambda t, q: hold_setpoint(q, model.q_rest),
                              initial_phi=(np.radians(10.0), 0.0))
    assert np.max(np.abs(q - model.q_rest)) < 0.01
    assert np.max(np.abs(q[-1] - model.q_rest)) < 0.005


def test_velocity_step_has_the_66_ms_time_constant(model, dynamics):
    # a 0.2 rad/s step on the yaw joint: 63 % of it after about one time constant
    step = np.array([0.2, 0.0, 0.0])
    t, q, qd = run_joint_loop(model, dynamics, 0.4, lambda t, q: step if t >= 0.0 else 0 * step)
    reach = t[np.argmax(qd[:, 0] >= 0.632 * step[0])]
    assert 0.045 < reach < 0.095
    assert abs(qd[-1, 0] - step[0]) < 0.02


def test_unknown_velocity_loop_is_refused_with_the_choices():
    from twokpi.core.joint_control import make_velocity_loop

    with pytest.raises(ValueError, match="unknown velocity loop 'pid': choose one of paper, "
                                         "robust"):
        make_velocity_loop("pid", [1.0, 1.0, 1.0], [30.0, 40.0, 25.0], 0.012)


# -- the robust loop: the paper's plus on-line re-estimation of the links' masses ----------

def _robust(model, dynamics, **kw):
    from twokpi.core.joint_control import RobustVelocityController

    return RobustVelocityController(velocity_gains(nominal_inertia_diagonal(model)[:3]),
                                    model.effort_limit, 0.012, dynamics=dynamics, **kw)


def _motion(model, q_d1=(0.0,) * 5, q_d2=(0.0,) * 5, effort=None, upright=False):
    """A plan sample at the rest pose (hanging unless `upright`), with the given motion."""
    from twokpi.core.reference import ReferenceSample

    z3 = np.zeros(3)
    return ReferenceSample(
        t=0.0, h=z3, h_d1=z3, h_d2=z3, u=np.array([0.0, 0.0, 1.0 if upright else -1.0]),
        u_d1=z3, s_r_dot=0.0, s=z3, v_s=z3, a_s=z3,
        q=np.concatenate([model.q_rest, [0.0, 0.0]]), q_d1=np.array(q_d1, float),
        q_d2=np.array(q_d2, float),
        effort=np.zeros(3) if effort is None else np.asarray(effort, float))


def test_robust_loop_adds_the_estimated_mass_torque_of_the_plans_motion(model, dynamics):
    # τ = τ^r + K e + Y(q^r, q̇^r, q̈^r) D_δ(θ̂): a removed or sign-flipped term fails
    ctrl = _robust(model, dynamics)
    motion = _motion(model, q_d1=[0.5, -1.0, 2.0, 0.3, 0.1], q_d2=[3.0, -2.0, 1.0, 5.0, -4.0],
                     upright=True, effort=[0.5, 3.0, 1.0])
    ctrl.theta = np.array([0.0, 0.25, -0.1])
    e = np.array([0.01, -0.02, 0.03])
    y = dynamics.mass_regressor(motion.q, motion.q_d1, motion.q_d2)[:3]
    used = np.array([0.0, 0.25, -0.1])  # beyond δ = 0.02: used whole
    assert np.linalg.norm(y @ used) > 0.1  # the term is not negligible
    tau = ctrl.torque(np.zeros(3), e, motion.effort, (motion.q, motion.q_d1), motion)
    np.testing.assert_allclose(tau, motion.effort + ctrl.gains * e + y @ used, atol=1e-12)


def test_robust_loop_leaves_a_small_mass_error_to_the_proportional_loop(model, dynamics):
    # |θ̂| ≤ δ: exactly the paper's torque (nominal tracking unchanged by estimate noise)
    paper = JointVelocityController(velocity_gains(nominal_inertia_diagonal(model)[:3]),
                                    model.effort_limit)
    ctrl = _robust(model, dynamics)
    ctrl.theta = np.array([0.0, 0.019, -0.019])
    motion = _motion(model, q_d1=[0.5, -1.0, 2.0, 0.3, 0.1], upright=True, effort=[0.5, 3, 1])
    args = (np.zeros(3), np.array([0.01, -0.02, 0.03]), motion.effort)
    np.testing.assert_array_equal(ctrl.torque(*args, (motion.q, motion.q_d1), motion),
                                  paper.torque(*args))


def _hold(ctrl, dynamics, q, truth, steps, motion):
    """Command, at every instant, exactly the torque that holds still a robot whose links
    weigh (1 + truth) times the nominal."""
    y_g = dynamics.mass_regressor(q, np.zeros(5), np.zeros(5))[:3]
    holding = dynamics.gravity_torque(q)[:3] + y_g @ truth
    qd = np.zeros(5)
    for _ in range(steps):
        used = np.where(np.abs(ctrl.theta) > ctrl.deadband, ctrl.theta, 0.0)
        y = dynamics.mass_regressor(motion.q, motion.q_d1, motion.q_d2)[:3]
        # e = 0: only the identification acts, and the command is the holding torque
        ctrl.torque(qd[:3], qd[:3], holding - y @ used, (q, qd), motion)


def test_robust_loop_identifies_the_masses_from_the_holding_torque(model, dynamics):
    # arm held still, hanging, by the torque a robot with other link masses needs:
    # θ̂ → the true relative errors within 0.5 s (the yaw link acts on no joint: 0)
    ctrl = _robust(model, dynamics)
    truth = np.array([0.0, 0.3, -0.2])
    motion = _motion(model)
    _hold(ctrl, dynamics, motion.q, truth, 9, motion)  # the first 0.1 s: settling
    np.testing.assert_allclose(ctrl.theta, 0.0)
    _hold(ctrl, dynamics, motion.q, truth, 31, motion)
    np.testing.assert_allclose(ctrl.theta, truth, atol=0.01)  # λ shrinks it by ~3 %
    # from there the torque has the heavier links' gravity: Y_g D_δ(θ̂)
    tau = ctrl.torque(np.zeros(3), np.zeros(3), np.zeros(3), (motion.q, np.zeros(5)), motion)
    y = dynamics.mass_regressor(motion.q, np.zeros(5), np.zeros(5))[:3]
    np.testing.assert_allclose(tau, y @ truth, atol=0.02)


def test_robust_loop_reports_its_estimate_and_the_weight_of_its_data(model, dynamics):
    # what the joint controller's /diagnostics shows (mass_estimate and the weight and
    # largest residuals of its data)
    ctrl = _robust(model, dynamics)
    assert ctrl.diagnostics() == {"mass_estimate": [0.0, 0.0, 0.0], "mass_estimate_weight": 0.0,
                                  "mass_estimate_residual_max": [0.0, 0.0, 0.0],
                                  "mass_estimate_inertial_max": [0.0, 0.0, 0.0],
                                  "mass_estimate_outliers": 0}
    motion, truth = _motion(model), np.array([0.0, 0.3, -0.2])
    _hold(ctrl, dynamics, motion.q, truth, 40, motion)
    shown = ctrl.diagnostics()
    np.testing.assert_allclose(shown["mass_estimate"], ctrl.theta, atol=1e-4)
    # 31 periods used (the first 0.1 s not): w = 1 − (1 − 0.012/3)^31
    assert shown["mass_estimate_weight"] == round(1 - (1 - 0.004) ** 31, 4)
    # Held still by the heavier robot's torque (θ̂ kept out of the command by a deadband
    # it never leaves): every residual is the heavier links' gravity, nothing inertial.
    ctrl = _robust(model, dynamics, deadband=10.0)
    _hold(ctrl, dynamics, motion.q, truth, 40, motion)
    shown = ctrl.diagnostics()
    y_g = dynamics.mass_regressor(motion.q, np.zeros(5), np.zeros(5))[:3]
    np.testing.assert_allclose(shown["mass_estimate_residual_max"], np.abs(y_g @ truth),
                               atol=1e-3)
    assert shown["mass_estimate_inertial_max"] == [0.0, 0.0, 0.0]
    ctrl.reset()  # the figures are those of θ̂'s data: forgotten with it
    assert ctrl.diagnostics()["mass_estimate_residual_max"] == [0.0, 0.0, 0.0]


def test_robust_loop_learns_only_under_a_hanging_rest(model, dynamics):
    ctrl = _robust(model, dynamics)
    truth = np.array([0.0, 0.3, -0.2])
    q = _motion(model).q
    for motion in (_motion(model, upright=True),  # holding the pendulum up
                   _motion(model, q_d1=[0.0, 0.1, 0, 0, 0])):  # a swing
        ctrl.reset()
        _hold(ctrl, dynamics, q, truth, 60, motion)
        np.testing.assert_allclose(ctrl.theta, 0.0)


def test_robust_loop_identification_accounts_for_the_arms_acceleration(model, dynamics):
    # d = τ − h_nom(q, q̇) − M q̈: a nominal arm accelerated by exactly its nominal
    # torques is not taken for a wrong weight
    ctrl = _robust(model, dynamics)
    motion = _motion(model)
    q = motion.q
    qdd = np.array([0.5, -1.0, 2.0, 0.0, 0.0])
    for k in range(60):
        qd, qd_next = qdd * k * 0.012, qdd * (k + 1) * 0.012
        # the torque over [k, k+1) that gives q̈ at the mid-period state
        mid = 0.5 * (qd + qd_next)
        tau = (dynamics.bias_torque(q, mid) + dynamics.mass_matrix(q) @ qdd)[:3]
        ctrl.torque(qd[:3], qd[:3], tau, (q, qd), motion)
    np.testing.assert_allclose(ctrl.theta, 0.0, atol=1e-3)


def test_robust_loop_leaves_out_a_period_no_weight_explains(model, dynamics):
    """One rest period with a 26 N·m inertial term on θ2 (a joint-state pair 1.6 rad/s
    apart; once in a graph's first second: θ̂ ran to its bounds) is left out, counted;
    the estimate and its figures stay those of the rest."""
    motion, truth = _motion(model), np.array([0.0, 0.3, -0.2])
    clean, spiked = _robust(model, dynamics), _robust(model, dynamics)
    _hold(clean, dynamics, motion.q, truth, 40, motion)
    _hold(spiked, dynamics, motion.q, truth, 20, motion)
    held = spiked.torque(np.zeros(3), np.zeros(3), np.zeros(3), (motion.q, np.zeros(5)),
                         motion)
    glitch = np.array([0.0, 1.6, 0.0, 0.0, 0.0])  # one sample's speed on θ2
    spiked.torque(glitch[:3], np.zeros(3), held, (motion.q, glitch), motion)
    _hold(spiked, dynamics, motion.q, truth, 18, motion)
    shown = spiked.diagnostics()
    assert shown["mass_estimate_outliers"] == 2  # the pair into the glitch, and out of it
    np.testing.assert_allclose(spiked.theta, clean.theta, atol=0.01)
    assert max(shown["mass_estimate_inertial_max"]) < 1.0
    assert clean.diagnostics()["mass_estimate_outliers"] == 0


def test_robust_loop_anti_windup_under_saturation(model, dynamics):
    # a period whose command was clipped at a limit is not learned from; the torque
    # stays within the limits and the estimate within ±theta_max
    ctrl = _robust(model, dynamics)
    motion = _motion(model)
    q = motion.q
    limit = model.effort_limit
    beyond = dynamics.gravity_torque(q)[:3] + [0.0, limit[1], 0.0]  # shoulder saturated
    for _ in range(60):
        tau = ctrl.torque(np.zeros(3), np.zeros(3), beyond, (q, np.zeros(5)), motion)
        assert np.all(np.abs(tau) <= limit) and tau[1] == limit[1]
    np.testing.assert_allclose(ctrl.theta, 0.0)
    # a (wrong) torque beyond the bounds' weights, unclipped, not yet an outlier (within
    # RESIDUAL_NOISE of the heaviest arm's 3.9 N·m): the estimate stops at its bound
    far = dynamics.gravity_torque(q)[:3] + [0.0, 4.5, 0.0]
    for _ in range(60):
        ctrl.torque(np.zeros(3), np.zeros(3), far, (q, np.zeros(5)), motion)
    assert np.max(np.abs(ctrl.theta)) == pytest.approx(ctrl.theta_max)


def test_robust_loop_without_a_plan_or_after_reset_is_the_papers(model, dynamics):
    paper = JointVelocityController(velocity_gains(nominal_inertia_diagonal(model)[:3]),
                                    model.effort_limit)
    ctrl = _robust(model, dynamics)
    ctrl.theta = np.array([0.0, 0.3, 0.3])
    args = (np.array([0.1, 0.0, -0.2]), np.array([0.0, 0.3, 0.0]), np.array([0.5, 2.0, 1.0]))
    np.testing.assert_allclose(ctrl.torque(*args), paper.torque(*args))  # no plan: stopping
    motion = _motion(model)
    ctrl.reset()
    np.testing.assert_allclose(ctrl.torque(*args, (motion.q, motion.q_d1), motion),
                               paper.torque(*args))


def test_mass_regressor_is_the_torque_of_heavier_links(model, dynamics):
    # τ(s) = τ(1) + Y (s − 1), against pybullet's own dynamics with scaled link masses
    q = np.concatenate([model.q_rest + [0.2, -0.3, 0.4], [0.1, -0.2]])
    qd, qdd = np.array([0.5, -1.0, 2.0, 0.3, 0.1]), np.array([3.0, -2.0, 1.0, 5.0, -4.0])
    scale = np.array([1.0, 1.3, 0.7])
    plant = PybulletPlant(model, mass_scale=scale)
    try:
        import pybullet

        lists = dynamics._lists(q, qd, qdd)
        tau_scaled = np.empty(5)
        tau_scaled[dynamics._order] = pybullet.calculateInverseDynamics(
            plant._body, *lists, physicsClientId=plant._client)
    finally:
        plant.close()
    tau_nominal = dynamics.bias_torque(q, qd) + dynamics.mass_matrix(q) @ qdd
    y = dynamics.mass_regressor(q, qd, qdd)
    assert y.shape == (5, 3)
    np.testing.assert_allclose(tau_nominal + y @ (scale - 1.0), tau_scaled, atol=0.01)
    assert np.linalg.norm(tau_scaled - tau_nominal) > 0.2  # the masses matter here


def test_robust_velocity_loop_needs_the_nominal_model(model):
    from twokpi.core.joint_control import make_velocity_loop

    with pytest.raises(ValueError, match="nominal model"):
        make_velocity_loop("robust", [1.0, 1.0, 1.0], model.effort_limit, 0.012)
