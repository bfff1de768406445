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
``bag_recorder``: record topics into a rosbag2 MCAP bag, raw bytes as received.

Topics: the suite's topics (relative names, so a namespace applies) plus ``/clock``,
``/diagnostics``, ``/parameter_events`` and ``/rosout``, or every topic with
``all_topics``. At start every topic to record whose type and offered QoS are known (the
suite's, :data:`safe_linkage.nodes.topics.OFFERED`) is subscribed at once, before its
publishers exist, so a bag holds each of them from its first message; the contact streams
come last, so that a simulator that waits until the recorder reads them finds every other
reader of the recorder there too. Any other topic is subscribed once it has a publisher,
found by the graph change events of rcl (:mod:`safe_linkage.nodes.graph_events`, not a
poll), with ``raw=True`` and a QoS matched to the publishers as ``ros2 bag record`` does:
reliable only if every publisher is, transient-local only if every publisher is (so
best-effort and latched topics are recorded), keep-last with a deep queue for bursts. A
publisher that turns up with a QoS the subscription cannot match (a best-effort one on a
topic subscribed reliable) gets the topic subscribed again, matched to every offer. The
publishers' offered profiles go into the bag's metadata (a topic enters the bag when its
first publisher or its first message is seen). With ``use_sim_time`` the log time is the
node clock (``/clock``), as with ``ros2 bag record --use-sim-time``.

Services ``~/start`` and ``~/stop`` (std_srvs/Trigger) open a new bag and finalise it.
``bag_path`` empty gives a new ``safe_linkage_YYYY_MM_DD-HH_MM_SS`` folder in the working
directory at every start; a ``bag_path`` that exists is refused (start fails with the
reason), never overwritten. SIGINT, SIGTERM and node destruction finalise the bag.
"""

from dataclasses import dataclass
from pathlib import Path
import sys
import threading
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from rcl_interfaces.msg import (IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_check_compatible, QoSCompatibility,
                       QoSProfile, ReliabilityPolicy)
from safe_linkage import names
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.metadata import QosProfile
from safe_linkage.bag.writer import BagWriter
from safe_linkage.core.errors import ParameterError
from safe_linkage.names import BAG_RECORDER, CONTACT_WRENCH, HEAD_ACCEL, RECORDED_TOPICS
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.graph_events import GraphEvents
from safe_linkage.nodes.params import declare
from safe_linkage.nodes.runner import events_executor, run_node, shutting_down_ok
from std_srvs.srv import Trigger

__all__ = ['BagRecorder', 'DEFAULT_TOPICS', 'RecorderConfig', 'SUITE_TOPICS', 'main',
           'offered_profile', 'subscription_qos']

#: The suite's topics, relative names (one list, in ``safe_linkage.names``).
SUITE_TOPICS = names.SUITE_TOPICS
DEFAULT_TOPICS = RECORDED_TOPICS
#: Subscribed last at start (see the module's docstring).
_LAST = (HEAD_ACCEL, CONTACT_WRENCH)


@dataclass(frozen=True)
class RecorderConfig:
    """
    The recorder's parameters, checked.

    Parameters
    ----------
    topics
        Topic names to record (relative names are resolved in the node's namespace).
    all_topics
        Record every topic of the graph instead.
    bag_path
        Bag folder; empty for a timestamped one per start.
    autostart
        Start recording when the node starts.
    queue_depth
        Subscription history depth [messages], for bursts.

    """

    topics: Tuple[str, ...]
    all_topics: bool
    bag_path: str
    autostart: bool
    queue_depth: int

    def __post_init__(self) -> None:
        """Reject values that cannot work."""
        if not self.all_topics and not self.topics:
            raise ParameterError('topics', '', list(self.topics), 'at least one topic name',
                                 'nothing to record unless all_topics is true')
        for name in self.topics:
            if not name or name != name.strip() or ' ' in name:
                raise ParameterError('topics', '', name, 'ROS topic names')
        if not 1 <= self.queue_depth <= 1_000_000:
            raise ParameterError('queue_depth', 'messages', self.queue_depth, '[1, 1000000]')


def subscription_qos(publisher_profiles: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """
    Return the QoS a recorder subscribes with, matched to the publishers' offers.

    Parameters
    ----------
    publisher_profiles
        The offered profiles (``get_publishers_info_by_topic``).
    depth
        History depth [messages].

    Returns
    -------
    QoSProfile
        Reliable if every publisher is, else best effort; transient local if every publisher
        is, else volatile (so it connects to every publisher); keep last ``depth``.

    """
    reliable = bool(publisher_profiles) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in publisher_profiles)
    latched = bool(publisher_profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publisher_profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def offered_profile(profile: QoSProfile) -> QosProfile:
    """Return a publisher's rclpy profile as the bag layer's :class:`QosProfile`."""
    return QosProfile(
        history=profile.history.name.lower(), depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=int(profile.deadline.nanoseconds),
        lifespan_ns=int(profile.lifespan.nanoseconds),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=int(profile.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def default_bag_path(now: Optional[float] = None) -> Path:
    """Return ``./safe_linkage_YYYY_MM_DD-HH_MM_SS`` (local time), as rosbag2 names bags."""
    stamp = time.strftime('%Y_%m_%d-%H_%M_%S', time.localtime(now))
    return Path.cwd() / f'safe_linkage_{stamp}'


class BagRecorder(Node):
    """
    Record topics into rosbag2 MCAP bags; embeddable beside other nodes in one process.

    Parameters
    ----------
    node_name
        The node's name.
    kwargs
        Passed to :class:`rclpy.node.Node` (``namespace``, ``parameter_overrides``,
        ``context``, ...).

    """

    def __init__(self, node_name: str = BAG_RECORDER, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._declare()
        self._lock = threading.RLock()
        self._writer: Optional[BagWriter] = None
        self._recording: Dict[str, Any] = {}
        self._received: Dict[str, int] = {}       # topic -> messages taken
        self._types: Dict[str, str] = {}          # topic -> the type subscribed
        self._qos: Dict[str, QoSProfile] = {}     # topic -> the QoS subscribed with
        self._in_bag: set = set()                 # topics added to the open bag
        self._failed: Dict[str, str] = {}
        self._lost: Dict[str, int] = {}
        self._control = MutuallyExclusiveCallbackGroup()
        self._data = ReentrantCallbackGroup()
        self.create_service(Trigger, '~/start', self._on_start, callback_group=self._control)
        self.create_service(Trigger, '~/stop', self._on_stop, callback_group=self._control)
        self._offered = {self.resolve_topic_name(name): offer
                         for name, offer in topics.OFFERED.items()}
        self._graph = GraphEvents(self, self._discover_tick)
        self.add_on_set_parameters_callback(self._check_parameters)
        if self.config().autostart:
            try:
                ok, message = self.start()
            except BaseException:
                # Ctrl-C or SIGTERM while the bag was being opened: the caller never gets
                # the node to destroy, so finalise what was opened here.
                self.close()
                raise
            if not ok:
                self.get_logger().error(message)

    def _declare(self) -> None:
        self.declare_parameter('topics', list(DEFAULT_TOPICS), ParameterDescriptor(
            description='topics to record; relative names are resolved in the node '
                        'namespace (ignored when all_topics is true)'))
        self.declare_parameter('all_topics', False, ParameterDescriptor(
            description='record every topic of the graph'))
        self.declare_parameter('bag_path', '', ParameterDescriptor(
            description='bag folder to create at the next start; empty: '
                        './safe_linkage_YYYY_MM_DD-HH_MM_SS; an existing folder is refused'))
        self.declare_parameter('autostart', True, ParameterDescriptor(
            description='start recording when the node starts', read_only=True))
        declare(self, 'queue_depth', 10000, ParameterDescriptor(
            description='subscription history depth [messages], deep enough for bursts',
            type=ParameterType.PARAMETER_INTEGER,
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)]),
            'messages')

    def config(self, overrides: Sequence[Parameter] = ()) -> RecorderConfig:
        """Return the current parameters (with ``overrides`` applied) as a checked config."""
        values = {name: self.get_parameter(name).value
                  for name in ('topics', 'all_topics', 'bag_path', 'autostart', 'queue_depth')}
        values.update({p.name: p.value for p in overrides if p.name in values})
        return RecorderConfig(topics=tuple(values['topics'] or ()),
                              all_topics=bool(values['all_topics']),
                              bag_path=str(values['bag_path']),
                              autostart=bool(values['autostart']),
                              queue_depth=int(values['queue_depth']))

    def _check_parameters(self, params: List[Parameter]) -> SetParametersResult:
        try:
            self.config(params)
        except (ParameterError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    @property
    def bag_path(self) -> Optional[Path]:
        """Return the folder being recorded into, or None when stopped."""
        writer = self._writer
        return writer.path if writer is not None else None

    @property
    def recorded_topics(self) -> Tuple[str, ...]:
        """Return the topics subscribed to."""
        return tuple(self._recording)

    def recorded(self, topic: str) -> int:
        """Return how many messages of ``topic`` (absolute name) the open bag holds."""
        writer = self._writer
        return 0 if writer is None else writer.topic_counts().get(topic, 0)

    def start(self) -> Tuple[bool, str]:
        """Open a new bag and subscribe; return ``(success, message)``."""
        with self._lock:
            if self._writer is not None:
                return False, f'already recording to {self._writer.path}'
            config = self.config()
            path = Path(config.bag_path) if config.bag_path else default_bag_path()
            if not config.bag_path:
                base, n = path, 1
                while path.exists():
                    path = base.with_name(f'{base.name}_{n}')
                    n += 1
            try:
                self._writer = BagWriter(path)
            except BagError as exc:
                return False, f'not recording: {exc}'
            self._failed.clear()
        self._discover()
        self.get_logger().info(f'recording to {path}')
        return True, f'recording to {path}'

    def stop(self) -> Tuple[bool, str]:
        """Unsubscribe and finalise the bag; return ``(success, message)``."""
        with self._lock:
            writer = self._writer
            if writer is None:
                return False, 'not recording'
            self._writer = None
            for sub in self._recording.values():
                self.destroy_subscription(sub)
            self._recording.clear()
            self._received.clear()
            self._types.clear()
            self._qos.clear()
            self._in_bag.clear()
        metadata = writer.close()
        message = f'closed {writer.path}: {metadata.message_count} messages'
        lost = {topic: n for topic, n in self._lost.items() if n}
        if lost:
            message += '; LOST before recording: ' + ', '.join(
                f'{topic} {n}' for topic, n in sorted(lost.items()))
        self._lost.clear()
        if self.context.ok():
            self.get_logger().info(message)
        else:  # after SIGINT/SIGTERM rclpy is shut down and /rosout is gone
            print(f'[bag_recorder] {message}', file=sys.stderr)
        return True, message

    def close(self) -> None:
        """Finalise the bag if one is open (idempotent)."""
        self.stop()

    def destroy_node(self) -> None:
        """Finalise the bag, then destroy the node."""
        self.close()
        self._graph.close()
        super().destroy_node()

    def _on_start(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        response.success, response.message = self.start()
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response
                 ) -> Trigger.Response:
        response.success, response.message = self.stop()
        return response

    def _wanted(self, config: RecorderConfig, graph: Dict[str, List[str]]) -> List[str]:
        names = sorted(graph) if config.all_topics else \
            [self.resolve_topic_name(t) for t in config.topics]
        last = [self.resolve_topic_name(t) for t in _LAST]
        return [n for n in names if n not in last] + [n for n in last if n in names]

    def _discover_tick(self) -> None:
        # SIGINT or SIGTERM shut the context down while a subscription was being made; the
        # node is on its way out (the bag is finalised then).
        with shutting_down_ok(self):
            self._discover()

    def _discover(self) -> None:
        with self._lock:
            writer = self._writer
            if writer is None:
                return
            config = self.config()
            graph = dict(self.get_topic_names_and_types())
            for name in self._wanted(config, graph):
                if name in self._failed:
                    continue
                publishers = self.get_publishers_info_by_topic(name) if name in graph else []
                if name in self._recording:
                    self._follow(writer, name, publishers, config.queue_depth)
                elif publishers:
                    self._subscribe(writer, name, publishers, config.queue_depth)
                elif name in self._offered:
                    # Known: subscribed now, its publishers found when they come.
                    msg_type, qos = self._offered[name]
                    self._subscribe(writer, name, [], config.queue_depth, msg_type, [qos])

    def _follow(self, writer: BagWriter, name: str, publishers: Sequence[Any],
                depth: int) -> None:
        """Put a recorded topic in the bag once its publishers are known; match new offers."""
        same = [p for p in publishers if p.topic_type == self._types[name]]
        if publishers and not same and name not in self._in_bag:
            # Subscribed with the suite's type, published with another: follow the graph.
            # A reader of the new type can be made only once the old one is gone, which
            # the executor does after this callback: the next look makes it.
            self.destroy_subscription(self._recording.pop(name))
            if self.executor is not None:   # else the next graph change looks again
                self.executor.create_task(self._discover_tick)
            return
        if not same:
            return
        current = self._qos[name]
        wanted = subscription_qos([p.qos_profile for p in same], depth)
        if not self._received.get(name) and (wanted.reliability, wanted.durability) != (
                current.reliability, current.durability):
            # Nothing taken yet, and the offers are not what the suite offers (a latched
            # topic, a best-effort one): subscribe as ros2 bag record would, matched to them.
            self.destroy_subscription(self._recording.pop(name))
            self._subscribe(writer, name, publishers, depth)
        elif any(qos_check_compatible(p.qos_profile, current)[0] == QoSCompatibility.ERROR
                 for p in same):
            # A later publisher this subscription cannot match (best effort to a reliable
            # reader, volatile to a transient-local one): subscribe again, matched to every
            # offer.
            self.get_logger().warn(f'{name}: a publisher offers a QoS the recording did not '
                                   'match; subscribing again, matched to every publisher')
            self.destroy_subscription(self._recording.pop(name))
            self._subscribe(writer, name, publishers, depth)
        elif name not in self._in_bag:
            self._add_to_bag(writer, name, same)

    def _add_to_bag(self, writer: BagWriter, name: str, publishers: Sequence[Any]) -> None:
        profiles = [offered_profile(p.qos_profile) for p in publishers
                    if p.topic_type == self._types[name]]
        if not profiles and name in self._offered:
            # The first message came before the graph listed its publisher: the suite's
            # topic, offered as the suite offers it.
            profiles = [offered_profile(self._offered[name][1])]
        try:
            writer.add_topic(name, self._types[name], offered_qos_profiles=profiles)
        except BagError as exc:
            self._failed[name] = str(exc)
            self.get_logger().error(f'not recording {name}: {exc}')
            return
        self._in_bag.add(name)

    def _subscribe(self, writer: BagWriter, name: str, publishers: Sequence[Any],
                   depth: int, msg_type: Optional[str] = None,
                   profiles: Optional[Sequence[QoSProfile]] = None) -> None:
        """Subscribe (raw) to ``name``: from its publishers, or a type and QoS known before."""
        if msg_type is None:
            msg_type = publishers[0].topic_type
            if any(p.topic_type != msg_type for p in publishers):
                self.get_logger().warn(f'{name} is published with several types; recording '
                                       f'{msg_type}')
            profiles = [p.qos_profile for p in publishers if p.topic_type == msg_type]
        try:
            msg_class = convert.message_class(msg_type)
        except BagError as exc:
            if publishers:
                self._failed[name] = str(exc)
                self.get_logger().error(f'not recording {name}: {exc}')
            # else: a known topic whose type is not installed here has no publisher either
            return
        self._types[name] = msg_type
        qos = self._qos[name] = subscription_qos(profiles, depth)
        if publishers:
            self._add_to_bag(writer, name, publishers)
            if name in self._failed:
                return
        clock = self.get_clock()
        in_bag = self._in_bag
        received = self._received

        def on_message(data: bytes) -> None:
            # rclpy's events executor hands over the message alone (no message info), so
            # the publish time is the receive time, as the log time is.
            received[name] = received.get(name, 0) + 1
            try:
                if name not in in_bag:
                    self._first_message(writer, name)
                writer.write(name, data, clock.now().nanoseconds, None)
            except BagError:
                pass  # arrived after stop closed this bag, or the topic could not be added

        def on_lost(info: Any) -> None:
            # The middleware says samples of this topic will never arrive (a writer dropped
            # them before this reader took them): a hole in the bag, said at once.
            self._lost[name] = info.total_count
            self.get_logger().warn(f'{name}: {info.total_count} messages lost before they '
                                   'could be recorded', throttle_duration_sec=1.0)

        self._recording[name] = self.create_subscription(
            msg_class, name, on_message, qos, raw=True,
            callback_group=self._data,
            # No default handlers (rclpy's incompatible-QoS and -type warnings): this node
            # follows the offers itself, and an event still queued for a subscription it
            # replaced would be taken from a destroyed handle.
            event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost,
                                                       use_default_callbacks=False))
        known = '' if publishers else ', before its publishers'
        self.get_logger().info(f'recording {name} ({msg_type}{known})')

    def _first_message(self, writer: BagWriter, name: str) -> None:
        """Add a topic to the bag at its first message, its publishers as the graph has them."""
        with self._lock:
            if name in self._in_bag or self._writer is not writer:
                return
            self._add_to_bag(writer, name, self.get_publishers_info_by_topic(name))


def main(args=None) -> None:
    """
    Run the recorder until SIGINT or SIGTERM, then finalise the bag.

    On rclpy's events executor: a Python executor takes a few hundred to a few thousand
    messages a second, less than the suite publishes in contact.
    """
    run_node(BagRecorder, args, executor=events_executor)


if __name__ == '__main__':
    main()
