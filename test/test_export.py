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

"""Written figures: the JSON and CSV forms of a value, and the keys the records write."""

import json
import math
from pathlib import Path

import pytest
from safe_linkage import names
from safe_linkage.analysis.records import ImpactAnalysis
from safe_linkage.core.export import export_value, json_text
from safe_linkage.core.impact import simulate
from safe_linkage.core.injury import ImpactFigures
from safe_linkage.core.scenario import load_scenario
from support import strict_json

# The keys of ``safe-linkage simulate --json``, in the order the command has always written
# them (the order of the summary's fields before the figures became one record), then the
# AIS risk and the ISO/TS 15066 assessment, added after them.
SIMULATE_KEYS = ['peak_force_n', 'peak_accel_mps2', 'hic36', 'hic36_t1_s', 'hic36_t2_s',
                 'hic15', 'hic15_t1_s', 'hic15_t2_s', 'max_linkage_angle_rad',
                 'contact_phases', 'first_impact_peak_force_n', 'first_impact_peak_accel_mps2',
                 'threshold_nm', 'preload_m', 'locked', 'contact_truncated',
                 'max_spring_compression_m', 'stop_reached', 'stop_time_s', 'stop_cause',
                 'ais3_risk', 'pfl']

# The keys of its ``pfl`` object, in the order docs/pfl.md lists them.
PFL_KEYS = ['region', 'region_name', 'area', 'area_name', 'limits_file', 'contact',
            'transient_permissible', 'transient_rule', 'limits_basis', 'peak_force_n',
            'force_limit_n', 'quasi_static_force_limit_n', 'transient_force_limit_n',
            'contact_area_m2', 'contact_area_source', 'peak_pressure_pa', 'pressure_limit_pa',
            'spring_constant_npm', 'energy_j', 'energy_limit_j', 'force_ratio',
            'pressure_ratio', 'energy_ratio', 'within_limits', 'verdict', 'reason']

# The keys of one impact of ``safe-linkage analyze --json``, in the order written so far.
ANALYZE_KEYS = ['index', 'start_s', 'end_s', 'duration_s', 'hic36', 'hic36_t1_s',
                'hic36_t2_s', 'hic15', 'hic15_t1_s', 'hic15_t2_s', 'peak_force_n',
                'peak_force_time_s', 'peak_accel_mps2', 'contacts', 'truncated',
                'impact_speed_mps', 'threshold_nm', 'preload_m', 'payload_kg', 'locked',
                'max_linkage_angle_rad', 'monitor', 'problems', 'peak_accel_g', 'ais3_risk',
                'pfl']


@pytest.mark.parametrize('value, json_value, cell', [
    (None, None, ''),
    (True, True, 'true'),
    (False, False, 'false'),
    (0.1, 0.1, '0.1'),
    (1e-300, 1e-300, '1e-300'),
    (math.nan, None, 'nan'),
    (math.inf, None, 'inf'),
    (-math.inf, None, '-inf'),
    (3, 3, '3'),
    ('free', 'free', 'free'),
    (Path('/a/b'), '/a/b', '/a/b'),
])
def test_a_value_has_one_json_form_and_one_cell_form(value, json_value, cell):
    assert export_value(value) == json_value
    assert export_value(value, text=True) == cell


def test_a_float_cell_reads_back_exactly():
    # repr is the shortest text that reads back to the same double.
    for x in (0.1 + 0.2, 1.0 / 3.0, 2.0 ** -1074, 1.7976931348623157e308):
        assert float(export_value(x, text=True)) == x


def test_json_form_converts_inside_a_dict_and_dumps_strictly():
    out = export_value({'hic36': math.nan, 'path': Path('x'), 'n': 2})
    assert out == {'hic36': None, 'path': 'x', 'n': 2}
    json.dumps(out, allow_nan=False)  # raises if a NaN or infinity were left


