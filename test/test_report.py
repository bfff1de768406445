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


"""The one impact report's keys and text form (safe_linkage.core.report)."""

import math

import pytest
from safe_linkage.core.export import export_value
from safe_linkage.core.report import (FORMER_KEYS, from_text, IMPACT_KEYS, parse_key_values,
                                      to_text)
from test_export import ANALYZE_KEYS


def test_every_report_key_is_the_offline_analysis_key_with_its_unit_in_the_name():
    assert set(IMPACT_KEYS) <= set(ANALYZE_KEYS)
    suffix = {'s': '_s', 'N': '_n', 'm/s^2': '_mps2', 'm/s': '_mps', 'm': '_m', 'N*m': '_nm',
              'kg': '_kg'}
    for key, (unit, meaning) in IMPACT_KEYS.items():
        assert meaning
        if unit != '-':
            assert key.endswith(suffix[unit]), (key, unit)


@pytest.mark.parametrize('value', [0.1 + 0.2, -1.5e-300, math.inf, True, False, 3, 'x y'])
def test_a_value_reads_back_as_it_was_written(value):
    assert from_text(to_text(value)) == value
    assert to_text(value) == export_value(value, text=True)


def test_nan_and_nothing():
    assert math.isnan(from_text(to_text(math.nan)))
    assert to_text(None) == '' and from_text('') == ''


def test_a_report_recorded_with_the_former_keys_reads_under_the_new_ones():
    old = [('event', '2'), ('hic36', '10.5'), ('hic36_t1', '0.125'), ('hic36_t2', '0.135'),
           ('hic15_t1', '0.126'), ('hic15_t2', '0.13'), ('locked', 'false')]
    assert parse_key_values(old) == {'index': 2.0, 'hic36': 10.5, 'hic36_t1_s': 0.125,
                                     'hic36_t2_s': 0.135, 'hic15_t1_s': 0.126,
                                     'hic15_t2_s': 0.13, 'locked': False}
    # Both spellings: the new one is the figure.
    assert parse_key_values([('hic36_t1', '1'), ('hic36_t1_s', '2')]) == {'hic36_t1_s': 2.0}
    assert set(FORMER_KEYS.values()) <= set(IMPACT_KEYS)
