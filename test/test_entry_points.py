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
A program whose Python lacks one of its packages: one line naming it, exit 1, no traceback.

The installed console scripts run as real processes in a Python where one module cannot
be imported (a ``sitecustomize`` on ``PYTHONPATH`` puts ``None`` in its place in
``sys.modules``, which is what Python does for a module it could not find: the import
raises ``ModuleNotFoundError`` naming it), as a colcon workspace's Python without ``mcap``
is. The pinned version the line gives is read here from ``constraints.txt``.
"""

import os
import re
import subprocess

import pytest
from safe_linkage.entry_points import missing_dependency
from support import BIN, ROOT


def pinned(dist):
    for line in (ROOT / 'constraints.txt').read_text(encoding='utf-8').splitlines():
        name, _, version = line.partition('==')
        if name.strip().lower() == dist.lower():
            return f'{dist}=={version.strip()}'
    raise AssertionError(f'{dist} is not pinned in constraints.txt')


def run_without(tmp_path, module, *argv):
    hide = tmp_path / 'hide'
    hide.mkdir()
    (hide / 'sitecustomize.py').write_text(f'import sys\nsys.modules[{module!r}] = None\n',
                                           encoding='utf-8')
    # The session's isolation all the same, should the program get as far as rclpy.
    env = {'PYTHONPATH': str(hide), 'PATH': '/usr/bin:/bin',
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
           'ROS_DOMAIN_ID': os.environ['ROS_DOMAIN_ID']}
    return subprocess.run([str(BIN / argv[0]), *argv[1:]], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, env=env)


@pytest.mark.parametrize('program, module, dist', [
    (['bag_recorder'], 'mcap', 'mcap'),
    (['bag_player', 'no_bag'], 'mcap', 'mcap'),
    (['safe-linkage', 'analyze', 'no_bag'], 'mcap', 'mcap'),
    (['safe-linkage', 'simulate'], 'yaml', 'PyYAML'),
])
def test_a_missing_python_package_is_one_line_naming_it(tmp_path, program, module, dist):
    done = run_without(tmp_path, module, *program)
    assert done.returncode == 1, done.stdout + done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f'error: {program[0]}'), lines[0]
    assert f'needs the Python package {dist},' in lines[0], lines[0]
    assert f'pip install {pinned(dist)}' in lines[0], lines[0]
    assert 'Traceback' not in done.stdout + done.stderr


@pytest.mark.parametrize('program', ['arm_sim', 'impact_monitor', 'bringup'])
def test_a_missing_ros_package_says_to_source_ros(tmp_path, program):
    done = run_without(tmp_path, 'rclpy', program)
    assert done.returncode == 1, done.stdout + done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert re.match(rf'error: {program} needs the ROS 2 package rclpy, ', lines[0]), lines[0]
    assert 'source a ROS 2 Jazzy setup' in lines[0]


def test_a_module_of_the_package_itself_is_a_bug_not_a_dependency():
    assert missing_dependency(ModuleNotFoundError('x', name='safe_linkage.nodes.x'),
                              'arm_sim') is None
    line = missing_dependency(ModuleNotFoundError('x', name='mcap_ros2.decoder'), 'analyze')
    assert 'mcap-ros2-support' in line
