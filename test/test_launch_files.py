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
Every executable and parameter file a launch file names is in the installed package.

Needs no ``ros2`` and no ``launch``: the launch files are read as Python source (``Node(...,
executable='...')`` and ``os.path.join(share, 'config', '<file>.yaml')``) and checked against
a real colcon install. A missing parameter file would only be a warning at ``ros2 launch``
time (launch_ros skips it), so this is where it is caught. ``test_ros2cli.py`` checks the
same through the launch API where that is installed.
"""

import ast
import os
from pathlib import Path

import pytest
from support import PACKAGE, ROOT

pytestmark = pytest.mark.e2e

LAUNCH_FILES = sorted((ROOT / 'launch').glob('*.launch.py'))


def launch_references(source: str):
    """Return ``(packages, executables, share-relative paths)`` a launch file's source names."""
    packages, executables, paths = [], [], []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.id if isinstance(func, ast.Name) else getattr(func, 'attr', '')
        if name == 'Node':
            kw = {k.arg: k.value for k in node.keywords}
            for key, out in (('package', packages), ('executable', executables)):
                assert isinstance(kw.get(key), ast.Constant), \
                    f'Node {key} is not a literal: extend this check'
                out.append(kw[key].value)
        elif name == 'join' and len(node.args) > 1 and all(
                isinstance(a, ast.Constant) and isinstance(a.value, str)
                for a in node.args[1:]):
            # os.path.join(<the package's share directory>, 'config', '<file>')
            paths.append('/'.join(a.value for a in node.args[1:]))
    return packages, executables, paths


def missing_in(prefix: Path, source: str):
    """List what a launch file names that the install prefix lacks."""
    packages, executables, paths = launch_references(source)
    problems = [f'package {p} is not {PACKAGE}' for p in packages if p != PACKAGE]
    for exe in executables:
        path = prefix / 'lib' / PACKAGE / exe
        if not (path.is_file() and os.access(path, os.X_OK)):
            problems.append(f'no executable lib/{PACKAGE}/{exe}')
    for rel in paths:
        if not (prefix / 'share' / PACKAGE / rel).is_file():
            problems.append(f'no file share/{PACKAGE}/{rel}')
    return problems


def test_there_is_a_launch_file():
    assert LAUNCH_FILES, 'launch/ holds no *.launch.py'


@pytest.mark.parametrize('launch_file', LAUNCH_FILES, ids=[p.name for p in LAUNCH_FILES])
def test_what_a_launch_file_names_is_installed(colcon_install, launch_file):
    installed = colcon_install / 'share' / PACKAGE / 'launch' / launch_file.name
    assert installed.is_file(), f'{launch_file.name} is not installed'
    source = installed.read_text(encoding='utf-8')
    _, executables, paths = launch_references(source)
    assert executables, f'{launch_file.name} starts no node'
    if '.yaml' in source:
        assert any(p.endswith('.yaml') for p in paths), 'a .yaml file is named but not found'
    assert missing_in(colcon_install, source) == []


def test_the_check_notices_what_is_missing(colcon_install):
    source = '\n'.join([
        'from launch_ros.actions import Node',
        "x = os.path.join(share, 'config', 'no_such_arm.yaml')",
        "Node(package='safe_linkage', executable='no_such_node')",
        "Node(package='other_pkg', executable='arm_sim')"])
    assert missing_in(colcon_install, source) == [
        'package other_pkg is not safe_linkage',
        f'no executable lib/{PACKAGE}/no_such_node',
        f'no file share/{PACKAGE}/config/no_such_arm.yaml',
    ]
