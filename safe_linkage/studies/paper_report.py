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
``safe-linkage paper-studies OUTDIR``: the paper's theoretical studies as a Markdown report.

Runs every study of :mod:`safe_linkage.studies.paper_studies` (the many cases in one
:func:`~safe_linkage.core.impact.simulate_batch` call over the cores, the few time
histories with :func:`~safe_linkage.core.impact.simulate`), then writes one CSV per study,
its PNG figure and ``report.md``, which says for each study what it shows and how it
compares with what the paper reports (the figures the specification quotes). The
sections' texts are :mod:`.report_sections` and, for the testbed, :mod:`.report_testbed`.
"""

import csv
from dataclasses import dataclass
import os
import tempfile
import time
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from safe_linkage.core.errors import DataError
from safe_linkage.core.impact import simulate, simulate_batch
from safe_linkage.core.scenario import load_scenario
from safe_linkage.studies import testbed as tb
from safe_linkage.studies.paper_studies import (FULL, Grid, linkage_law_rows,
                                                permissible_speed_rows, plans, StudyData,
                                                table4_rows)
from safe_linkage.studies.report_sections import (cover_section, history_sections,
                                                  law_section, payload_section,
                                                  permissible_section, table4_section,
                                                  threshold_section)
from safe_linkage.studies.report_testbed import testbed_section

__all__ = ['PaperReport', 'prepare_folder', 'write_csv', 'write_paper_report']


@dataclass(frozen=True)
class PaperReport:
    """
    What ``paper-studies OUTDIR`` wrote.

    Attributes
    ----------
    folder
        The output folder.
    report
        Path of ``report.md``.
    figures
        Paths of the PNG figures.
    tables
        Paths of the CSV files.
    cases
        Number of impacts simulated.
    elapsed_s
        Wall-clock time of the whole run [s].

    """

    folder: str
    report: str
    figures: Tuple[str, ...]
    tables: Tuple[str, ...]
    cases: int
    elapsed_s: float


def prepare_folder(folder: str) -> None:
    """
    Create ``folder`` if needed and check that files can be written in it.

    Raises :class:`~safe_linkage.core.errors.DataError` naming the folder and the reason,
    before any simulation is spent.
    """
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise DataError(f'OUTDIR {folder!r} exists and is not a folder')
    try:
        os.makedirs(folder, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise DataError(f'cannot write into OUTDIR {folder!r}: '
                        f'{exc.strerror or exc}') from None


def _cell(value: object) -> str:
    if value is None:
        return ''
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_csv(path: str, columns: Sequence[str], rows: Sequence[Mapping[str, object]]) -> None:
    """Write rows as CSV with a header of column names (units in brackets), full precision."""
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell(row.get(c)) for c in columns])


def _run_plans(study_plans, workers: Optional[int]) -> Tuple[Dict[str, StudyData], int]:
    batches = {}
    for series in (False, True):
        many = [c.scenario for p in study_plans if not p.keep_series
                and p.batch_series == series for c in p.cases]
        batches[series] = iter(simulate_batch(many, workers=workers, keep_series=series)
                               if many else ())
    out = {}
    cases = 0
    for p in study_plans:
        if p.keep_series:
            results = [simulate(c.scenario) for c in p.cases]
        else:
            results = [next(batches[p.batch_series]) for _ in p.cases]
        cases += len(results)
        out[p.key] = p.finish(results)
    return out, cases


def write_paper_report(folder: str, grid: Grid = FULL, workers: Optional[int] = None,
                       scenario: str = 'reference_arm',
                       testbed: str = 'testbed') -> PaperReport:
    """
    Run every study and write ``report.md``, a CSV and a PNG per study into ``folder``.

    Parameters
    ----------
    folder
        The output folder (created if needed).
    grid
        The sampling of the studies (:data:`~safe_linkage.studies.paper_studies.FULL` for
        the report, ``QUICK`` for a fast check).
    workers
        Processes for the batch of impacts; all cores by default.
    scenario
        The reference arm scenario (name or file).
    testbed
        The pendulum testbed scenario (name or file).

    Returns
    -------
    PaperReport
        The files written, the number of impacts and the run time.

    """
    start = time.perf_counter()
    prepare_folder(folder)
    ref = load_scenario(scenario)
    rig = load_scenario(testbed)
    study_plans = plans(ref, rig, grid) + tb.plans(rig, grid)
    results, cases = _run_plans(study_plans, workers)
    data: List[StudyData] = [linkage_law_rows(ref, grid), table4_rows(ref)]
    sections = [law_section(data[0], folder), table4_section(data[1], folder)]
    hist = results['time_histories']
    sections += history_sections(hist, folder)
    data += [hist, hist.facts['table']]
    _add_cover_and_payload_sections(results, ref, grid, folder, sections, data)
    sections.append(threshold_section(results['threshold_stiffness'], folder))
    sections.append(testbed_section(results['testbed_records'], results['testbed_options'],
                                    hist, ref, folder))
    data += [results['threshold_stiffness'], results['testbed_records'],
             results['testbed_options']]
    permissible = permissible_speed_rows(ref, grid, workers)
    cases += permissible.facts['simulations']
    sections.append(permissible_section(permissible, folder))
    data.append(permissible)
    tables = []
    for d in data:
        path = os.path.join(folder, f'{d.key}.csv')
        write_csv(path, d.columns, d.rows)
        tables.append(path)
    elapsed = time.perf_counter() - start
    report = os.path.join(folder, 'report.md')
    _write_markdown(report, sections, ref, rig, grid, cases, elapsed, workers)
    figures = tuple(os.path.join(folder, f) for s in sections for f in s.figures)
    return PaperReport(folder, report, figures, tuple(tables), cases,
                       time.perf_counter() - start)


def _add_cover_and_payload_sections(results: Dict[str, StudyData], ref, grid: Grid,
                                    folder: str, sections: list, data: list) -> None:
    """Append the cover and payload studies' sections and data, in the report's order."""
    fixed_ref = 'reference arm, 2 m/s'
    covers = [('cover_preload', 'preloads', f'{fixed_ref}, 6 kg arm, L1 = L2'),
              ('cover_position', 'linkage positions L1/L',
               f'{fixed_ref}, L = {ref.arm.l1 + ref.arm.l2:g} m, uniform '
               f'{ref.arm.m1 + ref.arm.m2:g} kg arm, x_so = {1e3 * grid.study_preload:g} mm'),
              ('cover_mass', 'arm masses',
               f'{fixed_ref}, L1 = L2, x_so = {1e3 * grid.study_preload:g} mm')]
    for key, what, fixed in covers:
        sections.append(cover_section(results[key], folder, key, what, fixed))
        data.append(results[key])
    arm = (f'{grid.payload_arm_mass:g} kg uniform arm, L1 = {grid.payload_position:g} L, '
           f'L = {ref.arm.l1 + ref.arm.l2:g} m')
    cover = f'{1e3 * grid.payload_cover:g} mm cover'
    x_txt = f'x_so = {1e3 * grid.study_preload:g} mm'
    payloads = [
        ('payload_preload', 'HIC36 and peak force against payload, for several preloads',
         f'{arm}, {cover}, 2 m/s', False),
        ('payload_speed', 'HIC36 against payload, for several impact speeds',
         f'{arm}, {cover}, {x_txt}', True),
        ('payload_cover', 'HIC36 against payload, for several cover thicknesses',
         f'{arm}, 2 m/s, {x_txt}', True)]
    for key, title, fixed, logy in payloads:
        sections.append(payload_section(results[key], folder, title, fixed, logy))
        data.append(results[key])


def _write_markdown(path, sections, ref, rig, grid, cases, elapsed, workers) -> None:
    quick = grid != FULL
    lines = [
        "# The paper's theoretical studies, reproduced with this model",
        '',
        'López-Martínez, Blanco-Claraco, García-Vallejo and Giménez-Fernández, *Design and '
        'analysis of a flexible linkage for robot safe operation in collaborative scenarios*, '
        "Mechanism and Machine Theory, 2015. Scenarios: `reference_arm` (the paper's Table 2) "
        'and `testbed` (Table 5), changed only as each study says. Every figure is this '
        "model's own; published figures are those the specification quotes, set beside "
        'ours; no parameter is tuned to meet them. Peak force and peak acceleration are '
        'over the whole run (first and any later contact); "first peak" is the first contact '
        'alone. A locked linkage is the rigid arm; reductions compare a free linkage with '
        'the same arm locked.',
        '',
        f'{cases} impacts simulated'
        f'{" (the reduced --quick grid: not the report)" if quick else ""}'
        f', {elapsed:.0f} s of wall-clock time for the whole run '
        f'({workers or os.cpu_count()} worker processes).',
        '',
        '## Contents',
        '',
    ]
    lines += [f'{i}. {s.title}' for i, s in enumerate(sections, start=1)]
    for i, s in enumerate(sections, start=1):
        lines += ['', f'## {i}. {s.title}', '', f'**What it shows.** {s.shows}', '',
                  f'**Against the paper.** {s.compare}', '']
        for f in s.figures:
            lines += [f'![{s.title}]({f})', '']
        if s.body:
            lines += list(s.body) + ['']
        for name, columns in s.data:
            lines += [f'Data: [`{name}`]({name}); columns: '
                      + ', '.join(f'`{c}`' for c in columns), '']
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
