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

"""Scenario files, overrides and validation."""

import dataclasses

import pytest
from safe_linkage import load_scenario
from safe_linkage.core.errors import ParameterError, ScenarioError
from safe_linkage.core.scenario import field_catalogue, scenario_from_dict
import yaml


def test_reference_arm_is_table_2():
    s = load_scenario('reference_arm')
    assert (s.arm.m1, s.arm.m2, s.arm.l1, s.arm.l2) == (3.0, 3.0, 0.35, 0.35)
    assert (s.head.mass, s.head.neck_stiffness, s.head.neck_damping) == (3.25, 463.0, 20.8)
    assert s.head.skull_stiffness == 2.0e6
    assert (s.cover.thickness, s.cover.area) == (0.010, 4.0e-4)
    assert (s.linkage.spring_stiffness, s.linkage.radius) == (44.0e3, 0.028)
    assert (s.linkage.structural_stiffness, s.linkage.damping) == (7.4e4, 1.0)
    assert s.impact.speed == 2.0 and s.arm.plane == 'horizontal'


def test_testbed_is_table_5():
    s = load_scenario('testbed')
    assert (s.arm.m1, s.arm.m2, s.arm.l1, s.arm.l2) == (1.25, 0.75, 0.46, 0.26)
    assert (s.arm.proximal_mass, s.arm.proximal_mass_position) == (0.9, 0.41)
    assert (s.head.mass, s.head.neck_stiffness, s.head.neck_damping) == (3.25, 460.0, 11.6)
    assert s.cover.thickness == 0.012 and s.arm.plane == 'vertical'


def test_overrides_make_a_new_validated_frozen_scenario():
    base = load_scenario('reference_arm')
    changed = load_scenario('reference_arm',
                            overrides={'linkage.locked': True, 'impact.speed': 1.5})
    assert changed.linkage.locked and changed.impact.speed == 1.5
    assert not base.linkage.locked and base.impact.speed == 2.0
    assert base.with_overrides({'arm.payload': 1.0}).arm.payload == 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        base.arm.m1 = 4.0


@pytest.mark.parametrize('key, value, message', [
    ('arm.m1', -1.0, r'arm.m1 = -1.0 kg is invalid; valid range: \[0.05, 100\] kg'),
    ('arm.l2', 0.0, r'arm.l2 = 0.0 m is invalid; valid range: \[0.05, 3\] m'),
    ('head.mass', float('nan'), r'head.mass = nan kg is invalid; .*not a finite number'),
    ('linkage.preload', 0.07, r'linkage.preload = 0.07 m is invalid; valid range: \[0, 0.06\]'),
    ('linkage.preload', -0.001, r'linkage.preload = -0.001 m is invalid'),
    ('impact.speed', 'fast', r"impact.speed = 'fast' m/s is invalid; .*not a number"),
    ('linkage.locked', 1.0, r'linkage.locked = 1.0 is invalid; valid range: true or false'),
    ('arm.plane', 'diagonal', r"arm.plane = 'diagonal' is invalid"),
    ('arm.proximal_mass_position', 0.5, r'arm.proximal_mass_position = 0.5 m'),
])
def test_bad_values_name_quantity_unit_value_and_range(key, value, message):
    with pytest.raises(ParameterError, match=message):
        load_scenario('reference_arm', overrides={key: value})


@pytest.mark.parametrize('key', ['arm.mass', 'linkage', 'speed', 'impakt.speed'])
def test_unknown_override_keys_are_rejected(key):
    with pytest.raises(ScenarioError, match='unknown scenario key'):
        load_scenario('reference_arm', overrides={key: 1.0})


def test_unknown_key_in_a_file_is_rejected(tmp_path):
    path = tmp_path / 'x.yaml'
    data = load_scenario('reference_arm').to_dict()
    data['head']['weight'] = 3.0
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    with pytest.raises(ScenarioError, match=r"unknown scenario key head.'weight'"):
        load_scenario(str(path))


def test_a_file_round_trips_and_yaml_1_1_floats_are_numbers(tmp_path):
    path = tmp_path / 'mine.yaml'
    path.write_text('arm: {m1: 3, m2: 3, l1: 0.35, l2: 0.35}\n'
                    'head: {mass: 3.25, neck_stiffness: 463, neck_damping: 20.8,\n'
                    '       skull_stiffness: 2.0e6}\n'
                    'cover: {thickness: 0.01, area: 4.0e-4}\n'
                    'linkage: {preload: 0.02}\n'
                    'impact: {speed: 2}\n', encoding='utf-8')
    s = load_scenario(str(path))
    assert s.name == 'mine'
    assert s.head.skull_stiffness == 2.0e6 and isinstance(s.head.skull_stiffness, float)
    assert scenario_from_dict(s.to_dict()) == s


def test_missing_required_key_and_missing_file_are_clear(tmp_path):
    path = tmp_path / 'short.yaml'
    path.write_text('arm: {m1: 3, m2: 3, l1: 0.35}\n', encoding='utf-8')
    with pytest.raises(ScenarioError, match="section 'arm' lacks required keys l2"):
        load_scenario(str(path))
    with pytest.raises(ScenarioError, match='does not exist'):
        load_scenario(str(tmp_path / 'nope.yaml'))
    with pytest.raises(ScenarioError, match='unknown scenario .* known scenarios: .*'
                                            'reference_arm'):
        load_scenario('no_such_scenario')


def test_scenario_folder_from_the_environment(tmp_path, monkeypatch):
    data = load_scenario('reference_arm').to_dict()
    (tmp_path / 'other.yaml').write_text(yaml.safe_dump(data), encoding='utf-8')
    monkeypatch.setenv('SAFE_LINKAGE_CONFIG', str(tmp_path))
    assert load_scenario('other').arm.m1 == 3.0


def test_every_field_has_a_unit_entry_and_a_description():
    catalogue = field_catalogue()
    for key in ('arm.m1', 'arm.m2', 'arm.l1', 'arm.l2', 'arm.payload', 'head.mass',
                'head.neck_stiffness', 'head.neck_damping', 'head.skull_stiffness',
                'cover.thickness', 'cover.area', 'linkage.spring_stiffness', 'linkage.radius',
                'linkage.preload', 'linkage.structural_stiffness', 'linkage.damping',
                'linkage.locked', 'impact.speed', 'impact.duration'):
        assert key in catalogue
    assert all(doc for _, doc in catalogue.values())
