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
Fuzzing the command line: any value for any scenario key ends in a result or one error line.

Values are drawn across and beyond each key's valid range (and a few that are no number
at all) and handed to the real ``safe-linkage`` process. It must exit with 0 (a finite
summary) or 2 (one ``error:`` line), never print a traceback and never fall back on the
last-resort "internal error". Time is bounded by the integrator's step budget; the
subprocess timeout below only turns a hang into a failure, and is set generously.
"""

import dataclasses
import math
import subprocess

from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
from safe_linkage.cli import main
from safe_linkage.core.scenario import Arm, Cover, Head, Impact, Linkage, Motor
from support import SAFE_LINKAGE, strict_json

TIMEOUT_S = 300  # a hang detector, not a timing test: a run needs a few seconds at most
SECTIONS = (Arm, Head, Cover, Linkage, Motor, Impact)


def cli_keys():
    """Every key `safe-linkage fields` lists."""
    done = subprocess.run([SAFE_LINKAGE, 'fields'], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    keys = []
    for line in done.stdout.splitlines():
        if not line.strip():
            break
        keys.append(line.split()[0])
    return keys


FIELDS = {f'{cls.SECTION}.{f.name}': f for cls in SECTIONS for f in dataclasses.fields(cls)}
KEYS = cli_keys()


def test_the_fuzzed_keys_are_every_listed_field():
    assert sorted(KEYS) == sorted(FIELDS)


SPECIAL = st.sampled_from(['nan', 'inf', '-inf', '0', '-0', '-1', '1e300', '-1e300', '1e-300',
                           '1e-9', 'true', 'false', 'abc', '', '0x10', '1e999'])


def inside_values(key):
    """Text values for one key inside its range (uniform, and log-uniform for scales)."""
    meta = FIELDS[key].metadata
    if meta.get('kind') == 'bool':
        return st.sampled_from(['true', 'false'])
    if 'choices' in meta:
        return st.sampled_from(list(meta['choices']))
    low, high = meta['range'][:2]
    inside = st.floats(low, high, allow_nan=False)
    if low > 0.0:
        inside = st.one_of(inside, st.floats(math.log10(low), math.log10(high)).map(
            lambda e: min(max(10.0 ** e, low), high)))
    return inside.map(repr)


def values_for(key):
    """Text values for one key: inside, at and beyond its range, and no numbers at all."""
    meta = FIELDS[key].metadata
    if meta.get('kind') == 'bool':
        return st.one_of(st.sampled_from(['true', 'false']), SPECIAL)
    if 'choices' in meta:
        return st.one_of(st.sampled_from(list(meta['choices'])), SPECIAL)
    low, high = meta['range'][:2]
    finite_high = high if math.isfinite(high) else 1e6
    inside = st.floats(low, finite_high, allow_nan=False)
    if low > 0.0:
        inside = st.one_of(inside, st.floats(math.log10(low), math.log10(finite_high)).map(
            lambda e: 10.0 ** e))
    edges = st.sampled_from([low, finite_high, low - abs(low) * 1e-9 - 1e-12,
                             finite_high * (1 + 1e-9) + 1e-12, 10 * finite_high + 1,
                             low / 10 if low > 0 else -1e-6])
    wild = st.floats(allow_nan=True, allow_infinity=True)
    return st.one_of(inside.map(repr), edges.map(repr), wild.map(repr), SPECIAL)


assignment = st.sampled_from(KEYS).flatmap(
    lambda key: values_for(key).map(lambda value: f'{key}={value}'))
valid_assignment = st.sampled_from(KEYS).flatmap(
    lambda key: inside_values(key).map(lambda value: f'{key}={value}'))
# Mostly valid values (so that odd but accepted combinations get simulated), sometimes one
# anywhere at all.
assignments = st.tuples(st.lists(valid_assignment, max_size=4),
                        st.lists(assignment, max_size=1)).map(lambda p: p[0] + p[1]).filter(
                            bool)


def check_outcome(done, args):
    assert done.returncode in (0, 2), (args, done.returncode, done.stderr)
    assert 'Traceback' not in done.stderr, (args, done.stderr)
    assert 'internal error' not in done.stderr, (args, done.stderr)
    if done.returncode == 2:
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('error: '), (args, done.stderr)
    else:
        out = strict_json(done.stdout)
        for key in ('peak_force_n', 'peak_accel_mps2', 'hic36', 'hic15',
                    'max_linkage_angle_rad', 'max_spring_compression_m'):
            assert math.isfinite(out[key]) and out[key] >= 0.0, (args, key, out[key])


@settings(max_examples=30 if settings().max_examples <= 50 else 300, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.sampled_from(['reference_arm', 'testbed']), assignments,
       st.sampled_from([None, '0.004', '0.03']))
def test_any_values_through_the_real_cli_exit_0_or_2_without_a_traceback(
        scenario, sets, duration):
    args = [SAFE_LINKAGE, 'simulate', '--scenario', scenario, '--json']
    if duration is not None:
        args += ['--duration', duration]
    for text in sets:
        args += ['--set', text]
    done = subprocess.run(args, capture_output=True, text=True, timeout=TIMEOUT_S)
    check_outcome(done, args)


def edge_values(key):
    meta = FIELDS[key].metadata
    if meta.get('kind') == 'bool':
        return ['true', 'false', '1', 'x']
    if 'choices' in meta:
        return list(meta['choices']) + ['1', 'x']
    low, high = meta['range'][:2]
    return [repr(low), repr(high), repr(low - 1e-3 * (abs(low) + 1)),
            repr(high * 1.001 + 1e-3), 'nan', 'inf', 'x']


@pytest.mark.parametrize('key', sorted(FIELDS))
def test_every_key_at_and_beyond_its_range_in_process(key, capsys):
    # The same command line in this process (cheaper than one process per value): every
    # key at both ends of its range and just beyond, in short runs.
    for value in edge_values(key):
        status = main(['simulate', '--duration', '0.004', '--json', '--set', f'{key}={value}'])
        captured = capsys.readouterr()
        assert status in (0, 2), (key, value)
        assert 'internal error' not in captured.err, (key, value, captured.err)
        if status == 2:
            assert captured.err.startswith('error: '), (key, value, captured.err)
            assert len(captured.err.strip().splitlines()) == 1
