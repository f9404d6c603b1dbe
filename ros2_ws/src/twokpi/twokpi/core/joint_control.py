"""The low-level joint velocity loop (paper §5: "for each actuated axis, the correction
from the reference torque ... is computed via a simple high-gain and proportional
angular velocity-loop").

Every control period (12 ms, §6.1): torque = τ^r + K (q̇_set − q̇), clipped to the
effort limits and held until the next period. K_i = M_ii/τ_loop with M_ii the nominal
inertia seen by joint i, so that each joint alone follows its set-point with the time
constant τ_loop = 66 ms (§6.1, "manipulator angular speed control time constant").

The reference torque held over [t, t + period) is the plan's at t + period/2, its mean
over the period to second order (the plan is known ahead): sampled at t, the held
torque lags the plan by half a period, which doubles the tracking errors against the
pybullet plant (harness/closed_loop.py: 21 → 12 mm in the swing-up, 14 → 5.5 mm in
the swing-down).

Without a plan the arm holds a pose: set-point (q_hold − q)/τ_hold (a weak position
correction, so that it does not drift; zero at the pose) and the nominal gravity torque
at the held pose as the reference torque.

The loop is chosen by name (the joint controller's `velocity_loop`), through the
entry-point group core/plugins.VELOCITY_LOOPS, where a user's loop is found too
(docs/extending.md): "paper", the paper's proportional loop, and "robust", the same
loop with on-line re-estimation of the links' masses (RobustVelocityController; why
this one: docs/robustness.md).
"""

from __future__ import annotations

import numpy as np

from . import plugins
from .reference import Reference, ReferenceSample

#: Time constant of the velocity loop (s), paper §6.1.
LOOP_TAU = 0.066
#: Time constant of the position correction while holding without a plan (s): an
#: order of magnitude slower than the velocity loop, so the two do not interact.
HOLD_TAU = 1.0
#: The largest share of a joint's speed error a loop may correct in one control period,
#: K_i T / m_i (capped_gains). The loop samples and commands every T (12 ms), so a gain
#: of 1 or more overshoots every period and diverges with the command's latency.
MAX_PERIOD_GAIN = 0.5


def capped_gains(gains, mass_matrix, control_period: float) -> np.ndarray:
    """The gains K, each capped so that K_i T / m_i ≤ MAX_PERIOD_GAIN at this pose.

    K_i = M_ii/τ_loop is computed once, at the hanging rest pose (velocity_gains), where
    it gives the paper's 66 ms; but the inertia a joint moves varies with the pose,
    the yaw joint's 70-fold over the workspace (0.005 to 0.36 kg·m²), so at a folded
    pose the same K corrects 3 times the error in a period: the loop rings and runs
    away (a fallen pendulum's damping drove θ1 to 21 to 39 rad/s in
    harness/fall_recovery: docs/faults.md). m_i = 1/(M⁻¹)_ii is the inertia joint i
    moves when every other joint, the pendulum's included, gives way: the smallest it
    can meet. On the planned manoeuvres K_i T / m_i stays within 0.43, so the cap
    leaves them alone.
    """
    gains = np.asarray(gains, float)
    inertia = 1.0 / np.diag(np.linalg.inv(np.asarray(mass_matrix, float)))[: len(gains)]
    return np.minimum(gains, MAX_PERIOD_GAIN * inertia / control_period)


def velocity_gains(inertia_diagonal, loop_tau: float = LOOP_TAU) -> np.ndarray:
    """K_i = M_ii/τ_loop (N·m·s/rad) for the joints of `inertia_diagonal`."""
    return np.asarray(inertia_diagonal, float) / loop_tau


