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

"""The testbed study's physics against independent answers: swing losses, timing, cases."""

import math

import pytest
from safe_linkage import load_scenario, simulate
from safe_linkage.core.errors import ParameterError
from safe_linkage.studies import testbed as tb
from safe_linkage.studies.paper_studies import FULL, QUICK
from safe_linkage.studies.pendulum import pendulum_impact_speed, SwingLosses
from scipy.integrate import solve_ivp

G = 9.80665
M1, M2, L1, L2, LP = 1.25, 0.75, 0.46, 0.26, 0.41


def rods(m_p):
    """Inertia [kg m²], first moment [kg m] and mass of the straight testbed about its pivot."""
    inertia = M1 * L1 ** 2 / 3 + m_p * LP ** 2 + M2 * (L1 ** 2 + L1 * L2 + L2 ** 2 / 3)
    moment = M1 * L1 / 2 + m_p * LP + M2 * (L1 + L2 / 2)
    return inertia, moment, M1 + M2 + m_p


def swing_with_losses(m_p, losses, angle=math.radians(26.0)):
    """Return the speed of the pendulum swung from rest, its pivot friction from its reaction."""
    inertia, moment, mass = rods(m_p)
    length = L1 + L2
    drag = 0.5 * losses.air_density * losses.drag_coefficient * losses.drag_width \
        * length ** 4 / 4

    def rhs(_, y):
        phi, w = y
        gravity = -G * moment * math.sin(phi)
        # Pivot reaction M a_cm - M g, with a_cm = r_c w² towards the pivot and r_c w' along
        # the swing (w' of gravity alone: the losses' share of it is a thousandth).
        normal = moment * w * w + mass * G * math.cos(phi)
        tangential = moment * gravity / inertia + mass * G * math.sin(phi)
        friction = losses.bearing_friction * 0.5 * losses.bearing_bore * math.hypot(
            normal, tangential)
        # Friction and drag oppose the motion.
        return (w, (gravity - math.copysign(friction + drag * w * w, w)) / inertia)

    def bottom(_, y):
        return y[0]
    bottom.terminal = True
    done = solve_ivp(rhs, (0.0, 5.0), (angle, -1e-12), events=bottom, rtol=1e-11,
                     atol=1e-13, max_step=1e-3)
    return abs(done.y_events[0][0][1]) * length


@pytest.mark.parametrize('m_p', [0.0, 2.7])
@pytest.mark.parametrize('losses', [tb.BALL_BEARING_LOSSES, tb.PLAIN_BEARING_LOSSES])
def test_the_lossy_swing_is_the_integrated_pendulum(m_p, losses):
    s = load_scenario('testbed', {'arm.proximal_mass': m_p})
    closed = pendulum_impact_speed(s, losses=losses)
    integrated = swing_with_losses(m_p, losses)
    lossless = pendulum_impact_speed(s)
    # The closed form takes the lossless swing's loads and bounds the pivot's reaction by
    # the sum of its parts, so it loses at least as much: at or below the integrated swing,
    # by no more than a tenth of the loss itself.
    assert closed <= integrated + 1e-12
    assert integrated - closed <= 0.1 * (lossless - integrated) + 1e-9
    # Either pivot and arm take under 1 % of the speed (0.3-0.6 %).
    assert 0.0 < lossless - closed < 0.01 * lossless


def test_no_losses_is_the_frictionless_swing():
    s = load_scenario('testbed', {'arm.proximal_mass': 0.9})
    inertia, moment, _ = rods(0.9)
    omega = math.sqrt(2 * G * (1 - math.cos(math.radians(26))) * moment / inertia)
    assert pendulum_impact_speed(s, losses=SwingLosses()) == pytest.approx(
        omega * (L1 + L2), rel=1e-12)


def test_bad_losses_name_the_quantity():
    with pytest.raises(ParameterError, match='bearing_friction'):
        SwingLosses(bearing_friction=-0.1)


@pytest.mark.parametrize('m_p', [0.0, 2.7])
def test_structural_quarter_period_is_the_distal_side_on_the_structural_spring(m_p):
    s = load_scenario('testbed', {'arm.proximal_mass': m_p, 'linkage.locked': True})
    # The distal rod about the linkage, with the rest of the arm free to turn about the
    # base: m22 - m12² / m11 at beta = 0.
    m22 = M2 * L2 ** 2 / 3
    m12 = m22 + L1 * M2 * L2 / 2
    m11 = rods(m_p)[0]
    expected = 0.5 * math.pi * math.sqrt((m22 - m12 ** 2 / m11) / 7.4e4)
    assert tb.structural_quarter_period(s) == pytest.approx(expected, rel=1e-12)


