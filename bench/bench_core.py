#!/usr/bin/env python3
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
Benchmarks of the physics core, each against a baseline measured in the same run.

Run with ``.venv/bin/python bench/bench_core.py`` (``--only single|batch|hic``). Each
section prints the accuracy against the baseline, the speed ratio, and the absolute figure
beside its target. Nothing here is a test: timings depend on the machine.
"""

import argparse
import os
import statistics
import time

import numpy as np
from safe_linkage import hic, load_scenario, simulate, simulate_batch
from safe_linkage.core.dynamics import ArmDynamics
from scipy.integrate import solve_ivp


def timed(fn, repeat):
    """Return (median seconds, last result) of ``repeat`` calls."""
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def baseline_solve(scenario, method):
    """Solve the same equations with scipy solve_ivp: rtol 1e-9, max_step 1e-5."""
    dyn = ArmDynamics(scenario)
    f = dyn.derivative_function()
    sol = solve_ivp(lambda t, y: f(t, y)[:6], (0.0, scenario.impact.duration),
                    dyn.initial_state(), method=method, rtol=1e-9, atol=1e-12, max_step=1e-5)
    out = np.array([f(t, y) for t, y in zip(sol.t, sol.y.T)])
    return float(np.max(out[:, 6])), hic(sol.t, out[:, 5], 0.036).value


def bench_single():
    print('== one 50 ms reference-arm impact against scipy solve_ivp '
          '(rtol 1e-9, atol 1e-12, max_step 1e-5)')
    for label, overrides in (('locked', {'linkage.locked': True}),
                             ('free, x_so = 20 mm', {'linkage.preload': 0.02})):
        s = load_scenario('reference_arm', dict(overrides, **{'impact.duration': 0.05}))
        ours_t, ours = timed(lambda: simulate(s), 15)
        print(f'-- {label}: ours {1e3 * ours_t:.2f} ms ({ours.stats.steps} steps, '
              f'{ours.stats.evaluations} evaluations); goal under 5 ms: '
              f'{"met" if ours_t < 5e-3 else "not met"}')
        for method in ('Radau', 'LSODA'):
            base_t, (peak, hic36) = timed(lambda: baseline_solve(s, method), 1)
            d_force = ours.summary.peak_force_n / peak - 1
            d_hic = ours.summary.hic36 / hic36 - 1
            ratio = base_t / ours_t
            print(f'   vs {method:5s} {1e3 * base_t:8.1f} ms: {ratio:7.1f}x faster '
                  f'(target 50x vs Radau/LSODA: {"met" if ratio >= 50 else "not met"}); '
                  f'peak force {100 * d_force:+.3f} % (target 0.3 %: '
                  f'{"met" if abs(d_force) <= 3e-3 else "not met"}), HIC36 {100 * d_hic:+.3f} % '
                  f'(target 1 %: {"met" if abs(d_hic) <= 1e-2 else "not met"})')


def varied_scenarios(count, seed=0):
    base = load_scenario('reference_arm', {'impact.duration': 0.05})
    rng = np.random.default_rng(seed)
    return [base.with_overrides({
        'linkage.preload': float(rng.uniform(0.0, 0.06)),
        'linkage.locked': bool(rng.random() < 0.2),
        'impact.speed': float(rng.uniform(0.5, 2.5)),
        'arm.payload': float(rng.uniform(0.0, 2.0)),
        'cover.thickness': float(rng.choice([0.0, 0.005, 0.01, 0.02])),
    }) for _ in range(count)]


def bench_batch():
    count, sample = 1000, 100
    print(f'== batch of {count} varied 50 ms impacts (preload, lock, speed, payload, cover) '
          f'on {os.cpu_count()} cores')
    scenarios = varied_scenarios(count)
    batch_t, results = timed(lambda: simulate_batch(scenarios), 1)
    serial_t, serial = timed(lambda: [simulate(s) for s in scenarios[:sample]], 1)
    serial_full = serial_t * count / sample
    worst = max(abs(b.summary.peak_force_n / a.summary.peak_force_n - 1)
                for a, b in zip(serial, results))
    print(f'   simulate_batch: {batch_t:.2f} s (target under 10 s: '
          f'{"met" if batch_t < 10 else "not met"})')
    print(f'   baseline, simulate() one by one in one process: {serial_t:.2f} s for {sample}, '
          f'{serial_full:.1f} s for {count} by extrapolation; ratio {serial_full / batch_t:.1f}x')
    print(f'   largest peak-force difference batch vs single: {worst:.2e}')


def naive_hic(t, a, window):
    """Baseline: every pair of samples within the window, vectorised by lag."""
    c = np.concatenate(([0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))))
    lags = int(np.searchsorted(t, t[0] + window, side='right'))
    best = 0.0
    for k in range(1, lags):
        span = t[k:] - t[:-k]
        h = span * ((c[k:] - c[:-k]) / span) ** 2.5
        best = max(best, float(np.max(np.where(span <= window, h, 0.0))))
    return best


def bench_hic():
    fs = 20_000.0
    print('== HIC36 of 1 s of head acceleration sampled at 20 kHz (impact pulse plus noise)')
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 1.0, 1.0 / fs)
    accel_g = (120.0 * np.exp(-((t - 0.31) / 0.004) ** 2)
               + 25.0 * np.exp(-((t - 0.45) / 0.010) ** 2) + np.abs(rng.normal(0.0, 2.0, t.size)))
    ours_t, ours = timed(lambda: hic(t, accel_g, 0.036, unit='g'), 20)
    base_t, base = timed(lambda: naive_hic(t, accel_g, 0.036), 3)
    print(f'   ours {1e3 * ours_t:.2f} ms (target under 20 ms: '
          f'{"met" if ours_t < 0.02 else "not met"}), HIC36 = {ours.value:.4f} '
          f'[{ours.t1:.5f}, {ours.t2:.5f}] s')
    print(f'   baseline, all sample pairs: {1e3 * base_t:.1f} ms, HIC36 = {base:.4f}; '
          f'ratio {base_t / ours_t:.1f}x; ours - baseline = {ours.value - base:+.2e} '
          f'(continuous t1, t2 can only add)')


SECTIONS = {'single': bench_single, 'batch': bench_batch, 'hic': bench_hic}

if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--only', choices=sorted(SECTIONS), action='append')
    args = parser.parse_args()
    for name in args.only or list(SECTIONS):
        SECTIONS[name]()
