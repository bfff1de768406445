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
Topic and service names and their QoS, in one place.

Names are relative, so a namespace (``--ros-args -r __ns:=/cell1``) or a remapping moves
them; ``~/`` names are private to their node. Every measurement topic is reliable and deep
enough to hold a whole contact burst (the simulator publishes up to 20 kHz of samples in
and near contact), so nothing is dropped; state that a late subscriber needs (the payload,
the lock, the motion plan) is transient-local.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = [
    'CLOCK', 'JOINT_STATES', 'CONTACT_WRENCH', 'HEAD_ACCEL', 'LINKAGE_THRESHOLD',
    'LINKAGE_LOCKED', 'LINKAGE_LOCK_SERVICE', 'MOTOR_POSITION', 'MOTOR_STATE', 'MOTOR_SETPOINT',
    'TIP_TWIST',
    'ARM_PAYLOAD', 'MOTION_PLAN', 'MARKERS', 'IMPACT_REPORT', 'DIAGNOSTICS',
    'TF', 'TF_STATIC', 'ROBOT_DESCRIPTION', 'TF_QOS', 'REQUIRED_THRESHOLD', 'PREDICTED_HIC36',
    'PREDICTED_PEAK_FORCE', 'START_IMPACT', 'RESET', 'ESTIMATED_PAYLOAD', 'CONTROLLER_READY',
    'MEASUREMENT_QOS', 'STATE_QOS', 'COMMAND_QOS', 'REPORT_QOS', 'CLOCK_QOS', 'SUITE_TOPICS',
]

CLOCK = '/clock'
JOINT_STATES = 'joint_states'
CONTACT_WRENCH = 'contact/wrench'
HEAD_ACCEL = 'head/accel'
LINKAGE_THRESHOLD = 'linkage/threshold'
LINKAGE_LOCKED = 'linkage/locked'
LINKAGE_LOCK_SERVICE = 'linkage/lock'
MOTOR_POSITION = 'tensor_motor/position'
MOTOR_STATE = 'tensor_motor/joint_states'
MOTOR_SETPOINT = 'tensor_motor/setpoint'
TIP_TWIST = 'tip/twist'
ARM_PAYLOAD = 'arm/payload'
MOTION_PLAN = 'motion/plan'
MARKERS = 'visualization_markers'
IMPACT_REPORT = 'impact/report'
TF = '/tf'
TF_STATIC = '/tf_static'
ROBOT_DESCRIPTION = 'robot_description'
DIAGNOSTICS = '/diagnostics'
REQUIRED_THRESHOLD = '~/required_threshold'
PREDICTED_HIC36 = '~/predicted_hic36'
PREDICTED_PEAK_FORCE = '~/predicted_peak_force'
START_IMPACT = '~/start_impact'
RESET = '~/reset'
ESTIMATED_PAYLOAD = '~/estimated_payload'
CONTROLLER_READY = 'preload_controller/ready'
"""Latched DiagnosticStatus: whether the preload is in place for the planned motion (OK),
the motion must wait (WARN) or is refused (ERROR); key ``plan_stamp`` names the plan."""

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

SUITE_TOPICS = (JOINT_STATES, CONTACT_WRENCH, HEAD_ACCEL, LINKAGE_THRESHOLD, LINKAGE_LOCKED,
                MOTOR_POSITION, MOTOR_STATE, MOTOR_SETPOINT, TIP_TWIST, ARM_PAYLOAD, MOTION_PLAN,
                MARKERS,
                IMPACT_REPORT, 'preload_controller/required_threshold',
                'preload_controller/predicted_hic36', 'preload_controller/predicted_peak_force',
                'preload_controller/estimated_payload', CONTROLLER_READY, ROBOT_DESCRIPTION, TF,
                TF_STATIC)
"""The suite's own topics, relative, as a recorder subscribes to them by default."""
