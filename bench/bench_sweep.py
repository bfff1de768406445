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
Benchmark of a large sweep against simulate() one by one, measured in the same run.

Run with ``.venv/bin/python bench/bench_sweep.py`` (100,000 cases of 50 ms impacts over
preload, cover, speed and payload; ``--payloads 4`` runs a tenth of it). It prints the
sweep's cases per second beside the rate of ``simulate()`` called one by one in one
process on a sample of the same cases, their ratio, the sweep's time against the
2-minute target, and the largest difference of the sample's figures between the two.
Nothing here is a test: timings depend on the machine.
"""

import argparse
import os
import tempfile
import time

import numpy as np
from safe_linkage import load_scenario, simulate, sweep
from safe_linkage.studies.sweep import grid_cases, grid_size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--payloads', type=int, default=40,
                        help='payload values (100,000 cases at 40, the default)')
    parser.add_argument('--sample', type=int, default=100,
                        help='cases run one by one for the baseline')
    parser.add_argument('--workers', type=int, default=os.cpu_count())
    args = parser.parse_args()

    base = load_scenario('reference_arm', {'impact.duration': 0.05})
    grid = {'linkage.preload': tuple(np.linspace(0.0, 0.06, 25)),
            'cover.thickness': (0.0, 0.005, 0.01, 0.02),
            'impact.speed': tuple(np.linspace(0.5, 2.5, 25)),
            'arm.payload': tuple(np.linspace(0.0, 2.0, args.payloads))}
    grid = {k: tuple(float(v) for v in values) for k, values in grid.items()}
    total = grid_size(grid)
    print(f'== sweep of {total} 50 ms impacts (25 preloads x 4 covers x 25 speeds x '
          f'{args.payloads} payloads) on {args.workers} worker processes')

    picks = np.linspace(0, total - 1, args.sample).astype(int)
    cases = [grid_cases(grid, int(i), int(i) + 1)[0] for i in picks]
    scenarios = [base.with_overrides(dict(zip(grid, combo))) for combo in cases]
    start = time.perf_counter()
    singles = [simulate(s).summary for s in scenarios]
    single_t = time.perf_counter() - start
    single_rate = len(scenarios) / single_t

    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, 'sweep.csv')
        start = time.perf_counter()
        rows = sweep(base, grid, workers=args.workers, out=out)
        sweep_t = time.perf_counter() - start
        size = os.path.getsize(out)
    rate = total / sweep_t
    worst_force = max(abs(rows[i]['peak_force_n'] / s.peak_force_n - 1)
                      for i, s in zip(picks, singles))
    worst_hic = max(abs(rows[i]['hic36'] / s.hic36 - 1) for i, s in zip(picks, singles)
                    if s.hic36 > 0)
    print(f'   baseline, simulate() one by one in one process: {len(scenarios)} cases in '
          f'{single_t:.2f} s = {single_rate:.1f} cases/s ({1e3 / single_rate:.2f} ms a case)')
    print(f'   sweep: {total} cases in {sweep_t:.1f} s = {rate:.1f} cases/s '
          f'({1e3 / rate:.3f} ms a case wall, {1e3 * args.workers / rate:.2f} ms of one '
          f'core), CSV {size / 1e6:.1f} MB')
    print(f'   ratio sweep / one by one: {rate / single_rate:.1f}x')
    target = 120.0 * total / 100_000
    print(f'   target {target:.0f} s for {total} cases (2 minutes for 100,000): '
          f'{"met" if sweep_t <= target else "not met"}')
    print(f'   largest difference sweep vs simulate() on the sample: peak force '
          f'{worst_force:.2e}, HIC36 {worst_hic:.2e} (relative)')


if __name__ == '__main__':
    main()
