# Copyright 2026 The safe_linkage Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
``safe-linkage run --foxglove [HOST:PORT]``: the live suite in Foxglove, with no bridge.

A node subscribes (raw CDR) to every topic of the graph as it appears, with QoS matched to
the publishers as the recorder does, and logs each message unchanged to a channel of
Foxglove's own WebSocket server (the ``foxglove-sdk`` package): ``ros2msg`` schemas,
``cdr`` messages, the way foxglove_bridge serves them, so Foxglove decodes them alike.
The last message of every latched topic (``robot_description``, ``/tf_static``, the
motion plan, ...) is sent again when a client subscribes. Where ``tf2_msgs`` is missing
(so ``arm_sim`` cannot publish TF) this node serves ``/tf`` and ``/tf_static`` itself,
from ``joint_states`` and the robot model, encoded here as CDR.
"""

import argparse
import ipaddress
import struct
import threading
from typing import Any, Dict, Optional, Sequence, Tuple

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from safe_linkage import frames, names
from safe_linkage.bag.typedefs import message_definition
from safe_linkage.core.errors import ParameterError, SafeLinkageError
from safe_linkage.core.scenario import load_scenario
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.bag_recorder import subscription_qos
from safe_linkage.nodes.robot_state import TF_AVAILABLE
from safe_linkage.nodes.runner import shutting_down_ok
from sensor_msgs.msg import JointState

__all__ = ['DEFAULT_ADDRESS', 'add_foxglove_argument', 'parse_address', 'FoxgloveLive',
           'foxglove_view', 'tf_message_cdr', 'TF_SCHEMA']

DEFAULT_ADDRESS = '127.0.0.1:8765'
_TF_TYPE = 'tf2_msgs/msg/TFMessage'
_TF_PERIOD_NS = 5_000_000  # /tf served at 200 Hz of simulated time, as arm_sim's tf_rate


def add_foxglove_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--foxglove [HOST:PORT]`` to ``safe-linkage run``'s parser."""
    parser.add_argument('--foxglove', nargs='?', const=DEFAULT_ADDRESS, metavar='HOST:PORT',
                        help='serve the live topics, robot model and TF to Foxglove over its '
                             f'WebSocket protocol (default address: {DEFAULT_ADDRESS})')


