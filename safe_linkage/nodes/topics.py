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
The QoS of every topic the suite publishes: this module holds QoS profiles only.

The topic and service names are :mod:`safe_linkage.names`'s (no ROS there, so the bag tools
share them); :data:`OFFERED` pairs each of the suite's topics with its type and QoS. Every
measurement topic is reliable and deep enough to hold a whole contact burst (the simulator
publishes up to 20 kHz of samples in and near contact), so nothing is dropped; state that a
late subscriber needs (the payload, the lock, the motion plan) is transient-local.
"""

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_profile_parameter_events,
                       QoSProfile, ReliabilityPolicy)
from safe_linkage.names import (ARM_PAYLOAD, CLOCK, CONTACT_WRENCH, CONTROLLER_READY, DIAGNOSTICS,
                                ESTIMATED_PAYLOAD, HEAD_ACCEL, IMPACT_REPORT, JOINT_STATES,
                                LINKAGE_LOCKED, LINKAGE_STATE, LINKAGE_THRESHOLD, MARKERS,
                                MOTION_PLAN, MOTOR_POSITION, MOTOR_SETPOINT, MOTOR_STATE,
                                PARAMETER_EVENTS, PERMISSIBLE_SPEED,
                                PERMISSIBLE_SPEED_ENERGY_MODEL, PREDICTED_HIC36,
                                PREDICTED_PEAK_FORCE, PRELOAD_CONTROLLER, private,
                                REQUIRED_THRESHOLD, ROBOT_DESCRIPTION, ROSOUT, TF, TF_STATIC,
                                TIP_TWIST)

__all__ = ['MEASUREMENT_QOS', 'STATE_QOS', 'COMMAND_QOS', 'REPORT_QOS', 'CLOCK_QOS',
           'ROSOUT_QOS', 'TF_QOS', 'OFFERED']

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

ROSOUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""``/rosout`` as rcl's logging publishers offer it (their 10 s lifespan aside)."""


def _controller(name: str) -> str:
    return private(PRELOAD_CONTROLLER, name)


OFFERED = {
    CLOCK: ('rosgraph_msgs/msg/Clock', CLOCK_QOS),
    JOINT_STATES: ('sensor_msgs/msg/JointState', MEASUREMENT_QOS),
    CONTACT_WRENCH: ('geometry_msgs/msg/WrenchStamped', MEASUREMENT_QOS),
    HEAD_ACCEL: ('geometry_msgs/msg/AccelStamped', MEASUREMENT_QOS),
    LINKAGE_THRESHOLD: ('std_msgs/msg/Float64', MEASUREMENT_QOS),
    LINKAGE_STATE: ('diagnostic_msgs/msg/DiagnosticArray', MEASUREMENT_QOS),
    MOTOR_POSITION: ('std_msgs/msg/Float64', MEASUREMENT_QOS),
    MOTOR_STATE: ('sensor_msgs/msg/JointState', MEASUREMENT_QOS),
    TIP_TWIST: ('geometry_msgs/msg/TwistStamped', MEASUREMENT_QOS),
    ARM_PAYLOAD: ('std_msgs/msg/Float64', STATE_QOS),
    LINKAGE_LOCKED: ('std_msgs/msg/Bool', STATE_QOS),
    MOTION_PLAN: ('trajectory_msgs/msg/JointTrajectory', STATE_QOS),
    MARKERS: ('visualization_msgs/msg/MarkerArray', COMMAND_QOS),
    ROBOT_DESCRIPTION: ('std_msgs/msg/String', STATE_QOS),
    TF: ('tf2_msgs/msg/TFMessage', TF_QOS),
    TF_STATIC: ('tf2_msgs/msg/TFMessage', STATE_QOS),
    MOTOR_SETPOINT: ('std_msgs/msg/Float64', COMMAND_QOS),
    _controller(REQUIRED_THRESHOLD): ('std_msgs/msg/Float64', COMMAND_QOS),
    _controller(PREDICTED_HIC36): ('std_msgs/msg/Float64', COMMAND_QOS),
    _controller(PREDICTED_PEAK_FORCE): ('std_msgs/msg/Float64', COMMAND_QOS),
    _controller(ESTIMATED_PAYLOAD): ('std_msgs/msg/Float64', STATE_QOS),
    _controller(PERMISSIBLE_SPEED): ('std_msgs/msg/Float64', STATE_QOS),
    _controller(PERMISSIBLE_SPEED_ENERGY_MODEL): ('std_msgs/msg/Float64', STATE_QOS),
    CONTROLLER_READY: ('diagnostic_msgs/msg/DiagnosticStatus', STATE_QOS),
    IMPACT_REPORT: ('diagnostic_msgs/msg/DiagnosticArray', REPORT_QOS),
    DIAGNOSTICS: ('diagnostic_msgs/msg/DiagnosticArray', COMMAND_QOS),
    PARAMETER_EVENTS: ('rcl_interfaces/msg/ParameterEvent', qos_profile_parameter_events),
    ROSOUT: ('rcl_interfaces/msg/Log', ROSOUT_QOS),
}
"""Every topic the suite publishes, and ROS's own that the recorder records: its type and the
QoS its publishers offer (relative names, as in :data:`SUITE_TOPICS`), so that a recorder can
subscribe before the publishers exist."""
