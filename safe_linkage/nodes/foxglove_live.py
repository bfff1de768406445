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
motion plan, ...) is sent again when a client subscribes. ``/tf`` and ``/tf_static`` are
``arm_sim``'s own ``tf2_msgs/msg/TFMessage`` messages, served like any other topic.
"""

import argparse
import ipaddress
import threading
from typing import Any, Dict, Optional, Tuple

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from safe_linkage import names
from safe_linkage.bag.typedefs import message_definition
from safe_linkage.core.errors import ParameterError, SafeLinkageError
from safe_linkage.nodes import convert
from safe_linkage.nodes.bag_recorder import subscription_qos
from safe_linkage.nodes.runner import shutting_down_ok

__all__ = ['DEFAULT_ADDRESS', 'add_foxglove_argument', 'parse_address', 'FoxgloveLive',
           'foxglove_view']

DEFAULT_ADDRESS = '127.0.0.1:8765'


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

    """

    def __init__(self, host: str, port: int) -> None:
        self.host, self.requested_port = host, port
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

    def _log(self, topic: str, channel: Any, data: bytes, latched: bool) -> None:
        if latched:
            with self._lock:
                self._latched[topic] = data
        channel.log(data)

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
            if name in self._subscriptions:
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


def foxglove_view(args: argparse.Namespace) -> Optional[FoxgloveLive]:
    """Return the live view ``--foxglove`` asks for, or None; a bad address raises."""
    if getattr(args, 'foxglove', None) is None:
        return None
    host, port = parse_address(args.foxglove)
    return FoxgloveLive(host, port)
