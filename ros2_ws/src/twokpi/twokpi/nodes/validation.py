"""Input checks shared by the nodes: a bad message is rejected and counted, never used.

A JointState input must name exactly the expected joints (any order), carry one
finite value per joint in the field that matters, and be stamped neither in the
future nor too far in the past of the receiving node's sim time.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from twokpi.nodes.convert import stamp_to_ns

# Stamps are measurement instants; the receiving node's /clock may lag a few of them.
FUTURE_TOLERANCE_NS = 20_000_000
DEFAULT_MAX_AGE_NS = 1_000_000_000


def check_joint_array(msg: JointState, expected: list[str], field: str,
                      now_ns: int | None, max_age_ns: int = DEFAULT_MAX_AGE_NS
                      ) -> tuple[np.ndarray | None, str, str]:
    """The `field` values of `msg` in `expected` order, or None with a reason code and text.

    Reason codes: names, length, nonfinite, future, past.
    """
    names = list(msg.name)
    if sorted(names) != sorted(expected) or len(set(names)) != len(names):
        return None, "names", f"joint names {names} are not {expected}"
    values = np.asarray(getattr(msg, field), dtype=float)
    if values.shape != (len(names),):
        return None, "length", f"{field} has {values.size} values for {len(names)} joints"
    if not np.all(np.isfinite(values)):
        return None, "nonfinite", f"{field} is not finite: {values.tolist()}"
    if now_ns is not None:
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp > now_ns + FUTURE_TOLERANCE_NS:
            return None, "future", f"stamp {stamp / 1e9:.6f} s is in the future (now {now_ns / 1e9:.6f} s)"
        if stamp < now_ns - max_age_ns:
            return None, "past", f"stamp {stamp / 1e9:.6f} s is older than {max_age_ns / 1e9:g} s"
    order = [names.index(n) for n in expected]
    return values[order], "", ""


class InputGuard:
    """Checks one input topic of a node; counts and logs what it rejects."""

    def __init__(self, node: Node, topic: str, expected: list[str], field: str,
                 max_age_ns: int = DEFAULT_MAX_AGE_NS):
        self.node = node
        self.topic = topic
        self.expected = list(expected)
        self.field = field
        self.max_age_ns = max_age_ns
        self.accepted = 0
        self.rejected: Counter[str] = Counter()

    def check(self, msg: JointState, now_ns: int | None) -> np.ndarray | None:
        values, code, why = check_joint_array(
            msg, self.expected, self.field, now_ns, self.max_age_ns)
        if values is None:
            self.rejected[code] += 1
            self.node.get_logger().error(
                f"rejected a message on {self.topic}: {why}", throttle_duration_sec=2.0)
            return None
        self.accepted += 1
        return values

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())
