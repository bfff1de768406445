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
The node suite as a ROS 2 user tries it: the real ``ros2`` command line, real processes.

On the colcon-installed package (built once per session, ``support/ros2_cli.py``): ``ros2 pkg
executables``, every node under ``ros2 run`` stopped by Ctrl-C (SIGINT to its process group)
and by SIGTERM, ``ros2 param describe / set / get``, ``ros2 service call`` of every service,
``ros2 topic hz`` of the stated rates and ``ros2 launch`` of every launch file. Expectations
come from the README, the scenario file and closed forms, never from the package's code.
Everything skips, saying why, when there is no ``ros2`` (see ``support.ros2_cli.find_ros2``).
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import json
import math
import os
from pathlib import Path
import re
import signal
import struct
import subprocess

import pytest
from support.ros2_cli import (console_scripts, float_after, has_traceback, interpreter_of,
                              last_rate, PACKAGE, ROOT, ros_user_session, stop_daemon)
import yaml

pytestmark = pytest.mark.e2e

LAUNCH_FILES = sorted((ROOT / 'launch').glob('*.launch.py'))
#: The reference arm's figures the expectations below use (config/reference_arm.yaml and the
#: README: "a solid length of 10 mm of the 76 mm free length"; motion 0.5 + 0.5 + 0.6 s).
REF = yaml.safe_load((ROOT / 'config' / 'reference_arm.yaml').read_text(encoding='utf-8'))
REF = REF['/**']['ros__parameters']
SPRING_FREE_LENGTH = 0.076
FIRST_CONTACT_S = 0.5 + 0.5 + 0.6
MCAP_MAGIC = b'\x89MCAP0\r\n'
#: arm_sim's latched topics (depth 1): values published before a subscriber came reach it as
#: the last one alone (docs/ros2.md, QoS "state").
LATCHED = {'/arm/payload', '/linkage/locked', '/motion/plan', '/robot_description',
           '/tf_static'}
#: The type hash of tf2_msgs/msg/TFMessage in ROS 2 Jazzy.
JAZZY_TF_MESSAGE = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


@pytest.fixture(scope='session')
def user(tmp_path_factory):
    session = ros_user_session(tmp_path_factory)
    try:
        yield session
    finally:
        stop_daemon(session)


def parallel(function, items):
    """Return ``[function(item) ...]``, the calls running concurrently (independent CLIs)."""
    items = list(items)
    with ThreadPoolExecutor(max_workers=max(1, len(items))) as pool:
        return list(pool.map(function, items))


def run_node(user, exe, *ros_args, logs, cwd=None, name=None):
    argv = ['run', PACKAGE, exe] + (['--ros-args', *ros_args] if ros_args else [])
    return user.start(name or exe, *argv, logs=logs, cwd=cwd)


def describe(user, node, *names):
    """Return ``ros2 param describe`` as ``{name: {field: text}}``."""
    done = user.query('param', 'describe', node, *names)
    assert done.returncode == 0, done.stderr
    out, current = {}, None
    for line in done.stdout.splitlines():
        if line.startswith('Parameter name: '):
            current = out.setdefault(line.split(': ', 1)[1].strip(), {})
        elif current is not None and ': ' in line:
            key, value = line.strip().split(': ', 1)
            current[key] = value
    assert set(out) == set(names), done.stdout
    return out


def refusal(done):
    """Return the reason ``ros2 param set`` printed for a refused value, else fail."""
    text = done.stdout + done.stderr
    match = re.search(r'Setting parameter failed: (.+)', text)
    assert match and 'Set parameter successful' not in text, f'not refused: {text!r}'
    return match.group(1).strip()


def stop_arm_sim_and_count(user, launch) -> dict:
    """
    End the launch's arm_sim alone with SIGINT; return what it says it published per topic.

    The other nodes go on, so they can take what is still queued.
    """
    def cmdline(pid):
        try:
            return Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
        except OSError:
            return []

    (sim,) = [pid for pid in launch.children()
              if any(part.endswith(b'/arm_sim') for part in cmdline(pid))]
    os.kill(sim, signal.SIGINT)

    def said():
        text = launch.stdout() + launch.stderr()
        return None if re.search(r'arm_sim: published .*\n', text) else 'not yet'

    user.wait_for(said, timeout=60.0, period=0.2)
    line = re.search(r'arm_sim: published (.*)\n', launch.stdout() + launch.stderr()).group(1)
    return {k: int(v) for k, v in re.findall(r'(\S+) (\d+)', line)}


def recorded_topics(path: Path) -> dict:
    """Return ``{topic: count}`` of what a bag being recorded holds on disk so far."""
    from safe_linkage.bag import open_bag
    counts = {}
    try:
        for message in open_bag(path).messages():
            counts[message.topic] = counts.get(message.topic, 0) + 1
    except Exception:  # not written yet, or a chunk half-flushed: nothing countable yet
        return {}
    return counts


def wait_recorded(user, path: Path, topics, timeout: float = 60.0) -> None:
    """Wait until a bag being recorded holds a message of every one of ``topics``."""
    def check():
        counts = recorded_topics(path)
        missing = [t for t in topics if not counts.get(t)]
        return f'{path}: nothing yet of {missing} (has {counts})' if missing else None

    user.wait_for(check, timeout=timeout, period=0.25)


