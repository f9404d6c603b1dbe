"""Bad messages on every input topic are rejected, counted on /diagnostics, never used.

Each node runs alone in the test's process against a feeder node that plays the rest
of the graph (its /clock and inputs) and records the node's outputs
(tests/support/badinput.py drives each table of bad messages). A bad message is
always sent so that, had it been used, the output would show it: it comes first for
its instant and carries a value far from the good message that follows it. Codes:
nonfinite, names, length, future, past, resolution, direction, content, grid, order;
and foreign: every message of a periodic input while a second publisher is on its
topic, until it leaves.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from badinput import counts_of, rig  # noqa: F401 (rig: the fixture)
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from twokpi.core.derivator import Derivator
from twokpi.core.model import load_robot_model
from twokpi.core.planner.maneuvers import plan
from twokpi.nodes.convert import joint_state, ns_to_stamp, reference_to_msg, stamp_to_ns
from twokpi.nodes.derivator import DerivatorNode
from twokpi.nodes.joint_controller import JointControllerNode
from twokpi.nodes.params import overrides_from_yaml
from twokpi.nodes.pendulum_controller import PendulumControllerNode
from twokpi.nodes.qos import LATCHED
from twokpi.nodes.sim import SimNode
from twokpi_bringup import params_file
from twokpi_interfaces.msg import EncoderState, ReferenceTrajectory

pytestmark = pytest.mark.ros

MODEL = load_robot_model()
NAMES = list(MODEL.joint_names)
ARM = list(MODEL.actuated_names)
MS = 1_000_000
PERIOD = 12 * MS
T0 = 834 * PERIOD  # 10.008 s, a control instant
FAR = 84 * PERIOD  # ~1 s: a stamp that far ahead is from the future
Q = np.concatenate([MODEL.q_rest, [0.0, 0.0]])
SETPOINT = np.array([0.1, -0.1, 0.05])
HUGE = 40.0  # rad/s (or N·m): a value no good message carries
COUNTS = np.floor(Q / MODEL.encoder_resolution).astype(int)
SHIFTED = COUNTS + 10_000  # 3 rad away


def _node(executor, cls, name, **extra):
    params = overrides_from_yaml(params_file(), name)
    return executor.add(cls(context=executor.context, parameter_overrides=params + [
        Parameter(k, value=v) for k, v in extra.items()]))


def _joint_controller(executor):
    # The stateless paper loop: equal good inputs must give equal torques whatever was
    # rejected in between (the robust loop would learn a weight from the fed rest).
    return _node(executor, JointControllerNode, "joint_controller", velocity_loop="paper")


def _js(t_ns, q=Q, qd=None, names=NAMES):
    qd = np.zeros(5) if qd is None else qd
    return joint_state(names, t_ns, position=q, velocity=qd)


def _sp(t_ns, v=SETPOINT, names=ARM):
    return joint_state(names, t_ns, velocity=v)


def _effort(t_ns, torque, names=ARM):
    return joint_state(names, t_ns, effort=np.asarray(torque, float))


def _bad_setpoints(t):
    big = [HUGE] * 3
    return [("nonfinite", _sp(t, [math.nan, HUGE, HUGE])),
            ("nonfinite", _sp(t, [HUGE, math.inf, HUGE])),
            ("names", _sp(t, big[:2], ARM[:2])),
            ("names", _sp(t, big, ["theta1", "theta2", "elbow"])),
            ("names", _sp(t, big, ["theta1", "theta1", "theta3"])),
            ("length", _sp(t, big[:2], ARM)),
            ("grid", _sp(t + 4 * MS, big)),
            ("past", _sp(t - 2000 * MS, big)),
            ("future", _sp(t + FAR, big))]


def _bad_joint_states(t):
    fast = np.full(5, HUGE)
    return [("nonfinite", _js(t, q=np.r_[Q[:4], math.nan], qd=fast)),
            ("nonfinite", _js(t, qd=np.r_[fast[:4], math.inf])),
            ("names", _js(t, q=Q[:4], qd=fast[:4], names=NAMES[:4])),
            ("names", _js(t, qd=fast, names=NAMES[:4] + ["elbow"])),
            ("length", _js(t, q=Q[:4], qd=fast)),
            ("past", _js(t - 2000 * MS, qd=fast)),
            ("future", _js(t + FAR, qd=fast))]


def _encoders(t_ns, counts, names=NAMES, resolution=None, last=None, direction=None):
    msg = EncoderState()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.name = list(names)
    msg.count = [int(c) for c in counts]
    res = MODEL.encoder_resolution if resolution is None else resolution
    msg.resolution = [float(r) for r in res]
    msg.last_transition = [ns_to_stamp(x) for x in (last or [0] * len(names))]
    msg.last_direction = list(direction or [0] * len(names))
    msg.transition_clock_period = float(MODEL.transition_clock)
    return msg


def _bad_encoders(t):
    res = MODEL.encoder_resolution
    return [("names", _encoders(t, SHIFTED[:4], names=NAMES[:4], resolution=res[:4])),
            ("names", _encoders(t, SHIFTED, names=NAMES[:4] + ["elbow"])),
            ("length", _encoders(t, SHIFTED[:4])),
            ("nonfinite", _encoders(t, SHIFTED, resolution=np.r_[res[:4], math.nan])),
            ("resolution", _encoders(t, SHIFTED, resolution=2 * res)),
            ("direction", _encoders(t, SHIFTED, direction=[1, 0, 0, 0, 7])),
            ("future", _encoders(t, SHIFTED, last=[t + 4 * MS, 0, 0, 0, 0])),
            ("future", _encoders(t + FAR, SHIFTED)),
            ("past", _encoders(t - 2000 * MS, SHIFTED))]


def test_joint_controller_never_uses_a_bad_setpoint(rig):
    jc = _joint_controller(rig.executor)
    rig.open("/joint_velocity_setpoint", JointState)
    rig.open("/joint_states", JointState)
    rig.feeder.record("/joint_efforts", JointState)
    rig.ready()
    # The first pair set-point first (no set-point yet holds the arm); then the joint
    # state first, so that the bad set-point is the first of its instant's pair.
    rig.clock(jc, T0)
    rig.send("/joint_velocity_setpoint", _sp(T0), lambda: T0 in jc.instants.setpoints)
    rig.send("/joint_states", _js(T0))
    baseline = rig.output_at("/joint_efforts", T0).effort
    instants = [T0 + k * PERIOD for k in range(1, len(_bad_setpoints(0)) + 2)]
    efforts = rig.run(
        jc, jc.guard_setpoints, "/joint_velocity_setpoint", _bad_setpoints, instants,
        "/joint_efforts",
        before=lambda t: [("/joint_states", _js(t), lambda: t in jc.instants.states)],
        good=lambda t: [("/joint_velocity_setpoint", _sp(t), None)])
    for effort, (code, _) in zip(efforts, [("", None)] + _bad_setpoints(0)):
        np.testing.assert_array_equal(effort.effort, baseline, err_msg=code)
    assert jc.guard_setpoints.rejected == counts_of(_bad_setpoints(0))
    rig.wait_rejected("joint_controller", {"/joint_velocity_setpoint nonfinite": 2,
                                           "/joint_velocity_setpoint names": 3})
    # A set-point from the future must not feed the watchdog: with no more set-points the
    # arm is stopped once the newest good one is older than stale_after (36 ms).
    last_good = instants[-1]
    rig.send_bad(jc.guard_setpoints, "/joint_velocity_setpoint", "future",
                 _sp(last_good + 100 * PERIOD))
    # Once no set-point has come for answer_timeout, each joint state is answered at once.
    assert rig.executor.spin_until(lambda: time.monotonic() - jc.instants.last_setpoint_wall
                                      > jc.instants.answer_timeout)
    for k in range(1, 6):
        t = last_good + k * PERIOD
        rig.clock(jc, t)
        rig.send("/joint_states", _js(t))
        rig.output_at("/joint_efforts", t)
        assert jc.instants.stop.engaged == (k >= 4), k  # 36 ms: the last one held; 48: stale
    assert "set-points stale" in jc.stop_reason


def test_joint_controller_never_uses_a_bad_joint_state(rig):
    jc = _joint_controller(rig.executor)
    rig.open("/joint_states", JointState)
    rig.open("/joint_velocity_setpoint", JointState)
    rig.feeder.record("/joint_efforts", JointState)
    rig.ready()
    cases = _bad_joint_states(0)
    efforts = rig.run(
        jc, jc.guard_states, "/joint_states", _bad_joint_states,
        [T0 + k * PERIOD for k in range(len(cases) + 1)], "/joint_efforts",
        before=lambda t: [("/joint_velocity_setpoint", _sp(t), lambda: t in jc.instants.setpoints)],
        good=lambda t: [("/joint_states", _js(t), None)])
    # Every bad instant against the clean first one (the same good inputs, a stateless
    # loop): a bad joint state used would show in its instant's torques.
    assert len(efforts) == len(cases) + 1
    for effort, (code, _) in zip(efforts[1:], cases):
        np.testing.assert_array_equal(effort.effort, efforts[0].effort, err_msg=code)
    assert jc.guard_states.rejected == counts_of(cases)
    assert not jc.instants.stop.engaged
    rig.wait_rejected("joint_controller", {"/joint_states names": 2})


def test_joint_controller_fallback_never_uses_bad_encoders(rig):
    """With the derivator gone the arm is held from the raw counts; a bad count message
    arriving first for its instant would be used at once (a 3 rad jump)."""
    jc = _joint_controller(rig.executor)
    rig.open("/encoders", EncoderState)
    rig.open("/joint_states", JointState)
    rig.open("/joint_velocity_setpoint", JointState)
    rig.feeder.record("/joint_efforts", JointState)
    rig.ready()
    t = T0
    rig.clock(jc, t)
    rig.send("/joint_velocity_setpoint", _sp(t), lambda: t in jc.instants.setpoints)
    rig.send("/encoders", _encoders(t, COUNTS))
    rig.send("/joint_states", _js(t))
    rig.output_at("/joint_efforts", t)
    assert not jc.instants.stop.engaged
    # No joint states any more: the first instant waits answer_timeout for its own, the
    # next are answered at once from the counts, until the arm is stopped (stale).
    while not jc.instants.stop.engaged:
        rig.output_at("/joint_efforts", t)
        t += PERIOD
        rig.clock(jc, t)
        rig.send("/encoders", _encoders(t, COUNTS))
    assert "joint states stale" in jc.stop_reason and jc.instants.late_answers == 1
    held = rig.output_at("/joint_efforts", t).effort
    cases = _bad_encoders(0)
    # The instant of `held` is answered already: the table's run starts at the next one.
    instants = [t + k * PERIOD for k in range(1, len(cases) + 2)]
    efforts = rig.run(jc, jc.guard_encoders, "/encoders", _bad_encoders, instants,
                      "/joint_efforts",
                      good=lambda t: [("/encoders", _encoders(t, COUNTS), None)])
    for effort, (code, _) in zip(efforts, [("", None)] + cases):
        np.testing.assert_array_equal(effort.effort, held, err_msg=code)
    last = instants[-1]
    assert max(stamp_to_ns(m.header.stamp) for m in rig.feeder.got["/joint_efforts"]) == last
    assert jc.guard_encoders.rejected == counts_of(cases)
    rig.wait_rejected("joint_controller", {"/encoders future": 2})


def test_derivator_never_uses_bad_encoders(rig):
    der = _node(rig.executor, DerivatorNode, "derivator")
    rig.open("/encoders", EncoderState)
    rig.feeder.record("/joint_states", JointState)
    rig.ready()
    expected = Derivator(MODEL.encoder_resolution, tau=der.derivator.tau,
                         clock=MODEL.transition_clock)
    cases = _bad_encoders(0)
    instants = [T0 + k * 4 * MS for k in range(len(cases) + 1)]
    rng = np.random.default_rng(5)
    counts = {t: COUNTS + rng.integers(-1, 2, 5) for t in instants}  # good counts, dithering
    states = rig.run(der, der.guard, "/encoders", _bad_encoders, instants, "/joint_states",
                     good=lambda t: [("/encoders", _encoders(t, counts[t]), None)])
    for k, (t, got) in enumerate(zip(instants, states)):
        angle, velocity = expected.update(t / 1e9, counts[t], np.zeros(5), np.zeros(5, int))
        np.testing.assert_array_equal(got.position, angle, err_msg=str(k))
        np.testing.assert_array_equal(got.velocity, velocity, err_msg=str(k))
    # A measurement again, or one older than the last (within a second): out of order.
    for stamp in (instants[-1], instants[-1] - 8 * MS):
        rig.send_bad(der.guard, "/encoders", "order", _encoders(stamp, SHIFTED))
    assert len(rig.feeder.got["/joint_states"]) == len(cases) + 1  # none for a bad message
    assert der.guard.rejected == counts_of(cases) | {"order": 2}
    rig.wait_rejected("derivator", {"/encoders resolution": 1})


def test_pendulum_controller_never_uses_a_bad_joint_state(rig):
    pc = _node(rig.executor, PendulumControllerNode, "pendulum_controller")
    rig.open("/joint_states", JointState)
    rig.feeder.record("/joint_velocity_setpoint", JointState)
    rig.ready()
    cases = _bad_joint_states(0)
    instants = [T0 + k * PERIOD for k in range(len(cases) + 1)]
    setpoints = rig.run(pc, pc.guard_states, "/joint_states", _bad_joint_states, instants,
                        "/joint_velocity_setpoint",
                        good=lambda t: [("/joint_states", _js(t), None)])
    assert [stamp_to_ns(m.header.stamp) for m in rig.feeder.got["/joint_velocity_setpoint"]] \
        == instants
    for m in setpoints:  # the pendulum hangs still: the controller keeps still
        np.testing.assert_allclose(m.velocity, 0.0, atol=1e-9)
    assert pc.guard_states.rejected == counts_of(cases)
    assert pc.supervisor.mode == "normal"
    rig.wait_rejected("pendulum_controller", {"/joint_states length": 1})


def _bad_references(now_ns):
    def msg(**change):
        m = reference_to_msg(plan("swing_up", model=MODEL), now_ns + 500 * MS, now_ns)
        for key, value in change.items():
            if key == "header_stamp":
                m.header.stamp = ns_to_stamp(value)
            elif key == "start":
                m.start_time = ns_to_stamp(value)
            else:
                setattr(m, key, value(getattr(m, key)) if callable(value) else value)
        return m

    def nan_at(i):
        def f(values):
            values = list(values)
            values[i] = math.nan
            return values
        return f

    return [("content", msg(maneuver="loop_the_loop")),
            ("names", msg(joint_names=["a", "b", "c", "d", "e"])),
            ("names", msg(effort_joint_names=ARM[:2])),
            ("length", msg(h=lambda v: list(v)[:-1])),
            ("nonfinite", msg(effort=nan_at(7))),
            ("nonfinite", msg(g=math.inf)),
            ("content", msg(g=9.0)),
            ("content", msg(u=lambda v: [2.0 * x for x in v])),
            ("content", msg(t=lambda v: [x * 1.5 for x in v])),
            ("content", msg(effort=lambda v: [x * 10.0 for x in v])),
            ("content", msg(q=lambda v: [x + 3.0 for x in v])),
            ("future", msg(header_stamp=now_ns + FAR)),
            ("past", msg(start=now_ns - 100 * MS))]


def test_controllers_never_follow_a_bad_reference(rig):
    pc = _node(rig.executor, PendulumControllerNode, "pendulum_controller")
    jc = _joint_controller(rig.executor)
    rig.feeder.open("/reference", ReferenceTrajectory, LATCHED)
    rig.ready()
    for node in (pc, jc):
        rig.clock(node, T0)
    cases = _bad_references(T0)
    for _code, bad in cases:  # one at a time: the latched topic keeps only the newest
        before = [node.guard_reference.rejected_total for node in (pc, jc)]
        rig.send("/reference", bad, lambda: [node.guard_reference.rejected_total
                                             for node in (pc, jc)] == [n + 1 for n in before])
    rig.send("/reference", reference_to_msg(plan("hold_up", hold_time=1.0, model=MODEL),
                                            T0 + 500 * MS, T0),
             lambda: pc.track.received and jc.track.received)
    for node in (pc, jc):
        assert node.track.received == 1
        assert [ref.maneuver for ref, _ in node.track.pending] == ["hold_up"]
        assert node.guard_reference.rejected == counts_of(cases)
    rig.wait_rejected("pendulum_controller", {"/reference content": 6})


def test_simulator_never_applies_a_bad_effort(rig):
    sim = _node(rig.executor, SimNode, "sim", wait_for_controller=False)
    rig.open("/joint_efforts", JointState)
    rig.feeder.record("/encoders", EncoderState)
    rig.ready()

    def answer(t, torque):
        before = sim.commands_applied
        rig.send("/joint_efforts", _effort(t, torque), lambda: sim.commands_applied == before + 1)
        assert rig.executor.spin_until(lambda: sim.awaiting_ns == t + PERIOD)

    assert rig.executor.spin_until(lambda: sim.awaiting_ns == 0)
    good = np.array([1.0, 5.0, -1.0])
    while sim.awaiting_ns < 1100 * MS:  # far enough for a stamp 1 s old to exist
        answer(sim.awaiting_ns, good)
    big = [HUGE / 2] * 3
    cases = [("nonfinite", [math.nan, 1.0, 1.0], ARM), ("nonfinite", [1.0, -math.inf, 1.0], ARM),
             ("names", big[:2], ARM[:2]), ("names", big, ["theta1", "theta2", "elbow"]),
             ("length", big[:2], ARM), ("future", big, ARM), ("past", big, ARM)]
    for code, torque, names in cases:  # the simulator keeps its own time: no rig.run
        t = sim.awaiting_ns
        stamp = {"future": t + FAR, "past": t - 1050 * MS}.get(code, t)
        rig.send_bad(sim.guard, "/joint_efforts", code, _effort(stamp, torque, names))
        answer(t, good)
        np.testing.assert_array_equal(sim.plant.applied_torques, good, err_msg=code)
    assert sim.guard.rejected == counts_of(cases)
    assert sim.commands_applied == sim.guard.accepted
    rig.wait_rejected("sim", {"/joint_efforts names": 2})


#: (node, its input, the message type, a good message stamped t)
FOREIGN_CASES = [
    ("derivator", "/encoders", EncoderState, lambda t: _encoders(t, COUNTS)),
    ("pendulum_controller", "/joint_states", JointState, _js),
    ("joint_controller", "/joint_states", JointState, _js),
    ("joint_controller", "/joint_velocity_setpoint", JointState, _sp),
    ("joint_controller", "/encoders", EncoderState, lambda t: _encoders(t, COUNTS)),
    ("sim", "/joint_efforts", JointState, lambda t: _effort(t, [1.0, 5.0, -1.0])),
]
NODE_CLASSES = {"derivator": DerivatorNode, "pendulum_controller": PendulumControllerNode,
                "joint_controller": JointControllerNode, "sim": SimNode}


@pytest.mark.parametrize("name, topic, kind, good", FOREIGN_CASES,
                         ids=[f"{c[0]} {c[1]}" for c in FOREIGN_CASES])
def test_a_foreign_publisher_stops_the_input_until_it_leaves(rig, name, topic, kind, good):
    """While a second publisher is on a periodic input, even the sender's messages are
    refused as foreign (nothing in a message tells them apart) and the intruder is named
    on /diagnostics; once it has left, the sender's messages are taken again."""
    extra = {"wait_for_controller": False} if name == "sim" else {}
    node = _node(rig.executor, NODE_CLASSES[name], name, **extra)
    raw = next(i for i in vars(node).values()
               if getattr(i, "sub", None) is not None and i.sub.topic_name == topic)
    rig.open(topic, kind)
    rig.ready()
    instants = iter(range(T0, T0 + 10 * PERIOD, PERIOD))

    def send(until):
        t = node.awaiting_ns if name == "sim" else next(instants)
        if name != "sim":
            rig.clock(node, t)
        rig.send(topic, good(t), until)

    if name == "sim":
        assert rig.executor.spin_until(lambda: node.awaiting_ns == 0)
    send(lambda: raw.guard.accepted == 1)
    assert raw.senders.verdict.code == ""

    intruder = rig.rogue.create_publisher(kind, topic, 10)
    assert rig.executor.spin_until(lambda: raw.senders.verdict.code == "foreign")
    gid = next(bytes(i.endpoint_gid).hex() for i in rig.rogue.get_publishers_info_by_topic(topic)
               if i.node_name == "rogue")
    send(lambda: raw.guard.rejected["foreign"] == 1)
    assert raw.guard.accepted == 1
    assert rig.executor.spin_until(lambda: rig.feeder.statuses.get(name, {}).get(
        f"foreign {topic}") == f"/rogue (gid {gid})")

    rig.rogue.destroy_publisher(intruder)
    assert rig.executor.spin_until(lambda: raw.senders.verdict.code == "")
    send(lambda: raw.guard.accepted == 2)
    assert raw.guard.rejected == {"foreign": 1}
    assert rig.executor.spin_until(
        lambda: f"foreign {topic}" not in rig.feeder.statuses.get(name, {}))
