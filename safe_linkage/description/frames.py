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
Frame names (REP 105) and the one conversion from the core's plane to published frames.

The core works in the arm's plane (``core/dynamics.py``): the arm lies along +x at first
contact, turns positively about +z, and the tip moves along +y, the head axis; in the
vertical plane gravity points along +x. Published frames follow REP 103 (x forward, y left,
z up): in ``world`` gravity points along -z. The arm's plane is turned into ``world`` once,
by :func:`plane_rotation`, which the robot model puts in the base joint's and the head
mount's origins; below them the link frames keep the core's axes (x along each link, z the
joint axes), so joint angles are the core's ``theta`` and ``beta`` unchanged.

- vertical plane: core x (down, along gravity) -> world -z, core y (the head axis, the
  direction of impact) -> world +x, core z -> world -y;
- horizontal plane: no gravity; core x, y, z are world x, y, z (z up, the joint axes).

The frame names live in :mod:`safe_linkage.names`. Nothing here imports ROS.
"""

import math
from typing import Dict, List, NamedTuple, Sequence, Tuple

from safe_linkage.core.errors import ScenarioError
from safe_linkage.core.scenario import Scenario
from safe_linkage.names import BASE, DISTAL, HEAD, HEAD_MOUNT, PROXIMAL, TIP, WORLD

__all__ = ['HEAD_RADIUS', 'Transform', 'plane_rotation', 'to_world', 'matrix_rpy',
           'matrix_quaternion', 'z_quaternion', 'static_transforms', 'moving_transforms',
           'tip_in_tip_frame', 'parents']

HEAD_RADIUS = 0.08
"""Radius of the head's sphere in the robot model [m] (display only; the model is 1-D)."""

Matrix = Tuple[Tuple[float, float, float], Tuple[float, float, float],
               Tuple[float, float, float]]


