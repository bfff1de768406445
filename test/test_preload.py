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

"""Preload planning: loads from first principles, the rule, the schedule, the impact table."""

import math

from hypothesis import given, strategies as st
import numpy as np
import pytest
from safe_linkage import load_scenario, simulate
from safe_linkage.core.errors import ParameterError, SafeLinkageError
from safe_linkage.core.levels import ERROR, OK, WARN
from safe_linkage.core.linkage import (closed_linkage_torque, linkage_load, LinkageLoad,
                                       preload_for_threshold, TensorMotor,
                                       threshold_for_preload)
from safe_linkage.core.preload.controller import check_manual, control_step, ControlState
from safe_linkage.core.preload.findings import summarize
from safe_linkage.core.preload.payload import fuse_payload, PayloadEstimator, plan_payload
from safe_linkage.core.preload.prediction import impact_table, prediction_tables
from safe_linkage.core.preload.rule import PreloadRule, required_preload
from safe_linkage.core.preload.schedule import plan_schedule, preload_schedule
from safe_linkage.core.preload.settings import ControllerSettings
from safe_linkage.core.preload.watch import (check_linkage, estimation_accel, HeldFinding,
                                             JointSample, LinkageWatch, Overload, WatchLimits)
from safe_linkage.studies.min_preload import min_preload
from support.newton import approach_points, distal_loads, G

# Midpoint rule on the rod: exact for the first moment, 1/(4 N²) relative on the second
# (N = 2000: 6e-8); 1e-6 stands for that quadrature error.
QUAD = 1e-6


@pytest.mark.parametrize('name, payload', [('reference_arm', 0.0), ('reference_arm', 1.5),
                                           ('testbed', 0.0), ('testbed', 0.8)])
@pytest.mark.parametrize('theta, rate, accel', [
    (0.0, 0.0, 0.0), (-0.7, 0.0, 17.0), (-0.3, 2.86, 0.0), (0.4, -1.5, -9.0), (2.5, 4.0, 3.0)])
def test_linkage_load_from_first_principles(name, payload, theta, rate, accel):
    scenario = load_scenario(name, {'arm.payload': payload})
    arm = scenario.arm
    g = G if arm.plane == 'vertical' else 0.0
    torque, axial = distal_loads(arm, theta, rate, accel, 0.0, g)
    load = linkage_load(scenario, theta, rate, accel)
    scale = (arm.m2 + payload) * arm.l2 * (abs(accel) * (arm.l1 + arm.l2) + g + rate ** 2)
    assert load.torque_nm == pytest.approx(abs(torque), rel=QUAD, abs=QUAD * scale)
    assert load.axial_n == pytest.approx(axial, rel=QUAD, abs=QUAD * scale)


@pytest.mark.parametrize('beta', [-0.3, 1e-4, 0.6])
def test_linkage_load_torque_with_the_linkage_turned(beta):
    # The centrifugal term l1 a sin(beta) theta'^2 shows only here.
    scenario = load_scenario('testbed', {'arm.payload': 0.5})
    torque, _ = distal_loads(scenario.arm, -0.2, 3.0, 5.0, beta, G)
    load = linkage_load(scenario, -0.2, 3.0, 5.0, beta=beta)
    assert load.torque_nm == pytest.approx(abs(torque), rel=QUAD)


def test_switched_off_axial_terms_stay_off_as_in_the_dynamics():
    base = load_scenario('testbed', {'arm.payload': 0.5})
    m = base.arm.m2 + 0.5
    c = (base.arm.m2 * base.arm.l2 / 2 + 0.5 * base.arm.l2) / m
    pull = m * 9.0 * (base.arm.l1 + c)  # rate 3 rad/s, straight arm
    weight = m * G * math.cos(0.3)
    cases = {(True, True): pull + weight, (False, True): weight, (True, False): pull,
             (False, False): 0.0}
    for (centrifugal, axial_weight), want in cases.items():
        scenario = base.with_overrides({'linkage.centrifugal': centrifugal,
                                        'linkage.axial_weight': axial_weight})
        assert linkage_load(scenario, 0.3, 3.0, 0.0).axial_n == pytest.approx(want, rel=1e-12)


@given(st.floats(0.0, 50.0), st.floats(-200.0, 200.0), st.floats(1.0, 3.0),
       st.floats(0.0, 5.0))
def test_required_preload_inverts_equations_1_and_2(torque, axial, margin, floor):
    scenario = load_scenario('reference_arm')
    k_s, r = scenario.linkage.spring_stiffness, scenario.linkage.radius
    rule = PreloadRule(margin=margin, min_threshold=floor)
    x = required_preload(scenario, LinkageLoad(torque, axial), rule)
    # Threshold after the axial correction, from (1) F_si = K_s x_so and (2) T_i = r F.
    threshold = r * (k_s * x - axial)
    want = max(margin * torque, floor)
    if x > 0.0:
        # x_so ~ 1e-2 m: rounding of K_s x (1e-16 relative of ~1e3 N) is far below 1e-9.
        assert threshold == pytest.approx(want, rel=1e-9, abs=1e-9)
    else:
        # The axial force alone presses the faces hard enough: no compression needed.
        assert -r * axial >= want - 1e-12


