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
The flexible linkage: equations (1)-(6), torque law and tensor-motor transmissions.

The conversions between spring compression and threshold under an axial pull (equations
(1)-(2)), and the loads a closed linkage carries for a base motion, are here too: the
preload controller, the robot description and the studies all take them from this module.

Also the axial load on the preload (the centrifugal pull and the axial weight of the distal
side), the mechanism's limits (where the spring goes solid, the rotation limit) and the
continuous torque law used by the dynamics, with its mechanical stop.

Angles are in [rad], torques in [N·m], forces in [N], lengths in [m].
"""

from dataclasses import dataclass
import math
from typing import Dict, Mapping

from safe_linkage.core.elementwise import SCALAR_OPS
from safe_linkage.core.errors import check_range, ParameterError
from safe_linkage.core.scenario import Linkage, Motor, Scenario

__all__ = [
    'preload_force',
    'threshold_torque',
    'holding_torque',
    'post_threshold_stiffness',
    'effective_preload_force',
    'axial_separating_force',
    'spring_compression',
    'stop_opening',
    'stop_cause',
    'restoring_torque',
    'linkage_potential_energy',
    'LinkageLaw',
    'TensorMotor',
    'threshold_for_preload',
    'preload_for_threshold',
    'LinkageLoad',
    'linkage_load',
    'linkage_load_from',
    'closed_linkage_torque',
    'closed_torque_from',
]


def preload_force(spring_stiffness: float, preload: float) -> float:
    """Return the spring preload force ``F_si = K_s x_so`` [N], equation (1)."""
    return spring_stiffness * preload


def threshold_torque(radius: float, preload_force_n: float) -> float:
    """Return the torque threshold ``T_i = r F_si`` [N·m], equation (2); never negative."""
    return radius * max(preload_force_n, 0.0)


def holding_torque(preload_force_n: float, spring_stiffness: float, radius: float,
                   beta: float) -> float:
    """Return ``T(beta) = F_si r cos(beta/2) + K_s r² sin(beta)`` [N·m], equation (5)."""
    return (preload_force_n * radius * math.cos(0.5 * beta)
            + spring_stiffness * radius * radius * math.sin(beta))


def post_threshold_stiffness(preload_force_n: float, spring_stiffness: float, radius: float,
                             beta: float) -> float:
    """Return ``K_l = -0.5 F_si r sin(beta/2) + K_s r² cos(beta)`` [N·m/rad], equation (6)."""
    return (-0.5 * preload_force_n * radius * math.sin(0.5 * beta)
            + spring_stiffness * radius * radius * math.cos(beta))


def effective_preload_force(preload_force_n: float, separating_force_n: float,
                            ops=SCALAR_OPS) -> float:
    """
    Return the force pressing the linkage faces together [N], floored at 0.

    It is the preload force less the axial force pulling the distal side away, see
    :func:`axial_separating_force`; a negative separating force (the distal side pushed
    onto the proximal one) adds to it.
    """
    return ops.maximum(preload_force_n - separating_force_n, 0.0)


def axial_separating_force(distal_mass: float, omega: float, com_radius: float,
                           distal_weight: float = 0.0, cos_distal: float = 1.0) -> float:
    """
    Return the axial force on the distal side that pulls the linkage faces apart [N].

    It is the centrifugal pull ``m omega² rho`` plus the component of the distal side's
    weight along the distal link, ``W cos(phi)``, with ``phi`` the angle of the distal link
    from the direction of gravity (``theta + beta`` in the dynamics' vertical plane, where
    gravity points along +x). Hanging down (``cos > 0``) the weight separates the faces like
    the centrifugal pull; pointing up (``cos < 0``) it presses them together and the result
    is negative: the compression has to be lifted off the pivot sphere too, so the threshold
    rises (:func:`effective_preload_force` credits it). Works on floats and on numpy arrays.

    Parameters
    ----------
    distal_mass
        Mass of the distal link plus payload, for the centrifugal pull [kg] (0 to leave the
        pull out).
    omega
        Angular rate of the arm at the base joint [rad/s].
    com_radius
        Distance of the distal side's centre of mass from the base joint [m].
    distal_weight
        Weight of the distal link plus payload, mass times gravity [N] (0 in a horizontal
        plane, or to leave it out).
    cos_distal
        Cosine of the distal link's angle from the direction of gravity [-].

    Returns
    -------
    float
        The separating force [N]; negative when the weight presses the faces together.

    """
    return distal_mass * omega * omega * com_radius + distal_weight * cos_distal


def spring_compression(preload: float, radius: float, opening: float) -> float:
    """
    Return the spring's total compression ``x_so + 2 r sin(b/2)`` [m] at opening ``b``.

    ``b`` is the rotation of the faces about the pivot sphere (the linkage rotation beyond
    the structural flex ``beta_0``), at most pi: the compression is largest there.
    """
    return preload + 2.0 * radius * math.sin(0.5 * min(abs(opening), math.pi))


def stop_opening(preload: float, solid_compression: float, radius: float,
                 max_rotation: float) -> float:
    """
    Return the opening ``b`` [rad] at which the linkage reaches its mechanical stop.

    That is where the spring goes solid, ``x_so + 2 r sin(b/2) = x_solid``, or the rotation
    limit of the mechanism, whichever comes first. With ``x_solid - x_so >= 2 r`` the spring
    never goes solid and the rotation limit alone holds.

    Parameters
    ----------
    preload
        Spring compression ``x_so`` [m].
    solid_compression
        Compression at which the spring is solid [m].
    radius
        ``r`` [m].
    max_rotation
        Rotation limit of the mechanism [rad], in (0, pi).

    Returns
    -------
    float
        The opening of the stop [rad], in [0, max_rotation].

    """
    reach = max(solid_compression - preload, 0.0) / (2.0 * radius)
    solid = 2.0 * math.asin(reach) if reach < 1.0 else math.inf
    return min(solid, max_rotation)


def stop_cause(preload: float, solid_compression: float, radius: float,
               max_rotation: float) -> str:
    """Return ``'spring solid'`` or ``'rotation limit'``: what :func:`stop_opening` meets."""
    reach = max(solid_compression - preload, 0.0) / (2.0 * radius)
    if reach < 1.0 and 2.0 * math.asin(reach) <= max_rotation:
        return 'spring solid'
    return 'rotation limit'


def restoring_torque(beta: float, effective_force_n: float, spring_stiffness: float,
                     radius: float, structural_stiffness: float, locked: bool,
                     ops=SCALAR_OPS, stop: float = math.inf) -> float:
    """
    Return the linkage's elastic restoring torque at rotation ``beta`` [N·m].

    Below the threshold (``|beta| <= beta_0 = T_i / k``) the linkage is the stiff structural
    spring ``k beta``; beyond it, ``sign(beta) T(|beta| - beta_0)`` with ``T`` from (5). The
    law is continuous at ``beta_0``. Past the mechanical stop (an opening
    ``|beta| - beta_0 > stop``, see :func:`stop_opening`) the load goes metal to metal:
    the torque grows from ``T(stop)`` with the structural stiffness ``k`` again. A locked
    linkage is the structural spring alone.

    Parameters
    ----------
    beta
        Linkage rotation [rad].
    effective_force_n
        Force pressing the faces together after the axial correction [N].
    spring_stiffness
        ``K_s`` [N/m].
    radius
        ``r`` [m].
    structural_stiffness
        ``k`` [N·m/rad].
    locked
        Whether the linkage is bolted rigid.
    ops
        :data:`~safe_linkage.core.elementwise.SCALAR_OPS` for floats, or ``ARRAY_OPS`` for
        arrays (every argument then an array or a float); the dynamics use both.
    stop
        Opening of the mechanical stop [rad]; infinite for none.

    Returns
    -------
    float
        The torque [N·m], same sign as ``beta``.

    """
    beta_0 = radius * effective_force_n / structural_stiffness
    magnitude = ops.absolute(beta)
    b = ops.maximum(magnitude - beta_0, 0.0)
    held = ops.minimum(b, stop)
    beyond = ops.copysign(effective_force_n * radius * ops.cos(0.5 * held)
                          + spring_stiffness * radius * radius * ops.sin(held)
                          + structural_stiffness * (b - held), beta)
    return ops.where(locked | (magnitude <= beta_0), structural_stiffness * beta, beyond)


def linkage_potential_energy(beta: float, effective_force_n: float, spring_stiffness: float,
                             radius: float, structural_stiffness: float, locked: bool,
                             stop: float = math.inf) -> float:
    """
    Return the elastic energy stored in the linkage at rotation ``beta`` [J].

    It is the integral of :func:`restoring_torque` from 0 to ``beta`` at constant preload.
    """
    k = structural_stiffness
    if locked:
        return 0.5 * k * beta * beta
    beta_0 = radius * effective_force_n / k
    magnitude = abs(beta)
    if magnitude <= beta_0:
        return 0.5 * k * beta * beta
    b = magnitude - beta_0
    held = min(b, stop)
    energy = (0.5 * k * beta_0 * beta_0 + 2.0 * effective_force_n * radius * math.sin(0.5 * held)
              + spring_stiffness * radius * radius * (1.0 - math.cos(held)))
    if b > held:
        torque = (effective_force_n * radius * math.cos(0.5 * held)
                  + spring_stiffness * radius * radius * math.sin(held))
        energy += torque * (b - held) + 0.5 * k * (b - held) ** 2
    return energy


@dataclass(frozen=True)
class LinkageLaw:
    """
    The torque law of one linkage configuration, with derived figures.

    Parameters
    ----------
    params
        The linkage section of a scenario.

    """

    params: Linkage

    @property
    def preload_force(self) -> float:
        """Return the preload force ``F_si`` [N]."""
        return preload_force(self.params.spring_stiffness, self.params.preload)

    @property
    def threshold(self) -> float:
        """Return the static torque threshold ``T_i`` [N·m] (no centrifugal correction)."""
        return threshold_torque(self.params.radius, self.preload_force)

    @property
    def initial_stiffness(self) -> float:
        """Return the stiffness right after the threshold, ``K_s r²`` [N·m/rad]."""
        return self.params.spring_stiffness * self.params.radius ** 2

    @property
    def stop_opening(self) -> float:
        """Return the opening of the mechanical stop [rad], see :func:`stop_opening`."""
        p = self.params
        return stop_opening(p.preload, p.solid_compression, p.radius, p.max_rotation)

    @property
    def stop_cause(self) -> str:
        """Return what the stop is: ``'spring solid'`` or ``'rotation limit'``."""
        p = self.params
        return stop_cause(p.preload, p.solid_compression, p.radius, p.max_rotation)

    def torque(self, beta: float, separating_force_n: float = 0.0) -> float:
        """Return the restoring torque [N·m] at ``beta`` [rad] under an axial pull [N]."""
        p = self.params
        force = effective_preload_force(self.preload_force, separating_force_n)
        return restoring_torque(beta, force, p.spring_stiffness, p.radius,
                                p.structural_stiffness, p.locked, stop=self.stop_opening)

    def preload_for_threshold(self, threshold_nm: float) -> float:
        """
        Return the spring compression ``x_so`` [m] that gives a threshold [N·m].

        Raises ``ParameterError`` when the threshold needs more than the spring's usable
        compression.
        """
        p = self.params
        max_threshold = p.radius * p.spring_stiffness * p.max_preload
        check_range('threshold torque', 'N·m', threshold_nm, 0.0, max_threshold)
        return threshold_nm / (p.radius * p.spring_stiffness)


@dataclass(frozen=True)
class TensorMotor:
    """
    The motor that sets the preload, through a screw or a worm-gear cable drum.

    Motor position is an angle [rad] from the zero-preload position; travel is the range
    that maps to ``[0, max_preload]``; speed is limited to ``max_speed`` [rad/s].

    Parameters
    ----------
    motor
        The motor section of a scenario.
    max_preload
        The spring's usable compression [m].

    """

    motor: Motor
    max_preload: float

    @property
    def metres_per_radian(self) -> float:
        """Return the transmission ratio: preload change per motor angle [m/rad]."""
        m = self.motor
        if m.transmission == 'screw':
            return m.screw_lead / (2.0 * math.pi)
        return m.drum_radius / m.worm_ratio

    @property
    def travel(self) -> float:
        """Return the motor angle at the end of travel, for ``x_so = max_preload`` [rad]."""
        return self.max_preload / self.metres_per_radian

    def preload_at(self, position: float) -> float:
        """Return ``x_so`` [m] at a motor position [rad] within the travel."""
        check_range('motor position', 'rad', position, 0.0, self.travel)
        return position * self.metres_per_radian

    def position_for(self, preload: float) -> float:
        """Return the motor position [rad] that gives ``x_so = preload`` [m]."""
        check_range('linkage.preload', 'm', preload, 0.0, self.max_preload)
        return preload / self.metres_per_radian

    def step_towards(self, position: float, target: float, dt: float) -> float:
        """
        Return the motor position after moving towards ``target`` for ``dt`` [s].

        The move is limited by the speed limit; the target must be within the travel.
        """
        check_range('motor target position', 'rad', target, 0.0, self.travel)
        if dt < 0.0:
            raise ParameterError('time step', 's', dt, '[0, inf)')
        reach = self.motor.max_speed * dt
        delta = target - position
        if abs(delta) <= reach:
            return target
        return position + math.copysign(reach, delta)

    def time_to_reach(self, position: float, target: float) -> float:
        """Return the time [s] the speed-limited motor needs from ``position`` to ``target``."""
        return abs(target - position) / self.motor.max_speed


@dataclass(frozen=True)
class LinkageLoad:
    """
    Loads on a closed linkage at one instant.

    Attributes
    ----------
    torque_nm
        Torque across the linkage needed to keep it closed [N·m] (magnitude).
    axial_n
        Force along the distal link pulling the faces apart [N] (negative pushes them
        together).

    """

    torque_nm: float
    axial_n: float


def linkage_load(scenario: Scenario, theta: float, rate: float, accel: float,
                 beta: float = 0.0) -> LinkageLoad:
    """
    Return the loads on the linkage for a base motion, the linkage closed.

    With the linkage closed (``beta'' = 0``), the second equation of motion gives the torque
    across it: ``(m22 + l1 a cos beta) theta'' + l1 a sin(beta) theta'^2
    + g a sin(theta + beta)`` (``a``: the distal first moment; gravity only in the vertical
    plane, along +x). The axial force is the distal side's centrifugal pull
    ``m omega² r_c`` plus, in the vertical plane, its weight along the link
    ``m g cos(theta + beta)``.

    Parameters
    ----------
    scenario
        Arm, payload and plane.
    theta, rate, accel
        Base angle [rad], rate [rad/s] and acceleration [rad/s²].
    beta
        Linkage rotation [rad] (0 when closed).

    Returns
    -------
    LinkageLoad
        Torque [N·m] and axial force [N].

    """
    return linkage_load_from(_parameters(scenario), theta, rate, accel, beta)


def linkage_load_from(p: Mapping[str, float], theta: float, rate: float, accel: float,
                      beta: float) -> LinkageLoad:
    """
    Return :func:`linkage_load` from the dynamics' constants ``p`` (``rhs_parameters()``).

    For callers that evaluate many samples of one scenario.
    """
    torque = closed_torque_from(p, theta, rate, accel, beta)
    # As the dynamics reduce the threshold: the pull and the weight only where the scenario
    # has them (linkage.centrifugal, linkage.axial_weight, the vertical plane).
    axial = axial_separating_force(p['m_dist'], rate,
                                   math.sqrt(p['rc_a'] + p['rc_b'] * math.cos(beta)),
                                   p['w_dist'], math.cos(theta + beta))
    return LinkageLoad(abs(torque), axial)


def closed_torque_from(p: Mapping[str, float], theta: float, rate: float, accel: float,
                       beta: float) -> float:
    """Return :func:`closed_linkage_torque` from the dynamics' constants ``p`` [N·m]."""
    return ((p['m22'] + p['l1a'] * math.cos(beta)) * accel
            + p['l1a'] * math.sin(beta) * rate * rate + p['ga'] * math.sin(theta + beta))


