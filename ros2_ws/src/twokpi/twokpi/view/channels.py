"""What the live view serves, without ROS or the server: channels, demand, latched data.

A ROS topic becomes one Foxglove channel: schema encoding `ros2msg` with the complete
message definition (`twokpi.bag.msgdef`, as in our bags, so that the project's own
messages decode in Foxglove too) and message encoding `cdr` (the bytes as they came off
DDS). A topic is latched when every publisher offers transient-local durability
(/robot_description, /tf_static, /reference): its last messages are kept and sent to
each client that subscribes, and to it alone, as a late ROS subscriber would get them.

The server reports subscriptions from its own thread; `Demand` and `Latched` are the
thread-safe hand-over to the node, which alone touches ROS.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from twokpi.bag.msgdef import MessageDefinitions, canonical_type
from twokpi.bag.qos import QosProfile

SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"


@dataclass(frozen=True)
class ChannelSpec:
    """One Foxglove channel for one ROS topic."""

    topic: str
    schema_name: str  # pkg/msg/Type, the name Foxglove looks up
    schema: bytes  # the complete ros2msg definition
    latched_depth: int  # messages kept for new subscribers (0: a plain stream)


def latched_depth(offers: Sequence[QosProfile]) -> int:
    """How many messages a late subscriber gets: the deepest transient-local history,
    when every publisher is transient-local (a volatile one would not replay any)."""
    if not offers or any(o.durability != "transient_local" for o in offers):
        return 0
    return max(max(o.depth, 1) for o in offers)


def channel_spec(topic: str, type_name: str, offers: Sequence[QosProfile],
                 definitions: MessageDefinitions) -> ChannelSpec:
    """The channel of `topic`; BagError when the type's definition is not installed."""
    name = canonical_type(type_name)
    return ChannelSpec(topic, name, definitions.full_text(name).encode("utf-8"),
                       latched_depth(offers))


class Demand:
    """Which clients want which topic, and each change of it in order (the node subscribes
    to the ROS topic only while someone watches, and hands each new watcher of a latched
    topic its kept messages)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._clients: dict[str, set[int]] = {}
        self._changes: list[tuple[str, int, bool]] = []

    def subscribe(self, topic: str, client: int) -> None:
        """A client subscribed (server thread)."""
        with self._lock:
            self._clients.setdefault(topic, set()).add(client)
            self._changes.append((topic, client, True))

    def unsubscribe(self, topic: str, client: int) -> None:
        """A client unsubscribed or left (server thread)."""
        with self._lock:
            self._clients.get(topic, set()).discard(client)
            self._changes.append((topic, client, False))

    def watched(self, topic: str) -> bool:
        with self._lock:
            return bool(self._clients.get(topic))

    def changes(self) -> list[tuple[str, int, bool]]:
        """Since the last call, oldest first (node thread): (topic, client, True) for each
        subscription, (topic, client, False) for each unsubscription."""
        with self._lock:
            out, self._changes = self._changes, []
            return out


class Latched:
    """The last messages of each latched topic, kept to be sent to new subscribers."""

    def __init__(self):
        self._lock = threading.Lock()
        self._kept: dict[str, deque] = {}

    def add_topic(self, topic: str, depth: int) -> None:
        with self._lock:
            self._kept.setdefault(topic, deque(maxlen=depth))

    def is_latched(self, topic: str) -> bool:
        with self._lock:
            return topic in self._kept

    def keep(self, topic: str, log_time: int, data: bytes) -> bool:
        """Keep the message if `topic` is latched; whether it is."""
        with self._lock:
            kept = self._kept.get(topic)
            if kept is not None:
                kept.append((log_time, data))
            return kept is not None

    def kept(self, topic: str) -> list[tuple[int, bytes]]:
        """(log time, CDR bytes) of the kept messages, oldest first."""
        with self._lock:
            return list(self._kept.get(topic, ()))
