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
The preload schedule over a motion plan: the setpoint early enough for a speed-limited motor.

Since the tensor motor is speed-limited, a schedule over the known motion ahead raises the
preload early enough for the motor to be there before the load is
(:func:`preload_schedule`, :func:`plan_schedule`). A frozen :class:`PreloadSchedule`
gives the setpoint and the plan's acceleration at any time, and whether a motor at a
position is ready for what comes (:class:`Readiness`).
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import check_range
from safe_linkage.core.levels import ERROR, OK, WARN
from safe_linkage.core.linkage import linkage_load_from, TensorMotor
from safe_linkage.core.preload.rule import PreloadRule, required_preload
from safe_linkage.core.scenario import Scenario

__all__ = ['preload_schedule', 'Readiness', 'PreloadSchedule', 'plan_schedule',
           'preload_speed', 'SCHEDULE_GRID', 'SCHEDULE_SPEED_FRACTION', 'READY_SPEED_FRACTION']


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
            load = linkage_load_from(params, p, v, a, 0.0)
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


def preload_speed(motor: TensorMotor, fraction: float = 1.0) -> float:
    """Return ``fraction`` of the tensor motor's speed limit as a preload speed [m/s]."""
    return fraction * motor.motor.max_speed * motor.metres_per_radian
