"""Whether a periodic stream is sent by its one sender: the decision, from the ROS graph.

Each periodic stream of the chain has one publisher, a known node (nodes/validation.py,
SENDERS). A consumer takes a sample only while the topic's publishers are exactly that
node: DDS delivers no sample of a writer before the reader has matched it, so a sample
taken while the reader's matched-publisher count is 1 and the graph names that one
publisher the sender comes from the sender. Jazzy's rclpy gives no publisher id per
message; this needs none, and nothing is written into the messages for it.

The graph names a publisher once its node's discovery information has arrived, which
can trail the DDS match by some milliseconds: until then the topic is "unconfirmed"
(its samples are refused, nothing is reported); a publisher the graph names as another
node is "foreign" (refused, counted, reported by name and GID).

Publishers named as the sender are all taken: a sender killed and started again has a
new writer beside its dead one, which DDS keeps matched until the old participant's
lease runs out (20 s by default). A second node started under the sender's very name
is thus not told apart, as no name-based check could.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

#: The node name rmw gives an endpoint whose node it has not heard of yet.
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"


@dataclass(frozen=True)
class Publisher:
    """One publisher of a topic as the ROS graph lists it."""

    node: str
    namespace: str
    gid: str  # the endpoint's GID, hexadecimal

    @property
    def full_name(self) -> str:
        return f"{self.namespace.rstrip('/')}/{self.node}"

    def __str__(self) -> str:
        return f"{self.full_name} (gid {self.gid})"


@dataclass(frozen=True)
class Verdict:
    """"" (take the samples), "unconfirmed" or "foreign", with why and whom."""

    code: str
    why: str
    intruders: tuple[Publisher, ...] = ()


TRUSTED = Verdict("", "")


def judge(sender: str, matched: int, publishers: Sequence[Publisher]) -> Verdict:
    """The verdict on a topic whose one publisher must be the node `sender` ("/sim"),
    given the reader's matched-publisher count and the graph's list of publishers."""
    known = [p for p in publishers if p.node != UNKNOWN_NODE]
    others = tuple(p for p in known if p.full_name != sender)
    if others:
        return Verdict("foreign", f"published by {', '.join(map(str, others))}, "
                                  f"not only by {sender}", others)
    if len(known) < len(publishers) or matched > len(publishers):
        return Verdict("unconfirmed", "a publisher the ROS graph has not named yet")
    if not known:
        return Verdict("unconfirmed", f"{sender} is not on the ROS graph")
    return TRUSTED
