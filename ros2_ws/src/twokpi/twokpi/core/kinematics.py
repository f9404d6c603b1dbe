"""Kinematics of the arm (S, its Jacobian, IK) and of the Cardan joint (u <-> phi).

Everything is read from the RobotModel (the URDF chain); nothing is hard-coded. Vectors
are in the world frame O. q_arm = (theta1, theta2, theta3), phi = (phi1, phi2),
q5 = (q_arm, phi). u is the unit vector S→H (paper §2), -z when hanging at rest.

The "Cardan base frame" C is the phi1 joint frame at phi1 = 0: fixed in the forearm, it
holds the first Cardan axis. With the project's URDF it coincides with the yaw frame at
the rest pose (x horizontal towards S, z up), and phi = 0 means hanging there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .model import RobotModel

_Z = np.array([0.0, 0.0, 1.0])


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by `angle` about the unit `axis` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class _ArmFrames:
    axes: np.ndarray      # (3, 3) world axis of theta_i, one row per joint
    points: np.ndarray    # (3, 3) a point of each axis (the joint frame origin)
    s: np.ndarray         # suspension point S
    r_c: np.ndarray       # Cardan base frame C


# The per-sample functions below run at every measurement in the controllers: they
# work on plain floats (3-tuples and row-major 9-tuples), several times faster than
# numpy on 3-vectors, with the per-joint constants of the chain computed once per model.
def _mm(a, b):
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
            a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
            a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8)


def _mv(a, v):
    x, y, z = v
    return (a[0] * x + a[1] * y + a[2] * z, a[3] * x + a[4] * y + a[5] * z,
            a[6] * x + a[7] * y + a[8] * z)


def _cross3(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _flat(m) -> tuple:
    return tuple(float(x) for x in np.asarray(m, float).ravel())


@dataclass(frozen=True)
class _Chain:
    """Per arm joint: (origin_xyz, origin_rot, origin_rot·axis, origin_rot·K, origin_rot·K²)
    with K the cross-product matrix of the axis, so that origin_rot·R(axis, q) =
    origin_rot + sin q·(origin_rot·K) + (1 − cos q)·(origin_rot·K²) (Rodrigues); and the
    Cardan joint's origin."""

    joints: tuple
    cardan_xyz: tuple
    cardan_rot: tuple


@lru_cache(maxsize=8)
def _chain(model: RobotModel) -> _Chain:
    joints = []
    for joint in model.chain[:3]:
        a = joint.axis
        k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        o = joint.origin_rot
        joints.append((_flat(joint.origin_xyz), _flat(o), _flat(o @ a), _flat(o @ k),
                       _flat(o @ k @ k)))
    cardan = model.chain[3]
    return _Chain(tuple(joints), _flat(cardan.origin_xyz), _flat(cardan.origin_rot))


def _as_floats(x) -> list:
    return x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]


def _frames(model: RobotModel, q_arm):
    """(axes, points, S, R_C) of the arm as floats: 3-tuples and a row-major 9-tuple."""
    chain = _chain(model)
    rot = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    pos = (0.0, 0.0, 0.0)
    axes, points = [], []
    for (xyz, o, o_axis, o_k, o_k2), q in zip(chain.joints, q_arm):
        d = _mv(rot, xyz)
        pos = (pos[0] + d[0], pos[1] + d[1], pos[2] + d[2])
        axes.append(_mv(rot, o_axis))
        points.append(pos)
        sq, vq = math.sin(q), 1.0 - math.cos(q)
        rot = _mm(rot, (o[0] + sq * o_k[0] + vq * o_k2[0], o[1] + sq * o_k[1] + vq * o_k2[1],
                        o[2] + sq * o_k[2] + vq * o_k2[2], o[3] + sq * o_k[3] + vq * o_k2[3],
                        o[4] + sq * o_k[4] + vq * o_k2[4], o[5] + sq * o_k[5] + vq * o_k2[5],
                        o[6] + sq * o_k[6] + vq * o_k2[6], o[7] + sq * o_k[7] + vq * o_k2[7],
                        o[8] + sq * o_k[8] + vq * o_k2[8]))
    d = _mv(rot, chain.cardan_xyz)
    return axes, points, (pos[0] + d[0], pos[1] + d[1], pos[2] + d[2]), _mm(rot, chain.cardan_rot)


