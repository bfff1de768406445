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
The console scripts: each imports what it runs only once it runs.

So a Python package the program needs and this Python lacks (a colcon workspace whose
Python has ROS but not ``mcap``, say) is one line naming the package and how to install
it, exit status 1, never a traceback. ``python -m safe_linkage.entry_points NAME ARGS...``
runs one of them by name (``bringup`` starts the recorder so). Imports nothing but the
standard library until then.
"""

import importlib
from pathlib import Path
import re
import sys
from typing import Optional

__all__ = ['PYPI_NAMES', 'missing_dependency', 'arm_sim', 'preload_controller',
           'impact_monitor', 'bag_recorder', 'bag_player', 'bringup', 'cli']

PYPI_NAMES = {
    'mcap': 'mcap', 'mcap_ros2': 'mcap-ros2-support', 'foxglove': 'foxglove-sdk',
    'yaml': 'PyYAML', 'numpy': 'numpy', 'scipy': 'scipy', 'tqdm': 'tqdm',
    'matplotlib': 'matplotlib', 'dask': 'dask', 'distributed': 'distributed',
}
"""Python modules the package imports that are not ROS packages, and their PyPI names."""

_ROS = re.compile(r'^(rclpy|rcl_interfaces|rosidl_\w+|ament_index_python|launch|launch_ros|'
                  r'builtin_interfaces|rosgraph_msgs|\w+_msgs|\w+_srvs)$')
_PROGRAMS = {
    'arm_sim': ('safe_linkage.nodes.arm_sim', 'main'),
    'preload_controller': ('safe_linkage.nodes.preload_controller', 'main'),
    'impact_monitor': ('safe_linkage.nodes.impact_monitor', 'main'),
    'bag_recorder': ('safe_linkage.nodes.bag_recorder', 'main'),
    'bag_player': ('safe_linkage.nodes.bag_player', 'main'),
    'bringup': ('safe_linkage.nodes.bringup', 'main'),
    'safe-linkage': ('safe_linkage.cli', 'main'),
}


def _constraints() -> Optional[Path]:
    """Return the package's pins (constraints.txt): the source tree's, or the installed one."""
    package = Path(__file__).resolve().parent
    candidates = [package.parent / 'constraints.txt']
    if len(package.parents) > 3:   # <prefix>/lib/pythonX.Y/site-packages/safe_linkage
        candidates.append(package.parents[3] / 'share' / 'safe_linkage' / 'constraints.txt')
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return None


def _pinned(dist: str, constraints: Optional[Path]) -> str:
    if constraints is not None:
        wanted = re.sub(r'[-_.]+', '-', dist).lower()
        for line in constraints.read_text(encoding='utf-8').splitlines():
            name, sep, version = line.strip().partition('==')
            if sep and re.sub(r'[-_.]+', '-', name).lower() == wanted:
                return f'{dist}=={version.strip()}'
    return dist


def missing_dependency(exc: ModuleNotFoundError, program: str) -> Optional[str]:
    """
    Return the one line for a module that could not be imported, or None if it is ours.

    Parameters
    ----------
    exc
        The import error.
    program
        The program's name, for the line.

    Returns
    -------
    str or None
        ``error: PROGRAM needs the Python package ...``, naming what to install: the PyPI
        distribution at its pinned version, or a ROS 2 Jazzy package (a sourced ROS
        setup); None for a module of this package (a bug, not a missing dependency).

    """
    name = (exc.name or '').split('.')[0]
    if not name or name == 'safe_linkage':
        return None
    python = sys.executable
    if _ROS.match(name) and name not in PYPI_NAMES:
        return (f'error: {program} needs the ROS 2 package {name}, which {python} cannot '
                f'import: source a ROS 2 Jazzy setup (. /opt/ros/jazzy/setup.bash and the '
                f"workspace's install/setup.bash), or use the project's .venv "
                f'(./scripts/bootstrap)')
    constraints = _constraints()
    dist = PYPI_NAMES.get(name, name)
    where = f' (pinned in {constraints})' if constraints is not None else ''
    return (f'error: {program} needs the Python package {dist}, which {python} cannot '
            f'import: pip install {_pinned(dist, constraints)}{where}; see "Python '
            f'dependencies in a workspace" in safe_linkage\'s docs/ros2.md')


def _run(program: str):
    module, function = _PROGRAMS[program]
    try:
        return getattr(importlib.import_module(module), function)()
    except ModuleNotFoundError as exc:
        line = missing_dependency(exc, program)
        if line is None:
            raise
        print(line, file=sys.stderr)
        raise SystemExit(1) from None


def arm_sim():
    """Run ``arm_sim``."""
    return _run('arm_sim')


def preload_controller():
    """Run ``preload_controller``."""
    return _run('preload_controller')


def impact_monitor():
    """Run ``impact_monitor``."""
    return _run('impact_monitor')


def bag_recorder():
    """Run ``bag_recorder``."""
    return _run('bag_recorder')


def bag_player():
    """Run ``bag_player``."""
    return _run('bag_player')


def bringup():
    """Run ``bringup``."""
    return _run('bringup')


def cli():
    """Run the ``safe-linkage`` command line; return its exit status."""
    return _run('safe-linkage')


if __name__ == '__main__':
    if len(sys.argv) < 2 or sys.argv[1] not in _PROGRAMS:
        print(f'usage: python -m safe_linkage.entry_points {{{",".join(_PROGRAMS)}}} '
              '[ARGS...]', file=sys.stderr)
        raise SystemExit(2)
    program = sys.argv.pop(1)
    result = _run(program)
    raise SystemExit(result if isinstance(result, int) else 0)
