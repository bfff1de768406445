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
The URDF and the frames, without ROS.

The URDF is read with ROS's own parser (``urdf_parser_py``) and its kinematics composed
here from the URDF spec (origin ``xyz``/``rpy`` = ``Rz(yaw) Ry(pitch) Rx(roll)``, then the
joint's motion about or along its axis), written in this file. The expected positions are
the core's plane coordinates put into REP 103 world axes by the rule written in the test
(vertical plane: gravity, core +x, is world -z; the head axis, core +y, is world +x, the
direction of impact; horizontal plane: the same axes, z up), not by ``description/frames.py``.
Tolerance 1e-12 m: a handful of floating-point products of metre-sized numbers.
"""

import math

import numpy as np
import pytest
from safe_linkage import names
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.scenario import load_scenario
from safe_linkage.description import frames
from safe_linkage.description.robot_model import urdf_text
from support import safe_linkage
from urdf_parser_py.urdf import URDF

TOL = 1e-12


def rpy_matrix(rpy):
    """URDF origin rotation: fixed axes X, Y, Z, i.e. ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle(axis, angle):
    """Rodrigues' rotation about a unit axis."""
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def urdf_poses(robot, q):
    """Return ``{link: 4x4 pose in the root}`` for joint positions ``q`` by name."""
    poses = {robot.get_root(): np.eye(4)}
    pending = list(robot.joints)
    while pending:
        joint = next(j for j in pending if j.parent in poses)
        pending.remove(joint)
        local = np.eye(4)
        origin = joint.origin
        local[:3, :3] = rpy_matrix(origin.rpy if origin else (0, 0, 0))
        local[:3, 3] = origin.xyz if origin else (0, 0, 0)
        motion = np.eye(4)
        if joint.type in ('revolute', 'continuous'):
            motion[:3, :3] = axis_angle(joint.axis, q[joint.name])
        elif joint.type == 'prismatic':
            motion[:3, 3] = np.asarray(joint.axis, float) * q[joint.name]
        poses[joint.child] = poses[joint.parent] @ local @ motion
    return poses


def world_of(plane, x, y):
    """Core-plane point to world, the REP 103 rule of this test's docstring."""
    return np.array([y, 0.0, -x]) if plane == 'vertical' else np.array([x, y, 0.0])


def quaternion_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def tf_poses(scenario, theta, beta, x_h):
    """Compose frames.static_transforms and moving_transforms from world."""
    edges = {t.child: t for t in frames.static_transforms(scenario)
             + frames.moving_transforms(scenario, theta, beta, x_h)}
    poses = {names.WORLD: np.eye(4)}
    while len(poses) < len(edges) + 1:
        for child, t in edges.items():
            if child not in poses and t.parent in poses:
                local = np.eye(4)
                local[:3, :3] = quaternion_matrix(t.rotation)
                local[:3, 3] = t.translation
                poses[child] = poses[t.parent] @ local
    return poses


SCENARIOS = [('reference_arm', {}), ('testbed', {}),
             ('reference_arm', {'arm.plane': 'vertical', 'arm.payload': 1.0})]
POSES = [(0.0, 0.0, 0.0), (0.3, -0.2, 0.004), (-1.1, 0.9, -0.02), (2.5, 1.4, 0.3)]


@pytest.mark.parametrize('name, overrides', SCENARIOS)
def test_urdf_parses_with_the_joints_of_joint_states(name, overrides):
    scenario = load_scenario(name, overrides)
    robot = URDF.from_xml_string(urdf_text(scenario))
    assert robot.get_root() == names.WORLD
    moving = [j.name for j in robot.joints if j.type != 'fixed']
    # joint_states' names, in its order (README: base_joint θ, linkage_joint β, head_joint x_h).
    assert moving == ['base_joint', 'linkage_joint', 'head_joint']
    assert {link.name for link in robot.links} == set(names.FRAMES)
    arm = scenario.arm
    total = sum(link.inertial.mass for link in robot.links if link.inertial is not None)
    assert total == pytest.approx(arm.m1 + arm.m2 + arm.proximal_mass + arm.payload
                                  + scenario.head.mass, rel=1e-12)
    # Every link's rotational inertia is positive semi-definite.
    for link in robot.links:
        if link.inertial is not None:
            i = link.inertial.inertia
            m = np.array([[i.ixx, i.ixy, i.ixz], [i.ixy, i.iyy, i.iyz], [i.ixz, i.iyz, i.izz]])
            assert np.linalg.eigvalsh(m).min() >= 0.0


@pytest.mark.parametrize('name, overrides', SCENARIOS)
@pytest.mark.parametrize('theta, beta, x_h', POSES)
def test_forward_kinematics_equals_the_core_tip(name, overrides, theta, beta, x_h):
    scenario = load_scenario(name, overrides)
    robot = URDF.from_xml_string(urdf_text(scenario))
    poses = urdf_poses(robot, {'base_joint': theta, 'linkage_joint': beta, 'head_joint': x_h})
    plane, arm = scenario.arm.plane, scenario.arm
    tip = world_of(plane, *ArmDynamics(scenario).tip_position(theta, beta))
    assert np.abs(poses[names.TIP][:3, 3] - tip).max() < TOL
    head = world_of(plane, arm.l1 + arm.l2, x_h)
    assert np.abs(poses[names.HEAD][:3, 3] - head).max() < TOL
    # The published transforms are the URDF's, frame by frame.
    tf = tf_poses(scenario, theta, beta, x_h)
    for frame in names.FRAMES:
        assert np.abs(tf[frame] - poses[frame]).max() < TOL, frame


def test_gravity_is_minus_z_in_world_for_the_vertical_plane():
    # The core: the arm hangs along +x at impact, pulled by gravity (core/dynamics.py).
    # Published: that is world -z, and the tip moves along world +x into the head.
    scenario = load_scenario('testbed')
    assert frames.to_world('vertical', (1.0, 0.0)) == pytest.approx((0.0, 0.0, -1.0), abs=0)
    robot = URDF.from_xml_string(urdf_text(scenario))
    poses = urdf_poses(robot, {'base_joint': 0.0, 'linkage_joint': 0.0, 'head_joint': 0.0})
    length = scenario.arm.l1 + scenario.arm.l2
    assert np.abs(poses[names.TIP][:3, 3] - (0.0, 0.0, -length)).max() < TOL
    # A positive base rotation swings the tip forward (+x) and up (+z): the pendulum.
    swung = urdf_poses(robot, {'base_joint': 0.1, 'linkage_joint': 0.0, 'head_joint': 0.0})
    x, y, z = swung[names.TIP][:3, 3]
    assert x == pytest.approx(length * math.sin(0.1), abs=TOL) and abs(y) < TOL
    assert z == pytest.approx(-length * math.cos(0.1), abs=TOL)
    # Horizontal: z up is the joint axis, no gravity in the model.
    flat = urdf_poses(URDF.from_xml_string(urdf_text(load_scenario('reference_arm'))),
                      {'base_joint': 0.0, 'linkage_joint': 0.0, 'head_joint': 0.0})
    assert abs(flat[names.TIP][2, 3]) < TOL


@pytest.mark.parametrize('theta, beta', [(0.0, 0.0), (0.2, 0.5), (-0.4, 1.2)])
def test_contact_force_in_the_tip_frame_is_along_the_head_axis(theta, beta):
    # The force on the head is along the head axis (core +y); expressed in the tip frame and
    # turned back by the tip's pose it must be that axis in world, at full magnitude.
    scenario = load_scenario('testbed')
    force = 123.0
    local = np.array(frames.tip_in_tip_frame(theta, beta, (0.0, force)))
    pose = tf_poses(scenario, theta, beta, 0.0)[names.TIP]
    world = pose[:3, :3] @ local
    assert np.abs(world - (force, 0.0, 0.0)).max() < 1e-9  # 123 N times 1e-12 round-off
    head_axes = tf_poses(scenario, theta, beta, 0.0)[names.HEAD][:3, :3]
    assert np.abs(head_axes @ (0.0, 1.0, 0.0) - (1.0, 0.0, 0.0)).max() < TOL


def test_urdf_command_writes_the_model(tmp_path):
    out = tmp_path / 'testbed.urdf'
    done = safe_linkage('urdf', '--scenario', 'testbed', '--payload', '0.5', '-o', out)
    assert done.returncode == 0, done.stderr
    robot = URDF.from_xml_string(out.read_text())
    tip = next(link for link in robot.links if link.name == names.TIP)
    assert tip.inertial.mass == 0.5
    printed = safe_linkage('urdf', '--scenario', 'testbed', '--set', 'arm.payload=0.5')
    assert printed.returncode == 0 and printed.stdout == out.read_text()
    bad = safe_linkage('urdf', '--set', 'arm.l2=7')
    assert bad.returncode == 2 and bad.stdout == ''
    assert bad.stderr.startswith('error: arm.l2 = 7') and 'm' in bad.stderr \
        and '[0.05, 3]' in bad.stderr


def test_frame_conversions_take_blocks_of_samples():
    # A block of samples at once (numpy columns) gives what each sample gives alone.
    rng = np.random.default_rng(7)
    theta, beta, f = rng.uniform(-2, 2, 50), rng.uniform(-1, 1, 50), rng.uniform(0, 2e3, 50)
    block = np.array(frames.tip_in_tip_frame(theta, beta, (np.zeros(50), f))).T
    one = np.array([frames.tip_in_tip_frame(a, b, (0.0, c)) for a, b, c in zip(theta, beta, f)])
    assert np.array_equal(block, one)
    for plane in ('vertical', 'horizontal'):
        block = np.array(frames.to_world(plane, (theta, beta))).T
        one = np.array([frames.to_world(plane, (a, b)) for a, b in zip(theta, beta)])
        assert np.array_equal(block, one)
        assert np.array_equal(one, np.array([world_of(plane, a, b) for a, b in
                                             zip(theta, beta)]))