def test_json_text_is_strict_inside_lists_and_tuples_too():
    payload = {'impacts': [{'threshold_nm': math.inf, 'hic36': 1.5}], 'range': (-math.inf, 2.0),
               'nested': [[math.nan]]}
    text = json_text(payload)
    assert strict_json(text) == {'impacts': [{'threshold_nm': None, 'hic36': 1.5}],
                                 'range': [None, 2.0], 'nested': [[None]]}


@pytest.mark.parametrize('token', ['NaN', 'Infinity', '-Infinity'])
def test_the_tests_parser_refuses_what_rfc_8259_does_not_have(token):
    # Python's json reads these; a browser's JSON.parse and jq do not: the tests' parser
    # must refuse them, or a test reading the package's JSON could not catch one.
    assert json.loads(f'{{"x": {token}}}')['x'] != 0
    with pytest.raises(ValueError, match=token):
        strict_json(f'{{"x": {token}}}')


def test_the_simulation_summary_writes_its_keys_in_the_documented_order():
    summary = simulate(load_scenario('reference_arm', {'linkage.locked': True,
                                                       'impact.duration': 0.02})).summary
    out = summary.to_dict()
    assert list(out) == SIMULATE_KEYS
    assert list(out['pfl']) == PFL_KEYS
    json.dumps(out, allow_nan=False)  # strict: the head's missing transient limit is null
    assert out['pfl']['transient_force_limit_n'] is None
    # The embedded record and the summary's own attributes are the same figures.
    assert out['hic36'] == summary.figures.hic36 == summary.hic36
    assert out['peak_force_n'] == summary.figures.peak_force_n == summary.peak_force_n


def test_an_analysed_impact_writes_its_keys_in_the_documented_order():
    impact = ImpactAnalysis(
        index=1, start_s=1.0, end_s=1.01, duration_s=0.01,
        figures=ImpactFigures(None, 100.0, 2.0, 1.001, 1.004, 2.0, 1.001, 1.004),
        peak_force_time_s=None, contacts=1, truncated=False, impact_speed_mps=2.0,
        threshold_nm=math.inf, preload_m=None, payload_kg=1.0, locked=True,
        max_linkage_angle_rad=None)
    out = impact.to_dict()
    assert list(out) == ANALYZE_KEYS
    assert out['ais3_risk'] is None and out['pfl'] is None   # not judged: null
    judged = analyze_impact_judged()
    assert list(judged['pfl']) == PFL_KEYS
    json.dumps(judged, allow_nan=False)
    assert judged['pfl']['verdict'] == 'not assessed'   # found from the acceleration: no force
    assert out['peak_force_n'] is None and impact.peak_force_n is None
    assert out['threshold_nm'] is None  # inf has no JSON form
    assert out['hic15_t2_s'] == 1.004
    # g is standard gravity, 9.80665 m/s² by definition; one IEEE division, so exact.
    assert out['peak_accel_g'] == 100.0 / 9.80665


def analyze_impact_judged():
    """Return to_dict of an impact with its assessment, as analyze makes one."""
    from safe_linkage.core.pfl import region_for
    from safe_linkage.core.pfl_measured import measured_assessment
    judged = measured_assessment(None, 100.0, region_for())
    return ImpactAnalysis(
        index=1, start_s=1.0, end_s=1.01, duration_s=0.01,
        figures=ImpactFigures(None, 100.0, 2.0, 1.001, 1.004, 2.0, 1.001, 1.004),
        peak_force_time_s=None, contacts=1, truncated=False, impact_speed_mps=2.0,
        threshold_nm=math.inf, preload_m=None, payload_kg=1.0, locked=True,
        max_linkage_angle_rad=None, ais3_risk=judged.ais3_risk,
        pfl=judged.assessment).to_dict()


def test_a_private_name_is_spelled_out_under_its_node():
    assert names.private(names.PRELOAD_CONTROLLER, names.REQUIRED_THRESHOLD) == \
        'preload_controller/required_threshold'
    with pytest.raises(ValueError, match='not a private name'):
        names.private(names.ARM_SIM, names.JOINT_STATES)