def assert_finalised_bag(path: Path, topics=()):
    """Check a bag folder as rosbag2 leaves a closed one; return its message count."""
    assert path.is_dir(), f'no bag folder {path}'
    meta = yaml.safe_load((path / 'metadata.yaml').read_text(encoding='utf-8'))
    info = meta['rosbag2_bagfile_information']
    assert 'safe_linkage.provisional' not in (info.get('custom_data') or {}), \
        'metadata.yaml is still the provisional one: the bag was not finalised'
    files = [path / f for f in info['relative_file_paths']]
    assert files and all(f.is_file() for f in files), info['relative_file_paths']
    for f in files:
        with open(f, 'rb') as stream:
            stream.seek(-len(MCAP_MAGIC), 2)
            assert stream.read() == MCAP_MAGIC, f'{f} has no MCAP footer: not closed'
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert sum(counts.values()) == info['message_count']
    # An independent reader agrees with the metadata.
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        read = sum(1 for _ in reader.messages())
    assert read == info['message_count'] > 0
    for topic in topics:
        assert counts.get(topic, 0) > 0, f'{topic} not recorded: {sorted(counts)}'
    return info['message_count']


# -- 1. the executables ---------------------------------------------------------------------


def test_pkg_executables_lists_every_console_script(user):
    done = user.ros2('pkg', 'executables', PACKAGE)
    assert done.returncode == 0, done.stderr
    listed = sorted(line.split()[1] for line in done.stdout.splitlines() if line.strip())
    declared = sorted(console_scripts())
    assert {'arm_sim', 'preload_controller', 'impact_monitor', 'bag_recorder', 'bringup',
            'safe-linkage'} <= set(declared)
    assert listed == declared


