"""The plug-in points of the control laws (core/plugins.py): found by name, checked at
start-up in one line, and a law's failure while it runs told apart from its output."""

from __future__ import annotations

import math

import numpy as np
import pytest
from twokpi.core import plugins
from twokpi.core.joint_control import (
    JointVelocityController,
    RobustVelocityController,
    make_velocity_loop,
)
from twokpi.core.pendulum_control import PendulumController
from twokpi.core.plugins import PENDULUM_LAWS, VELOCITY_LOOPS, LawError


class NoTorque:
    needs_dynamics = False

    def reset(self):
        pass


class RefusesArguments(PendulumController):
    def __init__(self, l_h, g, tau):
        raise ValueError("tau must be\n  two values")


class NoFeedbackState:
    def __init__(self, l_h, g, tau):
        pass

    def update(self, dt, h, v_h, s, ref):
        return np.zeros(3), None

    def reset(self):
        pass


def test_the_built_in_laws_are_entry_points_like_a_users():
    assert "paper" in plugins.names(PENDULUM_LAWS)
    assert {"paper", "robust"} <= set(plugins.names(VELOCITY_LOOPS))
    assert plugins.load(PENDULUM_LAWS, "paper") is PendulumController
    assert plugins.load(VELOCITY_LOOPS, "paper") is JointVelocityController
    assert plugins.load(VELOCITY_LOOPS, "robust") is RobustVelocityController


def test_a_law_is_also_found_as_module_colon_class():
    loop = make_velocity_loop("twokpi.core.joint_control:JointVelocityController",
                              [1.0] * 3, [30.0] * 3, 0.012)
    assert type(loop) is JointVelocityController and loop.control_period == 0.012
    assert plugins.load(PENDULUM_LAWS, "twokpi.core.pendulum_control:PendulumController") \
        is PendulumController
    law = plugins.make(PENDULUM_LAWS, "twokpi.core.pendulum_control:PendulumController",
                       0.5, 9.81, (0.1, 0.2, 0.6))
    assert law.tau == (0.1, 0.2, 0.6) and law.l_h == 0.5


@pytest.mark.parametrize("group, name, message", [
    (PENDULUM_LAWS, "pid", r"^unknown pendulum law 'pid': choose one of paper\b.* \(entry "
                           r"points twokpi\.pendulum_laws\) or give module:Class$"),
    (VELOCITY_LOOPS, "no_such_module:Law",
     r"^velocity loop 'no_such_module:Law' cannot be loaded: ModuleNotFoundError: No module "
     r"named 'no_such_module'$"),
    (VELOCITY_LOOPS, "twokpi.core.joint_control:Nope",
     r"cannot be loaded: AttributeError: .*'Nope'"),
    (VELOCITY_LOOPS, "twokpi.core.joint_control:LOOP_TAU", r"'.*:LOOP_TAU' is not a class$"),
    (VELOCITY_LOOPS, f"{__name__}:NoTorque", r"\(.*NoTorque\) has no method torque: see "
                                             r"docs/extending\.md$"),
])
def test_a_name_that_is_no_law_is_one_line_saying_why(group, name, message):
    with pytest.raises(LawError, match=message) as err:
        plugins.load(group, name)
    assert "\n" not in str(err.value)


def test_a_law_that_cannot_be_made_is_one_line_too():
    with pytest.raises(LawError, match=r"^pendulum law '.*' refused its arguments: "
                                       r"ValueError: tau must be two values$"):
        plugins.make(PENDULUM_LAWS, f"{__name__}:RefusesArguments", 0.5, 9.81, (1, 2, 3))
    with pytest.raises(LawError, match=r"has no attribute xi, zeta: see docs/extending"):
        plugins.make(PENDULUM_LAWS, f"{__name__}:NoFeedbackState", 0.5, 9.81, (1, 2, 3))


def test_run_law_tells_a_failure_from_an_output():
    assert plugins.run_law(lambda: np.ones(3)) == (pytest.approx(np.ones(3)), "")
    out, why = plugins.run_law(lambda: 1.0 / 0.0)
    assert out is None and why == "raised ZeroDivisionError: float division by zero"
    out, why = plugins.run_law(lambda: (np.array([0.0, math.nan, 1.0]), "diag"),
                               output=lambda r: r[0])
    assert out is None and why == "returned values that are not finite: [0.0, nan, 1.0]"
    out, why = plugins.run_law(lambda: (np.zeros(3), "diag"), output=lambda r: r[0])
    assert why == "" and out[1] == "diag"
    out, why = plugins.run_law(lambda: "not numbers")
    assert out is None and why.startswith("raised ValueError")


def test_law_diagnostics_are_optional_and_a_failing_report_is_one_line():
    class Quiet:
        pass

    class Reporting:
        def diagnostics(self):
            return {"mass_estimate": [0.0, 0.1, -0.2]}

    class Broken:
        def diagnostics(self):
            raise RuntimeError("no figures\nhere")

    assert plugins.law_diagnostics(Quiet()) == {}
    assert plugins.law_diagnostics(Reporting()) == {"mass_estimate": [0.0, 0.1, -0.2]}
    assert plugins.law_diagnostics(Broken()) == {
        "diagnostics_error": "raised RuntimeError: no figures here"}