class JointVelocityController:
    """τ = τ^r + K (q̇_set − q̇), clipped to ±effort_limit (actuated joints only).

    The paper's loop ("paper" in plugins.VELOCITY_LOOPS): proportional, stateless. Given
    the nominal model (`dynamics`) and the measured `joints`, K is capped at their pose
    (capped_gains), as the joint controller's own loop of stops and recoveries is. Every
    loop takes the same inputs at a control instant: the arm's measured speeds q̇, their
    set-points, τ^r, and optionally `joints` = (q, q̇) of all joints as measured and
    `motion`, the plan's sample τ^r was taken from (held_reference_sample); without
    `motion` (the arm held without a plan) every loop is this one. While the arm is
    stopped or the pendulum recovers, the joint controller runs this loop itself,
    whichever is chosen.
    """

    #: whether the loop needs the nominal model (make_velocity_loop's `dynamics`)
    needs_dynamics = False

    def __init__(self, gains, effort_limit, control_period: float = 0.012, dynamics=None):
        self.gains = np.asarray(gains, float)
        self.effort_limit = np.asarray(effort_limit, float)
        self.control_period = control_period
        self.dynamics = dynamics

    def reset(self) -> None:
        """Forget any internal state (a new manoeuvre, or after a stop); none here."""

    def gains_at(self, joints) -> np.ndarray:
        """K at the measured `joints` = (q, q̇): capped there if the loop has the model."""
        if self.dynamics is None or joints is None:
            return self.gains
        return capped_gains(self.gains, self.dynamics.mass_matrix(joints[0]),
                            self.control_period)

    def torque(self, q_dot, q_dot_set, effort_ref, joints=None,
               motion: ReferenceSample | None = None) -> np.ndarray:
        tau = (np.asarray(effort_ref, float) + self.gains_at(joints)
               * (np.asarray(q_dot_set, float) - np.asarray(q_dot, float)))
        return np.clip(tau, -self.effort_limit, self.effort_limit)


def hanging_rest(motion: ReferenceSample) -> bool:
    """The plan holds the arm still with the pendulum hanging (nothing but gravity)."""
    return bool(motion.u[2] < 0.0 and np.max(np.abs(motion.q_d1)) < REST_SPEED
                and np.max(np.abs(motion.q_d2)) < REST_SPEED)


#: |q̇^r|, |q̈^r| (rad/s, rad/s²) under which the plan counts as at rest.
REST_SPEED = 1e-6
#: Holding-torque residual (N·m) that noise alone may add to a weight's: twice the
#: largest a rest of the nominal robot gave (0.49 N·m on θ2, realtime graph).
RESIDUAL_NOISE = 1.0


