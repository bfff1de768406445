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
``safe-linkage paper-studies OUTDIR``: the paper's studies as a report, run as a user would.

The suite runs the reduced grid (``--quick``, a few seconds: the same code paths with two
or so points per axis); ``SAFE_LINKAGE_FULL_REPRODUCE=1`` runs the full report instead
(about half a minute on two cores; the main job, ``scripts/demo``, runs it too). The
expectations come from the published figures, closed-form equations written here and
independent ``simulate()`` runs, never from the report code itself. ``reproduce``, the
former spelling of ``paper-studies OUTDIR`` and (without OUTDIR) of ``reference-table``, is
checked to do the same with a deprecation line on standard error.
"""

import csv
import math
import os
from pathlib import Path
import re
import subprocess

import pytest
from safe_linkage import load_scenario, simulate
from support import SAFE_LINKAGE, safe_linkage as run, strict_json

FULL = os.environ.get('SAFE_LINKAGE_FULL_REPRODUCE') == '1'
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
# Batch and single runs share the method, tolerances and contact sampling; they differ by
# floating-point rounding only, which test_impact bounds at a tenth of rtol (1e-8), and the
# CSV keeps every digit (repr): so 1e-8 (a change of method or step limit moves these
# figures by more than 1e-4).
BATCH_VS_SINGLE = 1e-8
DEPRECATED = ('safe-linkage: "reproduce" is deprecated and goes in the next release; use '
              '"reference-table" or "paper-studies OUTDIR"')


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp('paper') / 'out'
    done = run('paper-studies', str(folder), '--json', *(() if FULL else ('--quick',)))
    assert done.returncode == 0, done.stderr
    assert done.stderr == ''
    return folder, strict_json(done.stdout)


def read_csv(path):
    with open(path, newline='', encoding='utf-8') as stream:
        rows = list(csv.reader(stream))
    return rows[0], [dict(zip(rows[0], r)) for r in rows[1:]], rows


def stated_tables(text):
    """Return the CSV files report.md names, each with the columns it states."""
    out = {}
    for line in text.splitlines():
        m = re.match(r'Data: \[`([^`]+\.csv)`\]\(([^)]+)\); columns: (.*)$', line)
        if m:
            assert m.group(1) == m.group(2)
            out[m.group(1)] = re.findall(r'`([^`]+)`', m.group(3))
    return out


def value(text):
    if text in ('True', 'False'):
        return text == 'True'
    try:
        return float(text)
    except ValueError:
        return text


def scenario_of(row):
    """Return the scenario of a row: its base scenario and ``section.field [unit]`` columns."""
    overrides = {}
    for column, text in row.items():
        key = column.split(' [')[0]
        if re.fullmatch(r'(arm|head|cover|linkage|motor|impact)\.\w+', key):
            overrides[key] = value(text)
    return load_scenario(row['scenario'], overrides)


def test_the_report_names_every_figure_and_table_and_they_are_valid(report):
    folder, written = report
    text = (folder / 'report.md').read_text(encoding='utf-8')
    figures = re.findall(r'!\[[^\]]*\]\(([^)]+\.png)\)', text)
    tables = stated_tables(text)
    # Every study of issue 7 is in the report, each with its one-sentence summary.
    for title in ('torque and stiffness against rotation', 'Table 4', 'against time',
                  'published locked row', 'several preloads', 'linkage positions',
                  'arm masses', 'impact speeds', 'cover thicknesses', 'spring stiffnesses',
                  'Pendulum testbed', 'permissible speed against payload'):
        assert title in text, title
    assert text.count('**What it shows.**') == text.count('**Against the paper.**') == 13
    assert len(figures) == 16 and len(tables) == 14
    assert sorted(Path(p).name for p in written['figures']) == sorted(figures)
    assert sorted(Path(p).name for p in written['tables']) == sorted(tables)
    for name in figures:
        data = (folder / name).read_bytes()
        assert data[:8] == PNG_SIGNATURE and data[12:16] == b'IHDR', name
        width, height = int.from_bytes(data[16:20], 'big'), int.from_bytes(data[20:24], 'big')
        assert width >= 600 and height >= 300, (name, width, height)
    for name, columns in tables.items():
        header, rows, raw = read_csv(folder / name)
        assert header == columns, name
        assert rows, name
        assert all(len(r) == len(header) for r in raw), name
    assert (folder / 'report.md').stat().st_size > 5000


def test_sampled_rows_match_independent_simulate_runs(report):
    folder, _ = report
    checks = 0
    for name in ('cover_preload.csv', 'payload_speed.csv', 'threshold_stiffness.csv',
                 'testbed_records.csv', 'testbed_options.csv'):
        _, rows, _ = read_csv(folder / name)
        for row in (rows[0], rows[-1]):
            s = simulate(scenario_of(row)).summary
            assert float(row['peak_force [N]']) == pytest.approx(s.peak_force_n,
                                                                 rel=BATCH_VS_SINGLE)
            assert float(row['hic36 [-]']) == pytest.approx(s.hic36, rel=BATCH_VS_SINGLE)
            assert float(row['first_peak_accel [m/s^2]']) == pytest.approx(
                s.first_impact_peak_accel_mps2, rel=BATCH_VS_SINGLE)
            assert value(row['linkage.locked [-]']) is s.locked
            checks += 1
    assert checks == 10


def test_permissible_speeds_hold_under_independent_simulate_runs(report):
    folder, _ = report
    _, rows, _ = read_csv(folder / 'permissible_speed.csv')
    series = {r['series'] for r in rows}
    assert series == {'locked', 'free, planned preload', 'free, no preload'}
    for row in (rows[0], rows[-1]):
        scenario = scenario_of(row)
        limit = {'skull_forehead': 130.0, 'face': 65.0}[row['pfl.region [-]']]  # Table A.2
        assert float(row['force_limit [N]']) == limit    # the head: never 2 x
        under = simulate(scenario.with_overrides(
            {'impact.speed': float(row['permissible_speed [m/s]'])})).summary
        over = simulate(scenario.with_overrides(
            {'impact.speed': float(row['upper_speed [m/s]'])})).summary
        assert under.peak_force_n <= limit < over.peak_force_n
    for row in rows:
        # Annex A.3 with m_R = M/2 + m_L = 6/2 + payload, m_H = 4.4 kg, k = 150 or 75 N/mm.
        payload = float(row['arm.payload [kg]'])
        force, k = {'skull_forehead': (130.0, 150e3), 'face': (65.0, 75e3)}[
            row['pfl.region [-]']]
        mu = 1.0 / (1.0 / 4.4 + 1.0 / (3.0 + payload))
        assert float(row['energy_model_speed [m/s]']) == pytest.approx(
            force / math.sqrt(mu * k), rel=1e-12)


def test_time_histories_are_the_simulated_series(report):
    folder, _ = report
    _, rows, _ = read_csv(folder / 'time_histories.csv')
    series = sorted({(r['series'], r['cover.thickness [m]']) for r in rows})
    assert len(series) >= 4
    name, cover = series[-1]
    mine = [r for r in rows if (r['series'], r['cover.thickness [m]']) == (name, cover)]
    result = simulate(scenario_of(mine[0]))
    # The histories are simulate() runs themselves: the same numbers to the last digit
    # (1e-12 relative leaves room only for the decimal round trip, which repr makes exact).
    assert len(mine) == len(result.series.t)
    assert max(float(r['contact_force [N]']) for r in mine) == pytest.approx(
        result.summary.peak_force_n, rel=1e-12)
    assert float(mine[-1]['t [s]']) == pytest.approx(result.series.t[-1], rel=1e-12)


def test_peak_table_sets_the_published_locked_row_beside_ours(report):
    folder, _ = report
    text = (folder / 'report.md').read_text(encoding='utf-8')
    assert '| locked (paper, Table 3 rigid) | 10 mm | 1404 | 427 | 20.81 |' in text
    _, rows, _ = read_csv(folder / 'peak_table.csv')
    locked = [r for r in rows
              if r['series'] == 'locked' and float(r['cover.thickness [m]']) == 0.010][0]
    # The specification: a faithful model lands within about 1 % of each published figure;
    # 2 % leaves room for the difference in the paper's own rounding and integration.
    assert float(locked['peak_force [N]']) == pytest.approx(1404.0, rel=0.02)
    assert float(locked['peak_accel [m/s^2]']) == pytest.approx(427.0, rel=0.02)
    assert float(locked['hic36 [-]']) == pytest.approx(20.81, rel=0.02)
    free = [r for r in rows if r['linkage.locked [-]'] == 'False'
            and float(r['cover.thickness [m]']) == 0.010]
    for r in free:
        reduction = 100.0 * (1.0 - float(r['peak_force [N]']) / float(locked['peak_force [N]']))
        assert float(r['force_reduction [%]']) == pytest.approx(reduction, rel=1e-12)
        assert float(r['first_peak_force [N]']) < float(locked['first_peak_force [N]'])


def test_linkage_law_and_table4_follow_the_closed_form_equations(report):
    folder, _ = report
    k_s, r = 44.0e3, 0.028
    _, rows, _ = read_csv(folder / 'linkage_law.csv')
    for row in rows:
        f_si = k_s * float(row['x_so [m]'])
        b = math.radians(float(row['opening [deg]']))
        torque = f_si * r * math.cos(b / 2) + k_s * r * r * math.sin(b)       # eq. (5)
        stiffness = -0.5 * f_si * r * math.sin(b / 2) + k_s * r * r * math.cos(b)  # eq. (6)
        # Rounding only: the model evaluates the same expressions (at beta_0 + b, which
        # the torque law maps back to b).
        assert float(row['torque [N*m]']) == pytest.approx(torque, rel=1e-9)
        assert float(row['stiffness [N*m/rad]']) == pytest.approx(
            stiffness, rel=1e-9, abs=1e-9)
    _, rows, _ = read_csv(folder / 'table4.csv')
    published = {1: (1.23, 1.32), 3: (3.70, 3.53), 5: (6.16, 6.30), 7: (8.62, 8.26)}
    assert len(rows) == 4
    for row in rows:
        theory, measured = published[round(1e3 * float(row['x_so [m]']))]
        # The paper prints two decimals: agreement within half a unit of the last one.
        assert float(row['threshold_ours [N*m]']) == pytest.approx(theory, abs=0.005)
        assert float(row['threshold_paper_measured [N*m]']) == measured
        assert float(row['stiffness_ours [N*m/rad]']) == pytest.approx(34.5, abs=0.05)


def test_pendulum_speed_follows_the_swing_from_26_degrees(report):
    folder, _ = report
    _, rows, _ = read_csv(folder / 'testbed_records.csv')
    # The model as it was swings without losses (the variants with losses are slower).
    rows = [r for r in rows if r['variant'] == 'model']
    m1, m2, l1, l2, l_p, g = 1.25, 0.75, 0.46, 0.26, 0.41, 9.80665
    speeds = set()
    for row in rows:
        m_p = float(row['arm.proximal_mass [kg]'])
        # Uniform rods and a point mass about the base joint; energy from 26° to the bottom.
        inertia = m1 * l1 ** 2 / 3 + m_p * l_p ** 2 + m2 * (l1 ** 2 + l1 * l2 + l2 ** 2 / 3)
        moment = m1 * l1 / 2 + m_p * l_p + m2 * (l1 + l2 / 2)
        omega = math.sqrt(2 * g * (1 - math.cos(math.radians(26))) * moment / inertia)
        assert float(row['impact.speed [m/s]']) == pytest.approx(omega * (l1 + l2), rel=1e-12)
        speeds.add(float(row['impact.speed [m/s]']))
    assert len(speeds) >= 2  # the speed changes with the extra mass
    covers = {float(r['cover.thickness [m]']) for r in rows}
    assert covers == {0.012, 0.002}
    # The reduction of the first acceleration peak, free against locked in each series,
    # from independent simulate() runs of the scenario each row names (its override
    # columns): 100 (1 - free / locked), each peak to BATCH_VS_SINGLE, so the percentage to
    # 100 (free / locked) 2 BATCH_VS_SINGLE (1e-6 points).
    overrides = [k for k in rows[0]
                 if re.fullmatch(r'(arm|cover|head|impact|linkage)\.\w+ \[.*\]', k)]
    first = {}
    for r in rows:
        o = {}
        for k in overrides:
            v = r[k]
            o[k.split(' ')[0]] = (v == 'True') if v in ('True', 'False') else (
                float(v) if re.fullmatch(r'[-+0-9.eE]+', v) else v)
        peak = simulate(load_scenario(r['scenario'], o)).summary.first_impact_peak_accel_mps2
        assert float(r['first_peak [m/s^2]']) == pytest.approx(peak, rel=BATCH_VS_SINGLE)
        first[id(r)] = peak
    locked = {r['series']: first[id(r)] for r in rows if r['linkage.locked [-]'] == 'True'}
    for r in rows:
        reduction = float(r['first_peak_reduction [%]'])
        if r['linkage.locked [-]'] == 'True':
            continue
        ratio = first[id(r)] / locked[r['series']]
        assert reduction == pytest.approx(100 * (1 - ratio), abs=200 * ratio * BATCH_VS_SINGLE)
        assert reduction > 0.0   # freeing the linkage lowers the first peak in every series


def markdown_table(text, heading):
    """Return the rows of the first Markdown table after a line starting with ``heading``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(heading))
    rows = []
    for line in lines[start + 1:]:
        if line.startswith('|'):
            rows.append([c.strip() for c in line.strip('|').split('|')])
        elif rows:
            break
    return rows[0], rows[2:]


