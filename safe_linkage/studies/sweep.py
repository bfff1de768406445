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
Parameter sweeps: a grid over any scenario fields, one impact per case.

The grid is the product of its axes, the first axis outermost. Cases run in fixed chunks
of consecutive grid indices (each chunk one lockstep batch of
:func:`~safe_linkage.core.impact.simulate_batch`), in local worker processes or on a Dask
cluster. With an output file the sweep is resumable: every finished chunk is appended to
the CSV and flushed, each row with its case index and a key of its inputs; a rerun of the
same sweep skips the chunks already there, and at the end the file is rewritten in grid
order, so an interrupted and resumed sweep leaves the same file as an uninterrupted one.
"""

import csv
import dataclasses
import hashlib
import io
import json
import math
import multiprocessing
import os
import signal
import sys
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.errors import (DataError, ParameterError, SafeLinkageError,
                                      ScenarioError, SolverError)
from safe_linkage.core.export import export_value
from safe_linkage.core.impact import DEFAULT_BATCH_SIZE, simulate_batch, SUMMARY_FIELDS
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.kernel import check_kernel, resolve
from safe_linkage.core.pfl import BodyRegion, PFL_TABLE_FIELDS, region_for
from safe_linkage.core.scenario import field_catalogue, Scenario

__all__ = ['parse_grid_axis', 'parse_grid', 'check_grid', 'grid_size', 'grid_cases',
           'result_columns', 'sweep', 'SweepInterrupted', 'DEFAULT_CHUNK']

DEFAULT_CHUNK = DEFAULT_BATCH_SIZE
"""Cases per chunk: one lockstep batch, and the unit of resumption."""

_SUMMARY_FIELDS = tuple(f for f in SUMMARY_FIELDS if f != 'pfl')
_PFL_COLUMNS = tuple(f'pfl.{name}' for name in PFL_TABLE_FIELDS)
_PFL_BOOL = {'pfl.within_limits'}
_PFL_TEXT = {'pfl.region', 'pfl.area', 'pfl.contact', 'pfl.limits_basis', 'pfl.verdict'}
_SOLVER_FIELDS = ('solver.steps', 'solver.rejected', 'solver.evaluations', 'solver.rtol',
                  'solver.atol')
_INT_FIELDS = {'contact_phases', 'solver.steps', 'solver.rejected', 'solver.evaluations',
               'case'}


class SweepInterrupted(Exception):
    """A sweep stopped by the user (Ctrl-C) after writing the chunks it had finished."""

    def __init__(self, done: int, total: int, path: Optional[str]) -> None:
        self.done = done
        self.total = total
        self.path = path
        super().__init__(f'interrupted: {done} of {total} cases are in {path}')


def _parse_value(raw: str) -> Any:
    text = raw.strip()
    if text.lower() in ('true', 'false'):
        return text.lower() == 'true'
    try:
        return float(text)
    except ValueError:
        return text


def _unit(key: str) -> str:
    unit = field_catalogue().get(key, ('', ''))[0]
    return f' {unit}' if unit else ''


def parse_grid_axis(text: str) -> Tuple[str, Tuple[Any, ...]]:
    """
    Parse one ``--grid`` axis: ``key=v1,v2,...`` or ``key=start:stop:count``.

    Parameters
    ----------
    text
        The axis as typed; a range gives ``count`` evenly spaced values from ``start`` to
        ``stop``, both included.

    Returns
    -------
    tuple
        ``(key, values)``.

    """
    key, sep, raw = text.partition('=')
    key = key.strip()
    if not sep or not key or not raw.strip():
        raise ScenarioError(f'--grid expects key=v1,v2,... or key=start:stop:count, got '
                            f'{text!r}')
    catalogue = field_catalogue()
    if key not in catalogue:
        section = key.partition('.')[0]
        valid = sorted(k for k in catalogue if k.startswith(section + '.')) or sorted(catalogue)
        raise ScenarioError(f'--grid: unknown scenario key {key!r}; valid keys: '
                            f'{", ".join(valid)}')
    if ':' in raw:
        unit = _unit(key).strip()
        bad = ScenarioError(
            f'--grid {key} = {raw!r} is not a valid range; valid form: start:stop:count, '
            f'start and stop numbers in [{unit or "-"}], count a whole number from 1 to '
            f'10000000')
        parts = raw.split(':')
        try:
            start, stop, count = (float(v) for v in parts)
        except ValueError:
            raise bad from None
        if not (math.isfinite(start) and math.isfinite(stop)) or count != int(count) \
                or not 1 <= count <= 10_000_000:
            raise bad
        count = int(count)
        if count == 1:
            values = (start,)
        else:
            # 15 significant digits: 0.02, not linspace's 0.019999999999999997.
            values = tuple(float(f'{v:.15g}') for v in np.linspace(start, stop, count))
        return key, values
    values = tuple(_parse_value(v) for v in raw.split(','))
    if any(v == '' for v in values):
        raise ScenarioError(f'--grid {key}: an empty value in {raw!r}')
    return key, values


def parse_grid(texts: Iterable[str]) -> Dict[str, Tuple[Any, ...]]:
    """Parse several ``--grid`` axes into an ordered ``{key: values}`` (first outermost)."""
    grid: Dict[str, Tuple[Any, ...]] = {}
    for text in texts:
        key, values = parse_grid_axis(text)
        if key in grid:
            raise ScenarioError(f'--grid: key {key!r} is given twice')
        grid[key] = values
    return grid


def check_grid(base: Scenario, grid: Mapping[str, Sequence[Any]]) -> None:
    """
    Check every value of every axis against the base scenario, before any case runs.

    Each value is applied alone to ``base``; an unknown key or a value out of its field's
    range raises the scenario's own error (key, unit, value and valid range). Combinations
    that only fail together (e.g. a preload above a swept ``max_preload``) are reported
    when their chunk runs.
    """
    if not grid:
        raise ScenarioError('a sweep needs at least one --grid axis')
    for key, values in grid.items():
        if not len(values):
            raise ScenarioError(f'--grid {key}: no values')
        for value in dict.fromkeys(values):
            base.with_overrides({key: value})


def grid_size(grid: Mapping[str, Sequence[Any]]) -> int:
    """Return the number of cases of a grid: the product of its axis lengths."""
    return math.prod(len(v) for v in grid.values())


def grid_cases(grid: Mapping[str, Sequence[Any]], first: int = 0,
               stop: Optional[int] = None) -> List[Tuple[Any, ...]]:
    """Return the value tuples of cases ``first`` to ``stop`` (excluded), in grid order."""
    axes = [tuple(v) for v in grid.values()]
    sizes = [len(a) for a in axes]
    total = math.prod(sizes)
    stop = total if stop is None else min(stop, total)
    out = []
    for index in range(first, stop):
        rest, combo = index, []
        for axis, size in zip(reversed(axes), reversed(sizes)):
            rest, k = divmod(rest, size)
            combo.append(axis[k])
        out.append(tuple(reversed(combo)))
    return out


def result_columns(keys: Sequence[str]) -> List[str]:
    """Return the CSV columns of a sweep over ``keys``: case, key, inputs, figures, PFL."""
    return ['case', 'case_key', *keys, *_SUMMARY_FIELDS, *_PFL_COLUMNS, 'scenario',
            *_SOLVER_FIELDS]


def _base_key(base: Scenario, options: SolverOptions, region: BodyRegion) -> str:
    # The region's values are part of the key: a file of another region (or of other
    # limits for it) is another sweep.
    text = json.dumps({'base': base.to_dict(), 'rtol': options.rtol, 'atol': options.atol,
                       'max_step': options.max_step, 'first_step': options.first_step,
                       'pfl': dataclasses.asdict(region)},
                      sort_keys=True, default=repr)
    return hashlib.sha1(text.encode()).hexdigest()


def _case_key(base_key: str, keys: Sequence[str], combo: Sequence[Any]) -> str:
    text = base_key + json.dumps(list(zip(keys, combo)), default=repr)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _run_chunk(job) -> List[Dict[str, Any]]:
    """Simulate one chunk of cases (in a worker process or on a Dask worker)."""
    base, keys, first, combos, options, base_key, region, kernel = job
    scenarios = []
    for offset, combo in enumerate(combos):
        try:
            scenarios.append(base.with_overrides(dict(zip(keys, combo))))
        except SafeLinkageError as exc:
            # Re-raised as a plain message: it must cross a process boundary intact.
            raise ScenarioError(f'case {first + offset} ({_describe(keys, combo)}): '
                                f'{exc}') from None
    try:
        results = simulate_batch(scenarios, workers=1, options=options,
                                 batch_size=len(scenarios), region=region, kernel=kernel)
    except SolverError as exc:
        case = first + (exc.member or 0)
        raise ScenarioError(f'case {case} ({_describe(keys, combos[exc.member or 0])}): '
                            f'{exc}') from None
    rows = []
    for offset, (combo, result) in enumerate(zip(combos, results)):
        row: Dict[str, Any] = {'case': first + offset,
                               'case_key': _case_key(base_key, keys, combo)}
        row.update(zip(keys, combo))
        summary = result.summary.to_dict()
        pfl = summary.pop('pfl')
        row.update(summary)
        row.update({f'pfl.{name}': pfl[name] for name in PFL_TABLE_FIELDS})
        stats = result.stats
        row.update({'scenario': result.scenario.name, 'solver.steps': stats.steps,
                    'solver.rejected': stats.rejected, 'solver.evaluations': stats.evaluations,
                    'solver.rtol': result.options.rtol, 'solver.atol': result.options.atol})
        rows.append(row)
    return rows


def _describe(keys: Sequence[str], combo: Sequence[Any]) -> str:
    return ', '.join(f'{k}={export_value(v, text=True)}' for k, v in zip(keys, combo))


def _decoder(column: str, grid: Mapping[str, Sequence[Any]]):
    if column in grid:
        sample = grid[column][0]
        kind = bool if isinstance(sample, bool) else (float if isinstance(sample, float)
                                                      else str)
    elif column in _INT_FIELDS:
        kind = int
    elif column in ('locked', 'contact_truncated', 'stop_reached') or column in _PFL_BOOL:
        kind = bool
    elif column in ('case_key', 'scenario', 'stop_cause') or column in _PFL_TEXT:
        kind = str
    else:
        kind = float

    def decode(text: str) -> Any:
        if text == '' and kind is not str:
            return None
        if text == '' and column == 'stop_cause':
            return None
        if kind is bool:
            return text == 'true'
        return kind(text)

    return decode


class _CsvStore:
    """The append-only result file: what is done, and appending finished chunks."""

    def __init__(self, path: str, columns: List[str]) -> None:
        self.path = path
        self.columns = columns
        self.rows: Dict[int, List[str]] = {}
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise DataError(f'cannot write {path!r}: folder {folder!r} does not exist')
        if os.path.exists(path):
            self._load()
        else:
            self._rewrite([])

    def _load(self) -> None:
        try:
            with open(self.path, 'rb') as stream:
                data = stream.read()
        except OSError as exc:
            raise DataError(f'cannot read {self.path!r}: {exc.strerror}') from None
        # A kill can leave the last line half written: only whole lines count.
        cut = data.rfind(b'\n') + 1
        try:
            text = data[:cut].decode('utf-8')
        except UnicodeDecodeError:
            raise DataError(f'{self.path!r} is not a sweep CSV file (not UTF-8 text)') from None
        lines = list(csv.reader(io.StringIO(text, newline='')))
        if not lines:
            self._rewrite([])
            return
        if lines[0] != self.columns:
            raise DataError(f'{self.path!r} holds a different sweep (its columns differ from '
                            f"this grid's); choose another --out or delete the file")
        for number, cells in enumerate(lines[1:], start=2):
            if len(cells) != len(self.columns):
                raise DataError(f'{self.path!r}: line {number} has {len(cells)} columns, '
                                f'expected {len(self.columns)}')
            try:
                case = int(cells[0])
            except ValueError:
                raise DataError(f'{self.path!r}: line {number} has no case number') from None
            self.rows[case] = cells

    def keep_only(self, valid) -> None:
        """Drop rows that ``valid(case, cells)`` rejects and rewrite the file if any went."""
        kept = {c: cells for c, cells in self.rows.items() if valid(c, cells)}
        if len(kept) != len(self.rows) or not self._clean():
            self.rows = kept
            self._rewrite(sorted(kept))

    def _clean(self) -> bool:
        with open(self.path, 'rb') as stream:
            data = stream.read()
        return data.endswith(b'\n')

    def _rewrite(self, cases: Sequence[int]) -> None:
        tmp = f'{self.path}.tmp'
        try:
            with open(tmp, 'w', newline='', encoding='utf-8') as stream:
                writer = csv.writer(stream, lineterminator='\n')
                writer.writerow(self.columns)
                writer.writerows(self.rows[c] for c in cases)
                stream.flush()
                os.fsync(stream.fileno())
            os.replace(tmp, self.path)
        except OSError as exc:
            raise DataError(f'cannot write {self.path!r}: {exc.strerror}') from None

    def append(self, rows: Sequence[Dict[str, Any]]) -> None:
        """Append finished rows and flush them to disk in one write."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator='\n')
        for row in rows:
            cells = [export_value(row[c], text=True) for c in self.columns]
            writer.writerow(cells)
            self.rows[row['case']] = cells
        try:
            with open(self.path, 'a', newline='', encoding='utf-8') as stream:
                stream.write(buffer.getvalue())
                stream.flush()
                os.fsync(stream.fileno())
        except OSError as exc:
            raise DataError(f'cannot write {self.path!r}: {exc.strerror}') from None

    def finish(self) -> None:
        """Rewrite the file in grid order."""
        self._rewrite(sorted(self.rows))


