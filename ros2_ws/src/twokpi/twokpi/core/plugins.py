"""The control laws a user can replace, found by name (docs/extending.md).

Two plug-in points, each a Python entry-point group: the pendulum loop of paper §5.2
(PENDULUM_LAWS, the pendulum controller's `law`) and the joint velocity loop of §5
(VELOCITY_LOOPS, the joint controller's `velocity_loop`). A law is named either by its
entry point in the group (the project's own, "paper" and "robust", are registered the
same way, in twokpi's setup.py) or as `module:Class`. Whatever is wrong with a name
(unknown, not importable, not a class, missing a method of the interface, a constructor
that refuses the core's arguments) is a LawError of one line, raised where the law is
made, at start-up; a law that fails while it runs is `run_law`'s to report.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

import numpy as np

PENDULUM_LAWS = "twokpi.pendulum_laws"
VELOCITY_LOOPS = "twokpi.velocity_loops"


@dataclass(frozen=True)
class Interface:
    """What the core calls on a law: `methods` of the class, `attributes` of an instance."""

    what: str  # how the law is named in messages
    methods: tuple[str, ...]
    attributes: tuple[str, ...]


INTERFACES = {
    PENDULUM_LAWS: Interface("pendulum law", ("update", "reset"), ("xi", "zeta")),
    VELOCITY_LOOPS: Interface("velocity loop", ("torque", "reset"), ("needs_dynamics",)),
}


class LawError(ValueError):
    """A law that cannot be used, said in one line (unknown name, bad class)."""


def names(group: str) -> list[str]:
    """The registered names of `group`, sorted."""
    return sorted({ep.name for ep in entry_points(group=group)})


def load(group: str, name: str) -> type:
    """The class registered as `name` in `group`, or named `module:Class`; checked to
    have the interface's methods."""
    what = INTERFACES[group].what
    if ":" in name:
        module, _, qualname = name.partition(":")
        try:
            obj = importlib.import_module(module)
            for part in qualname.split("."):
                obj = getattr(obj, part)
        except Exception as exc:  # noqa: BLE001 (any import failure is the user's to read)
            raise LawError(f"{what} {name!r} cannot be loaded: {_one_line(exc)}") from None
    else:
        found = {ep.value: ep for ep in entry_points(group=group) if ep.name == name}
        if not found:
            raise LawError(f"unknown {what} {name!r}: choose one of "
                           f"{', '.join(names(group))} (entry points {group}) or give "
                           "module:Class")
        if len(found) > 1:
            raise LawError(f"{what} {name!r} is registered twice in {group}: "
                           f"{', '.join(sorted(found))}")
        try:
            obj = next(iter(found.values())).load()
        except Exception as exc:  # noqa: BLE001
            raise LawError(f"{what} {name!r} cannot be loaded: {_one_line(exc)}") from None
    if not isinstance(obj, type):
        raise LawError(f"{what} {name!r} is not a class")
    missing = [m for m in INTERFACES[group].methods if not callable(getattr(obj, m, None))]
    if missing:
        raise LawError(f"{what} {name!r} ({obj.__module__}.{obj.__qualname__}) has no "
                       f"method {', '.join(missing)}: see docs/extending.md")
    return obj


def make(group: str, name: str, *args, **kwargs):
    """An instance of the law `name` of `group`, made with the core's arguments."""
    cls = load(group, name)
    interface = INTERFACES[group]
    try:
        law = cls(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 (the user's constructor, reported in one line)
        raise LawError(f"{interface.what} {name!r} refused its arguments: "
                       f"{_one_line(exc)}") from None
    missing = [a for a in interface.attributes if not hasattr(law, a)]
    if missing:
        raise LawError(f"{interface.what} {name!r} has no attribute {', '.join(missing)}: "
                       "see docs/extending.md")
    return law


def run_law(call: Callable[[], Any], output: Callable[[Any], Any] = lambda r: r
            ) -> tuple[Any, str]:
    """(result, "") of `call()`, or (None, why) if it raised or its `output` (the numbers
    the law hands on) is not all finite: the law failed, and nothing of it is used."""
    try:
        result = call()
        values = np.asarray(output(result), dtype=float)
    except Exception as exc:  # noqa: BLE001 (any failure of the law stops the arm)
        return None, f"raised {_one_line(exc)}"
    if not np.all(np.isfinite(values)):
        return None, f"returned values that are not finite: {values.tolist()}"
    return result, ""


def law_diagnostics(law) -> dict:
    """The figures a law reports for /diagnostics: its optional `diagnostics()`, {} for a
    law without one. A call that raises gives {"diagnostics_error": why}: a figure that
    cannot be had never stops the controller that reports it."""
    report = getattr(law, "diagnostics", None)
    if report is None:
        return {}
    try:
        return dict(report())
    except Exception as exc:  # noqa: BLE001 (the user's method, reported in one line)
        return {"diagnostics_error": f"raised {_one_line(exc)}"}


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__