def test_every_variant_case_states_its_scenario_and_its_option():
    testbed = load_scenario('testbed')
    records, options = tb.plans(testbed, FULL)
    cases = records.cases + options.cases
    seen = set()
    for case in cases:
        key = case.series.split(':')[0]
        seen.add(key)
        # Every row states the same keys, and they rebuild its scenario.
        assert set(case.overrides) == set(tb.TESTBED_KEYS)
        assert testbed.with_overrides(case.overrides) == case.scenario
        s = case.scenario
        if key in ('face-solid', 'combined', 'combined-one-face'):
            assert s.head.skull_stiffness == tb.SOLID_FACE
        if 'rubber' in case.series and key in ('rubber-bonded', 'combined', 'combined-skull'):
            assert (s.cover.material, s.cover.bonded_faces) == ('elastomer', 'both')
            assert (s.cover.elastomer_modulus, s.cover.elastomer_k) == tb.LINDLEY[60]
        if 'rubber' in case.series and key == 'model':
            assert (s.cover.material, s.cover.bonded_faces) == ('elastomer', 'none')
            assert s.cover.elastomer_modulus == 3.0e6
        if key == 'mass-decoupled':
            # No extra mass in the impact, but the swing's speed with it.
            m_p = float(case.series.split('m_p = ')[1].split(' kg')[0])
            assert s.arm.proximal_mass == 0.0 and m_p > 0.0
            assert s.impact.speed == pytest.approx(pendulum_impact_speed(
                testbed.with_overrides({'arm.proximal_mass': m_p})), rel=1e-12)
    # Every variant that runs is there; a sensor alone records the model's runs.
    assert seen == {v.key for v in tb.VARIANTS if v.effect != 'sensor'}
    quick = tb.plans(testbed, QUICK)
    assert {c.series.split(':')[0] for p in quick for c in p.cases} == {
        v.key for v in tb.VARIANTS if v.effect != 'sensor' and v.role != 'band'}


def test_a_stiff_contact_peaks_before_the_locked_structure_passes_the_load_on():
    # The bonded rubber on a solid face: the first peak comes before a quarter period of the
    # distal side on the structural spring, so the lock cannot change it (within 2 %),
    # while the model's unconfined rubber on the skull peaks later and the lock shows.
    base = load_scenario('testbed', {'impact.speed': 1.5, 'impact.duration': 0.01})
    stiff = {**tb.rubber_cover(60, 'both'), 'head.skull_stiffness': tb.SOLID_FACE}
    soft = dict(tb.RUBBER_MODEL)
    quarter = tb.structural_quarter_period(base.with_overrides({'linkage.locked': True}))
    for cover, same in ((stiff, True), (soft, False)):
        locked = simulate(base.with_overrides({**cover, 'linkage.locked': True}))
        free = simulate(base.with_overrides({**cover, 'linkage.preload': 0.001}))
        first = locked.phases[0]
        ratio = free.summary.first_impact_peak_accel_mps2 / \
            locked.summary.first_impact_peak_accel_mps2
        if same:
            assert first.peak_force_time_s < quarter
            assert ratio == pytest.approx(1.0, abs=0.02)
        else:
            assert first.peak_force_time_s > 2 * quarter
            assert ratio < 0.8


def test_summarise_spans_the_preloads_and_fills_uncovered_cases_from_the_model():
    def row(variant, cover, m_p, locked, preload, peak, rebounds=0, later=0.0, second=None):
        return {'variant': variant, 'cover': cover, 'm_p [kg]': m_p,
                'linkage.locked [-]': locked, 'linkage.preload [m]': preload,
                'first_peak [m/s^2]': peak, 'first_peak_reduction [%]': None,
                'rebounds [-]': rebounds, 'largest_rebound [m/s^2]': later,
                'second_peak_time [s]': second, 'impact.speed [m/s]': 1.5}
    rows = [row('model', 'foam', 0.0, True, 0.0, 100.0),
            row('model', 'foam', 0.0, False, 0.001, 50.0, 1, 20.0, 0.040),
            row('model', 'foam', 0.0, False, 0.007, 75.0, 1, 30.0, 0.030),
            row('model', 'rubber', 0.0, True, 0.0, 200.0, 2, 300.0),
            row('model', 'rubber', 0.0, False, 0.001, 190.0),
            row('model', 'rubber', 0.0, False, 0.007, 196.0),
            row('soft', 'rubber', 0.0, True, 0.0, 100.0),
            row('soft', 'rubber', 0.0, False, 0.001, 60.0),
            row('soft', 'rubber', 0.0, False, 0.007, 80.0)]
    for r in rows:
        lock = next(x for x in rows if x['variant'] == r['variant'] and x['cover'] == r['cover']
                    and x['linkage.locked [-]'])
        r['first_peak_reduction [%]'] = 100 * (1 - r['first_peak [m/s^2]']
                                               / lock['first_peak [m/s^2]'])
    out = tb.summarise(rows)
    assert out['model']['foam'][0.0] == pytest.approx((25.0, 50.0))
    assert out['model']['rubber'][0.0] == pytest.approx((2.0, 5.0))
    # The first peak rises by half from 1 to 7 mm; the second peak comes 10 ms earlier.
    rise, t_lo, t_hi, x_lo, x_hi, n = out['model']['foam_trend'][0.0]
    assert (rise, t_lo - t_hi, x_lo, x_hi, n) == pytest.approx((50.0, 0.010, 0.001, 0.007, 2))
    assert out['model']['rubber_locked_rebounds'][0.0] == pytest.approx((2, 1.5))
    assert out['model']['foam_free_rebound'][0.0] == pytest.approx(0.4)
    # 'soft' runs the rubber only: its foam is the model's.
    assert out['soft']['own'] == ['rubber']
    assert out['soft']['rubber'][0.0] == pytest.approx((20.0, 40.0))
    assert out['soft']['foam'][0.0] == out['model']['foam'][0.0]
    assert tb.points((20.0, 40.0), 39.0) == pytest.approx((-19.0, 1.0))
