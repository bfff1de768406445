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
The ROS 2 nodes: thin rclpy glue over the core.

``arm_sim`` (the simulated arm, linkage, tensor motor and head, owning time),
``preload_controller`` (keeps the threshold just above the loads), ``impact_monitor``
(HIC36 and peak force per impact, live), ``bag_recorder`` (rosbag2 MCAP bags) and
``bringup`` (all of them in one process). Names and QoS are in ``topics``; message
conversions in ``convert``; parameter descriptors and the scenario as parameters in
``params``; how Ctrl-C ends a node in ``signals``.
"""

__all__ = []
