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
Preload planning: the torque the linkage must carry, the threshold that holds it, the x_so.

The linkage must stay closed while the arm works, so its threshold must exceed the torque
across it: the distal side's inertia times the base acceleration plus, in a vertical plane,
its weight's moment. What the threshold is made of, the preload force, is reduced by the
axial force that pulls the faces apart (the distal side's centrifugal pull and, in a
vertical plane, the component of its weight along the link). The rule: required threshold
``T = max(margin * load, floor)``, then ``x_so = (T / r + F_axial) / K_s`` from equations
(1)-(2). Since the tensor motor is speed-limited, a schedule over the known motion ahead
raises the preload early enough for the motor to be there before the load is.

The preload controller's whole rule lives here too, as plain functions and data (the node
only subscribes, times, declares parameters and publishes): its settings
(:class:`ControllerSettings`, which check themselves), a frozen :class:`PreloadSchedule`
over a motion plan (setpoint and plan acceleration at any time, whether the motor is ready
for it, and what it lacks when not), one control step (:func:`control_step`: the setpoint,
the required threshold and every finding), the payload it plans for from every source it
has (:func:`fuse_payload`, with :class:`PayloadEstimator`'s least squares over
closed-linkage samples of the measured linkage torque), and the check that the linkage
really is closed out of contact (:func:`check_linkage`, applied to every sample with the
time a contact has to close and the overload it holds by :class:`LinkageWatch`).