class Transform(NamedTuple):
    """One parent -> child transform: translation [m] and quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: Tuple[float, float, float]
    rotation: Tuple[float, float, float, float]


def plane_rotation(plane: str) -> Matrix:
    """
    Return the rotation from the core's plane axes to ``world`` (rows of a 3x3 matrix).

    Parameters
    ----------
    plane
        ``'vertical'`` or ``'horizontal'`` (``arm.plane``).

    Returns
    -------
    tuple
        ``R`` with ``v_world = R @ v_core``.

    """
    if plane == 'vertical':
        return ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (-1.0, 0.0, 0.0))
    if plane == 'horizontal':
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    raise ScenarioError(f"arm.plane = {plane!r} is invalid; valid values: 'horizontal', "
                        "'vertical'")


def to_world(plane: str, vector: Sequence) -> Tuple:
    """
    Return a core-plane vector (x, y[, z]) in ``world`` axes (same unit).

    The components may be floats or numpy arrays (one vector per element, as a block of
    samples has them); the result has the same kind.
    """
    v = tuple(vector) + (0.0,) * (3 - len(vector))
    r = plane_rotation(plane)
    out = []
    for row in r:
        # Each row of these rotations has one nonzero entry: exact, no rounding.
        j = next(k for k in range(3) if row[k] != 0.0)
        out.append(row[j] * v[j] + 0.0)
    if any(hasattr(c, 'shape') for c in v):
        import numpy as np
        return tuple(np.broadcast_arrays(*(np.asarray(c, float) for c in out)))
    return tuple(float(c) for c in out)


def matrix_rpy(r: Matrix) -> Tuple[float, float, float]:
    """
    Return URDF roll, pitch, yaw [rad] of a rotation (``R = Rz(yaw) Ry(pitch) Rx(roll)``).

    At pitch ±90° (where roll and yaw are one rotation) roll takes it all, yaw is 0.
    """
    s = max(-1.0, min(1.0, -r[2][0]))
    pitch = math.asin(s)
    if abs(s) > 1.0 - 1e-12:
        return (math.atan2(s * r[0][1], r[1][1]), math.copysign(math.pi / 2, s), 0.0)
    return (math.atan2(r[2][1], r[2][2]), pitch, math.atan2(r[1][0], r[0][0]))


def matrix_quaternion(r: Matrix) -> Tuple[float, float, float, float]:
    """Return the unit quaternion (x, y, z, w) of a rotation matrix."""
    trace = r[0][0] + r[1][1] + r[2][2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = ((r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s,
             s / 4.0)
    else:
        i = max(range(3), key=lambda k: r[k][k])
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i][i] - r[j][j] - r[k][k])
        v = [0.0, 0.0, 0.0]
        v[i] = s / 4.0
        v[j] = (r[j][i] + r[i][j]) / s
        v[k] = (r[k][i] + r[i][k]) / s
        q = (v[0], v[1], v[2], (r[k][j] - r[j][k]) / s)
    if q[3] < 0.0:
        q = tuple(-c for c in q)
    return q


def z_quaternion(angle: float) -> Tuple[float, float, float, float]:
    """Return the quaternion (x, y, z, w) of a rotation by ``angle`` [rad] about z."""
    return (0.0, 0.0, math.sin(angle / 2.0), math.cos(angle / 2.0))


def _quaternion_product(a: Sequence[float], b: Sequence[float]) -> Tuple[float, ...]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def static_transforms(scenario: Scenario) -> List[Transform]:
    """
    Return the fixed transforms of the robot model (``/tf_static``).

    ``world`` -> ``base_link`` (identity: the base joint is the world origin),
    ``base_link`` -> ``head_mount`` (the head's rest position at the tip's contact point,
    with the core's axes), ``distal_link`` -> ``tip`` (the distal link's length along x).
    """
    arm = scenario.arm
    plane = arm.plane
    mount = to_world(plane, (arm.l1 + arm.l2, 0.0))
    axes = matrix_quaternion(plane_rotation(plane))
    return [Transform(WORLD, BASE, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
            Transform(BASE, HEAD_MOUNT, mount, axes),
            Transform(DISTAL, TIP, (float(arm.l2), 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))]


def moving_transforms(scenario: Scenario, theta: float, beta: float,
                      x_h: float) -> List[Transform]:
    """
    Return the joints' transforms (``/tf``) at ``theta``, ``beta`` [rad] and ``x_h`` [m].

    ``base_link`` -> ``proximal_link`` (the plane's axes, then ``theta`` about z),
    ``proximal_link`` -> ``distal_link`` (``l1`` along x, then ``beta`` about z),
    ``head_mount`` -> ``head`` (``x_h`` along y, the head axis).
    """
    arm = scenario.arm
    axes = matrix_quaternion(plane_rotation(arm.plane))
    return [Transform(BASE, PROXIMAL, (0.0, 0.0, 0.0),
                      _quaternion_product(axes, z_quaternion(theta))),
            Transform(PROXIMAL, DISTAL, (float(arm.l1), 0.0, 0.0), z_quaternion(beta)),
            Transform(HEAD_MOUNT, HEAD, (0.0, float(x_h), 0.0), (0.0, 0.0, 0.0, 1.0))]


def tip_in_tip_frame(theta: float, beta: float,
                     vector: Sequence[float]) -> Tuple[float, float, float]:
    """
    Return a core-plane vector (x, y) in the ``tip`` frame's axes (same unit).

    ``theta``, ``beta`` and the components may be floats or numpy arrays of samples.

    The tip frame is the distal link's, turned by ``theta + beta`` about z from the core's
    axes: the contact force along the head axis (core y) has components
    ``(F sin(theta + beta), F cos(theta + beta), 0)`` there.
    """
    phi = theta + beta
    if hasattr(phi, 'shape'):  # numpy arrays: a block of samples at once
        import numpy as np
        c, s = np.cos(phi), np.sin(phi)
        x, y = vector[0], vector[1]
        return (c * x + s * y, -s * x + c * y, np.zeros_like(c))
    c, s = math.cos(phi), math.sin(phi)
    x, y = float(vector[0]), float(vector[1])
    return (c * x + s * y, -s * x + c * y, 0.0)


def parents() -> Dict[str, str]:
    """Return each frame's parent in the robot model (``world`` has none)."""
    return {BASE: WORLD, PROXIMAL: BASE, DISTAL: PROXIMAL, TIP: DISTAL, HEAD_MOUNT: BASE,
            HEAD: HEAD_MOUNT}
