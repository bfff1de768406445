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
The bag recorder on a real, isolated rclpy graph.

The recorder runs as its own process (``bag_recorder`` console script), bounded in time and
ended by its PID with SIGINT, SIGTERM or SIGKILL; the publishers run in this process. Bags
are read back with rosbags and compared with what was published here. One case embeds
``BagRecorder`` with a publisher node in one process on a MultiThreadedExecutor.
"""

import signal
import subprocess
import time

from geometry_msgs.msg import WrenchStamped
import pytest
import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from safe_linkage.bag import open_bag
from safe_linkage.nodes.bag_recorder import BagRecorder
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger
from support import BIN, NodeProcess
from support.graph import RESEND

pytestmark = pytest.mark.e2e

STORE = get_typestore(Stores.ROS2_JAZZY)
TIMEOUT = 30.0


def start_recorder(tmp_path, *params):
    """Start a ``bag_recorder`` process."""
    return NodeProcess(tmp_path, 'bag_recorder', *params, name='bag_recorder')


def recorded(bag, topic):
    """Return how many messages of ``topic`` have reached the bag's file so far."""
    try:
        return sum(1 for _ in open_bag(bag).messages([topic]))
    except Exception:  # not written yet, or a chunk half-flushed: nothing countable yet
        return 0


def recorded_data(bag, topic):
    """Return the ``data`` of every message of ``topic`` in the bag's file so far."""
    try:
        reader = open_bag(bag)
        return [reader.decode(m).data for m in reader.messages([topic])]
    except Exception:  # not written yet, or a chunk half-flushed
        return []


def wait_recorded(graph, bag, counts):
    """Spin until the bag holds at least ``counts[topic]`` messages of every topic."""
    return graph.spin_until(lambda: all(recorded(bag, t) >= n for t, n in counts.items()),
                            timeout=TIMEOUT, step=0.25)


def wrench(i):
    msg = WrenchStamped()
    msg.header.frame_id = 'tip'
    msg.wrench.force.x = float(i)
    return msg


def rosbags_values(path):
    """Return {topic: [decoded, ...]} and the connections, read by rosbags."""
    out = {}
    with RosbagsReader(path) as bag:
        conns = {c.topic: c for c in bag.connections}
        for conn, _, raw in bag.messages():
            out.setdefault(conn.topic, []).append(STORE.deserialize_cdr(raw, conn.msgtype))
    return out, conns


