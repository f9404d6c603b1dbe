"""twokpi-view: the running graph served to Foxglove over its WebSocket protocol.

Every topic with a publisher is advertised as a channel (`twokpi.view.channels`: the
full ros2msg definition, CDR payloads). A topic is subscribed on the ROS side only while
a Foxglove client watches it, except /clock (the server's time, broadcast to every
client) and the latched topics, whose last messages are kept and sent to each client
that subscribes. Messages are forwarded as the serialized bytes DDS delivered, never
deserialized, stamped with the sim time of their arrival (`ArrivalClock`).

Like the recorder, the subscriptions live on an inner node that no executor spins: a
steady timer takes whatever has arrived every `poll_period`, so the view costs one
executor cycle per batch, not per message. The WebSocket server (foxglove-sdk, its own
threads, behind `view/relay.py`, which lets in clients of either protocol name) reports
subscriptions through `Demand`; a client that sends garbage, asks for
channels that do not exist or vanishes is the SDK's business and never reaches ROS.
The view is a process of its own, off the graph's control path.
"""

from __future__ import annotations

import time

import foxglove
from foxglove.websocket import Capability
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile

from twokpi.bag.errors import BagError
from twokpi.bag.msgdef import MessageDefinitions
from twokpi.bag.qos import request_for_offers
from twokpi.bag.stamping import CLOCK_TOPIC, ArrivalClock, Sample
from twokpi.nodes.bag_ros import from_rclpy, message_class, to_rclpy
from twokpi.nodes.recorder import Taker, is_hidden
from twokpi.nodes.runner import ConfigError, parse_node_args, spin_node
from twokpi.view import DEFAULT_HOST, DEFAULT_PORT, tcp_port
from twokpi.view.channels import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    ChannelSpec,
    Demand,
    Latched,
    channel_spec,
)
from twokpi.view.relay import Relay


class _Listener:
    """foxglove.websocket.ServerListener: subscriptions into `Demand` (server thread)."""

    def __init__(self, demand: Demand):
        self.demand = demand

    def on_subscribe(self, client, channel) -> None:
        self.demand.subscribe(channel.topic, client.id)

    def on_unsubscribe(self, client, channel) -> None:
        self.demand.unsubscribe(channel.topic, client.id)


