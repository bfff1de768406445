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
``safe-linkage bag play`` / ``bag_player``: the schedule, then real plays into subscribers.

The schedule (ROS-free) is checked against its closed form: a message logged at ``t`` is
due ``(t - t0) / rate`` s into the play, ``/clock`` ticks are ``rate / hz`` s of bag time
apart. The plays run the console script as its own process into a subscriber of the
test's own (raw, so the bytes are compared as published) with a history deeper than the
bag, so a test process that falls behind loses nothing; every wait is for an event
(counts reached, the process ended), bounded only against a hang. The key test plays a
bag recorded from the real suite into a fresh ``impact_monitor`` and compares its reports
with ``safe-linkage analyze`` of the same bag.
"""

import signal
import subprocess

import pytest
from safe_linkage import names
from safe_linkage.bag import BagError, BagWriter, QosProfile
from safe_linkage.bag.play import (DEFAULT_DEPTH, load_playback, MAX_DEPTH, playback_qos,
                                   PlaySettings, schedule)
from safe_linkage.core.errors import ParameterError
from support import BIN, NodeProcess, Process, safe_linkage
from support.tolerances import SHARED_CODE

T0 = 1_000_000_000  # bag start [ns]
BURST_PERIOD_NS = 50_000  # 20 kHz
BURST = 4000  # 0.2 s at 20 kHz
SLOW_PERIOD_NS = 10_000_000  # 100 Hz
SLOW = 30  # 0.29 s
HANG_S = 120.0  # bounds a hang only


def _float64_cdr(value: float) -> bytes:
    """CDR of std_msgs/Float64, written here by hand (little-endian header, 8-byte double)."""
    import struct
    return b'\x00\x01\x00\x00' + struct.pack('<d', value)


def _expected(bag_messages, topic, first_ns=T0):
    return [data for name, t, data in bag_messages if name == topic and t >= first_ns]


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    """
    Write a bag of a 20 kHz burst on ``/burst`` and 100 Hz on ``/slow``, times interleaved.

    The slow topic is written first, all of it, so file order and log-time order differ.
    Returns the folder and ``(topic, log time, bytes)`` of every message.
    """
    path = tmp_path_factory.mktemp('play') / 'bag'
    written = []
    with BagWriter(path) as writer:
        writer.add_topic('/slow', 'std_msgs/msg/Float64',
                         offered_qos_profiles=[QosProfile(depth=10)])
        writer.add_topic('/burst', 'std_msgs/msg/Float64',
                         offered_qos_profiles=[QosProfile(depth=10000)])
        for i in range(SLOW):
            written.append(('/slow', T0 + i * SLOW_PERIOD_NS, _float64_cdr(1000.0 + i)))
        for i in range(BURST):
            written.append(('/burst', T0 + i * BURST_PERIOD_NS, _float64_cdr(float(i))))
        for topic, t, data in written:
            writer.write(topic, data, t)
    return path, written


# -- the schedule, without ROS --------------------------------------------------------------


def test_settings_name_the_option_its_unit_and_range():
    for kwargs, words in (({'rate': 0.0}, ('rate', '(0, 1000]')),
                          ({'rate': -1.0}, ('rate',)),
                          ({'start_offset_s': -0.1}, ('start_offset', 's', '[0,')),
                          ({'clock_hz': -5.0}, ('clock', 'Hz')),
                          ({'delay_s': float('nan')}, ('delay', 's'))):
        with pytest.raises(ParameterError) as info:
            PlaySettings(**kwargs)
        for word in words:
            assert word in str(info.value), (kwargs, str(info.value))
    with pytest.raises(BagError, match='topic name'):
        PlaySettings(topics=('a b',))
    assert PlaySettings(topics=('head/accel',)).topics == ('/head/accel',)


def test_messages_are_due_at_their_log_time_over_the_rate_in_log_time_order(small_bag):
    path, written = small_bag
    by_time = sorted(written, key=lambda m: m[1])  # Python's sort is stable: ties keep order
    for rate in (1.0, 2.5, 0.5):
        playback = load_playback(path, PlaySettings(rate=rate))
        events = list(schedule(playback))
        assert [e.topic for e in events] == [e.topic for e in events if e.topic >= 0]
        names = [playback.topics[e.topic].name for e in events]
        assert list(zip(names, [e.bag_time_ns for e in events],
                        [e.data for e in events])) == by_time
        for e in events:
            # Float round-off of ns times ~1e-9 s over a span < 1 s: 1e-12 s is far above it.
            assert e.due_s == pytest.approx((e.bag_time_ns - T0) * 1e-9 / rate, abs=1e-12)


def test_clock_ticks_are_rate_over_hz_apart_and_end_at_the_last_message(small_bag):
    path, written = small_bag
    last = max(t for _, t, _ in written)
    for rate, hz in ((1.0, 100.0), (2.0, 100.0), (0.5, 40.0)):
        playback = load_playback(path, PlaySettings(rate=rate, clock_hz=hz))
        events = list(schedule(playback))
        ticks = [e for e in events if e.topic < 0]
        step = rate / hz * 1e9
        assert ticks[0].bag_time_ns == T0 and ticks[-1].bag_time_ns == last
        for k, tick in enumerate(ticks[:-1]):
            assert tick.bag_time_ns == T0 + round(k * step)  # integer ns, exact
            assert tick.due_s == pytest.approx(k / hz, abs=1e-12)
        # Every message after the tick carrying its time or an earlier one, none before.
        clock = None
        for e in events:
            if e.topic < 0:
                clock = e.bag_time_ns
            else:
                assert clock is not None and clock <= e.bag_time_ns
                assert e.bag_time_ns - clock < step
        due = [e.due_s for e in events]
        assert due == sorted(due)


def test_start_offset_skips_what_comes_before_it(small_bag):
    path, written = small_bag
    playback = load_playback(path, PlaySettings(start_offset_s=0.1, clock_hz=50.0))
    first = T0 + 100_000_000
    assert playback.message_count == sum(1 for _, t, _ in written if t >= first)
    events = list(schedule(playback))
    assert min(e.bag_time_ns for e in events) == first
    assert events[0].topic < 0 and events[0].bag_time_ns == first
    with pytest.raises(BagError, match='start-offset'):
        load_playback(path, PlaySettings(start_offset_s=5.0))


def test_loop_repeats_every_pass_after_the_last(small_bag):
    path, written = small_bag
    playback = load_playback(path, PlaySettings(loop=True, delay_s=0.25))
    span = (max(t for _, t, _ in written) - T0) * 1e-9
    events = []
    for e in schedule(playback):
        if e.loop == 3:
            break
        events.append(e)
    one = len(written)
    assert len(events) == 3 * one
    for n in range(3):
        chunk = events[n * one:(n + 1) * one]
        assert [e.data for e in chunk] == [e.data for e in events[:one]]
        assert chunk[0].due_s == pytest.approx(0.25 + n * (span + 0.25), abs=1e-9)


def test_qos_follows_the_offers_as_ros2_bag_play_does():
    latched = [QosProfile(depth=d, reliability='reliable', durability='transient_local')
               for d in (50, 70)]
    qos, note = playback_qos(latched, message_count=500)
    # Transient local: the deepest offer, whatever the bag holds (a late joiner gets that).
    assert (qos.history, qos.reliability, qos.durability, qos.depth, note) == (
        'keep_last', 'reliable', 'transient_local', 70, '')
    volatile = [QosProfile(depth=10, reliability='reliable', durability='volatile')]
    assert playback_qos(volatile, message_count=500)[0].depth == 500
    assert playback_qos(volatile, message_count=5)[0].depth == 10
    assert playback_qos(volatile, message_count=10**9)[0].depth == MAX_DEPTH
    qos, note = playback_qos(latched[:1] + [QosProfile(reliability='best_effort')])
    assert (qos.reliability, qos.durability) == ('best_effort', 'volatile') and note
    qos, note = playback_qos([])
    assert (qos.reliability, qos.durability, qos.depth) == (
        'reliable', 'volatile', DEFAULT_DEPTH) and note


# -- real plays -----------------------------------------------------------------------------

# The real plays' imports, beside them (the schedule's tests above need no ROS).
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,  # noqa: E402, I100
                       ReliabilityPolicy)
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000,
                  reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def _player(tmp_path, *args, name='player'):
    return Process([BIN / 'bag_player', *args], name=name, logs=tmp_path)


def _finish(player, sig=None):
    """End the player with ``sig`` (None: wait for its own end); return status and output."""
    return player.stop(sig, timeout=HANG_S), player.output()


def _missing(topic, got, want):
    """Say what did not arrive: topic, counts and the first payload that differs."""
    for i, (a, b) in enumerate(zip(got, want)):
        if a != b:
            return f'{topic}: message {i} of {len(want)} differs ({a!r} != {b!r})'
    return f'{topic}: {len(got)} of {len(want)} messages arrived'


def _raw(graph, topic, msg_type=Float64):
    out = []
    graph.node.create_subscription(msg_type, topic, out.append, DEEP, raw=True)
    return out


@pytest.mark.e2e
def test_every_message_arrives_in_order_with_the_bags_bytes(graph, small_bag, tmp_path):
    path, written = small_bag
    got = {t: _raw(graph, t) for t in ('/burst', '/slow')}
    want = {t: _expected(written, t) for t in got}
    proc = _player(tmp_path, path, '--wait-for-subscribers', '1')
    try:
        graph.spin_until(lambda: all(len(got[t]) >= len(want[t]) for t in got), HANG_S)
    finally:
        status, text = _finish(proc)
    for t in got:
        assert got[t] == want[t], _missing(t, got[t], want[t])
    assert status == 0, text
    assert 'Traceback' not in text and f'played {len(written)} messages' in text, text


@pytest.mark.e2e
def test_topics_plays_only_those(graph, small_bag, tmp_path):
    path, written = small_bag
    slow, burst = _raw(graph, '/slow'), _raw(graph, '/burst')
    want = _expected(written, '/slow')
    proc = _player(tmp_path, path, '--topics', 'slow', '--wait-for-subscribers', '1')
    try:
        graph.spin_until(lambda: len(slow) >= len(want), HANG_S)
        # The player has no publisher on /burst at all (it is up: /slow is arriving).
        assert not graph.node.get_publishers_info_by_topic('/burst')
    finally:
        status, text = _finish(proc)
    assert slow == want, _missing('/slow', slow, want)
    assert status == 0, text
    # Nothing of /burst came while it played, and it had no publisher that could send any.
    assert burst == []


@pytest.mark.e2e
@pytest.mark.parametrize('rate', [2.0, 0.5])
def test_rate_scales_the_clock_and_start_offset_moves_its_start(graph, small_bag, tmp_path,
                                                                rate):
    path, written = small_bag
    hz, offset = 100.0, 0.05
    first = T0 + int(offset * 1e9)
    last = max(t for name, t, _ in written if name == '/burst')
    ticks = graph.collect(Clock, '/clock', DEEP,
                          lambda m: m.clock.sec * 1_000_000_000 + m.clock.nanosec)
    burst = _raw(graph, '/burst')
    want = _expected(written, '/burst', first)
    proc = _player(tmp_path, path, '--rate', rate, '--clock', hz, '--start-offset',
                   offset, '--topics', '/burst', '--wait-for-subscribers', '1')
    try:
        graph.spin_until(lambda: len(burst) >= len(want) and ticks and ticks[-1] == last,
                         HANG_S)
    finally:
        status, text = _finish(proc)
    assert status == 0, text
    assert burst == want, _missing('/burst', burst, want)
    # /clock may have ticked before this subscription matched; what arrived is in order,
    # on the schedule's grid of rate / hz of bag time (1 ns: integer rounding of each tick),
    # up to the end. Its QoS keeps the last 10 (as rosbag2's clock does): a subscriber that
    # falls behind on a busy machine loses ticks, so a gap is a whole number of steps; the
    # most common gap is one step (a wrong rate could not give that).
    assert ticks and ticks[-1] == last, f'/clock: {len(ticks)} ticks, last {ticks[-1:]}'
    step = rate / hz * 1e9
    gaps = [b - a for a, b in zip(ticks[:-2], ticks[1:-1])]
    for a, b in zip(ticks[:-2], ticks[1:-1]):
        k = round((b - a) / step)
        assert k >= 1 and abs((b - a) - k * step) <= k, (a, b, step)
    assert sum(abs(g - step) <= 1 for g in gaps) > len(gaps) / 2, (step, gaps[:50])
    # The first tick that arrived is one of the schedule's: first + k step, k whole.
    assert ticks[0] >= first
    assert abs((ticks[0] - first) / step - round((ticks[0] - first) / step)) < 1e-6


@pytest.mark.e2e
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_loop_repeats_until_ctrl_c_and_exits_cleanly(graph, small_bag, tmp_path, sig):
    path, written = small_bag
    slow = _raw(graph, '/slow')
    one = _expected(written, '/slow')
    proc = _player(tmp_path, path, '--topics', '/slow', '--loop', '--rate', '10',
                   '--wait-for-subscribers', '1')
    try:
        graph.spin_until(lambda: len(slow) >= 3 * len(one), HANG_S)
        assert proc.running(), 'the player ended although --loop was given'
    finally:
        status, text = _finish(proc, sig)
    assert len(slow) >= 3 * len(one), _missing('/slow', slow, one * 3)
    passes = [slow[i:i + len(one)] for i in range(0, 3 * len(one), len(one))]
    for n, chunk in enumerate(passes):
        assert chunk == one, f'pass {n}: ' + _missing('/slow', chunk, one)
    assert status == 0, text
    assert 'Traceback' not in text and 'stopped before the end' in text, text


def test_a_missing_or_empty_bag_is_one_error_line(tmp_path):
    (tmp_path / 'empty').mkdir()
    for bag, words in ((tmp_path / 'nothing', 'no such bag'),
                       (tmp_path / 'empty', 'empty folder')):
        for exe in (['bag_player'], ['safe-linkage', 'bag', 'play']):
            done = subprocess.run([str(BIN / exe[0]), *exe[1:], str(bag)],
                                  capture_output=True, text=True, timeout=HANG_S)
            assert done.returncode == 2, done
            assert done.stderr.startswith('error: ') and words in done.stderr, done.stderr
            assert 'Traceback' not in done.stdout + done.stderr
    done = safe_linkage('bag', 'play', tmp_path / 'x', '--rate', '-2', timeout=HANG_S)
    assert done.returncode == 2 and 'rate' in done.stderr and '(0, 1000]' in done.stderr


# -- a recorded suite bag into a fresh monitor ----------------------------------------------

# What the monitor publishes, and what the player does not replay beside it.
_NOT_REPLAYED = {'/clock', '/parameter_events', '/rosout', '/diagnostics', '/impact/report'}


@pytest.fixture(scope='module')
def suite_bag(suite_run):
    """Return the real suite's bag (``safe-linkage run --bag``): a locked and a free impact."""
    return suite_run[0]


