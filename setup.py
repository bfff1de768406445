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

"""Build script of the safe_linkage ament_python package."""

from glob import glob

from setuptools import find_packages
from setuptools import setup

package_name = 'safe_linkage'

# One entry per executable: `ros2 run safe_linkage <name>` finds them in
# lib/safe_linkage/ after a colcon build; a pip install puts them on PATH.
# Each imports its module only when it runs (safe_linkage/entry_points.py), so a Python
# package missing there is one line naming it, not a traceback.
CONSOLE_SCRIPTS = [
    'safe-linkage = safe_linkage.entry_points:cli',
    'arm_sim = safe_linkage.entry_points:arm_sim',
    'preload_controller = safe_linkage.entry_points:preload_controller',
    'impact_monitor = safe_linkage.entry_points:impact_monitor',
    'bag_recorder = safe_linkage.entry_points:bag_recorder',
    'bag_player = safe_linkage.entry_points:bag_player',
    'bringup = safe_linkage.entry_points:bringup',
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        # The pins too: the one line of a missing dependency names the pinned version, and
        # a workspace installs the PyPI-only ones from them (docs/ros2.md).
        ('share/' + package_name, ['package.xml', 'requirements.txt', 'constraints.txt']),
        ('share/' + package_name + '/config',
         sorted(glob('config/*.yaml') + glob('config/*.json'))),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'numba', 'pyyaml', 'mcap',
                      'mcap-ros2-support', 'tqdm'],
    zip_safe=True,
    maintainer='safe_linkage maintainers',
    maintainer_email='maintainers@safe-linkage.invalid',
    description='Simulation, preload control, injury monitoring and bag analysis '
                'for a spring-preloaded flexible safety linkage.',
    license='Apache-2.0',
    python_requires='>=3.10',
    extras_require={'test': ['pytest', 'hypothesis', 'rosbags']},
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