def test_required_threshold_is_margin_times_load_or_the_floor():
    rule = PreloadRule()
    assert (rule.margin, rule.min_threshold) == (1.2, 0.5)
    assert rule.threshold(10.0) == pytest.approx(12.0)
    assert rule.threshold(-10.0) == pytest.approx(12.0)
    assert rule.threshold(0.1) == 0.5
    with pytest.raises(ParameterError, match=r'margin = 0\.9 is invalid; valid range: '
                                             r'\[1, 10\]'):
        PreloadRule(margin=0.9)
    with pytest.raises(ParameterError, match=r'min_threshold = -1\.0 N·m'):
        PreloadRule(min_threshold=-1.0)


def brute_schedule(t, req, speed, lead):
    """x(t) = max over t' >= t of req(t') - v max(0, t' - t - lead), written out."""
    return np.array([max(req[j] - speed * max(0.0, t[j] - t[i] - lead)
                         for j in range(i, len(t))) for i in range(len(t))])


@given(st.lists(st.floats(0.0, 0.05), min_size=2, max_size=80), st.floats(1e-3, 0.05),
       st.floats(1e-3, 0.1), st.floats(0.0, 0.3))
def test_preload_schedule_is_in_time_speed_limited_and_lowest(req, dt, speed, lead):
    req = np.array(req)
    t = 1.0 + dt * np.arange(len(req))
    x = preload_schedule(t, req, speed, lead)
    eps = 1e-12  # rounding of sums of a few hundred m/s * s products
    # Never below the requirement, and already there `lead` seconds before each one.
    for i in range(len(t)):
        ahead = (t >= t[i] - eps) & (t <= t[i] + lead + eps)
        assert x[i] >= np.max(req[ahead]) - eps
    # Never rising faster than the motor.
    assert np.all(np.diff(x) <= speed * dt + eps)
    # A motor that starts at the first setpoint and follows at its speed limit meets every
    # requirement lead early.
    p = np.empty_like(x)
    p[0] = x[0]
    for i in range(1, len(x)):
        p[i] = p[i - 1] + np.clip(x[i] - p[i - 1], -speed * dt, speed * dt)
    for i in range(len(t)):
        ahead = (t >= t[i] - eps) & (t <= t[i] + lead + eps)
        assert p[i] >= np.max(req[ahead]) - 1e-9
    # The lowest such schedule: the closed form with the lead, at most one more sample of
    # lead (the lead is taken in whole samples, rounded up).
    assert np.all(x >= brute_schedule(t, req, speed, lead) - eps)
    assert np.all(x <= brute_schedule(t, req, speed, lead + dt) + eps)


def test_preload_schedule_raises_early_for_a_step():
    t = np.arange(0.0, 2.0, 0.01)
    req = np.where(t >= 1.5, 0.02, 0.0)
    x = preload_schedule(t, req, speed=0.01, lead=0.2)
    # 20 mm at 10 mm/s takes 2 s: the whole window ramps, reaching 20 mm at 1.3 s.
    reached = t[np.flatnonzero(x >= 0.02 - 1e-12)[0]]
    assert reached == pytest.approx(1.3, abs=0.01 + 1e-9)
    assert x[0] == pytest.approx(0.02 - 0.01 * 1.3, abs=1e-12)
    with pytest.raises(ParameterError, match='tensor motor speed'):
        preload_schedule(t, req, speed=0.0)


SPEEDS = (1.5, 2.0, 2.5)       # m/s: nodes of the controller's own table
PRELOADS = (0.005, 0.01, 0.02)  # m


@pytest.fixture(scope='module')
def table_case():
    scenario = load_scenario('reference_arm', {'arm.payload': 0.5})
    return scenario, impact_table(scenario, SPEEDS, PRELOADS)


def direct(scenario, speed, preload):
    s = simulate(scenario.with_overrides({'impact.speed': speed, 'linkage.preload': preload,
                                          'impact.duration': 0.03})).summary
    return s.hic36, s.peak_force_n


def test_impact_table_nodes_are_the_simulated_impacts(table_case):
    scenario, table = table_case
    assert table.hic36.shape == table.peak_force.shape == (3, 3)
    for i, v in enumerate(SPEEDS):
        for j, x in enumerate(PRELOADS):
            # At a node the interpolation is the tabulated value itself, exactly.
            assert table.predict(v, x) == (table.hic36[i, j], table.peak_force[i, j])
    # The table is the batch run; a single run agrees to rounding (see test_impact: a
    # tenth of the integrator's rtol).
    h, f = direct(scenario, 2.0, 0.01)
    assert (table.hic36[1, 1], table.peak_force[1, 1]) == pytest.approx((h, f), rel=1e-8)