Also here: a table of predicted impact figures against tip speed and preload, computed once
with the core model and interpolated, so a controller can say what a head impact would do
now at no cost per message.
"""

from collections import deque
from dataclasses import dataclass, field
import math
from typing import Deque, Dict, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import check_range, ParameterError, SafeLinkageError
from safe_linkage.core.linkage import (axial_separating_force, effective_preload_force,
                                       preload_force, TensorMotor, threshold_torque)
from safe_linkage.core.scenario import Linkage, Scenario

__all__ = ['PreloadRule', 'LinkageLoad', 'linkage_load', 'closed_linkage_torque',
           'threshold_for_preload', 'preload_for_threshold', 'required_preload',
           'preload_schedule', 'PreloadSchedule', 'plan_schedule', 'Readiness',
           'PayloadEstimate', 'PayloadEstimator', 'PayloadFusion', 'fuse_payload', 'plan_payload',
           'LinkageCheck', 'check_linkage', 'check_manual', 'OK', 'WARN', 'ERROR',
           'summarize', 'ImpactTable', 'impact_table', 'prediction_tables', 'PREDICTION_SPEEDS',
           'PREDICTION_PRELOADS', 'ControllerSettings', 'ControlStep', 'control_step',
           'preload_speed', 'MODES', 'SCHEDULE_GRID', 'SCHEDULE_SPEED_FRACTION',
           'READY_SPEED_FRACTION', 'LinkageWatch', 'HOLD_S', 'SETTLE_S', 'CLEARLY_CLOSED']

OK, WARN, ERROR = 0, 1, 2
"""Levels of a check, as ``diagnostic_msgs/DiagnosticStatus`` numbers them."""


@dataclass(frozen=True)
class PreloadRule:
    """
    How much threshold to keep above the load.

    Parameters
    ----------
    margin
        Required threshold over the load [-], at least 1.
    min_threshold
        Floor of the required threshold [N·m], for loads the model does not see (sensor
        noise, small disturbances).

    """

    margin: float = 1.2
    min_threshold: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, 'margin', check_range('margin', '', self.margin, 1.0, 10.0))
        object.__setattr__(self, 'min_threshold', check_range(
            'min_threshold', 'N·m', self.min_threshold, 0.0, 1000.0))

    def threshold(self, load_nm: float) -> float:
        """Return the required threshold [N·m] for a load [N·m]."""
        return max(self.margin * abs(load_nm), self.min_threshold)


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
    return _load(ArmDynamics(scenario).rhs_parameters(), theta, rate, accel, beta)


def _load(p: Dict[str, float], theta: float, rate: float, accel: float,
          beta: float) -> LinkageLoad:
    torque = _closed_torque(p, theta, rate, accel, beta)
    # As the dynamics reduce the threshold: the pull and the weight only where the scenario
    # has them (linkage.centrifugal, linkage.axial_weight, the vertical plane).
    axial = axial_separating_force(p['m_dist'], rate,
                                   math.sqrt(p['rc_a'] + p['rc_b'] * math.cos(beta)),
                                   p['w_dist'], math.cos(theta + beta))
    return LinkageLoad(abs(torque), axial)


def _closed_torque(p: Dict[str, float], theta: float, rate: float, accel: float,
                   beta: float) -> float:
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
    return _closed_torque(ArmDynamics(scenario).rhs_parameters(), theta, rate, accel, beta)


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


def required_preload(scenario: Scenario, load: LinkageLoad, rule: PreloadRule) -> float:
    """
    Return the spring compression ``x_so`` [m] that holds a load with the rule's margin.

    Not clipped to the motor's travel: compare with ``linkage.max_preload`` to know whether
    the spring can hold it.
    """
    return preload_for_threshold(scenario.linkage, rule.threshold(load.torque_nm), load.axial_n)


def preload_schedule(times: Sequence[float], required: Sequence[float], speed: float,
                     lead: float = 0.0) -> np.ndarray:
    """
    Return the lowest preload setpoints that a speed-limited motor can follow in time.

    ``x(t) = max over t' >= t of (x_req(t') - v * max(0, t' - t - lead))``: every later
    requirement is met by moving at the speed limit ``v`` from now on, ``lead`` seconds
    early (for latency). A motor that tracks ``x`` at its speed limit stays at or above the
    requirement at every sample.

    Parameters
    ----------
    times
        Uniformly spaced sample times [s].
    required
        Required preload at each time [m].
    speed
        The motor's preload speed limit [m/s].
    lead
        Extra time to be early by [s].

    Returns
    -------
    numpy.ndarray
        The setpoint at each time [m].

    """
    t = np.asarray(times, dtype=float)
    req = np.asarray(required, dtype=float)
    check_range('tensor motor speed', 'm/s', speed, 0.0, math.inf, low_open=True)
    if t.size == 0:
        return req.copy()
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    k = int(math.ceil(lead / dt - 1e-9)) if lead > 0 else 0
    # Within the lead no credit for motion is taken: a sliding maximum over it.
    padded = np.concatenate((req, np.full(k, req[-1])))
    ahead = np.max(np.lib.stride_tricks.sliding_window_view(padded, k + 1), axis=1)
    out = ahead.copy()
    drop = speed * dt
    for i in range(len(out) - 2, -1, -1):
        out[i] = max(out[i], out[i + 1] - drop)
    return out


@dataclass(frozen=True)
class Readiness:
    """
    Whether the tensor motor is where a schedule needs it, and what it lacks when not.

    Attributes
    ----------
    level
        :data:`OK` (ready), :data:`WARN` (the motor is on its way: the motion must wait) or
        :data:`ERROR` (the spring cannot hold what the motion needs: refused).
    message
        The reason, with the required x_so and the time the motor needs.
    required_m
        The largest preload the plan needs from now on [m].
    time_needed_s
        Time the motor needs from its position to the binding requirement [s].
    time_left_s
        Time the plan leaves until that requirement [s].

    """

    level: int
    message: str
    required_m: float
    time_needed_s: float
    time_left_s: float

    @property
    def ready(self) -> bool:
        """Whether the planned motion may go ahead."""
        return self.level == OK


@dataclass(frozen=True)
class PreloadSchedule:
    """
    The preload setpoints over a motion plan, and the plan's acceleration.

    Attributes
    ----------
    times
        Uniform grid [s].
    setpoints
        The lowest setpoints a motor at ``speed`` follows in time [m], one per grid time.
    required
        The rule's requirement at each grid time [m] (zero where the plan has no point).
    plan_times, plan_accels
        The plan's own points: time [s] and base acceleration [rad/s²].
    speed
        The preload speed the schedule assumes [m/s].
    lead
        How early the schedule is [s].
    stamp
        Time the plan was made [s] (its message stamp), to tell plans apart.
    approach
        Whether the plan is an approach: from rest (its first point has no rate and no
        acceleration) into motion (a later point has a rate).

    """

    times: np.ndarray
    setpoints: np.ndarray
    required: np.ndarray
    plan_times: np.ndarray
    plan_accels: np.ndarray
    speed: float
    lead: float
    stamp: float = 0.0
    approach: bool = False

    def setpoint_at(self, t: float) -> float:
        """Return the setpoint [m] at ``t`` [s] (the first before, the last after)."""
        return float(np.interp(t, self.times, self.setpoints))

    def required_at(self, t: float) -> float:
        """Return the requirement [m] at ``t`` [s], the larger of the neighbouring grid times."""
        k = int(np.searchsorted(self.times, t))
        lo, hi = max(k - 1, 0), min(k, len(self.times) - 1)
        return float(max(self.required[lo], self.required[hi]))

    def accel_at(self, t: float, gap: float = 0.015) -> Optional[float]:
        """
        Return the plan's base acceleration [rad/s²] at ``t`` [s], or None.

        None where the plan says nothing: outside it, or between points more than ``gap``
        [s] apart (a released stretch, e.g. the contact). Between points, linear.
        """
        pt = self.plan_times
        k = int(np.searchsorted(pt, t))
        if k < len(pt) and abs(pt[k] - t) <= 1e-9:
            return float(self.plan_accels[k])
        if k <= 0 or k >= len(pt) or pt[k] - pt[k - 1] > gap:
            return None
        u = (t - pt[k - 1]) / (pt[k] - pt[k - 1])
        return float((1.0 - u) * self.plan_accels[k - 1] + u * self.plan_accels[k])

    def unbroken_at(self, t: float, gap: float = 0.015) -> bool:
        """
        Whether the plan covers ``t`` [s] without a break since it was made.

        True when the plan's points run from its stamp up to ``t`` with no released stretch
        (more than ``gap`` [s] between points) on the way. A plan made at a contact that
        resumes after the release, or the stretch of a plan after its contact, is not
        unbroken: the motion there is the nominal guess, not what the arm does.
        """
        pt = self.plan_times
        if len(pt) == 0 or pt[0] - self.stamp > gap or t < pt[0] - 1e-9 or t > pt[-1] + gap:
            return False
        k = int(np.searchsorted(pt, t))
        steps = np.diff(pt[:min(k + 1, len(pt))])
        return not np.any(steps > gap)

    @property
    def peak_required(self) -> float:
        """Return the largest requirement of the plan [m]."""
        return float(np.max(self.required)) if len(self.required) else 0.0

    def readiness(self, t: float, position: float, max_preload: float,
                  motor_speed: float, tolerance: float = 1e-6) -> Readiness:
        """
        Return whether a motor at ``position`` [m] at ``t`` [s] is ready for the plan.

        Ready when, moving from there at ``motor_speed`` [m/s], it meets every later
        requirement in time (to ``tolerance`` [m]). The schedule itself assumes a slower
        motor, so a motor that follows it a little late is still ready. Refused
        (:data:`ERROR`) when a requirement from now on exceeds ``max_preload`` [m], the
        spring's usable compression.
        """
        ahead = self.times >= t - 1e-9
        req = self.required[ahead] if np.any(ahead) else self.required[-1:]
        when = self.times[ahead] if np.any(ahead) else self.times[-1:]
        peak = float(np.max(req)) if len(req) else 0.0
        # The binding requirement: the one the motor, from here at full speed, misses most.
        late = (req - position) / motor_speed - (when - t)
        k = int(np.argmax(late))
        needed = max(float(req[k] - position), 0.0) / motor_speed
        left = max(float(when[k] - t), 0.0)
        if peak > max_preload:
            j = int(np.argmax(req))
            return Readiness(ERROR, (
                f'refused: the planned motion needs x_so = {1e3 * peak:.2f} mm at t = '
                f'{when[j]:.3f} s, beyond the usable {1e3 * max_preload:.2f} mm of the '
                f'spring (the motor would need {max(peak - position, 0.0) / motor_speed:.2f} '
                's to get there from {1e3 * position:.2f} mm and could not hold it)'),
                peak, max(peak - position, 0.0) / motor_speed, float(when[j] - t))
        if float(late[k]) * motor_speed <= tolerance:
            return Readiness(OK, f'ready: x_so {1e3 * position:.2f} mm covers the plan (peak '
                             f'{1e3 * peak:.2f} mm)', peak, needed, left)
        return Readiness(WARN, (
            f'waiting: the motion needs x_so = {1e3 * float(req[k]):.2f} mm at t = '
            f'{float(when[k]):.3f} s; the motor needs {needed:.2f} s from '
            f'{1e3 * position:.2f} mm and the plan leaves {left:.2f} s'),
            peak, needed, left)


def plan_schedule(scenario: Scenario, rule: PreloadRule, points: Sequence[tuple],
                  speed: float, lead: float, grid: float = 0.01,
                  stamp: float = 0.0) -> Optional[PreloadSchedule]:
    """
    Return the preload schedule over a motion plan's points, or None for an empty plan.

    Parameters
    ----------
    scenario
        The planning scenario (the payload planned for).
    rule
        Margin and floor.
    points
        ``(t, theta, theta', theta'')`` of the plan [s, rad, rad/s, rad/s²].
    speed
        Preload speed the motor can follow [m/s].
    lead
        How early to be [s].
    grid
        The schedule's time step [s].
    stamp
        The plan's stamp [s].

    Returns
    -------
    PreloadSchedule or None
        The schedule.

    """
    if not points:
        return None
    plan_t, plan_theta, plan_rate, plan_accel = np.asarray(points, dtype=float).reshape(-1, 4).T
    t0, t1 = float(plan_t[0]), float(plan_t[-1])
    n = int(round((t1 - t0) / grid)) + 1
    times = t0 + grid * np.arange(n)
    required = np.zeros(n)
    planned = np.zeros(n, dtype=bool)
    params = ArmDynamics(scenario).rhs_parameters()
    for t, p, v, a in points:
        k = int(round((t - t0) / grid))
        if 0 <= k < n:
            load = _load(params, p, v, a, 0.0)
            required[k] = max(required[k], required_preload(scenario, load, rule))
            planned[k] = True
    # Between plan points a requirement near its peak rises above both neighbours; a
    # parabola through three points overshoots them by at most |second difference|/8.
    # Only where three neighbouring grid times all have plan points (not across a released
    # stretch, which has none, nor a sparse plan's empty grid times).
    if n >= 3:
        bend = np.zeros(n)
        inner = planned[:-2] & planned[1:-1] & planned[2:]
        second = required[2:] - 2.0 * required[1:-1] + required[:-2]
        bend[1:-1] = np.where(inner, np.maximum(0.0, -second) / 8.0, 0.0)
        required = required + bend
    setpoints = preload_schedule(times, required, speed, lead)
    approach = bool(plan_rate[0] == 0.0 and plan_accel[0] == 0.0 and np.any(plan_rate != 0.0))
    return PreloadSchedule(times, setpoints, required, plan_t.copy(), plan_accel.copy(),
                           float(speed), float(lead), float(stamp), approach)


@dataclass(frozen=True)
class PayloadEstimate:
    """
    The least-squares payload from the measured linkage torque.

    Attributes
    ----------
    mass_kg
        Estimated payload [kg] (nan before any informative sample).
    stderr_kg
        Its standard error from the residuals [kg] (inf with fewer than three samples).
    samples
        Informative closed-linkage samples in the window.
    settled
        Whether ``stderr_kg`` is within the estimator's tolerance with enough samples.

    """

    mass_kg: float
    stderr_kg: float
    samples: int
    settled: bool


class PayloadEstimator:
    """
    Least squares for the payload over a window of closed-linkage samples.

    With the linkage closed, its torque is linear in the payload ``m`` for a known motion:
    ``S(theta, theta', theta'', beta; m) = S0 + m S1`` (:func:`closed_linkage_torque` at
    payload 0 and the difference to payload 1, exact since ``m22`` and the first moment are
    linear in ``m``), and the measured restoring torque is ``-S``. So
    ``m = sum(S1 y) / sum(S1²)`` with ``y = -effort - S0``. Samples whose ``|S1|`` is below
    ``min_sensitivity`` (no motion and no gravity: nothing to learn) are left out.

    Parameters
    ----------
    scenario
        Arm and plane (its payload is not used).
    window
        Most recent informative samples kept.
    min_samples
        Samples needed before the estimate counts as settled.
    tolerance
        Standard error below which it is settled [kg].
    min_sensitivity
        Smallest ``|S1|`` that counts [N·m/kg].

    """

    def __init__(self, scenario: Scenario, window: int = 2000, min_samples: int = 50,
                 tolerance: float = 0.02, min_sensitivity: float = 0.05) -> None:
        check_range('estimator window', 'samples', window, 3, 1e7)
        check_range('estimator tolerance', 'kg', tolerance, 0.0, 1e3, low_open=True)
        self._p0 = ArmDynamics(scenario.with_overrides({'arm.payload': 0.0})).rhs_parameters()
        self._p1 = ArmDynamics(scenario.with_overrides({'arm.payload': 1.0})).rhs_parameters()
        self.min_samples = int(min_samples)
        self.tolerance = float(tolerance)
        self.min_sensitivity = float(min_sensitivity)
        self._xy: Deque[Tuple[float, float]] = deque(maxlen=int(window))

    def add(self, theta: float, rate: float, accel: float, beta: float,
            effort: float) -> bool:
        """Add one closed-linkage sample [rad, rad/s, rad/s², rad, N·m]; return if it counted."""
        s0 = _closed_torque(self._p0, theta, rate, accel, beta)
        s1 = _closed_torque(self._p1, theta, rate, accel, beta) - s0
        if not (abs(s1) >= self.min_sensitivity and math.isfinite(effort)):
            return False
        self._xy.append((s1, -effort - s0))
        return True

    def clear(self) -> None:
        """Forget every sample (e.g. after the arm changed)."""
        self._xy.clear()

    def estimate(self) -> PayloadEstimate:
        """Return the estimate over the window."""
        n = len(self._xy)
        if n == 0:
            return PayloadEstimate(math.nan, math.inf, 0, False)
        xy = np.array(self._xy)
        x, y = xy[:, 0], xy[:, 1]
        sxx = float(np.dot(x, x))
        m = float(np.dot(x, y)) / sxx
        if n < 3:
            return PayloadEstimate(m, math.inf, n, False)
        resid = y - m * x
        stderr = math.sqrt(float(np.dot(resid, resid)) / (n - 1) / sxx)
        return PayloadEstimate(m, stderr, n, n >= self.min_samples
                               and stderr <= self.tolerance)


@dataclass(frozen=True)
class PayloadFusion:
    """
    The payload planned for, and what every source said.

    Attributes
    ----------
    planned_kg
        The largest of the sources that have a value [kg].
    sources
        ``{name: value [kg]}`` of the sources with a value (declared, arm/payload, estimate).
    level
        :data:`OK` when they agree within the tolerance, else :data:`WARN`.
    message
        What disagrees, naming both values; empty when they agree.

    """

    planned_kg: float
    sources: Dict[str, float] = field(default_factory=dict)
    level: int = OK
    message: str = ''


def fuse_payload(declared: float, latched: Optional[float], estimate: Optional[float],
                 tolerance: float) -> PayloadFusion:
    """
    Return the payload to plan for: the largest source; WARN where two disagree.

    Two sources disagree when they differ by more than ``tolerance``. The plan takes the
    largest of the declared and the latched values; the estimate raises it only when it
    exceeds them by more than the tolerance (within it, it agrees, and its noise does not
    move the plan).

    Parameters
    ----------
    declared
        The controller's ``payload_mass`` [kg].
    latched
        The simulator's ``arm/payload`` [kg], None when not received.
    estimate
        The settled online estimate [kg], None before it settles.
    tolerance
        Largest difference two sources may have and still agree [kg].

    Returns
    -------
    PayloadFusion
        The planned payload and the verdict.

    """
    check_range('payload_tolerance', 'kg', tolerance, 0.0, math.inf)
    sources = {'declared': float(declared)}
    if latched is not None:
        sources['arm/payload'] = float(latched)
    planned = max(sources.values())
    if estimate is not None and math.isfinite(estimate):
        sources['estimate'] = float(estimate)
        if estimate > planned + tolerance:
            planned = float(estimate)
    names = list(sources)
    worst = None
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            gap = abs(sources[a] - sources[b])
            if gap > tolerance and (worst is None or gap > worst[0]):
                worst = (gap, a, b)
    planned = max(planned, 0.0)
    if worst is None:
        return PayloadFusion(planned, sources)
    _, a, b = worst
    return PayloadFusion(planned, sources, WARN, (
        f'payload sources disagree: {a} {sources[a]:.3f} kg, {b} {sources[b]:.3f} kg '
        f'(tolerance {tolerance:g} kg); planning for {planned:.3f} kg'))


def plan_payload(fusion: PayloadFusion, previous_kg: float) -> PayloadFusion:
    """
    Return the fusion to plan with: a newly planned estimate rounded up to 10 g.

    When the plan moves to the estimate (the largest source, and not the payload planned
    for so far, ``previous_kg`` [kg]), its value is rounded up to the next 10 g, so the
    estimate's noise does not rebuild the schedule at every control step. Any other fusion
    is planned with as it is.
    """
    if fusion.planned_kg != previous_kg and 'estimate' in fusion.sources \
            and fusion.planned_kg == fusion.sources['estimate']:
        planned = math.ceil(fusion.planned_kg * 100.0 - 1e-9) / 100.0
        return PayloadFusion(planned, fusion.sources, fusion.level, fusion.message)
    return fusion


SCHEDULE_GRID = 0.01
"""Time step of the controller's schedule [s]."""

SCHEDULE_SPEED_FRACTION = 0.9
"""Fraction of the motor's preload speed limit the schedule assumes [-]."""

READY_SPEED_FRACTION = 0.95
"""
Fraction of the speed limit the readiness check assumes [-].

Above :data:`SCHEDULE_SPEED_FRACTION`, so a motor that follows the schedule a control step late
is still ready.
"""

MODES = ('auto', 'manual')
"""The controller's modes: follow the loads, or hold what the operator set."""


@dataclass(frozen=True)
class ControllerSettings:
    """
    The preload controller's settings (its ROS parameters), checked on construction.

    Each range is :attr:`RANGES`' (the parameter descriptors take theirs from it). Limits
    that depend on the spring are checked against a linkage by :meth:`checked_for`.

    Parameters
    ----------
    payload_mass
        Payload at the distal tip, as declared [kg].
    payload_tolerance
        Largest difference between payload sources that still agrees [kg].
    margin
        Required threshold over the load [-].
    min_threshold
        Floor of the required threshold [N·m].
    mode
        ``'auto'`` follows the loads; ``'manual'`` holds ``manual_threshold`` if it is above
        0, else ``manual_preload``.
    manual_preload
        x_so held in manual mode [m].
    manual_threshold
        Threshold held in manual mode [N·m] (0: use ``manual_preload``).
    input_timeout
        Age of joint_states (wall clock) past which it is stale [s].
    lead_time
        How much earlier than the motor needs the preload is raised [s, sim time].
    rate
        Control rate in simulated time [Hz].
    flex_tolerance
        How far the linkage rotation may pass the structural flex out of contact before
        the linkage counts as open [rad].

    Raises
    ------
    ParameterError
        For a value outside its range, naming it, its unit, the value and the range.
    SafeLinkageError
        For an unknown mode.

    """

    payload_mass: float = 0.0
    payload_tolerance: float = 0.2
    margin: float = 1.2
    min_threshold: float = 0.5
    mode: str = 'auto'
    manual_preload: float = 0.0
    manual_threshold: float = 0.0
    input_timeout: float = 0.5
    lead_time: float = 0.3
    rate: float = 50.0
    flex_tolerance: float = 1e-4

    RANGES = {
        'payload_mass': ('kg', 0.0, 1000.0),
        'payload_tolerance': ('kg', 0.0, 1000.0),
        'margin': ('', 1.0, 10.0),
        'min_threshold': ('N·m', 0.0, 1000.0),
        'manual_preload': ('m', 0.0, math.inf),
        'manual_threshold': ('N·m', 0.0, 1000.0),
        'input_timeout': ('s', 0.01, 60.0),
        'lead_time': ('s', 0.0, 10.0),
        'rate': ('Hz', 1.0, 1000.0),
        'flex_tolerance': ('rad', 0.0, 1.0),
    }
    """``{name: (unit, low, high)}``: closed ranges. ``manual_preload``'s upper bound is the
    spring's usable compression, see :meth:`checked_for`."""

    def __post_init__(self) -> None:
        PreloadRule(self.margin, self.min_threshold)   # its checks first, with its messages
        if self.mode not in MODES:
            raise SafeLinkageError(f"mode = {self.mode!r} is invalid; valid: 'auto' or 'manual'")
        for name, (unit, low, high) in self.RANGES.items():
            object.__setattr__(self, name, check_range(name, unit, getattr(self, name), low,
                                                       high))

    @property
    def rule(self) -> PreloadRule:
        """Return the rule these settings give (margin and floor)."""
        return PreloadRule(self.margin, self.min_threshold)

    def checked_for(self, linkage: Linkage) -> 'ControllerSettings':
        """
        Return these settings after checking the manual values against a linkage's spring.

        Raises
        ------
        ParameterError
            When ``manual_preload`` exceeds ``linkage.max_preload``, or ``manual_threshold``
            the threshold at it (equations (1)-(2)).

        """
        if self.manual_preload > linkage.max_preload:
            raise ParameterError('manual_preload', 'm', self.manual_preload,
                                 f'[0, {linkage.max_preload:g}]',
                                 'the usable compression of the spring, linkage.max_preload')
        top = threshold_for_preload(linkage, linkage.max_preload)
        if self.manual_threshold > top:
            raise ParameterError('manual_threshold', 'N·m', self.manual_threshold,
                                 f'[0, {top:.4g}]', 'r K_s linkage.max_preload')
        return self

    def schedule(self, scenario: Scenario, points: Sequence[tuple], motor: TensorMotor,
                 stamp: float = 0.0) -> Optional['PreloadSchedule']:
        """
        Return the controller's schedule over a plan's points, or None for an empty plan.

        :func:`plan_schedule` with these settings' rule and lead, on a grid of
        :data:`SCHEDULE_GRID`, for a motor at :data:`SCHEDULE_SPEED_FRACTION` of the tensor
        motor's preload speed limit.

        Parameters
        ----------
        scenario
            The planning scenario (the payload planned for).
        points
            ``(t, theta, theta', theta'')`` of the plan [s, rad, rad/s, rad/s²].
        motor
            The tensor motor.
        stamp
            The plan's stamp [s].

        Returns
        -------
        PreloadSchedule or None
            The schedule.

        """
        return plan_schedule(scenario, self.rule, points,
                             preload_speed(motor, SCHEDULE_SPEED_FRACTION), self.lead_time,
                             SCHEDULE_GRID, stamp)


def preload_speed(motor: TensorMotor, fraction: float = 1.0) -> float:
    """Return ``fraction`` of the tensor motor's speed limit as a preload speed [m/s]."""
    return fraction * motor.motor.max_speed * motor.metres_per_radian


@dataclass(frozen=True)
class ControlStep:
    """
    What one control step decides.

    Attributes
    ----------
    setpoint
        The preload setpoint, within ``[0, linkage.max_preload]`` [m].
    required_threshold
        The threshold the step asks for [N·m].
    load_nm
        The torque the closed linkage carries now [N·m].
    readiness
        Whether the motor is where the plan needs it; None without a plan or a motor
        position.
    level
        The worst finding: :data:`OK`, :data:`WARN` or :data:`ERROR`.
    message
        Every finding above OK, the worst first, joined by ``'; '``; ``'manual'`` or
        ``'following the loads'`` when there is none.
    findings
        ``(level, message)`` of every finding of the step but the measured samples' (the
        ``check`` it was given), so a later sample's finding can be reported with them.

    """

    setpoint: float
    required_threshold: float
    load_nm: float
    readiness: Optional[Readiness]
    level: int
    message: str
    findings: Tuple[Tuple[int, str], ...] = ()


def control_step(settings: ControllerSettings, scenario: Scenario,
                 schedule: Optional[PreloadSchedule], t: float, theta: float, rate: float,
                 motor_position: Optional[float], motor: TensorMotor, payload: PayloadFusion,
                 overload: Tuple[float, float] = (0.0, -math.inf),
                 check: Tuple[int, str, float] = (OK, '', -math.inf),
                 lag: float = math.nan) -> ControlStep:
    """
    Return the setpoint, the required threshold and the findings of one control step.

    Auto mode: the preload for the present load, raised to the schedule's setpoint and, for
    a while after a measured overload, to what covers it. Manual mode: what the operator
    set, with a WARN where it does not cover the load or the plan.

    Parameters
    ----------
    settings
        The controller's settings.
    scenario
        The planning scenario (the payload planned for).
    schedule
        The schedule over the motion plan, None without one.
    t
        Time of the step [s, sim time].
    theta, rate
        Measured base angle [rad] and rate [rad/s].
    motor_position
        The motor's preload [m], None when not received.
    motor
        The tensor motor (its speed limit).
    payload
        The fused payload, whose verdict is one of the findings.
    overload
        ``(required threshold [N·m], until t [s])`` of a measured overload.
    check
        ``(level, message, until t [s])`` of the last check on a measured sample.
    lag
        How far the step runs behind the simulator [s] (nan when not known).

    Returns
    -------
    ControlStep
        The decision.

    """
    link = scenario.linkage
    rule = settings.rule
    manual = settings.mode == 'manual'
    levels = [(payload.level, payload.message)]
    accel = schedule.accel_at(t) if schedule is not None else None
    present = linkage_load(scenario, theta, rate, accel or 0.0)
    ready = None
    if manual:
        threshold = settings.manual_threshold
        if threshold > 0:
            setpoint = preload_for_threshold(link, threshold, present.axial_n)
        else:
            setpoint = settings.manual_preload
            threshold = threshold_for_preload(link, setpoint, present.axial_n)
        required_threshold = threshold
        levels.append(check_manual(threshold, present.torque_nm, rule.margin))
        if schedule is not None:
            peak = schedule.peak_required
            if setpoint < peak - 1e-6:
                levels.append((WARN, f'manual x_so {1e3 * setpoint:.2f} mm below the '
                               f'{1e3 * peak:.2f} mm the planned motion needs'))
    else:
        setpoint = required_preload(scenario, present, rule)
        required_threshold = rule.threshold(present.torque_nm)
        if schedule is None:
            levels.append((WARN, 'no motion plan on motion/plan: only the present load '
                           'is covered'))
        else:
            setpoint = max(setpoint, schedule.setpoint_at(t))
    need, until = overload
    if t < until and not manual:
        # A measured overload raises the preload in auto mode; manual mode holds what it
        # was told (for experiments) and reports only.
        setpoint = max(setpoint, preload_for_threshold(link, need, present.axial_n))
        required_threshold = max(required_threshold, need)
    if manual and motor_position is not None:
        # Manual: ready once the motor holds the operator's x_so (whether that covers the
        # load is the WARN above, not the interlock's call).
        gap = min(setpoint, link.max_preload) - motor_position
        ready = Readiness(OK if gap <= 1e-6 else WARN, (
            f'manual: x_so {1e3 * motor_position:.2f} mm' if gap <= 1e-6 else
            f'waiting: the motor moves to the manual x_so {1e3 * setpoint:.2f} mm'),
            setpoint, max(gap, 0.0) / preload_speed(motor), 0.0)
    elif schedule is not None and motor_position is not None:
        ready = schedule.readiness(t, motor_position, link.max_preload,
                                   preload_speed(motor, READY_SPEED_FRACTION))
        if ready.level == ERROR:
            levels.append((ERROR, ready.message))
        elif ready.level == WARN and rate != 0.0:
            # The arm moves while the motor cannot be in time (interlock off, or no arm_sim
            # that waits): the motor cannot serve this motion.
            levels.append((ERROR, 'the motion is under way but the motor cannot serve it: '
                           + ready.message.replace('waiting: ', '')))
    if setpoint > link.max_preload:
        levels.append((ERROR, f'the loads need x_so = {1e3 * setpoint:.2f} mm, beyond the '
                       f'usable {1e3 * link.max_preload:.2f} mm of the spring: the linkage '
                       'may open in work'))
    if lag > settings.lead_time:
        levels.append((WARN, f'control lags {lag:.3f} s of sim time behind the simulator, '
                       f'more than lead_time {settings.lead_time:g} s'))
    findings = tuple(levels)
    if t < check[2]:
        levels.append(check[:2])
    level, message = summarize(levels, 'manual' if manual else 'following the loads')
    return ControlStep(min(max(setpoint, 0.0), link.max_preload), required_threshold,
                       present.torque_nm, ready, level, message, findings)


def summarize(findings: Sequence[Tuple[int, str]], default: str) -> Tuple[int, str]:
    """
    Return ``(level, message)`` of findings: the worst level, every reason worst first.

    An ERROR does not hide a WARN's reason: the message joins the reasons of every finding
    above :data:`OK` by ``'; '``, the worst first (in their order within a level);
    ``default`` when there is none.
    """
    level = max(lv for lv, _ in findings)
    messages = [m for lv, m in sorted(findings, key=lambda x: -x[0]) if lv > OK and m]
    return level, '; '.join(messages) if messages else default


@dataclass(frozen=True)
class LinkageCheck:
    """
    The verdict on one measured sample of a linkage that must be closed.

    Attributes
    ----------
    level
        :data:`OK`, :data:`WARN` (the torque is past threshold / margin: the margin is used
        up) or :data:`ERROR` (the linkage is open).
    message
        What was measured, against what; empty when OK.
    required_nm
        Threshold that covers the measured torque with the margin [N·m].

    """

    level: int
    message: str
    required_nm: float


def check_linkage(effort: float, beta: float, threshold: float, margin: float,
                  structural_stiffness: float, flex_tolerance: float,
                  torque_tolerance: float = 0.01) -> LinkageCheck:
    """
    Check a sample of a linkage that is out of contact and so must be closed.

    Parameters
    ----------
    effort
        Measured linkage torque [N·m] (``joint_states`` effort).
    beta
        Measured linkage rotation [rad].
    threshold
        The linkage's threshold at that time [N·m].
    margin
        The rule's margin [-].
    structural_stiffness
        Stiffness below the threshold [N·m/rad]: the closed linkage flexes at most
        ``threshold / structural_stiffness``.
    flex_tolerance
        How far past that flex ``|beta|`` may be and still count as closed [rad].
    torque_tolerance
        Relative excess of ``margin * torque`` over the threshold still taken as within the
        margin [-]: the rule's load takes the weight at the closed angle, the measured one
        at the flexed angle (1e-4 relative), and a threshold reading a few ms older than the
        sample differs by up to 0.5 % while the motor moves.

    Returns
    -------
    LinkageCheck
        The verdict.

    """
    flex = threshold / structural_stiffness
    torque = abs(effort)
    need = margin * torque
    if abs(beta) > flex + flex_tolerance:
        return LinkageCheck(ERROR, (
            f'linkage open out of contact: |beta| = {abs(beta):.3g} rad beyond the structural '
            f'flex {flex:.3g} rad (+ {flex_tolerance:g}); torque {torque:.3f} N·m, threshold '
            f'{threshold:.3f} N·m, margin {margin:g}'), need)
    if torque * margin > threshold * (1.0 + torque_tolerance):
        return LinkageCheck(WARN, (
            f'linkage torque {torque:.3f} N·m above threshold / margin = {threshold:.3f} N·m '
            f'/ {margin:g}: raising the preload'), need)
    return LinkageCheck(OK, '', need)


HOLD_S = 2.0
"""How long a measured overload keeps the preload raised, and its finding stays [s, sim time]."""

SETTLE_S = 0.3
"""After a released stretch (the contact), the time the linkage has to close again [s]."""

CLEARLY_CLOSED = 0.98
"""
Largest torque over threshold of a sample the payload estimate takes [-].

The 2 % cover the threshold's reading arriving a few ms apart from the sample's; an open
linkage caps the torque at the threshold and would bias the estimate low.
"""


class LinkageWatch:
    """
    The check on every measured sample of a linkage that must be closed, and what it holds.

    Out of contact the linkage must be closed (:func:`check_linkage`). A sample where the
    plan says nothing (released, or unplanned) gives the linkage :data:`SETTLE_S` to close
    again; a WARN or an ERROR raises the preload to cover what was measured and keeps its
    finding for :data:`HOLD_S`. Clearly closed samples of an approach, before its contact,
    feed the payload estimate.

    Attributes
    ----------
    overload
        ``(required threshold [N·m], until t [s])`` of the measured overload.
    check
        ``(level, message, until t [s])`` of the worst recent finding.

    """

    def __init__(self) -> None:
        self.overload: Tuple[float, float] = (0.0, -math.inf)
        self.check: Tuple[int, str, float] = (OK, '', -math.inf)
        self._released_until = -math.inf

    def examine(self, t: float, theta: float, rate: float, beta: float, effort: float,
                threshold: Optional[float], schedule: Optional[PreloadSchedule],
                margin: float, structural_stiffness: float, flex_tolerance: float,
                estimator: PayloadEstimator) -> Optional[LinkageCheck]:
        """
        Check one sample; return its finding when it is above OK, else None.

        Parameters
        ----------
        t
            The sample's time [s, sim time].
        theta, rate, beta
            Measured base angle [rad], base rate [rad/s] and linkage rotation [rad].
        effort
            Measured linkage torque [N·m].
        threshold
            The linkage's threshold [N·m], None when not received.
        schedule
            The schedule over the motion plan, None without one.
        margin
            The rule's margin [-].
        structural_stiffness
            Stiffness below the threshold [N·m/rad].
        flex_tolerance
            How far past the structural flex ``|beta|`` may be and still count as closed
            [rad].
        estimator
            The payload estimator the clearly closed samples go to.

        Returns
        -------
        LinkageCheck or None
            A WARN or an ERROR to report now.

        """
        accel = schedule.accel_at(t) if schedule is not None else None
        if accel is None:
            # Released (the contact) or unplanned: the linkage may open; give it time to
            # close again once the base is driven.
            self._released_until = t + SETTLE_S
            return None
        if threshold is None or not math.isfinite(threshold):
            return None
        check = check_linkage(effort, beta, threshold, margin, structural_stiffness,
                              flex_tolerance)
        if t < self._released_until:
            if check.level == ERROR:
                return None   # still open from the contact, within the time it has to close
            self._released_until = -math.inf
        if check.level == OK:
            # The estimate takes only samples that are clearly closed, where the plan is
            # the motion the arm really follows (not the nominal plan after a contact: a
            # wrong acceleration would bias it). And only in an approach plan (from rest
            # into motion), before its contact: after a contact the closed linkage rings
            # for seconds (light damping), and the samples that ring past CLEARLY_CLOSED
            # are cut on one side only, which biases it as well.
            if abs(effort) <= CLEARLY_CLOSED * threshold and schedule.approach \
                    and schedule.unbroken_at(t):
                estimator.add(theta, rate, accel, beta, effort)
            return None
        # The margin is used up or the linkage is open: say so now and raise the preload
        # to cover what was measured, for a while.
        self.overload = (max(check.required_nm, self.overload[0]
                             if t < self.overload[1] else 0.0), t + HOLD_S)
        if check.level >= self.check[0] or t >= self.check[2]:
            self.check = (check.level, check.message, t + HOLD_S)
        return check


def check_manual(held_threshold: float, load_nm: float, margin: float) -> Tuple[int, str]:
    """
    Return ``(level, message)`` for a manually held threshold [N·m] against a load [N·m].

    WARN when the threshold is below ``margin`` times the load: the linkage may open in work.
    """
    need = margin * abs(load_nm)
    if held_threshold < need:
        return WARN, (f'manual threshold {held_threshold:.3f} N·m below margin x load = '
                      f'{margin:g} x {abs(load_nm):.3f} N·m = {need:.3f} N·m')
    return OK, 'manual'


@dataclass(frozen=True)
class ImpactTable:
    """
    Predicted head-impact figures on a grid of tip speeds and preloads.

    Attributes
    ----------
    speeds
        Tip speeds [m/s], increasing.
    preloads
        Spring compressions x_so [m], increasing.
    hic36
        HIC36 at each (speed, preload) [-].
    peak_force
        Peak contact force at each (speed, preload) [N].

    """

    speeds: np.ndarray
    preloads: np.ndarray
    hic36: np.ndarray
    peak_force: np.ndarray

    def predict(self, speed: float, preload: float) -> Tuple[float, float]:
        """Return ``(hic36, peak_force_n)`` at a tip speed [m/s] and preload [m]."""
        return (_bilinear(self.speeds, self.preloads, self.hic36, speed, preload),
                _bilinear(self.speeds, self.preloads, self.peak_force, speed, preload))


def _bilinear(xs: np.ndarray, ys: np.ndarray, table: np.ndarray, x: float,
              y: float) -> float:
    x = min(max(x, xs[0]), xs[-1])
    y = min(max(y, ys[0]), ys[-1])
    i = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2))
    j = int(np.clip(np.searchsorted(ys, y) - 1, 0, len(ys) - 2))
    u = (x - xs[i]) / (xs[i + 1] - xs[i])
    v = (y - ys[j]) / (ys[j + 1] - ys[j])
    return float((1 - u) * (1 - v) * table[i, j] + u * (1 - v) * table[i + 1, j]
                 + (1 - u) * v * table[i, j + 1] + u * v * table[i + 1, j + 1])


