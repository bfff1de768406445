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

Nodes (one executable each):

- ``arm_sim``: the simulated arm, linkage, tensor motor and head; owns time.
- ``preload_controller``: keeps the threshold just above the loads.
- ``impact_monitor``: HIC36, HIC15 and peak force of every impact, live.
- ``bag_recorder``: records topics into rosbag2 MCAP bags.
- ``bag_player``: plays a bag back onto the graph.
- ``bringup``: the whole suite in one process (``safe-linkage run``);
  ``foxglove_live`` serves it to Foxglove.

Their parts: ``topics`` (the QoS of every topic, with the names of
:mod:`safe_linkage.names`), ``convert`` (messages from and to core types), ``params``
(parameter descriptors and the scenario as parameters), ``runner`` (the ``main()``
pattern), ``signals`` (how Ctrl-C ends a node), ``robot_state`` (the robot model and its
frames for viewers), ``matching`` (the readers of a publisher: subscribed, matched,
acknowledged), ``markers`` (the arm as RViz markers), ``cdr`` (fixed-layout messages
as CDR bytes, a block at a time) and ``block_cdr`` (the simulator's sample blocks as the
rows of its topics).
"""

__all__ = []