def test_study_12_sets_every_measured_figure_beside_the_model(report):
    folder, _ = report
    text = (folder / 'report.md').read_text(encoding='utf-8')
    header, rows = markdown_table(text, '**Measured against the model**')
    assert header[:3] == ['measured figure', 'case', 'measured']
    _, data, _ = read_csv(folder / 'testbed_records.csv')
    masses = sorted({float(r['m_p [kg]']) for r in data})
    for m_p in masses:
        case = f'm_p = {m_p:g} kg'
        for figure in ('polyurethane: first-peak reduction', 'rubber: first-peak reduction',
                       'polyurethane: larger preload', 'rubber, locked: rebounds',
                       'rubber, free: later impacts', 'impact speed'):
            assert any(r[0].startswith(figure) and r[1] == case for r in rows), (figure, case)
    assert 'The threshold at x_so = 7 mm: the paper uses 8.3 N·m' in text
    # The reductions and their differences from the measured figures are the CSV's.
    measured = {0.0: 39.0, 0.9: 45.0, 2.7: 55.0}
    for r in rows:
        if not r[0].endswith('first-peak reduction, free against locked'):
            continue
        m_p = float(r[1].split('= ')[1].split(' kg')[0])
        cover = 'foam' if r[0].startswith('polyurethane') else 'rubber'
        target = measured[m_p] if cover == 'foam' else 0.0
        for variant, cell, diff in (('model', r[3], r[4]), ('combined', r[5], r[6])):
            reductions = [float(d['first_peak_reduction [%]']) for d in data
                          if d['variant'] == variant and d['cover'] == cover
                          and float(d['m_p [kg]']) == m_p and d['linkage.locked [-]'] == 'False']
            lo, hi = min(reductions), max(reductions)
            assert cell.replace(' %', '').split('–')[0] == f'{lo:.0f}'
            assert diff.split(' (')[0].split(' to ')[0] == f'{lo - target:+.0f}'
            assert diff.split(' (')[0].split(' to ')[-1] == f'{hi - target:+.0f}'
    # Every variant of the study is in the one table of effects against cases.
    _, effects = markdown_table(text, '**Each candidate effect on every case**')
    named = {re.match(r'`([^`]+)`', r[1]).group(1) for r in effects}
    _, options, _ = read_csv(folder / 'testbed_options.csv')
    ran = {d['variant'] for d in data + options} - {'bare'}
    assert named == ran


