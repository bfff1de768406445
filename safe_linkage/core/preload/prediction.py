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
Predicted head-impact figures against tip speed and preload, tabulated once and interpolated.

The controller says what a head impact would do now at no cost per message: a table computed
once with the core model (:func:`impact_table`, :func:`prediction_tables`) and
interpolated bilinearly (:meth:`ImpactTable.predict`).
"""

from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.scenario import Scenario

__all__ = ['ImpactTable', 'impact_table', 'prediction_tables', 'PREDICTION_SPEEDS',
           'PREDICTION_PRELOADS']


@dataclass(frozen=True)
class ImpactTable:
    """
    Predicted head-impact figures on a grid of tip speeds and preloads.

    Attributes
    ----------
    speeds
        Tip speeds [m/s], increasing.
    preloads
        Spring compressions x_so [m], increasing.
    hic36
        HIC36 at each (speed, preload) [-].
    peak_force
        Peak contact force at each (speed, preload) [N].

    """

    speeds: np.ndarray
    preloads: np.ndarray
    hic36: np.ndarray
    peak_force: np.ndarray

    def predict(self, speed: float, preload: float) -> Tuple[float, float]:
        """Return ``(hic36, peak_force_n)`` at a tip speed [m/s] and preload [m]."""
        return (_bilinear(self.speeds, self.preloads, self.hic36, speed, preload),
                _bilinear(self.speeds, self.preloads, self.peak_force, speed, preload))


def _bilinear(xs: np.ndarray, ys: np.ndarray, table: np.ndarray, x: float,
              y: float) -> float:
    x = min(max(x, xs[0]), xs[-1])
    y = min(max(y, ys[0]), ys[-1])
    i = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2))
    j = int(np.clip(np.searchsorted(ys, y) - 1, 0, len(ys) - 2))
    u = (x - xs[i]) / (xs[i + 1] - xs[i])
    v = (y - ys[j]) / (ys[j + 1] - ys[j])
    return float((1 - u) * (1 - v) * table[i, j] + u * (1 - v) * table[i + 1, j]
                 + (1 - u) * v * table[i, j + 1] + u * v * table[i + 1, j + 1])


def impact_table(scenario: Scenario, speeds: Sequence[float], preloads: Sequence[float],
                 duration: float = 0.03, workers: Optional[int] = 1) -> ImpactTable:
    """
    Simulate a head impact at every (tip speed, preload) pair and tabulate the figures.

    Parameters
    ----------
    scenario
        Arm, payload, cover, head and linkage (its lock state is kept).
    speeds
        Tip speeds [m/s], increasing, at least two.
    preloads
        Spring compressions [m], increasing, at least two.
    duration
        Simulated time after first contact [s]; the first impact's pulse is what counts.
    workers
        Processes for the batch (1: in this process).

    Returns
    -------
    ImpactTable
        The grid and its figures (``hic36`` and ``peak_force``, speeds along axis 0).

    """
    from safe_linkage.core.impact import simulate_batch

    sp = np.asarray(speeds, dtype=float)
    pl = np.asarray(preloads, dtype=float)
    cases = [scenario.with_overrides({'impact.speed': float(v), 'linkage.preload': float(x),
                                      'impact.duration': duration})
             for v in sp for x in pl]
    results = simulate_batch(cases, workers=workers)
    hic36 = np.array([r.summary.hic36 for r in results]).reshape(len(sp), len(pl))
    force = np.array([r.summary.peak_force_n for r in results]).reshape(len(sp), len(pl))
    return ImpactTable(sp, pl, hic36, force)


PREDICTION_SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
"""Tip speeds of the controller's impact prediction [m/s]."""

PREDICTION_PRELOADS = (0.0, 0.002, 0.005, 0.01, 0.02, 0.04, 0.06)
"""Preloads of the controller's impact prediction [m], those within the spring's travel."""


def prediction_tables(scenario: Scenario) -> Dict[bool, ImpactTable]:
    """
    Return the preload controller's impact prediction: ``{locked: ImpactTable}``.

    The free linkage over :data:`PREDICTION_SPEEDS` and every one of
    :data:`PREDICTION_PRELOADS` within ``linkage.max_preload``; the locked linkage, which
    has no threshold, over the first two of them only.

    Parameters
    ----------
    scenario
        The planning scenario (its lock state is replaced).

    Returns
    -------
    dict
        ``{False: free table, True: locked table}``.

    """
    preloads = [x for x in PREDICTION_PRELOADS if x <= scenario.linkage.max_preload]
    free = impact_table(scenario.with_overrides({'linkage.locked': False}), PREDICTION_SPEEDS,
                        preloads)
    locked = impact_table(scenario.with_overrides({'linkage.locked': True}), PREDICTION_SPEEDS,
                          preloads[:2])
    return {False: free, True: locked}
