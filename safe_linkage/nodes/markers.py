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
The arm as RViz markers (``visualization_markers``): the links, the hinge, the head, the force.

The links run from the base through the hinge to the tip; the hinge is green while the
linkage is closed and orange once it has opened; the head is a sphere at the dummy's
position; the contact force is an arrow from the tip along the head axis, 0.1 mm per newton.
Positions are the core's plane in world axes (REP 103, z up).
"""

import math
from typing import Tuple

from geometry_msgs.msg import Point
from safe_linkage import names
from safe_linkage.core.scenario import Arm
from safe_linkage.description import frames
from safe_linkage.nodes import convert
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

__all__ = ['NAMESPACE', 'arm_markers']

NAMESPACE = 'safe_linkage'
"""The markers' namespace."""

_OPENED = 1e-3       # |beta| beyond this shows the linkage opened [rad]
_FORCE_SCALE = 1e-4  # arrow length per contact force [m/N]


def arm_markers(arm: Arm, t: float, theta: float, beta: float, x_h: float,
                force: float) -> MarkerArray:
    """
    Return the markers of one sample.

    Parameters
    ----------
    arm
        The arm's parameters (link lengths, plane).
    t
        The sample's time [s].
    theta, beta
        The base angle and the linkage's angle [rad].
    x_h
        The head's displacement [m].
    force
        The contact force [N].

    Returns
    -------
    MarkerArray
        Links, hinge, head and force arrow, ids 0 to 3.

    """
    def point(x: float, y: float) -> Point:
        wx, wy, wz = frames.to_world(arm.plane, (x, y))
        return Point(x=wx, y=wy, z=wz)

    joint_xy = (arm.l1 * math.cos(theta), arm.l1 * math.sin(theta))
    tip_xy = (joint_xy[0] + arm.l2 * math.cos(theta + beta),
              joint_xy[1] + arm.l2 * math.sin(theta + beta))
    joint, tip = point(*joint_xy), point(*tip_xy)
    stamp = convert.stamp(t)
    opened = abs(beta) > _OPENED
    links = _marker(stamp, 0, Marker.LINE_LIST, 0.03, (0.6, 0.6, 0.7))
    links.points = [Point(), joint, joint, tip]
    hinge = _marker(stamp, 1, Marker.SPHERE, 0.05,
                    (1.0, 0.3, 0.1) if opened else (0.2, 0.8, 0.2))
    hinge.pose.position = joint
    head = _marker(stamp, 2, Marker.SPHERE, 0.16, (0.95, 0.8, 0.6))
    head.pose.position = point(arm.l1 + arm.l2, x_h + frames.HEAD_RADIUS)
    arrow = _marker(stamp, 3, Marker.ARROW, 0.01, (0.9, 0.1, 0.1))
    arrow.scale.y = arrow.scale.z = 0.02
    arrow.points = [tip, point(tip_xy[0], tip_xy[1] + _FORCE_SCALE * force)]
    return MarkerArray(markers=[links, hinge, head, arrow])


def _marker(stamp, mid: int, kind: int, scale: float, rgb: Tuple[float, float, float]) -> Marker:
    m = Marker()
    m.header.stamp = stamp
    m.header.frame_id = names.WORLD
    m.ns = NAMESPACE
    m.id = mid
    m.type = kind
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = scale
    m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
    return m