def test_impact_table_between_nodes(table_case):
    scenario, table = table_case
    # Bilinear: a convex combination of the cell's corners, so between them (rounding
    # 1e-12), and clamped to the grid outside it.
    for v, x in ((1.7, 0.006), (2.2, 0.018), (2.49, 0.011)):
        i = int(np.searchsorted(SPEEDS, v)) - 1
        j = int(np.searchsorted(PRELOADS, x)) - 1
        for k, values in enumerate((table.hic36, table.peak_force)):
            corners = values[i:i + 2, j:j + 2]
            got = table.predict(v, x)[k]
            assert corners.min() * (1 - 1e-12) <= got <= corners.max() * (1 + 1e-12)
    assert table.predict(9.0, 1.0) == table.predict(2.5, 0.02)
    assert table.predict(0.1, 0.0) == table.predict(1.5, 0.005)
    # Against a direct simulation at the cell centres. Bilinear interpolation errs by at
    # most h_v²/8 |f_vv| + h_x²/8 |f_xx| (+ the cross term, zero at a cell centre); the
    # second differences of the nodes measure h² f'' on this grid, and twice that bound
    # allows the curvature to change across the cell.
    for i, j in ((0, 0), (1, 1)):
        v = 0.5 * (SPEEDS[i] + SPEEDS[i + 1])
        x = 0.5 * (PRELOADS[j] + PRELOADS[j + 1])
        for k, values in enumerate((table.hic36, table.peak_force)):
            d2v = abs(values[0, j] - 2 * values[1, j] + values[2, j])
            d2x = abs(values[i, 0] - 2 * values[i, 1] + values[i, 2])
            # The preload nodes are unevenly spaced (5, 10, 20 mm): scale each cell's h².
            hx = (PRELOADS[j + 1] - PRELOADS[j]) / (PRELOADS[2] - PRELOADS[1])
            bound = 2 * (d2v / 8 + hx * hx * d2x / 8)
            got = table.predict(v, x)[k]
            want = direct(scenario, v, x)[k]
            assert abs(got - want) <= bound, (k, got, want, bound)


@given(st.floats(0.0, 0.06), st.floats(-200.0, 200.0))
def test_threshold_and_preload_conversions_are_equations_1_and_2(x_so, axial):
    link = load_scenario('reference_arm').linkage
    # (1) F_si = K_s x_so, reduced by the pull; (2) T_i = r F: 44 kN/m, 28 mm (model.md).
    want = 0.028 * max(44000.0 * x_so - axial, 0.0)
    assert threshold_for_preload(link, x_so, axial) == pytest.approx(want, rel=1e-12,
                                                                     abs=1e-12)
    if want > 0.0:
        # rounding of a product and a quotient of ~1e3 N: 1e-12 relative of 60 mm
        assert preload_for_threshold(link, want, axial) == pytest.approx(x_so, abs=1e-12)
    # The paper's Table 4: 1 mm gives 1.23 N·m, 7 mm 8.62 N·m (rounded to 0.01).
    assert threshold_for_preload(link, 0.001) == pytest.approx(1.23, abs=0.005)
    assert threshold_for_preload(link, 0.007) == pytest.approx(8.62, abs=0.005)


@pytest.mark.parametrize('theta, rate, accel, beta', [
    (-0.7, 0.0, 17.0, 0.0), (0.4, -1.5, -9.0, 1e-4), (2.5, 4.0, 3.0, 0.0)])
def test_closed_linkage_torque_has_the_sign_of_newtons_law(theta, rate, accel, beta):
    scenario = load_scenario('testbed', {'arm.payload': 0.8})
    torque, _ = distal_loads(scenario.arm, theta, rate, accel, beta, G)
    scale = abs(torque) + 1.0
    assert closed_linkage_torque(scenario, theta, rate, accel, beta) == pytest.approx(
        torque, rel=QUAD, abs=QUAD * scale)


def test_schedule_answers_at_any_time_and_says_where_the_plan_breaks():
    scenario = load_scenario('reference_arm', {'arm.payload': 1.0})
    plan, points = approach_points(t0=2.0)
    schedule = plan_schedule(scenario, PreloadRule(), points, 0.007, 0.3, stamp=2.0)
    # At the plan's own points: its acceleration; inside the release: None.
    for t, _, _, a in points[::17]:
        assert schedule.accel_at(t) == a
    contact = plan.segments[2].t1
    assert schedule.accel_at(contact + 0.2) is None
    assert schedule.unbroken_at(contact - 0.05)
    assert not schedule.unbroken_at(contact + 0.6)   # the nominal motion after the contact
    # The setpoint covers the requirement at every grid time (test above for the schedule).
    for i, t in enumerate(schedule.times):
        assert schedule.setpoint_at(t) >= schedule.required[i] - 1e-12
    assert schedule.peak_required == pytest.approx(max(schedule.required))


