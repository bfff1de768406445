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

"""The text and CSV forms of a bag analysis (``safe-linkage analyze``)."""

import csv
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from safe_linkage.analysis.compare import Comparison
from safe_linkage.analysis.records import BagAnalysis, ImpactAnalysis
from safe_linkage.core.errors import DataError
from safe_linkage.core.export import export_value
from safe_linkage.core.pfl import PFL_TABLE_FIELDS

__all__ = ['format_analysis', 'format_comparison', 'write_csv', 'output_names',
           'ensure_folder', 'IMPACT_CSV_FIELDS']

IMPACT_CSV_FIELDS = ('bag', 'index', 'start_s', 'end_s', 'duration_s', 'hic36', 'hic36_t1_s',
                     'hic36_t2_s', 'hic15', 'hic15_t1_s', 'hic15_t2_s', 'peak_force_n',
                     'peak_force_time_s', 'peak_accel_mps2', 'peak_accel_g', 'contacts',
                     'truncated', 'impact_speed_mps', 'threshold_nm', 'preload_m',
                     'payload_kg', 'locked', 'max_linkage_angle_rad', 'monitor_hic36',
                     'monitor_hic15', 'monitor_peak_force_n', 'monitor_peak_accel_mps2',
                     'ais3_risk') + tuple(f'pfl.{name}' for name in PFL_TABLE_FIELDS)
"""Columns of ``impacts.csv``: one row per impact of every bag (the ISO/TS 15066 assessment's
columns as a sweep writes them, :data:`~safe_linkage.core.pfl.PFL_TABLE_FIELDS`)."""


def _num(value: Optional[float], fmt: str, unit: str = '') -> str:
    if value is None:
        return '-'
    if isinstance(value, float) and math.isinf(value):
        return 'inf' + (f' {unit}' if unit else '')
    return f'{value:{fmt}}' + (f' {unit}' if unit else '')


def _monitor(impact: ImpactAnalysis, key: str, fmt: str) -> str:
    if impact.monitor is None or not isinstance(impact.monitor.get(key), float):
        return ''
    return f'   monitor {impact.monitor[key]:{fmt}}'


def _linkage(impact: ImpactAnalysis) -> str:
    if impact.locked is None:
        state = 'lock not recorded'
    else:
        state = 'locked' if impact.locked else 'free'
    parts = [state]
    if impact.threshold_nm is not None:
        parts.append(f'threshold {_num(impact.threshold_nm, ".4g", "N·m")}')
    if impact.preload_m is not None:
        parts.append(f'preload {1e3 * impact.preload_m:.3g} mm')
    if impact.payload_kg is not None:
        parts.append(f'payload {impact.payload_kg:g} kg')
    if impact.impact_speed_mps is not None:
        parts.append(f'{impact.impact_speed_mps:.3f} m/s')
    return ', '.join(parts)


def format_analysis(analysis: BagAnalysis) -> str:
    """
    Return the analysis of one bag as text: the source topics, then each impact.

    Parameters
    ----------
    analysis
        The analysed bag.

    Returns
    -------
    str
        Lines without a trailing newline.

    """
    a = analysis
    source = f'acceleration {a.accel_topic} ({a.accel_type.split("/")[-1]}, ' \
             f'{"g" if a.units == "g" else "m/s²"}'
    source += f', CFC {a.cfc:g})' if a.cfc is not None else ')'
    source += f', force {a.force_topic}' if a.force_topic else ', impacts found from the ' \
                                                               'acceleration'
    lines = [f'bag {a.name} ({a.path}): {len(a.impacts)} impact(s)',
             f'  {source}; time base {a.time_base}']
    if a.monitor_reports:
        lines.append(f'  monitor reports in the bag: {len(a.monitor_reports)}')
    for i in a.impacts:
        flags = ' (truncated: the recording ends inside it)' if i.truncated else ''
        lines.append(f'  impact {i.index} at {i.start_s:.4f} s, {1e3 * i.duration_s:.2f} ms, '
                     f'{i.contacts} contact(s): {_linkage(i)}{flags}')
        lines.append(f'    HIC36        {i.hic36:10.3f}  ({1e3 * i.hic36_t1_s:.3f}-'
                     f'{1e3 * i.hic36_t2_s:.3f} ms){_monitor(i, "hic36", ".3f")}')
        lines.append(f'    HIC15        {i.hic15:10.3f}  ({1e3 * i.hic15_t1_s:.3f}-'
                     f'{1e3 * i.hic15_t2_s:.3f} ms){_monitor(i, "hic15", ".3f")}')
        if i.peak_force_n is not None:
            lines.append(f'    peak force   {i.peak_force_n:10.1f} N'
                         f'{_monitor(i, "peak_force_n", ".1f")}')
        lines.append(f'    peak accel   {i.peak_accel_mps2:10.1f} m/s² ({i.peak_accel_g:.2f} g)'
                     f'{_monitor(i, "peak_accel_mps2", ".1f")}')
        lines.append(f'    max |beta|   {_num(i.max_linkage_angle_rad, "10.4f", "rad")}')
        if i.ais3_risk is not None:
            lines.append(f'    p(AIS>=3)    {_num(i.ais3_risk, "10.3g")}  (Prasad–Mertz, '
                         'from HIC36)')
        if i.pfl is not None:
            lines.extend(f'  {line}' for line in i.pfl.text_lines())
    return '\n'.join(lines)


