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
The installed layout a ROS 2 user relies on, built for real with colcon.

``colcon build`` puts every console script in ``lib/safe_linkage/`` (where ``ros2 run``
looks), the ament index marker, ``package.xml``, the config and launch files under
``share/``; ``ament_index_python`` then finds the package from ``AMENT_PREFIX_PATH``.
"""

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from support import PACKAGE, ROOT
from support.ros2_cli import console_scripts

pytestmark = pytest.mark.e2e


def expected_data_files():
    """Return the data files the source tree says must be installed, relative to share/."""
    files = [f'ament_index/resource_index/packages/{PACKAGE}', f'{PACKAGE}/package.xml']
    files += [f'{PACKAGE}/config/{p.name}' for p in sorted((ROOT / 'config').glob('*.yaml'))]
    files += [f'{PACKAGE}/launch/{p.name}'
              for p in sorted((ROOT / 'launch').glob('*.launch.py'))]
    return files


def layout_problems(prefix: Path):
    """List what is missing or wrong in an isolated install prefix of the package."""
    problems = []
    for exe in console_scripts():
        path = prefix / 'lib' / PACKAGE / exe
        if not path.is_file():
            problems.append(f'missing executable lib/{PACKAGE}/{exe}')
        elif not os.access(path, os.X_OK):
            problems.append(f'lib/{PACKAGE}/{exe} is not executable')
    for rel in expected_data_files():
        if not (prefix / 'share' / rel).is_file():
            problems.append(f'missing share/{rel}')
    return problems


def installed_env(prefix: Path):
    site = next(prefix.glob('lib/python3*/site-packages'))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site))
    env.pop('SAFE_LINKAGE_CONFIG', None)
    return env


def test_every_executable_and_data_file_is_installed(colcon_install):
    assert console_scripts(), 'setup.py declares no executable'
    assert layout_problems(colcon_install) == []


def test_the_layout_check_notices_a_missing_file(colcon_install, tmp_path):
    broken = tmp_path / 'install'
    shutil.copytree(colcon_install, broken, symlinks=True)
    exe = console_scripts()[0]
    (broken / 'lib' / PACKAGE / exe).unlink()
    (broken / 'share' / PACKAGE / 'config' / 'reference_arm.yaml').unlink()
    problems = layout_problems(broken)
    assert f'missing executable lib/{PACKAGE}/{exe}' in problems
    assert f'missing share/{PACKAGE}/config/reference_arm.yaml' in problems


def test_ament_index_finds_the_installed_share(colcon_install):
    code = ('import json\n'
            'from ament_index_python.packages import get_package_share_directory\n'
            f'print(json.dumps(get_package_share_directory({PACKAGE!r})))\n')
    done = subprocess.run([sys.executable, '-c', code], env=installed_env(colcon_install),
                          capture_output=True, text=True, timeout=60, cwd=colcon_install)
    assert done.returncode == 0, done.stderr
    share = Path(json.loads(done.stdout))
    assert share == colcon_install / 'share' / PACKAGE
    assert (share / 'config' / 'reference_arm.yaml').is_file()


def test_the_installed_copy_is_the_one_imported(colcon_install, tmp_path):
    code = 'import safe_linkage; print(safe_linkage.__file__)'
    done = subprocess.run([sys.executable, '-c', code], env=installed_env(colcon_install),
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()).is_relative_to(colcon_install)


def test_installed_executable_runs_as_ros2_run_would(colcon_install, tmp_path):
    exe = colcon_install / 'lib' / PACKAGE / 'safe-linkage'
    env = installed_env(colcon_install)
    helped = subprocess.run([str(exe), '--help'], env=env, capture_output=True, text=True,
                            timeout=60, cwd=tmp_path)
    assert helped.returncode == 0, helped.stderr
    assert 'simulate' in helped.stdout
    # From an unrelated folder the scenario is found through AMENT_PREFIX_PATH alone.
    ran = subprocess.run([str(exe), 'simulate', '--scenario', 'reference_arm', '--locked',
                          '--duration', '0.02', '--json'], env=env, capture_output=True,
                         text=True, timeout=120, cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    summary = json.loads(ran.stdout)
    assert summary['locked'] is True
    assert summary['peak_force_n'] > 0.0