def test_readiness_waits_for_a_slow_motor_and_refuses_what_the_spring_cannot_hold():
    scenario = load_scenario('reference_arm', {'arm.payload': 4.0})
    link = scenario.linkage
    plan, points = approach_points()
    speed = 0.9 * 0.0079577
    schedule = plan_schedule(scenario, PreloadRule(), points, speed, 0.3)
    peak = schedule.peak_required
    t_peak = schedule.times[int(np.argmax(schedule.required))]
    # From the floor at the start of the rest: the motor needs (peak - floor) / v, which is
    # more than the time to the peak (about 1.3 s against 0.76 s): wait, with both figures.
    ready = schedule.readiness(0.0, 0.0004, link.max_preload, 0.0079577)
    assert ready.level == WARN and 'the motor needs' in ready.message
    assert ready.time_needed_s > ready.time_left_s
    # Already at the peak: ready.
    assert schedule.readiness(0.0, peak, link.max_preload, 0.0079577).ready
    # Beyond the spring's travel: refused, naming the x_so.
    tight = schedule.readiness(0.0, 0.0, 0.5 * peak, 0.0079577)
    assert tight.level == ERROR and f'x_so = {1e3 * peak:.2f} mm' in tight.message
    assert t_peak < plan.segments[2].t1


@pytest.mark.parametrize('plane', ['horizontal', 'vertical'])
def test_payload_estimator_recovers_the_payload_from_newtons_law_torques(plane):
    # Torques from test's own Newton's law, plus a ringing that is no function of the
    # motion: the least squares recovers the payload to the noise's share.
    truth = 1.7
    scenario = load_scenario('reference_arm', {'arm.plane': plane, 'arm.payload': truth})
    g = G if plane == 'vertical' else 0.0
    plan, points = approach_points(dt=0.002)   # the simulator's 500 Hz
    est = PayloadEstimator(scenario.with_overrides({'arm.payload': 0.0}))
    assert not est.estimate().settled
    for i, (t, theta, rate, accel) in enumerate(points):
        if t > plan.segments[2].t1:
            break
        torque, _ = distal_loads(scenario.arm, theta, rate, accel, 0.0, g, elements=400)
        ring = 0.05 * math.sin(2 * math.pi * 86.0 * t)
        est.add(theta, rate, accel, 0.0, -torque + ring)
    got = est.estimate()
    assert got.settled
    # The midpoint rule on 400 elements (2e-6 relative) and the ringing's share.
    assert got.mass_kg == pytest.approx(truth, abs=max(5 * got.stderr_kg, 1e-4))


def test_payload_fusion_plans_for_the_largest_and_names_both_on_disagreement():
    assert fuse_payload(1.0, 1.05, 0.95, 0.2).level == OK
    assert fuse_payload(1.0, 1.05, 0.95, 0.2).planned_kg == 1.05
    told_less = fuse_payload(0.0, None, 1.0, 0.2)
    assert told_less.level == WARN and told_less.planned_kg == 1.0
    assert 'declared 0.000 kg' in told_less.message and 'estimate 1.000 kg' in told_less.message
    told_more = fuse_payload(2.0, None, 1.0, 0.2)
    assert told_more.level == WARN and told_more.planned_kg == 2.0
    latched = fuse_payload(0.0, 1.0, None, 0.2)
    assert latched.planned_kg == 1.0 and 'arm/payload 1.000 kg' in latched.message
    # An estimate within the tolerance does not move the plan (its noise would).
    assert fuse_payload(1.0, None, 1.15, 0.2).planned_kg == 1.0


def test_linkage_check_levels():
    k = 7.4e4
    # Closed, torque within threshold / margin.
    assert check_linkage(-2.0, -2.0 / k, 3.0, 1.2, k, 1e-4).level == OK
    # Within the 1 % tolerance of the margin: 2.52 x 1.2 = 3.024 N·m.
    assert check_linkage(2.52, 2.52 / k, 3.0, 1.2, k, 1e-4).level == OK
    # Margin used up: 2.6 N·m x 1.2 > 3 N·m, still closed.
    warn = check_linkage(2.6, 2.6 / k, 3.0, 1.2, k, 1e-4)
    assert warn.level == WARN and '2.600 N·m' in warn.message and warn.required_nm == \
        pytest.approx(3.12)
    # Open: |beta| past the flex 3 / k by more than the tolerance.
    error = check_linkage(3.0, 0.01, 3.0, 1.2, k, 1e-4)
    assert error.level == ERROR and 'open' in error.message and 'margin 1.2' in error.message
    assert check_manual(1.0, 2.0, 1.2)[0] == WARN
    assert check_manual(2.5, 2.0, 1.2)[0] == OK


# The reference arm's closed linkage at rest in its horizontal plane carries only the
# inertial torque (m22 + l1 a) theta'': m22 = m2 L2²/3 = 3 x 0.35² / 3 = 0.1225 kg·m² about
# the linkage, first moment a = m2 L2 / 2 = 0.525 kg·m, l1 a = 0.18375 kg·m²: 0.30625 kg·m².
# Its spring: r K_s = 0.028 m x 44 kN/m = 1232 N·m per metre of x_so.
INERTIA = 0.30625
R_KS = 1232.0


