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
``bag_player`` (``safe-linkage bag play BAG``): publish a bag back onto the graph.

As ``ros2 bag play``: the recorded CDR bytes are published unchanged (rclpy's ``publish``
of ``bytes``), at their original timing scaled by ``--rate``, from ``--start-offset``,
again with ``--loop``; ``--clock [HZ]`` publishes ``/clock`` from the bag times (40 Hz
without a value); ``--topics`` plays some topics only; each topic is offered with the QoS
its publishers offered when it was recorded. The schedule is
:mod:`safe_linkage.bag.play`'s; this module only publishes it, from a thread beside the
node's executor. ``--wait-for-subscribers N`` (not in ``ros2 bag play``) holds the start
until every played topic has N matched subscriptions, so a subscriber started just before
misses nothing. At the end the player waits until every reliable subscriber has
acknowledged every message (Ctrl-C ends the wait). Progress shows on a terminal only.
Ctrl-C or SIGTERM stop the play, exit 0.
"""

import argparse
import signal
import sys
import threading
import time
from typing import Any, Dict, List, Optional

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
from safe_linkage import names
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.metadata import QosProfile
from safe_linkage.bag.play import (format_progress, load_playback, Playback, PlaySettings,
                                   schedule)
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.names import BAG_PLAYER
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.runner import run_node, shutting_down_ok

__all__ = ['BagPlayer', 'PlayStats', 'build_parser', 'main', 'play', 'rclpy_qos']

DEFAULT_CLOCK_HZ = 40.0
ACK_SLICE_S = 0.2
PROGRESS_PERIOD_S = 0.25
#: Sleep no shorter than this [s]: below it the next messages go out together.
_MIN_SLEEP_S = 50e-6


def build_parser(prog: str = 'safe-linkage bag play') -> argparse.ArgumentParser:
    """Return the argument parser of ``safe-linkage bag play`` / ``bag_player``."""
    parser = argparse.ArgumentParser(
        prog=prog, description='Publish the messages of a rosbag2 MCAP bag at their '
                               'recorded timing, as `ros2 bag play` does.')
    parser.add_argument('bag', metavar='BAG', help='bag folder or .mcap file')
    parser.add_argument('-r', '--rate', type=float, default=1.0, metavar='X',
                        help='bag seconds per wall second, in (0, 1000] (default: '
                             '%(default)s)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                        help='start this far [s] into the bag (default: %(default)s)')
    parser.add_argument('-l', '--loop', action='store_true',
                        help='play again from the start until stopped')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                        help='play only these topics (default: all)')
    parser.add_argument('--clock', type=float, nargs='?', const=DEFAULT_CLOCK_HZ,
                        default=0.0, metavar='HZ',
                        help='publish /clock from the bag times at HZ of wall time '
                             f'(default without HZ: {DEFAULT_CLOCK_HZ:g}); the /clock '
                             'recorded in the bag is then not played')
    parser.add_argument('-d', '--delay', type=float, default=0.0, metavar='S',
                        help='wait this long [s] before playing (default: %(default)s)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='start only when every played topic has N matched '
                             'subscriptions (default: %(default)s)')
    return parser


def rclpy_qos(profile: QosProfile) -> QoSProfile:
    """Return the bag layer's profile as an rclpy :class:`QoSProfile`."""
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=int(profile.depth),
        reliability=ReliabilityPolicy[profile.reliability.upper()],
        durability=DurabilityPolicy[profile.durability.upper()],
        liveliness=LivelinessPolicy[profile.liveliness.upper()])
    infinite = 9223372036854775807
    for name, ns in (('deadline', profile.deadline_ns), ('lifespan', profile.lifespan_ns),
                     ('liveliness_lease_duration', profile.liveliness_lease_duration_ns)):
        if 0 < ns < infinite:
            setattr(qos, name, Duration(nanoseconds=ns))
    qos.avoid_ros_namespace_conventions = bool(profile.avoid_ros_namespace_conventions)
    return qos


class PlayStats:
    """What a play did: messages published, passes, and how late they went out."""

    def __init__(self) -> None:
        self.published = 0
        self.clock_ticks = 0
        self.passes = 0
        self.max_late_s = 0.0
        self.late_1ms = 0
        self.wall_s = 0.0
        self.finished = False

    def summary(self) -> str:
        """Return one line for the end of a play."""
        rate = self.published / self.wall_s if self.wall_s > 0 else 0.0
        return (f'played {self.published} messages ({self.passes} pass(es), '
                f'{self.clock_ticks} /clock ticks) in {self.wall_s:.3f} s of wall time '
                f'({rate:.0f} messages/s); latest {1e3 * self.max_late_s:.3f} ms behind '
                f'schedule, {self.late_1ms} more than 1 ms behind'
                + ('' if self.finished else '; stopped before the end'))


