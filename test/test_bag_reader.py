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
BagReader, reindex and ``safe-linkage bag info|reindex`` on good, crashed and broken bags.

A crashed bag is made the way a crash makes one: the folder of a writer that was never
closed, copied as the operating system holds it, optionally cut inside its last chunk.
Broken bags are made by damaging a good one on purpose. The CLI runs as a real process.
"""

import os
import shutil

from mcap.reader import make_reader
import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from safe_linkage.bag import BagError, BagWriter, format_info, open_bag, reindex
from support import safe_linkage
from support.cdr import message, serialize
import yaml

T0 = 1_700_000_000_123_456_789


def wrench(i):
    return message('geometry_msgs/msg/WrenchStamped',
                   header={'frame_id': 'tip', 'stamp': {'sec': i}},
                   wrench={'force': {'z': 3.0 * i}})


def float64(value):
    return message('std_msgs/msg/Float64', data=value)


def fill(bag, n_wrench=600, n_float=60):
    bag.add_topic('/contact/wrench', 'geometry_msgs/msg/WrenchStamped')
    bag.add_topic('/preload_controller/required_threshold', 'std_msgs/msg/Float64')
    for i in range(n_wrench):
        bag.write('/contact/wrench', serialize(wrench(i)), T0 + 1_000_000 * i)
        if i % 10 == 0:
            bag.write('/preload_controller/required_threshold',
                      serialize(float64(i / 10)), T0 + 1_000_000 * i + 1)


@pytest.fixture
def good(tmp_path):
    path = tmp_path / 'good'
    with BagWriter(path, chunk_size=4096) as bag:
        fill(bag)
    return path


@pytest.fixture
def crashed(tmp_path):
    """Return (folder, n_complete) for a bag whose writer died after flushing."""
    live = tmp_path / 'live'
    bag = BagWriter(live, chunk_size=4096)
    fill(bag)
    bag.flush()
    copy = tmp_path / 'crashed'
    shutil.copytree(live, copy)
    bag.close()
    os.rename(copy / 'live_0.mcap', copy / 'crashed_0.mcap')
    meta = yaml.safe_load((copy / 'metadata.yaml').read_text())
    meta['rosbag2_bagfile_information']['relative_file_paths'] = ['crashed_0.mcap']
    (copy / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    return copy, 660


def cli(*args, cwd=None):
    return safe_linkage(*args, cwd=cwd, utc=True)


def test_reader_gives_topics_counts_and_decoded_values(good):
    bag = open_bag(good)
    assert bag.warnings == ()
    assert bag.finalised
    assert bag.message_count == 660
    topics = bag.topics
    assert {n: (t.topic_metadata.type, t.message_count) for n, t in topics.items()} == {
        '/contact/wrench': ('geometry_msgs/msg/WrenchStamped', 600),
        '/preload_controller/required_threshold': ('std_msgs/msg/Float64', 60)}
    forces = [(m.log_time_ns, bag.decode(m).wrench.force.z)
              for m in bag.messages(topics=['/contact/wrench'])]
    assert forces == [(T0 + 1_000_000 * i, 3.0 * i) for i in range(600)]
    first = next(bag.messages(['/preload_controller/required_threshold']))
    assert first == ('/preload_controller/required_threshold', 'std_msgs/msg/Float64',
                     T0 + 1, T0 + 1, serialize(float64(0.0)))
    assert bag.start_time_ns == T0 and bag.end_time_ns == T0 + 1_000_000 * 599
    with pytest.raises(BagError, match='no topic /nope'):
        list(bag.messages(['/nope']))


def test_a_bare_mcap_file_is_read_too(good):
    bag = open_bag(good / 'good_0.mcap')
    assert bag.message_count == 660 and bag.finalised and bag.warnings == ()


def test_crashed_bag_reads_with_a_warning_then_reindexes(crashed):
    path, n = crashed
    before = open_bag(path)
    assert not before.finalised
    assert any('not finalised' in w for w in before.warnings)
    assert before.message_count == n
    assert sum(1 for _ in before.messages()) == n
    # the mcap library cannot use it as an indexed file
    with open(path / 'crashed_0.mcap', 'rb') as stream:
        with pytest.raises(Exception):
            make_reader(stream).get_summary().statistics.message_count
    result = reindex(path)
    assert result.rewritten == ('crashed_0.mcap',)
    after = open_bag(path)
    assert after.warnings == () and after.finalised
    assert [bytes(m.data) for m in after.messages()] == [bytes(m.data)
                                                         for m in before.messages()]
    with open(path / 'crashed_0.mcap', 'rb') as stream:
        assert make_reader(stream).get_summary().statistics.message_count == n
    with RosbagsReader(path) as independent:
        assert independent.message_count == n
        assert {c.topic: c.msgcount for c in independent.connections} == {
            '/contact/wrench': 600, '/preload_controller/required_threshold': 60}


def test_cut_inside_the_last_chunk_keeps_every_complete_chunk(crashed):
    path, n = crashed
    file = path / 'crashed_0.mcap'
    data = file.read_bytes()
    file.write_bytes(data[:len(data) - 1500])  # inside the last chunk
    bag = open_bag(path)
    assert any('skipped the last' in w for w in bag.warnings)
    decoded = [bag.decode(m).wrench.force.z for m in bag.messages(['/contact/wrench'])]
    assert 0 < len(decoded) < 600
    assert decoded == [3.0 * i for i in range(len(decoded))]  # a prefix, intact
    reindex(path)
    assert open_bag(path).warnings == ()
    assert open_bag(path).topics['/contact/wrench'].message_count == len(decoded)


def test_no_metadata_yaml_is_a_warning_not_an_error(crashed):
    path, n = crashed
    (path / 'metadata.yaml').unlink()
    bag = open_bag(path)
    assert any('no metadata.yaml' in w for w in bag.warnings)
    assert bag.message_count == n
    reindex(path)
    assert open_bag(path).warnings == ()


def test_info_text_has_the_form_of_ros2_bag_info(good):
    done = cli('bag', 'info', str(good))
    assert done.returncode == 0, done.stderr
    assert done.stderr == ''
    lines = done.stdout.splitlines()
    size = sum(p.stat().st_size for p in good.iterdir())
    expected_size = f'{size / 1024:.1f} KiB'
    assert lines[0] == ''
    assert lines[1:9] == [
        'Files:             good_0.mcap',
        f'Bag size:          {expected_size}',
        'Storage id:        mcap',
        f'ROS Distro:        {os.environ.get("ROS_DISTRO") or "jazzy"}',
        'Duration:          0.599000000s',
        'Start:             Nov 14 2023 22:13:20.123456789 (1700000000.123456789)',
        'End:               Nov 14 2023 22:13:20.722456789 (1700000000.722456789)',
        'Messages:          660',
    ]
    assert lines[9] == ('Topic information: Topic: /contact/wrench | Type: '
                        'geometry_msgs/msg/WrenchStamped | Count: 600 | '
                        'Serialization Format: cdr')
    assert lines[10] == (' ' * 19 + 'Topic: /preload_controller/required_threshold | Type: '
                         'std_msgs/msg/Float64 | Count: 60 | Serialization Format: cdr')
    assert lines[11:] == ['Service:           0', 'Service information: ']
    assert format_info(open_bag(good)).splitlines() == lines[:2] + lines[2:]


def test_cli_info_and_reindex_on_a_crashed_bag(crashed):
    path, n = crashed
    info = cli('bag', 'info', str(path))
    assert info.returncode == 0
    assert 'warning: ' in info.stderr and 'not finalised' in info.stderr
    assert f'Messages:          {n}' in info.stdout
    done = cli('bag', 'reindex', str(path))
    assert done.returncode == 0, done.stderr
    assert f'{n} messages on 2 topics' in done.stdout
    clean = cli('bag', 'info', str(path))
    assert clean.returncode == 0 and clean.stderr == ''


def _damage(kind, good, tmp_path):
    file = good / 'good_0.mcap'
    if kind == 'empty folder':
        (tmp_path / 'empty').mkdir()
        return tmp_path / 'empty', 'empty folder'
    if kind == 'not a bag':
        other = tmp_path / 'notes.txt'
        other.write_text('hello\n')
        return other, 'not an MCAP file'
    if kind == 'folder of other files':
        folder = tmp_path / 'photos'
        folder.mkdir()
        (folder / 'a.jpg').write_bytes(b'\xff\xd8\xff')
        return folder, 'not a bag'
    if kind == 'truncated header':
        file.write_bytes(file.read_bytes()[:20])
        return good, 'truncated MCAP'
    if kind == 'truncated finalised file':
        data = file.read_bytes()
        file.write_bytes(data[:len(data) // 2])
        return good, 'disagrees with the files'
    if kind == 'corrupted chunk':
        data = bytearray(file.read_bytes())
        at = len(data) // 3
        data[at:at + 8] = bytes(b ^ 0x5A for b in data[at:at + 8])
        file.write_bytes(bytes(data))
        return good, 'damaged MCAP'
    if kind == 'bad magic':
        data = bytearray(file.read_bytes())
        data[1:5] = b'JUNK'
        file.write_bytes(bytes(data))
        return good, 'not an MCAP file'
    if kind == 'metadata count disagrees':
        meta = yaml.safe_load((good / 'metadata.yaml').read_text())
        meta['rosbag2_bagfile_information']['topics_with_message_count'][0][
            'message_count'] += 5
        meta['rosbag2_bagfile_information']['message_count'] += 5
        (good / 'metadata.yaml').write_text(yaml.safe_dump(meta))
        return good, 'disagrees with the files'
    if kind == 'metadata lists a missing file':
        file.rename(good / 'elsewhere.mcap')
        return good, 'which is missing'
    if kind == 'metadata not yaml':
        (good / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
        return good, 'not valid YAML'
    raise AssertionError(kind)


BROKEN = ['empty folder', 'not a bag', 'folder of other files', 'truncated header',
          'truncated finalised file', 'corrupted chunk', 'bad magic',
          'metadata count disagrees', 'metadata lists a missing file', 'metadata not yaml']


@pytest.mark.parametrize('kind', BROKEN)
def test_broken_bag_raises_bag_error_naming_the_path(kind, good, tmp_path):
    target, what = _damage(kind, good, tmp_path)
    with pytest.raises(BagError) as caught:
        open_bag(target)
    message = str(caught.value)
    assert what in message
    assert str(target) in message
    assert '\n' not in message


@pytest.mark.parametrize('kind', BROKEN)
def test_cli_bag_info_on_a_broken_bag_prints_one_error_line(kind, good, tmp_path):
    target, what = _damage(kind, good, tmp_path)
    done = cli('bag', 'info', str(target))
    assert done.returncode == 2
    assert done.stdout == ''
    assert done.stderr.count('\n') == 1, done.stderr
    assert done.stderr.startswith(f'error: {target}')
    assert what in done.stderr


@pytest.mark.parametrize('kind', ['empty folder', 'not a bag', 'folder of other files',
                                  'truncated header', 'corrupted chunk', 'bad magic'])
def test_cli_bag_reindex_on_a_broken_bag_prints_one_error_line(kind, good, tmp_path):
    target, _ = _damage(kind, good, tmp_path)
    before = {p.name: p.read_bytes() for p in target.iterdir()} if target.is_dir() else None
    done = cli('bag', 'reindex', str(target))
    assert done.returncode == 2
    assert done.stderr.count('\n') == 1 and done.stderr.startswith(f'error: {target}')
    assert 'Traceback' not in done.stderr
    if before is not None:  # nothing was changed
        assert {p.name: p.read_bytes() for p in target.iterdir()} == before


def test_reindex_repairs_a_metadata_yaml_that_disagrees(good):
    _damage('metadata count disagrees', good, good.parent)
    done = cli('bag', 'reindex', str(good))
    assert done.returncode == 0, done.stderr
    assert open_bag(good).message_count == 660