def test_the_former_spelling_writes_the_same_report(report, tmp_path):
    folder, written = report
    old = tmp_path / 'old'
    done = run('reproduce', str(old), '--json', *(() if FULL else ('--quick',)))
    assert done.returncode == 0, done.stderr
    assert done.stderr == DEPRECATED + '\n'
    mine = strict_json(done.stdout)
    assert sorted(mine) == sorted(written)
    assert mine['cases'] == written['cases']
    for key in ('figures', 'tables'):
        assert [Path(p).name for p in mine[key]] == [Path(p).name for p in written[key]]
        assert all(Path(p).parent == old for p in mine[key])
    assert stated_tables((old / 'report.md').read_text(encoding='utf-8')) == stated_tables(
        (folder / 'report.md').read_text(encoding='utf-8'))


@pytest.mark.parametrize('args, stderr', [(['reference-table'], ''),
                                          (['reproduce'], DEPRECATED + '\n')])
def test_no_outdir_still_prints_the_reference_table(tmp_path, args, stderr):
    done = run(*args, '--out', str(tmp_path / 'table'))
    assert done.returncode == 0, done.stderr
    assert done.stderr == stderr
    assert '| peak contact force [N] |' in done.stdout
    assert (tmp_path / 'table' / 'report.json').is_file()


