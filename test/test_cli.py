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

"""The safe-linkage command line, run as a user would: a real process, real files."""

import csv
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from safe_linkage import load_scenario, simulate
from safe_linkage.analysis.records import AnalyzeSettings
from safe_linkage.core.errors import ParameterError, SafeLinkageError
from safe_linkage.studies.safe_speed import safe_speed
from support import SAFE_LINKAGE, safe_linkage as run, strict_json


def test_the_executable_is_on_the_environment_path():
    assert os.access(SAFE_LINKAGE, os.X_OK)
    done = subprocess.run([sys.executable, '-m', 'safe_linkage', '--help'], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0 and 'simulate' in done.stdout
    done = subprocess.run([sys.executable, '-m', 'safe_linkage.cli', '--help'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and 'reference-table' in done.stdout


def test_simulate_json_has_the_documented_fields_and_matches_the_api():
    done = run('simulate', '--scenario', 'reference_arm', '--locked', '--duration', '0.05',
               '--json')
    assert done.returncode == 0, done.stderr
    out = strict_json(done.stdout)
    for key in ('peak_force_n', 'peak_accel_mps2', 'hic36', 'hic36_t1_s', 'hic36_t2_s',
                'hic15', 'max_linkage_angle_rad'):
        assert isinstance(out[key], float)
    api = simulate(load_scenario('reference_arm', {'linkage.locked': True,
                                                   'impact.duration': 0.05})).summary
    assert out['peak_force_n'] == api.peak_force_n and out['hic36'] == api.hic36


def test_simulate_options_reach_the_scenario():
    done = run('simulate', '--preload', '0.03', '--no-locked', '--cover-thickness', '0',
               '--impact-speed', '1.5', '--payload', '0.5', '--set', 'head.mass=4.0',
               '--duration', '0.03', '--json')
    assert done.returncode == 0, done.stderr
    out = strict_json(done.stdout)
    expected = simulate(load_scenario('reference_arm', {
        'linkage.preload': 0.03, 'linkage.locked': False, 'cover.thickness': 0.0,
        'impact.speed': 1.5, 'arm.payload': 0.5, 'head.mass': 4.0,
        'impact.duration': 0.03})).summary
    assert out['preload_m'] == 0.03 and out['locked'] is False
    assert out['peak_force_n'] == expected.peak_force_n


def test_simulate_writes_csv_and_plot(tmp_path):
    csv_path, png_path = tmp_path / 'series.csv', tmp_path / 'impact.png'
    json_path = tmp_path / 'summary.json'
    done = run('simulate', '--duration', '0.03', '--csv', str(csv_path), '--plot',
               str(png_path), '--json-file', str(json_path))
    assert done.returncode == 0, done.stderr
    assert 'peak contact force' in done.stdout
    with open(csv_path, newline='', encoding='utf-8') as stream:
        rows = list(csv.reader(stream))
    assert rows[0][:3] == ['t [s]', 'theta [rad]', 'beta [rad]']
    assert 'contact_force [N]' in rows[0]
    data = np.array(rows[1:], dtype=float)
    assert data[-1, 0] == pytest.approx(0.03)
    assert png_path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert strict_json(json_path.read_text(encoding='utf-8'))['peak_force_n'] > 0


@pytest.mark.parametrize('args, message', [
    (['simulate', '--set', 'arm.m1=-2'], 'arm.m1 = -2.0 kg is invalid; valid range: [0.05, 100]'),
    (['simulate', '--preload', '0.08'], 'linkage.preload = 0.08 m is invalid'),
    (['simulate', '--set', 'arm.mass=1'], "unknown scenario key 'arm.mass'"),
    (['simulate', '--set', 'head.mass=nan'], 'head.mass = nan kg'),
    (['simulate', '--set', 'nonsense'], '--set expects dotted.key=value'),
    (['simulate', '--scenario', 'nowhere'], "unknown scenario 'nowhere'"),
    (['simulate', '--csv', '/no/such/folder/x.csv'], 'does not exist'),
    (['hic', 'missing.csv'], "cannot read 'missing.csv'"),
])
def test_bad_input_exits_2_with_a_clear_error_and_no_traceback(args, message, tmp_path):
    done = run(*args, cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.startswith('error: ')
    assert message in done.stderr
    assert 'Traceback' not in done.stderr


def test_argparse_errors_also_exit_2():
    done = run('simulate', '--preload', 'lots')
    assert done.returncode == 2 and 'Traceback' not in done.stderr


def write_half_sine(path, period=0.01, amplitude=60.0, unit_scale=1.0, header=True):
    t = np.linspace(0.0, period, 2001)
    a = amplitude * np.sin(np.pi * t / period) * unit_scale
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        if header:
            writer.writerow(['time_s', 'accel'])
        writer.writerows(zip(t.tolist(), a.tolist()))


def test_hic_of_a_half_sine_recording(tmp_path):
    period, amplitude = 0.01, 60.0
    expected = 0.414646 * period * amplitude ** 2.5
    g_file, si_file = tmp_path / 'g.csv', tmp_path / 'si.csv'
    write_half_sine(g_file)
    write_half_sine(si_file, unit_scale=9.80665, header=False)
    for path, unit in ((g_file, 'g'), (si_file, 'mps2')):
        done = run('hic', str(path), '--units', unit, '--json')
        assert done.returncode == 0, done.stderr
        out = strict_json(done.stdout)
        assert out['hic'] == pytest.approx(expected, rel=1e-4)
        assert out['t1_s'] < 0.005 < out['t2_s']
    short = strict_json(run('hic', str(g_file), '--units', 'g', '--window', '0.002',
                            '--json').stdout)
    assert short['t2_s'] - short['t1_s'] <= 0.002 + 1e-12 and short['hic'] < expected


def test_hic_with_cfc_filter_and_three_axes(tmp_path):
    fs = 20_000.0
    t = np.arange(0.0, 0.05, 1.0 / fs)
    mag = 80.0 * np.exp(-((t - 0.025) / 0.003) ** 2)
    path = tmp_path / 'tri.csv'
    np.savetxt(path, np.column_stack((t, 0.6 * mag, 0.8 * mag, 0.0 * mag)), delimiter=',')
    plain = strict_json(run('hic', str(path), '--units', 'g', '--json').stdout)
    filtered = strict_json(run('hic', str(path), '--units', 'g', '--cfc', '1000',
                               '--json').stdout)
    # A smooth 3 ms pulse passes CFC 1000 almost untouched.
    assert filtered['hic'] == pytest.approx(plain['hic'], rel=1e-3)
    gauss = 80.0 ** 2.5 * 0.003 * math.sqrt(math.pi / 2.5)  # upper bound: whole pulse
    assert plain['hic'] < gauss


@pytest.mark.parametrize('content, message', [
    ('t,a\n0,1\n0.001,x\n', 'line 3 is not numeric'),
    ('t,a\n0,1\n0.001\n', 'line 3 has 1 columns, expected 2'),
    ('0,1\n', 'at least 2 data rows'),
    ('0,1\n0.001,2\n0.0005,3\n', 'time must increase strictly'),
])
def test_malformed_csv_is_rejected(tmp_path, content, message):
    path = tmp_path / 'bad.csv'
    path.write_text(content, encoding='utf-8')
    done = run('hic', str(path))
    assert done.returncode == 2 and message in done.stderr and 'Traceback' not in done.stderr


def test_hic_window_of_zero_is_rejected(tmp_path):
    path = tmp_path / 'ok.csv'
    write_half_sine(path)
    done = run('hic', str(path), '--window', '0')
    assert done.returncode == 2
    assert '--window = 0.0 s is invalid; valid range: (0, inf) s' in done.stderr


def test_fields_lists_every_key_with_its_unit():
    done = run('fields')
    assert done.returncode == 0
    assert 'linkage.preload' in done.stdout and '[m]' in done.stdout


DEPRECATED = ('safe-linkage: "reproduce" is deprecated and goes in the next release; use '
              '"reference-table" or "paper-studies OUTDIR"\n')


@pytest.mark.parametrize('command, stderr', [('reference-table', ''),
                                             ('reproduce', DEPRECATED)])
def test_reference_table_writes_the_report(tmp_path, command, stderr):
    # `reproduce` without OUTDIR is the former spelling: the same table, one line more.
    done = run(command, '--out', str(tmp_path / 'report'))
    assert done.returncode == 0, done.stderr
    assert done.stderr == stderr
    report = strict_json((tmp_path / 'report' / 'report.json').read_text(encoding='utf-8'))
    assert report['locked']['paper'] == {'peak_force_n': 1404.0, 'peak_accel_mps2': 427.0,
                                         'hic36': 20.81}
    assert len(report['free']) == 6
    assert '| peak contact force [N] |' in (tmp_path / 'report' / 'report.md').read_text(
        encoding='utf-8')


def test_a_contact_cut_off_by_the_end_of_the_run_is_flagged():
    done = run('simulate', '--duration', '0.004')
    assert done.returncode == 0, done.stderr
    assert 'truncated' in done.stdout and 'not final' in done.stdout
    assert done.stderr.startswith('warning: ') and 'not final' in done.stderr
    out = strict_json(run('simulate', '--duration', '0.004', '--json').stdout)
    assert out['contact_truncated'] is True
    whole = run('simulate', '--duration', '0.05', '--json')
    assert strict_json(whole.stdout)['contact_truncated'] is False and whole.stderr == ''


@pytest.mark.parametrize('args, message', [
    (['simulate', '--set', 'cover.exponent_n=0.1'], 'cover.exponent_n = 0.1 is invalid'),
    (['simulate', '--set', 'arm.l1=1e-9'], 'arm.l1 = 1e-09 m is invalid'),
    (['simulate', '--set', 'head.mass=1e-6'], 'head.mass = 1e-06 kg is invalid'),
    (['simulate', '--set', 'linkage.structural_stiffness=1e20'],
     'linkage.structural_stiffness = 1e+20 N·m/rad is invalid'),
    (['simulate', '--set', 'arm.payload=1e9'], 'arm.payload = 1000000000.0 kg is invalid'),
    (['simulate', '--set', 'cover.densification_stress=0'], 'cover.densification_stress'),
    (['simulate', '--duration', '0.004', '--plot', 'f.svgz2'], "unknown image format 'svgz2'"),
])
def test_inputs_that_used_to_crash_or_hang_give_one_error_line(args, message, tmp_path):
    done = run(*args, cwd=tmp_path)
    assert done.returncode == 2 and 'Traceback' not in done.stderr
    assert done.stderr.startswith('error: ') and len(done.stderr.strip().splitlines()) == 1
    assert message in done.stderr
    assert not (tmp_path / 'f.svgz2').exists()


def test_a_yaml_section_with_keys_that_are_not_names_is_refused(tmp_path):
    path = tmp_path / 'mixed.yaml'
    path.write_text('arm: {1: 2, foo: 3}\n', encoding='utf-8')
    done = run('simulate', '--scenario', str(path))
    assert done.returncode == 2 and 'Traceback' not in done.stderr
    assert "section 'arm' has a key 1 that is not a name" in done.stderr


def test_hic_of_values_near_1e300_is_an_error_line(tmp_path):
    path = tmp_path / 'huge.csv'
    path.write_text('0,0\n0.001,1e300\n0.002,0\n', encoding='utf-8')
    done = run('hic', str(path))
    assert done.returncode == 2 and 'Traceback' not in done.stderr
    assert done.stderr.startswith('error: acceleration magnitude')


def test_any_other_failure_is_one_error_line(monkeypatch, capsys):
    from safe_linkage import cli

    def broken(args):
        raise RuntimeError('something\nunexpected')

    monkeypatch.setitem(cli._COMMANDS, 'fields', broken)
    assert cli.main(['fields']) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: internal error (RuntimeError: something unexpected)')
    assert len(err.strip().splitlines()) == 1


def test_the_printed_summary_and_warnings_are_the_results_own():
    done = run('simulate', '--duration', '0.004')
    result = simulate(load_scenario('reference_arm', {'impact.duration': 0.004}))
    assert done.returncode == 0, done.stderr
    assert done.stdout == result.summary_text() + '\n'
    assert done.stderr == ''.join(f'warning: {w}\n' for w in result.warnings('--duration'))
    # The library's advice names the scenario key; the command line names its option.
    (alone,) = result.warnings()
    assert alone.startswith('the run ends at 4 ms while the tip still presses on the head')
    assert alone.endswith('(run longer with impact.duration)')
    assert done.stderr.endswith('(run longer with --duration)\n')
    text = result.summary_text().splitlines()
    # T_i = r K_s x_so = 28 mm x 44 kN/m x 10 mm = 12.32 N·m, equations (1)-(2).
    assert text[0] == 'scenario reference_arm: linkage free, x_so = 10 mm, T_i = 12.3 N·m'
    assert text[-1].startswith('  truncated: the contact was still on when the run ended')
    # Eight figure lines and the AIS risk, a line per phase, the ISO/TS 15066 assessment.
    assert len(text) == 8 + 1 + len(result.phases) + len(result.summary.pfl.text_lines()) + 1


def test_a_run_to_the_stop_warns_where_the_spring_went_solid():
    # test_impact: at 10 m/s with 60 mm of preload the spring goes solid (66 mm).
    result = simulate(load_scenario('reference_arm', {
        'linkage.preload': 0.06, 'impact.speed': 10.0, 'impact.duration': 0.05}))
    (only,) = result.warnings()
    assert only.startswith('the linkage reached its mechanical stop at ')
    assert '(the spring went solid at 66 mm of compression)' in only
    assert any(line.startswith('  mechanical stop        reached at ') and
               line.endswith(' ms (spring solid)') for line in result.summary_text().splitlines())


@pytest.mark.parametrize('args, flag, build', [
    (['safe-speed', '--duration', '0.02', '--tolerance', '0'], '--tolerance = 0.0 m/s',
     lambda: safe_speed(load_scenario('reference_arm'), tolerance=0.0)),
    (['safe-speed', '--duration', '0.02', '--limit', '-1'], '--limit (hic36) = -1.0',
     lambda: safe_speed(load_scenario('reference_arm'), limit=-1.0)),
    (['analyze', 'nowhere', '--cfc', '-1'], '--cfc = -1.0 Hz',
     lambda: AnalyzeSettings(cfc=-1.0)),
    (['analyze', 'nowhere', '--accel-on', '0', '--units', 'g'], '--accel-on = 0.0 g',
     lambda: AnalyzeSettings(accel_on=0.0, units='g')),
    (['analyze', 'nowhere', '--units', 'g', '--accel-on', 'nan'], '--accel-on = nan g',
     lambda: AnalyzeSettings(accel_on=float('nan'), units='g')),
])
def test_library_errors_name_the_quantity_and_the_cli_its_option(args, flag, build):
    with pytest.raises(ParameterError) as caught:
        build()
    assert not caught.value.quantity.startswith('-'), caught.value.quantity
    assert '--' not in str(caught.value)
    done = run(*args)
    assert done.returncode == 2 and done.stderr.startswith(f'error: {flag} is invalid; ')
    # The rest of the line is the library's: range, unit and reason as it gives them.
    assert done.stderr == 'error: ' + str(caught.value).replace(
        caught.value.quantity, flag.split(' = ')[0], 1) + '\n'


@pytest.mark.parametrize('argv, refusal', [
    (['simulate', '--duration', '0.004', '--impact-speed', '1.5'], None),
    (['safe-speed', '--duration', '0.02', '--tolerance', '0.5'], None),
    (['min-preload', '--payload', '1', '--impact-speed', '1.5', '--duration', '0.01'], None),
    # Refused inputs must not change them either; each is refused for its stated reason.
    (['safe-speed', '--duration', '0.02', '--metric', 'peak-force'],
     '--metric peak-force needs --limit N'),
    (['reproduce', '--quick'], '--quick and --workers apply to the studies report'),
])
def test_a_command_leaves_its_parsed_arguments_as_they_were(argv, refusal, capsys):
    from safe_linkage import cli

    args = cli.build_parser().parse_args(argv)
    before = dict(vars(args))
    if refusal is None:
        assert cli._COMMANDS[args.command](args) == 0
    else:
        with pytest.raises(SafeLinkageError, match=re.escape(refusal)):
            cli._COMMANDS[args.command](args)
    assert vars(args) == before
