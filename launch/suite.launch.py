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
The whole suite, one node per process: ``ros2 launch safe_linkage suite.launch.py``.

Arguments: ``params_file`` (a scenario as a ROS parameter file; default the installed
``config/reference_arm.yaml``), ``payload`` [kg], ``real_time_factor``, ``cycle_sequence``
and ``record`` (true adds the bag recorder, writing to ``bag_path``).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description() -> LaunchDescription:
    """Return the suite: arm_sim, preload_controller, impact_monitor, bag_recorder."""
    share = get_package_share_directory('safe_linkage')
    params = LaunchConfiguration('params_file')
    payload = ParameterValue(LaunchConfiguration('payload'), value_type=float)
    sim_time = {'use_sim_time': True}
    return LaunchDescription([
        DeclareLaunchArgument('params_file',
                              default_value=os.path.join(share, 'config', 'reference_arm.yaml'),
                              description='scenario as a ROS parameter file'),
        DeclareLaunchArgument('payload', default_value='0.5', description='payload [kg]'),
        DeclareLaunchArgument('real_time_factor', default_value='1.0',
                              description='simulated seconds per wall second (0: fastest)'),
        DeclareLaunchArgument('cycle_sequence', default_value='locked,free',
                              description="linkage per cycle, e.g. 'locked,free'"),
        DeclareLaunchArgument('record', default_value='false',
                              description='record a rosbag2 MCAP bag'),
        DeclareLaunchArgument('bag_path', default_value='',
                              description='bag folder (default: timestamped)'),
        # The simulation starts once the monitor (and the recorder) subscribe: they miss no
        # sample of the first impact.
        Node(package='safe_linkage', executable='arm_sim', name='arm_sim', output='screen',
             parameters=[params, {'arm.payload': payload,
                                  'real_time_factor': ParameterValue(
                                      LaunchConfiguration('real_time_factor'), value_type=float),
                                  'cycle_sequence': LaunchConfiguration('cycle_sequence'),
                                  'start_after_subscribers': PythonExpression([
                                      "'impact_monitor,bag_recorder' if '",
                                      LaunchConfiguration('record'),
                                      "'.lower() == 'true' else 'impact_monitor'"])}]),
        Node(package='safe_linkage', executable='preload_controller',
             name='preload_controller', output='screen',
             parameters=[params, sim_time, {'arm.payload': payload, 'payload_mass': payload}]),
        Node(package='safe_linkage', executable='impact_monitor', name='impact_monitor',
             output='screen', parameters=[sim_time]),
        Node(package='safe_linkage', executable='bag_recorder', name='bag_recorder',
             output='screen', condition=IfCondition(LaunchConfiguration('record')),
             parameters=[sim_time, {'bag_path': LaunchConfiguration('bag_path')}]),
    ])
