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

"""Sweeps: rows against single runs, grid order, resumption after real kills, Dask, errors."""

import csv
from dataclasses import fields
import itertools
import json
import os
import re
import signal
import time

import pytest
from safe_linkage import load_scenario, simulate, SolverOptions, sweep
from safe_linkage.core.impact import ImpactSummary
from safe_linkage.core.injury import ImpactFigures
from safe_linkage.core.pfl import PFL_TABLE_FIELDS
from safe_linkage.studies.sweep import parse_grid
from support import BIN, Process, SAFE_LINKAGE, safe_linkage as _run

DASK = str(BIN / 'dask')

# The sweep runs cases in lockstep batches on numpy arrays, simulate() on Python floats:
# they agree to rounding amplified by the stiff contact, far inside the integrator's error
# control (the bound test_impact uses for batch against single runs: a tenth of rtol).
ROUNDING = SolverOptions().rtol / 10

# A grid of a few seconds on two workers: long enough to interrupt in the middle.
RESUME_ARGS = ['--duration', '0.03', '--grid', 'linkage.preload=0.005:0.045:9',
               '--grid', 'impact.speed=1.0,1.5,2.0', '--grid', 'cover.thickness=0,0.01',
               '--chunk', '3', '--workers', '2', '--no-progress']


def _cases(grid):
    return [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]


def test_sweep_rows_equal_single_simulate_runs():
    base = load_scenario('reference_arm', {'impact.duration': 0.03})
    grid = {'linkage.locked': (False, True), 'cover.thickness': (0.0, 0.01),
            'arm.payload': (0.0, 1.5)}
    rows = sweep(base, grid, workers=2, chunk_size=3)
    cases = _cases(grid)
    assert [r['case'] for r in rows] == list(range(len(cases)))
    for row, inputs in zip(rows, cases):
        # Grid order is the product, first axis outermost (itertools.product's order).
        assert {k: row[k] for k in grid} == inputs
        single = simulate(base.with_overrides(inputs))
        summary = single.summary.to_dict()
        # The assessment's table fields are the row's pfl.* columns.
        summary.update({f'pfl.{k}': summary['pfl'][k] for k in PFL_TABLE_FIELDS})
        del summary['pfl']
        for name, value in summary.items():
            if isinstance(value, float):
                assert row[name] == pytest.approx(value, rel=ROUNDING, abs=1e-12), name
            else:
                assert row[name] == value, name
        assert row['scenario'] == base.name
        # Same step sequence until rounding tips a decision on its threshold (test_impact).
        assert abs(row['solver.steps'] - single.stats.steps) <= 0.05 * single.stats.steps


def test_grid_ranges_are_inclusive_and_typed():
    grid = parse_grid(['linkage.preload=0:0.06:4', 'linkage.locked=true,false',
                       'arm.plane=horizontal,vertical'])
    assert grid['linkage.preload'] == pytest.approx((0.0, 0.02, 0.04, 0.06), abs=1e-15)
    assert grid['linkage.locked'] == (True, False)
    assert grid['arm.plane'] == ('horizontal', 'vertical')


def _data_rows(path):
    if not path.exists():
        return 0
    with open(path, encoding='utf-8') as stream:
        return max(0, sum(1 for line in stream if line.endswith('\n')) - 1)


def _interrupt(out, sig):
    """Start a real sweep, let it write some chunks, send ``sig``; return its status."""
    proc = Process([SAFE_LINKAGE, 'sweep', *RESUME_ARGS, '--out', out], name=out.stem,
                   logs=out.parent, merge=False, group=True)
    try:
        deadline = time.monotonic() + 120
        while _data_rows(out) < 6 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.running(), 'the sweep ended before it could be interrupted'
        proc.send(sig)
        return proc.wait(60), proc.stderr()
    finally:
        if proc.running():
            proc.send(signal.SIGKILL)
            proc.wait(30)
        # A killed parent leaves its worker processes behind: they are in its session.
        proc.signal_group(signal.SIGKILL)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGKILL], ids=['SIGINT', 'SIGKILL'])
def test_an_interrupted_sweep_resumes_to_the_same_csv(tmp_path, sig):
    whole = tmp_path / 'whole.csv'
    done = _run('sweep', *RESUME_ARGS, '--out', str(whole))
    assert done.returncode == 0, done.stderr
    total = _data_rows(whole)
    assert total == 9 * 3 * 2 and '54 computed, 0 resumed' in done.stdout

    part = tmp_path / 'part.csv'
    status, err = _interrupt(part, sig)
    if sig == signal.SIGINT:
        assert status == 130 and err.strip().startswith('interrupted:'), err
        assert 'Traceback' not in err
    else:
        assert status == -signal.SIGKILL
    kept = _data_rows(part)
    assert 0 < kept < total
    resumed = _run('sweep', *RESUME_ARGS, '--out', str(part))
    assert resumed.returncode == 0, resumed.stderr
    # Only whole chunks of 3 are kept from the interrupted file; the rest is computed.
    found = re.search(r'(\d+) computed, (\d+) resumed', resumed.stdout)
    counts = {'computed': int(found.group(1)), 'resumed': int(found.group(2))}
    assert counts['resumed'] % 3 == 0 and counts['resumed'] >= kept - 2
    assert counts['computed'] + counts['resumed'] == total and counts['computed'] < total
    assert part.read_bytes() == whole.read_bytes()


