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
Benchmark of a large sweep with the compiled kernel, against the interpreted path in the same run.

Run with ``.venv/bin/python bench/bench_sweep.py`` (100,000 cases of 50 ms impacts over
preload, cover, speed and payload, written to a CSV file; ``--cases 10000`` runs a smaller
grid of the same ranges; ``--quick`` 2,000 cases, a run of a few seconds). Baselines from the
same run: the interpreted sweep (``kernel='numpy'``, lockstep batches) on a smaller grid of
the same ranges (``--baseline-cases``), and ``simulate()`` interpreted one by one on a
sample of the sweep's own cases, whose summary figures the sweep's rows must reproduce (the
largest relative difference is printed). It prints the machine, the sweep's wall and CPU
time (this process and its workers) per case, the ratio to the interpreted sweep, and the
time projected for 100,000 cases against the 30 s target. Nothing here is a test: timings
depend on the machine and on its load.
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
from safe_linkage.core.kernel import load
from safe_linkage.studies.sweep import grid_cases, grid_size

FULL = 100_000
TARGET_S = 30.0


def axis_counts(cases: int):
    """Return (preloads, covers, speeds, payloads): 25 x 4 x 25 x 40 at 100,000 cases."""
    if cases >= 2500:
        return 25, 4, 25, max(1, round(cases / 2500))
    if cases >= 100:
        return 25, 4, max(1, round(cases / 100)), 1
    return max(1, round(cases / 4)), 4, 1, 1


def make_grid(cases: int):
    """Return the grid of about ``cases`` cases over the benchmark's ranges."""
    preloads, covers, speeds, payloads = axis_counts(cases)
    grid = {'linkage.preload': tuple(np.linspace(0.0, 0.06, preloads)),
            'cover.thickness': (0.0, 0.005, 0.01, 0.02)[:covers],
            'impact.speed': tuple(np.linspace(0.5, 2.5, speeds)),
            'arm.payload': tuple(np.linspace(0.0, 2.0, payloads))}
    return {k: tuple(float(v) for v in values) for k, values in grid.items()}


def figures():
    """Return the float fields of the summary, the figures compared."""
    return [*FIGURE_NAMES,
            *(name for name, kind in ImpactSummary.__annotations__.items() if kind is float)]


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timed_sweep(base, grid, workers: int, kernel: str):
    """Run a sweep with a CSV file; return (rows, wall s, CPU s, CSV bytes)."""
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, 'sweep.csv')
        cpu_start = _cpu_seconds()
        start = time.perf_counter()
        rows = sweep(base, grid, workers=workers, out=out, kernel=kernel)
        wall = time.perf_counter() - start
        # CPU time of this process and of the finished worker processes: what the sweep
        # costs whatever share of the cores other jobs take.
        cpu = _cpu_seconds() - cpu_start
        size = os.path.getsize(out)
    return rows, wall, cpu, size


def worst_difference(rows, picks, singles):
    """Return the largest relative difference of the sample's figures, and where."""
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
    return worst, where


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=int, default=FULL,
                        help='sweep size, rounded to a whole grid (default 100,000)')
    parser.add_argument('--baseline-cases', type=int, default=2000,
                        help='size of the interpreted sweep of the same ranges')
    parser.add_argument('--sample', type=int, default=100,
                        help='cases run one by one (interpreted) for the comparison')
    parser.add_argument('--workers', type=int, default=os.cpu_count())
    parser.add_argument('--quick', action='store_true',
                        help='2,000 cases, 200 interpreted, a sample of 20: a few seconds')
    args = parser.parse_args()
    if args.quick:
        args.cases, args.baseline_cases, args.sample = 2000, 200, 20
    if load() is None:
        raise SystemExit('error: the compiled kernel is unavailable (see the warning above)')

    base = load_scenario('reference_arm', {'impact.duration': 0.05})
    grid = make_grid(args.cases)
    total = grid_size(grid)
    model = next((line.split(':', 1)[1].strip() for line in open('/proc/cpuinfo')
                  if line.startswith('model name')), '?')
    load_before = os.getloadavg()
    print(f'== sweep of {total} 50 ms impacts ({" x ".join(str(len(v)) for v in grid.values())}'
          f' over {", ".join(grid)}) with CSV, on {args.workers} worker processes; '
          f'{model}, {os.cpu_count()} cores, load average {load_before[0]:.2f}')

    picks = np.unique(np.linspace(0, total - 1, min(args.sample, total)).astype(int))
    cases = [grid_cases(grid, int(i), int(i) + 1)[0] for i in picks]
    singles = [simulate(base.with_overrides(dict(zip(grid, combo))), kernel='numpy').summary
               for combo in cases]
    small = make_grid(args.baseline_cases)
    _, base_wall, base_cpu, _ = timed_sweep(base, small, args.workers, 'numpy')
    base_total = grid_size(small)
    rows, wall, cpu, size = timed_sweep(base, grid, args.workers, 'compiled')
    load_after = os.getloadavg()
    worst, where = worst_difference(rows, picks, singles)
    projected = FULL * wall / total
    print(f'   compiled sweep: {total} cases in {wall:.1f} s = {total / wall:.0f} cases/s '
          f'({1e3 * wall / total:.3f} ms a case wall), CPU {cpu:.1f} s = '
          f'{1e3 * cpu / total:.3f} ms a case; CSV {size / 1e6:.1f} MB')
    print(f'   interpreted sweep (lockstep), {base_total} cases of the same ranges: '
          f'{base_wall:.1f} s wall, {1e3 * base_cpu / base_total:.3f} ms CPU a case; ratio '
          f'{(base_wall / base_total) / (wall / total):.1f}x wall, '
          f'{(base_cpu / base_total) / (cpu / total):.1f}x CPU')
    print(f'   projected for {FULL} cases: {projected:.0f} s wall here '
          f'({"meets" if projected <= TARGET_S else "misses"} the {TARGET_S:.0f} s target); '
          f'{FULL * cpu / total / args.workers:.0f} s on {args.workers} idle cores from the '
          f'CPU time')
    print(f'   load average (1 min) before {load_before[0]:.2f}, after {load_after[0]:.2f}')
    print(f'   worst relative difference sweep vs simulate() interpreted over {len(picks)} '
          f'cases and {len(figures())} figures: {worst:.2e}' + (f' ({where})' if where else ''))


if __name__ == '__main__':
    main()
