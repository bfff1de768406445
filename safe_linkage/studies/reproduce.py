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
The reference results: the reference arm locked, and free at preloads of 10 to 60 mm.

The locked case is set beside the published figures (the specification's section 4); the
free cases are this implementation's own figures, reported side by side with the locked
case. Nothing is tuned to meet a number.
"""

import os
from typing import Dict, List, Sequence

from safe_linkage.core.errors import DataError
from safe_linkage.core.export import write_json
from safe_linkage.core.impact import simulate_batch
from safe_linkage.core.scenario import load_scenario

__all__ = ['PAPER_LOCKED', 'PRELOADS_M', 'reference_report', 'write_report']

PAPER_LOCKED = {'peak_force_n': 1404.0, 'peak_accel_mps2': 427.0, 'hic36': 20.81}
"""Published figures for the locked reference arm, 10 mm foam, 2 m/s (Table 3, rigid)."""

PRELOADS_M = (0.010, 0.020, 0.030, 0.040, 0.050, 0.060)
"""Spring compressions of the free-linkage runs [m]."""


def reference_report(scenario: str = 'reference_arm',
                     preloads: Sequence[float] = PRELOADS_M) -> Dict[str, object]:
    """
    Simulate the locked and free reference cases and return the comparison.

    Parameters
    ----------
    scenario
        Scenario name or file to start from.
    preloads
        Spring compressions of the free runs [m].

    Returns
    -------
    dict
        ``locked`` (ours, the paper's and the relative differences) and ``free`` (one
        entry per preload).

    """
    base = load_scenario(scenario)
    runs = [base.with_overrides({'linkage.locked': True})]
    runs += [base.with_overrides({'linkage.locked': False, 'linkage.preload': x})
             for x in preloads]
    results = simulate_batch(runs)
    locked = results[0].summary.to_dict()
    diff = {k: locked[k] / v - 1.0 for k, v in PAPER_LOCKED.items()}
    free: List[Dict[str, object]] = []
    for x, result in zip(preloads, results[1:]):
        s = result.summary.to_dict()
        s['phases'] = [{'start_s': p.start_s, 'end_s': p.end_s, 'peak_force_n': p.peak_force_n,
                        'peak_accel_mps2': p.peak_accel_mps2, 'truncated': p.truncated}
                       for p in result.phases]
        s['force_vs_locked'] = s['peak_force_n'] / locked['peak_force_n']
        s['hic36_vs_locked'] = s['hic36'] / locked['hic36']
        free.append(s)
    return {'scenario': base.name, 'duration_s': base.impact.duration,
            'locked': {'ours': locked, 'paper': PAPER_LOCKED, 'relative_difference': diff},
            'free': free}


def write_report(report: Dict[str, object], folder: str) -> List[str]:
    """
    Write ``report.md`` and ``report.json`` into ``folder``; return their paths.

    Raises
    ------
    DataError
        The folder cannot be created or written.

    """
    try:
        return _write_report(report, folder)
    except OSError as exc:
        raise DataError(f'report folder {folder}: cannot write the report '
                        f'({exc.strerror or exc})') from None


def _write_report(report: Dict[str, object], folder: str) -> List[str]:
    os.makedirs(folder, exist_ok=True)
    md = os.path.join(folder, 'report.md')
    js = os.path.join(folder, 'report.json')
    write_json(report, js)
    locked = report['locked']
    ours, paper, diff = locked['ours'], locked['paper'], locked['relative_difference']
    lines = [
        f"# Reference results: {report['scenario']} ({1e3 * report['duration_s']:g} ms runs)",
        '',
        '## Locked linkage (rigid arm) against the published figures',
        '',
        '| quantity | this model | paper | difference |',
        '|---|---|---|---|',
        f"| peak contact force [N] | {ours['peak_force_n']:.1f} | {paper['peak_force_n']:g} "
        f"| {100 * diff['peak_force_n']:+.2f} % |",
        f"| peak head acceleration [m/s²] | {ours['peak_accel_mps2']:.1f} | "
        f"{paper['peak_accel_mps2']:g} | {100 * diff['peak_accel_mps2']:+.2f} % |",
        f"| HIC36 | {ours['hic36']:.2f} | {paper['hic36']:g} | {100 * diff['hic36']:+.2f} % |",
        '',
        '## Free linkage, side by side with the locked case',
        '',
        '| x_so [mm] | T_i [N·m] | peak force [N] | vs locked | peak accel [m/s²] | HIC36 '
        '| vs locked | max beta [rad] | contact phases |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    lines.append(f"| locked | - | {ours['peak_force_n']:.1f} | 1.00 | "
                 f"{ours['peak_accel_mps2']:.1f} | {ours['hic36']:.2f} | 1.00 | "
                 f"{ours['max_linkage_angle_rad']:.4f} | {ours['contact_phases']} |")
    for s in report['free']:
        lines.append(
            f"| {1e3 * s['preload_m']:g} | {s['threshold_nm']:.2f} | {s['peak_force_n']:.1f} | "
            f"{s['force_vs_locked']:.2f} | {s['peak_accel_mps2']:.1f} | {s['hic36']:.2f} | "
            f"{s['hic36_vs_locked']:.2f} | {s['max_linkage_angle_rad']:.4f} | "
            f"{s['contact_phases']} |")
    lines += ['', 'Contact phases of the free runs (start, peak force):', '']
    for s in report['free']:
        phases = ', '.join(f"{1e3 * p['start_s']:.1f} ms: {p['peak_force_n']:.1f} N"
                           + (' (cut off by the end of the run, not final)'
                              if p.get('truncated') else '')
                           for p in s['phases'])
        lines.append(f"- x_so = {1e3 * s['preload_m']:g} mm: {phases}")
    with open(md, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    return [md, js]