def test_records_best_effort_latched_and_late_topics_then_sigint(tmp_path, graph):
    node = graph.node
    latched = node.create_publisher(Float64, 'linkage/threshold', QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(Float64(data=37.0))  # before the recorder exists
    fast = node.create_publisher(WrenchStamped, 'contact/wrench', QoSProfile(
        depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    bag = tmp_path / 'run'
    rec = start_recorder(tmp_path, f'bag_path:={bag}')
    try:
        # Matched, not only seen: the recorder subscribes to its topics at start with the
        # suite's QoS, and again, best effort, once it sees this publisher.
        assert graph.spin_until(lambda: fast.get_subscription_count() > 0
                                and graph.subscribed('/linkage/threshold'))
        for i in range(200):
            fast.publish(wrench(i))
            graph.executor.spin_once(timeout_sec=0.002)
        # a topic that appears only now
        late = node.create_publisher(String, 'impact/report', 10)
        # Matched: the recorder subscribed at start with the suite's type for this name, and
        # subscribes again with this publisher's.
        assert graph.spin_until(lambda: late.get_subscription_count() > 0)
        for i in range(20):
            late.publish(String(data=f'impact {i}'))
        # Stop once the recorder has written what was published (it flushes every second);
        # if it never does, the comparisons below say what is missing.
        wait_recorded(graph, bag, {'/contact/wrench': 200, '/impact/report': 20})
    finally:
        code = rec.stop(signal.SIGINT)
    assert code == 0, rec.output()
    reader = open_bag(bag)
    assert reader.warnings == () and reader.finalised
    values, conns = rosbags_values(bag)
    assert [m.data for m in values['/linkage/threshold']] == [37.0]
    forces = [m.wrench.force.x for m in values['/contact/wrench']]
    assert forces == [float(i) for i in range(200)]
    assert [m.data for m in values['/impact/report']] == [f'impact {i}' for i in range(20)]
    topics = reader.topics
    offered = topics['/contact/wrench'].topic_metadata.offered_qos_profiles
    assert [q.reliability for q in offered] == ['best_effort']
    offered = topics['/linkage/threshold'].topic_metadata.offered_qos_profiles
    assert [(q.reliability, q.durability) for q in offered] == [('reliable', 'transient_local')]
    graph_hash = str(node.get_publishers_info_by_topic('/contact/wrench')[0].topic_type_hash)
    assert conns['/contact/wrench'].digest == graph_hash
    assert conns['/contact/wrench'].msgtype == 'geometry_msgs/msg/WrenchStamped'


def test_sigkill_leaves_a_readable_bag_that_reindex_finalises(tmp_path, graph):
    pub = graph.node.create_publisher(Float64, 'tensor_motor/position', 100)
    bag = tmp_path / 'killed'
    rec = start_recorder(tmp_path, f'bag_path:={bag}', 'topics:=[tensor_motor/position]')
    published = 0
    try:
        # Matched, not only seen: the recorder subscribes at start, before this publisher.
        assert graph.spin_until(lambda: pub.get_subscription_count() > 0)
        # The publisher has matched the recorder; the recorder may not have matched the
        # publisher yet (discovery runs both ways, and a volatile sample sent before is not
        # for it). A marker until one reached the file, so both sides are matched.
        deadline = time.monotonic() + TIMEOUT
        while open_bag(bag).message_count == 0 and time.monotonic() < deadline:
            pub.publish(Float64(data=-1.0))
            graph.executor.spin_once(timeout_sec=0.05)
        assert open_bag(bag).message_count > 0, 'no marker reached the bag'
        markers = open_bag(bag).message_count
        deadline = time.monotonic() + TIMEOUT
        # publish until some data has reached the file (the writer flushes every second)
        while time.monotonic() < deadline:
            for _ in range(50):
                pub.publish(Float64(data=float(published)))
                published += 1
            graph.executor.spin_once(timeout_sec=0.05)
            if open_bag(bag).message_count >= markers + 100:
                break
    finally:
        code = rec.stop(signal.SIGKILL)
    assert code == -signal.SIGKILL
    crashed = open_bag(bag)
    assert not crashed.finalised
    assert any('not finalised' in w for w in crashed.warnings)
    everything = [crashed.decode(m).data for m in crashed.messages()]
    # The markers first (reliable and in order: none after the first numbered sample).
    got = everything[everything.index(0.0):] if 0.0 in everything else []
    assert set(everything[:len(everything) - len(got)]) == {-1.0}
    assert len(got) >= 100
    assert got == [float(i) for i in range(len(got))]  # in order, no gap, a prefix
    done = subprocess.run([str(BIN / 'safe-linkage'), 'bag', 'reindex', str(bag)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    clean = open_bag(bag)
    assert clean.warnings == () and clean.finalised
    values, _ = rosbags_values(bag)
    assert [m.data for m in values['/tensor_motor/position']] == everything


def test_sigterm_finalises_like_sigint(tmp_path, graph):
    pub = graph.node.create_publisher(Float64, 'arm/payload', 10)
    bag = tmp_path / 'term'
    rec = start_recorder(tmp_path, f'bag_path:={bag}', 'topics:=[arm/payload]')
    try:
        # Matched: the suite's arm/payload is latched, this publisher not (subscribed again).
        assert graph.spin_until(lambda: pub.get_subscription_count() > 0)
        for i in range(10):
            pub.publish(Float64(data=0.5 * i))
        wait_recorded(graph, bag, {'/arm/payload': 10})
    finally:
        code = rec.stop(signal.SIGTERM)
    assert code == 0, rec.output()
    values, _ = rosbags_values(bag)
    assert [m.data for m in values['/arm/payload']] == [0.5 * i for i in range(10)]


def test_start_stop_services_and_never_overwrite(tmp_path, graph):
    bag = tmp_path / 'svc'
    rec = NodeProcess(tmp_path, 'bag_recorder', f'bag_path:={bag}', 'autostart:=false',
                      'topics:=[linkage/locked]', name='svc_recorder')
    pub = graph.node.create_publisher(Float64, 'linkage/locked', 10)
    try:
        # Stopping a recorder that is not recording changes nothing: safe to send twice.
        stopped = graph.call(Trigger, '/svc_recorder/stop', Trigger.Request(), resend=RESEND)
        assert not stopped.success and 'not recording' in stopped.message
        assert not bag.exists()
        started = graph.call(Trigger, '/svc_recorder/start', Trigger.Request())
        assert started.success and str(bag) in started.message
        assert graph.spin_until(lambda: graph.subscribed('/linkage/locked'))
        for i in range(5):
            pub.publish(Float64(data=float(i)))
        wait_recorded(graph, bag, {'/linkage/locked': 5})
        again = graph.call(Trigger, '/svc_recorder/start', Trigger.Request())
        assert not again.success and 'already recording' in again.message
        stopped = graph.call(Trigger, '/svc_recorder/stop', Trigger.Request())
        assert stopped.success and '5 messages' in stopped.message
        assert open_bag(bag).finalised
        before = {p.name: p.read_bytes() for p in bag.iterdir()}
        refused = graph.call(Trigger, '/svc_recorder/start', Trigger.Request())
        assert not refused.success and 'already exists' in refused.message
        assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    finally:
        code = rec.stop(signal.SIGINT)
    assert code == 0, rec.output()


def test_default_bag_path_is_timestamped_in_the_working_dir(tmp_path, graph):
    rec = start_recorder(tmp_path, 'topics:=[motion/plan]')
    try:
        assert graph.spin_until(lambda: any(tmp_path.glob('safe_linkage_*/metadata.yaml')))
    finally:
        assert rec.stop(signal.SIGINT) == 0
    (bag,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert bag.name.startswith('safe_linkage_') and len(bag.name) == len(
        'safe_linkage_2026_01_31-23_59_59')
    assert (bag / f'{bag.name}_0.mcap').is_file()
    assert open_bag(bag).finalised


def test_use_sim_time_takes_log_times_from_clock(tmp_path, graph):
    clock = graph.node.create_publisher(Clock, '/clock', 10)
    pub = graph.node.create_publisher(Float64, 'tip/twist_speed', 10)
    bag = tmp_path / 'sim'
    sim_s = 4242

    def tick():
        msg = Clock()
        msg.clock.sec = sim_s
        clock.publish(msg)

    rec = start_recorder(tmp_path, f'bag_path:={bag}', 'use_sim_time:=true',
                         'topics:=[/clock, tip/twist_speed]')
    try:
        assert graph.spin_until(lambda: graph.subscribed('/tip/twist_speed')
                                and graph.subscribed('/clock', 2))
        # Warm up until a probe (-1) is in the bag at the simulated time: then the
        # recorder's clock follows /clock and its subscription has matched this publisher.
        deadline = time.monotonic() + TIMEOUT

        def warm():
            try:
                return any(m.log_time_ns == sim_s * 1_000_000_000
                           for m in open_bag(bag).messages(['/tip/twist_speed']))
            except Exception:  # not written yet, or a chunk half-flushed
                return False

        while time.monotonic() < deadline and not warm():
            tick()
            pub.publish(Float64(data=-1.0))
            graph.spin_until(lambda: False, timeout=0.1)
        for i in range(5):
            pub.publish(Float64(data=float(i)))
            tick()
        assert graph.spin_until(lambda: 4.0 in recorded_data(bag, '/tip/twist_speed'),
                                timeout=TIMEOUT, step=0.25)
    finally:
        assert rec.stop(signal.SIGINT) == 0
    reader = open_bag(bag)
    messages = [(reader.decode(m).data, m.log_time_ns)
                for m in reader.messages(['/tip/twist_speed'])]
    warm_up = [v for v, _ in messages].index(0.0)
    assert messages[warm_up:] == [(float(i), sim_s * 1_000_000_000) for i in range(5)]


def test_embedded_in_a_multithreaded_process(tmp_path):
    context = rclpy.context.Context()
    rclpy.init(context=context)
    bag = tmp_path / 'embedded'
    try:
        recorder = BagRecorder(context=context, parameter_overrides=[
            rclpy.parameter.Parameter('bag_path', value=str(bag)),
            rclpy.parameter.Parameter('topics', value=['visualization_markers_count'])])
        source = rclpy.create_node('source', context=context)
        pub = source.create_publisher(Float64, 'visualization_markers_count', 10)
        executor = MultiThreadedExecutor(num_threads=2, context=context)
        executor.add_node(recorder)
        executor.add_node(source)
        deadline = time.monotonic() + TIMEOUT
        while not recorder.recorded_topics and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert recorder.recorded_topics == ('/visualization_markers_count',)
        # Discovery is asymmetric: the publisher can see the subscription before the
        # recorder's reader has matched it. Warm up with -1 until one arrives, then count.
        deadline = time.monotonic() + TIMEOUT
        while (recorder.recorded('/visualization_markers_count') < 1
               and time.monotonic() < deadline):
            pub.publish(Float64(data=-1.0))
            executor.spin_once(timeout_sec=0.05)
        for i in range(30):
            pub.publish(Float64(data=float(i)))
            executor.spin_once(timeout_sec=0.01)
        # Until the last value is in the bag (it flushes every second), bounded.
        deadline = time.monotonic() + TIMEOUT
        while (29.0 not in recorded_data(bag, '/visualization_markers_count')
               and time.monotonic() < deadline):
            for _ in range(5):
                executor.spin_once(timeout_sec=0.05)
        recorder.close()
        executor.shutdown()
        source.destroy_node()
        recorder.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    values, _ = rosbags_values(bag)
    data = [m.data for m in values['/visualization_markers_count']]
    warm_up = data.index(0.0)
    assert warm_up >= 1 and set(data[:warm_up]) == {-1.0}
    assert data[warm_up:] == [float(i) for i in range(30)]


#: Moments of a recorder's start-up, each an event seen from outside: (name, whether the bag
#: exists by then, the event). Signalled at once, Python may not have imported the package
#: yet; the others come once the bag is being opened or open.
START_UP = [
    ('at once', False, lambda run, rec: True),
    ('its bag folder exists', True, lambda run, rec: any(run.glob('safe_linkage_*'))),
    ('its provisional metadata.yaml exists', True,
     lambda run, rec: any(run.glob('safe_linkage_*/metadata.yaml'))),
    ('its MCAP file exists', True, lambda run, rec: any(run.glob('safe_linkage_*/*.mcap'))),
    ('it has said where it records', True, lambda run, rec: 'recording to' in rec.output()),
]


@pytest.mark.parametrize('moment, opened, event', START_UP, ids=[m[0] for m in START_UP])
def test_sigint_at_any_moment_of_start_up_leaves_no_unfinalised_bag(tmp_path, moment,
                                                                    opened, event):
    """
    Ctrl-C while the process builds the node or opens the bag: a clean exit, bag finalised.

    Each moment is an event (a file appears, a line is logged), polled every 2 ms and
    bounded in time, not a delay that a busy machine stretches. Before the interpreter has
    set up its handler, SIGINT's default action ends the process (status -SIGINT); before
    it has imported the package, Python's own KeyboardInterrupt does (status 1): no bag
    exists yet then. Once the bag exists, the exit is clean (status 0) and the bag
    finalised.
    """
    rec = start_recorder(tmp_path, 'topics:=[motion/plan]')
    deadline = time.monotonic() + TIMEOUT
    while not event(tmp_path, rec):
        assert rec.running() and time.monotonic() < deadline, (moment, rec.output())
        time.sleep(0.002)
    status = rec.stop(signal.SIGINT)
    bags = list(tmp_path.glob('safe_linkage_*'))
    if opened:
        assert bags, (moment, rec.output())
    if status != 0:
        assert not opened and not bags, (status, rec.output())
        assert status == -signal.SIGINT or (status == 1 and 'KeyboardInterrupt' in
                                            rec.output()), (status, rec.output())
        return
    assert 'Traceback' not in rec.output()
    for bag in bags:
        assert open_bag(bag).finalised, (moment, rec.output())


def test_messages_a_writer_dropped_are_said_lost_never_silently_missing(tmp_path, graph):
    """
    A writer keeping only 10 messages bursts 5,000: the recorder cannot take them as fast.

    Whatever the machine, every message is in the bag or counted lost: the recorder's
    closing line says how many messages of that topic the middleware reported lost, and the
    bag plus that count is exactly what was published. The burst starts once a probe has
    reached the bag (then the recorder's reader has matched this writer: discovery is
    asymmetric, and what a writer sends before the reader has matched it is neither
    delivered nor counted lost).
    """
    import re
    from rclpy.qos import HistoryPolicy
    from rclpy.serialization import serialize_message
    pub = graph.node.create_publisher(Float64, 'arm/payload', QoSProfile(
        depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE))
    bag = tmp_path / 'burst'
    rec = start_recorder(tmp_path, f'bag_path:={bag}', 'topics:=[arm/payload]')
    published = 5000
    try:
        assert graph.spin_until(lambda: graph.subscribed('/arm/payload')
                                and pub.get_subscription_count() > 0)
        deadline = time.monotonic() + TIMEOUT
        while -1.0 not in recorded_data(bag, '/arm/payload'):
            assert time.monotonic() < deadline, f'no probe recorded:\n{rec.output()}'
            pub.publish(Float64(data=-1.0))
            graph.spin_for(0.1)
        for i in range(published):
            pub.publish(serialize_message(Float64(data=float(i))))
        # Until the last one is in the bag or the writer has long given up resending.
        graph.spin_until(lambda: float(published - 1) in recorded_data(bag, '/arm/payload'),
                         timeout=15.0, step=0.5)
    finally:
        code = rec.stop(signal.SIGINT)
    assert code == 0, rec.output()
    got = [m.data for m in rosbags_values(bag)[0].get('/arm/payload', []) if m.data >= 0.0]
    # What arrived came in order, once each.
    assert got == sorted(set(got))
    said = re.search(r'LOST before recording: (?:\S+ \d+, )*/arm/payload (\d+)', rec.output())
    lost = int(said.group(1)) if said else 0
    print(f'recorded {len(got)} of {published}, {lost} said lost')
    assert len(got) + lost == published, (
        f'{published - len(got)} messages missing from the bag, {lost} said lost:\n'
        + rec.output())
