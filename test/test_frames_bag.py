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
Frames, robot model and REP 103 on a bag recorded from the real running suite.

``safe-linkage run --scenario testbed --bag`` (vertical plane, one impact) records what the
nodes publish; the bag is read back with ``rosbags`` (independent of safe_linkage). The
robot model is the recorded ``robot_description``, parsed with ``urdf_parser_py``, its
kinematics composed by ``test_robot_model.urdf_poses`` (written from the URDF spec). The
core's plane is put into world axes by the rule of ``test_robot_model`` (vertical: core x,
the direction of gravity, is world -z; the head axis is world +x). Gravity is checked as
physics: at rest the published base torque holds the weight of the URDF's masses, placed
by the URDF's kinematics, under g = (0, 0, -9.80665) m/s² in world.
"""

import importlib.util
import json
from pathlib import Path
import subprocess

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.scenario import load_scenario
from support import BIN, strict_json
from test_robot_model import urdf_poses, world_of
from urdf_parser_py.urdf import URDF

pytestmark = [pytest.mark.slow, pytest.mark.e2e]
G_WORLD = np.array([0.0, 0.0, -9.80665])  # standard gravity [m/s²], the scenario's default
POS_TOL = 1e-9  # m: the bag's float64 joint positions and transforms, composed (~1e-15 each)


@pytest.fixture(scope='module')
def bag_path(tmp_path_factory):
    out = tmp_path_factory.mktemp('frames')
    path = out / 'bag'
    done = subprocess.run(
        [str(BIN / 'safe-linkage'), 'run', '--scenario', 'testbed', '--cycles', 'locked',
         '--duration', '2.5', '--bag', str(path), '--report', str(out / 'report.json')],
        capture_output=True, text=True, timeout=300, cwd=out)
    assert done.returncode == 0, done.stdout + done.stderr
    assert strict_json((out / 'report.json').read_text())['impacts'], done.stdout
    return path


@pytest.fixture(scope='module')
def bag(bag_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    topics = {}
    with Reader(bag_path) as reader:
        for conn, _, raw in reader.messages():
            topics.setdefault(conn.topic, []).append(store.deserialize_cdr(raw, conn.msgtype))
    return topics


def stamp(msg):
    """Return a message's stamp [ns]; a TFMessage's is that of its transforms."""
    header = msg.transforms[0].header if hasattr(msg, 'transforms') else msg.header
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def frame_ids(msg, out):
    """Collect every ``header.frame_id`` and ``child_frame_id`` inside a decoded message."""
    if isinstance(msg, (list, tuple)):
        for item in msg:
            frame_ids(item, out)
        return out
    fields = getattr(msg, '__dataclass_fields__', None)
    if not fields:
        return out
    for name in fields:
        value = getattr(msg, name)
        if name in ('frame_id', 'child_frame_id') and isinstance(value, str):
            out.add(value)
        else:
            frame_ids(value, out)
    return out


def model(topics):
    assert topics.get('/robot_description'), f'no /robot_description in {sorted(topics)}'
    return URDF.from_xml_string(topics['/robot_description'][-1].data)


def joints_at(msg):
    return dict(zip(msg.name, msg.position))


def paired(topics, topic, grid_ns=None):
    """
    Pair each message of ``topic`` with the joint_states of the same stamp.

    With ``grid_ns``, only the messages on that grid (arm_sim's coarse samples, where
    joint_states are published; the contact streams have fine samples in between).
    """
    joints = {stamp(m): m for m in topics['/joint_states']}
    mine = [m for m in topics[topic] if grid_ns is None or stamp(m) % grid_ns == 0]
    pairs = [(m, joints[stamp(m)]) for m in mine if stamp(m) in joints]
    unpaired = [m for m in mine if stamp(m) not in joints]
    assert not unpaired, (f'{len(unpaired)} of {len(topics[topic])} {topic} messages have no '
                          f'joint_states of the same stamp, first at '
                          f'{[stamp(m) for m in unpaired[:5]]} ns')
    return pairs


def test_joint_names_are_the_urdf_joints(bag):
    robot = model(bag)
    moving = [j.name for j in robot.joints if j.type != 'fixed']
    names = {tuple(m.name) for m in bag['/joint_states']}
    assert names == {tuple(moving)}, names


def test_every_frame_named_is_in_one_tree(bag):
    robot = model(bag)
    links = {link.name for link in robot.links}
    parents = {}
    for joint in robot.joints:
        assert joint.child not in parents, f'{joint.child} has two parents'
        parents[joint.child] = joint.parent
    roots = links - set(parents)
    assert roots == {'world'}, roots
    for link in links:  # every link reaches world, with no missing parent on the way
        seen = set()
        while link != 'world':
            assert link in parents and link not in seen, link
            seen.add(link)
            link = parents[link]
    named = {}
    for topic, msgs in bag.items():
        for frame in frame_ids(msgs, set()):
            named.setdefault(frame, set()).add(topic)
    named.pop('', None)  # DiagnosticArray headers carry no frame
    assert set(named) <= links, {f: sorted(t) for f, t in named.items() if f not in links}
    # The accelerometer's frame is the head's, the wrench's the tip's.
    assert {m.header.frame_id for m in bag['/head/accel']} == {'head'}
    assert {m.header.frame_id for m in bag['/contact/wrench']} == {'tip'}
    for topic in ('/tf', '/tf_static'):
        for msg in bag.get(topic, []):
            for t in msg.transforms:
                assert parents.get(t.child_frame_id) == t.header.frame_id, t


def test_tf_in_the_bag_is_the_tree(bag):
    pytest.importorskip('tf2_msgs', reason='tf2_msgs is not installed (no wheel on PyPI): '
                        'arm_sim cannot publish /tf and /tf_static here')
    assert bag.get('/tf') and bag.get('/tf_static'), sorted(bag)
    robot = model(bag)
    for msg, joints in paired(bag, '/tf')[::25]:
        poses = urdf_poses(robot, joints_at(joints))
        edges = {t.child_frame_id: t for m in bag['/tf_static'] + [msg] for t in m.transforms}
        for child, t in edges.items():
            parent = poses[t.header.frame_id]
            local = np.linalg.inv(parent) @ poses[child]
            tr = t.transform.translation
            assert np.abs(local[:3, 3] - (tr.x, tr.y, tr.z)).max() < POS_TOL, child


def test_forward_kinematics_at_samples_equals_the_core_tip(bag):
    robot = model(bag)
    scenario = load_scenario('testbed')
    dyn = ArmDynamics(scenario)
    assert max(abs(m.wrench.force.y) for m in bag['/contact/wrench']) > 5.0, \
        'no contact force in the bag'
    pairs = paired(bag, '/contact/wrench', grid_ns=2_000_000)   # sample_rate 500 Hz
    checked = 0
    for wrench, joints in pairs[::50] + [max(pairs, key=lambda p: abs(p[0].wrench.force.y))]:
        q = joints_at(joints)
        poses = urdf_poses(robot, q)
        tip = world_of('vertical', *dyn.tip_position(q['base_joint'], q['linkage_joint']))
        assert np.abs(poses['tip'][:3, 3] - tip).max() < POS_TOL
        head = world_of('vertical', scenario.arm.l1 + scenario.arm.l2, q['head_joint'])
        assert np.abs(poses['head'][:3, 3] - head).max() < POS_TOL
        # The force on the head, from the tip frame into world: along the head axis (+x).
        f = wrench.wrench.force
        world = poses['tip'][:3, :3] @ (f.x, f.y, f.z)
        assert abs(world[1]) + abs(world[2]) <= 1e-9 * max(1.0, abs(world[0]))
        assert world[0] >= -1e-9
        checked += 1
    assert checked > 10


def test_tip_twist_is_in_world_axes(bag):
    arm = load_scenario('testbed').arm
    for twist, joints in paired(bag, '/tip/twist'):
        theta, beta, _ = joints.position
        w, bd = joints.velocity[0], joints.velocity[1]
        v = world_of('vertical',
                     -arm.l1 * np.sin(theta) * w - arm.l2 * np.sin(theta + beta) * (w + bd),
                     arm.l1 * np.cos(theta) * w + arm.l2 * np.cos(theta + beta) * (w + bd))
        got = twist.twist.linear
        assert np.abs(np.array([got.x, got.y, got.z]) - v).max() <= 1e-9 * max(
            1.0, np.abs(v).max()), stamp(twist)


def test_gravity_is_minus_z_in_world(bag):
    robot = model(bag)
    inertials = {link.name: link.inertial for link in robot.links if link.inertial}
    arm_links = ('proximal_link', 'distal_link', 'tip')
    at_rest = [m for m in bag['/joint_states'] if m.velocity[0] == 0.0
               and abs(m.velocity[1]) < 1e-9]
    assert len(at_rest) > 10, f'{len(at_rest)} joint_states at rest'
    for msg in at_rest[::20]:
        poses = urdf_poses(robot, joints_at(msg))

        def moment(links, joint_link):
            """Moment of the links' weight about the joint's axis (its child's z) [N·m]."""
            origin, axis = poses[joint_link][:3, 3], poses[joint_link][:3, 2]
            total = 0.0
            for name in links:
                if name in inertials:
                    i = inertials[name]
                    com = poses[name] @ np.append(i.origin.xyz, 1.0)
                    total += np.cross(com[:3] - origin, i.mass * G_WORLD) @ axis
            return total

        base_torque, linkage_torque = msg.effort[0], msg.effort[1]
        weight = moment(arm_links, 'proximal_link')
        # 1e-6: the base holds the arm by inverse dynamics; only the feedback that removes
        # the integrator's drift (its tolerance is 1e-7 of the state) comes on top.
        assert base_torque == pytest.approx(-weight, rel=1e-6), stamp(msg)
        assert abs(weight) > 1.0  # the arm is swung back: its weight has a lever arm
        # The linkage holds the distal side's weight (published as the torque it carries).
        assert linkage_torque == pytest.approx(moment(arm_links[1:], 'distal_link'),
                                               rel=1e-6), stamp(msg)


def test_foxglove_layout_topics_and_fields_are_in_the_bag(bag):
    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location('foxglove_layout',
                                                  root / 'scripts' / 'foxglove_layout.py')
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    layout_json = generator.layout_json

    shipped = root / 'config' / 'foxglove_layout.json'
    assert shipped.read_text(encoding='utf-8') == layout_json(), \
        'config/foxglove_layout.json is stale: ./scripts/foxglove-layout'
    refs = []

    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ('value', 'topicPath', 'topic', 'jointStatesTopic',
                           'topicToRender') and isinstance(value, str):
                    refs.append((key, value))
                else:
                    walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(json.loads(shipped.read_text(encoding='utf-8')))
    kinds = {key for key, _ in refs}
    assert kinds == {'value', 'topicPath', 'topic', 'jointStatesTopic', 'topicToRender'}
    for key, path in refs:
        topic = max((t for t in bag if path == t or path.startswith(t + '.')), key=len,
                    default=None)
        assert topic is not None, f'{key} {path!r}: no such topic in the bag {sorted(bag)}'
        value = bag[topic][-1]
        for field in path[len(topic):].split('.')[1:]:
            assert hasattr(value, field), f'{path!r}: {type(value).__name__} has no {field!r}'
            value = getattr(value, field)
        if key == 'value':  # a plotted series: a number (in the last message)
            assert isinstance(value, (int, float)), (path, value)
        elif key == 'topicPath':
            assert len(value) > 0, path


def test_view_renders_the_first_contact(bag, bag_path, tmp_path):
    import matplotlib.image
    from safe_linkage.analysis.view import render_view
    from safe_linkage.core.errors import DataError

    out = tmp_path / 'view.png'
    drawn = render_view(bag_path, out)
    # The first wrench above the monitor's 5 N force_on, found here in the rosbags reading.
    first = min(stamp(m) for m in bag['/contact/wrench']
                if np.hypot(m.wrench.force.x, m.wrench.force.y) > 5.0)
    assert drawn['t_contact_s'] == pytest.approx(first * 1e-9, abs=1e-9)
    peak = max(np.hypot(m.wrench.force.x, m.wrench.force.y) for m in bag['/contact/wrench'])
    assert drawn['peak_force_n'] <= peak * (1 + 1e-12)
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 100 and image.shape[1] > 100
    with pytest.raises(DataError, match='impact = 99 is invalid'):
        render_view(bag_path, tmp_path / 'x.png', impact=99)
