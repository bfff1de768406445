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
BagWriter against independent readers: rosbags (its own Jazzy type store) and the mcap library.

Messages are real CDR bytes from the ``rosbags`` Jazzy type store (``support.cdr``: no ROS
needed); every expectation is what the test itself wrote, or the rosbag2 layout spelled out
here by hand.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from safe_linkage.bag import BagError, BagWriter, open_bag, QosProfile, read_metadata
from safe_linkage.bag.typedefs import DEFINITION_SEPARATOR, message_definition
from support import cdr
import yaml

T0 = 1_700_000_000_123_456_789
INFINITE = 9_223_372_036_854_775_807
BEST_EFFORT = QosProfile(history='unknown', depth=0, reliability='best_effort',
                         durability='volatile', deadline_ns=INFINITE, lifespan_ns=INFINITE,
                         liveliness='automatic', liveliness_lease_duration_ns=INFINITE)
LATCHED = QosProfile(history='keep_last', depth=1, reliability='reliable',
                     durability='transient_local', liveliness='automatic')


def joint_state(i):
    return cdr.message('sensor_msgs/msg/JointState',
                       header={'stamp': {'sec': 100 + i, 'nanosec': 1000 * i}, 'frame_id': 'base'},
                       name=['theta', 'beta'], position=[0.1 * i, -0.2 * i],
                       velocity=[1.0, 2.0 + i], effort=[0.5, 0.25 * i])


def wrench(i):
    return cdr.message('geometry_msgs/msg/WrenchStamped', header={'frame_id': 'tip'},
                       wrench={'force': {'x': 10.0 * i}, 'torque': {'z': -0.5 * i}})


def accel(i):
    return cdr.message('geometry_msgs/msg/AccelStamped', header={'frame_id': 'head'},
                       accel={'linear': {'y': 9.81 + i}})


def float64(value):
    return cdr.message('std_msgs/msg/Float64', data=value)


SPEC = {  # topic: (type, make, count, qos)
    '/joint_states': ('sensor_msgs/msg/JointState', joint_state, 300, (LATCHED,)),
    '/contact/wrench': ('geometry_msgs/msg/WrenchStamped', wrench, 1200, (BEST_EFFORT,)),
    '/head/accel': ('geometry_msgs/msg/AccelStamped', accel, 500, (BEST_EFFORT, LATCHED)),
    '/linkage/threshold': ('std_msgs/msg/Float64', lambda i: float64(i / 7.0), 40, ()),
}


def write_reference_bag(path, **kwargs):
    """Write SPEC interleaved; return {topic: [(log, publish, bytes)]} as written."""
    written = {topic: [] for topic in SPEC}
    with BagWriter(path, **kwargs) as bag:
        for topic, (msg_type, _, _, qos) in SPEC.items():
            bag.add_topic(topic, msg_type, offered_qos_profiles=qos)
        step = 0
        longest = max(n for _, _, n, _ in SPEC.values())
        for i in range(longest):
            for topic, (_, make, count, _) in SPEC.items():
                if i < count:
                    data = cdr.serialize(make(i))
                    log, pub = T0 + 50_000 * step, T0 + 50_000 * step - 1234
                    bag.write(topic, data, log, pub)
                    written[topic].append((log, pub, data))
                    step += 1
    return written


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    path = tmp_path_factory.mktemp('bags') / 'reference'
    return path, write_reference_bag(path, chunk_size=8192)


def test_folder_layout_is_rosbag2s(reference):
    path, _ = reference
    assert sorted(p.name for p in path.iterdir()) == ['metadata.yaml', 'reference_0.mcap']
    doc = yaml.safe_load((path / 'metadata.yaml').read_text())
    info = doc['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['reference_0.mcap']
    assert info['message_count'] == sum(n for _, _, n, _ in SPEC.values())
    assert info['starting_time'] == {'nanoseconds_since_epoch': T0}
    total = info['message_count']
    assert info['duration'] == {'nanoseconds': 50_000 * (total - 1)}
    assert info['files'] == [{'path': 'reference_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': T0},
                              'duration': {'nanoseconds': 50_000 * (total - 1)},
                              'message_count': total}]
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['custom_data'] is None  # closed: the provisional marker is gone
    first = info['topics_with_message_count'][0]
    assert set(first) == {'topic_metadata', 'message_count'}
    assert set(first['topic_metadata']) == {'name', 'type', 'serialization_format',
                                            'offered_qos_profiles', 'type_description_hash'}
    qos = first['topic_metadata']['offered_qos_profiles'][0]
    assert qos == {'history': 'keep_last', 'depth': 1, 'reliability': 'reliable',
                   'durability': 'transient_local', 'deadline': {'sec': 0, 'nsec': 0},
                   'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 'automatic',
                   'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
                   'avoid_ros_namespace_conventions': False}


