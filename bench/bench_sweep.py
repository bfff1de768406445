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
preload, cover, speed and payload; ``--cases 10000`` runs a smaller grid of the same
ranges). It prints the sweep's cases per second beside the rate of ``simulate()`` called
one by one in one process on a sample of the same cases, their ratio, the time projected
for 100,000 cases against the 2-minute target, the machine's load average, and the
largest relative difference of the sample's summary figures between the two.
Nothing here is a test: timings depend on the machine and on its load.
"""

import argparse
import os
import resource
import tempfile
import time

import numpy as np
from safe_linkage import load_scenario, simulate, sweep
from safe_linkage.core.impact import ImpactSummary
from safe_linkage.core.injury import FIGURE_NAMES
from safe_linkage.studies.sweep import grid_cases, grid_size

FULL = 100_000


def axis_counts(cases: int):
    """Return (preloads, covers, speeds, payloads): 25 x 4 x 25 x 40 at 100,000 cases."""
    if cases >= 2500:
        return 25, 4, 25, max(1, round(cases / 2500))
    if cases >= 100:
        return 25, 4, max(1, round(cases / 100)), 1
    return max(1, round(cases / 4)), 4, 1, 1


def figures():
    """Return the float fields of the summary, the figures compared."""
    return [*FIGURE_NAMES,
            *(name for name, kind in ImpactSummary.__annotations__.items() if kind is float)]


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=int, default=FULL,
                        help='sweep size, rounded to a whole grid (default 100,000)')
    parser.add_argument('--sample', type=int, default=100,
                        help='cases run one by one for the baseline and the comparison')
    parser.add_argument('--workers', type=int, default=os.cpu_count())
    args = parser.parse_args()

    preloads, covers, speeds, payloads = axis_counts(args.cases)
    base = load_scenario('reference_arm', {'impact.duration': 0.05})
    grid = {'linkage.preload': tuple(np.linspace(0.0, 0.06, preloads)),
            'cover.thickness': (0.0, 0.005, 0.01, 0.02)[:covers],
            'impact.speed': tuple(np.linspace(0.5, 2.5, speeds)),
            'arm.payload': tuple(np.linspace(0.0, 2.0, payloads))}
    grid = {k: tuple(float(v) for v in values) for k, values in grid.items()}
    total = grid_size(grid)
    load_before = os.getloadavg()
    print(f'== sweep of {total} 50 ms impacts ({preloads} preloads x {covers} covers x '
          f'{speeds} speeds x {payloads} payloads) on {args.workers} worker processes, '
          f'{os.cpu_count()} cores, load average {load_before[0]:.2f}')

    picks = np.unique(np.linspace(0, total - 1, min(args.sample, total)).astype(int))
    cases = [grid_cases(grid, int(i), int(i) + 1)[0] for i in picks]
    scenarios = [base.with_overrides(dict(zip(grid, combo))) for combo in cases]
    start = time.perf_counter()
    singles = [simulate(s).summary for s in scenarios]
    single_t = time.perf_counter() - start
    single_rate = len(scenarios) / single_t

    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, 'sweep.csv')
        cpu_start = _cpu_seconds()
        start = time.perf_counter()
        rows = sweep(base, grid, workers=args.workers, out=out)
        sweep_t = time.perf_counter() - start
        # CPU time of this process and of the finished worker processes: what the sweep
        # costs whatever share of the cores other jobs take.
        sweep_cpu = _cpu_seconds() - cpu_start
        size = os.path.getsize(out)
    load_after = os.getloadavg()
    rate = total / sweep_t
    worst, where = 0.0, ''
    for i, single in zip(picks, singles):
        for name in figures():
            ref, got = getattr(single, name), rows[i][name]
            if ref is None or got is None:
                continue
            # Relative, with 1e-12 of absolute slack for figures that are zero.
            diff = abs(got - ref) / max(abs(ref), 1e-12) if abs(got - ref) > 1e-12 else 0.0
            if diff > worst:
                worst, where = diff, f'{name} of case {i}'
    projected = FULL / rate
    print(f'   baseline, simulate() one by one in one process: {len(scenarios)} cases in '
          f'{single_t:.2f} s = {single_rate:.1f} cases/s ({1e3 / single_rate:.2f} ms a case)')
    print(f'   sweep: {total} cases in {sweep_t:.1f} s = {rate:.1f} cases/s '
          f'({1e3 / rate:.3f} ms a case wall, {1e3 * args.workers / rate:.2f} ms of one '
          f'core), CSV {size / 1e6:.1f} MB')
    print(f'   CPU time of the sweep (this process and its workers): {sweep_cpu:.1f} s = '
          f'{1e3 * sweep_cpu / total:.2f} ms a case; {FULL} cases on {args.workers} idle '
          f'cores would take about {FULL * sweep_cpu / total / args.workers:.0f} s')
    print(f'   ratio sweep / one by one: {rate / single_rate:.1f}x')
    print(f'   projected for {FULL} cases: {projected:.0f} s '
          f'({"meets" if projected <= 120.0 else "misses"} the 2-minute target)')
    print(f'   load average (1 min) before {load_before[0]:.2f}, after {load_after[0]:.2f}')
    print(f'   worst relative difference sweep vs simulate() over {len(picks)} cases and '
          f'{len(figures())} figures: {worst:.2e}' + (f' ({where})' if where else ''))


if __name__ == '__main__':
    main()
