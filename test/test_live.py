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

"""The live simulation: offline agreement, sample grids, release, cycles and inputs."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from safe_linkage import load_scenario, simulate
from safe_linkage.core.errors import ParameterError
from safe_linkage.core.injury import hic
from safe_linkage.core.linkage import linkage_load
from safe_linkage.core.live import LiveSimulator, SAMPLE_FIELDS, SampleBlock, SamplingSettings
from safe_linkage.core.motion import approach_plan, MotionSettings
from safe_linkage.core.preload.rule import PreloadRule, required_preload
from support.tolerances import LIVE_GRID

FINE = 20000.0   # Hz, the default fine grid
COARSE = 500.0   # Hz
# An approach gentle enough that the reference arm's 10 mm preload holds it closed: peak
# load (m22 + l1 a) 1.5 omega / T = 7 N·m against a threshold of 12.3 N·m.
APPROACH = MotionSettings(tip_speed=2.0, rest_time=0.0, accel_time=0.3, cruise_time=0.2,
                          release_time=0.1, stop_time=0.2, return_time=0.5)


def run(sim, t_end, cuts=()):
    """Advance to t_end through the given intermediate times; join the blocks."""
    blocks = [sim.advance(t) for t in list(cuts) + [t_end]]
    return SampleBlock(np.concatenate([b.t for b in blocks]),
                       np.concatenate([b.near for b in blocks]),
                       np.concatenate([b.coarse for b in blocks]),
                       np.concatenate([b.values for b in blocks]))


def contact_time(sim):
    """Return the release instant: the start of the release segment the simulator planned."""
    release = [s for s in sim.plan.segments if s.kind == 'release']
    return release[0].t0


@pytest.fixture(scope='module', params=[True, False], ids=['locked', 'free'])
def impact_pair(request):
    scenario = load_scenario('reference_arm', {'linkage.locked': request.param,
                                               'impact.duration': 0.05})
    sim = LiveSimulator(scenario, APPROACH, auto_cycle=False)
    assert sim.start_cycle()
    block = run(sim, 0.5 + 0.06)
    # The offline reference on a grid ten times finer than the live one (30 dense samples
    # per step of at most 0.2 ms), so what is left is the live grid's own error.
    offline = simulate(scenario, contact_substeps=30)
    return scenario, sim, block, offline


def test_live_impact_equals_the_offline_simulation(impact_pair):
    scenario, sim, block, offline = impact_pair
    t_c = contact_time(sim)
    window = (block.t >= t_c) & (block.t <= t_c + scenario.impact.duration)
    t, force, accel = block.t[window], block.column('contact_force')[window], \
        block.column('head_accel')[window]
    live_hic = hic(t, accel, 0.036).value
    s = offline.summary
    # What separates the two: the live grid samples the pulse every h = 50 µs, so a peak
    # falls at most h/2 from a sample and is read low by at most |f''| (h/2)² / 2; the
    # first pulse is no sharper than a half sine of 2 ms, |f''| / f <= (pi / 2 ms)², which
    # bounds that to 7.7e-4 of the peak. HIC integrates the linearly interpolated signal:
    # the same second-order grid error. The integrator (rtol 1e-7 per step, a few hundred
    # steps) and the approach's leftovers at contact (beta ~ 1e-6 rad, its rate ~ 1e-5
    # rad/s) are below 1e-5. So LIVE_GRID (1e-3) stands for the grid, nothing fitted.
    grid = (math.pi / 2e-3) ** 2 * (0.5 / FINE) ** 2 / 2
    assert grid + 1e-5 < LIVE_GRID
    assert np.max(force) == pytest.approx(s.peak_force_n, rel=LIVE_GRID)
    assert np.max(np.abs(accel)) == pytest.approx(s.peak_accel_mps2, rel=LIVE_GRID)
    assert live_hic == pytest.approx(s.hic36, rel=LIVE_GRID)
    assert np.max(force) <= s.peak_force_n * (1 + 1e-5)  # a grid reads peaks low


def test_the_approach_meets_the_head_at_the_impact_speed_with_the_linkage_closed(impact_pair):
    scenario, sim, block, _ = impact_pair
    t_c = contact_time(sim)
    before = block.t < t_c
    reach = scenario.arm.l1 + scenario.arm.l2
    # The tip speed at the last sample before contact is the scenario's impact speed: the
    # cruise rate, to the drive's tracking error (its feedback removes drift only: 1e-6).
    last = np.flatnonzero(before)[-1]
    assert block.column('theta_dot')[last] * reach == pytest.approx(scenario.impact.speed,
                                                                    rel=1e-6)
    # Closed all the way: never past the structural flex beta_0 = T_i / k.
    k = scenario.linkage.structural_stiffness
    beta = np.abs(block.column('beta')[before])
    assert np.all(beta <= block.column('threshold')[before] / k)
    assert np.all(block.column('contact_force')[before] == 0.0)
    # Where the plan put the head (end of rest, acceleration and cruise), to the tip's lag
    # from the linkage's flex: l2 beta / v < 1e-5 s.
    assert t_c == pytest.approx(APPROACH.accel_time + APPROACH.cruise_time, abs=1e-5)


def test_the_base_is_released_at_the_first_contact(impact_pair):
    scenario, sim, block, _ = impact_pair
    t_c = contact_time(sim)
    pen = block.column('penetration')
    torque = block.column('base_torque')
    # Bisected first contact: no penetration before it, and the first sample after it has
    # penetrated by no more than the tip moves in one fine step (2 m/s * 50 µs).
    assert np.all(pen[block.t <= t_c] <= 0.0)
    first = np.flatnonzero(block.t > t_c)[0]
    assert 0.0 <= pen[first] <= scenario.impact.speed / FINE
    # Driven before (the approach's torque), no actuator torque from contact on.
    assert np.max(np.abs(torque[block.t < t_c])) > 1.0
    assert np.all(torque[(block.t > t_c) & (block.t < t_c + APPROACH.release_time)] == 0.0)
    assert sim.contacts == 1 and sim.phase == 'release' and sim.released


def test_samples_sit_on_uniform_grids_fine_in_and_near_contact(impact_pair):
    scenario, sim, block, _ = impact_pair
    index = np.round(block.t * FINE)
    ratio = int(FINE / COARSE)
    assert np.all(np.abs(block.t - index / FINE) <= 1e-12)  # on the fine grid
    assert np.all(np.diff(block.t) > 0)
    assert np.array_equal(block.coarse, index % ratio == 0)
    # The coarse grid is complete; anything else is a fine sample taken near contact.
    coarse = index[block.coarse]
    assert np.array_equal(coarse, np.arange(coarse[0], coarse[-1] + 1, ratio))
    assert np.all(block.near | block.coarse)
    margin = SamplingSettings().contact_margin
    pen = block.column('penetration')
    assert np.array_equal(block.near, pen > -margin)
    # The whole contact, and the margin before it, at the fine rate without a gap.
    touching = block.column('contact_force') > 0
    assert np.all(block.near[touching])
    # The first near stretch runs without a gap from the margin to past the contact.
    near = index[block.near]
    stretch = near[:np.argmax(np.diff(near) > 1) + 1]
    assert np.all(np.diff(stretch) == 1)
    assert stretch[0] < index[touching][0] - 0.5 * margin / scenario.impact.speed * FINE
    # Away from contact, only the coarse grid.
    far = pen < -margin
    assert np.all(np.diff(index[far][block.t[far] < contact_time(sim)]) == ratio)


def short_cycle_sim():
    scenario = load_scenario('reference_arm', {'linkage.locked': True})
    motion = MotionSettings(tip_speed=2.0, rest_time=0.01, accel_time=0.1, cruise_time=0.02,
                            release_time=0.02, stop_time=0.05, return_time=0.1)
    return LiveSimulator(scenario, motion)


@pytest.fixture(scope='module')
def one_piece():
    sim = short_cycle_sim()
    return run(sim, 0.25)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.one_of(
    st.floats(1e-5, 0.03),
    # Chunks that end on grid times, where a sample could be taken twice.
    st.integers(1, 400).map(lambda n: n / FINE)), min_size=1, max_size=12))
def test_chunking_does_not_change_the_samples(one_piece, chunks):
    cuts = np.cumsum(chunks)
    cuts = cuts[cuts < 0.25]
    block = run(short_cycle_sim(), 0.25, cuts)
    assert np.all(np.diff(block.t) > 0)  # strictly increasing: none twice, across blocks
    assert np.array_equal(block.t, one_piece.t)
    assert np.array_equal(block.near, one_piece.near)
    assert np.array_equal(block.coarse, one_piece.coarse)
    # Values: two integrations of the same equations whose steps end at different times.
    # Each step holds its local error to rtol = 1e-7 of the state; over the ~10³ steps of
    # the run that may add to 1e-4 of each quantity's range, and the contact stiffness
    # passes it on to force and acceleration alike.
    values, want = block.values, one_piece.values
    locked = np.isinf(want)  # the threshold of the locked linkage
    assert np.array_equal(np.isinf(values), locked)
    values, want = np.where(locked, 0.0, values), np.where(locked, 0.0, want)
    span = np.ptp(want, axis=0) + 1e-12
    err = np.max(np.abs(values - want), axis=0) / span
    assert np.all(err <= 1e-4), dict(zip(SAMPLE_FIELDS, err))


def test_cycles_repeat_with_auto_cycle():
    sim = short_cycle_sim()
    plan = approach_plan(sim.motion, sim.reach, 0.0)
    length = plan.end  # the nominal cycle, with the stop sized for the cruise rate
    block = run(sim, 2.2 * length)
    assert sim.cycle == 3 and sim.contacts >= 2
    force = block.column('contact_force')
    starts = block.t[1:][(force[1:] > 0) & (force[:-1] == 0)]
    # One impact per cycle, a cycle apart (the real stop and return follow the state after
    # the release, so a cycle may differ from the nominal by the return's stretch).
    assert len(starts) >= 2
    assert starts[1] - starts[0] == pytest.approx(length, rel=0.2)


def test_reset_start_cycle_and_waiting():
    scenario = load_scenario('reference_arm', {'linkage.locked': True})
    sim = LiveSimulator(scenario, APPROACH, auto_cycle=False)
    theta0 = APPROACH.start_angle(sim.reach)
    assert sim.phase == 'wait' and sim.state == (theta0, 0.0, 0.0, 0.0, 0.0, 0.0)
    block = sim.advance(0.2)
    assert np.all(block.column('theta') == pytest.approx(theta0, abs=1e-9))
    assert sim.start_cycle() and sim.phase == 'accelerate'
    assert not sim.start_cycle()  # already under way
    sim.advance(0.6)
    assert sim.phase == 'cruise' and sim.state[3] > 0
    sim.reset()
    assert sim.t == pytest.approx(0.6) and sim.phase == 'wait'
    assert sim.state == (theta0, 0.0, 0.0, 0.0, 0.0, 0.0)
    after = sim.advance(0.7)
    assert after.t[0] > 0.6  # time goes on, never backwards
    assert sim.current()[SAMPLE_FIELDS.index('theta')] == pytest.approx(theta0, abs=1e-9)


def test_the_tensor_motor_moves_at_its_speed_limit_within_travel():
    scenario = load_scenario('reference_arm', {'linkage.preload': 0.005})
    sim = LiveSimulator(scenario, MotionSettings(rest_time=5.0), auto_cycle=True)
    speed = scenario.motor.max_speed * scenario.motor.screw_lead / (2 * math.pi)  # m/s
    sim.set_target(0.015)
    block = sim.advance(2.0)
    preload = block.column('preload')
    ramp = np.minimum(0.005 + speed * block.t, 0.015)
    # The dynamics hold the preload over each step (at most free_max_step = 1 ms), so a
    # sample may show the value from the start of its step.
    hold = speed * SamplingSettings().free_max_step
    assert np.all(preload <= ramp + 1e-12) and np.all(preload >= ramp - hold - 1e-12)
    assert preload[-1] == 0.015 and sim.preload == 0.015
    threshold = block.column('threshold')
    k_s, r = scenario.linkage.spring_stiffness, scenario.linkage.radius
    assert threshold[-1] == pytest.approx(r * k_s * 0.015, rel=1e-12)  # at rest: no pull
    with pytest.raises(ParameterError, match=r'preload setpoint = 0\.07 m .*\[0, 0\.06\]'):
        sim.set_target(0.07)
    assert sim.target == 0.015


def test_lock_and_scenario_changes_apply_from_now_on():
    scenario = load_scenario('reference_arm')
    sim = LiveSimulator(scenario, MotionSettings(rest_time=5.0))
    assert np.all(np.isfinite(sim.advance(0.1).column('threshold')))
    sim.set_locked(True)
    assert sim.locked and np.all(np.isinf(sim.advance(0.2).column('threshold')))
    sim.set_locked(False)
    heavier = scenario.with_overrides({'arm.payload': 2.0})
    sim.set_scenario(heavier)
    assert sim.scenario is heavier and sim.preload == scenario.linkage.preload
    assert np.all(np.isfinite(sim.advance(0.3).column('threshold')))
    with pytest.raises(ParameterError, match='linkage.max_preload'):
        sim.set_scenario(scenario.with_overrides({'linkage.max_preload': 0.005}))
    with pytest.raises(ParameterError, match='motion.cruise_time'):
        sim.set_scenario(scenario.with_overrides({'arm.l1': 0.05, 'arm.l2': 0.05}))
    assert sim.scenario is heavier


def payload_run(preload):
    scenario = load_scenario('testbed', {'arm.payload': 0.5, 'linkage.preload': preload,
                                         'impact.duration': 0.05})
    motion = MotionSettings(tip_speed=1.4, rest_time=0.0, accel_time=0.25, cruise_time=0.1,
                            release_time=0.05, stop_time=0.2, return_time=0.5)
    sim = LiveSimulator(scenario, motion, auto_cycle=False)
    sim.start_cycle()
    blocks, t_c = [], math.inf
    for t in np.arange(0.005, 0.6, 0.005):  # short enough to see the release under way
        blocks.append(sim.advance(t))
        if sim.contacts and t_c == math.inf:
            t_c = contact_time(sim)
    block = SampleBlock(*(np.concatenate([getattr(b, f) for b in blocks])
                          for f in ('t', 'near', 'coarse', 'values')))
    k = scenario.linkage.structural_stiffness
    opening = np.abs(block.column('beta')) - block.column('threshold') / k
    return scenario, motion, block.t < t_c, opening


def test_a_payload_with_the_required_preload_stays_closed_until_the_impact():
    # The preload required_preload asks for the approach's largest load (the plan's motion,
    # gravity and the payload), with the default margin.
    scenario, motion, _, _ = payload_run(0.0)
    plan = approach_plan(motion, scenario.arm.l1 + scenario.arm.l2, 0.0)
    rule = PreloadRule()
    needed = max(required_preload(scenario, linkage_load(scenario, *p[1:]), rule)
                 for p in plan.points(0.0, 0.35, 1e-3))
    _, _, before, opening = payload_run(needed)
    assert np.all(opening[before] <= 0.0)       # closed before the impact
    assert np.max(opening[~before]) > 0.05      # and it gives way at the impact [rad]
    # Without preload the same approach opens the linkage before it gets there.
    _, _, before, opening = payload_run(0.0)
    assert np.max(opening[before]) > 0.0


def test_sampling_settings_are_checked():
    with pytest.raises(ParameterError, match=r'fine_rate = 5000\.0 Hz'):
        SamplingSettings(fine_rate=5000.0)
    with pytest.raises(ParameterError, match='a divisor of fine_rate'):
        SamplingSettings(coarse_rate=300.0)


def test_a_held_rest_starts_over_until_released():
    scenario = load_scenario('reference_arm')
    sim = LiveSimulator(scenario, MotionSettings(rest_time=0.3), auto_cycle=False)
    assert sim.start_cycle(rest=True)
    sim.hold_at_rest = True
    block = sim.advance(1.45)
    # Held: never past the rest; each rest that ended (0.3, 0.6, 0.9, 1.2 s) started a
    # new one.
    assert sim.phase == 'rest' and sim.holds == 4 and sim.cycle == 1
    assert np.all(block.column('theta_dot') == 0.0)
    sim.hold_at_rest = False
    sim.advance(sim.plan.segments[0].t1 + 0.1)
    assert sim.phase == 'accelerate'


def test_lock_on_an_open_linkage_waits_until_it_has_closed():
    # The free reference arm at its impact: the linkage opens (tens of mrad) in contact.
    scenario = load_scenario('reference_arm', {'linkage.locked': False})
    sim = LiveSimulator(scenario, MotionSettings(rest_time=0.0), auto_cycle=False)
    sim.start_cycle()
    while sim.contacts == 0 or abs(sim.state[1]) < 0.01:
        sim.advance(sim.t + 0.002)
    assert not sim.closed
    assert sim.request_lock(True) is False and not sim.locked
    block = sim.advance(sim.t + 1.0)
    assert sim.locked
    # Locked at the first step that ended within the structural flex, so it never snapped:
    # no contact force above the free impact's peak (1 %: live against offline).
    free = simulate(scenario).summary.peak_force_n
    assert block.column('contact_force').max() <= 1.01 * free
    # Freeing is immediate.
    assert sim.request_lock(False) and not sim.locked
