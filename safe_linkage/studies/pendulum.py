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
The pendulum testbed's swing: the impact speed from its release, and the linkage's load.

The testbed releases the arm from :data:`RELEASE_ANGLE` and lets it swing into the head;
:func:`pendulum_impact_speed` integrates the swing (with the bearing and air losses of
:class:`SwingLosses`) to the speed at the head, and :func:`swing_linkage_load_ratio` says how
close the swing's own loads come to the linkage's threshold before the impact.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import check_range
from safe_linkage.core.linkage import (axial_separating_force, effective_preload_force,
                                       preload_force, threshold_torque)
from safe_linkage.core.scenario import Scenario

__all__ = ['RELEASE_ANGLE', 'SwingLosses', 'pendulum_impact_speed', 'swing_linkage_load_ratio']

RELEASE_ANGLE = math.radians(26.0)
"""Release angle of the pendulum testbed from the vertical [rad]."""


@dataclass(frozen=True)
class SwingLosses:
    """
    What a real pendulum loses on its swing: pivot-bearing friction and air drag.

    Parameters
    ----------
    bearing_friction
        Constant friction coefficient ``mu`` of the pivot bearing, frictional moment
        ``mu P d / 2`` under a load ``P`` (SKF's estimate; 0.0015 for a deep-groove ball
        bearing, 0.01–0.02 for a plain bearing) [-].
    bearing_bore
        Bore ``d`` of the pivot bearing [m].
    drag_coefficient
        Drag coefficient of the arm's section broadside on (1.98 for a long flat plate) [-].
    drag_width
        Width of the arm facing the air [m].
    air_density
        Density of the air [kg/m³].

    """

    bearing_friction: float = 0.0
    bearing_bore: float = 0.020
    drag_coefficient: float = 0.0
    drag_width: float = 0.040
    air_density: float = 1.2

    def __post_init__(self) -> None:
        check_range('bearing_friction', '', self.bearing_friction, 0.0, 1.0)
        check_range('bearing_bore', 'm', self.bearing_bore, 0.0, 0.5)
        check_range('drag_coefficient', '', self.drag_coefficient, 0.0, 5.0)
        check_range('drag_width', 'm', self.drag_width, 0.0, 1.0)
        check_range('air_density', 'kg/m³', self.air_density, 0.0, 10.0)


def pendulum_impact_speed(scenario: Scenario, release_angle: float = RELEASE_ANGLE,
                          losses: Optional[SwingLosses] = None) -> float:
    """
    Return the tip speed [m/s] of the straight arm swung from rest at ``release_angle``.

    The energy the arm's weight gives up between release and the bottom of the swing,
    ``g (1 - cos a) S`` (``S`` the first moment of the arm about the base), becomes kinetic
    energy ``J w² / 2`` of the straight arm (``J`` its inertia about the base joint,
    ``m11`` at ``beta = 0``), less what ``losses`` takes. The linkage stays closed during
    the swing, see :func:`swing_linkage_load_ratio`.

    With losses, the lossless swing's ``w² = 2 g S (cos phi - cos a) / J`` sets the loads,
    so each loss is one integral over the swing (they take well under 1 % of the energy):

    - the bearing's moment ``mu (d / 2) P`` with ``P <= M g + S w² + S |w'|`` (weight,
      centripetal and tangential load on the pivot): ``mu (d / 2) (M g a + S (2 g S / J)
      (sin a - a cos a) + S (g S / J) (1 - cos a))``, an upper bound;
    - the drag moment ``rho C_d b w² L^4 / 8`` of an arm of width ``b`` and length ``L``:
      ``rho C_d b (L^4 / 8) (2 g S / J) (sin a - a cos a)``.

    Parameters
    ----------
    scenario
        A vertical-plane scenario (the testbed).
    release_angle
        Release angle from the vertical [rad].
    losses
        Bearing friction and air drag; none by default (the frictionless swing).

    Returns
    -------
    float
        ``w (L1 + L2)`` at the bottom [m/s].

    """
    arm = scenario.arm
    dyn = ArmDynamics(scenario)
    inertia = dyn.mass_matrix(0.0)[0][0]
    moment = (arm.m1 * arm.l1 / 2.0 + arm.proximal_mass * arm.proximal_mass_position
              + arm.m2 * (arm.l1 + arm.l2 / 2.0) + arm.payload * (arm.l1 + arm.l2))
    g, a = scenario.impact.gravity, release_angle
    energy = g * (1.0 - math.cos(a)) * moment
    if losses is not None:
        mass = arm.m1 + arm.m2 + arm.payload + arm.proximal_mass
        swing = 2.0 * g * moment / inertia * (math.sin(a) - a * math.cos(a))
        tangential = g * moment / inertia * (1.0 - math.cos(a))
        length = arm.l1 + arm.l2
        energy -= (losses.bearing_friction * 0.5 * losses.bearing_bore
                   * (mass * g * a + moment * swing + moment * tangential))
        energy -= (losses.air_density * losses.drag_coefficient * losses.drag_width
                   * length ** 4 / 8.0 * swing)
    return math.sqrt(2.0 * energy / inertia) * (arm.l1 + arm.l2)


def swing_linkage_load_ratio(scenario: Scenario, release_angle: float = RELEASE_ANGLE,
                             samples: int = 200) -> float:
    """
    Return the largest ratio of linkage bending moment to threshold during the swing.

    For the straight arm swinging as one rigid pendulum (angular acceleration
    ``-g sin(phi) S / J``), the moment the linkage must carry to keep the distal side in
    step is ``g sin(phi) (S_d - (S / J) I_d)`` with ``S_d`` and ``I_d`` the distal side's
    first moment about the linkage and its product ``integral (s - L1) s dm`` about the
    base. The threshold there is reduced by the centrifugal pull and the weight along the
    link. A ratio below 1 means the linkage never opens before the impact.

    Parameters
    ----------
    scenario
        A vertical-plane scenario with a free linkage.
    release_angle
        Release angle from the vertical [rad].
    samples
        Angles sampled between release and the bottom.

    Returns
    -------
    float
        max over the swing of ``|moment| / threshold`` [-] (inf if the threshold vanishes).

    """
    arm, link, g = scenario.arm, scenario.linkage, scenario.impact.gravity
    dyn = ArmDynamics(scenario)
    inertia = dyn.mass_matrix(0.0)[0][0]
    total = (arm.m1 * arm.l1 / 2.0 + arm.proximal_mass * arm.proximal_mass_position
             + arm.m2 * (arm.l1 + arm.l2 / 2.0) + arm.payload * (arm.l1 + arm.l2))
    s_d = dyn.distal_first_moment
    i_d = dyn.distal_inertia + arm.l1 * s_d
    mass = dyn.distal_mass
    rho = arm.l1 + s_d / mass
    f_si = preload_force(link.spring_stiffness, link.preload)
    worst = 0.0
    for phi in np.linspace(release_angle, 0.0, samples):
        omega2 = 2.0 * g * total * (math.cos(phi) - math.cos(release_angle)) / inertia
        moment = abs(g * math.sin(phi) * (s_d - total / inertia * i_d))
        pull = axial_separating_force(mass, math.sqrt(max(omega2, 0.0)), rho, mass * g,
                                      math.cos(phi))
        limit = threshold_torque(link.radius, effective_preload_force(f_si, pull))
        if moment > 0.0:
            worst = max(worst, moment / limit if limit > 0.0 else math.inf)
    return worst