def step_plan(step=2.0, end=3.0, accel=40.0, dt=0.01, gap=None):
    """Plan points at rest on a 10 ms grid, the acceleration stepping to ``accel`` at ``step``."""
    points = []
    for k in range(int(round(end / dt)) + 1):
        t = k * dt
        if gap is None or not gap[0] < t < gap[1]:
            points.append((t, 0.0, 0.0, accel if k >= int(round(step / dt)) else 0.0))
    return points


def test_schedule_of_a_step_is_its_overshoot_bound_and_a_speed_limited_ramp():
    scenario = load_scenario('reference_arm')
    speed, lead, accel = 0.01, 0.3, 40.0
    schedule = plan_schedule(scenario, PreloadRule(margin=1.0, min_threshold=0.0),
                             step_plan(accel=accel), speed, lead)
    # At rest (no pull) in the horizontal plane: x_so = (m22 + l1 a) theta'' / (r K_s).
    x = INERTIA * accel / R_KS
    rel = 1e-9   # rounding of a few products and sums of ~1e-2 m, far below 1e-9 relative
    assert len(schedule.times) == 301 and schedule.times[-1] == pytest.approx(3.0)
    # The time grid's requirement: 0 before the step, x after; at the step's own grid time
    # the parabola bound adds |second difference| / 8 = x / 8 (through 0, x, x).
    assert schedule.required_at(1.5) == 0.0
    assert schedule.required[200] == pytest.approx(9 * x / 8, rel=rel)
    assert schedule.required[201] == pytest.approx(x, rel=rel)
    assert schedule.peak_required == pytest.approx(9 * x / 8, rel=rel)
    # The setpoint: at the peak from lead before it, and a ramp at the speed limit before
    # that, so it rises over (distance / speed) = (9 x / 8) / v and starts from 0 at t_foot.
    top = 9 * x / 8
    ramp = top / speed
    t_top = 2.0 - lead
    t_foot = t_top - ramp
    assert 0.1 < t_foot < t_top - 0.5
    assert schedule.setpoint_at(t_top) == pytest.approx(top, rel=rel)
    assert schedule.setpoint_at(2.0) == pytest.approx(top, rel=rel)
    assert schedule.setpoint_at(t_top - 0.5 * ramp) == pytest.approx(top / 2, rel=rel)
    assert schedule.setpoint_at(t_top - 0.25 * ramp) == pytest.approx(0.75 * top, rel=rel)
    assert schedule.setpoint_at(t_foot - 0.05) == 0.0
    assert schedule.setpoint_at(-1.0) == 0.0          # before the plan: its first value
    assert schedule.setpoint_at(2.5) == pytest.approx(x, rel=rel)
    assert schedule.setpoint_at(9.0) == pytest.approx(x, rel=rel)   # after: its last
    # The plan's acceleration: its own points, linear between them, None outside.
    assert schedule.accel_at(1.0) == 0.0 and schedule.accel_at(2.0) == accel
    assert schedule.accel_at(1.995) == pytest.approx(accel / 2, rel=rel)
    assert schedule.accel_at(-0.1) is None and schedule.accel_at(3.1) is None
    assert schedule.speed == speed and schedule.lead == lead
    # A plan at rest throughout is no approach.
    assert not schedule.approach


def test_schedule_says_none_across_a_released_stretch_and_knows_an_approach():
    scenario = load_scenario('reference_arm')
    rule = PreloadRule()
    gapped = plan_schedule(scenario, rule, step_plan(gap=(1.0, 1.1)), 0.01, 0.3)
    # 1.0 to 1.1 s without points (0.1 s > the 15 ms gap): no acceleration there, and no
    # requirement from points that are not there (the floor needs none).
    assert gapped.accel_at(1.05) is None and gapped.accel_at(0.995) == 0.0
    assert gapped.required_at(1.05) == 0.0
    # From rest into motion: an approach; starting in motion, or never moving: not one.
    _, points = approach_points()
    assert plan_schedule(scenario, rule, points, 0.01, 0.3).approach
    moving = [(t, theta, 1.0, 0.0) for t, theta, _, _ in points]
    assert not plan_schedule(scenario, rule, moving, 0.01, 0.3).approach
    assert plan_schedule(scenario, rule, [], 0.01, 0.3) is None


