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

"""HIC and the CFC filter against closed forms, a brute-force search and invariants."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from safe_linkage.core.errors import DataError, ParameterError
from safe_linkage.core.injury import cfc_filter, GRAVITY, hic


def cumulative(t, a):
    return np.concatenate(([0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))))


def brute_force(t, a, window):
    """Best window over every pair of samples: the independent reference."""
    c = cumulative(t, a)
    best = 0.0
    for i in range(len(t) - 1):
        j = np.arange(i + 1, len(t))
        j = j[t[j] - t[i] <= window]
        if j.size:
            span = t[j] - t[i]
            best = max(best, float(np.max(span * ((c[j] - c[i]) / span) ** 2.5)))
    return best


def window_value(t, a, t1, t2):
    """HIC of one window of the linearly interpolated signal, integrated on its own."""
    inner = t[(t > t1) & (t < t2)]
    nodes = np.concatenate(([t1], inner, [t2]))
    values = np.interp(nodes, t, a)
    area = float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(nodes)))
    return (t2 - t1) * (area / (t2 - t1)) ** 2.5


def upsample(t, a, per_segment):
    fine = np.unique(np.concatenate(
        [np.linspace(t[i], t[i + 1], per_segment + 1) for i in range(len(t) - 1)]))
    return fine, np.interp(fine, t, a)


@pytest.mark.parametrize('duration, amplitude', [(0.002, 80.0), (0.010, 50.0), (0.036, 20.0)])
def test_constant_pulse_gives_duration_times_amplitude_to_the_2_5(duration, amplitude):
    ramp = 1e-9
    t = np.array([-0.01, 0.0, ramp, duration - ramp, duration, duration + 0.02])
    a = np.array([0.0, 0.0, amplitude, amplitude, 0.0, 0.0])
    result = hic(t, a, 0.036, unit='g')
    # The 1 ns ramps change the answer by about ramp/duration.
    assert result.value == pytest.approx(duration * amplitude ** 2.5, rel=1e-5)
    assert result.t2 - result.t1 <= 0.036 + 1e-15


@pytest.mark.parametrize('period, window', [(0.010, 0.036), (0.020, 0.015), (0.050, 0.036)])
def test_half_sine_gives_0_414646_t_a_to_the_2_5(period, window):
    assert 0.67 * period <= window
    amplitude = 60.0
    t = np.linspace(0.0, period, 20001)
    a = amplitude * np.sin(np.pi * t / period)
    result = hic(t, a, window, unit='g')
    assert result.value == pytest.approx(0.414646 * period * amplitude ** 2.5, rel=2e-6)
    # The optimal window is centred on the peak.
    assert 0.5 * (result.t1 + result.t2) == pytest.approx(period / 2, abs=1e-6 * period)


def test_mps2_and_g_units_agree():
    t = np.linspace(0.0, 0.01, 1001)
    a_g = 50.0 * np.sin(np.pi * t / 0.01)
    assert hic(t, a_g * GRAVITY, 0.036).value == pytest.approx(
        hic(t, a_g, 0.036, unit='g').value, rel=1e-12)


def test_resultant_of_several_axes_is_used():
    t = np.linspace(0.0, 0.01, 501)
    mag = 40.0 * np.sin(np.pi * t / 0.01)
    axes = np.column_stack((0.6 * mag, -0.8 * mag, 0.0 * mag))
    assert hic(t, axes, 0.036, unit='g').value == pytest.approx(
        hic(t, mag, 0.036, unit='g').value, rel=1e-12)


signals = st.integers(min_value=0, max_value=2 ** 32 - 1)


def random_signal(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 40))
    # n distinct times on a 2 µs grid over 80 ms: never fewer than 3 samples.
    t = np.sort(rng.choice(40_001, size=n, replace=False)) * 2e-6
    kind = seed % 3
    if kind == 0:
        a = np.abs(rng.normal(0.0, 20.0, t.size)) + 60.0 * np.exp(-((t - 0.04) / 0.008) ** 2)
    elif kind == 1:
        a = rng.exponential(15.0, t.size)
    else:
        a = 50.0 * np.abs(np.sin(t * rng.uniform(40.0, 400.0)))
    return t, a


@settings(deadline=None)
@given(signals, st.sampled_from([0.004, 0.015, 0.036]))
def test_hic_beats_brute_force_with_a_real_feasible_window(seed, window):
    t, a = random_signal(seed)
    assert t.size >= 3   # every example is a real signal: none is passed over
    result = hic(t, a, window, unit='g')
    # The reported window is feasible and its value is what the test computes for it.
    assert t[0] <= result.t1 < result.t2 <= t[-1]
    assert result.t2 - result.t1 <= window * (1 + 1e-12)
    assert result.value == pytest.approx(window_value(t, a, result.t1, result.t2), rel=1e-9)
    # It is at least as good as every pair of samples, and every pair on a fine grid.
    assert result.value >= brute_force(t, a, window) * (1 - 1e-12)
    fine_t, fine_a = upsample(t, a, 12)
    assert result.value >= brute_force(fine_t, fine_a, window) * (1 - 1e-9)


def dense_signal(seed):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 0.1, int(rng.integers(300, 600))))
    t = t[np.concatenate(([True], np.diff(t) > 1e-7))]
    a = np.abs(rng.normal(0.0, rng.uniform(0.0, 5.0), t.size))
    for _ in range(int(rng.integers(1, 5))):
        a += rng.uniform(20.0, 100.0) * np.exp(
            -((t - rng.uniform(0.0, 0.1)) / rng.uniform(0.001, 0.01)) ** 2)
    return t, a


@settings(deadline=None, max_examples=max(5, settings().max_examples // 4))
@given(signals, st.sampled_from([0.005, 0.015, 0.036]))
def test_hic_of_densely_sampled_pulses_beats_brute_force(seed, window):
    t, a = dense_signal(seed)
    result = hic(t, a, window, unit='g')
    assert result.t2 - result.t1 <= window * (1 + 1e-12)
    assert result.value == pytest.approx(window_value(t, a, result.t1, result.t2), rel=1e-9)
    fine_t, fine_a = upsample(t, a, 3)
    assert result.value >= brute_force(fine_t, fine_a, window) * (1 - 1e-9)


@settings(deadline=None)
@given(signals, st.floats(min_value=-5.0, max_value=5.0))
def test_time_shift_changes_nothing(seed, shift):
    t, a = random_signal(seed)
    base = hic(t, a, 0.015, unit='g')
    moved = hic(t + shift, a, 0.015, unit='g')
    assert moved.value == pytest.approx(base.value, rel=1e-6)
    again = window_value(t + shift, a, moved.t1, moved.t2)
    assert again == pytest.approx(moved.value, rel=1e-6)


@settings(deadline=None)
@given(signals, st.floats(min_value=0.001, max_value=0.05),
       st.floats(min_value=1.0, max_value=3.0))
def test_longer_window_never_lowers_hic(seed, window, factor):
    t, a = random_signal(seed)
    longer = hic(t, a, window * factor, unit='g').value
    assert longer >= hic(t, a, window, unit='g').value * (1 - 1e-12)


@settings(deadline=None)
@given(signals, st.floats(min_value=0.01, max_value=100.0))
def test_scaling_acceleration_by_k_scales_hic_by_k_to_the_2_5(seed, k):
    t, a = random_signal(seed)
    assert hic(t, k * a, 0.036, unit='g').value == pytest.approx(
        k ** 2.5 * hic(t, a, 0.036, unit='g').value, rel=1e-9)


def test_bad_input_names_the_quantity():
    t = np.linspace(0, 0.01, 11)
    with pytest.raises(ParameterError,
                       match=r'HIC window = 0.0 s is invalid; valid range: \(0, inf\) s'):
        hic(t, t, 0.0)
    with pytest.raises(DataError, match='increase strictly'):
        hic(np.array([0.0, 0.002, 0.001]), np.ones(3), 0.036)
    with pytest.raises(DataError, match='not finite'):
        hic(t, np.where(t > 0.005, np.nan, 1.0), 0.036)
    with pytest.raises(DataError, match='11 samples but acceleration has 10'):
        hic(t, np.ones(10), 0.036)
    with pytest.raises(ParameterError, match='acceleration unit'):
        hic(t, t, 0.036, unit='ft/s2')


def cfc_gain(frequency, cfc=1000.0, fs=100_000.0):
    t = np.arange(0.0, 0.2, 1.0 / fs)
    x = np.sin(2 * np.pi * frequency * t)
    y = cfc_filter(t, x, cfc)
    middle = slice(len(t) // 4, 3 * len(t) // 4)
    return np.max(np.abs(y[middle])) / np.max(np.abs(x[middle]))


def test_cfc_1000_stays_in_the_j211_pass_band_and_halves_at_its_corner():
    # SAE J211 CFC 1000 pass band: within +0.5 / -1 dB up to 1000 Hz.
    for f in (10.0, 300.0, 1000.0):
        gain_db = 20 * math.log10(cfc_gain(f))
        assert -1.0 <= gain_db <= 0.5
    # Forward and backward through a Butterworth whose -3 dB point is 2.0775 * CFC.
    assert cfc_gain(2077.5) == pytest.approx(0.5, rel=2e-3)
    assert cfc_gain(10_000.0) < 0.01


@pytest.mark.parametrize('frequency', [500.0, 1500.0, 3000.0, 6000.0])
def test_cfc_1000_gain_is_a_2_pole_butterworth_run_both_ways(frequency):
    # The model's filter: a 2-pole Butterworth with corner 2.0775 CFC, made digital by the
    # bilinear transform warped at the corner, so |H|² = 1 / (1 + (tan(pi f / fs) /
    # tan(pi fc / fs))^(2 n)) with n = 2; run forward and backward the gain is |H|². The
    # pass band and the corner alone do not tell the order (any Butterworth halves there).
    # 2e-3: the steady-state amplitude measured over the middle of a 0.2 s record.
    fs, corner = 100_000.0, 2.0775 * 1000.0
    ratio = math.tan(math.pi * frequency / fs) / math.tan(math.pi * corner / fs)
    assert cfc_gain(frequency, fs=fs) == pytest.approx(1.0 / (1.0 + ratio ** 4), rel=2e-3)


def test_cfc_filter_has_zero_phase_and_unit_dc_gain():
    fs = 20_000.0
    t = np.arange(0.0, 0.1, 1.0 / fs)
    pulse = 100.0 * np.exp(-((t - 0.05) / 0.003) ** 2)
    out = cfc_filter(t, pulse + 3.0, 1000)
    assert t[np.argmax(out)] == pytest.approx(0.05, abs=1.0 / fs)
    assert out[:50] == pytest.approx(np.full(50, 3.0), rel=1e-6)


def test_cfc_filter_rejects_what_it_cannot_filter():
    t = np.sort(np.random.default_rng(0).uniform(0, 0.1, 1000))
    with pytest.raises(DataError, match='uniform sampling'):
        cfc_filter(t, np.ones_like(t), 1000)
    t = np.arange(0, 0.1, 1e-3)
    with pytest.raises(ParameterError, match='CFC class = 1000'):
        cfc_filter(t, np.ones_like(t), 1000)


def abs_interp_integral(t, a, t1, t2):
    """Integral of |linear interpolant of a| over [t1, t2], segment by segment in closed form."""
    nodes = np.concatenate(([t1], t[(t > t1) & (t < t2)], [t2]))
    v = np.interp(nodes, t, a)
    v0, v1, h = v[:-1], v[1:], np.diff(nodes)
    same = v0 * v1 >= 0.0
    # A segment through zero holds two triangles: (v0² + v1²) / (2 (|v0| + |v1|)) h.
    with np.errstate(divide='ignore', invalid='ignore'):
        cross = (v0 * v0 + v1 * v1) / (2.0 * (np.abs(v0) + np.abs(v1))) * h
    return float(np.sum(np.where(same, 0.5 * np.abs(v0 + v1) * h, cross)))


def test_signed_single_axis_signal_uses_the_magnitude_of_its_interpolant():
    t = np.array([0.0, 1.0, 2.0, 3.0]) * 1e-3
    a = np.array([0.0, 100.0, -100.0, 0.0])
    result = hic(t, a, 0.036, unit='g')
    # Brute force over every pair of a 1 µs grid of |interp(a)| (the grid holds the 1.5 ms
    # crossing, so its trapezoids are exact); the continuous optimum can only beat it, by
    # at most the grid's resolution (0.1 % here).
    fine = np.linspace(0.0, 3e-3, 3001)
    reference = brute_force(fine, np.abs(np.interp(fine, t, a)), 0.036)
    assert reference == pytest.approx(63.9, abs=0.05)  # the figure quoted for this case
    assert reference * (1 - 1e-12) <= result.value <= reference * (1 + 1e-3)
    span = result.t2 - result.t1
    assert result.value == pytest.approx(
        span * (abs_interp_integral(t, a, result.t1, result.t2) / span) ** 2.5, rel=1e-9)


@settings(deadline=None)
@given(signals, st.sampled_from([0.004, 0.015, 0.036]))
def test_signed_signals_beat_brute_force_on_the_magnitude_of_the_interpolant(seed, window):
    t, a = random_signal(seed)
    assert t.size >= 3   # every example is a real signal: none is passed over
    rng = np.random.default_rng(seed + 1)
    a = a * rng.choice([-1.0, 1.0], a.size)
    result = hic(t, a, window, unit='g')
    assert result.t2 - result.t1 <= window * (1 + 1e-12)
    span = result.t2 - result.t1
    # Every signal drawn is nonzero somewhere, so its best window has a length.
    assert span > 0
    assert result.value == pytest.approx(
        span * (abs_interp_integral(t, a, result.t1, result.t2) / span) ** 2.5, rel=1e-9)
    # Every pair of a fine grid, the integral of |interp(a)| between grid points in closed
    # form (so a crossing between grid points is not smeared by a trapezoid).
    fine_t = np.unique(np.concatenate(
        [np.linspace(t[i], t[i + 1], 13) for i in range(len(t) - 1)]))
    cum = np.concatenate(([0.0], np.cumsum(
        [abs_interp_integral(t, a, lo, hi) for lo, hi in zip(fine_t[:-1], fine_t[1:])])))
    best = 0.0
    for i in range(len(fine_t) - 1):
        j = np.arange(i + 1, len(fine_t))
        j = j[fine_t[j] - fine_t[i] <= window]
        if j.size:
            span = fine_t[j] - fine_t[i]
            best = max(best, float(np.max(span * ((cum[j] - cum[i]) / span) ** 2.5)))
    assert result.value >= best * (1 - 1e-9)


@pytest.mark.parametrize('scale_t, scale_a, message', [
    (1.0, 1e300, 'acceleration magnitude'),
    (1e300, 1.0, 'time reaches'),
    (1e-14, 1.0, 'apart; valid range: at least 1e-12 s'),
])
def test_values_beyond_floating_point_reach_are_refused(scale_t, scale_a, message):
    t = np.array([0.0, 1.0, 2.0, 3.0]) * 1e-3 * scale_t
    a = np.array([0.0, 100.0, -100.0, 0.0]) * scale_a
    with pytest.raises(DataError, match=message):
        hic(t, a, 0.036)


def varied_pulse(seed):
    """Return a random pulse: sparse or dense, signed single-axis or 3-axis."""
    rng = np.random.default_rng(seed)
    kind = seed % 4
    n = int(rng.integers(4, 40)) if kind < 2 else int(rng.integers(100, 400))
    # n distinct times on a 2 µs grid over 5-80 ms: never fewer than 4 samples.
    length = rng.uniform(0.005, 0.08)
    t = np.sort(rng.choice(int(length / 2e-6) + 1, size=n, replace=False)) * 2e-6
    span = t[-1] - t[0]
    pulse = np.zeros(t.size)
    for _ in range(int(rng.integers(1, 4))):
        centre, width = rng.uniform(t[0], t[-1]), rng.uniform(0.02, 0.3) * span
        pulse += rng.uniform(10.0, 100.0) * np.exp(-((t - centre) / width) ** 2)
    if kind in (0, 2):
        # Signed single axis: a ringing pulse with noise, crossing zero between samples.
        ringing = np.cos(2 * np.pi * rng.uniform(1.0, 8.0) * (t - t[0]) / span)
        return t, pulse * ringing + rng.normal(0.0, 3.0, t.size)
    # Three axes: the resultant of a pulse shared out over the axes, plus noise.
    share = rng.dirichlet(np.ones(3))
    return t, np.sqrt(share)[None, :] * pulse[:, None] + rng.normal(0.0, 3.0, (t.size, 3))


def interpolant_magnitude(t, accel):
    """|a(t)| of the signal as HIC defines it: |interp| for one axis, interp of |a| for more."""
    if accel.ndim == 2:
        mag = np.sqrt(np.sum(accel * accel, axis=1))
        return lambda lo, hi: window_area(t, mag, lo, hi)
    return lambda lo, hi: abs_interp_integral(t, accel, lo, hi)


def window_area(t, a, t1, t2):
    nodes = np.concatenate(([t1], t[(t > t1) & (t < t2)], [t2]))
    v = np.interp(nodes, t, a)
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(nodes)))


def reference_hic(t, accel, window, per_segment=8):
    """
    Return the definition evaluated by brute force, then refined: the reference.

    Every pair of a grid (the samples and ``per_segment - 1`` points inside each segment),
    its best pair then refined by Nelder-Mead over continuous ends, all with the test's own
    integral of the interpolant. The result is the HIC of a real window of at most
    ``window``, and at least the best of the grid.
    """
    from scipy.optimize import minimize

    area_of = interpolant_magnitude(t, accel)
    grid = np.unique(np.concatenate(
        [np.linspace(t[i], t[i + 1], per_segment + 1) for i in range(len(t) - 1)]))
    cum = np.concatenate(([0.0], np.cumsum([area_of(lo, hi)
                                            for lo, hi in zip(grid[:-1], grid[1:])])))
    best, pair = 0.0, (grid[0], grid[0])
    for i in range(len(grid) - 1):
        j = np.arange(i + 1, len(grid))
        j = j[grid[j] - grid[i] <= window]
        if j.size:
            span = grid[j] - grid[i]
            h = span * ((cum[j] - cum[i]) / span) ** 2.5
            k = int(np.argmax(h))
            if h[k] > best:
                best, pair = float(h[k]), (grid[i], grid[j[k]])

    def feasible(x):
        t1 = min(max(x[0], t[0]), t[-1])
        t2 = min(max(x[1], t1), t[-1], t1 + window)
        return t1, t2

    def negative_hic(x):
        t1, t2 = feasible(x)
        if t2 <= t1:
            return 0.0
        return -(t2 - t1) * (max(area_of(t1, t2), 0.0) / (t2 - t1)) ** 2.5

    if best > 0.0:
        step = float(np.min(np.diff(grid)))
        start = np.array(pair) + np.array([[0, 0], [step, 0], [0, -step]]) * 0.5
        found = minimize(negative_hic, pair, method='Nelder-Mead',
                         options={'initial_simplex': start, 'xatol': 1e-13, 'fatol': 1e-15,
                                  'maxiter': 2000})
        best = max(best, -float(found.fun))
    return best


@settings(deadline=None, max_examples=max(10, settings().max_examples // 2))
@given(signals, st.sampled_from([0.004, 0.015, 0.036]))
def test_hic_equals_the_definition_by_brute_force_on_varied_pulses(seed, window):
    t, accel = varied_pulse(seed)
    assert t.size >= 4
    result = hic(t, accel, window, unit='g')
    # From above: the value is that of the window it reports, integrated here on its own;
    # 1e-9 is the rounding of two sums of a few hundred trapezoids.
    span = result.t2 - result.t1
    # Every pulse drawn is nonzero somewhere (noise at least), so its window has a length.
    assert 0.0 < span <= window * (1 + 1e-12)
    area = interpolant_magnitude(t, accel)(result.t1, result.t2)
    assert result.value == pytest.approx(span * (area / span) ** 2.5, rel=1e-9)
    # From below: never short of the reference, a real window found by brute force over a
    # fine grid and refined; the same 1e-9 for rounding. Together: the maximum.
    assert result.value >= reference_hic(t, accel, window) * (1 - 1e-9)