def _arm_frames(model: RobotModel, q_arm) -> _ArmFrames:
    axes, points, s, r_c = _frames(model, _as_floats(q_arm))
    return _ArmFrames(np.array(axes), np.array(points), np.array(s), np.array(r_c).reshape(3, 3))


def forward_s(model: RobotModel, q_arm) -> np.ndarray:
    """Suspension point S of the arm at joint angles q_arm."""
    return _arm_frames(model, q_arm).s


def jacobian_s(model: RobotModel, q_arm) -> np.ndarray:
    """dS/dq_arm (3, 3): column i is a_i × (S − p_i) for the revolute joint i."""
    axes, points, s, _ = _frames(model, _as_floats(q_arm))
    cols = [_cross3(a, (s[0] - p[0], s[1] - p[1], s[2] - p[2])) for a, p in zip(axes, points)]
    return np.array(cols).T


def _parent_angular_velocities(axes: np.ndarray, qd: np.ndarray) -> np.ndarray:
    # Row i: angular velocity of the link that carries axis i (sum of the joints before).
    return np.vstack([np.zeros(3), np.cumsum(axes * qd[:, None], axis=0)[:-1]])


def jacobian_s_dot_qdot(model: RobotModel, q_arm, qd_arm) -> np.ndarray:
    """The bias term J̇ q̇ of S, so that A_S = J q̈ + J̇ q̇ (exact, no differences)."""
    f = _arm_frames(model, q_arm)
    qd = np.asarray(qd_arm, float)
    omega_parent = _parent_angular_velocities(f.axes, qd)
    v_s = np.cross(f.axes, f.s - f.points).T @ qd
    # Velocity of each joint point, from the joints before it.
    v_p = np.array([sum((np.cross(f.axes[j], f.points[i] - f.points[j]) * qd[j]
                         for j in range(i)), np.zeros(3)) for i in range(3)])
    axis_rates = np.cross(omega_parent, f.axes)
    terms = np.cross(axis_rates, f.s - f.points) + np.cross(f.axes, v_s - v_p)
    return terms.T @ qd


def forearm_rotation(model: RobotModel, q_arm) -> np.ndarray:
    """Rotation (world from C) of the Cardan base frame C, fixed in the forearm."""
    return _arm_frames(model, q_arm).r_c


def arm_angular_velocity(model: RobotModel, q_arm, qd_arm) -> np.ndarray:
    """Angular velocity ω of the forearm (and of C): Σ a_i θ̇_i."""
    return _arm_frames(model, q_arm).axes.T @ np.asarray(qd_arm, float)


def arm_angular_acceleration(model: RobotModel, q_arm, qd_arm, qdd_arm) -> np.ndarray:
    """Angular acceleration ω̇ of the forearm: Σ a_i θ̈_i + (ω_parent,i × a_i) θ̇_i."""
    f = _arm_frames(model, q_arm)
    qd = np.asarray(qd_arm, float)
    rates = np.cross(_parent_angular_velocities(f.axes, qd), f.axes)
    return f.axes.T @ np.asarray(qdd_arm, float) + rates.T @ qd


@dataclass(frozen=True)
class _CardanTriad:
    e1: np.ndarray   # phi1 axis, in C
    e2: np.ndarray   # phi2 axis at phi1 = 0, in C
    e3: np.ndarray   # S→C direction of the pendulum at phi = 0, in C
    sign: float      # (e1 × e2)·e3 = ±1


@lru_cache(maxsize=8)
def _triad(model: RobotModel) -> _CardanTriad:
    phi1, phi2 = model.chain[3], model.chain[4]
    e1, e2 = phi1.axis, phi2.origin_rot @ phi2.axis
    e3 = phi2.origin_rot @ model.pendulum_axis
    gram = np.array([e1, e2, e3]) @ np.array([e1, e2, e3]).T
    if not np.allclose(gram, np.eye(3), atol=1e-9):
        raise ValueError("URDF: Cardan axes and pendulum rod must be perpendicular")
    return _CardanTriad(e1, e2, e3, float(np.cross(e1, e2) @ e3))


