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

"""Whole impacts: the published locked case, the free linkage, batches and accuracy."""

import numpy as np
import pytest
from safe_linkage import load_scenario, simulate, simulate_batch, SolverOptions
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import ParameterError, SolverError
from safe_linkage.core.injury import hic
from safe_linkage.core.integrate import integrate, Integrator
from scipy.integrate import solve_ivp

# The specification's section 4 (Table 3, rigid column).
PAPER_FORCE, PAPER_ACCEL, PAPER_HIC36 = 1404.0, 427.0, 20.81
PRELOADS = [0.010, 0.020, 0.030, 0.040, 0.050, 0.060]


@pytest.fixture(scope='module')
def locked():
    return simulate(load_scenario('reference_arm', {'linkage.locked': True}))


@pytest.fixture(scope='module')
def free_runs():
    base = load_scenario('reference_arm')
    return simulate_batch([base.with_overrides({'linkage.preload': x}) for x in PRELOADS])


def test_locked_reference_arm_reproduces_the_published_figures(locked):
    s = locked.summary
    assert s.peak_force_n == pytest.approx(PAPER_FORCE, rel=0.02)
    assert s.peak_accel_mps2 == pytest.approx(PAPER_ACCEL, rel=0.02)
    assert s.hic36 == pytest.approx(PAPER_HIC36, rel=0.02)
    assert s.contact_phases == 1 and s.threshold_nm is None


def test_free_linkage_is_below_the_locked_arm_and_rises_with_preload(locked, free_runs):
    force = [r.summary.peak_force_n for r in free_runs]
    first = [r.summary.first_impact_peak_force_n for r in free_runs]
    hic36 = [r.summary.hic36 for r in free_runs]
    assert max(force) < locked.summary.peak_force_n
    assert max(hic36) < locked.summary.hic36
    assert all(np.diff(force) >= 0) and all(np.diff(first) >= 0) and all(np.diff(hic36) >= 0)
    # The lowest preload gives way early: a clearly softer first impact.
    assert first[0] < 0.85 * locked.summary.peak_force_n


def test_a_second_impact_follows_as_the_distal_link_swings_back(free_runs):
    low = free_runs[0]
    assert low.summary.contact_phases >= 2
    assert low.phases[1].start_s > low.phases[0].end_s
    angles = [r.summary.max_linkage_angle_rad for r in free_runs]
    assert all(np.diff(angles) < 0)  # a lower threshold lets the linkage turn further


def test_summary_fields_are_consistent(locked, free_runs):
    for result in [locked] + list(free_runs):
        s = result.summary
        assert 0.0 <= s.hic36_t1_s < s.hic36_t2_s <= s.hic36_t1_s + 0.036 + 1e-12
        assert s.hic15_t2_s - s.hic15_t1_s <= 0.015 + 1e-12
        assert s.hic15 <= s.hic36 * (1 + 1e-12)
        if result.series is not None:
            series = result.series
            assert s.peak_force_n == np.max(series.contact_force)
            assert s.max_linkage_angle_rad == np.max(np.abs(series.beta))
            assert np.all(np.diff(series.t) > 0)
            assert series.t[-1] == pytest.approx(result.scenario.impact.duration)
            again = hic(series.t, series.head_accel, 0.036)
            assert again.value == s.hic36
        assert set(s.to_dict()) >= {'peak_force_n', 'peak_accel_mps2', 'hic36', 'hic36_t1_s',
                                    'hic36_t2_s', 'hic15', 'max_linkage_angle_rad'}


REFERENCE_GRID = 1e-6   # s: where the reference solution is sampled


def accurate_reference(scenario):
    """
    Solve the same equations by LSODA at tight tolerances with a 10 µs step cap.

    Returns its contact force [N] and head acceleration magnitude [m/s²], sampled every
    :data:`REFERENCE_GRID` from its dense output, and the sample times [s].
    """
    dyn = ArmDynamics(scenario)
    f = dyn.derivative_function()
    sol = solve_ivp(lambda t, y: f(t, y)[:6], (0.0, scenario.impact.duration),
                    dyn.initial_state(), method='LSODA', rtol=1e-10, atol=1e-13, max_step=1e-5,
                    dense_output=True)
    t = np.linspace(0.0, scenario.impact.duration,
                    int(round(scenario.impact.duration / REFERENCE_GRID)) + 1)
    out = np.array([f(ti, y) for ti, y in zip(t, sol.sol(t).T)])
    return t, out[:, 6], np.abs(out[:, 5])


@pytest.mark.parametrize('overrides', [{'linkage.locked': True}, {'linkage.preload': 0.02},
                                       {'cover.thickness': 0.0}])
