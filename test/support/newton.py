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
The tests' own Newton's law for the loads a closed linkage carries, and an approach plan.

Independent of the package's dynamics: the distal link cut into mass elements, each
accelerated rigidly with the base.
"""

import math

import numpy as np
from safe_linkage.core.motion import approach_plan, MotionSettings

__all__ = ['G', 'distal_loads', 'approach_points']

G = 9.80665


def distal_loads(arm, theta, rate, accel, beta, g, elements=2000):
    """
    Torque and axial pull the linkage must carry, from Newton's law on mass elements.

    The distal link (a uniform rod, cut into ``elements`` pieces at their midpoints) and
    the tip payload turn rigidly with the base (beta fixed). Each piece at ``s`` from the
    linkage point P needs the force ``dm (a - g)``; the linkage supplies their sum and their
    moment about P. Gravity points along +x (the dynamics' vertical plane).
    """
    e_t = np.array([math.cos(theta), math.sin(theta)])
    phi = theta + beta
    e_p = np.array([math.cos(phi), math.sin(phi)])
    ds = arm.l2 / elements
    s = (np.arange(elements) + 0.5) * ds
    dm = np.full(elements, arm.m2 / elements)
    s = np.append(s, arm.l2)
    dm = np.append(dm, arm.payload)
    pos = arm.l1 * e_t[None, :] + s[:, None] * e_p[None, :]   # from the base joint
    perp = np.stack((-pos[:, 1], pos[:, 0]), axis=1)
    acc = -rate * rate * pos + accel * perp                    # rigid rotation about the base
    need = dm[:, None] * (acc - np.array([g, 0.0]))            # force each piece must get
    arm_p = s[:, None] * e_p[None, :]                          # from P
    torque = float(np.sum(arm_p[:, 0] * need[:, 1] - arm_p[:, 1] * need[:, 0]))
    axial = float(-np.sum(need @ e_p))                         # outward pull on the faces
    return torque, axial


def approach_points(t0=0.0, rest=0.5, accel_time=0.5, cruise=0.6, dt=0.01):
    """Return an approach plan (rest, acceleration, cruise) and its points every ``dt`` [s]."""
    plan = approach_plan(MotionSettings(rest_time=rest, accel_time=accel_time,
                                        cruise_time=cruise), 0.7, t0)
    return plan, plan.points(t0, plan.end, dt)