def test_controller_settings_name_the_quantity_unit_value_and_range():
    settings = ControllerSettings()
    assert (settings.margin, settings.min_threshold, settings.mode) == (1.2, 0.5, 'auto')
    assert settings.rule == PreloadRule(1.2, 0.5)
    cases = [
        ({'margin': 0.9}, r'^margin = 0\.9 is invalid; valid range: \[1, 10\]$'),
        ({'min_threshold': -1.0}, r'^min_threshold = -1\.0 N·m is invalid; valid range: '
                                  r'\[0, 1000\] N·m$'),
        ({'lead_time': 11.0}, r'^lead_time = 11\.0 s is invalid; valid range: \[0, 10\] s$'),
        ({'rate': 0.5}, r'^rate = 0\.5 Hz is invalid; valid range: \[1, 1000\] Hz$'),
        ({'input_timeout': 0.0}, r'^input_timeout = 0\.0 s is invalid; valid range: '
                                 r'\[0\.01, 60\] s$'),
        ({'flex_tolerance': 2.0}, r'^flex_tolerance = 2\.0 rad is invalid; valid range: '
                                  r'\[0, 1\] rad$'),
        ({'payload_mass': -1.0}, r'^payload_mass = -1\.0 kg is invalid'),
        ({'payload_tolerance': math.nan}, r'^payload_tolerance = nan kg is invalid.*not a '
                                          r'finite number'),
        ({'manual_preload': -0.001}, r'^manual_preload = -0\.001 m is invalid'),
        ({'manual_threshold': 2000.0}, r'^manual_threshold = 2000\.0 N·m is invalid'),
    ]
    for change, pattern in cases:
        with pytest.raises(ParameterError, match=pattern):
            ControllerSettings(**change)
    with pytest.raises(SafeLinkageError, match=r"^mode = 'fast' is invalid; valid: 'auto' or "
                                               r"'manual'$"):
        ControllerSettings(mode='fast')
    # Against the spring (reference linkage: 60 mm usable, r K_s x 60 mm = 73.92 N·m).
    link = load_scenario('reference_arm').linkage
    ok = ControllerSettings(manual_preload=0.06, manual_threshold=73.9)
    assert ok.checked_for(link) is ok
    with pytest.raises(ParameterError, match=r'^manual_preload = 0\.07 m is invalid; valid '
                       r'range: \[0, 0\.06\] m \(the usable compression of the spring, '
                       r'linkage\.max_preload\)$'):
        ControllerSettings(manual_preload=0.07).checked_for(link)
    with pytest.raises(ParameterError, match=r'^manual_threshold = 80\.0 N·m is invalid; '
                       r'valid range: \[0, 73\.92\] N·m \(r K_s linkage\.max_preload\)$'):
        ControllerSettings(manual_threshold=80.0).checked_for(link)


def test_controller_schedule_assumes_nine_tenths_of_the_motor_speed():
    scenario = load_scenario('reference_arm')
    motor = TensorMotor(scenario.motor, scenario.linkage.max_preload)
    schedule = ControllerSettings(lead_time=0.2).schedule(scenario, step_plan(), motor, 5.0)
    # 50 rad/s through a 1 mm screw lead: 0.05 / (2 pi) m/s of x_so; the schedule 0.9 of it.
    assert schedule.speed == pytest.approx(0.9 * 0.05 / (2 * math.pi), rel=1e-12)
    assert (schedule.lead, schedule.stamp) == (0.2, 5.0)
    assert schedule.times[1] - schedule.times[0] == pytest.approx(0.01, rel=1e-9)


def test_control_step_auto_manual_overload_and_the_spring_limit():
    scenario = load_scenario('reference_arm')
    motor = TensorMotor(scenario.motor, scenario.linkage.max_preload)
    agree = fuse_payload(0.0, None, None, 0.2)
    rel = 1e-12   # one product and one quotient
    # Auto, at rest, no plan: the floor (0.5 N·m), and a WARN that only the present is covered.
    step = control_step(ControlState(ControllerSettings(), scenario, motor, agree),
                        JointSample(1.0, 0.0, 0.0))
    assert step.setpoint_m == pytest.approx(0.5 / R_KS, rel=rel)
    assert step.required_threshold_nm == 0.5 and step.load_nm == 0.0
    assert step.level == WARN and step.message.startswith('no motion plan on motion/plan')
    assert step.readiness is None
    # A measured overload of 10 N·m raises it until its time is up.
    held = control_step(ControlState(ControllerSettings(), scenario, motor, agree,
                                     overload=Overload(10.0, 1.5)),
                        JointSample(1.0, 0.0, 0.0))
    assert held.setpoint_m == pytest.approx(10.0 / R_KS, rel=rel)
    assert held.required_threshold_nm == 10.0
    over = control_step(ControlState(ControllerSettings(), scenario, motor, agree,
                                     overload=Overload(10.0, 1.5)),
                        JointSample(2.0, 0.0, 0.0))
    assert over.setpoint_m == pytest.approx(0.5 / R_KS, rel=rel)
    # Beyond the spring: clipped to its 60 mm, and ERROR naming both.
    beyond = control_step(ControlState(ControllerSettings(), scenario, motor, agree,
                                       overload=Overload(100.0, 1.5)),
                          JointSample(1.0, 0.0, 0.0))
    assert beyond.setpoint_m == 0.06 and beyond.level == ERROR
    assert f'x_so = {1e5 / R_KS:.2f} mm, beyond the usable 60.00 mm' in beyond.message
    # Manual threshold 5 N·m: held whatever the load; ready once the motor is there.
    manual = ControllerSettings(mode='manual', manual_threshold=5.0)
    there = control_step(ControlState(manual, scenario, motor, agree, motor_position_m=5.0 / R_KS),
                         JointSample(1.0, 0.0, 0.0))
    assert there.setpoint_m == pytest.approx(5.0 / R_KS, rel=rel)
    assert there.required_threshold_nm == 5.0
    assert (there.level, there.message) == (OK, 'manual') and there.readiness.ready
    # On its way from 1 mm: WARN, and the time it needs at the full speed 0.05 / (2 pi) m/s.
    away = control_step(ControlState(manual, scenario, motor, agree, motor_position_m=0.001),
                        JointSample(1.0, 0.0, 0.0))
    assert away.readiness.level == WARN
    assert away.readiness.time_needed_s == pytest.approx(
        (5.0 / R_KS - 0.001) / (0.05 / (2 * math.pi)), rel=1e-9)
    # A manual overload is reported, not acted on; a lag past lead_time is a WARN.
    told = control_step(ControlState(manual, scenario, motor, agree, overload=Overload(10.0, 1.5),
                                     check=HeldFinding(WARN, 'margin used up', 1.5), lag_s=0.4),
                        JointSample(1.0, 0.0, 0.0))
    assert told.setpoint_m == pytest.approx(5.0 / R_KS, rel=rel) and told.level == WARN
    assert 'margin used up' in told.message and 'control lags 0.400 s' in told.message
    # Its findings without the samples' one, for a later sample's finding to join.
    assert all('margin used up' not in m for _, m in told.findings)
    assert any(m.startswith('control lags') for _, m in told.findings)
    # The payload's verdict is among the findings.
    disagree = fuse_payload(0.0, 1.0, None, 0.2)
    assert disagree.message in control_step(ControlState(ControllerSettings(), scenario, motor,
                                                         disagree),
                                            JointSample(1.0, 0.0, 0.0)).message