def _ignore_sigint() -> None:
    # Ctrl-C is for the parent: it stops the pool; workers must not die mid-chunk with a
    # traceback each.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _local_results(jobs: List[tuple], workers: int):
    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            yield _run_chunk(job)
        return
    context = multiprocessing.get_context('fork' if sys.platform.startswith('linux')
                                          else None)
    pool = context.Pool(min(workers, len(jobs)), initializer=_ignore_sigint)
    try:
        yield from pool.imap_unordered(_run_chunk, jobs)
        pool.close()
    finally:
        pool.terminate()
        pool.join()


def _dask_results(jobs: List[tuple], address: str):
    try:
        from distributed import as_completed, Client
    except ImportError:
        raise DataError('--dask needs the distributed package') from None
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise DataError(f'cannot reach the Dask scheduler at {address!r}: {exc}') from None
    try:
        futures = client.map(_run_chunk, jobs, pure=False)
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.cancel(futures)
    finally:
        client.close()


def sweep(base: Scenario, grid: Mapping[str, Sequence[Any]], *,
          options: SolverOptions = SolverOptions(), workers: Optional[int] = None,
          out: Optional[str] = None, dask: Optional[str] = None,
          chunk_size: int = DEFAULT_CHUNK, progress: bool = False,
          counts: Optional[Dict[str, int]] = None,
          region: Any = None, kernel: str = 'auto') -> List[Dict[str, Any]]:
    """
    Simulate every case of a grid over scenario fields and return one row per case.

    Parameters
    ----------
    base
        The scenario every case starts from.
    grid
        ``{dotted key: values}``; the cases are the product of the axes, the first
        outermost (see :func:`parse_grid` for the command line's forms).
    options
        Error control of the integrator, for every case.
    workers
        Local worker processes (all cores by default; 1 runs in this process). Ignored
        with ``dask``.
    out
        CSV file for the rows. Finished chunks are appended and flushed as they come; a
        file left by an interrupted run of the same sweep is resumed (its finished chunks
        are not recomputed); at the end it is rewritten in grid order.
    dask
        Address of a Dask distributed scheduler (``tcp://host:port``) to run the chunks
        on, instead of local processes.
    chunk_size
        Cases per chunk: one batch, and the unit written and resumed. With the compiled
        kernel the rows depend neither on the workers nor on the chunk size; on the
        interpreted path they may differ in the last digits with the chunk size (batch
        arithmetic rounds by a few ulp differently per batch layout).
    progress
        Show a progress bar on standard error.
    counts
        If given, filled with ``resumed`` (cases taken from ``out``) and ``computed``.
    region
        The body region of every case's ISO/TS 15066 assessment: a
        :class:`~safe_linkage.core.pfl.BodyRegion`, a key of the shipped limits file, or
        None for the skull and forehead.
    kernel
        ``'auto'``, ``'compiled'`` or ``'numpy'`` (:mod:`~safe_linkage.core.kernel`): one
        choice for the whole sweep (with ``'auto'``, by its size), which every worker and
        Dask job follows; the kernel is loaded before the workers start.

    Returns
    -------
    list of dict
        One row per case in grid order: ``case`` (its index), ``case_key`` (a hash of
        the base scenario, solver options and the case's inputs), the grid keys, the
        fields of ``simulate --json`` (the summary, ``scenario`` and ``solver.*``), the
        assessment's :data:`~safe_linkage.core.pfl.PFL_TABLE_FIELDS` as ``pfl.*``.

    """
    grid = {str(k): tuple(v) for k, v in grid.items()}
    check_grid(base, grid)
    region = region_for(region)
    chunk_size = int(chunk_size)
    if chunk_size < 1:
        raise ParameterError('chunk_size', '', chunk_size, '[1, inf)')
    check_kernel(kernel)
    keys = list(grid)
    total = grid_size(grid)
    base_key = _base_key(base, options, region)
    store = _CsvStore(out, result_columns(keys)) if out is not None else None
    done_rows = _resumed_rows(store, grid, base_key, chunk_size) if store is not None else {}
    skip = {first for first in range(0, total, chunk_size) if first in done_rows}
    jobs = [(base, keys, first, grid_cases(grid, first, first + chunk_size), options,
             base_key, region, kernel)
            for first in range(0, total, chunk_size) if first not in skip]
    if counts is not None:
        counts.update(resumed=len(done_rows), computed=total - len(done_rows))
    jobs = _with_kernel(jobs, kernel, total * int(base.impact.duration / options.max_step))
    if dask:
        results = _dask_results(jobs, dask)
    else:
        results = _local_results(jobs, int(workers or os.cpu_count() or 1))
    _collect(results, store, done_rows, total, out, progress)
    return [done_rows[c] for c in range(total)]