def test_the_command_line_runs_under_ros2_run(user, tmp_path):
    done = user.ros2('run', PACKAGE, 'safe-linkage', 'simulate', '--scenario', 'reference_arm',
                     '--locked', '--duration', '0.02', '--json', cwd=tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary['locked'] is True and summary['peak_force_n'] > 0.0
    bad = user.ros2('run', PACKAGE, 'safe-linkage', 'simulate', '--set', 'arm.m1=-1',
                    cwd=tmp_path, timeout=120)
    assert bad.returncode == 2 and 'error:' in bad.stdout + bad.stderr
    assert not has_traceback(bad.stdout + bad.stderr)


def test_a_node_whose_python_lacks_a_package_says_which_in_one_line(user, tmp_path):
    # The workspace as a ROS user has it before installing the PyPI-only packages
    # (docs/ros2.md): without what the tests lend it from .venv.
    env = dict(user.env)
    env['PYTHONPATH'] = os.pathsep.join(
        p for p in env.get('PYTHONPATH', '').split(os.pathsep)
        if p and p != str(user.work / 'pydeps'))
    python = interpreter_of(user.install / PACKAGE / 'lib' / PACKAGE / 'bag_recorder')
    probe = subprocess.run([python, '-c', 'import mcap'], env=env, capture_output=True,
                           timeout=60)
    if probe.returncode == 0:
        pytest.skip(f'{python} has mcap: nothing is missing to report')
    done = subprocess.run(['ros2', 'run', PACKAGE, 'bag_recorder', '--ros-args', '-p',
                           f'bag_path:={tmp_path / "bag"}'], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL)
    text = done.stdout + done.stderr
    assert done.returncode == 1, text
    assert not has_traceback(text), text
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, text
    assert lines[0].startswith('error: bag_recorder needs the Python package mcap, '), text
    assert re.search(r'pip install mcap==\d', lines[0]), text
    assert not (tmp_path / 'bag').exists()


def test_bag_player_plays_under_ros2_run_until_ctrl_c(user, tmp_path):
    from safe_linkage.bag import BagWriter
    bag = tmp_path / 'bag'
    values = [0.25 * (i + 1) for i in range(20)]
    with BagWriter(bag) as writer:
        writer.add_topic('/play_check', 'std_msgs/msg/Float64')
        for i, value in enumerate(values):
            # std_msgs/Float64 in CDR, little-endian: the 4-byte header, then the double.
            writer.write('/play_check', b'\x00\x01\x00\x00' + struct.pack('<d', value),
                         1_000_000_000 + i * 10_000_000)
    proc = user.start('bag_player', 'run', PACKAGE, 'bag_player', str(bag), '--loop',
                      logs=tmp_path, cwd=tmp_path)
    try:
        text = user.echo_once('/play_check', 'std_msgs/msg/Float64', timeout=60.0)
        proc.signal_group(signal.SIGINT)
        status = proc.wait(30.0)  # bounds a hang only
    finally:
        proc.stop()
    assert float_after(text, 'data') in values, text
    assert status == 0, proc.output()
    assert not has_traceback(proc.stdout() + proc.stderr()), proc.output()
    bad = user.ros2('run', PACKAGE, 'bag_player', str(tmp_path / 'no_bag'), cwd=tmp_path)
    assert bad.returncode == 2 and 'error: ' in bad.stderr, bad.stdout + bad.stderr
    assert not has_traceback(bad.stdout + bad.stderr)


# -- 2. start under ros2 run, stop on Ctrl-C and SIGTERM ------------------------------------


def _suite_args(bag: Path):
    return {
        'arm_sim': [],
        'preload_controller': ['-p', 'use_sim_time:=true'],
        'impact_monitor': ['-p', 'use_sim_time:=true'],
        'bag_recorder': ['-p', f'bag_path:={bag}', '-p', 'use_sim_time:=true'],
    }


def interrupt(proc, how, exe):
    """Stop ``ros2 run`` of ``exe`` as a user does: ``how`` is ``ctrl-c`` or ``sigterm``."""
    if how == 'ctrl-c':
        # What a terminal does on Ctrl-C: SIGINT to the foreground process group, ros2 run
        # and the node alike.
        proc.signal_group(signal.SIGINT)
    else:
        # `kill PID` of the node (a supervisor stopping it); ros2 run passes its exit status
        # on.
        kids = proc.children()
        assert len(kids) == 1, f'{exe}: ros2 run has children {kids}'
        subprocess.run(['kill', '-TERM', str(kids[0])], check=True, timeout=10)


@pytest.mark.parametrize('how', ['ctrl-c', 'sigterm'])
def test_every_node_starts_under_ros2_run_and_stops_cleanly(user, tmp_path, how):
    bag = tmp_path / 'bag'
    procs = {exe: run_node(user, exe, *args, logs=tmp_path, cwd=tmp_path)
             for exe, args in _suite_args(bag).items()}
    try:
        user.wait_for_nodes(['/' + exe for exe in procs])
        for exe, proc in procs.items():
            interrupt(proc, how, exe)
        # Bounds a hang only.
        status = {exe: proc.wait(30.0) for exe, proc in procs.items()}
    finally:
        for proc in procs.values():
            proc.stop()
    for exe, proc in procs.items():
        text = proc.stdout() + proc.stderr()
        assert status[exe] == 0, f'{exe}: exit status {status[exe]}\n{proc.output()}'
        assert not has_traceback(text), proc.output()
        assert not proc.group_alive(), f'{exe}: processes left in its group'
    assert_finalised_bag(bag, topics=['/clock', '/tensor_motor/position'])


@pytest.mark.parametrize('how', ['ctrl-c', 'sigterm'])
def test_bringup_runs_the_suite_and_stops_cleanly(user, tmp_path, how):
    bag = tmp_path / 'bag'
    proc = user.start('bringup', 'run', PACKAGE, 'bringup', '--duration', '1000',
                      '--real-time-factor', '1', '--bag', str(bag), logs=tmp_path, cwd=tmp_path)
    try:
        user.wait_for_nodes(['/arm_sim', '/preload_controller', '/impact_monitor',
                             '/bag_recorder'])
        # The run under way: the recorder has subscribed and the simulation has started.
        wait_recorded(user, bag, ['/clock', '/contact/wrench'])
        interrupt(proc, how, 'bringup')
        status = proc.wait(60.0)
    finally:
        proc.stop()
    text = proc.stdout() + proc.stderr()
    # bringup is a run with an end, not a node: cut short by either signal it returns 130
    # (128 + SIGINT, as a shell reports an interrupted command); 0 is the Jazzy pattern's.
    assert status in (0, 130), f'exit status {status}\n{proc.output()}'
    assert not has_traceback(text), proc.output()
    assert not proc.group_alive()
    assert_finalised_bag(bag, topics=['/clock', '/contact/wrench'])


# -- 3-6 with arm_sim alone -----------------------------------------------------------------


@pytest.fixture(scope='class')
def arm_alone(user, tmp_path_factory):
    """Only arm_sim (no controller, so its own ``preload`` drives the motor), waiting."""
    logs = tmp_path_factory.mktemp('arm_alone')
    proc = run_node(user, 'arm_sim', '-p', 'auto_cycle:=false', logs=logs, cwd=logs)
    try:
        user.wait_for_nodes(['/arm_sim'])
        yield proc
    finally:
        proc.stop()
    assert not has_traceback(proc.stdout() + proc.stderr()), proc.output()


@pytest.mark.usefixtures('arm_alone')
class TestArmSimAlone:
    """``ros2 param``, ``ros2 service`` and ``ros2 topic`` on one arm_sim."""

    def test_param_describe_shows_units_and_ranges(self, user):
        d = describe(user, '/arm_sim', 'preload', 'arm.m1', 'linkage.max_preload',
                     'contact_rate', 'real_time_factor')
        preload = d['preload']
        assert preload['Type'] == 'double'
        assert preload['Description'].endswith('[m]')
        # Its physical range is the spring's free length; the travel is checked against
        # linkage.max_preload (said in words, as a range cannot name another parameter).
        assert float(preload['Min value']) == 0.0
        assert float(preload['Max value']) == pytest.approx(SPRING_FREE_LENGTH, rel=1e-12)
        assert 'linkage.max_preload' in preload['Additional constraints']
        # README: link masses 0.05-100 kg.
        assert d['arm.m1']['Description'].endswith('[kg]')
        assert (float(d['arm.m1']['Min value']), float(d['arm.m1']['Max value'])) == \
            (0.05, 100.0)
        assert d['linkage.max_preload']['Description'].endswith('[m]')
        assert d['contact_rate']['Description'].endswith('[Hz]')
        assert d['contact_rate']['Read only'] == 'true'
        assert float(d['real_time_factor']['Min value']) == 0.0

    def test_bad_values_are_refused_with_the_reason_and_change_nothing(self, user):
        before = parallel(lambda n: user.param_get('/arm_sim', n),
                          ['preload', 'linkage.max_preload', 'contact_rate'])
        assert float(before[0]) == REF['linkage']['preload']
        assert float(before[1]) == REF['linkage']['max_preload']
        cases = [
            ('preload', '0.5', r'out of range'),           # beyond its FloatingPointRange
            ('preload', '-0.01', r'out of range'),
            ('preload', 'abc', r'[Ww]rong parameter type'),
            ('preload', 'true', r'[Ww]rong parameter type'),
            # Within its range but beyond the motor's travel, linkage.max_preload (60 mm).
            ('preload', '0.07', r'linkage\.max_preload'),
            # A travel shorter than the preload in force.
            ('linkage.max_preload', '0.005', r'max_preload'),
            ('contact_rate', '40000.0', r'read-only'),
        ]
        reasons = parallel(lambda c: refusal(user.param_set('/arm_sim', c[0], c[1])), cases)
        for (name, value, pattern), reason in zip(cases, reasons):
            assert re.search(pattern, reason), f'{name} := {value}: {reason!r}'
        after = parallel(lambda n: user.param_get('/arm_sim', n),
                         ['preload', 'linkage.max_preload', 'contact_rate'])
        assert after == before

    def test_a_good_preload_takes_effect_and_moves_the_motor(self, user):
        old, new = REF['linkage']['preload'], 0.03
        position = 'tensor_motor/position'
        assert float_after(user.echo_once(position, 'std_msgs/msg/Float64'), 'data') == \
            pytest.approx(old, abs=1e-12)
        done = user.param_set('/arm_sim', 'preload', str(new))
        assert 'Set parameter successful' in done.stdout, done.stdout + done.stderr
        assert float(user.param_get('/arm_sim', 'preload')) == new
        seen = []

        def arrived():
            seen.append(float_after(user.echo_once(position, 'std_msgs/msg/Float64'), 'data'))
            return None if abs(seen[-1] - new) < 1e-12 else f'motor at {seen[-1]} m'

        user.wait_for(arrived, timeout=30.0, period=0.0)
        # On the way it never leaves the interval between the old and the new target.
        assert all(old - 1e-12 <= x <= new + 1e-12 for x in seen), seen

    def test_services_start_reset_and_lock(self, user):
        def base_rate():
            text = user.echo_once('joint_states', 'sensor_msgs/msg/JointState')
            velocity = re.search(r'^velocity:\n((?:- .*\n)+)', text, re.MULTILINE)
            assert velocity, text
            return float(velocity.group(1).split('\n')[0][2:])

        assert base_rate() == 0.0   # auto_cycle false: at rest until asked
        trigger = 'std_srvs/srv/Trigger'
        started = user.service_call('/arm_sim/start_impact', trigger)
        assert 'success=True' in started, started
        # A cycle lasts about 4 s of simulated time: a second request is refused meanwhile.
        again = user.service_call('/arm_sim/start_impact', trigger)
        assert 'success=False' in again and 'under way' in again, again
        assert base_rate() != 0.0
        reset = user.service_call('/arm_sim/reset', trigger)
        assert 'success=True' in reset, reset
        assert base_rate() == 0.0

        lock = 'std_srvs/srv/SetBool'
        for state in (True, False):
            answer = user.service_call('/linkage/lock', lock, f'{{data: {str(state).lower()}}}')
            assert 'success=True' in answer, answer
            latched, param = parallel(lambda f: f(), [
                lambda: user.echo_once('linkage/locked', 'std_msgs/msg/Bool',
                                       '--qos-durability', 'transient_local',
                                       '--qos-reliability', 'reliable'),
                lambda: user.param_get('/arm_sim', 'linkage.locked')])
            assert f'data: {str(state).lower()}' in latched, latched
            assert param == str(state)

    def test_topic_echo_and_info_of_tf(self, user):
        # /tf of the joints that move (the model's non-fixed joints), in the standard type:
        # what RViz, tf2_echo and foxglove_bridge take.
        text = user.echo_once('/tf', 'tf2_msgs/msg/TFMessage')
        children = re.findall(r'child_frame_id: (\S+)', text)
        parents = re.findall(r'frame_id: (\S+)', text.replace('child_frame_id', 'child'))
        assert sorted(children) == ['distal_link', 'head', 'proximal_link'], text
        assert set(parents) <= {'base_link', 'proximal_link', 'head_mount'}, text
        static = user.echo_once('/tf_static', 'tf2_msgs/msg/TFMessage', '--qos-durability',
                                'transient_local', '--qos-reliability', 'reliable')
        assert {'base_link', 'tip', 'head_mount'} <= set(
            re.findall(r'child_frame_id: (\S+)', static)), static
        # ros2 topic info looks at the graph once, as its node has discovered it so far:
        # "Unknown topic" until then, so it is asked again (bounded) until it knows /tf.
        answers = []

        def known():
            # Known, and its publisher's node too (an endpoint is discovered before the
            # node it belongs to: _NODE_NAME_UNKNOWN_ meanwhile).
            answers.append(user.query('topic', 'info', '/tf', '-v', '--no-daemon'))
            done = answers[-1]
            if done.returncode == 0 and 'Node name: arm_sim' in done.stdout:
                return None
            return done.stderr.strip() or done.stdout.strip()[-300:]

        user.wait_for(known, timeout=60.0, period=0.5)
        info = answers[-1].stdout
        assert 'Type: tf2_msgs/msg/TFMessage' in info, info
        assert re.search(r'Node name: arm_sim\s', info), info
        assert JAZZY_TF_MESSAGE in info, info
        assert re.search(r'Reliability: RELIABLE', info) and 'Durability: VOLATILE' in info, info

    def test_topic_hz_sees_the_stated_rates(self, user, tmp_path):
        # Stated rates (README): the coarse topics at sample_rate, 500 Hz of simulated time;
        # visualization_markers about 30 Hz of simulated time; /clock once per loop tick,
        # every 10 ms of wall clock, each tick advancing the simulation by at most 20 ms.
        # The rates are checked on the messages' stamps (simulated time), as lossless
        # echoes (reliable, deep queues) receive them; ros2 topic hz, what a user would
        # look at, measures receipt times, which a busy machine stretches: its rates are
        # printed, and only that it measured one is checked.
        runs = {
            'position_sim': ['-s', 'tensor_motor/position'],
            'threshold_sim': ['-s', 'linkage/threshold'],
            'markers_sim': ['-s', 'visualization_markers'],
            'clock_wall': ['/clock'],
            'position_wall': ['tensor_motor/position'],
        }
        procs = {k: user.start(f'hz_{k}', 'topic', 'hz', '--window', '1000000', *args,
                               logs=tmp_path) for k, args in runs.items()}
        lossless = ['--csv', '--qos-reliability', 'reliable', '--qos-depth', '10000']
        # tip/twist is published with every tensor_motor/position sample and carries its
        # stamp; the markers and /clock carry theirs.
        echoes = {
            'twist': user.start('echo_twist', 'topic', 'echo', *lossless, 'tip/twist',
                                'geometry_msgs/msg/TwistStamped', logs=tmp_path),
            'markers': user.start('echo_markers', 'topic', 'echo', *lossless,
                                  'visualization_markers', 'visualization_msgs/msg/MarkerArray',
                                  logs=tmp_path),
            'clock': user.start('echo_clock', 'topic', 'echo', *lossless, '/clock',
                                'rosgraph_msgs/msg/Clock', logs=tmp_path),
        }
        enough = {'twist': 600, 'markers': 30, 'clock': 100}

        def stamps(name):
            rows = [row.split(',') for row in echoes[name].stdout().splitlines()[:-1]
                    if row.count(',') >= 1]
            return [int(r[0]) + 1e-9 * int(r[1]) for r in rows]

        def measured():
            short = {k: len(stamps(k)) for k, n in enough.items() if len(stamps(k)) < n}
            silent = [k for k, p in procs.items() if 'average rate' not in p.stdout()]
            return f'echoes short {short}, no rate yet from {silent}' if short or silent \
                else None

        try:
            # Until every echo holds enough stamps (1.2 s of simulated time of the grid) and
            # every ros2 topic hz has printed a rate, however slowly a busy machine runs it.
            user.wait_for(measured, timeout=120.0, period=0.5)
        finally:
            for proc in [*procs.values(), *echoes.values()]:
                proc.stop()
        rates = {k: last_rate(p.stdout()) for k, p in procs.items()}
        steps = {k: [b - a for a, b in zip(stamps(k), stamps(k)[1:])] for k in echoes}
        print('ros2 topic hz:', {k: f'{r:.2f} Hz over {n} intervals'
                                 for k, (r, n) in rates.items()},
              {k: f'{len(v)} steps {min(v):.6f}-{max(v):.6f} s' for k, v in steps.items()})
        # Every sample of the 500 Hz grid arrives, 2 ms apart in simulated time (1 us: the
        # stamp's rounding to nanoseconds).
        assert all(abs(step - 1 / 500.0) < 1e-6 for step in steps['twist']), \
            sorted({round(x, 6) for x in steps['twist']})
        # A marker at the first sample at least 1/30 s after the last one: on the 2 ms grid
        # away from contact, 1/30 s rounded up to it (34 ms), never sooner nor later.
        assert all(1 / 30.0 - 1e-6 <= step <= 1 / 30.0 + 2e-3 + 1e-6
                   for step in steps['markers']), sorted({round(x, 6) for x in steps['markers']})
        # /clock moves forward at every tick, by at most the 20 ms a tick may simulate.
        assert all(0.0 < step <= 0.02 + 1e-9 for step in steps['clock']), \
            (min(steps['clock']), max(steps['clock']))
        # ros2 topic hz measured each topic (a rate above zero): what it measures is printed.
        assert all(rate > 0.0 for rate, _ in rates.values()), rates
        achieved = rates['position_wall'][0] / rates['position_sim'][0]
        print(f'real-time factor achieved: {achieved:.3f}; /clock {rates["clock_wall"][0]:.1f} '
              'Hz (wall)')


# -- 3-6 with the controller, the monitor and the recorder ----------------------------------


@dataclass
class Suite:
    """The suite's ``ros2 run`` processes by executable, and the folder of their logs."""

    logs: Path
    procs: dict


@pytest.fixture(scope='class')
def suite(user, tmp_path_factory):
    """arm_sim (waiting) with preload_controller, impact_monitor and bag_recorder."""
    logs = tmp_path_factory.mktemp('suite')
    args = {
        'arm_sim': ['-p', 'auto_cycle:=false'],
        'preload_controller': ['-p', 'use_sim_time:=true'],
        'impact_monitor': ['-p', 'use_sim_time:=true'],
        'bag_recorder': ['-p', 'autostart:=false', '-p', f'bag_path:={logs / "bag"}',
                         '-p', 'use_sim_time:=true'],
    }
    procs = {exe: run_node(user, exe, *a, logs=logs, cwd=logs) for exe, a in args.items()}
    try:
        user.wait_for_nodes(['/' + exe for exe in procs])
        yield Suite(logs, procs)
    finally:
        for proc in procs.values():
            proc.stop()
    for proc in procs.values():
        assert not has_traceback(proc.stdout() + proc.stderr()), proc.output()


class TestSuiteNodes:
    """``ros2 param``, ``ros2 service`` and ``ros2 topic`` on the controller and the rest."""

    def test_param_describe_shows_units_and_ranges(self, user, suite):
        ctl = describe(user, '/preload_controller', 'margin', 'min_threshold', 'payload_mass',
                       'rate')
        assert ctl['margin']['Type'] == 'double'
        assert (float(ctl['margin']['Min value']), float(ctl['margin']['Max value'])) == \
            (1.0, 10.0)
        assert ctl['min_threshold']['Description'].endswith('[N·m]')
        assert ctl['payload_mass']['Description'].endswith('[kg]')
        assert ctl['rate']['Description'].endswith('[Hz]')
        mon = describe(user, '/impact_monitor', 'hic36_warn', 'force_on')
        assert mon['hic36_warn']['Type'] == 'double'
        assert float(mon['hic36_warn']['Min value']) == 0.0
        assert math.isfinite(float(mon['hic36_warn']['Max value']))
        assert mon['force_on']['Description'].endswith('[N]')
        rec = describe(user, '/bag_recorder', 'queue_depth', 'autostart')
        assert '[messages]' in rec['queue_depth']['Description']
        assert rec['autostart']['Read only'] == 'true'

    def test_bad_values_are_refused_with_the_reason_and_change_nothing(self, user, suite):
        cases = [
            ('/preload_controller', 'margin', '0.5', r'out of range'),
            ('/preload_controller', 'margin', 'high', r'[Ww]rong parameter type'),
            ('/preload_controller', 'mode', 'fast', r"'auto' or 'manual'"),
            # Within its range but beyond the motor's travel.
            ('/preload_controller', 'manual_preload', '0.07', r'linkage\.max_preload'),
            ('/preload_controller', 'rate', '100.0', r'read-only'),
            ('/impact_monitor', 'hic36_warn', '-1.0', r'out of range'),
            # Above hic36_error (100): inconsistent.
            ('/impact_monitor', 'hic36_warn', '150.0', r'hic36_error'),
            # Above force_on (5 N): the reason gives the value and the range it must be in.
            ('/impact_monitor', 'force_off', '10.0', r'10(\.0)? N is invalid.*\[0, 5\]'),
            ('/bag_recorder', 'queue_depth', '0', r'queue_depth'),
        ]
        keys = sorted({(node, name) for node, name, _, _ in cases})
        before = parallel(lambda k: user.param_get(*k), keys)
        reasons = parallel(lambda c: refusal(user.param_set(c[0], c[1], c[2])), cases)
        for (node, name, value, pattern), reason in zip(cases, reasons):
            assert re.search(pattern, reason), f'{node} {name} := {value}: {reason!r}'
        assert parallel(lambda k: user.param_get(*k), keys) == before

    def test_good_values_take_effect(self, user, suite):
        # At rest in the horizontal plane the linkage carries no load, so the controller
        # asks for its floor, min_threshold; equations (1)-(2): T_i = r K_s x_so.
        threshold = 2.0
        done = user.param_set('/preload_controller', 'min_threshold', str(threshold))
        assert 'Set parameter successful' in done.stdout, done.stdout + done.stderr
        assert float(user.param_get('/preload_controller', 'min_threshold')) == threshold
        r, k_s = REF['linkage']['radius'], REF['linkage']['spring_stiffness']
        expected = threshold / (r * k_s)

        def follows():
            req = float_after(user.echo_once('preload_controller/required_threshold',
                                             'std_msgs/msg/Float64'), 'data')
            setpoint = float_after(user.echo_once('tensor_motor/setpoint',
                                                  'std_msgs/msg/Float64'), 'data')
            if req == pytest.approx(threshold, rel=1e-12) and \
                    setpoint == pytest.approx(expected, rel=1e-9):
                return None
            return f'required {req} N·m, setpoint {setpoint} m (want {expected} m)'

        user.wait_for(follows, timeout=30.0, period=0.0)
        done = user.param_set('/impact_monitor', 'hic36_warn', '20.0')
        assert 'Set parameter successful' in done.stdout, done.stdout + done.stderr
        assert float(user.param_get('/impact_monitor', 'hic36_warn')) == 20.0

    def test_recorder_start_and_stop_services(self, user, suite):
        bag = suite.logs / 'bag'
        trigger = 'std_srvs/srv/Trigger'
        stopped = user.service_call('/bag_recorder/stop', trigger)
        assert 'success=False' in stopped and 'not recording' in stopped, stopped
        assert not bag.exists()
        started = user.service_call('/bag_recorder/start', trigger)
        assert 'success=True' in started and str(bag) in started, started
        assert bag.is_dir()
        wait_recorded(user, bag, ['/clock', '/tensor_motor/position', '/tensor_motor/setpoint'])
        stopped = user.service_call('/bag_recorder/stop', trigger)
        assert 'success=True' in stopped, stopped
        count = assert_finalised_bag(bag, topics=['/clock', '/tensor_motor/position',
                                                  '/tensor_motor/setpoint'])
        assert f'{count} messages' in stopped
        # A bag is never overwritten.
        again = user.service_call('/bag_recorder/start', trigger)
        assert 'success=False' in again and 'exist' in again, again

    def test_controller_steps_at_its_rate_of_simulated_time(self, user, suite, tmp_path):
        # Last in the class: it stops the controller. `rate` (50 Hz) is of simulated time:
        # one control step, and one setpoint, per 1/rate of joint_states stamps. ros2 topic
        # hz measures receipt times (a busy machine stretches them): printed only, once it
        # has measured a rate. The check is on stamps, with the controller's own count,
        # said when it stops: its steps and the stamps of the first and the last.
        hz = user.start('hz_setpoint', 'topic', 'hz', '--window', '100000',
                        'tensor_motor/setpoint', logs=tmp_path)
        try:
            user.wait_for(lambda: None if 'average rate' in hz.stdout() else 'no rate yet',
                          timeout=120.0, period=0.5)
        finally:
            hz.stop()
        rate, window = last_rate(hz.stdout())
        print(f'ros2 topic hz tensor_motor/setpoint: {rate:.2f} Hz over {window} intervals')
        controller = suite.procs['preload_controller']
        controller.signal_group(signal.SIGINT)
        assert controller.wait(60.0) == 0, controller.output()
        said = re.search(r'preload_controller: (\d+) control steps on joint_states stamps '
                         r'(\S+) to (\S+) s', controller.stderr())
        assert said, controller.output()
        steps, first, last = int(said.group(1)), float(said.group(2)), float(said.group(3))
        periods = (last - first) * 50.0
        print(f'preload_controller: {steps} control steps over {last - first:.3f} s of '
              f'stamps ({periods:.1f} periods of 1/50 s)')
        assert periods > 50.0, 'the controller ran for less than a second of simulated time'
        # Never more than one step per period of stamps (1e-6: the stamps' nanoseconds).
        assert steps <= math.floor(periods + 1e-6) + 1
        # A step is skipped only where 20 ms of samples in a row were dropped (the controller
        # takes joint_states best effort, 5 deep: the latest is what counts); one that kept
        # at all cannot have lost half of them.
        assert steps >= 0.5 * (periods + 1)


# -- 7. ros2 launch -------------------------------------------------------------------------


def launch_nodes(path: Path):
    """Return the node names a launch file starts (``name=``, else ``executable=``)."""
    import ast
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'Node':
            kw = {k.arg: k.value for k in node.keywords if isinstance(k.value, ast.Constant)}
            names.append((kw.get('name') or kw['executable']).value)
    return names


def report_values(text):
    """
    Return ``{key: value}`` of the key-values ``ros2 topic echo`` printed.

    YAML quotes a value that reads as a number ('20.60') and leaves others bare (nan).
    """
    return {k: v.strip("'") for k, v in re.findall(r'- key: (\S+)\n\s+value: (.*)', text)}


@pytest.mark.parametrize('launch_file', LAUNCH_FILES, ids=[p.name for p in LAUNCH_FILES])
def test_ros2_launch_brings_the_suite_up(user, tmp_path, launch_file):
    shown = user.ros2('launch', '-s', PACKAGE, launch_file.name)
    assert shown.returncode == 0, shown.stderr
    bag = tmp_path / 'bag'
    args = []
    if "'record'" in shown.stdout:
        args += ['record:=true', f'bag_path:={bag}']
    if "'real_time_factor'" in shown.stdout:
        # A quarter of real time, so that the monitor and the recorder keep up with the
        # 20 kHz contact streams on a busy machine (the checks are on simulated time and
        # counts; a monitor that falls behind loses samples and reports HIC NaN at ERROR,
        # which half of real time still gave once beside other test runs).
        args += ['real_time_factor:=0.25']
    proc = user.start('launch', 'launch', PACKAGE, launch_file.name, *args, logs=tmp_path,
                      cwd=tmp_path, interrupt_leader=True)
    expected = ['/' + n for n in launch_nodes(launch_file)]
    try:
        user.wait_for_nodes(expected)
        if '/impact_monitor' in expected:
            # The reports are latched (transient local, the last 100): the first one printed
            # is the first impact's, or the wait for it.
            report = user.echo_once('impact/report', 'diagnostic_msgs/msg/DiagnosticArray',
                                    '--qos-durability', 'transient_local',
                                    '--qos-reliability', 'reliable', '--qos-depth', '100',
                                    timeout=60.0)
            values = report_values(report)
            assert {'start_s', 'hic36', 'peak_force_n'} <= set(values), report
            # The first contact comes 1.6 s after start; 10 ms allows for the force_on
            # threshold (5 N) being crossed just after touching.
            assert float(values['start_s']) == pytest.approx(FIRST_CONTACT_S, abs=0.01)
            assert float(values['hic36']) > 0.0 and float(values['peak_force_n']) > 0.0, report
            if args:
                wait_recorded(user, bag, ['/impact/report', '/contact/wrench'])
                published = stop_arm_sim_and_count(user, proc)
                # Every message arm_sim published reaches the bag, on every topic only it
                # publishes (the recorder subscribed to them at its start, and the
                # simulation started once its readers had matched), however long a busy
                # machine takes; latched topics hold at least their last value.
                measured = ['/head/accel', '/contact/wrench']
                exact = [t for t in published if t.startswith('/')
                         and t not in LATCHED | {'/diagnostics'}]
                assert {'/tf', '/joint_states', '/tip/twist'} <= set(exact), published

                def complete():
                    counts = recorded_topics(bag)
                    short = {t: (counts.get(t, 0), published[t]) for t in exact
                             if counts.get(t, 0) < published[t]}
                    return f'bag has (got, published) {short}' if short else None

                user.wait_for(complete, timeout=120.0, period=0.5)

                # And the monitor has taken them all (its /diagnostics counts, once a second)
                # before the launch is stopped.
                def taken():
                    text = user.echo_once(
                        '/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', '--filter',
                        "m.status and m.status[0].name == 'impact_monitor: streams'")
                    if 'impact_monitor: streams' not in text:
                        return f'no monitor status in {text[:200]!r}'
                    values = report_values(text)
                    got = {t: int(values.get(f'{k}_messages', -1)) for t, k in (
                        ('/head/accel', 'accel'), ('/contact/wrench', 'force'))}
                    return None if got == {t: published[t] for t in measured} else \
                        f'monitor took {got}, published {published}'

                user.wait_for(taken, timeout=120.0, period=0.5)
        # ros2 launch forwards SIGINT to its processes; signalling the whole group would
        # make them see it twice.
        proc.signal_leader(signal.SIGINT)
        status = proc.wait(60.0)
    finally:
        proc.stop()
    text = proc.stdout() + proc.stderr()
    assert status == 0, proc.output()
    assert not has_traceback(text), proc.output()
    assert 'process has died' not in text, proc.output()
    for name in expected:
        assert re.search(rf'\[{re.escape(name[1:])}-\d+\]: process has finished cleanly',
                         text), f'{name} did not finish cleanly:\n{proc.output()}'
    if args:
        assert_finalised_bag(bag, topics=['/impact/report', '/contact/wrench'])
        # Nothing lost, nothing twice: the finalised bag holds exactly what was published,
        # and the monitor took exactly that too (its count at shutdown).
        counts = recorded_topics(bag)
        assert {t: counts.get(t, 0) for t in exact} == {t: published[t] for t in exact}
        for topic in LATCHED:
            assert 1 <= counts.get(topic, 0) <= published[topic], (topic, counts)
        took = re.search(r'impact_monitor: took (.*)\n', text)
        assert took, proc.output()
        took = {k: int(v) for k, v in re.findall(r'(\S+) (\d+)', took.group(1))}
        assert {t: took.get(t) for t in measured} == {t: published[t] for t in measured}


# -- 8. what the launch files name is installed (the launch API's view) ---------------------

_LAUNCH_PROBE = r"""
import json, pathlib, sys
from launch import LaunchContext
from launch.actions import DeclareLaunchArgument
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.utilities import normalize_to_list_of_substitutions, perform_substitutions
from launch_ros.actions import Node
from launch_ros.utilities import evaluate_parameters

context = LaunchContext()
description = PythonLaunchDescriptionSource(sys.argv[1]).get_launch_description(context)
found = []
def text(value):
    return perform_substitutions(context, normalize_to_list_of_substitutions(value))
def walk(entities):
    for entity in entities:
        if isinstance(entity, DeclareLaunchArgument):
            entity.visit(context)   # its default value, as ros2 launch without arguments
        elif isinstance(entity, Node):
            # Conditional nodes too: every node a user can ask for must be installed.
            files = [str(p) for p in evaluate_parameters(context, entity._Node__parameters)
                     if isinstance(p, pathlib.Path)]
            found.append({'package': text(entity.node_package),
                          'executable': text(entity.node_executable), 'param_files': files})
        walk(entity.describe_sub_entities())
walk(description.entities)
print(json.dumps(found))
"""


@pytest.mark.parametrize('launch_file', LAUNCH_FILES, ids=[p.name for p in LAUNCH_FILES])
def test_launch_api_finds_every_named_file_installed(user, launch_file):
    installed = user.install / PACKAGE / 'share' / PACKAGE / 'launch' / launch_file.name
    python = interpreter_of(user.install / PACKAGE / 'lib' / PACKAGE / 'arm_sim')
    # The launch API is the ros2 command line's (ros2 launch runs on it): where that tool
    # has none, skip, saying so. Once it imports, a module the launch file cannot import is
    # the package's fault: a failure that names it.
    api = subprocess.run([python, '-c', 'import launch, launch_ros'], env=user.env,
                         capture_output=True, text=True, timeout=120)
    if api.returncode != 0:
        pytest.skip(f'no launch API for {python} ({user.origin}): '
                    f'{api.stderr.strip().splitlines()[-1]}')
    done = subprocess.run([python, '-c', _LAUNCH_PROBE, str(installed)], env=user.env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    nodes = json.loads(done.stdout)
    assert nodes, 'the launch file starts no node'
    prefix = user.install / PACKAGE
    for node in nodes:
        assert node['package'] == PACKAGE
        exe = prefix / 'lib' / PACKAGE / node['executable']
        assert exe.is_file(), f'{launch_file.name} names {exe}, not installed'
        for path in map(Path, node['param_files']):
            assert path.is_file(), f'{launch_file.name} names {path}, not installed'
            assert path.is_relative_to(prefix / 'share' / PACKAGE), path
