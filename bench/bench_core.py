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
Benchmarks of the physics core, each against baselines measured in the same run.

Run with ``.venv/bin/python bench/bench_core.py`` (``--only single|batch|hic|live``,
``--quick`` for a run of a few seconds: fewer repeats, a smaller batch, no Radau). Each
section prints the machine, the accuracy against the baseline, the speed ratios, and the
absolute figure beside its target:

- ``single``: one 50 ms reference-arm impact, locked and free, with the compiled kernel,
  against the interpreted path and scipy's LSODA and Radau on the same equations (rtol
  1e-9, atol 1e-12, max_step 1e-5: the accuracy reference). Targets: under 2 ms, at least
  50x LSODA, peak force within 0.3 % and HIC36 within 1 % of Radau.
- ``batch``: 1000 varied 50 ms impacts on all cores, compiled against the interpreted
  lockstep batch. Target: under 0.5 s.
- ``hic``: HIC36 of 1 s at 20 kHz, compiled and numpy, against all sample pairs.
- ``live``: the live simulator alone (arm_sim's core), compiled against interpreted, in
  simulated seconds per wall second.

Timings are medians of repeats, wall clock and this process's CPU time. Nothing here is a
test: timings depend on the machine and its load, printed with each section.
"""

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np
from safe_linkage import hic, load_scenario, simulate, simulate_batch
from safe_linkage.core import kernel
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.injury import _hic
from scipy.integrate import solve_ivp


def machine() -> str:
    """Return the CPU, its cores, the load average and the versions that matter."""
    model = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            model = next(line.split(':', 1)[1].strip() for line in stream
                         if line.startswith('model name'))
    except (OSError, StopIteration):
        pass
    import numba
    load = ', '.join(f'{v:.2f}' for v in os.getloadavg())
    return (f'{model}, {os.cpu_count()} cores, load average {load}; Python '
            f'{platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}')


def timed(fn, repeat):
    """Return (median wall seconds, median CPU seconds, last result) of ``repeat`` calls."""
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        cpu, start = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), statistics.median(cpus), out


def met(ok: bool) -> str:
    return 'met' if ok else 'NOT MET'


def baseline_solve(scenario, method):
    """Solve the same equations with scipy solve_ivp: rtol 1e-9, max_step 1e-5."""
    dyn = ArmDynamics(scenario)
    f = dyn.derivative_function()
    sol = solve_ivp(lambda t, y: f(t, y)[:6], (0.0, scenario.impact.duration),
                    dyn.initial_state(), method=method, rtol=1e-9, atol=1e-12, max_step=1e-5)
    out = np.array([f(t, y) for t, y in zip(sol.t, sol.y.T)])
    return float(np.max(out[:, 6])), hic(sol.t, out[:, 5], 0.036).value


def bench_single(quick):
    repeat = 5 if quick else 30
    methods = ('LSODA',) if quick else ('Radau', 'LSODA')
    print(f'== one 50 ms reference-arm impact: the compiled kernel against the interpreted '
          f'path and scipy solve_ivp ({", ".join(methods)}; rtol 1e-9, atol 1e-12, max_step '
          f'1e-5); median of {repeat}')
    print(f'   machine: {machine()}')
    for label, overrides in (('locked', {'linkage.locked': True}),
                             ('free, x_so = 20 mm', {'linkage.preload': 0.02})):
        s = load_scenario('reference_arm', dict(overrides, **{'impact.duration': 0.05}))
        ours_t, ours_cpu, ours = timed(lambda: simulate(s, kernel='compiled'), repeat)
        slow_t, _, slow = timed(lambda: simulate(s, kernel='numpy'), max(3, repeat // 5))
        print(f'-- {label}: compiled {1e3 * ours_t:.3f} ms wall, {1e3 * ours_cpu:.3f} ms CPU '
              f'({ours.stats.steps} steps, {ours.stats.evaluations} evaluations); target '
              f'under 2 ms: {met(ours_t < 2e-3)}')
        print(f'   interpreted {1e3 * slow_t:.2f} ms: compiled is {slow_t / ours_t:.1f}x '
              f'faster; peak force differs by '
              f'{abs(ours.summary.peak_force_n / slow.summary.peak_force_n - 1):.1e}')
        for method in methods:
            base_t, _, (peak, hic36) = timed(lambda: baseline_solve(s, method), 1)
            d_force = ours.summary.peak_force_n / peak - 1
            d_hic = ours.summary.hic36 / hic36 - 1
            ratio = base_t / ours_t
            print(f'   vs {method:5s} {1e3 * base_t:8.1f} ms: {ratio:7.1f}x faster '
                  + (f'(target 50x: {met(ratio >= 50)}); ' if method == 'LSODA' else '; ')
                  + f'peak force {100 * d_force:+.4f} % (target 0.3 %: '
                  f'{met(abs(d_force) <= 3e-3)}), HIC36 {100 * d_hic:+.4f} % (target 1 %: '
                  f'{met(abs(d_hic) <= 1e-2)})')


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


def bench_batch(quick):
    count = 200 if quick else 1000
    sample = count // 4
    workers = os.cpu_count()
    print(f'== batch of {count} varied 50 ms impacts (preload, lock, speed, payload, cover) '
          f'on {workers} worker processes')
    print(f'   machine: {machine()}')
    scenarios = varied_scenarios(count)
    batch_t, _, results = timed(lambda: simulate_batch(scenarios, workers=workers,
                                                       kernel='compiled'), 3)
    base_t, _, lockstep = timed(lambda: simulate_batch(scenarios[:sample], workers=workers,
                                                       kernel='numpy'), 1)
    rate, base_rate = count / batch_t, sample / base_t
    worst = max(abs(b.summary.peak_force_n / a.summary.peak_force_n - 1)
                for a, b in zip(lockstep, results))
    print(f'   compiled: {batch_t:.3f} s ({1e3 * batch_t / count:.3f} ms a case); '
          + (f'target for 1000 under 0.5 s: {met(batch_t < 0.5)}' if count == 1000 else
             f'projected for 1000: {1000 / rate:.2f} s (target 0.5 s)'))
    print(f'   interpreted lockstep batch, the first {sample}: {base_t:.2f} s '
          f'({1e3 * base_t / sample:.2f} ms a case); compiled is {rate / base_rate:.1f}x '
          f'faster')
    print(f'   largest peak-force difference compiled vs interpreted: {worst:.2e}')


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


def bench_hic(quick):
    fs = 20_000.0
    print('== HIC36 of 1 s of head acceleration sampled at 20 kHz (impact pulse plus noise)')
    print(f'   machine: {machine()}')
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 1.0, 1.0 / fs)
    accel_g = (120.0 * np.exp(-((t - 0.31) / 0.004) ** 2)
               + 25.0 * np.exp(-((t - 0.45) / 0.010) ** 2) + np.abs(rng.normal(0.0, 2.0, t.size)))
    compiled = kernel.load()
    ours_t, _, ours = timed(lambda: compiled.hic(t, accel_g, 0.036), 5 if quick else 20)
    numpy_t, _, by_numpy = timed(lambda: _hic(t, accel_g, 0.036), 3 if quick else 10)
    print(f'   compiled {1e3 * ours_t:.2f} ms (target under 20 ms: {met(ours_t < 0.02)}), '
          f'HIC36 = {ours[0]:.4f} [{ours[1]:.5f}, {ours[2]:.5f}] s')
    print(f'   numpy    {1e3 * numpy_t:.2f} ms: compiled is {numpy_t / ours_t:.1f}x faster; '
          f'difference {ours[0] - by_numpy[0]:+.1e}')
    if not quick:
        base_t, _, base = timed(lambda: naive_hic(t, accel_g, 0.036), 3)
        print(f'   baseline, all sample pairs: {1e3 * base_t:.1f} ms, HIC36 = {base:.4f}; '
              f'ratio {base_t / ours_t:.1f}x; ours - baseline = {ours[0] - base:+.2e} '
              f'(continuous t1, t2 can only add)')


def live_rate(kernel_name, sim_seconds):
    """Return simulated seconds per wall and per CPU second of LiveSimulator alone."""
    from safe_linkage.core.live import LiveSimulator, SamplingSettings
    from safe_linkage.core.motion import MotionSettings
    sim = LiveSimulator(load_scenario('reference_arm'), MotionSettings(tip_speed=2.0),
                        SamplingSettings(), kernel=kernel_name)
    cpu, start = time.process_time(), time.perf_counter()
    while sim.t < sim_seconds:
        sim.advance(sim.t + 0.02)
    return sim.t / (time.perf_counter() - start), sim.t / (time.process_time() - cpu)


def bench_live(quick):
    sim_s = 4.1 if quick else 3 * 4.1
    print(f"== the live simulator alone (arm_sim's core, no ROS): {sim_s:g} s of motion "
          f'cycles (rest, approach, impact, stop, return)')
    print(f'   machine: {machine()}')
    wall_c, cpu_c = live_rate('compiled', sim_s)
    wall_i, cpu_i = live_rate('numpy', sim_s)
    print(f'   compiled    {wall_c:6.2f} x real time ({cpu_c:.2f} simulated s per CPU s, '
          f'{100 / cpu_c:.1f} % of a core at real time)')
    print(f'   interpreted {wall_i:6.2f} x real time ({cpu_i:.2f} simulated s per CPU s, '
          f'{100 / cpu_i:.1f} % of a core at real time); compiled is {cpu_c / cpu_i:.1f}x '
          f'less CPU')


SECTIONS = {'single': bench_single, 'batch': bench_batch, 'hic': bench_hic,
            'live': bench_live}

if __name__ == '__main__':
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--only', choices=sorted(SECTIONS), action='append')
    parser.add_argument('--quick', action='store_true',
                        help='a run of a few seconds: fewer repeats, smaller sizes, no Radau')
    args = parser.parse_args()
    start = time.perf_counter()
    if kernel.load() is None:
        sys.exit('error: the compiled kernel is unavailable (see the warning above)')
    print(f'(compiled kernel loaded in {time.perf_counter() - start:.2f} s)')
    for name in args.only or list(SECTIONS):
        SECTIONS[name](args.quick)