def test_rosbags_reads_topics_counts_qos_and_values(reference):
    path, written = reference
    store = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(path) as bag:
        assert bag.message_count == sum(len(v) for v in written.values())
        assert bag.ros_distro == 'jazzy' or bag.ros_distro == os.environ.get('ROS_DISTRO')
        by_topic = {c.topic: c for c in bag.connections}
        assert set(by_topic) == set(SPEC)
        for topic, (msg_type, _, count, qos) in SPEC.items():
            conn = by_topic[topic]
            assert conn.msgtype == msg_type
            assert conn.msgcount == count
            assert conn.ext.serialization_format == 'cdr'
            got = conn.ext.offered_qos_profiles
            assert [(q.reliability.name, q.durability.name, q.depth) for q in got] == [
                (p.reliability.upper(), p.durability.upper(), p.depth) for p in qos]
            # the type hash computed by rosbags from its own definitions
            assert conn.digest == store.hash_rihs01(msg_type)
        seen = {topic: [] for topic in SPEC}
        for conn, timestamp, raw in bag.messages():
            seen[conn.topic].append((timestamp, bytes(raw)))
        for topic, rows in written.items():
            assert seen[topic] == [(log, data) for log, _, data in rows]
        # decode with rosbags' own Jazzy definitions and compare with what was built
        for conn, _, raw in bag.messages(connections=[by_topic['/joint_states']]):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if msg.header.stamp.sec == 107:
                assert list(msg.name) == ['theta', 'beta']
                assert list(msg.position) == [0.1 * 7, -0.2 * 7]  # bit for bit
                assert msg.header.stamp.nanosec == 7000
        values = [store.deserialize_cdr(raw, 'std_msgs/msg/Float64').data
                  for _, _, raw in bag.messages(connections=[by_topic['/linkage/threshold']])]
        assert values == [i / 7.0 for i in range(40)]


def test_mcap_indexed_and_streaming_readers_agree(reference):
    path, written = reference
    file = path / 'reference_0.mcap'
    with open(file, 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        assert header.profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == sum(len(v) for v in written.values())
        assert len(summary.chunk_indexes) > 3  # small chunks
        assert all(ci.message_index_length > 0 for ci in summary.chunk_indexes)
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            t: 'ros2msg' for t, _, _, _ in SPEC.values()}
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        assert yaml.safe_load(summary.channels[3].metadata['offered_qos_profiles'])[1][
            'durability'] == 'transient_local'
        rosbag2_records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
        assert len(rosbag2_records) == 2  # at open and at close, as rosbag2 does
        final = yaml.safe_load(rosbag2_records[-1].metadata['serialized_metadata'])
        assert final['message_count'] == summary.statistics.message_count
        indexed = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            indexed.setdefault(channel.topic, []).append(
                (message.log_time, message.publish_time, message.data, message.sequence))
    for topic, rows in written.items():
        assert [r[:3] for r in indexed[topic]] == rows
        assert [r[3] for r in indexed[topic]] == list(range(1, len(rows) + 1))
    streamed = [r for r in StreamReader(str(file), validate_crcs=True).records
                if type(r).__name__ == 'Message']
    assert len(streamed) == summary.statistics.message_count


def test_schema_is_rosbag2s_concatenated_definition():
    share = Path(sys.prefix) / 'share'

    def msg(pkg, name):
        return (share / pkg / 'msg' / f'{name}.msg').read_text()

    # Dependencies depth first, each level in sorted order, each type once.
    expected = msg('geometry_msgs', 'WrenchStamped')
    for pkg, name in (('geometry_msgs', 'Wrench'), ('geometry_msgs', 'Vector3'),
                      ('std_msgs', 'Header'), ('builtin_interfaces', 'Time')):
        expected += '\n' + '=' * 80 + '\n' + f'MSG: {pkg}/{name}\n' + msg(pkg, name)
    got = message_definition('geometry_msgs/msg/WrenchStamped')
    assert DEFINITION_SEPARATOR == '=' * 80 + '\n'
    assert got.text == expected
    assert got.encoding == 'ros2msg'
    parsed = get_types_from_msg(got.text, 'geometry_msgs/msg/WrenchStamped')
    assert set(parsed) == {'geometry_msgs/msg/WrenchStamped', 'geometry_msgs/msg/Wrench',
                           'geometry_msgs/msg/Vector3', 'std_msgs/msg/Header',
                           'builtin_interfaces/msg/Time'}