def closed_linkage_torque(scenario: Scenario, theta: float, rate: float, accel: float,
                          beta: float = 0.0) -> float:
    """
    Return the signed torque the closed linkage must carry [N·m].

    The magnitude is :func:`linkage_load`'s; the sign is the dynamics': the linkage's
    restoring torque (``joint_states`` effort of the linkage joint) of a closed linkage is
    minus this, up to its damping and the ringing of the structural spring.
    """
    return closed_torque_from(_parameters(scenario), theta, rate, accel, beta)


def threshold_for_preload(linkage: Linkage, preload: float, axial_n: float = 0.0) -> float:
    """
    Return the threshold [N·m] of a spring compression ``x_so`` [m] under an axial pull [N].

    Equations (1)-(2) with the preload force reduced by the pull:
    ``T_i = r max(K_s x_so - F_axial, 0)``. The one conversion from preload to threshold.
    """
    return threshold_torque(linkage.radius, effective_preload_force(
        preload_force(linkage.spring_stiffness, preload), axial_n))


def preload_for_threshold(linkage: Linkage, threshold_nm: float, axial_n: float = 0.0) -> float:
    """
    Return the spring compression ``x_so`` [m] that gives a threshold [N·m] under a pull [N].

    The inverse of :func:`threshold_for_preload`: ``x_so = max(T / r + F_axial, 0) / K_s``.
    Not clipped to the spring's travel: compare with ``linkage.max_preload``.
    """
    return max(threshold_nm / linkage.radius + axial_n, 0.0) / linkage.spring_stiffness


def _parameters(scenario: Scenario) -> Dict[str, float]:
    """Return the constants of the equations of motion of a scenario (its dynamics')."""
    # Imported here: the dynamics are built on this module's torque law.
    from safe_linkage.core.dynamics import ArmDynamics
    return ArmDynamics(scenario).rhs_parameters()
