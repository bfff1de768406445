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
The base joint's motion cycle: rest, accelerate, cruise into the head, released, stop, return.

The head sits where the straight arm's tip is at ``theta = 0`` (see ``dynamics``), so an
approach starts at a negative angle chosen for the cruise to end there. Every driven piece
is a quintic in time with position, rate and acceleration matched at both ends, so the base
acceleration is continuous and the linkage is not rung by steps of inertial torque.
"""

from dataclasses import dataclass
import math
from typing import List, Optional, Tuple

from safe_linkage.core.errors import check_range, ParameterError

__all__ = ['MotionSettings', 'Segment', 'MotionPlan', 'quintic', 'quintic_state',
           'tracking_acceleration', 'approach_plan', 'after_release_plan']


@dataclass(frozen=True)
class MotionSettings:
    """
    Timing of one motion cycle of the base joint.

    Parameters
    ----------
    tip_speed
        Tip speed while cruising into the head [m/s].
    rest_time
        Time at rest in the start pose before each approach [s].
    accel_time
        Time to reach the cruise speed [s].
    cruise_time
        Time at cruise speed before the tip meets the head [s].
    release_time
        Time the base is released (no actuator torque) after first contact [s].
    stop_time
        Shortest time to bring the arm to rest after the release [s].
    return_time
        Shortest time to return to the start pose [s].

    """

    tip_speed: float = 2.0
    rest_time: float = 0.5
    accel_time: float = 0.5
    cruise_time: float = 0.6
    release_time: float = 0.5
    stop_time: float = 0.5
    return_time: float = 1.5

    RANGES = {
        'tip_speed': ('m/s', 0.0, 20.0, True),
        'rest_time': ('s', 0.0, 60.0, False),
        'accel_time': ('s', 0.01, 60.0, False),
        'cruise_time': ('s', 0.0, 60.0, False),
        'release_time': ('s', 0.005, 60.0, False),
        'stop_time': ('s', 0.01, 60.0, False),
        'return_time': ('s', 0.01, 60.0, False),
    }

    def __post_init__(self) -> None:
        for name, (unit, low, high, low_open) in self.RANGES.items():
            object.__setattr__(self, name, check_range(
                f'motion.{name}', unit, getattr(self, name), low, high, low_open=low_open))

    def cruise_rate(self, reach: float) -> float:
        """Return the base rate [rad/s] that gives the tip speed for an arm of ``reach`` [m]."""
        return self.tip_speed / reach

    def start_angle(self, reach: float) -> float:
        """
        Return the start pose [rad]: the approach ends at ``theta = 0``, the head.

        Accelerating from rest to ``omega`` with a smooth (symmetric) profile covers
        ``omega * accel_time / 2``; cruising covers ``omega * cruise_time``.
        """
        omega = self.cruise_rate(reach)
        angle = omega * (0.5 * self.accel_time + self.cruise_time)
        if angle >= math.pi:
            raise ParameterError('motion.cruise_time', 's', self.cruise_time,
                                 f'[0, {max(0.0, math.pi / omega - 0.5 * self.accel_time):.3g}]',
                                 'the approach would sweep half a turn or more before the '
                                 'head; shorten the cruise or the acceleration, or slow down')
        return -angle


def quintic(t0: float, duration: float, start: Tuple[float, float, float],
            end: Tuple[float, float, float]) -> Tuple[float, ...]:
    """
    Return the coefficients of the quintic through the given ends.

    Parameters
    ----------
    t0
        Start time [s] (kept only by the caller; the polynomial is in ``t - t0``).
    duration
        Length of the piece [s].
    start, end
        ``(position, rate, acceleration)`` at each end [rad, rad/s, rad/s²].

    Returns
    -------
    tuple
        ``(c0, ..., c5)`` of ``p(s) = sum c_k s^k`` with ``s = t - t0`` [s].

    """
    p0, v0, a0 = start
    p1, v1, a1 = end
    T = duration
    d = p1 - p0 - v0 * T - 0.5 * a0 * T * T
    dv = v1 - v0 - a0 * T
    da = a1 - a0
    c3 = (10.0 * d - 4.0 * dv * T + 0.5 * da * T * T) / T ** 3
    c4 = (-15.0 * d + 7.0 * dv * T - da * T * T) / T ** 4
    c5 = (6.0 * d - 3.0 * dv * T + 0.5 * da * T * T) / T ** 5
    return (p0, v0, 0.5 * a0, c3, c4, c5)


@dataclass(frozen=True)
class Segment:
    """
    One piece of the plan: driven (a quintic) or released (``coefficients is None``).

    Attributes
    ----------
    kind
        ``'rest'``, ``'accelerate'``, ``'cruise'``, ``'release'``, ``'stop'`` or
        ``'return'``.
    t0, t1
        Start and end time [s]; ``t1`` may be ``inf`` for an open-ended piece.
    coefficients
        Quintic coefficients in ``t - t0``, or None while the base is released.

    """

    kind: str
    t0: float
    t1: float
    coefficients: Optional[Tuple[float, ...]]

    def evaluate(self, t: float) -> Tuple[float, float, float]:
        """Return ``(theta, theta', theta'')`` [rad, rad/s, rad/s²] at time ``t`` [s]."""
        return quintic_state(self.coefficients, t - self.t0)

    def tracking_plan(self, kp: float, kd: float) -> Tuple[float, ...]:
        """
        Return the input of :func:`tracking_acceleration` for this driven segment.

        Parameters
        ----------
        kp, kd
            Feedback gains on the position [1/s²] and rate [1/s] error.

        Returns
        -------
        tuple
            ``(t0, c0, ..., c5, kp, kd)``, plain floats.

        """
        return (float(self.t0),) + tuple(float(c) for c in self.coefficients) + (
            float(kp), float(kd))


def quintic_state(coefficients: Tuple[float, ...], s: float) -> Tuple[float, float, float]:
    """
    Return position, rate and acceleration of a quintic at ``s`` [s] into its piece.

    Parameters
    ----------
    coefficients
        ``(c0, ..., c5)`` from :func:`quintic`.
    s
        Time since the start of the piece [s].

    Returns
    -------
    tuple
        ``(p, p', p'')`` [rad, rad/s, rad/s²].

    """
    c0, c1, c2, c3, c4, c5 = coefficients
    p = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    v = c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
    a = 2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
    return p, v, a


def tracking_acceleration(plan: Tuple[float, ...], t: float, theta: float,
                          rate: float) -> float:
    """
    Return the base acceleration [rad/s²] that follows a driven segment (inverse dynamics).

    The segment's own acceleration plus a feedback on the position and rate errors, which
    only removes the drift integration error would leave.

    Parameters
    ----------
    plan
        ``(t0, c0, ..., c5, kp, kd)`` from :meth:`Segment.tracking_plan`.
    t
        Time [s].
    theta, rate
        The base joint's angle [rad] and rate [rad/s] now.

    Returns
    -------
    float
        The prescribed acceleration [rad/s²].

    """
    t0, c0, c1, c2, c3, c4, c5, kp, kd = plan
    p, v, a = quintic_state((c0, c1, c2, c3, c4, c5), t - t0)
    return a + kp * (p - theta) + kd * (v - rate)


@dataclass(frozen=True)
class MotionPlan:
    """A sequence of segments, back to back in time."""

    segments: Tuple[Segment, ...]

    def segment_at(self, t: float) -> Segment:
        """Return the segment that holds time ``t`` [s] (the last one after the end)."""
        for seg in self.segments:
            if t < seg.t1:
                return seg
        return self.segments[-1]

    @property
    def end(self) -> float:
        """Return the end time of the last segment [s]."""
        return self.segments[-1].t1

    def sample(self, t: float) -> Optional[Tuple[float, float, float]]:
        """Return ``(theta, theta', theta'')`` at ``t`` [s], or None while released."""
        seg = self.segment_at(t)
        if seg.coefficients is None:
            return None
        return seg.evaluate(t)

    def points(self, t_from: float, t_to: float, dt: float) -> List[Tuple[float, ...]]:
        """
        Return ``(t, theta, theta', theta'')`` on a grid of ``dt`` [s] between two times.

        Released stretches give no points: the plan says nothing of the motion there.
        """
        out = []
        n = int(math.floor((t_to - t_from) / dt + 1e-9))
        for i in range(n + 1):
            t = t_from + i * dt
            value = self.sample(t)
            if value is not None:
                out.append((t,) + value)
        return out


def _peak_accel_rest_to_speed(omega: float, duration: float) -> float:
    # A quintic from rest to rate omega (symmetric, zero end accelerations) peaks at 1.5
    # omega / T halfway.
    return 1.5 * abs(omega) / duration


def approach_plan(settings: MotionSettings, reach: float, t_start: float,
                  expected_release_rate: Optional[float] = None) -> MotionPlan:
    """
    Return a whole nominal cycle from rest at ``t_start`` [s].

    Rest, accelerate, cruise (ending at the head at ``theta = 0``), then the nominal
    release, stop and return, as :func:`after_release_plan` would plan them for an arm that
    leaves the release at ``expected_release_rate`` (the cruise rate by default: the worst
    case the stop is sized for).

    Parameters
    ----------
    settings
        Cycle timing.
    reach
        Arm length from the base to the tip [m].
    t_start
        Time at which the rest in the start pose begins [s].
    expected_release_rate
        Base rate assumed at the end of the release [rad/s].

    Returns
    -------
    MotionPlan
        The plan; the cruise ends at the expected contact.

    """
    omega = settings.cruise_rate(reach)
    theta0 = settings.start_angle(reach)
    t_acc = t_start + settings.rest_time
    t_cruise = t_acc + settings.accel_time
    t_contact = t_cruise + settings.cruise_time
    theta_cruise = theta0 + 0.5 * omega * settings.accel_time
    segments = [
        Segment('rest', t_start, t_acc, (theta0, 0.0, 0.0, 0.0, 0.0, 0.0)),
        Segment('accelerate', t_acc, t_cruise, quintic(
            t_acc, settings.accel_time, (theta0, 0.0, 0.0), (theta_cruise, omega, 0.0))),
        Segment('cruise', t_cruise, t_contact, (theta_cruise, omega, 0.0, 0.0, 0.0, 0.0)),
    ]
    rate = omega if expected_release_rate is None else expected_release_rate
    rest_pose = after_release_plan(settings, reach, t_contact + settings.release_time,
                                   0.0, rate)
    segments.append(Segment('release', t_contact, t_contact + settings.release_time, None))
    segments.extend(rest_pose.segments)
    return MotionPlan(tuple(segments))


def after_release_plan(settings: MotionSettings, reach: float, t0: float, theta: float,
                       rate: float) -> MotionPlan:
    """
    Return the stop and the return to the start pose, from the state at the release's end.

    The stop is a quintic from ``(theta, rate, 0)`` to rest; it lasts ``stop_time`` or,
    if the arm leaves the release faster than it cruised, long enough that its deceleration
    stays within the approach's peak acceleration. The return, likewise, lasts
    ``return_time`` or longer, so that the preload controller's plan for the nominal cycle
    stays an upper bound of the loads.

    Parameters
    ----------
    settings
        Cycle timing.
    reach
        Arm length from the base to the tip [m].
    t0
        Time at which the base is driven again [s].
    theta, rate
        Base angle [rad] and rate [rad/s] at ``t0``.

    Returns
    -------
    MotionPlan
        Segments ``stop`` then ``return``; the return ends at rest in the start pose.

    """
    omega = settings.cruise_rate(reach)
    a_max = _peak_accel_rest_to_speed(omega, settings.accel_time)
    stop = max(settings.stop_time, 1.5 * abs(rate) / a_max)
    theta_stop = theta + 0.5 * rate * stop
    theta0 = settings.start_angle(reach)
    # A rest-to-rest quintic over distance d and time T peaks at 10 sqrt(3)/3 d / T².
    nominal = abs(theta0 - 0.5 * omega * settings.stop_time)
    distance = abs(theta0 - theta_stop)
    back = settings.return_time * math.sqrt(max(1.0, distance / nominal)) if nominal > 0 \
        else settings.return_time
    t1 = t0 + stop
    return MotionPlan((
        Segment('stop', t0, t1, quintic(t0, stop, (theta, rate, 0.0), (theta_stop, 0.0, 0.0))),
        Segment('return', t1, t1 + back,
                quintic(t1, back, (theta_stop, 0.0, 0.0), (theta0, 0.0, 0.0))),
    ))