def test_adaptive_solution_matches_an_accurate_reference(overrides):
    s = load_scenario('reference_arm', dict(overrides, **{'impact.duration': 0.03}))
    t, force, accel = accurate_reference(s)
    result = simulate(s)
    series = result.series
    # What separates the two is the sampling of the simulated run: its largest spacing h
    # in contact (the contact step limit with its interpolated substeps). Its largest
    # sample can miss the peak by at most h / 2, and so reads it low by at most
    # |F''(t_peak)| (h / 2)² / 2. HIC integrates the linear interpolant of |a|: by the
    # trapezoid rule's error, the window's integral is off by at most h² / 12 times the
    # total variation of |a|' over the window, and HIC (area^2.5 / span^1.5, stationary
    # in its ends) by 2.5 times that relatively. The derivatives are the reference's own
    # (second differences on its 1 µs grid, whose own sampling error is (1 / 50)² of the
    # run's). The integrators' error control (rtol 1e-7 per step, a few hundred steps) adds
    # at most 1e-5. Nothing here is fitted to the observed differences.
    h = float(np.max(np.diff(series.t[series.contact_force > 0])))
    k = int(np.argmax(force))
    curvature = abs(force[k + 1] - 2 * force[k] + force[k - 1]) / REFERENCE_GRID ** 2
    peak_bound = curvature * (h / 2) ** 2 / 2 / force[k] + 1e-5
    reference = hic(t, accel, 0.036)
    w = (t >= reference.t1) & (t <= reference.t2)
    slope = np.diff(accel[w]) / REFERENCE_GRID
    area = float(np.sum(0.5 * (accel[w][1:] + accel[w][:-1])) * REFERENCE_GRID)
    hic_bound = 2.5 * h * h / 12 * float(np.sum(np.abs(np.diff(slope)))) / area + 1e-5
    print(f'{overrides}: h {1e6 * h:.1f} µs; peak force off by '
          f'{result.summary.peak_force_n / force[k] - 1:.2e} (bound {peak_bound:.2e}), HIC36 '
          f'by {result.summary.hic36 / reference.value - 1:.2e} (bound {hic_bound:.2e})')
    assert peak_bound < 1e-3 and hic_bound < 1e-3   # the bounds say something
    assert result.summary.peak_force_n == pytest.approx(force[k], rel=peak_bound)
    assert result.summary.hic36 == pytest.approx(reference.value, rel=hic_bound)


def test_batch_gives_the_same_numbers_as_single_runs():
    # The interpreted batch runs the same method, tolerances and contact sampling on numpy
    # arrays in lockstep; the interpreted single run uses Python floats (the compiled kernel
    # against both: test_kernel.py). They agree to floating-point rounding, not bit for bit:
    # numpy's SIMD kernels (AVX2, AVX-512) round sin/cos/sqrt differently from libm by a few
    # ulp per operation, and the stiff contact amplifies that over thousands of steps (1.8e-9
    # relative was seen on an AVX-512 machine). The claim is agreement far inside the
    # integrator's own error control, so the bound is a tenth of its rtol (1e-8).
    options = SolverOptions()
    rounding = options.rtol / 10
    base = load_scenario('reference_arm', {'impact.duration': 0.05})
    scenarios = [base.with_overrides(o) for o in (
        {'linkage.locked': True}, {'linkage.preload': 0.015}, {'cover.thickness': 0.0},
        {'impact.speed': 1.2, 'arm.payload': 1.0})] + [load_scenario('testbed')]
    for workers in (1, 2):
        batch = simulate_batch(scenarios, workers=workers, options=options, kernel='numpy')
        for s, b in zip(scenarios, batch):
            single = simulate(s, options=options, kernel='numpy')
            assert b.scenario == s
            # The same step sequence until rounding tips an accept/reject decision that
            # sits on its threshold; from there the sequences differ but stay equally fine
            # (654 vs 667 steps seen for the testbed on AVX-512): within 5 % of each other.
            assert abs(b.stats.steps - single.stats.steps) <= 0.05 * single.stats.steps
            assert b.summary.peak_force_n == pytest.approx(single.summary.peak_force_n,
                                                           rel=rounding)
            assert b.summary.hic36 == pytest.approx(single.summary.hic36, rel=rounding)
            assert b.summary.max_linkage_angle_rad == pytest.approx(
                single.summary.max_linkage_angle_rad, rel=rounding, abs=1e-12)
            assert b.series is None


def test_step_by_step_integration_equals_the_whole_run():
    s = load_scenario('reference_arm', {'impact.duration': 0.02})
    dyn = ArmDynamics(s)
    whole = integrate(dyn.derivative_function(), 0.0, dyn.initial_state(), 0.02)
    stepper = Integrator(dyn.derivative_function(), 0.0, dyn.initial_state())
    for t_out in np.linspace(0.001, 0.02, 20):
        stepper.advance_to(float(t_out))
        assert stepper.t == t_out
    # Other step sequences, same trajectory to well within the tolerances' accumulation.
    assert stepper.y == pytest.approx(tuple(whole.y[-1]), rel=1e-4, abs=1e-7)


def test_inputs_can_change_between_steps():
    s = load_scenario('reference_arm', {'linkage.preload': 0.0})
    dyn = ArmDynamics(s)
    stepper = Integrator(dyn.derivative_function(), 0.0, dyn.initial_state())
    stepper.advance_to(0.002)
    soft = stepper.y[1]
    stepper.set_rhs(dyn.derivative_function(locked=True))
    stepper.advance_to(0.004)
    assert stepper.extras[2] == float('inf')  # locked: no threshold
    assert abs(soft) > 0.0