def _local_direction(t: _CardanTriad, phi) -> np.ndarray:
    # v = s sinφ2 e1 + cosφ2 (cosφ1 e3 − s sinφ1 e2), u expressed in C.
    c1, s1, c2, s2 = math.cos(phi[0]), math.sin(phi[0]), math.cos(phi[1]), math.sin(phi[1])
    return t.sign * s2 * t.e1 + c2 * (c1 * t.e3 - t.sign * s1 * t.e2)


def pendulum_direction(model: RobotModel, q_arm, phi) -> np.ndarray:
    """Unit vector u from S towards the pendulum (and H) for arm angles and Cardan angles."""
    return forearm_rotation(model, q_arm) @ _local_direction(_triad(model), phi)


def pendulum_direction_jacobian(model: RobotModel, q_arm, phi) -> np.ndarray:
    """du/dphi (3, 2) with the arm held still: (a1 × u, a2 × u), a2 the moved phi2 axis."""
    t = _triad(model)
    r_c = forearm_rotation(model, q_arm)
    u = r_c @ _local_direction(t, phi)
    a1 = r_c @ t.e1
    a2 = r_c @ _rot(t.e1, phi[0]) @ t.e2
    return np.column_stack([np.cross(a1, u), np.cross(a2, u)])


def _unwrap(angle: float, reference: float) -> float:
    return angle + 2.0 * math.pi * round((reference - angle) / (2.0 * math.pi))


def _angles_from_local(t: _CardanTriad, v: np.ndarray, phi_ref) -> np.ndarray:
    phi2 = math.asin(max(-1.0, min(1.0, t.sign * float(v @ t.e1))))
    phi1 = math.atan2(-t.sign * float(v @ t.e2), float(v @ t.e3))
    if phi_ref is not None:
        phi1 = _unwrap(phi1, float(phi_ref[0]))
    return np.array([phi1, phi2])


def cardan_angles(model: RobotModel, q_arm, u, phi_ref=None) -> np.ndarray:
    """Cardan angles (phi1, phi2) giving direction u: the inverse of pendulum_direction.

    phi2 is in [-π/2, π/2] (gimbal lock at ±π/2: u along the phi1 axis); phi1 is in
    (-π, π], or the value 2π-congruent nearest phi_ref[0] when phi_ref is given (to
    follow a swing continuously through the upright position).
    """
    v = forearm_rotation(model, q_arm).T @ np.asarray(u, float)
    return _angles_from_local(_triad(model), v / np.linalg.norm(v), phi_ref)


def cardan_rates(model: RobotModel, q_arm, qd_arm, qdd_arm, u, u_d1, u_d2, phi_ref=None):
    """phi, phi_dot, phi_ddot from u, u̇, ü (world) and the arm's motion (exact).

    With R the rotation of C and ω its angular velocity: R v = u,
    R v̇ = u̇ − ω×u, R v̈ = ü − ω̇×u − 2ω×u̇ + ω×(ω×u); then phi2 = asin(s v·e1),
    phi1 = atan2(−s v·e2, v·e3) differentiated twice. Singular at gimbal lock.
    """
    t = _triad(model)
    f = _arm_frames(model, q_arm)
    omega = f.axes.T @ np.asarray(qd_arm, float)
    omega_d = arm_angular_acceleration(model, q_arm, qd_arm, qdd_arm)
    u, u_d1, u_d2 = (np.asarray(x, float) for x in (u, u_d1, u_d2))
    rt = f.r_c.T
    v = rt @ u
    v_d1 = rt @ (u_d1 - np.cross(omega, u))
    v_d2 = rt @ (u_d2 - np.cross(omega_d, u) - 2.0 * np.cross(omega, u_d1)
                 + np.cross(omega, np.cross(omega, u)))
    phi = _angles_from_local(t, v, phi_ref)
    # phi2: s v1 = sin phi2.
    w0, w1, w2 = (t.sign * float(x @ t.e1) for x in (v, v_d1, v_d2))
    c2 = math.cos(phi[1])
    phi2_d1 = w1 / c2
    phi2_d2 = (w2 + w0 * phi2_d1 ** 2) / c2
    # phi1 = atan2(y, x).
    y0, y1, y2 = (-t.sign * float(z @ t.e2) for z in (v, v_d1, v_d2))
    x0, x1, x2 = (float(z @ t.e3) for z in (v, v_d1, v_d2))
    r2 = x0 * x0 + y0 * y0
    cross = x0 * y1 - y0 * x1
    phi1_d1 = cross / r2
    phi1_d2 = (x0 * y2 - y0 * x2) / r2 - 2.0 * cross * (x0 * x1 + y0 * y1) / r2 ** 2
    return phi, np.array([phi1_d1, phi2_d1]), np.array([phi1_d2, phi2_d2])


