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
Simulated impacts judged by ISO/TS 15066: verdicts, the permissible speed, the commands.

The permissible speed is checked by independent simulate() runs just under and just over
it, and, where the model is made to meet the standard's own assumptions, against the
closed form of its energy model.
"""

import math

import pytest
from safe_linkage import load_scenario, simulate
from safe_linkage.core.pfl import region_for
from safe_linkage.studies.safe_speed import pfl_safe_speeds
from support import safe_linkage as run, strict_json

SKULL_FORCE = 130.0   # ISO/TS 15066 Table A.2, skull and forehead [N]
CHEST_FORCE = 140.0   # chest [N]; transient contact 2 x 140 = 280 N


def test_under_the_standards_assumptions_the_search_meets_the_closed_form():
    # The standard's body model: the head a free mass of m_H = 4.4 kg (no neck), met through
    # the region's linear spring k = 150 N/mm (no foam: the skull spring is k). The arm
    # locked and made stiff (1e6 N·m/rad), so its tip is one mass: for uniform rods about
    # the base, J / L² = (m1 l1²/3 + m2 (l1² + l1 l2 + l2²/3) + m_L L²) / L²
    #   = (0.1225 + 3 x 0.285833 + 0.49) / 0.49 = 3.0 kg with a 1 kg payload.
    # Two masses on a linear spring: F_max = v sqrt(mu k), mu = (1/4.4 + 1/3)^-1 = 1.78378 kg,
    # so F_max = 130 N at v = 130 / sqrt(1.78378 x 150000) = 130 / 517.27 = 0.25132 m/s.
    scenario = load_scenario('reference_arm', {
        'cover.thickness': 0.0, 'head.skull_stiffness': 150e3, 'head.mass': 4.4,
        'head.neck_stiffness': 0.0, 'head.neck_damping': 0.0, 'linkage.locked': True,
        'linkage.structural_stiffness': 1e6, 'linkage.damping': 0.0, 'arm.payload': 1.0,
        'impact.duration': 0.02})
    (found,) = pfl_safe_speeds([(scenario, region_for('skull_forehead'))], tolerance=1e-4)
    # The bound, 1e-3 of the speed: the bracket is 1e-4 m/s (4e-4 of it); the linkage's
    # spring, 1e6 / 0.35² = 8.2e6 N/m at the tip, 55 times k, and the arm's turn in the
    # 11 ms contact soften the contact by a few 1e-4 (3.4e-4 measured).
    assert found.speed_mps == pytest.approx(0.25132, rel=1e-3)
    assert found.upper_speed_mps - found.speed_mps <= 1e-4
    assert found.summary.peak_force_n <= SKULL_FORCE < found.upper_summary.peak_force_n


@pytest.mark.parametrize('region, limit, within, over', [
    ('skull_forehead', SKULL_FORCE, 'not permissible', 'not permissible'),
    ('chest', 2 * CHEST_FORCE, 'within limits', 'exceeds limits'),
])
def test_the_verdict_just_under_and_just_over_the_found_speed(region, limit, within, over):
    base = load_scenario('reference_arm', {'arm.payload': 1.0, 'impact.duration': 0.05,
                                           'linkage.locked': True})
    (found,) = pfl_safe_speeds([(base, region_for(region))], tolerance=0.005)
    below = simulate(base.with_overrides({'impact.speed': found.speed_mps}), region=region)
    above = simulate(base.with_overrides({'impact.speed': found.upper_speed_mps}),
                     region=region)
    # The standard's force limit, written above; the pressure over 4 cm² is far from its
    # limit at these forces (130 N / 4 cm² = 32.5 N/cm² against 110 N/cm²).
    assert below.summary.peak_force_n <= limit < above.summary.peak_force_n
    assert below.summary.pfl.within_limits is True and above.summary.pfl.within_limits is False
    assert (below.summary.pfl.verdict, above.summary.pfl.verdict) == (within, over)
    assert found.upper_speed_mps - found.speed_mps <= 0.005


def test_a_head_impact_reports_its_transient_rule():
    done = run('simulate', '--duration', '0.03', '--impact-speed', '0.5')
    assert done.returncode == 0, done.stderr
    text = done.stdout
    assert ('ISO/TS 15066, skull and forehead (temple), transient contact: not permissible'
            in text)
    assert 'no 2×' in text and 'p(AIS>=3) from HIC36' in text
    done = run('simulate', '--duration', '0.03', '--impact-speed', '0.5', '--json')
    pfl = strict_json(done.stdout)['pfl']
    assert pfl['transient_permissible'] is False and pfl['transient_force_limit_n'] is None
    assert pfl['transient_rule'].startswith('no transient values: transient contact')
    assert pfl['limits_basis'] == 'quasi-static' and pfl['force_limit_n'] == SKULL_FORCE
    # A region with transient values reports its 2 x instead.
    chest = strict_json(run('simulate', '--duration', '0.03', '--impact-speed', '0.5',
                            '--region', 'chest', '--json').stdout)['pfl']
    assert chest['transient_force_limit_n'] == 2 * CHEST_FORCE == chest['force_limit_n']


def test_the_ais_risk_is_the_curve_at_the_runs_hic36():
    result = simulate(load_scenario('reference_arm', {'linkage.locked': True,
                                                      'impact.duration': 0.02}))
    hic = result.summary.hic36
    assert result.summary.ais3_risk == pytest.approx(
        1.0 / (1.0 + math.exp(3.39 + 200.0 / hic - 0.00372 * hic)), rel=1e-12)


def test_safe_speed_pfl_as_a_user_runs_it():
    done = run('safe-speed', '--criterion', 'pfl', '--region', 'skull_forehead', '--payload',
               '1', '--duration', '0.05', '--tolerance', '0.005', '--json')
    assert done.returncode == 0, done.stderr
    out = strict_json(done.stdout)
    assert out['region'] == 'skull_forehead' and out['transient_permissible'] is False
    # The energy model: m_R = 6/2 + 1 = 4 kg, mu = 2.0952 kg, v = 130 / 560.61 = 0.2319 m/s.
    assert out['energy_model']['robot_mass_kg'] == 4.0
    assert out['energy_model']['max_speed_mps'] == pytest.approx(0.2319, abs=5e-5)
    assert out['free']['preload_source'] == 'planned'
    checks = 0
    for label, extra in (('locked', ['--locked']),
                         ('free', ['--preload', repr(out['free']['preload_m'])])):
        for key, inside in (('safe_speed_mps', True), ('upper_speed_mps', False)):
            again = run('simulate', '--payload', '1', '--duration', '0.05', *extra,
                        '--impact-speed', repr(out[label][key]), '--json')
            pfl = strict_json(again.stdout)['pfl']
            assert pfl['within_limits'] is inside, (label, key)
            assert pfl['verdict'] == 'not permissible'
            checks += 1
    assert checks == 4
    text = run('safe-speed', '--criterion', 'pfl', '--payload', '1', '--duration', '0.05',
               '--tolerance', '0.005')
    assert text.returncode == 0, text.stderr
    assert 'transient contact not permissible' in text.stdout
    assert 'v_rel,max = 0.2319 m/s' in text.stdout and 'why they differ' in text.stdout


@pytest.mark.parametrize('args, words', [
    (['--criterion', 'pfl', '--limit', '100'], '--limit is for hic36 and peak-force'),
    (['--criterion', 'pfl', '--locked'], 'searches both the locked and the free linkage'),
    (['--region', 'face'], '--region applies to --criterion pfl only'),
])
def test_safe_speed_pfl_refuses_what_it_does_not_take(args, words):
    done = run('safe-speed', *args)
    assert done.returncode == 2 and words in done.stderr
    assert len(done.stderr.splitlines()) == 1


@pytest.mark.parametrize('option', [['--region', 'face'], ['--tolerance', '0.01'],
                                    ['--workers', '2']])
def test_min_preload_refuses_the_pfl_options_without_the_criterion(option):
    done = run('min-preload', *option)
    assert done.returncode == 2
    assert done.stderr == f'error: {option[0]} applies to --criterion pfl only\n'


def test_min_preload_with_the_pfl_criterion():
    done = run('min-preload', '--payload', '1', '--impact-speed', '0.7', '--duration', '0.05',
               '--criterion', 'pfl', '--tolerance', '0.01', '--workers', '1', '--json')
    assert done.returncode == 0, done.stderr
    out = strict_json(done.stdout)
    pfl = out['pfl']
    assert pfl['region'] == 'skull_forehead'
    for label in ('this_preload', 'no_preload', 'locked'):
        entry = pfl[label]
        assert entry['verdict'] == 'not permissible'
        assert entry['permissible_speed_mps'] < entry['permissible_upper_speed_mps']
    # The figures at the impact speed are those of simulate() with the same linkage.
    alone = simulate(load_scenario('reference_arm', {
        'arm.payload': 1.0, 'impact.duration': 0.05, 'impact.speed': 0.7,
        'linkage.preload': out['preload_m'], 'linkage.locked': False}))
    assert pfl['this_preload']['force_ratio'] == pytest.approx(
        alone.summary.peak_force_n / SKULL_FORCE, rel=1e-9)
