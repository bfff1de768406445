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
``safe-linkage run --foxglove``, seen by an independent Foxglove WebSocket client.

The suite runs as its own process (real rclpy graph, the SDK's server on 127.0.0.1 with a
port the system picks); the client is the ``websockets`` library speaking the Foxglove
WebSocket protocol, written here from the spec: it offers the ``foxglove.websocket.v1``
subprotocol and its successor ``foxglove.sdk.v1`` (the same messages; foxglove-sdk 0.30
accepts only the latter, as the Foxglove app offers both), reads the
advertised channels, subscribes to each, and decodes the binary message frames (opcode 1,
subscription id, log time, payload). Each payload is decoded with a ``rosbags`` typestore
built from the channel's own advertised ``ros2msg`` schema, as Foxglove decodes it, so a
wrong schema or a wrong CDR fails. Waits are bounded by events (a channel advertised, a
message received) and one overall deadline; nothing is counted in a time window.
"""

import json
import os
import re
import signal
import socket
import struct
import subprocess
import time

import pytest
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from support import BIN, Process
from urdf_parser_py.urdf import URDF

# websockets is the independent client of the protocol: an external tool, skipped (with
# the reason) where it is not installed.
websockets_client = pytest.importorskip('websockets.sync.client')
websockets_exceptions = pytest.importorskip('websockets.exceptions')
pytestmark = [pytest.mark.slow, pytest.mark.e2e]
PROTOCOLS = ['foxglove.websocket.v1', 'foxglove.sdk.v1']
DEADLINE = 120.0  # s for the whole exchange on a busy machine; it ends on the last message

EXPECTED = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/contact/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/head/accel': 'geometry_msgs/msg/AccelStamped',
    '/tip/twist': 'geometry_msgs/msg/TwistStamped',
    '/linkage/threshold': 'std_msgs/msg/Float64',
    '/preload_controller/required_threshold': 'std_msgs/msg/Float64',
    '/robot_description': 'std_msgs/msg/String',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/impact/report': 'diagnostic_msgs/msg/DiagnosticArray',
    '/motion/plan': 'trajectory_msgs/msg/JointTrajectory',
    '/visualization_markers': 'visualization_msgs/msg/MarkerArray',
}


def schema_store(name, text):
    """Return a typestore with only the types of one concatenated ros2msg schema."""
    store = get_typestore(Stores.EMPTY)
    parts = re.split(r'^=+\s*$', text, flags=re.M)
    types = {}
    types.update(get_types_from_msg(parts[0], name))
    for part in parts[1:]:
        header, _, body = part.strip('\n').partition('\n')
        assert header.startswith('MSG: '), header
        dep = header[5:].strip()
        pkg, _, typ = dep.partition('/')
        types.update(get_types_from_msg(body, f'{pkg}/msg/{typ}'))
    store.register(types)
    return store


@pytest.fixture
def suite(tmp_path):
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    proc = Process(
        # Long enough for a loaded machine; the test ends it (SIGINT) once it has every topic.
        [BIN / 'safe-linkage', 'run', '--foxglove', '127.0.0.1:0', '--duration', '60',
         '--real-time-factor', '1', '--cycles', 'locked'], name='suite', logs=tmp_path, env=env)
    url = None
    deadline = time.monotonic() + 60.0
    while url is None and time.monotonic() < deadline and proc.running():
        found = re.search(r'serving on (ws://127\.0\.0\.1:\d+)', proc.output())
        if found:
            url = found.group(1)
        else:
            time.sleep(0.1)  # its start-up: the line is not in its log yet
    try:
        assert url, 'no "serving on" line:\n' + proc.output()
        yield url
    finally:
        proc.stop(signal.SIGINT, timeout=30)
        print('the suite said:\n' + ''.join(proc.output().splitlines(keepends=True)[-200:]))


def test_live_channels_decode_as_ros2_messages(suite):
    channels, subscribed, decoded, statuses = {}, {}, {}, []
    with websockets_client.connect(suite, subprotocols=PROTOCOLS, open_timeout=30,
                                   max_size=None) as ws:
        assert ws.subprotocol in PROTOCOLS
        info = None
        deadline = time.monotonic() + DEADLINE
        while time.monotonic() < deadline and not set(EXPECTED) <= set(decoded):
            try:
                frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            except (TimeoutError, websockets_exceptions.ConnectionClosed):
                break  # the assertion below names what is missing
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg['op'] == 'serverInfo':
                    info = msg
                elif msg['op'] == 'status':
                    statuses.append(msg)
                    # A channel advertised while this client connected that the server did
                    # not yet know for it: subscribe again (the server knows it by now).
                    unknown = re.search(r'Unknown channel ID: (\d+)', msg.get('message', ''))
                    if unknown and int(unknown.group(1)) in channels:
                        sub_id = len(subscribed) + 1
                        subscribed[sub_id] = int(unknown.group(1))
                        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                            {'id': sub_id, 'channelId': subscribed[sub_id]}]}))
                elif msg['op'] == 'advertise':
                    new = []
                    for ch in msg['channels']:
                        channels[ch['id']] = ch
                        sub_id = len(subscribed) + 1
                        subscribed[sub_id] = ch['id']
                        new.append({'id': sub_id, 'channelId': ch['id']})
                    ws.send(json.dumps({'op': 'subscribe', 'subscriptions': new}))
                continue
            opcode = frame[0]
            if opcode != 1:
                continue
            sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
            ch = channels[subscribed[sub_id]]
            if ch['topic'] in decoded:
                continue
            store = schema_store(ch['schemaName'], ch['schema'])
            decoded[ch['topic']] = (ch, store.deserialize_cdr(bytes(frame[13:]),
                                                              ch['schemaName']))
            # One message a topic is all this test reads: a Python client that stays on the
            # 20 kHz contact streams falls behind, and the server drops what it cannot send.
            ws.send(json.dumps({'op': 'unsubscribe', 'subscriptionIds': [sub_id]}))
    assert info is not None and 'cdr' in info.get('supportedEncodings', ['cdr'])
    missing = {t: EXPECTED[t] for t in EXPECTED if t not in decoded}
    advertised = sorted(ch['topic'] for ch in channels.values())
    assert not missing, (f'no message decoded for {missing}; advertised: {advertised}; '
                         f'status: {statuses}')
    for topic, (ch, _) in decoded.items():
        if topic in EXPECTED:
            assert (ch['schemaName'], ch['encoding'], ch['schemaEncoding']) == \
                (EXPECTED[topic], 'cdr', 'ros2msg'), topic
    # What the messages say: the model, the frames and the joints agree.
    robot = URDF.from_xml_string(decoded['/robot_description'][1].data)
    links = {link.name for link in robot.links}
    joints = {j.child: j.parent for j in robot.joints}
    for topic in ('/tf', '/tf_static'):
        for t in decoded[topic][1].transforms:
            assert joints[t.child_frame_id] == t.header.frame_id, (topic, t.child_frame_id)
    assert {t.child_frame_id for t in decoded['/tf'][1].transforms} == \
        {j.child for j in robot.joints if j.type != 'fixed'}
    assert {t.child_frame_id for t in decoded['/tf_static'][1].transforms} | \
        {t.child_frame_id for t in decoded['/tf'][1].transforms} == links - {'world'}
    assert list(decoded['/joint_states'][1].name) == \
        [j.name for j in robot.joints if j.type != 'fixed']
    assert decoded['/contact/wrench'][1].header.frame_id == 'tip'
    assert decoded['/head/accel'][1].header.frame_id == 'head'
    report = decoded['/impact/report'][1].status[0]
    assert {kv.key for kv in report.values} >= {'hic36', 'peak_force_n'}


def test_a_port_in_use_is_one_error_line_and_nothing_runs(tmp_path):
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        address = f'127.0.0.1:{taken.getsockname()[1]}'
        done = subprocess.run(
            [str(BIN / 'safe-linkage'), 'run', '--foxglove', address, '--duration', '0.5',
             '--report', str(tmp_path / 'report.json')],
            cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith('error: ')]
    assert len(errors) == 1, done.stderr
    assert errors[0].startswith(f'error: --foxglove {address}: cannot listen: ') and \
        'in use' in errors[0], done.stderr
    assert 'Traceback' not in done.stderr and done.stdout == ''
    assert not (tmp_path / 'report.json').exists()
