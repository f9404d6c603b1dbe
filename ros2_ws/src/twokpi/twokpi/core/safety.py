"""Fail-safe logic of the controllers, without rclpy: watchdogs, the safe stop of the arm,
a stand-in for the derivator, and the supervisor that aborts a manoeuvre the pendulum
can no longer follow and brings it back to hanging at rest.

Every decision is taken on measurement stamps (sim time), never on the wall clock, so
that in lockstep the same fault always gives the same reaction.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .joint_control import hold_setpoint


class Watchdog:
    """An input is stale when its newest stamp is more than `stale_ns` older than now.

    An input never heard of is stale too (nothing to act on), but `seen` tells the two
    apart: waiting at start-up is not a fault, losing an input is.
    """

    def __init__(self, stale_ns: int):
        self.stale_ns = int(stale_ns)
        self.last_ns: int | None = None

    def feed(self, stamp_ns: int) -> None:
        self.last_ns = stamp_ns if self.last_ns is None else max(self.last_ns, stamp_ns)

    @property
    def seen(self) -> bool:
        return self.last_ns is not None

    def stale(self, now_ns: int) -> bool:
        return self.last_ns is None or now_ns - self.last_ns > self.stale_ns


class SafeStop:
    """Joint velocity set-points that bring the arm to rest, then hold it there.

    Each joint's speed at the fault is ramped down to zero at `deceleration` (rad/s²),
    or harder if a position limit is nearer than the stopping distance v²/(2a), so the
    arm stops inside its limits; each joint is then held where it stopped with the weak
    position correction of `hold_setpoint`. The ramp's deceleration is returned too:
    the joint controller feeds it forward (`held_arm_torque`), so the velocity loop
    only corrects what the nominal model misses.
    """

    def __init__(self, deceleration: float, lower, upper):
        if deceleration <= 0.0:
            raise ValueError("the stop deceleration must be > 0")
        self.deceleration = float(deceleration)
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.engaged = False
        self.t0 = 0.0
        self.v0 = np.zeros_like(self.lower)
        self.rate = np.zeros_like(self.lower)
        self.q_hold = np.full_like(self.lower, np.nan)

    def engage(self, t: float, q, qd) -> None:
        """Start stopping at time `t` (s) from the arm's angles `q` and speeds `qd`."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        room = np.where(qd > 0.0, self.upper - q, q - self.lower)
        # At or past a limit and moving on: no room to brake in, stop at once.
        self.v0 = np.where(room > 0.0, qd, 0.0)
        needed = self.v0 ** 2 / (2.0 * np.where(room > 0.0, room, 1.0))
        self.engaged = True
        self.t0 = t
        self.rate = np.maximum(self.deceleration, needed)
        self.q_hold = np.full_like(self.lower, np.nan)

    def release(self) -> None:
        self.engaged = False

    def setpoint(self, t: float, q) -> tuple[np.ndarray, np.ndarray]:
        """(q̇_set, q̈_set) at time `t` for the arm's angles `q`."""
        q = np.asarray(q, float)
        left = np.abs(self.v0) - self.rate * (t - self.t0)
        moving = left > 0.0
        newly_stopped = ~moving & np.isnan(self.q_hold)
        self.q_hold[newly_stopped] = q[newly_stopped]
        qd_set = np.where(moving, np.sign(self.v0) * left, hold_setpoint(q, self.q_hold))
        qdd_set = np.where(moving, -np.sign(self.v0) * self.rate, 0.0)
        return qd_set, qdd_set


