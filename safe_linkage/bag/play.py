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
The schedule of a bag played back as ``ros2 bag play`` plays it, without ROS.

:func:`load_playback` reads the chosen topics of a bag (:class:`~.reader.BagReader`) into
memory in log-time order (messages with equal log times keep their order in the files) and
picks each topic's publisher QoS from the profiles the recorder saw offered
(:func:`playback_qos`). :func:`schedule` turns that into timed events: a message logged at
``t`` is due ``(t - t0) / rate`` seconds of wall time after the play starts, ``t0`` being
the bag's start plus ``start_offset``; with ``clock_hz`` a ``/clock`` tick every
``1 / clock_hz`` s of wall time carries the bag time reached then (``rate / clock_hz`` s
of bag time apart), a tick due at the same moment as a message going first; with
``loop`` the same events repeat, each pass starting where the last ended. Nothing here
imports rclpy; ``nodes/bag_player.py`` publishes the events.
"""

from dataclasses import dataclass, replace
import os
from typing import Iterator, List, NamedTuple, Optional, Sequence, Tuple

from safe_linkage.bag.errors import BagError
from safe_linkage.bag.metadata import QosProfile
from safe_linkage.bag.reader import BagReader, open_bag
from safe_linkage.core.errors import check_range
from safe_linkage.names import CLOCK

__all__ = ['CLOCK_TOPIC', 'DEFAULT_DEPTH', 'MAX_DEPTH', 'PlayEvent', 'PlaySettings', 'PlayTopic',
           'Playback', 'clock_value', 'format_progress', 'load_playback', 'playback_qos',
           'schedule']

CLOCK_TOPIC = CLOCK
#: History depth [messages] of a topic whose offers the bag does not hold; deep enough for
#: a contact burst at 20 kHz, as the suite's measurement topics are.
DEFAULT_DEPTH = 10000
#: Deepest history [messages] a volatile topic is given, to hold a whole topic of the bag.
MAX_DEPTH = 200000
_MAX_RATE = 1000.0
_MAX_CLOCK_HZ = 10000.0


@dataclass(frozen=True)
class PlaySettings:
    """
    How to play a bag, as the options of ``ros2 bag play``.

    Parameters
    ----------
    rate
        Bag seconds played per wall second, in (0, 1000].
    start_offset_s
        Bag time skipped from the bag's start [s], at least 0.
    loop
        Play again from the start (plus offset) when the end is reached, until stopped.
    topics
        Topics to play (absolute names; a name without the leading ``/`` gets it); empty
        plays every topic.
    clock_hz
        Rate [Hz] of wall time at which ``/clock`` is published; 0 publishes none.
    delay_s
        Wall time [s] to wait before playing (each pass with ``loop``), at least 0.

    """

    rate: float = 1.0
    start_offset_s: float = 0.0
    loop: bool = False
    topics: Tuple[str, ...] = ()
    clock_hz: float = 0.0
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        """Check every value; the message names the option, its unit and the range."""
        check_range('rate', '', self.rate, 0.0, _MAX_RATE, low_open=True)
        check_range('start_offset', 's', self.start_offset_s, 0.0, 1e9)
        check_range('delay', 's', self.delay_s, 0.0, 1e6)
        if self.clock_hz != 0:
            check_range('clock', 'Hz', self.clock_hz, 0.0, _MAX_CLOCK_HZ, low_open=True)
        for name in self.topics:
            if not name or name.strip() != name or ' ' in name or name == '/':
                raise BagError(f'--topics: {name!r} is not a topic name')
        object.__setattr__(self, 'topics', tuple(
            n if n.startswith('/') else '/' + n for n in self.topics))


@dataclass(frozen=True)
class PlayTopic:
    """
    One topic to publish: its name, type and the QoS to offer.

    ``index`` is what :class:`PlayEvent` refers to.
    """

    index: int
    name: str
    msg_type: str
    qos: QosProfile
    qos_note: str
    message_count: int


class PlayEvent(NamedTuple):
    """
    One thing to publish: a message (``topic`` >= 0) or a ``/clock`` tick (``topic`` -1).

    ``due_s`` is the wall time [s] after the start of the play it is due, ``bag_time_ns``
    the bag time it carries (the message's log time, or the clock's value), ``loop`` the
    pass (from 0).
    """

    due_s: float
    topic: int
    bag_time_ns: int
    data: bytes
    loop: int


@dataclass(frozen=True)
class Playback:
    """
    The messages of a bag to play, in log-time order.

    ``log_times_ns``, ``topic_of`` and ``payloads`` are parallel; ``first_ns`` is the bag
    time the play starts at (the bag's start plus the offset), ``last_ns`` the last log
    time played.
    """

    path: str
    settings: PlaySettings
    topics: Tuple[PlayTopic, ...]
    log_times_ns: Tuple[int, ...]
    topic_of: Tuple[int, ...]
    payloads: Tuple[bytes, ...]
    first_ns: int
    last_ns: int
    bag_start_ns: int
    bag_end_ns: int
    warnings: Tuple[str, ...]

    @property
    def message_count(self) -> int:
        """Return the messages played per pass."""
        return len(self.log_times_ns)

    @property
    def span_s(self) -> float:
        """Return the bag time [s] one pass covers, from ``first_ns`` to ``last_ns``."""
        return max(0, self.last_ns - self.first_ns) * 1e-9

    def counts(self) -> dict:
        """Return the messages per pass by topic name."""
        out = {t.name: 0 for t in self.topics}
        for index in self.topic_of:
            out[self.topics[index].name] += 1
        return out


def playback_qos(offered: Sequence[QosProfile], message_count: int = 0
                 ) -> Tuple[QosProfile, str]:
    """
    Return the QoS to publish a topic with, from the profiles its publishers offered.

    As ``ros2 bag play`` adapts to the recorded offers: when every offer has the same
    reliability and durability, those; when they differ, best effort and volatile, which
    every subscriber matches; when the bag holds no offer, reliable and volatile. The
    history is keep-last, as deep as the deepest offer; a volatile topic's is deepened to
    hold the topic's messages in the bag (at most :data:`MAX_DEPTH`), because a reliable
    keep-last writer overwrites samples a subscriber has not yet taken once its history
    is full: a subscriber that falls behind in a burst then catches up instead of losing
    them. A transient-local topic keeps the offered depth: that is what a late
    subscriber gets.

    Parameters
    ----------
    offered
        The offered profiles recorded for the topic.
    message_count
        The topic's messages in the bag.

    Returns
    -------
    tuple
        The profile, and a note saying which case applied (empty for the first).

    """
    deepest = max((int(p.depth) for p in offered if p.history == 'keep_last'),
                  default=DEFAULT_DEPTH)
    first = offered[0] if offered else None
    if first is None:
        profile = QosProfile(reliability='reliable', durability='volatile')
        note = 'no offered QoS in the bag: reliable, volatile'
    elif all(p.reliability == first.reliability and p.durability == first.durability
             for p in offered):
        profile = QosProfile(
            reliability=first.reliability, durability=first.durability,
            deadline_ns=first.deadline_ns, lifespan_ns=first.lifespan_ns,
            liveliness=first.liveliness,
            liveliness_lease_duration_ns=first.liveliness_lease_duration_ns,
            avoid_ros_namespace_conventions=first.avoid_ros_namespace_conventions)
        note = ''
    else:
        profile = QosProfile(reliability='best_effort', durability='volatile')
        note = ('publishers with different reliability or durability were recorded: best '
                'effort, volatile')
    depth = max(1, deepest)
    if profile.durability == 'volatile':
        depth = max(depth, min(int(message_count), MAX_DEPTH))
    return replace(profile, history='keep_last', depth=depth), note


def load_playback(bag: os.PathLike, settings: Optional[PlaySettings] = None,
                  reader: Optional[BagReader] = None) -> Playback:
    """
    Read the messages to play from a bag.

    Parameters
    ----------
    bag
        The bag folder or ``.mcap`` file.
    settings
        How to play it (default: all topics at rate 1).
    reader
        An already opened reader of ``bag``.

    Returns
    -------
    Playback
        The topics and their messages in log-time order.

    Raises
    ------
    BagError
        For a missing, damaged or empty bag, a topic the bag does not hold, or an offset
        past the bag's end.

    """
    settings = settings if settings is not None else PlaySettings()
    reader = reader if reader is not None else open_bag(bag)
    warnings: List[str] = list(reader.warnings)
    available = reader.topics
    if settings.topics:
        unknown = [t for t in settings.topics if t not in available]
        if unknown:
            raise BagError(f'{reader.path}: no topic {", ".join(unknown)} in the bag (topics: '
                           f'{", ".join(sorted(available)) or "none"})')
        names = list(dict.fromkeys(settings.topics))
    else:
        names = sorted(available)
    if settings.clock_hz and CLOCK_TOPIC in names:
        # Two sources of /clock would make time jump back and forth.
        names.remove(CLOCK_TOPIC)
        warnings.append(f'{CLOCK_TOPIC} recorded in the bag is not played: --clock '
                        f'publishes it from the bag times')
    if reader.message_count == 0:
        raise BagError(f'{reader.path}: the bag holds no message; nothing to play')
    bag_start = reader.start_time_ns
    bag_end = reader.end_time_ns
    first = bag_start + int(round(settings.start_offset_s * 1e9))
    if first > bag_end:
        raise BagError(f'--start-offset = {settings.start_offset_s!r} s is past the end of '
                       f'the bag; valid range: [0, {(bag_end - bag_start) * 1e-9:.9g}] s')
    topics: List[PlayTopic] = []
    index_of = {}
    for name in names:
        info = available[name]
        qos, note = playback_qos(info.topic_metadata.offered_qos_profiles,
                                 info.message_count)
        if note:
            warnings.append(f'{name}: {note}')
        index_of[name] = len(topics)
        topics.append(PlayTopic(len(topics), name, info.topic_metadata.type, qos, note,
                                info.message_count))
    rows = []
    for message in reader.messages(names):
        if message.log_time_ns >= first:
            rows.append((message.log_time_ns, len(rows), index_of[message.topic],
                         message.data))
    rows.sort(key=lambda r: (r[0], r[1]))  # stable: ties keep their order in the files
    if not rows:
        raise BagError(f'{reader.path}: no message of {", ".join(names) or "any topic"} at '
                       f'or after the start offset {settings.start_offset_s:g} s')
    return Playback(path=str(reader.path), settings=settings, topics=tuple(topics),
                    log_times_ns=tuple(r[0] for r in rows),
                    topic_of=tuple(r[2] for r in rows), payloads=tuple(r[3] for r in rows),
                    first_ns=first, last_ns=rows[-1][0], bag_start_ns=bag_start,
                    bag_end_ns=bag_end, warnings=tuple(warnings))


def schedule(playback: Playback, passes: Optional[int] = None) -> Iterator[PlayEvent]:
    """
    Yield the events of a play in the order they are due.

    Parameters
    ----------
    playback
        What to play.
    passes
        Passes to yield; default 1, or without end with ``loop``.

    Returns
    -------
    Iterator
        :class:`PlayEvent` tuples, ``due_s`` non-decreasing.

    """
    settings = playback.settings
    if passes is None:
        passes = None if settings.loop else 1
    rate = settings.rate
    hz = settings.clock_hz
    first = playback.first_ns
    step_ns = rate / hz * 1e9 if hz else 0.0  # bag time between two ticks
    # Wall time of one pass: its span at the rate; the delay comes before each pass.
    pass_s = playback.span_s / rate
    n = 0
    base = settings.delay_s
    while passes is None or n < passes:
        tick = 0
        clock_ns = None
        for t, topic, data in zip(playback.log_times_ns, playback.topic_of,
                                  playback.payloads):
            if hz:
                # Every tick up to this message's time, the clock first on a tie.
                while first + round(tick * step_ns) <= t:
                    clock_ns = first + round(tick * step_ns)
                    yield PlayEvent(base + tick / hz, -1, clock_ns, b'', n)
                    tick += 1
            yield PlayEvent(base + (t - first) * 1e-9 / rate, topic, t, data, n)
        if hz and clock_ns != playback.last_ns:
            # The clock ends at the last message's time, so a subscriber sees the end.
            yield PlayEvent(base + pass_s, -1, playback.last_ns, b'', n)
        n += 1
        base += pass_s + settings.delay_s


def clock_value(bag_time_ns: int) -> Tuple[int, int]:
    """Return ``(sec, nanosec)`` of a bag time [ns], as ``builtin_interfaces/Time`` holds."""
    return bag_time_ns // 1_000_000_000, bag_time_ns % 1_000_000_000


def format_progress(playback: Playback, bag_time_ns: int, paused: bool = False) -> str:
    """Return the one-line progress ``ros2 bag play`` shows on a terminal."""
    state = 'PAUSED' if paused else 'RUNNING'
    elapsed = (bag_time_ns - playback.bag_start_ns) * 1e-9
    total = (playback.bag_end_ns - playback.bag_start_ns) * 1e-9
    return (f'[{state}]  Bag Time: {bag_time_ns * 1e-9:.6f}  Duration: {elapsed:.6f}/'
            f'{total:.6f}')