class BagPlayer(Node):
    """
    Publish a loaded :class:`~safe_linkage.bag.play.Playback`, from a thread of its own.

    Parameters
    ----------
    playback
        What to play.
    wait_for_subscribers
        Start when every played topic has this many matched subscriptions.
    progress
        Show the progress line on standard output.
    shutdown_when_done
        Shut the node's context down when the play has ended by itself, which ends the
        spin as SIGTERM would.
    kwargs
        Passed to :class:`rclpy.node.Node`.

    """

    def __init__(self, playback: Playback, wait_for_subscribers: int = 0,
                 progress: bool = False, shutdown_when_done: bool = False,
                 **kwargs: Any) -> None:
        super().__init__(BAG_PLAYER, **kwargs)
        self.playback = playback
        self.stats = PlayStats()
        self._wait_for = int(wait_for_subscribers)
        self._progress = progress
        self._shutdown_when_done = shutdown_when_done
        self._stop = threading.Event()
        self.publishers_by_index: Dict[int, Any] = {}
        skipped: List[str] = []
        for topic in playback.topics:
            try:
                msg_class = convert.message_class(topic.msg_type)
            except BagError as exc:
                self.get_logger().warn(f'not playing {topic.name}: {exc}')
                skipped.append(topic.name)
                continue
            self.publishers_by_index[topic.index] = self.create_publisher(
                msg_class, topic.name, rclpy_qos(topic.qos))
        if not self.publishers_by_index:
            raise BagError(f'{playback.path}: no topic to play has an installed message '
                           f'type ({", ".join(skipped)})')
        self.clock_publisher = (self.create_publisher(Clock, names.CLOCK, topics.CLOCK_QOS)
                                if playback.settings.clock_hz else None)
        self._thread = threading.Thread(target=self._run, name='bag-play', daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the play and wait for its thread."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=10.0)

    def destroy_node(self) -> None:
        """Stop the play, then destroy the node."""
        self.stop()
        super().destroy_node()

    def _running(self) -> bool:
        return not self._stop.is_set() and self.context.ok()

    def _wait_for_subscribers(self) -> bool:
        while self._running():
            if all(p.get_subscription_count() >= self._wait_for
                   for p in self.publishers_by_index.values()):
                return True
            time.sleep(0.01)
        return False

    def _run(self) -> None:
        try:
            # Publishing after SIGINT or SIGTERM shut the context down fails in rclpy.
            with shutting_down_ok(self):
                if self._wait_for and not self._wait_for_subscribers():
                    return
                self._play()
                if self._running():
                    self._wait_for_acks()
        finally:
            if self._progress:
                sys.stdout.write('\n')
                sys.stdout.flush()
            if self.stats.finished and self._shutdown_when_done:
                self.context.try_shutdown()

    def _play(self) -> None:
        stats = self.stats
        pubs = self.publishers_by_index
        clock_pub = self.clock_publisher
        tick = Clock()
        start = time.monotonic()
        next_progress = 0.0
        last_pass = -1
        for event in schedule(self.playback):
            now = time.monotonic() - start
            while event.due_s - now > _MIN_SLEEP_S:
                if not self._running():
                    return
                time.sleep(min(event.due_s - now, 0.1))
                now = time.monotonic() - start
            if not self._running():
                return
            late = now - event.due_s
            if late > stats.max_late_s:
                stats.max_late_s = late
            if late > 1e-3:
                stats.late_1ms += 1
            if event.topic < 0:
                tick.clock.sec, tick.clock.nanosec = divmod(event.bag_time_ns, 1_000_000_000)
                clock_pub.publish(tick)
                stats.clock_ticks += 1
            else:
                pub = pubs.get(event.topic)
                if pub is not None:
                    pub.publish(event.data)
                    stats.published += 1
            if event.loop != last_pass:
                last_pass = event.loop
                stats.passes = event.loop + 1
            if self._progress and now >= next_progress:
                next_progress = now + PROGRESS_PERIOD_S
                sys.stdout.write('\r' + format_progress(self.playback, event.bag_time_ns))
                sys.stdout.flush()
            stats.wall_s = now
        stats.wall_s = time.monotonic() - start
        stats.finished = True

    def _wait_for_acks(self) -> None:
        # Until every reliable subscriber has everything: a subscriber that takes slowly
        # still gets the end of the bag. Ctrl-C or SIGTERM end the wait.
        for pub in self.publishers_by_index.values():
            if pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            while self._running() and not pub.wait_for_all_acked(
                    Duration(nanoseconds=int(ACK_SLICE_S * 1e9))):
                pass


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def play(argv: Optional[List[str]] = None, prog: str = 'safe-linkage bag play') -> int:
    """
    Play a bag; return the exit status.

    Parameters
    ----------
    argv
        Command-line arguments (ROS arguments after ``--ros-args`` are passed to rclpy).
    prog
        Program name for the help text.

    Returns
    -------
    int
        0 when the play ended or was stopped, 2 for a user's mistake.

    """
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(remove_ros_args(['x'] + argv)[1:])
    # Ctrl-C or SIGTERM while a large bag is read: stop quietly, as during the play.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        if args.wait_for_subscribers < 0:
            raise BagError(f'--wait-for-subscribers = {args.wait_for_subscribers} is '
                           f'invalid; valid range: [0, inf) subscriptions')
        settings = PlaySettings(rate=args.rate, start_offset_s=args.start_offset,
                                loop=args.loop, topics=tuple(args.topics),
                                clock_hz=args.clock, delay_s=args.delay)
        playback = load_playback(args.bag, settings)
    except SafeLinkageError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
    for text in playback.warnings:
        print(f'warning: {text}', file=sys.stderr)
    progress = sys.stdout.isatty()
    holder: List[BagPlayer] = []

    def factory() -> BagPlayer:
        node = BagPlayer(playback, args.wait_for_subscribers, progress,
                         shutdown_when_done=True)
        holder.append(node)
        return node

    try:
        run_node(factory, ['bag_player'] + argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if holder:
        print(holder[0].stats.summary(), file=sys.stderr)
    return 0


def main(args=None) -> None:
    """Entry point of ``ros2 run safe_linkage bag_player``."""
    raise SystemExit(play(sys.argv[1:] if args is None else args, prog='bag_player'))


if __name__ == '__main__':
    main()