def _report_values(msg):
    return {kv.key: kv.value for status in msg.status for kv in status.values}


@pytest.mark.e2e
@pytest.mark.slow
def test_a_suite_bag_played_into_a_fresh_monitor_reports_what_analyze_finds(
        graph, suite_bag, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy._rclpy_pybind11 import NodeNameNonExistentError
    from safe_linkage.analysis.analyze import analyze_bag
    from safe_linkage.bag.reader import open_bag
    from safe_linkage.nodes import topics

    analysis = analyze_bag(suite_bag)
    assert len(analysis.impacts) >= 2, 'the suite bag should hold the locked and free impacts'
    reports = graph.collect(DiagnosticArray, '/' + names.IMPACT_REPORT, topics.REPORT_QOS,
                            _report_values)
    # A player that falls behind on a busy machine delivers one topic later than the
    # other: the monitor waits up to 2 s (stamp time) for the later stream, not 0.2 s; the
    # figures, not the latency, are what this test compares.
    monitor = NodeProcess(tmp_path, 'impact_monitor', 'use_sim_time:=true', 'max_delay:=2.0')
    text = ''
    try:
        # Play what the monitor subscribes to (found in the graph, so a monitor that takes
        # more inputs gets them too), from the bag.
        def inputs():
            try:
                subs = graph.node.get_subscriber_names_and_types_by_node('impact_monitor', '/')
            except NodeNameNonExistentError:  # not discovered yet
                return []
            return sorted(name for name, _ in subs if name not in _NOT_REPLAYED)

        recorded = set(open_bag(suite_bag).topics)
        assert graph.spin_until(lambda: {'/head/accel', '/contact/wrench'} <= set(inputs())), \
            f'impact_monitor did not subscribe; it said:\n{monitor.output()}'
        played = [name for name in inputs() if name in recorded]
        player = _player(tmp_path, suite_bag, '--clock', '--topics', *played,
                         '--wait-for-subscribers', '1', name='suite_player')
        graph.spin_until(lambda: not player.running(), HANG_S)
        status, text = _finish(player)
        assert status == 0, text
        # Every report the monitor sends for the played data (none is ever sent again).
        graph.spin_until(lambda: len(reports) >= len(analysis.impacts), HANG_S)
    finally:
        monitor_status = monitor.stop()
    found = [(i.hic36, i.peak_force_n) for i in analysis.impacts]
    live = [(float(r['hic36']), float(r['peak_force_n'])) for r in reports]
    assert len(live) == len(found), (
        f'impact/report: {len(live)} reports, analyze finds {len(found)} impacts\n'
        f'reports {live}\nanalyze {found}\nplayer:\n{text}\nmonitor:\n{monitor.output()}')
    for n, (report, (hic, force), (hic_live, force_live)) in enumerate(
            zip(reports, found, live), 1):
        # The monitor took every sample of the impact (else it says what it missed)...
        assert (report['force_missing'], report['accel_missing'], report['problems']) == (
            '0', '0', ''), f'impact {n}: {report}'
        # ... so the same samples went through the same detector and HIC (core/events/,
        # core/injury.py) as analyze's: equal to round-off (the report carries every digit).
        assert hic_live == pytest.approx(hic, rel=SHARED_CODE), f'impact {n}: HIC36'
        assert force_live == pytest.approx(force, rel=SHARED_CODE), f'impact {n}: peak force'
    assert monitor_status == 0, monitor.output()