def _with_kernel(jobs: List[tuple], kernel: str, steps: int) -> List[tuple]:
    """
    Return the jobs with the one kernel choice for the whole sweep, made here.

    ``steps`` is the whole sweep's (not what is left of it after a resume), so that a resumed
    sweep takes the path an uninterrupted one takes.
    """
    # Before any worker starts: forked workers inherit a loaded kernel.
    choice = resolve(kernel, steps)
    return [job[:-1] + (choice,) for job in jobs]


def _resumed_rows(store: '_CsvStore', grid: Mapping[str, Sequence[Any]], base_key: str,
                  chunk_size: int) -> Dict[int, Dict[str, Any]]:
    """
    Return the rows of whole finished chunks in ``store``, dropping the rest from it.

    A file of another sweep (any case with other inputs, base scenario, solver options or
    ISO/TS 15066 region) is refused with a DataError.
    """
    keys = list(grid)
    total = grid_size(grid)
    columns = store.columns

    def expected(case: int) -> Optional[str]:
        if not 0 <= case < total:
            return None
        return _case_key(base_key, keys, grid_cases(grid, case, case + 1)[0])

    mismatch = [c for c, cells in store.rows.items() if cells[1] != expected(c)]
    if mismatch:
        raise DataError(f'{store.path!r} holds results of a different sweep (case '
                        f'{mismatch[0]} has other inputs, base scenario, solver options or '
                        f'ISO/TS 15066 region); choose another --out or delete the file')
    # A chunk counts only when whole, so that a resumed chunk is the same batch.
    whole = set()
    for first in range(0, total, chunk_size):
        last = min(first + chunk_size, total)
        if all(c in store.rows for c in range(first, last)):
            whole.add(first)
    store.keep_only(lambda c, cells: (c // chunk_size) * chunk_size in whole)
    decoders = [_decoder(c, grid) for c in columns]
    return {case: {c: d(v) for c, d, v in zip(columns, decoders, cells)}
            for case, cells in store.rows.items()}


def _collect(results, store: Optional['_CsvStore'], done_rows: Dict[int, Dict[str, Any]],
             total: int, out: Optional[str], progress: bool) -> None:
    """Take the finished chunks as they come: into ``done_rows`` and appended to ``store``."""
    from tqdm import tqdm

    bar = tqdm(total=total, initial=len(done_rows), unit='case', disable=not progress,
               file=sys.stderr, dynamic_ncols=True, smoothing=0.1)
    try:
        for rows in results:
            if store is not None:
                store.append(rows)
            for row in rows:
                done_rows[row['case']] = row
            bar.update(len(rows))
    except KeyboardInterrupt:
        results.close()
        bar.close()
        raise SweepInterrupted(len(done_rows), total, out) from None
    finally:
        bar.close()
    if store is not None:
        store.finish()