def test_control_step_follows_the_schedule_and_refuses_what_the_spring_cannot_hold():
    scenario = load_scenario('reference_arm')
    motor = TensorMotor(scenario.motor, scenario.linkage.max_preload)
    agree = fuse_payload(0.0, None, None, 0.2)
    settings = ControllerSettings(margin=1.0, min_threshold=0.0)
    schedule = plan_schedule(scenario, settings.rule, step_plan(), 0.01, 0.3)
    x = INERTIA * 40.0 / R_KS
    # Ahead of the step, at rest: the schedule's setpoint (9 x / 8, the bound), not the
    # present load's (none).
    step = control_step(ControlState(settings, scenario, motor, agree, schedule=schedule,
                                     motor_position_m=9 * x / 8),
                        JointSample(1.8, 0.0, 0.0))
    assert step.setpoint_m == pytest.approx(9 * x / 8, rel=1e-9) and step.readiness.ready
    assert (step.level, step.message) == (OK, 'following the loads')
    # A spring with 2 mm of usable travel cannot hold it: ERROR from the readiness.
    small = scenario.with_overrides({'linkage.max_preload': 0.002, 'linkage.preload': 0.0})
    tight = control_step(ControlState(settings, small, motor, agree, schedule=schedule,
                                      motor_position_m=0.0),
                         JointSample(1.8, 0.0, 0.0))
    assert tight.level == ERROR and tight.message.startswith('refused: the planned motion')


def test_min_preload_errors_name_the_quantity():
    # The library names its own quantity (the command line maps it to its flag).
    with pytest.raises(ParameterError, match=r'^resolution = 1\.0 m is invalid; valid range: '
                                             r'\[1e-07, 0\.01\] m$'):
        min_preload(load_scenario('reference_arm'), resolution=1.0)


def test_linkage_watch_gives_a_contact_time_to_close_and_holds_what_it_found():
    scenario = load_scenario('reference_arm')
    k = scenario.linkage.structural_stiffness
    schedule = plan_schedule(scenario, PreloadRule(), step_plan(end=10.0, gap=(1.0, 1.5)),
                             0.01, 0.3)
    est = PayloadEstimator(scenario)
    watch = LinkageWatch()
    limits = WatchLimits(1.2, k, 1e-4)

    def sample(t, beta, effort, threshold=3.0):
        measured = JointSample(t, 0.0, 0.0, beta, effort)
        accel = estimation_accel(measured, threshold, schedule, limits)
        if accel is not None:
            est.add(0.0, 0.0, accel, beta, effort)
        return watch.examine(measured, threshold, schedule, limits)

    # Closed and within the margin: nothing to report.
    assert sample(0.5, 2.0 / k, 2.0) is None
    # Released (no plan points from 1.0 to 1.5 s): the linkage may open.
    assert sample(1.2, 0.05, 3.0) is None
    assert sample(1.49, 0.05, 3.0) is None
    # Still open 0.21 s after the last released sample (within the 0.3 s to close): not
    # reported.
    assert sample(1.7, 0.05, 3.0) is None
    # Open 0.4 s after: ERROR, and the overload held: 1.2 x 3 N·m until 2 s later.
    found = sample(1.9, 0.05, 3.0)
    assert found.level == ERROR and 'open out of contact' in found.message
    assert watch.overload == (pytest.approx(3.6), pytest.approx(3.9))
    assert watch.check[:2] == (ERROR, found.message) and watch.check[2] == pytest.approx(3.9)
    # A later WARN does not replace the ERROR within its 2 s; after them it does.
    assert sample(2.0, 2.6 / k, 2.6).level == WARN
    assert watch.check[0] == ERROR
    assert sample(2.95, 2.6 / k, 2.6).level == WARN
    assert watch.check[0] == ERROR and watch.overload[0] == pytest.approx(3.6)
    assert sample(4.0, 2.6 / k, 2.6).level == WARN
    assert watch.check[0] == WARN and watch.check[2] == pytest.approx(6.0)
    # The overload held is the largest within the hold; once it is over, the new one.
    assert watch.overload[0] == pytest.approx(3.6)
    assert sample(7.0, 2.6 / k, 2.6).level == WARN
    assert watch.overload == (pytest.approx(1.2 * 2.6), pytest.approx(9.0))
    # No threshold received: nothing to judge by.
    assert sample(7.5, 0.05, 3.0, threshold=None) is None
    # This plan is no approach: no sample went to the estimate.
    assert est.estimate().samples == 0


