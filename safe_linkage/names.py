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
The suite's names in one place: topics, services, nodes, joints and frames.

Nothing here imports ROS, so the bag tools and the analysis use the same names as the
nodes (:mod:`safe_linkage.nodes.topics` adds the QoS profiles).

Topic and service names are relative, so a namespace (``--ros-args -r __ns:=/cell1``) or a
remapping moves them; ``~/`` names are private to their node, and :func:`private` spells
them out as another node sees them. Frame names follow REP 105 (see
:mod:`safe_linkage.description.frames` for the transforms between them).
"""

__all__ = [
    # nodes
    'ARM_SIM', 'PRELOAD_CONTROLLER', 'IMPACT_MONITOR', 'BAG_RECORDER', 'BAG_PLAYER',
    'FOXGLOVE_LIVE', 'private',
    # topics and services
    'CLOCK', 'JOINT_STATES', 'CONTACT_WRENCH', 'HEAD_ACCEL', 'LINKAGE_THRESHOLD',
    'LINKAGE_LOCKED', 'LINKAGE_STATE', 'LINKAGE_LOCK_SERVICE', 'MOTOR_POSITION', 'MOTOR_STATE',
    'MOTOR_SETPOINT',
    'TIP_TWIST', 'ARM_PAYLOAD', 'MOTION_PLAN', 'MARKERS', 'IMPACT_REPORT', 'DIAGNOSTICS', 'TF',
    'TF_STATIC', 'ROBOT_DESCRIPTION', 'PARAMETER_EVENTS', 'ROSOUT', 'REQUIRED_THRESHOLD',
    'PREDICTED_HIC36', 'PREDICTED_PEAK_FORCE', 'PERMISSIBLE_SPEED',
    'PERMISSIBLE_SPEED_ENERGY_MODEL', 'START_IMPACT', 'RESET', 'ESTIMATED_PAYLOAD',
    'CONTROLLER_READY', 'SUITE_TOPICS', 'RECORDED_TOPICS',
    # joints
    'BASE_JOINT', 'LINKAGE_JOINT', 'HEAD_JOINT', 'JOINT_NAMES', 'MOTOR_JOINT',
    # frames
    'WORLD', 'BASE', 'PROXIMAL', 'DISTAL', 'TIP', 'HEAD_MOUNT', 'HEAD', 'FRAMES',
]

# -- nodes -----------------------------------------------------------------------------

ARM_SIM = 'arm_sim'
"""The simulated arm with the linkage."""
PRELOAD_CONTROLLER = 'preload_controller'
"""Sets the spring preload for the payload and the planned motion."""
IMPACT_MONITOR = 'impact_monitor'
"""Finds the impacts in the force and acceleration streams and reports their figures."""
BAG_RECORDER = 'bag_recorder'
"""Records topics to a rosbag2 MCAP bag."""
BAG_PLAYER = 'rosbag2_player'
"""Plays a bag back (named like ``ros2 bag play``'s node)."""
FOXGLOVE_LIVE = 'foxglove_live'
"""Serves the live topics to Foxglove."""


def private(node: str, name: str) -> str:
    """
    Return a node-private name (``~/x``) as other nodes see it (``node/x``).

    Parameters
    ----------
    node
        The node's name, e.g. :data:`PRELOAD_CONTROLLER`.
    name
        A private name (``~/...``).

    Returns
    -------
    str
        The relative name ``node/...``.

    """
    if not name.startswith('~/'):
        # Imported here: the names import nothing else (numpy and the core stay unloaded).
        from safe_linkage.core.errors import ParameterError
        raise ParameterError('name', '', name, "a name that starts with '~/'",
                             'not a private name')
    return f'{node}/{name[2:]}'


# -- topics and services ---------------------------------------------------------------

CLOCK = '/clock'
JOINT_STATES = 'joint_states'
CONTACT_WRENCH = 'contact/wrench'
HEAD_ACCEL = 'head/accel'
LINKAGE_THRESHOLD = 'linkage/threshold'
LINKAGE_LOCKED = 'linkage/locked'
LINKAGE_STATE = 'linkage/state'
"""Stamped, at every coarse sample: the threshold, the payload and the lock, as an impact's
context is read (by stamp); ``linkage/threshold``, ``arm/payload`` and ``linkage/locked``
carry the same unstamped, for plots and the controller's latest values."""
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
PARAMETER_EVENTS = '/parameter_events'
ROSOUT = '/rosout'
REQUIRED_THRESHOLD = '~/required_threshold'
PREDICTED_HIC36 = '~/predicted_hic36'
PREDICTED_PEAK_FORCE = '~/predicted_peak_force'
PERMISSIBLE_SPEED = '~/permissible_speed'
"""Latched Float64 [m/s]: the highest simulated impact speed within the ISO/TS 15066 limits
of the controller's pfl_region, locked or at the present preload."""
PERMISSIBLE_SPEED_ENERGY_MODEL = '~/permissible_speed_energy_model'
"""Latched Float64 [m/s]: the ISO/TS 15066 energy model's v_rel,max for the region and arm."""
START_IMPACT = '~/start_impact'
RESET = '~/reset'
ESTIMATED_PAYLOAD = '~/estimated_payload'
CONTROLLER_READY = 'preload_controller/ready'
"""Latched DiagnosticStatus: whether the preload is in place for the planned motion (OK),
the motion must wait (WARN) or is refused (ERROR); key ``plan_stamp`` names the plan."""

SUITE_TOPICS = (JOINT_STATES, CONTACT_WRENCH, HEAD_ACCEL, LINKAGE_THRESHOLD, LINKAGE_LOCKED,
                LINKAGE_STATE, MOTOR_POSITION, MOTOR_STATE, MOTOR_SETPOINT, TIP_TWIST,
                ARM_PAYLOAD, MOTION_PLAN,
                MARKERS,
                IMPACT_REPORT, private(PRELOAD_CONTROLLER, REQUIRED_THRESHOLD),
                private(PRELOAD_CONTROLLER, PREDICTED_HIC36),
                private(PRELOAD_CONTROLLER, PREDICTED_PEAK_FORCE),
                private(PRELOAD_CONTROLLER, ESTIMATED_PAYLOAD),
                private(PRELOAD_CONTROLLER, PERMISSIBLE_SPEED),
                private(PRELOAD_CONTROLLER, PERMISSIBLE_SPEED_ENERGY_MODEL), CONTROLLER_READY,
                ROBOT_DESCRIPTION, TF, TF_STATIC)
"""The suite's own topics, relative, as a recorder subscribes to them by default."""

RECORDED_TOPICS = SUITE_TOPICS + (CLOCK, DIAGNOSTICS, PARAMETER_EVENTS, ROSOUT)
"""What the bag recorder records by default: the suite's topics and ROS's own."""

# -- joints ----------------------------------------------------------------------------

BASE_JOINT = 'base_joint'
"""The base joint, angle ``theta`` [rad]."""
LINKAGE_JOINT = 'linkage_joint'
"""The linkage's rotation ``beta`` [rad]."""
HEAD_JOINT = 'head_joint'
"""The head's displacement along the head axis ``x_h`` [m]."""
JOINT_NAMES = (BASE_JOINT, LINKAGE_JOINT, HEAD_JOINT)
"""The joints of ``joint_states`` and of the robot model, in this order."""
MOTOR_JOINT = 'tensor_motor'
"""The tensor motor's joint in ``tensor_motor/joint_states`` (position: ``x_so`` [m])."""

# -- frames (REP 105) ------------------------------------------------------------------

WORLD = 'world'
"""Fixed world frame (REP 105), z up."""
BASE = 'base_link'
"""The arm's base, at the base joint; same axes as ``world``."""
PROXIMAL = 'proximal_link'
"""The link from the base joint to the linkage; x along it, z the base joint axis."""
DISTAL = 'distal_link'
"""The link from the linkage to the tip; x along it, z the linkage axis."""
TIP = 'tip'
"""The distal tip, where the cover meets the head; the contact wrench's frame."""
HEAD_MOUNT = 'head_mount'
"""Where the neck spring is fixed, at the head's rest position; y is the head axis."""
HEAD = 'head'
"""The head dummy's contact point, moving along the head axis; the accelerometer's frame."""
FRAMES = (WORLD, BASE, PROXIMAL, DISTAL, TIP, HEAD_MOUNT, HEAD)
"""Every frame of the robot model, parents first."""