class RobustVelocityController(JointVelocityController):
    """The paper's loop plus on-line re-estimation of the manipulator links' masses.

        τ_k = clip(τ^r_k + K e_k + Y_k D_δ(θ̂)),   e_k = q̇_set − q̇,
        D_δ(θ) = θ where |θ| > δ, else 0

    Y_k (arm joints × links, core/nominal_dynamics.mass_regressor at the plan's motion of
    the period, the one τ^r is taken from) gives the torque per unit of relative mass
    error of each link; θ̂ is the estimated relative error, so the correction follows
    the plan: the gravity of a heavier arm at every pose, and its inertial forces
    during the swing, where the proportional loop only reacts once a velocity error has
    built up (e = Δτ/K, S lagging). D_δ leaves an error within ±δ (2 %) to the
    proportional loop, as the paper does (it holds 0.95 to 1.0): on the nominal robot
    the loop is then exactly the paper's, its tracking not moved by the estimate's noise
    (±0.2 % there, which moves the swing-up's max |H − H^r| by ±1 mm); beyond δ the
    estimate is used whole (a soft threshold, θ − δ, left 2 % of every error: 4 of the 5
    runs of a 60-run Monte-Carlo that failed with it pass without).

    θ̂ comes from the holding torque (the gravity torques re-estimated): whenever the plan
    held the arm still with the pendulum hanging over the last period, the torque
    commanded over it, d = τ_{k−1} − τ_nom(q, q̇, q̈) (nominal inverse dynamics at the
    measured mid-period state, q̈ from the two speeds), is what the nominal model
    misses, ≈ Y_g θ with Y_g = Y(q, q̇, 0) (q̈'s noise kept out of the regressor, so
    that it does not bias the estimate). Exponentially weighted least squares, memory
    T_id:
        A ← (1−α)A + α Y_gᵀY_g,  b ← (1−α)b + α Y_gᵀd,  w ← (1−α)w + α,
        θ̂ = clip((A + λ w I)⁻¹ b, ±theta_max),  α = T_c/T_id
    (λ w: the regularisation keeps its weight against A from the first observation on,
    so the first ones are not shrunk towards 0; it keeps the yaw link, whose mass acts
    on no joint, at 0). θ̂ does not act through the loop's error: it converges as fast
    as the data come (0.5 s of rest before a swing is enough), adds no dynamics to the
    loop (the 66 ms response and its latency tolerance are the paper's), and learns
    nothing from what is not a weight (friction, latency, the pendulum loop's
    corrections). The first `settle_time` (0.1 s) of a rest is not used: the arm is
    still settling from a swing or the start, and a late command (20 ms of latency)
    puts torque and acceleration at different instants (θ̂ 0.75 off at the start of a
    20 ms run when used). Nor is a period whose residual no weight within the bounds
    explains: |d_i| beyond Σ_j |Y_g,ij| theta_max + RESIDUAL_NOISE on some joint. Once,
    in a graph's first second, one period with an inertial term of 26 N·m on θ2 (a rest
    gives 0.5 at most) ran θ̂ to its bounds and spoiled the swing-up (docs/faults.md);
    the periods left out are counted (`outliers`). Anti-windup: a period whose command
    was clipped at an effort limit is not used (the actuator was at its edge, not where
    the model holds), and θ̂ stays within ±theta_max (a link weighs between 0 and 2
    times the nominal).
    """

    needs_dynamics = True

    def __init__(self, gains, effort_limit, control_period: float = 0.012, dynamics=None,
                 identification_time: float = 3.0, theta_max: float = 1.0,
                 regularisation: float = 0.01, deadband: float = 0.02,
                 settle_time: float = 0.1):
        super().__init__(gains, effort_limit, control_period, dynamics)
        if dynamics is None:
            raise ValueError("the robust velocity loop needs the nominal model (dynamics)")
        if (min(identification_time, theta_max, regularisation) <= 0.0
                or min(deadband, settle_time) < 0.0):
            raise ValueError("identification_time, theta_max and regularisation must be > 0, "
                             "deadband and settle_time >= 0")
        self.deadband = float(deadband)
        self.settle_time = float(settle_time)
        self.dynamics = dynamics
        # Loaded lazily it stalled the joint controller for 40 ms at the arm's first
        # motion, and the drive braked.
        dynamics.prepare_mass_regressor()
        self.alpha = control_period / identification_time
        self.theta_max = float(theta_max)
        self.regularisation = float(regularisation)
        self.n_links = len(dynamics.links)
        self.reset()

    def reset(self) -> None:
        n = self.n_links
        self.a, self.b, self.weight = np.zeros((n, n)), np.zeros(n), 0.0
        self.theta = np.zeros(n)
        self.previous = None  # (q, q̇, τ) of the last instant, if its period can be used
        self.rest_periods = 0  # usable periods in a row so far
        # The largest |d| per joint behind θ̂, and the largest |M q̈| (its inertial
        # part): one outlier and a steady bias read differently there.
        self.residual_max = np.zeros(len(self.gains))
        self.inertial_max = np.zeros(len(self.gains))
        self.outliers = 0  # rest periods left out, their residual beyond any weight's

    def diagnostics(self) -> dict:
        """What the joint controller's /diagnostics shows of the loop: θ̂ (relative mass
        error per link, dynamics.links), the weight of the data behind it (0 to 1), and
        the largest holding-torque residual |d| and inertial term |M q̈| per arm joint
        among those data (N·m), and how many rest periods were left out as outliers."""
        return {"mass_estimate": np.round(self.theta, 4).tolist(),
                "mass_estimate_weight": round(self.weight, 4),
                "mass_estimate_residual_max": np.round(self.residual_max, 3).tolist(),
                "mass_estimate_inertial_max": np.round(self.inertial_max, 3).tolist(),
                "mass_estimate_outliers": self.outliers}

    def identify(self, y_g, d) -> None:
        """One holding-torque observation: d ≈ Y_g θ (arm joints)."""
        y_g = np.asarray(y_g, float)
        self.a = (1.0 - self.alpha) * self.a + self.alpha * (y_g.T @ y_g)
        self.b = (1.0 - self.alpha) * self.b + self.alpha * (y_g.T @ np.asarray(d, float))
        self.weight = (1.0 - self.alpha) * self.weight + self.alpha
        self.theta = np.clip(
            np.linalg.solve(self.a + self.regularisation * self.weight * np.eye(self.n_links),
                            self.b), -self.theta_max, self.theta_max)

    def _observe(self, q, qd) -> None:
        """Identify from the period that ends at the measurement (q, q̇), if usable."""
        if self.previous is None:
            return
        q0, qd0, tau0 = self.previous
        n = len(tau0)
        self.rest_periods += 1
        if self.rest_periods * self.control_period <= self.settle_time:
            return
        q_m, qd_m = 0.5 * (q + q0), 0.5 * (qd + qd0)
        qdd = (qd - qd0) / self.control_period
        inertial = (self.dynamics.mass_matrix(q_m) @ qdd)[:n]
        d = tau0 - (self.dynamics.bias_torque(q_m, qd_m)[:n] + inertial)
        y_g = self.dynamics.mass_regressor(q_m, qd_m, np.zeros_like(qdd))[:n]
        if np.any(np.abs(d) > np.abs(y_g).sum(axis=1) * self.theta_max + RESIDUAL_NOISE):
            self.outliers += 1  # no weight within the bounds makes it
            return
        self.identify(y_g, d)
        self.residual_max = np.maximum(self.residual_max, np.abs(d))
        self.inertial_max = np.maximum(self.inertial_max, np.abs(inertial))

    def torque(self, q_dot, q_dot_set, effort_ref, joints=None,
               motion: ReferenceSample | None = None) -> np.ndarray:
        if motion is None or joints is None:
            self.previous = None
            self.rest_periods = 0
            return super().torque(q_dot, q_dot_set, effort_ref, joints)
        q, qd = (np.asarray(x, float) for x in joints)
        self._observe(q, qd)
        e = np.asarray(q_dot_set, float) - np.asarray(q_dot, float)
        used = np.where(np.abs(self.theta) > self.deadband, self.theta, 0.0)
        unclipped = np.asarray(effort_ref, float) + self.gains_at(joints) * e
        if np.any(used):  # (within the deadband the paper's torque, without the model)
            y = self.dynamics.mass_regressor(motion.q, motion.q_d1, motion.q_d2)[:len(e)]
            unclipped = unclipped + y @ used
        tau = np.clip(unclipped, -self.effort_limit, self.effort_limit)
        usable = hanging_rest(motion) and np.array_equal(tau, unclipped)
        self.previous = (q, qd, tau) if usable else None
        if not usable:
            self.rest_periods = 0
        return tau


