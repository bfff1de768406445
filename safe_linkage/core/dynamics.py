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
The planar 3-degree-of-freedom impact model ``M(q) q'' + D q' + K q = Q_e + Q_c + Q_v``.

Coordinates ``q = (theta, beta, x_h)``: arm angle at the base joint, linkage rotation, head
displacement. The arm lies along +x at first contact and turns positively, so the tip
moves along +y, which is the head axis. In the vertical plane gravity points along +x (the
arm hangs down at impact, like a pendulum at the bottom of its swing).

The state vector is ``y = (theta, beta, x_h, theta', beta', x_h')``.
"""

from dataclasses import dataclass
import math
from typing import Callable, Dict, Mapping, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.contact import BatchContact, contact_force, ContactLaw
from safe_linkage.core.elementwise import ARRAY_OPS, SCALAR_OPS
from safe_linkage.core.linkage import (axial_separating_force, effective_preload_force,
                                       preload_force, restoring_torque, stop_opening)
from safe_linkage.core.motion import tracking_acceleration
from safe_linkage.core.scenario import Scenario

__all__ = ['ArmDynamics', 'BatchDynamics', 'EquationConstants', 'equation_constants',
           'equations', 'build_rhs', 'EXTRA_NAMES', 'SLIP_SPEED']

EXTRA_NAMES = ('contact_force', 'linkage_torque', 'threshold', 'penetration', 'base_torque')
"""Quantities the derivative function returns after the six derivatives [N, N·m, N·m, m, N·m]."""

DrivePlan = Tuple[float, ...]
"""``(t0, c0, ..., c5, kp, kd)``: a driven segment to follow (see
:func:`~safe_linkage.core.motion.tracking_acceleration`)."""

RhsFunction = Callable[[float, Sequence[float]], Tuple[float, ...]]

SLIP_SPEED = 1.0e-3
"""Head speed below which the slide's friction is smoothed towards zero [m/s]."""

SLIP_SPEED2 = SLIP_SPEED * SLIP_SPEED


@dataclass(frozen=True)
class ArmDynamics:
    """
    Equations of motion of one scenario.

    Parameters
    ----------
    scenario
        The validated scenario.

    """

    scenario: Scenario

    def __post_init__(self) -> None:
        s = self.scenario
        object.__setattr__(self, 'contact', ContactLaw(s.head.skull_stiffness, s.cover))

    # -- mass properties ------------------------------------------------------------------

    @property
    def distal_mass(self) -> float:
        """Mass beyond the linkage: distal link plus payload [kg]."""
        return self.scenario.arm.m2 + self.scenario.arm.payload

    @property
    def distal_first_moment(self) -> float:
        """First moment of the distal side about the linkage axis [kg·m]."""
        arm = self.scenario.arm
        return arm.m2 * arm.l2 / 2.0 + arm.payload * arm.l2

    @property
    def distal_inertia(self) -> float:
        """``m22``: distal link plus payload inertia about the linkage [kg·m²]."""
        arm = self.scenario.arm
        return arm.m2 * arm.l2 ** 2 / 3.0 + arm.payload * arm.l2 ** 2

    @property
    def proximal_inertia(self) -> float:
        """Proximal link and its lumped mass about the base joint [kg·m²]."""
        arm = self.scenario.arm
        return arm.m1 * arm.l1 ** 2 / 3.0 + arm.proximal_mass * arm.proximal_mass_position ** 2

    def mass_matrix(self, beta: float) -> Tuple[Tuple[float, float], Tuple[float, float]]:
        """Return the arm block ``[[m11, m12], [m12, m22]]`` of ``M(q)`` [kg·m²]."""
        p = self.rhs_parameters()
        c = math.cos(beta)
        m12 = p['m22'] + p['l1a'] * c
        return ((p['j0'] + 2.0 * p['l1a'] * c, m12), (m12, p['m22']))

    def tip_position(self, theta: float, beta: float) -> Tuple[float, float]:
        """Return the distal tip position (x, y) [m]; y is along the head axis."""
        arm = self.scenario.arm
        return (arm.l1 * math.cos(theta) + arm.l2 * math.cos(theta + beta),
                arm.l1 * math.sin(theta) + arm.l2 * math.sin(theta + beta))

    def tip_velocity(self, y: Sequence[float]) -> Tuple[float, float]:
        """
        Return the distal tip velocity (x, y) [m/s] in state ``y``; y is the head axis.

        The entries of ``y`` may be numpy arrays (one state per element): then so are the
        two components.
        """
        arm = self.scenario.arm
        theta, beta, _, w, bd, _ = y[:6]
        w2 = w + bd
        return (-arm.l1 * np.sin(theta) * w - arm.l2 * np.sin(theta + beta) * w2,
                arm.l1 * np.cos(theta) * w + arm.l2 * np.cos(theta + beta) * w2)

    def initial_state(self) -> Tuple[float, ...]:
        """Return the state at first contact: arm straight, tip at impact speed, head at rest."""
        arm = self.scenario.arm
        return (0.0, 0.0, 0.0, self.scenario.impact.speed / (arm.l1 + arm.l2), 0.0, 0.0)

    # -- equations of motion ---------------------------------------------------------------

    def rhs_parameters(self, preload: Optional[float] = None, locked: Optional[bool] = None,
                       base_torque: float = 0.0) -> Dict[str, float]:
        """
        Return the constants of the equations of motion for given inputs.

        Parameters
        ----------
        preload
            Spring compression ``x_so`` [m]; the scenario's by default.
        locked
            Whether the linkage is locked; the scenario's by default.
        base_torque
            Actuator torque at the base joint [N·m] (zero in the impact studies).

        Returns
        -------
        dict
            Named constants, the input of :func:`build_rhs`.

        """
        s = self.scenario
        link, arm, head = s.linkage, s.arm, s.head
        x_so = link.preload if preload is None else preload
        l1 = arm.l1
        a = self.distal_first_moment
        m22 = self.distal_inertia
        c2 = a / self.distal_mass
        g = s.impact.gravity if arm.plane == 'vertical' else 0.0
        return {
            'l1': l1,
            'l2': arm.l2,
            'm22': m22,
            'j0': self.proximal_inertia + self.distal_mass * l1 ** 2 + m22,
            'l1a': l1 * a,
            'k_struct': link.structural_stiffness,
            'd_link': link.damping,
            'k_s': link.spring_stiffness,
            'r': link.radius,
            'f_si': preload_force(link.spring_stiffness, x_so),
            # Centrifugal pull of the distal side: its mass times omega² times the distance
            # of its centre of mass from the base joint, sqrt(rc_a + rc_b cos(beta)).
            'm_dist': self.distal_mass if link.centrifugal else 0.0,
            # Its weight, whose component along the distal link (gravity along +x) pulls the
            # faces apart too, or presses them together when the link points up.
            'w_dist': self.distal_mass * g if link.axial_weight else 0.0,
            # Opening of the mechanical stop: spring solid or rotation limit.
            'b_stop': stop_opening(x_so, link.solid_compression, link.radius,
                                   link.max_rotation),
            'rc_a': l1 * l1 + c2 * c2,
            'rc_b': 2.0 * l1 * c2,
            'g1': g * (arm.m1 * l1 / 2.0 + arm.proximal_mass * arm.proximal_mass_position
                       + self.distal_mass * l1),
            'ga': g * a,
            'm_h': head.mass,
            'k_n': head.neck_stiffness,
            'd_n': head.neck_damping,
            'f_slide': head.slide_friction,
            'tau_base': float(base_torque),
            'locked': bool(link.locked if locked is None else locked),
        }

    def derivative_function(self, preload: Optional[float] = None,
                            locked: Optional[bool] = None,
                            base_torque: float = 0.0,
                            drive: Optional[DrivePlan] = None) -> RhsFunction:
        """
        Return ``f(t, y)`` giving the six state derivatives followed by :data:`EXTRA_NAMES`.

        Parameters
        ----------
        preload
            Spring compression ``x_so`` [m]; the scenario's by default.
        locked
            Whether the linkage is locked; the scenario's by default.
        base_torque
            Actuator torque at the base joint [N·m] (zero in the impact studies).
        drive
            If given, the base joint follows this driven segment
            (:meth:`~safe_linkage.core.motion.Segment.tracking_plan`) and the base torque
            is whatever that takes (``base_torque`` is then ignored).

        Returns
        -------
        callable
            The derivative function on plain floats.

        """
        return build_rhs(SCALAR_OPS, self.rhs_parameters(preload, locked, base_torque),
                         self.contact, drive)


class EquationConstants(NamedTuple):
    """
    The constants of :func:`equations`: :meth:`ArmDynamics.rhs_parameters` in a fixed order.

    Floats (or arrays of them for a batch), then the two flags: ``locked`` and ``sliding``
    (some slide friction is not zero, so the head equation takes the friction term).
    """

    l1: float
    l2: float
    m22: float
    j0: float
    l1a: float
    k_struct: float
    d_link: float
    k_s: float
    r: float
    f_si: float
    m_dist: float
    w_dist: float
    b_stop: float
    rc_a: float
    rc_b: float
    g1: float
    ga: float
    m_h: float
    k_n: float
    d_n: float
    f_slide: float
    tau_base: float
    locked: bool
    sliding: bool


def equation_constants(p: Mapping[str, object]) -> EquationConstants:
    """Return the :class:`EquationConstants` of :meth:`ArmDynamics.rhs_parameters`' output."""
    f_slide = p['f_slide']
    # Without a slide's friction the head equation is left as it was, at no cost.
    sliding = (f_slide != 0.0 if isinstance(f_slide, float)
               else bool(np.any(np.asarray(f_slide) != 0.0)))
    return EquationConstants(*map(p.__getitem__, _CONSTANT_NAMES), sliding)


_CONSTANT_NAMES = EquationConstants._fields[:-1]


def equations(t, y, p: EquationConstants, law, drive: Optional[DrivePlan], ops):
    """
    Return the state derivatives and extras of the impact model at ``(t, y)``.

    This is the one statement of the equations of motion. With :data:`SCALAR_OPS` and float
    constants it runs one scenario; with :data:`ARRAY_OPS` and arrays of constants, each
    state component an array, it runs a batch of scenarios in lockstep; the compiled kernel
    (:mod:`~safe_linkage.core.compiled`) compiles this same function.

    Parameters
    ----------
    t
        Time [s].
    y
        State ``(theta, beta, x_h, theta', beta', x_h')``.
    p
        The constants.
    law
        The contact law, evaluated by :func:`~safe_linkage.core.contact.contact_force`.
    drive
        None for a free base (base torque ``p.tau_base``), or a driven segment to follow
        (:func:`~safe_linkage.core.motion.tracking_acceleration`, floats only): the base
        torque is then solved from the first equation (inverse dynamics).
    ops
        :data:`SCALAR_OPS` or :data:`ARRAY_OPS`.

    Returns
    -------
    tuple
        ``(theta', beta', x_h', theta'', beta'', x_h'', force, torque, threshold,
        penetration, base torque)``.

    """
    (l1, l2, m22, j0, l1a, k_struct, d_link, k_s, r, f_si, m_dist, w_dist, b_stop, rc_a, rc_b,
     g1, ga, m_h, k_n, d_n, f_slide, tau_base, locked, sliding) = p
    theta, beta, x, w, bd, v = y
    cb = ops.cos(beta)
    sb = ops.sin(beta)
    ct = ops.cos(theta)
    st = ops.sin(theta)
    c12 = ct * cb - st * sb
    s12 = st * cb + ct * sb
    # The threshold drops with the axial pull on the distal side: centrifugal and weight.
    f_eff = effective_preload_force(f_si, axial_separating_force(
        m_dist, w, ops.sqrt(rc_a + rc_b * cb), w_dist, c12), ops)
    tau = restoring_torque(beta, f_eff, k_s, r, k_struct, locked, ops, b_stop) + d_link * bd
    # Contact along the head axis (+y).
    pen = l1 * st + l2 * s12 - x
    force = contact_force(law, pen)
    j2 = l2 * c12
    j1 = l1 * ct + j2
    h = l1a * sb
    q1 = h * (2.0 * w * bd + bd * bd) - force * j1 + tau_base - g1 * st - ga * s12
    q2 = -h * w * w - force * j2 - tau - ga * s12
    m12 = m22 + l1a * cb
    m11 = j0 + 2.0 * l1a * cb
    if drive is None:
        det = m11 * m22 - m12 * m12
        wd = (m22 * q1 - m12 * q2) / det
        bdd = (m11 * q2 - m12 * q1) / det
        torque = tau_base
    else:
        # The base follows the prescribed motion: the second equation gives beta'' and
        # the first the torque the base actuator must add to q1 for it.
        wd = tracking_acceleration(drive, t, theta, w)
        bdd = (q2 - m12 * wd) / m22
        torque = tau_base + m11 * wd + m12 * bdd - q1
    head = force - k_n * x - d_n * v
    if sliding:
        # The slide's Coulomb friction opposes the head's motion, its sign smoothed over
        # SLIP_SPEED so that the derivative stays continuous.
        head = head - f_slide * v / ops.sqrt(v * v + SLIP_SPEED2)
    vd = head / m_h
    return (w, bd, v, wd, bdd, vd, force, tau, ops.where(locked, math.inf, r * f_eff), pen,
            torque)


def build_rhs(ops, p: Mapping[str, object], law,
              drive: Optional[DrivePlan] = None) -> RhsFunction:
    """
    Return the derivative function ``f(t, y)`` of :func:`equations`.

    Parameters
    ----------
    ops
        :data:`SCALAR_OPS` or :data:`ARRAY_OPS`.
    p
        Constants from :meth:`ArmDynamics.rhs_parameters` (floats, or arrays of them).
    law
        The contact law (see :func:`equations`).
    drive
        Optional driven segment for the base to follow (floats only), see
        :meth:`ArmDynamics.derivative_function`.

    Returns
    -------
    callable
        ``f(t, y) -> (theta', beta', x_h', theta'', beta'', x_h'', force, torque,
        threshold, penetration, base torque)``.

    """
    constants = equation_constants(p)

    def rhs(t, y):
        return equations(t, y, constants, law, drive, ops)

    return rhs


class BatchDynamics:
    """
    The equations of motion of many scenarios, evaluated together on arrays.

    Parameters
    ----------
    scenarios
        The scenarios; element ``i`` of every array belongs to ``scenarios[i]``.

    """

    def __init__(self, scenarios: Sequence[Scenario]) -> None:
        self.members = [ArmDynamics(s) for s in scenarios]
        rows = [m.rhs_parameters() for m in self.members]
        self.parameters = {key: np.array([row[key] for row in rows]) for key in rows[0]}
        self.contact = BatchContact([m.contact for m in self.members])

    def initial_state(self) -> Tuple[np.ndarray, ...]:
        """Return the initial state of every member, one array per component."""
        return tuple(np.array(col) for col in zip(*(m.initial_state() for m in self.members)))

    def derivative_function(self, members: np.ndarray) -> RhsFunction:
        """Return ``f(t, y)`` on arrays for the members with the given indices."""
        p = {key: value[members] for key, value in self.parameters.items()}
        return build_rhs(ARRAY_OPS, p, self.contact.of(members))
