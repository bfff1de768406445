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
The QoS of every topic the suite publishes, and its topic and service names.

The names live in :mod:`safe_linkage.names` (no ROS there, so the bag tools share them) and
are imported here so a node finds a topic's name and its QoS in one module. Every
measurement topic is reliable and deep enough to hold a whole contact burst (the simulator
publishes up to 20 kHz of samples in and near contact), so nothing is dropped; state that a
late subscriber needs (the payload, the lock, the motion plan) is transient-local.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from safe_linkage.names import (ARM_PAYLOAD, CLOCK, CONTACT_WRENCH, CONTROLLER_READY,
                                DIAGNOSTICS, ESTIMATED_PAYLOAD, HEAD_ACCEL, IMPACT_REPORT,
                                JOINT_STATES, LINKAGE_LOCK_SERVICE, LINKAGE_LOCKED,
                                LINKAGE_THRESHOLD, MARKERS, MOTION_PLAN, MOTOR_POSITION,
                                MOTOR_SETPOINT, MOTOR_STATE, PREDICTED_HIC36,
                                PREDICTED_PEAK_FORCE, REQUIRED_THRESHOLD, RESET,
                                ROBOT_DESCRIPTION, START_IMPACT, SUITE_TOPICS, TF, TF_STATIC,
                                TIP_TWIST)

__all__ = [
    'CLOCK', 'JOINT_STATES', 'CONTACT_WRENCH', 'HEAD_ACCEL', 'LINKAGE_THRESHOLD',
    'LINKAGE_LOCKED', 'LINKAGE_LOCK_SERVICE', 'MOTOR_POSITION', 'MOTOR_STATE', 'MOTOR_SETPOINT',
    'TIP_TWIST',
    'ARM_PAYLOAD', 'MOTION_PLAN', 'MARKERS', 'IMPACT_REPORT', 'DIAGNOSTICS',
    'TF', 'TF_STATIC', 'ROBOT_DESCRIPTION', 'TF_QOS', 'REQUIRED_THRESHOLD', 'PREDICTED_HIC36',
    'PREDICTED_PEAK_FORCE', 'START_IMPACT', 'RESET', 'ESTIMATED_PAYLOAD', 'CONTROLLER_READY',
    'MEASUREMENT_QOS', 'STATE_QOS', 'COMMAND_QOS', 'REPORT_QOS', 'CLOCK_QOS', 'SUITE_TOPICS',
]

MEASUREMENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
"""Reliable, 10,000 deep: a whole contact burst at 20 kHz fits with room to spare."""

STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Latched: the last value reaches subscribers that join later."""

COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
"""Setpoints and low-rate outputs."""

REPORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Impact reports: the last 100 reach a subscriber that joins later."""

CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
"""Simulated time; rclpy's time source subscribes best-effort, which matches."""

TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
"""``/tf`` as tf2_ros's broadcaster publishes it (reliable, volatile, depth 100)."""
