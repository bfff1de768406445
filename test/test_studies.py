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

"""safe-speed and min-preload: answers checked by independent simulations."""


import numpy as np
import pytest
from safe_linkage import load_scenario, min_preload, safe_speed, simulate
from safe_linkage.core.live import LiveSimulator
from safe_linkage.core.motion import MotionSettings
from safe_linkage.core.preload.rule import PreloadRule
from support import safe_linkage as _run, strict_json


def test_safe_speed_brackets_the_hic36_limit():
    done = _run('safe-speed', '--duration', '0.05', '--preload', '0.02', '--tolerance',
                '0.005', '--json')
    assert done.returncode == 0, done.stderr
    out = strict_json(done.stdout)
    speed = out['safe_speed_mps']
    base = load_scenario('reference_arm', {'impact.duration': 0.05, 'linkage.preload': 0.02})
    at = simulate(base.with_overrides({'impact.speed': speed})).summary
    above = simulate(base.with_overrides({'impact.speed': speed + 0.005})).summary
    assert at.hic36 <= 10.0 < above.hic36
    assert out['hic36'] == at.hic36 and out['peak_force_n'] == at.peak_force_n


def test_safe_speed_on_peak_force_brackets_its_limit():
    base = load_scenario('reference_arm', {'impact.duration': 0.05, 'linkage.locked': True,
                                           'cover.thickness': 0.02})
    found = safe_speed(base, limit=800.0, metric='peak-force', tolerance=0.01)
    at = simulate(base.with_overrides({'impact.speed': found.speed_mps})).summary
    above = simulate(base.with_overrides({'impact.speed': found.speed_mps + 0.01})).summary
    assert at.peak_force_n <= 800.0 < above.peak_force_n


def test_safe_speed_bad_input_is_one_line():
    for args, word in ((['--tolerance', '0'], '--tolerance'),
                       (['--metric', 'peak-force'], '--limit'),
                       (['--limit', '-1'], '--limit')):
        done = _run('safe-speed', '--duration', '0.02', *args)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1 and lines[0].startswith('error: ')
        assert word in lines[0]


def _largest_opening_before_contact(scenario, motion):
    """Run the live simulator until first contact; return the largest linkage opening."""
    sim = LiveSimulator(scenario, motion)
    k = scenario.linkage.structural_stiffness
    worst = -np.inf
    while sim.contacts == 0:
        assert sim.t < 10.0, 'no contact within 10 s'
        block = sim.advance(sim.t + 0.05)
        touching = np.flatnonzero(block.column('contact_force') > 0.0)
        n = touching[0] if touching.shape[0] else len(block)
        # The faces open once |beta| passes the structural flex beta_0 = threshold / k.
        opening = np.abs(block.column('beta')[:n]) - block.column('threshold')[:n] / k
        if n:
            worst = max(worst, float(np.max(opening)))
    return worst


@pytest.mark.parametrize('payload', [1.0, 2.5])
def test_min_preload_holds_its_payload_and_one_step_less_does_not(payload):
    # Margin 1 and no floor: the answer is then the physical limit on the step grid, so
    # one step (0.5 mm, 0.6 N·m of threshold) less must let the faces open.
    scenario = load_scenario('reference_arm', {'arm.payload': payload, 'impact.duration': 0.03,
                                               'linkage.locked': False})
    motion = MotionSettings(tip_speed=2.0)
    step = 5e-4
    found = min_preload(scenario, motion, PreloadRule(margin=1.0, min_threshold=0.0),
                        resolution=step)
    # The worst load is in the approach, which is what the live run sees before contact.
    assert found.binding_segment == 'accelerate'
    assert found.preload_m - step < found.required_m <= found.preload_m
    held = _largest_opening_before_contact(
        scenario.with_overrides({'linkage.preload': found.preload_m}), motion)
    less = _largest_opening_before_contact(
        scenario.with_overrides({'linkage.preload': found.preload_m - step}), motion)
    assert held <= 0.0
    # Open: well past the structural flex (about 1e-4 rad at these loads).
    assert less > 1e-4
    # Equations (1)-(2), T_i = r K_s x_so, with the reference values; 1e-12 is float
    # round-off of the one product.
    assert found.threshold_nm == pytest.approx(0.028 * 44.0e3 * found.preload_m, rel=1e-12)


def test_min_preload_cli_reports_threshold_and_hic_cost():
    done = _run('min-preload', '--payload', '2', '--impact-speed', '1.5', '--duration', '0.05',
                '--json')
    assert done.returncode == 0, done.stderr
    out = strict_json(done.stdout)
    base = load_scenario('reference_arm', {'arm.payload': 2.0, 'impact.duration': 0.05,
                                           'impact.speed': 1.5, 'linkage.locked': False})
    at = simulate(base.with_overrides({'linkage.preload': out['preload_m']})).summary
    assert out['hic36'] == at.hic36
    assert out['hic36_no_preload'] <= out['hic36'] <= out['hic36_locked']
    assert 0.0 < out['preload_m'] <= base.linkage.max_preload
    text = _run('min-preload', '--payload', '2')
    assert text.returncode == 0 and 'threshold T_i' in text.stdout


def test_min_preload_beyond_the_spring_is_one_line():
    done = _run('min-preload', '--payload', '40', '--accel-time', '0.05')
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and lines[0].startswith('error: ')
    assert 'required preload' in lines[0] and 'max_preload' in lines[0]
