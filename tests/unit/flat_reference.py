"""A Reference of the flat output alone (no joints), from the planner's timeline."""

import numpy as np

from twokpi.core.planner.cartesian import cartesian_reference
from twokpi.core.planner.flat_output import crossing_s, swing_duration
from twokpi.core.planner.timeline import Segment, Timeline
from twokpi.core.reference import Reference


def flat_reference(maneuver, hold=3.0, r=0.35, g=9.81, dt=0.002):
    T = swing_duration(r, g)
    segs = {"swing_up": [("swing_up", T)], "swing_down": [("swing_down", T)],
            "up_hold_down": [("swing_up", T), ("rest_up", hold), ("swing_down", T)],
            "hold_down": [("rest_down", hold)], "hold_up": [("rest_up", hold)]}[maneuver]
    segments, start = [], 0.0
    for kind, d in segs:
        segments.append(Segment(kind, start, d))
        start += d
    tl = Timeline(tuple(segments), r, T, np.zeros(3))
    t = np.minimum(np.arange(0.0, tl.duration + dt / 2, dt), tl.duration)
    c = cartesian_reference(tl, t, g, r)
    z = np.zeros((len(t), 5))
    return Reference(
        maneuver=maneuver, sample_period=dt, radius=r, l_h=r, g=g, t_c=tl.crossing_times(),
        s_c=crossing_s(), t=t, h=c.h_d[0], h_d1=c.h_d[1], h_d2=c.h_d[2], h_d3=c.h_d[3],
        h_d4=c.h_d[4], u=c.u, u_d1=c.u_d1, s_r_dot=c.s_r_dot, s=c.s, v_s=c.v_s, a_s=c.a_s,
        joint_names=("theta1", "theta2", "theta3", "phi1", "phi2"), q=z, q_d1=z, q_d2=z,
        effort_joint_names=("theta1", "theta2", "theta3"), effort=z[:, :3])
