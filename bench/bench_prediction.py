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

"""
How close the preload controller's predicted HIC36 and peak force are to a simulated impact.

The controller interpolates a table of impacts computed at start-up (tip speeds 0.25-3 m/s,
preloads 0-60 mm: ``PREDICTION_SPEEDS`` and ``PREDICTION_PRELOADS`` of
:mod:`safe_linkage.core.preload.prediction`). Here the same table is built for the reference
arm (free linkage) with each payload, and its bilinear prediction is compared with a direct
``simulate()`` at the centre of every cell, where interpolation is worst, and at random
points. Printed: the median and largest relative errors, and the time the table took.

Run with ``.venv/bin/python bench/bench_prediction.py`` (``--quick``: one payload, a corner
of the table and five random points, a run of a few seconds).
"""

import argparse
import time

import numpy as np
from safe_linkage.core.impact import simulate_batch
from safe_linkage.core.preload.prediction import (impact_table, PREDICTION_PRELOADS,
                                                  PREDICTION_SPEEDS)
from safe_linkage.core.scenario import load_scenario


def main() -> None:
    """Print the prediction's errors for a few payloads."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true',
                        help='one payload, a 3 x 3 corner of the table, 5 random points')
    args = parser.parse_args()
    speeds, preloads = PREDICTION_SPEEDS, PREDICTION_PRELOADS
    payloads, count = (0.0, 1.0), 30
    if args.quick:
        speeds, preloads, payloads, count = speeds[-3:], preloads[:3], (0.0,), 5
    rng = np.random.default_rng(1)
    for payload in payloads:
        base = load_scenario('reference_arm').with_overrides(
            {'linkage.locked': False, 'arm.payload': payload})
        start = time.perf_counter()
        table = impact_table(base, speeds, preloads, workers=2)
        print(f'payload {payload:g} kg: table of {len(speeds)} x {len(preloads)} impacts in '
              f'{time.perf_counter() - start:.2f} s')
        centres = [(0.5 * (a + b), 0.5 * (c + d)) for a, b in zip(speeds, speeds[1:])
                   for c, d in zip(preloads, preloads[1:])]
        # Random points above 0.5 m/s, where the controller's prediction matters.
        randoms = [(rng.uniform(max(0.5, speeds[0]), speeds[-1]),
                    rng.uniform(preloads[0], preloads[-1])) for _ in range(count)]
        for label, points in (('cell centres', centres), ('random points', randoms)):
            cases = [base.with_overrides({'impact.speed': v, 'linkage.preload': x,
                                          'impact.duration': 0.03}) for v, x in points]
            results = simulate_batch(cases, workers=2)
            err_h, err_f = [], []
            for (v, x), r in zip(points, results):
                hic, force = table.predict(v, x)
                s = r.summary
                err_h.append(hic / s.hic36 - 1.0)
                err_f.append(force / s.peak_force_n - 1.0)
            err_h, err_f = np.abs(err_h), np.abs(err_f)
            print(f'payload {payload:g} kg, {len(points)} {label}: HIC36 median '
                  f'{100 * np.median(err_h):.1f} %, largest {100 * err_h.max():.1f} %; peak '
                  f'force median {100 * np.median(err_f):.1f} %, largest '
                  f'{100 * err_f.max():.1f} %')


if __name__ == '__main__':
    main()
