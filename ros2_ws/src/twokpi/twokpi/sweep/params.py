"""The parameters a sweep case can set: one table, with defaults, units and checks.

A case is a complete dict {name: value} over this table (plus, for the Monte-Carlo,
the per-link factors `mass_links` and `inertia_links`), so that a stored result says
exactly what was run. The plant parameters are errors of the simulated robot against
the controllers' nominal model; the controller parameters are the laws (by the names
the nodes take, core/plugins.py: a user's too), the paper's σ_i (pendulum loop, §5.2
and §6.1) and the joint velocity loop's time constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from twokpi.core import plugins
from twokpi.core.joint_control import LOOP_TAU
from twokpi.core.pendulum_control import PAPER_TAU


class ParameterError(ValueError):
    """A bad parameter name or value given by the user (one line)."""


@dataclass(frozen=True)
class Parameter:
    name: str
    kind: type  # float, int or str
    default: object
    help: str
    minimum: float | None = None  # inclusive
    positive: bool = False  # strictly above 0
    law: str | None = None  # a law's name: its plug-in group (core/plugins.py)

    def parse(self, text: str):
        """The value of `text` for this parameter, checked (ParameterError if bad)."""
        if self.law is not None:
            try:  # loaded here, so that a bad name stops the sweep before it starts
                plugins.load(self.law, text)
            except plugins.LawError as err:
                raise ParameterError(f"{self.name}={text}: {err}") from None
            return text
        try:
            value = self.kind(text)
        except ValueError:
            what = "an integer" if self.kind is int else "a number"
            raise ParameterError(f"{self.name}={text}: not {what}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise ParameterError(f"{self.name}={text}: not a finite number")
        if self.positive and value <= 0:
            raise ParameterError(f"{self.name}={text}: must be > 0")
        if self.minimum is not None and value < self.minimum:
            raise ParameterError(f"{self.name}={text}: must be >= {self.minimum:g}")
        return value


PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    Parameter("mass", float, 1.0, "mass of every manipulator link, times this factor",
              positive=True),
    Parameter("inertia", float, 1.0, "inertia of every manipulator link, times this factor",
              minimum=0.0),
    Parameter("friction", float, 0.0, "viscous friction on the actuated joints, N·m·s/rad",
              minimum=0.0),
    Parameter("noise_counts", float, 0.0, "encoder noise σ, in counts of the arm encoders",
              minimum=0.0),
    Parameter("latency_ms", float, 0.0, "sensor-to-torque latency, ms (whole physics steps)",
              minimum=0.0),
    Parameter("tilt_deg", float, 0.0, "initial tilt of the pendulum from hanging, degrees",
              minimum=0.0),
    Parameter("tilt_azimuth", float, 0.0,
              "direction of that tilt, rad from +x (the swing plane) towards +y"),
    Parameter("pendulum_law", str, "paper", "the pendulum law, by name (the pendulum "
              "controller's law)", law=plugins.PENDULUM_LAWS),
    Parameter("sigma1", float, PAPER_TAU[0], "σ1 of the pendulum loop (paper §6.1), s",
              positive=True),
    Parameter("sigma2", float, PAPER_TAU[1], "σ2 of the pendulum loop (paper §6.1), s",
              positive=True),
    Parameter("sigma3", float, PAPER_TAU[2], "σ3 of the pendulum loop (paper §6.1), s",
              positive=True),
    Parameter("loop_tau", float, LOOP_TAU,
              "time constant of the joint velocity loop (paper §6.1), s", positive=True),
    Parameter("velocity_loop", str, "paper", "the joint velocity loop, by name (the joint "
              "controller's velocity_loop)", law=plugins.VELOCITY_LOOPS),
    Parameter("hold", float, 3.0, "time held upright in up_hold_down (paper: 3 s), s",
              positive=True),
    Parameter("t_after", float, 1.0, "rest after the manoeuvre before the end, s",
              minimum=0.0),
    Parameter("seed", int, 2024, "seed of the plant's encoder noise", minimum=0),
)}


def defaults() -> dict:
    """Every parameter at its default (the paper's controller, the nominal robot)."""
    return {name: p.default for name, p in PARAMETERS.items()}


def parameter(name: str) -> Parameter:
    try:
        return PARAMETERS[name]
    except KeyError:
        raise ParameterError(f"unknown parameter {name!r}: choose one of "
                             f"{', '.join(PARAMETERS)}") from None


def parse_assignment(text: str) -> tuple[str, str]:
    """'NAME=VALUE' → (NAME, VALUE), NAME checked against the table."""
    name, sep, value = text.partition("=")
    if not sep or not value:
        raise ParameterError(f"{text!r}: expected PARAM=VALUE")
    parameter(name.strip())
    return name.strip(), value.strip()


def parse_set(items: list[str]) -> dict:
    """--set PARAM=VALUE ... → {name: value}, each name once."""
    out: dict = {}
    for item in items:
        name, text = parse_assignment(item)
        if name in out:
            raise ParameterError(f"{name} is set twice")
        out[name] = parameter(name).parse(text)
    return out


def parse_vary(items: list[str]) -> dict[str, list]:
    """--vary PARAM=v1,v2,... ... → {name: [values]} in the order given."""
    out: dict[str, list] = {}
    for item in items:
        name, text = parse_assignment(item)
        if name in out:
            raise ParameterError(f"{name} is varied twice")
        values = [parameter(name).parse(v.strip()) for v in text.split(",")]
        if len(set(values)) != len(values):
            raise ParameterError(f"{item}: a value is repeated")
        out[name] = values
    return out


def format_value(value) -> str:
    """The value as it appears in a case id: short, and exact (it must round-trip)."""
    if isinstance(value, float):
        short = f"{value:g}"
        return short if float(short) == value else repr(value)
    return str(value)
