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
preloads 0-60 mm, ``preload_controller._SPEEDS`` and ``_PRELOADS``). Here the same table is
built for the reference arm (free linkage) with each payload, and its bilinear prediction is
compared with a direct ``simulate()`` at the centre of every cell, where interpolation is
worst, and at random points. Printed: the median and largest relative errors.

Run with ``.venv/bin/python bench/bench_prediction.py``.
"""

import numpy as np
from safe_linkage.core.impact import simulate_batch
from safe_linkage.core.preload import impact_table
from safe_linkage.core.scenario import load_scenario
from safe_linkage.nodes.preload_controller import _PRELOADS, _SPEEDS


def main() -> None:
    """Print the prediction's errors for a few payloads."""
    rng = np.random.default_rng(1)
    for payload in (0.0, 1.0):
        base = load_scenario('reference_arm').with_overrides(
            {'linkage.locked': False, 'arm.payload': payload})
        table = impact_table(base, _SPEEDS, _PRELOADS, workers=2)
        centres = [(0.5 * (a + b), 0.5 * (c + d)) for a, b in zip(_SPEEDS, _SPEEDS[1:])
                   for c, d in zip(_PRELOADS, _PRELOADS[1:])]
        randoms = [(rng.uniform(0.5, 3.0), rng.uniform(0.0, 0.06)) for _ in range(30)]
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
