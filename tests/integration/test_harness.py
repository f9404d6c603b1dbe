"""The control stack against the pybullet plant, no ROS (harness/closed_loop.py; the
swing damper after a fall: harness/fall_recovery.py).

Paper parameters (§6.1): derivator 4 ms, controllers every 12 ms, 66 ms velocity loop,
σ = 150, 225, 675 ms. Fig. 3: swing up, 3 s upright, swing down.
"""

import math

import numpy as np
import pytest
from plans import swing_up, up_hold_down  # noqa: F401 (fixtures)
from twokpi.core.damping import SPEED_SHARE
from twokpi.core.model import load_robot_model
from twokpi.core.safety import HANDOVER_AMPLITUDE
from twokpi.harness.closed_loop import run_maneuver
from twokpi.harness.fall_recovery import recover_from_fall

FIVE_DEG = np.radians(5.0)
MODEL = load_robot_model()


def assert_success(summary):
    assert summary["success"], summary  # the judge: within 2° of upright in the hold, ...
    assert summary["max_angle_from_up_in_hold_deg"] < 2.0
    assert summary["max_angle_from_down_at_end_deg"] < 2.0  # ... and of hanging at the end


@pytest.mark.parametrize("velocity_loop", ["paper", "robust"])
def test_up_hold_down_nominal(up_hold_down, velocity_loop):
    s = run_maneuver(up_hold_down, velocity_loop=velocity_loop).summary()
    assert_success(s)
    # measured, paper / robust: 12 / 11 mm swing-up, 13 / 12 mm hold, 5 / 6.5 mm
    # swing-down, 0.5 / 0.4° hold, 0.02° end
    assert s["max_position_error"]["swing_up"] < 0.02
    assert s["max_position_error"]["swing_down"] < 0.012
    assert s["final_angle_from_down_deg"] < 0.2


@pytest.mark.parametrize("tilt, offset", [
    ((FIVE_DEG, 0.0), (0.02, 0.0, 0.0)),   # in the vertical plane of the swing
    ((0.0, FIVE_DEG), (0.0, 0.02, 0.0)),   # out of it
])
def test_up_hold_down_from_an_offset_start(up_hold_down, tilt, offset):
    s = run_maneuver(up_hold_down, initial_tilt=tilt, initial_arm_offset=offset).summary()
    assert_success(s)
    # measured: 31 / 25 mm in the swing-up (from 50 mm at the start), ≤ 10 mm down
    assert s["max_position_error"]["swing_up"] < 0.045
    assert s["max_position_error"]["swing_down"] < 0.02


# Manipulator masses scaled in the plant only (the controllers keep the nominal model).
# The paper's loop, swept: upright within 2° over the last 0.5 s of a 1 s rest after the
# swing-up from 0.75 to 1.45 (fails at 0.7: 2.2°, and 1.5: 2.3°); |H − H^r| grows about
# 6 cm per 10 % of mass error, from the proportional loop's static velocity error under
# the unmodelled weight.
@pytest.mark.parametrize("mass_scale", [0.75, 1.45])
def test_swing_up_with_a_wrong_manipulator_mass(swing_up, mass_scale):
    log = run_maneuver(swing_up, plant_kwargs={"mass_scale": mass_scale}, t_after=1.0,
                       velocity_loop="paper")
    assert log.summary()["finite"]
    assert log.t[-1] > swing_up.duration + 0.9
    late = log.t > log.t[-1] - 0.5
    assert np.degrees(np.max(log.angle_from_up[late])) < 2.0


# The robust loop re-estimates the masses (docs/robustness.md): the whole of Fig. 3 holds
# at ±30 % where the paper's loop leans 7-8° in the hold (measured: robust 0.6° / 0.2°,
# swing-up 14 / 10 mm; paper 7.2° / 8.3°, 194 / 161 mm).
@pytest.mark.parametrize("mass_scale", [0.7, 1.3])
def test_robust_loop_holds_up_hold_down_with_a_wrong_manipulator_mass(up_hold_down,
                                                                       mass_scale):
    kwargs = {"plant_kwargs": {"mass_scale": mass_scale}}
    robust = run_maneuver(up_hold_down, velocity_loop="robust", **kwargs).summary()
    assert_success(robust)
    assert robust["max_position_error"]["swing_up"] < 0.03
    paper = run_maneuver(up_hold_down, velocity_loop="paper", **kwargs).summary()
    assert paper["max_angle_from_up_in_hold_deg"] > 2.0  # what the robust loop is for
    assert not paper["success"]


@pytest.mark.parametrize("direction_deg, fall_time, latency", [
    (225, 1.1, 0.008), (270, 1.1, 0.008), (315, 0.9, 0.008),
    (270, 0.3, 0.008), (270, 0.3, 0.012), (270, 1.0, 0.012)])
def test_a_pendulum_fallen_from_upright_is_damped_the_arm_within_its_speed_share(
        direction_deg, fall_time, latency):
    """Falls whose damping drove the arm into a singular pose through the manoeuvres'
    inverse (d = 0.01 m): 18 to 31 rad/s asked, 14 to 18 rad/s reached with a cap at
    9 rad/s, the set-points flipping every instant (the first three), and falls whose
    damping took the arm where the yaw or elbow joint moves a small inertia, where the
    velocity loop's gains of the rest pose diverge: 21, 39 and 46 rad/s before those
    gains were capped (docs/faults.md). With the damper's own inverse and the capped
    gains: peaks 6.2 to 7.7 rad/s (the bound, 60 % of the 15 rad/s limits, is 9), about
    1° of swing left after 4 s."""
    out = recover_from_fall(math.radians(direction_deg), fall_time, command_latency=latency)
    assert (out.peak_setpoint <= SPEED_SHARE * MODEL.velocity_limit[:3] + 1e-9).all()
    # the loop's lag may carry the arm past its set-point: a tenth of the bound allowed
    assert (out.peak_speed < 1.1 * SPEED_SHARE * MODEL.velocity_limit[:3]).all(), out
    assert out.final_amplitude < HANDOVER_AMPLITUDE, out
