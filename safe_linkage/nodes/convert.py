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

"""Messages from and to core types, in small named functions (no physics here)."""

import importlib
import math
from typing import Any, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped, WrenchStamped
from safe_linkage import names
from safe_linkage.bag.errors import BagError
from safe_linkage.core.context import joint_values, speed_values, state_values
from safe_linkage.core.events import ACCEL_FIELDS, FORCE_FIELDS
from safe_linkage.core.levels import Level
from safe_linkage.core.report import to_text
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

__all__ = ['ACCEL_MESSAGES', 'FORCE_MESSAGES', 'vector',
           'stamp', 'seconds', 'joint_state', 'wrench', 'accel', 'twist', 'plan_message',
           'plan_points', 'key_values', 'status', 'message_class', 'twist_context',
           'motor_context', 'linkage_state_context']

ACCEL_MESSAGES = {
    'AccelStamped': (AccelStamped, ACCEL_FIELDS['geometry_msgs/msg/AccelStamped']),
    'Imu': (Imu, ACCEL_FIELDS['sensor_msgs/msg/Imu']),
    'Vector3Stamped': (Vector3Stamped, ACCEL_FIELDS['geometry_msgs/msg/Vector3Stamped']),
}
"""Acceleration message types a monitor takes: class and the path to the vector."""

FORCE_MESSAGES = {
    'WrenchStamped': (WrenchStamped, FORCE_FIELDS['geometry_msgs/msg/WrenchStamped']),
    'Vector3Stamped': (Vector3Stamped, FORCE_FIELDS['geometry_msgs/msg/Vector3Stamped']),
}
"""Force message types a monitor takes: class and the path to the vector."""


def vector(msg, path: Sequence[str]) -> tuple:
    """Return ``(x, y, z)`` of the Vector3 at ``path`` in ``msg`` (e.g. accel.linear)."""
    v = msg
    for name in path:
        v = getattr(v, name)
    return (v.x, v.y, v.z)


def stamp(t: float) -> Time:
    """Return a ``builtin_interfaces/Time`` for ``t`` seconds."""
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=int(sec), nanosec=nanosec)


def seconds(time_msg: Time) -> float:
    """Return a ``builtin_interfaces/Time`` in seconds."""
    return time_msg.sec + 1e-9 * time_msg.nanosec


def joint_state(msg: JointState, t: float, position: Sequence[float],
                velocity: Sequence[float], effort: Sequence[float]) -> JointState:
    """Fill a JointState (reused between calls) with the three joints."""
    msg.header.stamp = stamp(t)
    msg.name = list(names.JOINT_NAMES)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def wrench(msg: WrenchStamped, t: float, force: float, frame: str) -> WrenchStamped:
    """Fill the contact force on the head: along +y of ``frame``, the head axis [N]."""
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame
    msg.wrench.force.y = float(force)
    return msg


def accel(msg: AccelStamped, t: float, value: float, frame: str) -> AccelStamped:
    """Fill the head accelerometer: along +y of ``frame``, the head axis [m/s²]."""
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame
    msg.accel.linear.y = float(value)
    return msg


def twist(msg: TwistStamped, t: float, vx: float, vy: float, frame: str) -> TwistStamped:
    """Fill the tip's linear velocity [m/s]."""
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame
    msg.twist.linear.x = float(vx)
    msg.twist.linear.y = float(vy)
    return msg


def plan_message(t_now: float, points: Sequence[Sequence[float]]) -> JointTrajectory:
    """
    Return the base joint's planned motion as a JointTrajectory stamped ``t_now``.

    ``points`` are ``(t, theta, theta', theta'')``; released stretches have no points.
    """
    msg = JointTrajectory()
    msg.header.stamp = stamp(t_now)
    msg.joint_names = [names.BASE_JOINT]
    for t, p, v, a in points:
        point = JointTrajectoryPoint()
        point.positions = [float(p)]
        point.velocities = [float(v)]
        point.accelerations = [float(a)]
        dt = max(t - t_now, 0.0)
        sec = math.floor(dt)
        point.time_from_start.sec = int(sec)
        point.time_from_start.nanosec = int(round((dt - sec) * 1e9)) % 1_000_000_000
        msg.points.append(point)
    return msg


def plan_points(msg: JointTrajectory) -> list:
    """Return ``(t, theta, theta', theta'')`` tuples from a plan message (absolute times)."""
    t0 = seconds(msg.header.stamp)
    out = []
    for point in msg.points:
        dt = point.time_from_start.sec + 1e-9 * point.time_from_start.nanosec
        out.append((t0 + dt, point.positions[0], point.velocities[0], point.accelerations[0]))
    return out


def key_values(values: dict) -> list:
    """Return ``[KeyValue]`` from a mapping; floats with full precision, None empty."""
    return [KeyValue(key=str(key), value=to_text(value)) for key, value in values.items()]


def status(name: str, level: int, message: str, values: dict,
           hardware_id: str = 'safe_linkage') -> DiagnosticStatus:
    """Return a DiagnosticStatus (``level``: a :class:`~safe_linkage.core.levels.Level`)."""
    return DiagnosticStatus(level=Level.of(level).wire(), name=name, message=message,
                            hardware_id=hardware_id, values=key_values(values))


def message_class(msg_type: str) -> Any:
    """
    Return the Python class of a message type named ``pkg/msg/Type``.

    Raises
    ------
    BagError
        When the name is not a message type or its package is not installed.

    """
    package, _, name = msg_type.partition('/msg/')
    if not package or not name:
        raise BagError(f'{msg_type!r} is not a message type (pkg/msg/Type)')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        raise BagError(f'message type {msg_type} is not installed (no Python module '
                       f'{package}.msg with {name})') from None


def twist_context(msg: TwistStamped) -> dict:
    """Return an impact's context in a ``tip/twist`` sample: the tip speed [m/s]."""
    v = msg.twist.linear
    return speed_values(v.x, v.y, v.z)


def motor_context(msg: JointState) -> dict:
    """Return an impact's context in a ``tensor_motor/joint_states`` sample: x_so [m]."""
    return joint_values(msg.name, msg.position, names.MOTOR_JOINT)


def linkage_state_context(msg) -> dict:
    """Return an impact's context in a ``linkage/state`` sample (its first status)."""
    if not msg.status:
        return {}
    return state_values([(kv.key, kv.value) for kv in msg.status[0].values])