def pendulum_direction_velocity(model: RobotModel, q5, qd5) -> np.ndarray:
    """u̇ = ω × u + (du/dphi) phi_dot, for the full state (q5, qd5)."""
    q5, qd5 = np.asarray(q5, float), np.asarray(qd5, float)
    u = pendulum_direction(model, q5[:3], q5[3:])
    omega = arm_angular_velocity(model, q5[:3], qd5[:3])
    return np.cross(omega, u) + pendulum_direction_jacobian(model, q5[:3], q5[3:]) @ qd5[3:]


def oscillation_centre(model: RobotModel, q5) -> np.ndarray:
    """H = S + l_H u (paper §2), with the model's l_H."""
    q5 = np.asarray(q5, float)
    return forward_s(model, q5[:3]) + model.l_h * pendulum_direction(model, q5[:3], q5[3:])


def oscillation_centre_velocity(model: RobotModel, q5, qd5) -> np.ndarray:
    """V_H = V_S + l_H u̇."""
    return pendulum_state(model, q5, qd5)[3]


def pendulum_state(model: RobotModel, q5, qd5):
    """(S, u, H, V_H) of a joint state, with the arm's frames computed once.

    The same quantities as forward_s, pendulum_direction, oscillation_centre and
    oscillation_centre_velocity; this is the controller's per-measurement path, in
    plain floats (about 15 µs against 170 µs with numpy on 3-vectors).
    """
    q, qd = _as_floats(q5), _as_floats(qd5)
    axes, points, s, r_c = _frames(model, q[:3])
    e1, e2, e3, sign, k_e2, kk_e2 = _fast_triad(model)
    c1, s1, c2, s2 = math.cos(q[3]), math.sin(q[3]), math.cos(q[4]), math.sin(q[4])
    ss2, ss1 = sign * s2, sign * s1
    u = _mv(r_c, tuple(ss2 * a + c2 * (c1 * c - ss1 * b) for a, b, c in zip(e1, e2, e3)))
    a1 = _mv(r_c, e1)
    v1 = 1.0 - c1
    a2 = _mv(r_c, tuple(b + s1 * k + v1 * kk for b, k, kk in zip(e2, k_e2, kk_e2)))
    w0, w1, w2 = qd[0], qd[1], qd[2]
    x, y = qd[3], qd[4]
    rate = [axes[0][i] * w0 + axes[1][i] * w1 + axes[2][i] * w2 + a1[i] * x + a2[i] * y
            for i in range(3)]
    v_s = [0.0, 0.0, 0.0]
    for a, p, w in zip(axes, points, (w0, w1, w2)):
        c = _cross3(a, (s[0] - p[0], s[1] - p[1], s[2] - p[2]))
        v_s = [v_s[0] + c[0] * w, v_s[1] + c[1] * w, v_s[2] + c[2] * w]
    u_dot = _cross3(rate, u)
    l_h = model.l_h
    return (np.array(s), np.array(u), np.array([s[i] + l_h * u[i] for i in range(3)]),
            np.array([v_s[i] + l_h * u_dot[i] for i in range(3)]))


