"""A minimal Foxglove WebSocket client (the public ws-protocol), on `websockets`.

The protocol has two names, "foxglove.sdk.v1" (foxglove-sdk's) and
"foxglove.websocket.v1" (the published specification's): the same messages; the
client offers the one it is given. JSON text frames
carry serverInfo, advertise and status; binary frames start with an opcode: 0x01
message data (subscription id u32 LE, log time u64 LE, payload), 0x02 time (u64 LE).

foxglove-sdk 0.30 sends a channel's advertise before it can take subscriptions to it
(connected_client.rs, advertise_channels: the message is queued, then the channel is
entered in the client's map), so a client that subscribes at once may be told "Unknown
channel ID". The client here then subscribes again, as a robust client must.
"""

from __future__ import annotations

import json
import re
import socket
import struct
import time
from dataclasses import dataclass, field

from websockets.sync.client import ClientConnection, connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 0x01, 0x02


@dataclass
class Received:
    channels: dict[str, dict] = field(default_factory=dict)  # topic -> advertised channel
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)
    statuses: list[dict] = field(default_factory=list)


class FoxClient:
    """One connection, as a context manager; `pump` reads frames into `received`."""

    def __init__(self, url: str, timeout: float = 30.0, subprotocol: str = SUBPROTOCOL):
        deadline = time.monotonic() + timeout
        while True:
            try:
                # No proxy, no compression: a plain local connection, as Foxglove's. No
                # flow control (max_queue): this client reads only in `pump`, and a
                # connection whose queue had filled meanwhile stopped reading, so that
                # it missed the server's closing frame and waited out its 10 s timeout.
                self.ws: ClientConnection = connect(
                    url, subprotocols=[subprotocol], proxy=None, compression=None,
                    open_timeout=5, max_size=None, max_queue=None)
                break
            except (ConnectionRefusedError, OSError):
                # The server is started by another process: retry until it listens.
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        self.received = Received()
        self._topics_by_sub: dict[int, str] = {}
        self._next_sub = 1
        self.retried: list[str] = []  # topics subscribed again (see the module docstring)

    def pump(self, until, timeout: float = 30.0) -> bool:
        """Read frames until `until(received)` is true (True) or `timeout` s (False)."""
        deadline = time.monotonic() + timeout
        while not until(self.received):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            try:
                # Short waits, so that a condition set by another thread is seen soon.
                frame = self.ws.recv(timeout=min(remaining, 0.2))
            except TimeoutError:
                continue
            self._handle(frame)
        return True

    def _handle(self, frame) -> None:
        r = self.received
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "advertise":
                r.channels.update({c["topic"]: c for c in msg["channels"]})
            elif msg["op"] == "status":
                r.statuses.append(msg)
                self._retry(msg.get("message", ""))
            return
        if frame[0] == MESSAGE_DATA:
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            r.messages.setdefault(self._topics_by_sub[sub], []).append((log_time, frame[13:]))
        elif frame[0] == TIME:
            r.times.append(struct.unpack_from("<Q", frame, 1)[0])

    def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics:
            sub, self._next_sub = self._next_sub, self._next_sub + 1
            self._topics_by_sub[sub] = topic
            subs.append({"id": sub, "channelId": self.received.channels[topic]["id"]})
        self.send_json({"op": "subscribe", "subscriptions": subs})

    def _retry(self, status: str) -> None:
        """Subscribe again to an advertised channel the server did not know yet."""
        match = re.fullmatch(r"Unknown channel ID: (\d+)", status)
        wanted = set(self._topics_by_sub.values())
        for topic, channel in self.received.channels.items():
            if match and channel["id"] == int(match.group(1)) and topic in wanted:
                self.retried.append(topic)
                self.subscribe(topic)

    def send_json(self, msg: dict) -> None:
        self.ws.send(json.dumps(msg))

    def abort(self) -> None:
        """Drop the TCP connection with no closing handshake (a client that vanishes)."""
        self.ws.socket.shutdown(socket.SHUT_RDWR)
        self.ws.socket.close()

    def __enter__(self) -> FoxClient:
        self.ws.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.ws.__exit__(*exc)