def test_unknown_type_is_a_clear_error(tmp_path):
    with pytest.raises(BagError, match='no definition of no_such_pkg/msg/Thing'):
        message_definition('no_such_pkg/msg/Thing')
    with pytest.raises(BagError, match='not of the form'):
        message_definition('Float64')
    with BagWriter(tmp_path / 'b') as bag:
        with pytest.raises(BagError, match='no_such_pkg'):
            bag.add_topic('/t', 'no_such_pkg/msg/Thing')
        with pytest.raises(BagError, match='was not added'):
            bag.write('/nope', b'\x00\x01\x00\x00', 1)


def test_a_bag_is_never_overwritten(tmp_path, reference):
    target = tmp_path / 'taken'
    target.mkdir()
    (target / 'keep.txt').write_text('mine')
    with pytest.raises(BagError, match='already exists'):
        BagWriter(target)
    assert [p.name for p in target.iterdir()] == ['keep.txt']
    file_target = tmp_path / 'a_file'
    file_target.write_text('x')
    with pytest.raises(BagError, match='already exists'):
        BagWriter(file_target)
    assert file_target.read_text() == 'x'


def test_provisional_metadata_is_written_on_open_and_cleared_on_close(tmp_path):
    bag = BagWriter(tmp_path / 'p')
    bag.add_topic('/linkage/locked', 'std_msgs/msg/Float64')
    early = read_metadata(tmp_path / 'p')
    assert early.provisional
    assert [t.topic_metadata.name for t in early.topics_with_message_count] == [
        '/linkage/locked']
    bag.write('/linkage/locked', cdr.serialize(float64(1.0)), T0)
    bag.close()
    assert not read_metadata(tmp_path / 'p').provisional
    assert bag.close().message_count == 1  # closing twice is harmless


CRASH_SCRIPT = textwrap.dedent("""
    import sys, time
    from rosbags.typesys import get_typestore, Stores
    from safe_linkage.bag import BagWriter
    store = get_typestore(Stores.ROS2_JAZZY)
    Float64 = store.types['std_msgs/msg/Float64']

    clock = [0.0]
    bag = BagWriter(sys.argv[1], flush_period_s=1.0, chunk_size=1 << 30,
                    monotonic=lambda: clock[0])
    bag.add_topic('/linkage/threshold', 'std_msgs/msg/Float64')
    for i in range(250):
        clock[0] = 0.01 * i     # 10 ms between messages on the writer's clock
        data = bytes(store.serialize_cdr(Float64(data=float(i)), 'std_msgs/msg/Float64'))
        bag.write('/linkage/threshold', data, 1_000_000_000 + 10_000_000 * i)
    print('written', flush=True)
    time.sleep(60)
""")


def test_a_killed_writer_loses_at_most_the_flush_period(tmp_path):
    path = tmp_path / 'crashed'
    proc = subprocess.Popen([sys.executable, '-c', CRASH_SCRIPT, str(path)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'written'
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    reader = open_bag(path)
    assert not reader.finalised
    assert any('not finalised' in w for w in reader.warnings)
    values = [reader.decode(m).data for m in reader.messages()]
    # The chunk size never fills, so only the time rule flushed: with a 1 s period on a
    # clock stepping 10 ms per message, at most the last 100 messages may be lost.
    assert values == [float(i) for i in range(len(values))]
    assert 250 - 100 <= len(values) < 250


def test_data_reaches_the_file_when_writes_pause(tmp_path):
    bag = BagWriter(tmp_path / 'idle', flush_period_s=0.2, chunk_size=1 << 30)
    try:
        bag.add_topic('/x', 'std_msgs/msg/Float64')
        for i in range(5):
            bag.write('/x', cdr.serialize(float64(float(i))), T0 + i)
        deadline = time.monotonic() + 20.0
        count = 0
        while time.monotonic() < deadline:
            count = open_bag(tmp_path / 'idle').message_count
            if count == 5:
                break
            time.sleep(0.05)
        assert count == 5
    finally:
        bag.close()
