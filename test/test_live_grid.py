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
The live simulator's samples lie on its grid, every one of them, however it is driven.

Every coarse sample ``k / coarse_rate`` from the first on must come out once, whatever the
chunks ``advance`` is called with, the holds at rest and the motor's moves (which restart
the integrator's step): a missing one is a hole in every measurement topic ``arm_sim``
publishes. The grid is the index ``k``; a sample's index is its time times the rate,
rounded (the times are within 1e-9 s of the grid, far below half a step).
"""

from hypothesis import given, settings, strategies as st
import numpy as np
from safe_linkage.core.live import LiveSimulator, SamplingSettings
from safe_linkage.core.motion import MotionSettings
from safe_linkage.core.scenario import load_scenario

SAMPLING = SamplingSettings()   # 20 kHz fine, 500 Hz coarse


def run(chunks, hold_until, setpoint_at, setpoint):
    """Drive a simulator as arm_sim does; return the sample times and their coarse flags."""
    scenario = load_scenario('reference_arm', {'arm.payload': 1.0})
    sim = LiveSimulator(scenario, MotionSettings(tip_speed=scenario.impact.speed), SAMPLING)
    sim.hold_at_rest = hold_until > 0.0
    t, times, coarse = 0.0, [], []
    for chunk in chunks:
        if sim.hold_at_rest and t >= hold_until:
            sim.hold_at_rest = False
        if setpoint_at is not None and t >= setpoint_at:
            sim.set_target(setpoint)
            setpoint_at = None
        t += chunk
        block = sim.advance(t)
        times += block.t.tolist()
        coarse += block.coarse.tolist()
    return np.array(times), np.array(coarse, dtype=bool), t


def assert_on_the_grid(times, coarse, end):
    fine_index = np.rint(times * SAMPLING.fine_rate)
    assert np.all(np.abs(times * SAMPLING.fine_rate - fine_index) < 1e-9 * SAMPLING.fine_rate)
    assert np.all(np.diff(times) > 0), 'samples out of time order or repeated'
    ratio = int(round(SAMPLING.fine_rate / SAMPLING.coarse_rate))
    k = fine_index[coarse].astype(np.int64)
    assert np.all(k % ratio == 0)
    expected = np.arange(1, int(np.floor(end * SAMPLING.coarse_rate + 1e-9)) + 1) * ratio
    missing = sorted(set(expected.tolist()) - set(k.tolist()))
    assert not missing, f'coarse samples missing at {[m / SAMPLING.fine_rate for m in missing]} s'
    assert k.tolist() == expected.tolist()


def test_the_motor_moving_after_a_hold_leaves_no_hole():
    # arm_sim's 20 ms ticks, held at rest until the controller's first setpoint at 60 ms:
    # the integrator's 1 ms steps ended just below the grid times 0.226-0.234 s, and those
    # five coarse samples were never made.
    times, coarse, end = run([0.02] * 50, hold_until=0.06, setpoint_at=0.06, setpoint=0.002)
    assert_on_the_grid(times, coarse, end)


@settings(max_examples=15, deadline=None)
@given(chunks=st.lists(st.floats(0.0005, 0.05), min_size=5, max_size=40),
       hold_until=st.sampled_from([0.0, 0.03, 0.06]),
       setpoint_at=st.one_of(st.none(), st.floats(0.0, 0.2)),
       setpoint=st.floats(0.0, 0.03))
def test_every_coarse_sample_comes_out_once(chunks, hold_until, setpoint_at, setpoint):
    times, coarse, end = run(chunks, hold_until, setpoint_at, setpoint)
    assert_on_the_grid(times, coarse, end)