def impact_table(scenario: Scenario, speeds: Sequence[float], preloads: Sequence[float],
                 duration: float = 0.03, workers: Optional[int] = 1) -> ImpactTable:
    """
    Simulate a head impact at every (tip speed, preload) pair and tabulate the figures.

    Parameters
    ----------
    scenario
        Arm, payload, cover, head and linkage (its lock state is kept).
    speeds
        Tip speeds [m/s], increasing, at least two.
    preloads
        Spring compressions [m], increasing, at least two.
    duration
        Simulated time after first contact [s]; the first impact's pulse is what counts.
    workers
        Processes for the batch (1: in this process).

    Returns
    -------
    ImpactTable
        The grid and its figures (``hic36`` and ``peak_force``, speeds along axis 0).

    """
    from safe_linkage.core.impact import simulate_batch

    sp = np.asarray(speeds, dtype=float)
    pl = np.asarray(preloads, dtype=float)
    cases = [scenario.with_overrides({'impact.speed': float(v), 'linkage.preload': float(x),
                                      'impact.duration': duration})
             for v in sp for x in pl]
    results = simulate_batch(cases, workers=workers)
    hic36 = np.array([r.summary.hic36 for r in results]).reshape(len(sp), len(pl))
    force = np.array([r.summary.peak_force_n for r in results]).reshape(len(sp), len(pl))
    return ImpactTable(sp, pl, hic36, force)


PREDICTION_SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
"""Tip speeds of the controller's impact prediction [m/s]."""

PREDICTION_PRELOADS = (0.0, 0.002, 0.005, 0.01, 0.02, 0.04, 0.06)
"""Preloads of the controller's impact prediction [m], those within the spring's travel."""


def prediction_tables(scenario: Scenario) -> Dict[bool, ImpactTable]:
    """
    Return the preload controller's impact prediction: ``{locked: ImpactTable}``.

    The free linkage over :data:`PREDICTION_SPEEDS` and every one of
    :data:`PREDICTION_PRELOADS` within ``linkage.max_preload``; the locked linkage, which
    has no threshold, over the first two of them only.

    Parameters
    ----------
    scenario
        The planning scenario (its lock state is replaced).

    Returns
    -------
    dict
        ``{False: free table, True: locked table}``.

    """
    preloads = [x for x in PREDICTION_PRELOADS if x <= scenario.linkage.max_preload]
    free = impact_table(scenario.with_overrides({'linkage.locked': False}), PREDICTION_SPEEDS,
                        preloads)
    locked = impact_table(scenario.with_overrides({'linkage.locked': True}), PREDICTION_SPEEDS,
                          preloads[:2])
    return {False: free, True: locked}