def test_other_configurations_run():
    bare = simulate(load_scenario('reference_arm', {'cover.thickness': 0.0,
                                                    'impact.duration': 0.03}))
    foam = simulate(load_scenario('reference_arm', {'impact.duration': 0.03}))
    assert bare.summary.peak_force_n > 2 * foam.summary.peak_force_n
    bench = simulate(load_scenario('testbed'))
    assert bench.summary.peak_force_n > 0 and bench.summary.contact_phases >= 1


def test_bad_solver_settings_are_rejected():
    s = load_scenario('reference_arm')
    with pytest.raises(ParameterError, match='rtol = 0.0'):
        SolverOptions(rtol=0.0)
    with pytest.raises(ParameterError, match='contact_max_step = -1'):
        simulate(s, contact_max_step=-1)


@pytest.mark.parametrize('speed', [2.0, 3.0])
def test_below_the_stop_the_spring_compression_is_reported(speed):
    s = load_scenario('reference_arm', {'linkage.preload': 0.06, 'impact.speed': speed,
                                        'impact.duration': 0.05})
    summary = simulate(s).summary
    link = s.linkage
    assert not summary.stop_reached and summary.stop_time_s is None
    assert link.preload < summary.max_spring_compression_m < link.solid_compression
    # Equation (3) on the run's own largest rotation: dx = 2 r sin(b / 2) for the rotation b
    # past the kink beta_0 = T_i / k, where 0 <= T_i <= r K_s x_so (the axial pull only
    # lowers it). 1e-12 m: rounding.
    beta = summary.max_linkage_angle_rad
    kink = link.radius * link.spring_stiffness * link.preload / link.structural_stiffness
    low = link.preload + 2 * link.radius * np.sin((beta - kink) / 2)
    high = link.preload + 2 * link.radius * np.sin(beta / 2)
    assert low - 1e-12 <= summary.max_spring_compression_m <= high + 1e-12
    # Below the solid compression the stop changes nothing: with the stop out of reach (a
    # solid compression just short of the 76 mm free length) every figure is the same.
    far = simulate(s.with_overrides({'linkage.solid_compression': 0.0755})).summary
    for key in ('max_spring_compression_m', 'max_linkage_angle_rad', 'peak_force_n', 'hic36',
                'hic36_t1_s', 'hic36_t2_s', 'peak_accel_mps2'):
        assert getattr(far, key) == getattr(summary, key), key
    print(f'{speed} m/s: compression {1e3 * summary.max_spring_compression_m:.2f} mm')


def test_a_fast_arm_reaches_the_stop_where_the_spring_goes_solid():
    # Before the stop: 75.3 mm of compression at 10 m/s, past the 76 mm spring's solid length.
    s = load_scenario('reference_arm', {'linkage.preload': 0.06, 'impact.speed': 10.0,
                                        'impact.duration': 0.05})
    result = simulate(s)
    summary = result.summary
    assert summary.stop_reached and summary.stop_cause == 'spring solid'
    assert summary.max_spring_compression_m == pytest.approx(0.066, abs=1e-9)
    assert 0.0 < summary.stop_time_s < 0.05
    # Past the stop the linkage is structural-stiff: it turns little further.
    stop = 2 * np.arcsin(0.006 / 0.056)
    assert summary.max_linkage_angle_rad < stop + 0.05


def test_the_rotation_limit_bounds_beta_at_20_m_per_s():
    # Before the stop: beta passed 100°, where the torque law heads back to zero.
    s = load_scenario('reference_arm', {'linkage.preload': 0.01, 'impact.speed': 20.0,
                                        'impact.duration': 0.05})
    summary = simulate(s).summary
    assert summary.stop_reached and summary.stop_cause == 'rotation limit'
    # Stiff beyond the 90° limit: a 7.4e4 N·m/rad stop lets it pass by a few degrees only.
    assert summary.max_linkage_angle_rad < np.pi / 2 + 0.1
    assert summary.max_spring_compression_m < 0.066


def test_locked_linkage_reports_no_stop():
    s = load_scenario('reference_arm', {'linkage.locked': True, 'impact.duration': 0.02})
    summary = simulate(s).summary
    assert not summary.stop_reached and summary.stop_cause is None
    assert summary.max_spring_compression_m == 0.01


def test_a_run_beyond_its_step_budget_ends_in_a_clear_error():
    s = load_scenario('reference_arm', {'impact.duration': 0.05})
    with pytest.raises(SolverError, match=r'budget of 100 steps by t = .* the fastest time '
                                          r'scale is linkage.structural_stiffness'):
        simulate(s, options=SolverOptions(max_steps=100))
    with pytest.raises(SolverError, match=r'scenario 1 of the batch.*budget of 100 steps'):
        simulate_batch([s.with_overrides({'impact.duration': 0.001}), s], workers=1,
                       options=SolverOptions(max_steps=100))
    dyn = ArmDynamics(s)
    with pytest.raises(SolverError, match='budget of 50 steps'):
        integrate(dyn.derivative_function(), 0.0, dyn.initial_state(), 0.05,
                  SolverOptions(max_steps=50))