def make_velocity_loop(name: str, gains, effort_limit, control_period: float,
                       dynamics=None):
    """The velocity loop called `name` (an entry point of plugins.VELOCITY_LOOPS or
    module:Class; plugins.LawError in one line if it cannot be had); `dynamics` (a
    NominalDynamics) for the loops that need the nominal model."""
    needs = getattr(plugins.load(plugins.VELOCITY_LOOPS, name), "needs_dynamics", False)
    return plugins.make(plugins.VELOCITY_LOOPS, name, gains, effort_limit, control_period,
                        **({"dynamics": dynamics} if needs else {}))


def held_reference_sample(reference: Reference, t_rel: float,
                          period: float) -> ReferenceSample:
    """The plan's sample to hold from t_rel for one control period: at its middle."""
    return reference.sample(t_rel + 0.5 * period)


def held_reference_effort(reference: Reference, t_rel: float, period: float) -> np.ndarray:
    """τ^r to hold from t_rel for one control period: the plan's at its middle."""
    return held_reference_sample(reference, t_rel, period).effort


def hold_setpoint(q, q_hold, hold_tau: float = HOLD_TAU) -> np.ndarray:
    """Velocity set-point that brings q back to q_hold with time constant hold_tau."""
    return (np.asarray(q_hold, float) - np.asarray(q, float)) / hold_tau
