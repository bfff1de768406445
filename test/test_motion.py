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

"""The base joint's motion cycle: continuity, phases, contact time, return, refusals."""

import math

from hypothesis import assume, given, strategies as st
import numpy as np
from numpy.polynomial import polynomial as P
import pytest
from safe_linkage.core.errors import ParameterError
from safe_linkage.core.motion import (after_release_plan, approach_plan, MotionSettings,
                                      quintic)

REACH = 0.7  # m, the reference arm's l1 + l2

# Rounding only: a quintic over a piece of length T has coefficients of order d / T^k, so
# float64 evaluation errs by ~1e-15 d in position, 1e-15 d / T in rate, 1e-15 d / T² in
# acceleration; ROUND (1e-9) times those scales leaves a wide berth to rounding and none
# to a wrong coefficient.
ROUND = 1e-9


def assert_pva(got, want, duration, scale=1.0):
    """Compare (position, rate, acceleration) to rounding of a piece of length duration."""
    scale = 1.0 + scale + max(map(abs, want))
    for x, y, tol in zip(got, want, (1.0, 1.0 / duration, duration ** -2)):
        assert x == pytest.approx(y, abs=ROUND * scale * max(1.0, tol))


settings_strategy = st.builds(
    MotionSettings,
    tip_speed=st.floats(0.1, 5.0), rest_time=st.floats(0.0, 1.0),
    accel_time=st.floats(0.05, 2.0), cruise_time=st.floats(0.0, 1.0),
    release_time=st.floats(0.005, 1.0), stop_time=st.floats(0.01, 1.0),
    return_time=st.floats(0.01, 3.0))


def feasible(settings, reach=REACH):
    omega = settings.tip_speed / reach
    return omega * (0.5 * settings.accel_time + settings.cruise_time) < math.pi


def value_rate_accel(segment, t):
    """Evaluate a segment with numpy's polynomial tools (not Segment.evaluate)."""
    c = np.array(segment.coefficients)
    s = t - segment.t0
    return (P.polyval(s, c), P.polyval(s, P.polyder(c)), P.polyval(s, P.polyder(c, 2)))


def driven(plan):
    return [seg for seg in plan.segments if seg.coefficients is not None]


@given(st.floats(0.05, 5.0), st.tuples(*[st.floats(-10, 10)] * 3),
       st.tuples(*[st.floats(-10, 10)] * 3))
def test_quintic_meets_both_ends(duration, start, end):
    c = quintic(0.0, duration, start, end)
    for s, want in ((0.0, start), (duration, end)):
        got = [P.polyval(s, np.array(c)), P.polyval(s, P.polyder(c)),
               P.polyval(s, P.polyder(c, 2))]
        # Matching at s = T divides by T^5: rounding grows like 1/T^5 relative to the ends.
        scale = 1.0 + max(abs(x) for x in start + end) * (1.0 + 1.0 / duration ** 3)
        assert got == pytest.approx(list(want), abs=1e-10 * scale)


@given(settings_strategy, st.floats(0.0, 100.0))
def test_the_plan_is_c2_at_every_joint_and_segment_evaluate_agrees(settings, t_start):
    assume(feasible(settings))
    plan = approach_plan(settings, REACH, t_start)
    segs = plan.segments
    assert [s.kind for s in segs] == ['rest', 'accelerate', 'cruise', 'release', 'stop',
                                      'return']
    for left, right in zip(segs, segs[1:]):
        assert left.t1 == pytest.approx(right.t0, abs=1e-12)  # back to back
        if left.coefficients is None or right.coefficients is None:
            continue  # the base is free: nothing to match
        shortest = min(span(left), span(right))
        assert_pva(value_rate_accel(left, left.t1), value_rate_accel(right, right.t0),
                   shortest)
    for seg in driven(plan):
        for t in np.linspace(seg.t0, seg.t1, 7):
            assert_pva(seg.evaluate(t), value_rate_accel(seg, t), span(seg))


def span(segment):
    """
    Return a piece's length for the rounding bound, at least 1 µs.

    A rest of 1e-260 s (a valid setting) would make the bound overflow; a piece that
    short holds still, so its values are exact and any finite bound serves.
    """
    return max(segment.t1 - segment.t0, 1e-6)