class View(Node):
    """Serves the graph on ws://host:port; see the module docstring."""

    def __init__(self, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 queue_depth: int = 100, poll_period: float = 0.02,
                 discovery_period: float = 0.5, node_name: str = "view", **node_kwargs):
        node_kwargs.setdefault("start_parameter_services", False)
        super().__init__(node_name, **node_kwargs)
        self._depth = queue_depth
        self._inner = Node(f"{node_name}_subscriptions", context=self.context,
                           start_parameter_services=False, enable_rosout=False)
        self._definitions = MessageDefinitions()
        self._fox = foxglove.Context()
        self._channels: dict[str, foxglove.Channel] = {}
        self._subscribe_as: dict[str, tuple[type, QoSProfile]] = {}
        self._takers: dict[str, Taker] = {}
        self._refused: set[str] = set()
        self._demand = Demand()
        self._latched = Latched()
        #: The clients of each latched topic that have had its kept messages: its new
        #: messages go to them alone (a broadcast would also reach a client the server has
        #: just subscribed, which the next poll hands the kept messages: twice).
        self._handed: dict[str, set[int]] = {}
        self._arrival = ArrivalClock(sim_time=True)
        self._sent_time: int | None = None
        try:
            # The SDK on a loopback port of its own, behind the relay (view/relay.py),
            # which speaks both names of the protocol on the user's address.
            self.server = foxglove.start_server(
                name="twokpi", host="127.0.0.1", port=0, capabilities=[Capability.Time],
                server_listener=_Listener(self._demand), context=self._fox)
        except Exception as exc:  # the SDK's own error types
            raise ConfigError(f"cannot start the Foxglove server: {exc}") from None
        try:
            self._relay = Relay(host, port, f"ws://127.0.0.1:{self.server.port}")
        except OSError as exc:
            self.server.stop()
            raise ConfigError(f"cannot serve on {host}:{port}: {exc}") from None
        self.url = f"ws://{host}:{self._relay.port}"
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(poll_period, self.poll, clock=steady)
        self._discovery = self.create_timer(discovery_period, self.discover, clock=steady)
        self.get_logger().info(f"serving {self.url} (Foxglove: Open connection, "
                               "Foxglove WebSocket)")
        self.discover()

    def discover(self) -> None:
        """Advertise every topic that has appeared with a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._channels or topic in self._refused or is_hidden(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            offers = [from_rclpy(info.qos_profile) for info in publishers]
            try:
                spec = channel_spec(topic, types[0], offers, self._definitions)
                cls = message_class(types[0])
            except BagError as exc:
                self._refused.add(topic)
                self.get_logger().warning(f"not serving {topic}: {exc}")
                continue
            self._advertise(spec, cls, to_rclpy(request_for_offers(offers, self._depth)))

    def _advertise(self, spec: ChannelSpec, cls: type, qos: QoSProfile) -> None:
        schema = foxglove.Schema(name=spec.schema_name, encoding=SCHEMA_ENCODING,
                                 data=spec.schema)
        self._channels[spec.topic] = foxglove.Channel(
            spec.topic, schema=schema, message_encoding=MESSAGE_ENCODING, context=self._fox)
        self._subscribe_as[spec.topic] = (cls, qos)
        if spec.latched_depth:
            self._latched.add_topic(spec.topic, spec.latched_depth)
        if spec.latched_depth or spec.topic == CLOCK_TOPIC:
            self._take(spec.topic)

    def _always_taken(self, topic: str) -> bool:
        return topic == CLOCK_TOPIC or self._latched.is_latched(topic)

    def _take(self, topic: str) -> None:
        if topic not in self._takers:
            cls, qos = self._subscribe_as[topic]
            self._takers[topic] = Taker(self._inner, topic, cls, qos, record=True)

    def _follow_demand(self) -> None:
        for topic, client, subscribed in self._demand.changes():
            if topic not in self._channels:
                continue
            if subscribed:
                self._take(topic)
                if self._latched.is_latched(topic):
                    # Each client of the server is a sink of its own, by the client's id.
                    for log_time, data in self._latched.kept(topic):
                        self._channels[topic].log(data, log_time=log_time, sink_id=client)
                    self._handed.setdefault(topic, set()).add(client)
                continue
            self._handed.get(topic, set()).discard(client)
            if not self._always_taken(topic) and not self._demand.watched(topic):
                taker = self._takers.pop(topic, None)
                if taker is not None:
                    self._inner.destroy_subscription(taker.subscription)

    def poll(self) -> int:
        """Forward everything that has arrived; returns the messages forwarded."""
        self._follow_demand()
        samples: list[Sample] = []
        for topic, taker in self._takers.items():
            if topic != CLOCK_TOPIC:
                taker.take(samples)
        # /clock last: every message of the batch arrived before its newest sample.
        if CLOCK_TOPIC in self._takers:
            self._takers[CLOCK_TOPIC].take(samples)
        # Before the first /clock of a graph on sim time, its time is 0, as a node clock
        # under use_sim_time reads (the recorder's log times too); wall time only for a
        # graph without /clock (a replay with --no-clock).
        fallback = 0 if self._inner.count_publishers(CLOCK_TOPIC) else time.time_ns()
        forwarded = 0
        for log_time, sample in self._arrival.stamp(samples, fallback):
            if self._latched.keep(sample.topic, log_time, sample.data):
                for client in self._handed.get(sample.topic, ()):
                    self._channels[sample.topic].log(sample.data, log_time=log_time,
                                                     sink_id=client)
                    forwarded += 1
            elif self._demand.watched(sample.topic):
                self._channels[sample.topic].log(sample.data, log_time=log_time)
                forwarded += 1
        now = self._arrival.sim_now
        if now is not None and now != self._sent_time:
            self._sent_time = now
            self.server.broadcast_time(now)
        return forwarded

    def close(self) -> None:
        self._timer.cancel()
        self._discovery.cancel()
        self._relay.stop()
        self.server.stop()
        self._inner.destroy_node()


def _arguments(parser) -> None:
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help=f"address to listen on (default {DEFAULT_HOST}, this machine "
                             "only; 0.0.0.0 serves every interface)")
    parser.add_argument("--port", type=tcp_port, default=DEFAULT_PORT,
                        help=f"TCP port (default {DEFAULT_PORT}, Foxglove's)")


def main(argv=None) -> int:
    args, rclpy_args = parse_node_args(
        "twokpi-view", "view",
        "Serve the running graph to Foxglove (WebSocket protocol): every topic, with /clock "
        "as the time. In Foxglove: Open connection, Foxglove WebSocket, "
        f"ws://{DEFAULT_HOST}:{DEFAULT_PORT}; then import the layout "
        "ros2_ws/src/twokpi_bringup/foxglove/twokpi-layout.json.", argv, _arguments)
    return spin_node(lambda ctx: View(host=args.host, port=args.port, context=ctx), rclpy_args)


if __name__ == "__main__":  # `python -m twokpi.nodes.view`, as twokpi-replay --view starts it
    raise SystemExit(main())