def format_comparison(comparison: Comparison) -> str:
    """
    Return bags side by side: each figure, then its reduction against the first bag.

    Parameters
    ----------
    comparison
        From :func:`~safe_linkage.analysis.analyze.compare`.

    Returns
    -------
    str
        A table, lines without a trailing newline.

    """
    c = comparison
    width = max(12, *(len(n) for n in c.names)) + 2
    head = f'{"impact " + str(c.impact):26s}' + ''.join(f'{n:>{width}s}' for n in c.names)
    lines = [head]

    def row(label: str, cells: Sequence[str]) -> str:
        return f'{label:26s}' + ''.join(f'{cell:>{width}s}' for cell in cells)

    locked = ['-' if v is None else ('locked' if v else 'free') for v in c.context['locked']]
    lines.append(row('linkage', locked))
    lines.append(row('preload [mm]', [_num(None if v is None else 1e3 * v, '.3g')
                                      for v in c.context['preload_m']]))
    lines.append(row('threshold [N·m]', [_num(v, '.4g') for v in c.context['threshold_nm']]))
    for r in c.rows:
        label = f'{r.label} [{r.unit}]' if r.unit else r.label
        lines.append(row(label, [_num(v, '.4g') for v in r.values]))
        lines.append(row(f'  reduction vs {c.names[0]}',
                         [_num(v, '.1f', '%') for v in r.reduction_pct]))
    return '\n'.join(lines)


def output_names(analyses: Sequence[BagAnalysis]) -> List[str]:
    """Return a distinct file-name stem for each bag (its name, numbered if repeated)."""
    names: List[str] = []
    for a in analyses:
        name = ''.join(ch if ch.isalnum() or ch in '-_.' else '_' for ch in a.name) or 'bag'
        candidate, n = name, 2
        while candidate in names:
            candidate, n = f'{name}_{n}', n + 1
        names.append(candidate)
    return names


def write_csv(analyses: Sequence[BagAnalysis], folder: os.PathLike) -> List[Path]:
    """
    Write ``impacts.csv`` (one row per impact) and each impact's samples into a folder.

    Per impact, ``<bag>_impact<N>.csv`` holds ``t_s, force_n, accel_mps2`` on the union of
    the force and acceleration sample times (a cell is empty where its signal has no sample).

    Parameters
    ----------
    analyses
        The analysed bags (with their series kept).
    folder
        Created if missing.

    Returns
    -------
    list of Path
        The files written.

    """
    out = ensure_folder(folder, '--csv')
    written = []
    summary = out / 'impacts.csv'
    with open(summary, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(IMPACT_CSV_FIELDS)
        for name, a in zip(output_names(analyses), analyses):
            for i in a.impacts:
                values: Dict[str, Any] = i.to_dict()
                values['bag'] = name
                monitor = i.monitor or {}
                for key in ('hic36', 'hic15', 'peak_force_n', 'peak_accel_mps2'):
                    values[f'monitor_{key}'] = monitor.get(key)
                values['ais3_risk'] = i.ais3_risk
                if i.pfl is not None:
                    values.update({f'pfl.{k}': getattr(i.pfl, k) for k in PFL_TABLE_FIELDS})
                writer.writerow([export_value(values.get(k), text=True)
                                 for k in IMPACT_CSV_FIELDS])
    written.append(summary)
    for name, a in zip(output_names(analyses), analyses):
        for i in a.impacts:
            if i.series is None:
                continue
            path = out / f'{name}_impact{i.index}.csv'
            s = i.series
            times = np.union1d(s.accel_t, s.force_t)
            force = dict(zip(s.force_t.tolist(), s.force_n.tolist()))
            accel = dict(zip(s.accel_t.tolist(), s.accel_mps2.tolist()))
            with open(path, 'w', newline='', encoding='utf-8') as stream:
                writer = csv.writer(stream)
                writer.writerow(('t_s', 'force_n', 'accel_mps2'))
                for t in times.tolist():
                    writer.writerow([export_value(v, text=True)
                                     for v in (t, force.get(t), accel.get(t))])
            written.append(path)
    return written


def ensure_folder(folder: os.PathLike, option: str) -> Path:
    """Return ``folder`` as a Path, created if missing; ``option`` names it in errors."""
    out = Path(folder)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DataError(f'{option} {out}: cannot create the folder ({exc.strerror})') from None
    if not out.is_dir():
        raise DataError(f'{option} {out}: not a folder')
    return out