@given(settings_strategy)
def test_rest_accelerate_cruise_at_the_tip_speed_and_contact_at_the_head(settings):
    assume(feasible(settings))
    plan = approach_plan(settings, REACH, 2.0)
    rest, acc, cruise, release = plan.segments[:4]
    omega = settings.tip_speed / REACH
    theta0 = -omega * (0.5 * settings.accel_time + settings.cruise_time)
    for t in np.linspace(rest.t0, rest.t1, 5):
        assert plan.sample(t) == pytest.approx((theta0, 0.0, 0.0), abs=ROUND)
    # Accelerating: the rate rises monotonically from rest to the cruise rate, the
    # acceleration never negative, peaking at 1.5 omega / T halfway (the cubic that meets
    # rest, the cruise rate and the distance omega T / 2 with zero end accelerations).
    ts = np.linspace(acc.t0, acc.t1, 401)
    rates = np.array([acc.evaluate(t)[1] for t in ts])
    accels = np.array([acc.evaluate(t)[2] for t in ts])
    assert np.all(np.diff(rates) >= -ROUND) and np.all(accels >= -ROUND)
    assert rates[0] == pytest.approx(0.0, abs=ROUND)
    assert np.max(accels) == pytest.approx(1.5 * omega / settings.accel_time, rel=1e-9)
    # Cruise: tip speed = |theta'| (l1 + l2) is the set tip speed, no acceleration.
    for t in np.linspace(cruise.t0, cruise.t1, 5):
        _, rate, accel = cruise.evaluate(t)
        assert abs(rate) * REACH == pytest.approx(settings.tip_speed, rel=1e-12)
        assert accel == 0.0
    # First contact as documented: after rest, acceleration and cruise, at theta = 0 (the
    # straight arm's tip is at the head there), moving at the cruise rate; then released.
    t_contact = 2.0 + settings.rest_time + settings.accel_time + settings.cruise_time
    assert cruise.t1 == pytest.approx(t_contact, abs=1e-12)
    theta, rate, _ = cruise.evaluate(t_contact)
    assert theta == pytest.approx(0.0, abs=ROUND) and rate == pytest.approx(omega)
    assert release.t0 == cruise.t1 and release.t1 == pytest.approx(
        t_contact + settings.release_time)
    assert plan.sample(t_contact + 0.5 * settings.release_time) is None


@given(settings_strategy, st.floats(-1.0, 1.0), st.floats(-3.0, 3.0))
def test_after_release_the_arm_stops_and_returns_to_the_start_pose(settings, theta, factor):
    assume(feasible(settings))
    omega = settings.tip_speed / REACH
    rate = factor * omega
    plan = after_release_plan(settings, REACH, 5.0, theta, rate)
    stop, back = plan.segments
    assert (stop.kind, back.kind) == ('stop', 'return')
    t_stop, t_back = stop.t1 - stop.t0, back.t1 - back.t0
    assert_pva(stop.evaluate(5.0), (theta, rate, 0.0), t_stop)
    assert_pva(stop.evaluate(stop.t1), back.evaluate(back.t0), t_stop)
    theta0 = -omega * (0.5 * settings.accel_time + settings.cruise_time)
    assert_pva(back.evaluate(back.t1), (theta0, 0.0, 0.0), t_back, abs(theta0 - theta))
    # At least the set times (1e-12 s: the rounding of t1 - t0 at t0 = 5 s).
    assert t_stop >= settings.stop_time - 1e-12
    assert t_back >= settings.return_time - 1e-12
    # The stop never decelerates harder than the approach accelerated (what the preload
    # plan for the nominal cycle is sized for); sampled finely, 1e-6 for the grid.
    peak = 1.5 * omega / settings.accel_time
    decel = max(abs(stop.evaluate(t)[2]) for t in np.linspace(stop.t0, stop.t1, 201))
    assert decel <= peak * (1 + 1e-6) + ROUND
    # After the end the plan holds the start pose.
    assert plan.segment_at(back.t1 + 10.0) is back


def test_plan_points_skip_the_release_and_sit_on_the_grid():
    settings = MotionSettings()
    plan = approach_plan(settings, REACH, 0.0)
    release = plan.segments[3]
    points = plan.points(0.0, plan.end, 0.01)
    times = np.array([p[0] for p in points])
    assert not np.any((times >= release.t0) & (times < release.t1))
    assert np.allclose(np.diff(times[times < release.t0]), 0.01)
    assert plan.end == plan.segments[-1].t1


@pytest.mark.parametrize('field, value', [
    ('tip_speed', 0.0), ('tip_speed', 25.0), ('rest_time', -1.0), ('accel_time', 0.0),
    ('cruise_time', 61.0), ('release_time', 0.001), ('stop_time', 0.0),
    ('return_time', float('nan')),
])
def test_invalid_settings_are_refused_with_quantity_unit_value_and_range(field, value):
    unit, low, high, _ = MotionSettings.RANGES[field]
    with pytest.raises(ParameterError) as info:
        MotionSettings(**{field: value})
    err, text = info.value, str(info.value)
    assert err.quantity == f'motion.{field}' and err.unit == unit
    assert f'motion.{field}' in text and repr(value) in text and unit in text
    assert f'{low:g}' in text and f'{high:g}' in text


def test_an_approach_of_half_a_turn_or_more_is_refused_with_the_longest_cruise():
    settings = MotionSettings(tip_speed=5.0, accel_time=0.2, cruise_time=1.0)
    with pytest.raises(ParameterError) as info:
        approach_plan(settings, REACH, 0.0)
    err = info.value
    assert err.quantity == 'motion.cruise_time' and err.unit == 's' and err.value == 1.0
    # The longest cruise that keeps the sweep below pi: pi / omega - accel_time / 2.
    longest = math.pi / (5.0 / REACH) - 0.1
    assert f'{longest:.3g}' in err.valid_range
    assert 'half a turn' in str(err)
