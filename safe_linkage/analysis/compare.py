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

"""Several analysed bags side by side: :func:`compare`, one impact of each against the first."""

from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

from safe_linkage.analysis.records import BagAnalysis
from safe_linkage.core.errors import DataError
from safe_linkage.core.export import export_value

__all__ = ['COMPARED', 'ComparisonRow', 'Comparison', 'compare']


COMPARED = (('hic36', 'HIC36', ''), ('hic15', 'HIC15', ''), ('peak_force_n', 'peak force', 'N'),
            ('peak_accel_mps2', 'peak head acceleration', 'm/s²'),
            ('max_linkage_angle_rad', 'max linkage rotation', 'rad'))


@dataclass(frozen=True)
class ComparisonRow:
    """
    One figure across bags.

    Attributes
    ----------
    key, label, unit
        Field of :class:`ImpactAnalysis`, its name and unit.
    values
        The figure in each bag (None where a bag lacks it).
    reduction_pct
        ``100 * (1 - value / first bag's value)`` for each bag [%]; None for the first bag
        and where a value is missing or the first is zero.

    """

    key: str
    label: str
    unit: str
    values: Tuple[Optional[float], ...]
    reduction_pct: Tuple[Optional[float], ...]


@dataclass(frozen=True)
class Comparison:
    """
    The same impact of several bags side by side, against the first bag.

    Attributes
    ----------
    names
        Bag names, the baseline first.
    impact
        Which impact of each bag is compared (from 1).
    rows
        One row per compared figure.
    context
        ``locked``, ``preload_m``, ``threshold_nm`` and ``impact_speed_mps`` of each bag's
        impact.

    """

    names: Tuple[str, ...]
    impact: int
    rows: Tuple[ComparisonRow, ...]
    context: Dict[str, Tuple[Any, ...]]

    def to_dict(self) -> Dict[str, Any]:
        """Return the comparison as JSON-ready values."""
        return {'names': list(self.names), 'impact': self.impact,
                'rows': [{'key': r.key, 'label': r.label, 'unit': r.unit,
                          'values': [export_value(v) for v in r.values],
                          'reduction_pct': [export_value(v) for v in r.reduction_pct]}
                         for r in self.rows],
                'context': {k: [export_value(v) for v in vs] for k, vs in self.context.items()}}


def compare(analyses: Sequence[BagAnalysis], impact: int = 1) -> Comparison:
    """
    Put the ``impact``-th impact of each bag side by side, with the reduction against the first.

    Parameters
    ----------
    analyses
        At least two analysed bags; the first is the baseline (e.g. the locked linkage).
    impact
        Which impact of each bag, from 1.

    Returns
    -------
    Comparison
        The figures and reductions.

    Raises
    ------
    DataError
        Fewer than two bags, or a bag with fewer impacts than ``impact``.

    """
    if len(analyses) < 2:
        raise DataError('a comparison needs at least two bags')
    chosen = []
    for a in analyses:
        if len(a.impacts) < impact:
            raise DataError(f'{a.path}: the comparison needs impact {impact}, the bag has '
                            f'{len(a.impacts)} impact(s)')
        chosen.append(a.impacts[impact - 1])
    rows = []
    for key, label, unit in COMPARED:
        values = tuple(getattr(i, key) for i in chosen)
        base = values[0]
        reductions: List[Optional[float]] = [None]
        for v in values[1:]:
            ok = base is not None and v is not None and base != 0.0
            reductions.append(100.0 * (1.0 - v / base) if ok else None)
        rows.append(ComparisonRow(key, label, unit, values, tuple(reductions)))
    context = {k: tuple(getattr(i, k) for i in chosen)
               for k in ('locked', 'preload_m', 'threshold_nm', 'impact_speed_mps')}
    return Comparison(tuple(a.name for a in analyses), impact, tuple(rows), context)