def test_a_csv_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / 'sweep.csv'
    assert _run('sweep', '--duration', '0.01', '--grid', 'impact.speed=1,2', '--out',
                str(out)).returncode == 0
    done = _run('sweep', '--duration', '0.01', '--grid', 'impact.speed=1,3', '--out',
                str(out))
    assert done.returncode == 2
    assert done.stderr.startswith('error: ') and 'different sweep' in done.stderr


@pytest.mark.parametrize('grid, words', [
    ('linkage.prelod=0.01,0.02', ["'linkage.prelod'", 'linkage.preload']),
    ('linkage.preload=0:0.02:x', ['linkage.preload', "'0:0.02:x'", '[m]', 'start:stop:count']),
    ('linkage.preload=0.5:0.6:2', ['linkage.preload', '0.5', ' m', '[0, 0.06]']),
    ('impact.speed=1,25', ['impact.speed', '25', 'm/s', '(0, 20]']),
])
def test_bad_grid_input_gives_one_error_line(tmp_path, grid, words):
    done = _run('sweep', '--grid', grid, '--out', str(tmp_path / 'x.csv'))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: '), done.stderr
    for word in words:
        assert word in lines[0]
    assert not (tmp_path / 'x.csv').exists()


def wait_for_scheduler(info, scheduler, timeout=60.0):
    """
    Return the scheduler's address once its file holds it (bounded: a hang fails).

    The file appears before it is fully written: it is read until it parses with an address.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            return json.loads(info.read_text())['address']
        except (OSError, ValueError, KeyError):   # not there yet, or half written
            assert scheduler.running(), scheduler.output()
            time.sleep(0.1)
    raise AssertionError(f'no scheduler address in {info} after {timeout:g} s:\n'
                         f'{scheduler.output()}')


def test_the_dask_path_gives_the_same_rows_as_the_local_one(tmp_path):
    # distributed is a dependency of `sweep --dask` (requirements.txt): imported, not skipped.
    import distributed  # noqa: F401
    base = load_scenario('reference_arm', {'impact.duration': 0.02})
    grid = {'linkage.preload': (0.0, 0.02, 0.04), 'impact.speed': (1.0, 2.0),
            'linkage.locked': (False, True)}
    local = sweep(base, grid, workers=1, chunk_size=4)

    info = tmp_path / 'scheduler.json'
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON='False')
    procs = []
    try:
        procs.append(Process([DASK, 'scheduler', '--host', '127.0.0.1', '--port', '0',
                              '--no-dashboard', '--scheduler-file', info],
                             name='dask_scheduler', logs=tmp_path))
        address = wait_for_scheduler(info, procs[0])
        assert address.startswith('tcp://127.0.0.1:')
        for n in range(2):
            procs.append(Process([DASK, 'worker', address, '--host', '127.0.0.1', '--nthreads',
                                  '1', '--no-nanny', '--no-dashboard'],
                                 name=f'dask_worker{n}', logs=tmp_path, env=env))
        out = tmp_path / 'dask.csv'
        remote = sweep(base, grid, dask=address, chunk_size=4, out=str(out))
        via_cli = _run('sweep', '--duration', '0.02', '--grid',
                       'linkage.preload=0,0.02,0.04', '--grid', 'impact.speed=1,2',
                       '--grid', 'linkage.locked=false,true', '--chunk', '4', '--dask',
                       address, '--out', str(tmp_path / 'cli.csv'))
    finally:
        for proc in reversed(procs):
            proc.stop(signal.SIGTERM, timeout=20)
    assert remote == local
    assert via_cli.returncode == 0, via_cli.stderr
    assert (tmp_path / 'cli.csv').read_bytes() == out.read_bytes()
    with open(out, newline='', encoding='utf-8') as stream:
        header = next(csv.reader(stream))
    assert header[:5] == ['case', 'case_key', *grid]
    summary = {f.name for f in fields(ImpactSummary) if f.name not in ('figures', 'pfl')}
    assert summary | {f.name for f in fields(ImpactFigures)} <= set(header)
    assert {f'pfl.{name}' for name in PFL_TABLE_FIELDS} <= set(header)