def parse_address(text: str) -> Tuple[str, int]:
    """
    Return ``(host, port)`` of ``HOST:PORT``, ``HOST`` or ``:PORT``.

    Raises
    ------
    ParameterError
        An address that is not an IP address, or a port outside [0, 65535].

    """
    host, sep, port_text = text.rpartition(':')
    if not sep:
        host, port_text = text, DEFAULT_ADDRESS.rpartition(':')[2]
    host = host.strip('[]') or DEFAULT_ADDRESS.rpartition(':')[0]
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise ParameterError('--foxglove', '', text, 'HOST:PORT with an IP address as HOST, '
                             f'e.g. {DEFAULT_ADDRESS}') from None
    try:
        port = int(port_text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise ParameterError('--foxglove port', '', port_text, '[0, 65535]')
    return host, port


class _Cdr:
    """A little-endian CDR writer (XCDR1, as rmw_fastrtps writes), alignment from the body."""

    def __init__(self) -> None:
        self.body = bytearray()

    def _align(self, size: int) -> None:
        self.body += b'\0' * (-len(self.body) % size)

    def u32(self, value: int) -> None:
        self._align(4)
        self.body += struct.pack('<I', value)

    def i32(self, value: int) -> None:
        self._align(4)
        self.body += struct.pack('<i', value)

    def f64(self, *values: float) -> None:
        for value in values:
            self._align(8)
            self.body += struct.pack('<d', value)

    def string(self, text: str) -> None:
        data = text.encode('utf-8') + b'\0'
        self.u32(len(data))
        self.body += data

    def data(self) -> bytes:
        return b'\x00\x01\x00\x00' + bytes(self.body)


def tf_message_cdr(stamp_ns: int, transforms: Sequence[frames.Transform]) -> bytes:
    """Return a ``tf2_msgs/msg/TFMessage`` as CDR bytes, every transform stamped ``stamp_ns``."""
    out = _Cdr()
    out.u32(len(transforms))
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    for tf in transforms:
        out.i32(sec)
        out.u32(nanosec)
        out.string(tf.parent)
        out.string(tf.child)
        out.f64(*tf.translation)
        out.f64(*tf.rotation)
    return out.data()


def _tf_schema() -> str:
    stamped = message_definition('geometry_msgs/msg/TransformStamped').text
    return ('geometry_msgs/TransformStamped[] transforms\n' + '=' * 80
            + '\nMSG: geometry_msgs/TransformStamped\n' + stamped)


TF_SCHEMA = None
"""The ``ros2msg`` schema of tf2_msgs/msg/TFMessage (built on first use)."""


def _listener(live: 'FoxgloveLive') -> Any:
    """Return a ``foxglove.ServerListener`` that replays latched topics to a new subscriber."""
    import foxglove

    class Listener(foxglove.ServerListener):

        def on_subscribe(self, client: Any, channel: Any) -> None:
            live.replay(channel.topic)

    return Listener()


class FoxgloveLive:
    """
    A Foxglove WebSocket server fed with every topic of the graph.

    Parameters
    ----------
    host, port
        Where to listen (``127.0.0.1`` keeps it on this machine); port 0 picks a free one.
    scenario
        The scenario name or file ``arm_sim`` runs, for the robot model of a ``/tf`` served
        here (only without ``tf2_msgs``).

    """

    def __init__(self, host: str, port: int, scenario: str) -> None:
        self.host, self.requested_port = host, port
        self.scenario = load_scenario(scenario)
        self.server = None
        self.node: Optional[Node] = None
        self._executor = None
        self._thread = None
        self._channels: Dict[str, Any] = {}
        self._latched: Dict[str, bytes] = {}
        self._replays = set()
        self._replayed = set()
        self._subscriptions: Dict[str, Any] = {}
        self._lock = threading.Lock()
        self._next_tf = None
        self.port = None

    def start(self) -> None:
        """
        Start the node and the server (after ``rclpy.init``); print where it listens.

        Start it once the suite's nodes exist, so their topics' channels are made first.
        """
        import foxglove  # the SDK only when the live view is asked for

        self.node = Node(names.FOXGLOVE_LIVE)
        # The channels of the topics already on the graph exist before a client can connect:
        # a channel made while a client is connecting may be advertised to it before the
        # server knows it for that client, which then refuses the client's subscription
        # ("Unknown channel ID").
        self._discover_topics()
        try:
            self.server = foxglove.start_server(
                name='safe_linkage', host=self.host, port=self.requested_port,
                server_listener=_listener(self), supported_encodings=['cdr'])
        except RuntimeError as exc:
            self.node.destroy_node()
            self.node = None
            raise SafeLinkageError(f'--foxglove {self.host}:{self.requested_port}: cannot '
                                   f'listen: {exc}') from None
        self.port = self.server.port
        self.node.create_timer(0.1, self._discover)
        if not TF_AVAILABLE:
            self.node.create_subscription(JointState, topics.JOINT_STATES, self._on_joints,
                                          topics.MEASUREMENT_QOS)
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        print(f'foxglove: serving on ws://{self.host}:{self.port} (open it in Foxglove: '
              'Open connection, Foxglove WebSocket)', flush=True)

    def _spin(self) -> None:
        with shutting_down_ok(self.node):
            self._executor.spin()

    def close(self) -> None:
        """Stop the node and the server."""
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=5.0)
        if self.node is not None:
            self.node.destroy_node()
        if self.server is not None:
            self.server.stop()

    # -- channels ---------------------------------------------------------------------

    def _channel(self, topic: str, msg_type: str, schema_text: str) -> Any:
        from foxglove import Channel, Schema

        # Only the node's thread creates channels. The SDK is never called with the lock
        # held: creating a channel advertises it to the clients while the server's thread
        # may be in on_subscribe, waiting for this lock in replay().
        with self._lock:
            channel = self._channels.get(topic)
        if channel is None:
            channel = Channel(topic, message_encoding='cdr', schema=Schema(
                name=msg_type, encoding='ros2msg', data=schema_text.encode('utf-8')))
            with self._lock:
                self._channels[topic] = channel
        return channel

    def replay(self, topic: str) -> None:
        """Send the last message of a latched topic again soon (a client just subscribed)."""
        # Called in the server's callback: logging from here would wait for the server's
        # own subscription state, so the node's timer sends it.
        with self._lock:
            self._replays.add(topic)
            self._replayed.discard(topic)

    def _send_replays(self) -> None:
        # A topic stays pending until its last message is known and the subscription has
        # taken effect in the server (on_subscribe comes before it does), and is sent once
        # more a tick later: a second client's subscription is not seen that way.
        with self._lock:
            pending = list(self._replays)
            items = [(t, self._channels.get(t), self._latched.get(t)) for t in pending]
        for topic, channel, data in items:
            if channel is None or data is None or not channel.has_sinks():
                continue
            channel.log(data)
            with self._lock:
                if topic in self._replayed:
                    self._replayed.discard(topic)
                    self._replays.discard(topic)
                else:
                    self._replayed.add(topic)

    def _log(self, topic: str, channel: Any, data: bytes, latched: bool,
             log_time: Optional[int] = None) -> None:
        if latched:
            with self._lock:
                self._latched[topic] = data
        channel.log(data, log_time=log_time)

    def _discover(self) -> None:
        try:
            self._discover_topics()
            self._send_replays()
        except Exception as exc:  # noqa: B902 - the next poll tries again
            self.node.get_logger().error(f'foxglove: discovery failed: {exc!r}',
                                         throttle_duration_sec=5.0)

    def _discover_topics(self) -> None:
        node = self.node
        for name, types in node.get_topic_names_and_types():
            if name in self._subscriptions or (not TF_AVAILABLE and name in (
                    topics.TF, topics.TF_STATIC)):
                continue
            publishers = [p for p in node.get_publishers_info_by_topic(name)
                          if p.node_name != node.get_name()]
            if not publishers:
                continue
            msg_type = publishers[0].topic_type
            try:
                definition = message_definition(msg_type)
                msg_class = convert.message_class(msg_type)
            except SafeLinkageError as exc:
                node.get_logger().warn(f'foxglove: not serving {name}: {exc}', once=True)
                self._subscriptions[name] = None
                continue
            profiles = [p.qos_profile for p in publishers if p.topic_type == msg_type]
            qos = subscription_qos(profiles, 1000)
            latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            channel = self._channel(name, msg_type, definition.text)

            def on_message(data: bytes, topic=name, channel=channel, latched=latched) -> None:
                try:
                    self._log(topic, channel, data, latched)
                except Exception as exc:  # noqa: B902 - one topic's failure stops no other
                    self.node.get_logger().error(f'foxglove: {topic}: {exc}',
                                                 throttle_duration_sec=5.0)

            self._subscriptions[name] = node.create_subscription(
                msg_class, name, on_message, qos, raw=True)
        if not TF_AVAILABLE and topics.TF_STATIC not in self._channels:
            self._serve_static()

    # -- TF without tf2_msgs ------------------------------------------------------------

    def _tf_channel(self, topic: str) -> Any:
        global TF_SCHEMA
        if TF_SCHEMA is None:
            TF_SCHEMA = _tf_schema()
        return self._channel(topic, _TF_TYPE, TF_SCHEMA)

    def _serve_static(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        self._log(topics.TF_STATIC, self._tf_channel(topics.TF_STATIC),
                  tf_message_cdr(now, frames.static_transforms(self.scenario)), latched=True)

    def _on_joints(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._next_tf is not None and stamp < self._next_tf:
            return
        self._next_tf = stamp + _TF_PERIOD_NS
        q = dict(zip(msg.name, msg.position))
        try:
            moving = frames.moving_transforms(self.scenario, q[names.BASE_JOINT],
                                              q[names.LINKAGE_JOINT], q[names.HEAD_JOINT])
        except KeyError as exc:
            self.node.get_logger().warn(f'foxglove: joint_states without {exc}', once=True)
            return
        self._log(topics.TF, self._tf_channel(topics.TF), tf_message_cdr(stamp, moving),
                  latched=False, log_time=stamp)


def foxglove_view(args: argparse.Namespace) -> Optional[FoxgloveLive]:
    """Return the live view ``--foxglove`` asks for, or None; a bad address raises."""
    if getattr(args, 'foxglove', None) is None:
        return None
    host, port = parse_address(args.foxglove)
    return FoxgloveLive(host, port, args.scenario)
