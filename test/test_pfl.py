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
ISO/TS 15066 limits, verdicts and the energy model; the Prasad–Mertz AIS curve.

Every expectation is worked by hand from the standard's numbers (written here, not read
from the shipped file) or the curve's published form; the code under test computes none.
"""

import copy
from decimal import Decimal, getcontext
import json
import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import pytest
from safe_linkage.core.errors import LimitsError, ParameterError, ScenarioError
from safe_linkage.core.pfl import (assess, energy_model, limits_from_dict, load_limits,
                                   PFL_FIELDS, region_for)
from safe_linkage.core.risk import ais3_risk
from safe_linkage.core.scenario import load_scenario
from support import safe_linkage as run
import yaml

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'iso_ts_15066.yaml'

# ISO/TS 15066:2016 Table A.2 (force [N]; pressure of each area [N/cm²]) and Table A.3
# (k [N/mm], m_H [kg]), as the copy of the tables and the second sources give them
# (docs/pfl.md); the hand's non-dominant areas from the reading note of the standard.
STANDARD = {
    'skull_forehead': (130, 150, 4.4, False, {'middle_of_forehead': 130, 'temple': 110}),
    'face': (65, 75, 4.4, False, {'masticatory_muscle': 110}),
    'neck': (150, 50, 1.2, True, {'neck_muscle': 140, 'seventh_neck_muscle': 210}),
    'back_shoulders': (210, 35, 40, True, {'shoulder_joint': 160,
                                           'fifth_lumbar_vertebra': 210}),
    'chest': (140, 25, 40, True, {'sternum': 120, 'pectoral_muscle': 170}),
    'abdomen': (110, 10, 40, True, {'abdominal_muscle': 140}),
    'pelvis': (180, 25, 40, True, {'pelvic_bone': 210}),
    'upper_arms': (150, 30, 3, True, {'deltoid_muscle': 190, 'humerus': 220}),
    'lower_arms': (160, 40, 2, True, {'radial_bone': 190, 'forearm_muscle': 180,
                                      'arm_nerve': 180}),
    'hands_fingers': (140, 75, 0.6, True, {
        'forefinger_pad_dominant': 300, 'forefinger_pad_non_dominant': 270,
        'forefinger_end_joint_dominant': 280, 'forefinger_end_joint_non_dominant': 220,
        'thenar_eminence': 200, 'palm_dominant': 260, 'palm_non_dominant': 260,
        'back_of_hand_dominant': 200, 'back_of_hand_non_dominant': 190}),
    'thighs_knees': (220, 50, 75, True, {'thigh_muscle': 250, 'kneecap': 220}),
    'lower_legs': (130, 60, 75, True, {'middle_of_shin': 220, 'calf_muscle': 210}),
}


# -- the limits file -----------------------------------------------------------------------

def test_the_shipped_file_holds_the_standards_values():
    limits = load_limits()
    assert limits.default_region == 'skull_forehead'
    assert [r.key for r in limits.regions] == list(STANDARD)
    for region in limits.regions:
        force, k, mass, transient, areas = STANDARD[region.key]
        assert region.force_limit_n == force
        assert region.spring_constant_npm == k * 1e3       # N/mm -> N/m
        assert region.effective_mass_kg == mass
        assert region.transient_permissible is transient
        # Table A.2's footnote: transient = 2 x quasi-static; none for skull, face.
        assert region.transient_factor == (2.0 if transient else None)
        assert {a.key: a.pressure_limit_pa for a in region.areas} == {
            key: p * 1e4 for key, p in areas.items()}      # N/cm² -> Pa
        assert region.source


def test_the_file_round_trips(tmp_path):
    limits = load_limits()
    path = tmp_path / 'site.yaml'
    path.write_text(yaml.safe_dump(limits.to_dict(), allow_unicode=True, sort_keys=False),
                    encoding='utf-8')
    again = load_limits(str(path))
    assert again.to_dict() == limits.to_dict()
    assert [(r.key, r.areas, r.force_limit_n, r.spring_constant_npm, r.effective_mass_kg,
             r.transient_factor) for r in again.regions] == [
        (r.key, r.areas, r.force_limit_n, r.spring_constant_npm, r.effective_mass_kg,
         r.transient_factor) for r in limits.regions]
    assert again.region('face').limits_file == str(path)


def _data():
    return yaml.safe_load(CONFIG.read_text(encoding='utf-8'))


def _set(data, dotted, value):
    node = data
    *path, last = dotted.split('.')
    for key in path:
        node = node[key]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return data


DELETE = object()


@pytest.mark.parametrize('field, value, unit, valid', [
    ('regions.face.force_limit_n', -65, 'N', '(0, 10000] N'),
    ('regions.face.force_limit_n', float('nan'), 'N', '(0, 10000] N'),
    ('regions.face.force_limit_n', 'sixty-five', 'N', '(0, 10000] N'),
    ('regions.face.force_limit_n', True, 'N', '(0, 10000] N'),
    ('regions.skull_forehead.spring_constant_n_per_mm', 150000, 'N/mm', '(0, 10000] N/mm'),
    ('regions.neck.effective_mass_kg', 0, 'kg', '(0, 1000] kg'),
    ('regions.chest.areas.sternum.pressure_limit_n_per_cm2', 1.2e6, 'N/cm²',
     '(0, 10000] N/cm²'),
    ('transient_factor', 0.5, '', '[1, 10]'),
])
def test_a_bad_value_is_refused_naming_field_unit_value_and_range(field, value, unit, valid):
    data = _set(copy.deepcopy(_data()), field, value)
    with pytest.raises(ParameterError) as caught:
        limits_from_dict(data, 'site.yaml')
    text = str(caught.value)
    assert caught.value.quantity == field and caught.value.unit == unit
    assert text.startswith(f'{field} = {value!r}') and f'valid range: {valid}' in text
    assert 'in site.yaml' in text and '\n' not in text


@pytest.mark.parametrize('field, value, words', [
    ('regions.face.transient', 'sometimes', "'permitted' or 'not permissible'"),
    ('regions.face.transient_factor', 2.0, 'not permissible for transient contact'),
    ('default_region', 'nose', "'skull_forehead'"),
])
def test_a_bad_choice_is_refused(field, value, words):
    with pytest.raises(ParameterError, match=words):
        limits_from_dict(_set(copy.deepcopy(_data()), field, value), 'site.yaml')


@pytest.mark.parametrize('field, value, words', [
    ('regions.face.colour', 'red', "unknown key regions.face.'colour'"),
    ('regions.face.areas', DELETE, 'regions.face lacks areas'),
    ('regions.face.areas', {}, 'regions.face.areas is empty'),
    ('regions.face.areas.masticatory_muscle', {'name': 'x'},
     'lacks pressure_limit_n_per_cm2'),
    ('regions', {}, 'regions is empty'),
    ('regions.Face', {}, "region 'Face' is not a name"),
    ('regions.face', [1, 2], 'regions.face must be a mapping'),
])
def test_a_malformed_file_is_refused(field, value, words):
    with pytest.raises(LimitsError, match=words.replace('.', r'\.').replace('(', r'\(')):
        limits_from_dict(_set(copy.deepcopy(_data()), field, value), 'site.yaml')


def test_a_site_file_on_the_command_line_gets_one_error_line(tmp_path):
    bad = _set(_data(), 'regions.face.force_limit_n', -65)
    path = tmp_path / 'site.yaml'
    path.write_text(yaml.safe_dump(bad), encoding='utf-8')
    done = run('simulate', '--duration', '0.01', '--limits', str(path), '--region', 'face')
    assert done.returncode == 2 and done.stdout == ''
    assert done.stderr == (f'error: regions.face.force_limit_n = -65 N is invalid; valid '
                           f'range: (0, 10000] N (in {path})\n')
    done = run('simulate', '--duration', '0.01', '--region', 'nose')
    assert done.returncode == 2 and done.stderr.startswith("error: --region = 'nose'")
    assert len(done.stderr.splitlines()) == 1


def test_a_site_file_changes_the_verdict(tmp_path):
    # A site that allows only 50 N on the forehead: the same impact is judged by it.
    data = _set(_data(), 'regions.skull_forehead.force_limit_n', 50)
    path = tmp_path / 'site.yaml'
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    region = region_for('skull_forehead', str(path))
    assert region.force_limit_n == 50 and region.limits_file == str(path)
    assert assess(60.0, region, 4e-4).force_ratio == pytest.approx(60 / 50, rel=1e-15)


def test_the_limits_file_is_not_taken_for_a_scenario():
    with pytest.raises(ScenarioError, match='not a scenario; give it with --limits'):
        load_scenario('iso_ts_15066')
    with pytest.raises(ScenarioError) as caught:
        load_scenario('no_such_arm')
    assert 'reference_arm, testbed (' in str(caught.value)  # not listed as a scenario


# -- the assessment ------------------------------------------------------------------------

def test_a_head_impact_is_transient_and_not_permissible_and_never_given_2x():
    skull = region_for('skull_forehead')
    # 200 N: over the quasi-static 130 N, under a 2 x 130 = 260 N the head does not get.
    a = assess(200.0, skull, 4e-4)
    assert a.contact == 'transient' and a.transient_permissible is False
    assert a.verdict == 'not permissible' and a.within_limits is False
    assert a.limits_basis == 'quasi-static' and a.force_limit_n == 130.0
    assert a.transient_force_limit_n is None
    assert 'not permissible' in a.transient_rule and 'no transient values' in a.transient_rule
    assert 'no 2×' in a.reason and 'over them' in a.reason
    # Within the quasi-static values: still not permissible, and it says how it compares.
    b = assess(100.0, skull, 4e-4)
    assert b.verdict == 'not permissible' and b.within_limits is True
    assert 'within them' in b.reason
    json.dumps(a.to_dict(), allow_nan=False)
    assert list(a.to_dict()) == list(PFL_FIELDS)


def test_force_pressure_and_energy_against_hand_worked_figures():
    skull = region_for('skull_forehead')      # temple, 110 N/cm², the lowest area
    a = assess(100.0, skull, 4e-4)
    # Pressure 100 N / 4 cm² = 25 N/cm² = 2.5e5 Pa; against 110 N/cm² = 1.1e6 Pa.
    assert a.area == 'temple'
    assert a.peak_pressure_pa == pytest.approx(2.5e5, rel=1e-15)
    assert a.pressure_ratio == pytest.approx(25 / 110, rel=1e-15)
    assert a.force_ratio == pytest.approx(100 / 130, rel=1e-15)
    # E = F²/(2k) = 100² / (2 x 150e3) = 1/30 J; the limit 130² / 3e5 = 0.056333 J (the
    # force governs: 110 N/cm² x 4 cm² = 440 N > 130 N).
    assert a.energy_j == pytest.approx(1 / 30, rel=1e-15)
    assert a.energy_limit_j == pytest.approx(16900 / 3e5, rel=1e-15)
    forehead = region_for('skull_forehead', area='middle_of_forehead')
    assert assess(100.0, forehead, 4e-4).pressure_limit_pa == 1.3e6


def test_a_region_that_permits_transient_contact_gets_twice_its_limits():
    chest = region_for('chest')                # 140 N; sternum 120 N/cm², the lowest
    a = assess(200.0, chest, 4e-4)             # over 140 N, within 2 x 140 = 280 N
    assert a.verdict == 'within limits' and a.within_limits is True
    assert a.limits_basis == 'transient' and a.force_limit_n == 280.0
    assert a.pressure_limit_pa == 240e4
    assert assess(300.0, chest, 4e-4).verdict == 'exceeds limits'
    # Clamped, the same 200 N is over the quasi-static 140 N.
    assert assess(200.0, chest, 4e-4, contact='quasi-static').verdict == 'exceeds limits'
    # Over 1 cm² the pressure governs: 250 N/cm² > 240 N/cm² though 250 N < 280 N.
    c = assess(250.0, chest, 1e-4)
    assert c.verdict == 'exceeds limits'
    assert c.force_ratio == pytest.approx(250 / 280, rel=1e-15)
    assert c.pressure_ratio == pytest.approx(250 / 240, rel=1e-15)
    assert 'pressure' in c.reason and 'force' not in c.reason.split('(')[1]


def test_no_measured_force_is_not_assessed_and_stays_strict_json():
    for missing in (None, math.nan):
        a = assess(missing, region_for('face'), 4e-4)
        assert a.verdict == 'not assessed' and a.within_limits is None
        out = a.to_dict()
        assert out['force_ratio'] is None and out['peak_force_n'] is None
        json.dumps(out, allow_nan=False)
        assert dict(a.key_values())['pfl.force_ratio'] == ''


# -- the energy model (Annex A.3) ----------------------------------------------------------

def test_the_energy_model_against_the_hand_worked_case():
    # m_R = M/2 + m_L = 20/2 + 0 = 10 kg; mu = (1/4.4 + 1/10)^-1 = (0.227273 + 0.1)^-1
    # = 3.05556 kg (the 3.06 kg).
    # Skull: sqrt(mu k) = sqrt(3.05556 x 150000) = sqrt(458333) = 677.0 N·s/m;
    #        v = 130 / 677.0 = 0.1920 m/s (0.19).
    # Face:  sqrt(3.05556 x 75000) = sqrt(229167) = 478.7;  v = 65 / 478.7 = 0.1358 (0.14).
    skull = energy_model(region_for('skull_forehead'), 20.0, 0.0, 4e-4)
    face = energy_model(region_for('face'), 20.0, 0.0, 4e-4)
    assert skull.robot_mass_kg == 10.0
    assert skull.reduced_mass_kg == pytest.approx(3.05556, rel=2e-6)
    assert round(skull.max_speed_mps, 2) == 0.19 and round(face.max_speed_mps, 2) == 0.14
    assert skull.max_speed_mps == pytest.approx(130 / 677.0, rel=1e-4)   # 677.0 is rounded
    assert face.max_speed_mps == pytest.approx(65 / 478.7, rel=1e-4)
    assert skull.governing == face.governing == 'force'
    assert skull.limits_basis == 'quasi-static'     # no transient values for the head
    # E = ½ mu v² equals the limit energy F²/(2k) = 130² / 3e5.
    assert skull.energy_limit_j == pytest.approx(16900 / 3e5, rel=1e-12)


def test_the_energy_models_pressure_form_takes_the_smaller_contact_area():
    # Over 1 cm² of temple: p A = 110 N/cm² x 1 cm² = 110 N < 130 N: the pressure governs,
    # v = 110 / 677.0 = 0.1625 m/s.
    model = energy_model(region_for('skull_forehead'), 20.0, 0.0, 1e-4)
    assert model.governing == 'pressure'
    assert model.max_speed_mps == pytest.approx(110 / 677.0, rel=1e-4)
    assert model.force_speed_mps == pytest.approx(130 / 677.0, rel=1e-4)


def test_the_energy_model_of_a_region_with_transient_values():
    # Chest, m_R = 10 kg: mu = (1/40 + 1/10)^-1 = 8 kg; sqrt(8 x 25000) = 447.21;
    # transient 2 x 140 = 280 N: v = 0.6261 m/s; clamped, 140 N: 0.3130 m/s.
    chest = region_for('chest')
    assert energy_model(chest, 20.0, 0.0, 4e-4).max_speed_mps == pytest.approx(
        280 / 447.2136, rel=1e-6)
    assert energy_model(chest, 20.0, 0.0, 4e-4, contact='quasi-static').max_speed_mps == (
        pytest.approx(140 / 447.2136, rel=1e-6))


def test_the_reference_arm_masses_as_the_standard_defines_them():
    # M = m1 + m2 = 6 kg, m_L = 1 kg: m_R = 4 kg, mu = (1/4.4 + 1/4)^-1 = 2.0952 kg;
    # v = 130 / sqrt(2.0952 x 150000) = 130 / 560.61 = 0.2319 m/s.
    from safe_linkage.core.pfl import arm_masses

    arm = load_scenario('reference_arm', {'arm.payload': 1.0})
    assert arm_masses(arm) == (6.0, 1.0)
    model = energy_model(region_for('skull_forehead'), *arm_masses(arm), arm.cover.area)
    assert model.robot_mass_kg == 4.0
    assert model.max_speed_mps == pytest.approx(0.2319, abs=5e-5)


# -- the Prasad–Mertz AIS >= 3 curve -------------------------------------------------------

def _curve(hic):
    """Return the published form, 1 / (1 + exp(3.39 + 200/HIC - 0.00372 HIC)), in decimal."""
    getcontext().prec = 40
    h = Decimal(repr(hic))
    x = Decimal('3.39') + Decimal(200) / h - Decimal('0.00372') * h
    return float(1 / (1 + x.exp()))


@pytest.mark.parametrize('hic, by_hand', [
    # x = 3.39 + 0.2 - 3.72 = -0.13:   p = 1 / (1 + 0.87810) = 0.53245
    (1000.0, 0.53245),
    # x = 3.39 + 0.4 - 1.86 = 1.93:    p = 1 / (1 + 6.8895) = 0.12675
    (500.0, 0.12675),
    # x = 3.39 + 2 - 0.372 = 5.018:    p = 1 / (1 + 151.13) = 0.0065733
    (100.0, 0.0065733),
    # The paper's locked HIC36, 20.81: x = 3.39 + 9.61076 - 0.07741 = 12.92335,
    # p = exp(-12.92335) / (1 + ...) = 2.440e-6
    (20.81, 2.440e-6),
])
def test_the_ais_curve_at_hand_worked_points(hic, by_hand):
    assert ais3_risk(hic) == pytest.approx(by_hand, rel=5e-4)    # the hand's 4-5 digits
    assert ais3_risk(hic) == pytest.approx(_curve(hic), rel=1e-13)


def test_the_ais_curve_at_its_ends():
    assert ais3_risk(0.0) == 0.0
    assert ais3_risk(1e-3) == 0.0                 # exp(-2e5): below any double
    assert ais3_risk(5000.0) == pytest.approx(1.0, abs=1e-6)
    assert math.isnan(ais3_risk(math.nan))
    with pytest.raises(ParameterError, match=r'HIC = -1\.0'):
        ais3_risk(-1.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.01, 4000.0), st.floats(0.01, 4000.0))
def test_the_ais_curve_rises_with_hic(a, b):
    lo, hi = sorted((a, b))
    assert 0.0 <= ais3_risk(lo) <= ais3_risk(hi) <= 1.0