def test_linkage_watch_feeds_the_estimate_only_clearly_closed_approach_samples():
    scenario = load_scenario('reference_arm')
    k = scenario.linkage.structural_stiffness
    plan, points = approach_points()
    schedule = plan_schedule(scenario, PreloadRule(), points, 0.01, 0.3)
    est = PayloadEstimator(scenario)
    watch = LinkageWatch()
    limits = WatchLimits(1.0, k, 1e-4)
    t = 0.75   # in the acceleration (rest 0.5 s, accelerating 0.5 s): informative
    assert schedule.approach and schedule.unbroken_at(t) and schedule.accel_at(t) != 0.0

    def examine(effort):
        measured = JointSample(t, -0.5, 1.0, effort / k, effort)
        accel = estimation_accel(measured, 3.0, schedule, limits)
        if accel is not None:
            est.add(-0.5, 1.0, accel, effort / k, effort)
        return watch.examine(measured, 3.0, schedule, limits)

    # 98 % of the threshold: taken; 99 %: not (an open linkage caps the torque there).
    assert examine(2.94) is None
    assert est.estimate().samples == 1
    assert examine(2.97) is None
    assert est.estimate().samples == 1


def test_a_newly_planned_estimate_is_rounded_up_to_10_g():
    # 1.234 kg: the next 10 g up is 1.24 kg; 1.23 kg is on the grid and stays.
    assert plan_payload(fuse_payload(0.0, None, 1.234, 0.2), 0.0).planned_kg == 1.24
    assert plan_payload(fuse_payload(0.0, None, 1.23, 0.2), 0.0).planned_kg == 1.23
    assert plan_payload(fuse_payload(0.0, None, 1.2301, 0.2), 0.0).planned_kg == 1.24
    # Already planned for: kept as it is; the declared payload the largest: not rounded.
    assert plan_payload(fuse_payload(0.0, None, 1.234, 0.2), 1.234).planned_kg == 1.234
    assert plan_payload(fuse_payload(2.005, None, 1.0, 0.2), 0.0).planned_kg == 2.005
    rounded = plan_payload(fuse_payload(0.0, None, 1.234, 0.2), 0.0)
    assert rounded.level == WARN and 'estimate 1.234 kg' in rounded.message


def test_prediction_tables_cover_the_spring_and_the_locked_arm():
    scenario = load_scenario('reference_arm', {'linkage.preload': 0.0,
                                               'linkage.max_preload': 0.005})
    tables = prediction_tables(scenario)
    speeds = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
    # The free linkage over the preloads within the 5 mm of travel, the locked over two.
    assert tuple(tables[False].speeds) == speeds == tuple(tables[True].speeds)
    assert tuple(tables[False].preloads) == (0.0, 0.002, 0.005)
    assert tuple(tables[True].preloads) == (0.0, 0.002)
    # At a node, the simulated impact with that lock state (rel 1e-8: batch against single
    # run, a tenth of the integrator's rtol, as above).
    for locked, j in ((False, 2), (True, 1)):
        s = simulate(scenario.with_overrides({
            'linkage.locked': locked, 'impact.speed': 2.0, 'impact.duration': 0.03,
            'linkage.preload': tables[locked].preloads[j]})).summary
        assert tables[locked].hic36[4, j] == pytest.approx(s.hic36, rel=1e-8)
        assert tables[locked].peak_force[4, j] == pytest.approx(s.peak_force_n, rel=1e-8)
    # The locked arm is stiffer: a harder impact than the free linkage at no preload.
    assert np.all(tables[True].hic36[:, 0] > tables[False].hic36[:, 0])


def test_summarize_reports_every_finding_the_worst_first():
    found = [(OK, ''), (WARN, 'a'), (ERROR, 'b'), (OK, 'quiet'), (WARN, 'c'), (ERROR, '')]
    assert summarize(found, 'fine') == (ERROR, 'b; a; c')
    assert summarize([(OK, ''), (OK, 'x')], 'fine') == (OK, 'fine')