def held_arm_torque(mass_matrix, bias, qdd_arm) -> np.ndarray:
    """Arm torques giving the arm the acceleration `qdd_arm` whatever the pendulum does.

    The passive joints carry no torque: M_pa q̈_a + M_pp q̈_p + h_p = 0, so
    τ = (M_aa − M_ap M_pp⁻¹ M_pa) q̈_a + h_a − M_ap M_pp⁻¹ h_p, with M the mass matrix
    and h the Coriolis, centrifugal and gravity torques of the whole robot. Without it,
    the velocity loop (66 ms) lets a pendulum swinging after a fall shake the held arm
    at up to 0.6 rad/s; with it, 0.05 rad/s (pybullet plant, fall from upright).
    """
    m = np.asarray(mass_matrix, float)
    h = np.asarray(bias, float)
    n = len(qdd_arm)
    m_aa, m_ap, m_pa, m_pp = m[:n, :n], m[:n, n:], m[n:, :n], m[n:, n:]
    coupling = m_ap @ np.linalg.inv(m_pp)
    return (m_aa - coupling @ m_pa) @ np.asarray(qdd_arm, float) + h[:n] - coupling @ h[n:]


class CountFallback:
    """Joint angles and speeds straight from the encoder counts: the derivator's stand-in.

    Angle (count + ½)·resolution, the middle of the count's interval; speed the change of
    angle over about `window_ns` of measurements. Coarser than the derivator (0.026 rad/s
    steps on the arm over 12 ms) but independent of it: enough to stop and hold the arm
    when /joint_states is gone.
    """

    def __init__(self, resolution, window_ns: int):
        self.resolution = np.asarray(resolution, float)
        self.window_ns = int(window_ns)
        self.samples: deque[tuple[int, np.ndarray]] = deque()

    def update(self, stamp_ns: int, counts) -> None:
        angle = (np.asarray(counts, float) + 0.5) * self.resolution
        self.samples.append((stamp_ns, angle))
        while len(self.samples) > 2 and stamp_ns - self.samples[1][0] >= self.window_ns:
            self.samples.popleft()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) at the newest measurement; q̇ = 0 until two measurements are known."""
        t1, q1 = self.samples[-1]
        t0, q0 = self.samples[0]
        return q1, (q1 - q0) / ((t1 - t0) / 1e9) if t1 > t0 else np.zeros_like(q1)


#: Supervisor modes besides the reference's own (idle_down, idle_up, tracking), and the
#: pendulum controller's mode while it gets no joint states.
ABORTED, DAMPING, SETTLING = "aborted", "damping", "settling"
STALE_INPUT = "stale_input"
#: Speed of S (m/s) under which the arm counts as stopped after an abort.
REST_SPEED = 0.05
#: Swing amplitude (rad) under which the §5.2 law on the hanging rest takes over from
#: the damping: that law recovers 1 rad swings (harness: 57° → 6° in 1 s), so 5° is far
#: inside its reach and costs only a few more seconds of damping.
HANDOVER_AMPLITUDE = math.radians(5.0)
#: Amplitude (rad) at which settling hands back to the damping: well above the handover,
#: so that the first swings of the §5.2 law, which it damps, do not bounce between both.
RELAPSE_AMPLITUDE = 3.0 * HANDOVER_AMPLITUDE
#: |H − H^r| (m) and amplitude (rad) within which the pendulum must stay for SETTLE_TIME
#: (s) to be back at rest, ready for a new manoeuvre: one instant within them is not
#: enough (the dynamic feedback may still be carrying S away).
SETTLED_POSITION = 0.01
SETTLED_AMPLITUDE = math.radians(1.0)
SETTLE_TIME = 1.0
#: Swing amplitude (rad) beyond which a controller that starts (a respawned one, after
#: the pendulum fell while it was dead) damps the swing first instead of running the
#: §5.2 law on the hanging rest: that law recovers 1 rad swings and diverges from 1.5
#: rad, driving the arm away.
START_AMPLITUDE = 1.0


class ManeuverSupervisor:
    """Whether the pendulum controller follows its reference or recovers from a fault.

        normal   → aborted   the angle error exceeds `abort_angle` while the pendulum is
                             held upright, the input was lost (the arm was stopped
                             meanwhile) unless it hangs idle, swinging below
                             START_AMPLITUDE, or emergency stop
        aborted  → damping   no emergency stop, and S has stopped (|V_S| < REST_SPEED)
        damping  → settling  swing amplitude < HANDOVER_AMPLITUDE
        settling → normal    |H − H^r| < SETTLED_POSITION, amplitude < SETTLED_AMPLITUDE
                             for SETTLE_TIME
        settling → damping   the amplitude grows back past RELAPSE_AMPLITUDE
        any      → aborted   emergency stop, the drive faulted (its brakes hold the arm),
                             or the pendulum law failed (`law_fault`, latched by the node)
        start    → aborted   on the first instant, a swing beyond START_AMPLITUDE
    In "aborted" the arm is sent to rest, in "damping" the swing is damped, in "settling"
    and "normal" the §5.2 law runs (on the hanging rest reference after an abort).
    """

    def __init__(self, abort_angle: float):
        if not 0.0 < abort_angle < math.pi:
            raise ValueError("abort_angle must be in (0, π) rad")
        self.abort_angle = float(abort_angle)
        self.mode = "normal"
        self.reason = ""
        self.settled_since: float | None = None
        self.started = False  # a first instant was judged

    def step(self, *, t: float, emergency_stop: bool, angle_error: float, amplitude: float,
             position_error: float, s_speed: float, upright: bool = False,
             input_lost: str = "", drive_fault: bool = False, law_fault: str = "",
             hanging_idle: bool = False) -> bool:
        """Advance on the measurement of one control instant at time `t` (s); True if
        the mode changed.

        `upright`: the reference holds the pendulum upright at rest, where an angle error
        beyond `abort_angle` cannot be recovered (hanging, the law recovers 1 rad; during
        a swing the error is judged by the plan's outcome, not here). `input_lost` says
        why the measurements were interrupted before this one ("" if they were not): the
        joint controller stopped the arm meanwhile, so a manoeuvre cannot be resumed, and
        a pendulum swinging through its reference for an instant must not be taken for
        one still balanced. `law_fault` says why the law failed ("" if it did not): it
        is not run again, so the manoeuvre stays aborted, the arm at rest. `hanging_idle`:
        the reference of this instant holds the pendulum hanging at rest (idle_down, no
        manoeuvre in force). An interruption then, with a swing below START_AMPLITUDE,
        has nothing to abort, and the law goes on from a reset state, as a controller
        that starts does (a gap in a graph's first second aborted nothing, yet made the
        pendulum controller refuse plans for over a second while it damped and settled).
        """
        before = self.mode
        if emergency_stop or drive_fault or law_fault:
            if self.mode != ABORTED:
                self.reason = ("emergency stop" if emergency_stop else
                               "drive fault" if drive_fault else law_fault)
            self.mode = ABORTED
        elif not self.started and amplitude > START_AMPLITUDE:
            self.mode = ABORTED
            self.reason = (f"started with the pendulum swinging {math.degrees(amplitude):.0f}° "
                           "from hanging: damping it first")
        elif (self.mode == "normal" and input_lost
              and not (hanging_idle and amplitude < START_AMPLITUDE)):
            self.mode = ABORTED
            self.reason = input_lost
        elif self.mode == "normal" and upright and angle_error > self.abort_angle:
            self.mode = ABORTED
            self.reason = (f"angle error {math.degrees(angle_error):.1f}° beyond "
                           f"{math.degrees(self.abort_angle):.1f}°")
        elif self.mode == ABORTED and s_speed < REST_SPEED:
            self.mode = DAMPING
        elif self.mode == DAMPING and amplitude < HANDOVER_AMPLITUDE:
            self.mode = SETTLING
        elif self.mode == SETTLING and amplitude > RELAPSE_AMPLITUDE:
            self.mode = DAMPING
        elif self.mode == SETTLING:
            if position_error >= SETTLED_POSITION or amplitude >= SETTLED_AMPLITUDE:
                self.settled_since = None
            elif self.settled_since is None:
                self.settled_since = t
            elif t - self.settled_since >= SETTLE_TIME:
                self.mode = "normal"
                self.reason = ""
        if self.mode != SETTLING:
            self.settled_since = None
        self.started = True
        return self.mode != before

    @property
    def following(self) -> bool:
        """The §5.2 law runs (on the reference in force, or the hanging rest)."""
        return self.mode in ("normal", SETTLING)
