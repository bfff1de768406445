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
package.xml declares every package that safe_linkage/, launch/ and test/ import.

Every ``import`` statement (also inside functions) is read with ``ast``. A module of the
standard library or of this repository needs nothing. A ROS package (a module installed
from a ``ros-jazzy-*`` wheel, or one of the ROS packages a ROS install has and these wheels
do not, listed below) must be declared under its own name; a Python library must be
declared under its rosdep key, or, having none, be named in a package.xml comment. Code
and launch files need an ``exec_depend``/``depend``; imports only the tests make may be a
``test_depend``. An import in none of these classes fails, naming the files.
"""

import ast
import importlib.metadata as md
from pathlib import Path
import re
import sys
from xml.etree import ElementTree as ET

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ('safe_linkage', 'launch', 'test')

ROSDEP_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm', 'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis', 'urdf_parser_py': 'urdfdom_py',
    'websockets': 'python3-websockets', 'lxml': 'python3-lxml',
}
"""Python modules with a rosdep key (rosdistro's rosdep/python.yaml, or the ROS package)."""

PYPI_ONLY = {'mcap': 'mcap', 'mcap_ros2': 'mcap-ros2-support', 'rosbags': 'rosbags',
             'dask': 'dask', 'distributed': 'distributed', 'foxglove': 'foxglove-sdk'}
"""Python modules without a rosdep key, and their PyPI names."""

ROS_NOT_IN_WHEELS = {'tf2_msgs', 'launch', 'launch_ros'}
"""ROS packages (same module and package name) that the ros-jazzy-* wheels here lack."""

RUN_TAGS = ('depend', 'exec_depend')
TEST_TAGS = RUN_TAGS + ('test_depend',)


def imports():
    """Return ``{top-level module: {file, ...}}`` of every absolute import."""
    out = {}
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob('*.py')):
            tree = ast.parse(path.read_text(encoding='utf-8'), str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    out.setdefault(name.split('.')[0], set()).add(
                        str(path.relative_to(ROOT)))
    return out


def local_modules():
    names = {'safe_linkage'}
    names |= {p.stem for p in (ROOT / 'test').glob('*.py')}
    names |= {p.parent.name for p in (ROOT / 'test').glob('*/__init__.py')}  # test/support
    return names


def manifest():
    text = (ROOT / 'package.xml').read_text(encoding='utf-8')
    root = ET.fromstring(text)
    declared = {}
    for child in root:
        if isinstance(child.tag, str) and child.tag.endswith('depend'):
            declared.setdefault(child.text.strip(), set()).add(child.tag)
    comments = ' '.join(re.findall(r'<!--(.*?)-->', text, flags=re.S))
    return declared, comments


def ros_package(module):
    if module in ROS_NOT_IN_WHEELS:
        return True
    dists = md.packages_distributions().get(module, [])
    return any(d.startswith(('ros-jazzy-', 'ros-')) for d in dists)


def test_every_import_is_declared():
    declared, comments = manifest()
    local = local_modules()
    problems = []
    for module, files in sorted(imports().items()):
        if module in sys.stdlib_module_names or module in local:
            continue
        tests_only = all(f.startswith('test/') for f in files)
        tags = TEST_TAGS if tests_only else RUN_TAGS
        where = ', '.join(sorted(files)[:3]) + (' ...' if len(files) > 3 else '')
        if module in PYPI_ONLY:
            if not re.search(r'\b' + re.escape(PYPI_ONLY[module]) + r'\b', comments):
                problems.append(f'{module} (PyPI {PYPI_ONLY[module]}, no rosdep key), '
                                f'imported by {where}: name it in a package.xml comment')
            continue
        key = module if ros_package(module) else ROSDEP_KEYS.get(module)
        if key is None:
            problems.append(f'{module}, imported by {where}: unknown to this test; declare it '
                            'in package.xml (rosdep key) and add it to ROSDEP_KEYS or PYPI_ONLY')
        elif not declared.get(key, set()) & set(tags):
            tag = 'test_depend' if tests_only else 'exec_depend'
            problems.append(f'{module}, imported by {where}: package.xml needs '
                            f'<{tag}>{key}</{tag}>')
    assert not problems, '\n'.join(problems)


def test_the_check_sees_the_packages_the_issue_named():
    # The issue found these imported and undeclared: the scan must see each import.
    found = imports()
    for module in ('trajectory_msgs', 'visualization_msgs', 'builtin_interfaces', 'launch',
                   'launch_ros', 'ament_index_python'):
        assert module in found, module
    declared, _ = manifest()
    assert declared['launch_ros'] == {'exec_depend'}