@lru_cache(maxsize=8)
def _fast_triad(model: RobotModel):
    """The Cardan triad as floats, with e1 × e2 and e1 × (e1 × e2) for R(e1, φ1)·e2."""
    t = _triad(model)
    k_e2 = np.cross(t.e1, t.e2)
    return (_flat(t.e1), _flat(t.e2), _flat(t.e3), t.sign, _flat(k_e2),
            _flat(np.cross(t.e1, k_e2)))


@dataclass(frozen=True)
class _ArmPlane:
    shoulder: np.ndarray
    yaw_sign: float        # theta1 axis = yaw_sign · z
    heading0: float        # heading of the arm plane at theta1 = 0
    pitch3_sign: float     # theta3 axis = pitch3_sign · theta2 axis
    l1: float
    l2: float
    elevation1_0: float    # upper arm elevation at theta2 = 0
    relative_0: float      # forearm minus upper arm elevation at theta3 = 0
    elbow_sign: float      # sign of that relative elevation on the branch of q_rest


@lru_cache(maxsize=8)
def _arm_plane(model: RobotModel) -> _ArmPlane:
    """The planar 2R + yaw structure of the arm, derived from the URDF at q = 0.

    Requires a vertical theta1 axis through the shoulder, parallel horizontal theta2
    and theta3 axes, and no offset out of the arm plane; raises ValueError otherwise.
    """
    f = _arm_frames(model, np.zeros(3))
    a1, n = f.axes[0], f.axes[1]
    shoulder, elbow = f.points[1], f.points[2]
    e0 = np.cross(_Z, n)  # so that a rotation about n raises a vector of the plane
    checks = (abs(abs(a1 @ _Z) - 1.0), abs(n @ _Z), abs(abs(f.axes[2] @ n) - 1.0),
              np.linalg.norm(np.cross(a1, shoulder - f.points[0])),
              (elbow - shoulder) @ n, (f.s - elbow) @ n)
    if max(abs(c) for c in checks) > 1e-9:
        raise ValueError("URDF arm is not a yaw joint carrying a planar 2R arm")
    upper, fore = elbow - shoulder, f.s - elbow
    elevation1_0 = math.atan2(upper @ _Z, upper @ e0)
    relative_0 = math.atan2(fore @ _Z, fore @ e0) - elevation1_0
    pitch3_sign = float(np.sign(f.axes[2] @ n))
    relative_rest = _wrap(relative_0 + pitch3_sign * model.q_rest[2])
    return _ArmPlane(shoulder=shoulder, yaw_sign=float(np.sign(a1 @ _Z)),
                     heading0=math.atan2(e0[1], e0[0]), pitch3_sign=pitch3_sign,
                     l1=float(np.linalg.norm(upper)), l2=float(np.linalg.norm(fore)),
                     elevation1_0=elevation1_0, relative_0=relative_0,
                     elbow_sign=1.0 if relative_rest >= 0.0 else -1.0)


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def inverse_s(model: RobotModel, s, q_guess=None) -> np.ndarray:
    """Arm angles placing S at `s`, analytic, on the elbow branch of q_rest (elbow up).

    Each angle is the 2π-congruent value nearest q_guess (default q_rest). Raises
    ValueError if `s` is out of reach or on the theta1 axis.
    """
    p = _arm_plane(model)
    d = np.asarray(s, float) - p.shoulder
    rho = math.hypot(d[0], d[1])
    if rho < 1e-9:
        raise ValueError(f"S = {s} is on the theta1 axis")
    c = (rho * rho + d[2] * d[2] - p.l1 ** 2 - p.l2 ** 2) / (2.0 * p.l1 * p.l2)
    if abs(c) > 1.0:
        raise ValueError(f"S = {s} is out of the arm's reach")
    relative = p.elbow_sign * math.acos(c)
    elevation1 = math.atan2(d[2], rho) - math.atan2(p.l2 * math.sin(relative),
                                                    p.l1 + p.l2 * math.cos(relative))
    q = np.array([p.yaw_sign * (math.atan2(d[1], d[0]) - p.heading0),
                  elevation1 - p.elevation1_0,
                  p.pitch3_sign * (relative - p.relative_0)])
    guess = model.q_rest if q_guess is None else np.asarray(q_guess, float)
    return np.array([_unwrap(a, r) for a, r in zip(q, guess)])