def unwritable_folder(tmp_path):
    if os.geteuid() != 0:
        folder = tmp_path / 'read-only'
        folder.mkdir()
        folder.chmod(0o500)
        return folder / 'out'
    # Permissions do not stop root; sysfs refuses a new folder to anyone.
    return Path('/sys/safe_linkage_reproduce_test')


# Only the former spelling has both modes to mix up; the new commands refuse the other
# mode's options in their parsers (the last test).
@pytest.mark.parametrize('command, case', [
    *(('paper-studies', case) for case in ('file', 'unwritable', 'workers')),
    *(('reproduce', case) for case in ('file', 'unwritable', 'workers',
                                       'quick-without-outdir', 'out-with-outdir'))])
def test_bad_outdir_is_one_error_line_and_exit_2(tmp_path, case, command):
    if case == 'file':
        target = tmp_path / 'a_file'
        target.write_text('not a folder\n', encoding='utf-8')
        args = [command, str(target)]
    elif case == 'unwritable':
        target = unwritable_folder(tmp_path)
        args = [command, str(target)]
    elif case == 'workers':
        target = tmp_path / 'out'
        args = [command, str(target), '--workers', '0']
    elif case == 'quick-without-outdir':
        target = tmp_path / 'out'
        args = [command, '--quick', '--out', str(target)]
    else:
        target = tmp_path / 'out'
        args = [command, str(target), '--out', str(tmp_path / 'table')]
    done = run(*args, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    if command == 'reproduce':
        # The deprecation line comes first, whatever follows.
        assert lines[:1] == [DEPRECATED], done.stderr
        lines = lines[1:]
    assert len(lines) == 1 and lines[0].startswith('error: '), done.stderr
    assert 'Traceback' not in done.stderr and done.stdout == ''
    if case in ('file', 'unwritable'):
        assert str(target) in lines[0]
    else:
        assert not target.exists()  # refused before anything was written
        assert not (tmp_path / 'table').exists()
    if case == 'file':
        assert target.read_text(encoding='utf-8') == 'not a folder\n'


@pytest.mark.parametrize('args, message', [
    (['reference-table', '--quick'], 'error: unrecognized arguments: --quick'),
    (['reference-table', '--workers', '2'], 'error: unrecognized arguments: --workers 2'),
    (['reference-table', 'somewhere'], 'error: unrecognized arguments: somewhere'),
    (['paper-studies', 'x', '--out', 'y'], 'error: unrecognized arguments: --out y'),
    (['paper-studies'], 'error: the following arguments are required: OUTDIR'),
])
def test_each_new_command_refuses_the_other_modes_options(tmp_path, args, message):
    # Where `reproduce` had to refuse a mix of its two modes, each command has only its own.
    done = subprocess.run([SAFE_LINKAGE, *args], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    assert done.returncode == 2 and 'Traceback' not in done.stderr and done.stdout == ''
    assert message in done.stderr.splitlines()[-1]
    assert list(tmp_path.iterdir()) == []  # refused before anything was written


@pytest.mark.parametrize('case', ['file', 'unwritable'])
def test_reference_table_folder_it_cannot_write_is_one_error_line(tmp_path, case):
    if case == 'file':
        target = tmp_path / 'a_file'
        target.write_text('not a folder\n', encoding='utf-8')
    else:
        target = unwritable_folder(tmp_path)
    done = run('reference-table', '--out', str(target), timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: report folder '), done.stderr
    assert str(target) in lines[0] and 'Traceback' not in done.stderr
    if case == 'file':
        assert target.read_text(encoding='utf-8') == 'not a folder\n'
