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
The ``safe-linkage`` command line (also ``python -m safe_linkage``).

Subcommands: ``simulate`` (one impact), ``hic`` (HIC of an accelerometer CSV),
``reproduce`` (the reference results side by side with the paper's; with OUTDIR, the
paper's studies as a report), ``fields`` (every scenario key with its unit) and
``bag info|reindex`` (rosbag2 bags). A user's mistake prints ``error: ...`` and exits
with status 2.
"""

import argparse
import csv
import json
import math
import os
import sys
from typing import Any, Dict, Optional, Sequence

import numpy as np

from safe_linkage.core.errors import check_range, DataError, SafeLinkageError, ScenarioError
from safe_linkage.core.impact import simulate
from safe_linkage.core.injury import cfc_filter, hic
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.scenario import field_catalogue, load_scenario, scenario_search_path

__all__ = ['main', 'build_parser', 'parse_assignment', 'read_accel_csv']

EXIT_USAGE = 2


def parse_assignment(text: str) -> tuple:
    """
    Parse ``dotted.key=value`` into ``(key, value)``; the value becomes bool, float or str.

    Parameters
    ----------
    text
        The assignment as typed.

    Returns
    -------
    tuple
        ``(key, value)``.

    """
    key, sep, raw = text.partition('=')
    if not sep or not key.strip():
        raise ScenarioError(f'--set expects dotted.key=value, got {text!r}')
    raw = raw.strip()
    if raw.lower() in ('true', 'false'):
        return key.strip(), raw.lower() == 'true'
    try:
        return key.strip(), float(raw)
    except ValueError:
        return key.strip(), raw


def read_accel_csv(path: str) -> tuple:
    """
    Read an accelerometer CSV: time [s] in the first column, one or more acceleration columns.

    A first row that is not numeric is taken as a header. Several acceleration columns give
    the resultant.

    Parameters
    ----------
    path
        The CSV file.

    Returns
    -------
    tuple
        ``(time, accel)`` arrays; ``accel`` is 1-D or 2-D.

    """
    try:
        with open(path, newline='', encoding='utf-8') as stream:
            rows = [row for row in csv.reader(stream) if row and any(c.strip() for c in row)]
    except OSError as exc:
        raise DataError(f'cannot read {path!r}: {exc.strerror}') from None
    except UnicodeDecodeError:
        raise DataError(f'{path!r} is not a text CSV file') from None
    if rows and not _numeric(rows[0][0]):
        rows = rows[1:]
        first_line = 2
    else:
        first_line = 1
    if len(rows) < 2:
        raise DataError(f'{path!r}: at least 2 data rows (time, acceleration) are needed')
    width = len(rows[0])
    if width < 2:
        raise DataError(f'{path!r}: line {first_line} has {width} column; time and at least '
                        f'one acceleration column are needed')
    values = []
    for number, row in enumerate(rows, start=first_line):
        if len(row) != width:
            raise DataError(f'{path!r}: line {number} has {len(row)} columns, expected {width}')
        try:
            values.append([float(cell) for cell in row])
        except ValueError:
            raise DataError(f'{path!r}: line {number} is not numeric: {",".join(row)!r}') \
                from None
    data = np.array(values)
    accel = data[:, 1] if width == 2 else data[:, 1:]
    return data[:, 0], accel


def _numeric(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``safe-linkage``."""
    parser = argparse.ArgumentParser(
        prog='safe-linkage',
        description='Flexible safety linkage: impact simulation and injury measures.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    sim = sub.add_parser('simulate', help='simulate one impact and summarise it',
                         description='Simulate one impact of the arm on the head dummy.')
    sim.add_argument('--scenario', default='reference_arm', metavar='NAME|FILE',
                     help='scenario name (reference_arm, testbed) or YAML file '
                          '(default: %(default)s)')
    sim.add_argument('--preload', type=float, metavar='M',
                     help='spring compression x_so [m] (linkage.preload)')
    sim.add_argument('--locked', action=argparse.BooleanOptionalAction, default=None,
                     help='lock the linkage (rigid arm) or free it (linkage.locked)')
    sim.add_argument('--cover-thickness', type=float, metavar='M',
                     help='foam cover thickness [m], 0 for none (cover.thickness)')
    sim.add_argument('--impact-speed', type=float, metavar='M_PER_S',
                     help='tip speed at first contact [m/s] (impact.speed)')
    sim.add_argument('--payload', type=float, metavar='KG',
                     help='payload at the distal tip [kg] (arm.payload)')
    sim.add_argument('--duration', type=float, metavar='S',
                     help='simulated time [s] (impact.duration)')
    sim.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                     help='set any scenario field, e.g. --set head.mass=4.5 (repeatable; '
                          'see `safe-linkage fields`)')
    sim.add_argument('--rtol', type=float, default=SolverOptions.rtol,
                     help='integrator relative tolerance (default: %(default)g)')
    sim.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    sim.add_argument('--json-file', metavar='FILE',
                     help='also write the --json summary to a file')
    sim.add_argument('--csv', metavar='FILE', help='write the time series to a CSV file')
    sim.add_argument('--plot', metavar='FILE.png',
                     help='plot contact force and head acceleration against time')

    hic_p = sub.add_parser('hic', help='HIC of an accelerometer recording (CSV)',
                           description='Head Injury Criterion of a CSV recording: time [s] '
                                       'then one or more acceleration columns (resultant).')
    hic_p.add_argument('file', metavar='FILE.csv')
    hic_p.add_argument('--units', choices=('g', 'mps2'), default='mps2',
                       help='acceleration unit: g or m/s² (default: %(default)s)')
    hic_p.add_argument('--window', type=float, default=0.036, metavar='S',
                       help='window limit [s] (default: %(default)s, HIC36)')
    hic_p.add_argument('--cfc', type=float, metavar='CLASS',
                       help='filter with SAE J211 channel class CLASS first (e.g. 1000)')
    hic_p.add_argument('--json', action='store_true', help='print hic, t1_s, t2_s as JSON')

    rep = sub.add_parser('reproduce', help="the paper's studies, or the reference table",
                         description="With OUTDIR: regenerate the paper's theoretical studies "
                                     'with this model, as OUTDIR/report.md with a PNG figure '
                                     'and a CSV per study. Without: simulate the reference '
                                     'arm locked and with preloads of 10-60 mm, compare the '
                                     'locked case with the published figures, print the '
                                     'table and write it to --out.')
    rep.add_argument('outdir', nargs='?', metavar='OUTDIR',
                     help="folder for the studies' report.md, figures and CSV files")
    rep.add_argument('--quick', action='store_true',
                     help='with OUTDIR: two or so points per axis, a fast check of the '
                          'pipeline (not the report)')
    rep.add_argument('--workers', type=int, metavar='N',
                     help='with OUTDIR: processes for the batch of impacts (default: all '
                          'cores)')
    rep.add_argument('--out', metavar='DIR',
                     help='without OUTDIR: folder for report.md and report.json of the '
                          'table (default: out)')
    rep.add_argument('--json', action='store_true',
                     help='print the table (or, with OUTDIR, the files written) as JSON')

    sub.add_parser('run', help='run the whole node suite in one process (ROS 2)',
                   add_help=False,
                   description='See `safe-linkage run --help`.')
    sub.add_parser('fields', help='list every scenario key with its unit',
                   description='Every key accepted in a scenario file or by --set.')

    bag_p = sub.add_parser('bag', help='rosbag2 bags: info, reindex',
                           description='Inspect or repair a rosbag2 MCAP bag.')
    bag_sub = bag_p.add_subparsers(dest='bag_command', required=True, metavar='VERB')
    info_p = bag_sub.add_parser('info', help='summary in the form of `ros2 bag info`',
                                description='Print files, size, duration, start, end, '
                                            'message count and topics of a bag.')
    info_p.add_argument('bag', metavar='BAG', help='bag folder or .mcap file')
    reindex_p = bag_sub.add_parser('reindex', help='finalise a bag a crash left behind',
                                   description='Rewrite unfinalised MCAP files with an index '
                                               'and rebuild metadata.yaml, like '
                                               '`ros2 bag reindex`.')
    reindex_p.add_argument('bag', metavar='BAG', help='bag folder')
    _add_analyze(sub)
    return parser


def _add_analyze(sub) -> None:
    an = sub.add_parser(
        'analyze', help='impacts in rosbag2 bags: HIC, peak force, context (no ROS needed)',
        description="Find every impact in recorded bags with the live monitor's detector "
                    'and report HIC36 (t1, t2), HIC15, peak force, peak head acceleration, '
                    'threshold, preload and payload at impact and the largest linkage '
                    "rotation, beside the monitor's impact/report found in the bag. "
                    'Impacts are found from the contact force (--topic-force, default '
                    '/contact/wrench when the bag has it); without a force topic, from the '
                    'resultant acceleration crossing --accel-on.')
    an.add_argument('bags', nargs='+', metavar='BAG', help='bag folder or .mcap file')
    an.add_argument('--compare', action='store_true',
                    help='put the bags side by side (the first is the baseline) with the %% '
                         'reduction of each figure')
    an.add_argument('--impact', type=int, default=1, metavar='N',
                    help='which impact of each bag --compare uses (default: %(default)s)')
    an.add_argument('--topic-accel', metavar='TOPIC',
                    help='head acceleration: an AccelStamped, Imu or Vector3Stamped topic; '
                         'the resultant of x, y, z is used (default: /head/accel)')
    an.add_argument('--topic-force', metavar='TOPIC',
                    help='contact force: a WrenchStamped or Vector3Stamped topic, its '
                         'magnitude is used (default: /contact/wrench if present); "" finds '
                         'impacts from the acceleration')
    an.add_argument('--units', choices=('mps2', 'g'), default='mps2',
                    help='unit of the recorded acceleration (default: %(default)s)')
    an.add_argument('--cfc', type=float, metavar='CLASS',
                    help='filter the acceleration with SAE J211 CFC CLASS first (e.g. 1000 '
                         'for a real accelerometer; needs uniform sampling)')
    an.add_argument('--accel-on', type=float, metavar='A',
                    help='without a force topic: resultant acceleration above which an '
                         'impact starts, in --units (default: 5 g); it ends below half')
    an.add_argument('--force-on', type=float, default=5.0, metavar='N',
                    help='force above which a contact starts [N] (default: %(default)s, as '
                         'the monitor)')
    an.add_argument('--force-off', type=float, default=2.0, metavar='N',
                    help='force below which it ends [N] (default: %(default)s)')
    an.add_argument('--merge-window', type=float, default=0.036, metavar='S',
                    help='a contact this soon after the last belongs to the same impact [s] '
                         '(default: %(default)s)')
    an.add_argument('--json', action='store_true',
                    help="print one JSON object: every bag, its impacts with the monitor's "
                         'values beside, warnings, and the comparison')
    an.add_argument('--csv', metavar='DIR',
                    help="write impacts.csv and each impact's samples into DIR")
    an.add_argument('--plot', metavar='DIR',
                    help='plot force and head acceleration of each impact, and an overlay '
                         'across bags, into DIR')
    an.add_argument('--progress', action=argparse.BooleanOptionalAction, default=True,
                    help='progress bar on standard error for large bags, on a terminal '
                         '(default: on)')


def _overrides(args: argparse.Namespace) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for text in args.set:
        key, value = parse_assignment(text)
        out[key] = value
    named = {'linkage.preload': args.preload, 'linkage.locked': args.locked,
             'cover.thickness': args.cover_thickness, 'impact.speed': args.impact_speed,
             'arm.payload': args.payload, 'impact.duration': args.duration}
    out.update({k: v for k, v in named.items() if v is not None})
    return out


def _cmd_simulate(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, _overrides(args))
    if args.plot:
        _check_image_format(args.plot)
    result = simulate(scenario, options=SolverOptions(rtol=args.rtol))
    summary = result.summary.to_dict()
    if args.csv:
        _write_out(args.csv, result.series.to_csv)
    if args.plot:
        _write_out(args.plot, lambda path: plot_impact(result, path))
    payload = dict(summary, scenario=scenario.name,
                   solver={'steps': result.stats.steps, 'rejected': result.stats.rejected,
                           'evaluations': result.stats.evaluations,
                           'rtol': result.options.rtol, 'atol': result.options.atol})
    if args.json_file:
        _write_out(args.json_file, lambda path: _dump_json(payload, path))
    if args.json:
        print(json.dumps(payload))
    else:
        print(_summary_text(scenario.name, result))
    for text in _warnings(result):
        print(f'warning: {text}', file=sys.stderr)
    return 0


def _warnings(result) -> list:
    """Return what a user must know before trusting the figures of a run."""
    s = result.summary
    out = []
    if s.contact_truncated:
        last = result.phases[-1]
        out.append(f'the run ends at {1e3 * result.scenario.impact.duration:g} ms while the '
                   f'tip still presses on the head (contact from {1e3 * last.start_s:.2f} ms); '
                   f'its peak force, acceleration and HIC are not final (run longer with '
                   f'--duration)')
    if s.stop_reached:
        link = result.scenario.linkage
        what = (f'the spring went solid at {1e3 * link.solid_compression:g} mm of compression'
                if s.stop_cause == 'spring solid' else
                f'the mechanism reached its rotation limit of '
                f'{math.degrees(link.max_rotation):g}°')
        out.append(f'the linkage reached its mechanical stop at {1e3 * s.stop_time_s:.2f} ms '
                   f'({what}); from there on it transmits the impact like a locked linkage')
    return out


def _dump_json(payload: Dict[str, Any], path: str) -> None:
    with open(path, 'w', encoding='utf-8') as stream:
        json.dump(payload, stream, indent=2)
        stream.write('\n')


def _write_out(path: str, writer) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise DataError(f'cannot write {path!r}: folder {folder!r} does not exist')
    try:
        writer(path)
    except OSError as exc:
        raise DataError(f'cannot write {path!r}: {exc.strerror}') from None


def _summary_text(name: str, result) -> str:
    s = result.summary
    link = 'locked' if s.locked else (f'free, x_so = {1e3 * s.preload_m:.3g} mm, '
                                      f'T_i = {s.threshold_nm:.3g} N·m')
    lines = [
        f'scenario {name}: linkage {link}',
        f'  peak contact force     {s.peak_force_n:10.1f} N',
        f'  peak head acceleration {s.peak_accel_mps2:10.1f} m/s²',
        f'  HIC36                  {s.hic36:10.3f}  (t1 = {1e3 * s.hic36_t1_s:.3f} ms, '
        f't2 = {1e3 * s.hic36_t2_s:.3f} ms)',
        f'  HIC15                  {s.hic15:10.3f}  (t1 = {1e3 * s.hic15_t1_s:.3f} ms, '
        f't2 = {1e3 * s.hic15_t2_s:.3f} ms)',
        f'  max linkage angle      {s.max_linkage_angle_rad:10.4f} rad',
        f'  max spring compression {1e3 * s.max_spring_compression_m:10.2f} mm',
        f'  contact phases         {s.contact_phases:10d}',
    ]
    if s.stop_reached:
        lines.append(f'  mechanical stop        reached at {1e3 * s.stop_time_s:.2f} ms '
                     f'({s.stop_cause})')
    for i, phase in enumerate(result.phases, start=1):
        cut = ' (truncated by the end of the run: not final)' if phase.truncated else ''
        lines.append(f'    #{i}: {1e3 * phase.start_s:8.2f} - {1e3 * phase.end_s:8.2f} ms, '
                     f'peak {phase.peak_force_n:.1f} N, {phase.peak_accel_mps2:.1f} m/s²{cut}')
    if s.contact_truncated:
        lines.append('  truncated: the contact was still on when the run ended; the peaks '
                     'and HIC above are lower bounds, not final figures')
    return '\n'.join(lines)


def _check_image_format(path: str) -> None:
    """Refuse an image file name whose suffix matplotlib cannot write, before simulating."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = os.path.splitext(path)[1].lower().lstrip('.')
    if suffix not in formats:
        raise DataError(f'--plot {path!r}: unknown image format {suffix or "(none)"!r}; the '
                        f'file name must end in one of: .{", .".join(formats)}')


def plot_impact(result, path: str) -> None:
    """Plot contact force and head acceleration against time into an image file."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt

    series = result.series
    fig, (ax_f, ax_a) = plt.subplots(2, 1, sharex=True, figsize=(7, 5), dpi=120)
    t_ms = 1e3 * series.t
    ax_f.plot(t_ms, series.contact_force, color='tab:red')
    ax_f.set_ylabel('contact force [N]')
    ax_a.plot(t_ms, series.head_accel, color='tab:blue')
    ax_a.set_ylabel('head acceleration [m/s²]')
    ax_a.set_xlabel('time [ms]')
    s = result.summary
    ax_a.axvspan(1e3 * s.hic36_t1_s, 1e3 * s.hic36_t2_s, color='tab:blue', alpha=0.15,
                 label=f'HIC36 = {s.hic36:.2f}')
    ax_a.legend(loc='upper right')
    state = 'locked' if s.locked else f'x_so = {1e3 * s.preload_m:.3g} mm'
    ax_f.set_title(f'{result.scenario.name}: {state}, {result.scenario.impact.speed:g} m/s')
    for ax in (ax_f, ax_a):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _cmd_hic(args: argparse.Namespace) -> int:
    check_range('--window', 's', args.window, 0.0, math.inf, low_open=True)
    if args.cfc is not None:
        check_range('--cfc', 'Hz', args.cfc, 0.0, math.inf, low_open=True)
    t, accel = read_accel_csv(args.file)
    if args.cfc is not None:
        accel = cfc_filter(t, accel, args.cfc)
    result = hic(t, accel, args.window, unit=args.units)
    if args.json:
        print(json.dumps({'hic': result.value, 't1_s': result.t1, 't2_s': result.t2,
                          'window_s': result.window}))
    else:
        print(f'HIC (window {1e3 * result.window:g} ms) = {result.value:.4f}, '
              f't1 = {result.t1:.6f} s, t2 = {result.t2:.6f} s')
    return 0


def _cmd_fields(args: argparse.Namespace) -> int:
    for key, (unit, doc) in field_catalogue().items():
        print(f'{key:36s} [{unit or "-"}]  {doc}')
    print('\nscenario folders searched by name:')
    for folder in scenario_search_path():
        print(f'  {folder}')
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    if args.outdir is not None:
        if args.out is not None:
            raise DataError('reproduce: --out is the folder of the table without OUTDIR; '
                            'with OUTDIR the report goes to OUTDIR')
        return _reproduce_studies(args)
    if args.quick or args.workers is not None:
        raise DataError('reproduce: --quick and --workers apply to the studies report; '
                        'give its folder, OUTDIR')
    from safe_linkage.studies.reproduce import reference_report, write_report

    report = reference_report()
    paths = write_report(report, args.out or 'out')
    if args.json:
        print(json.dumps(report))
    else:
        print(open(paths[0], encoding='utf-8').read())
        print(f'written: {", ".join(paths)}')
    return 0


def _reproduce_studies(args: argparse.Namespace) -> int:
    from safe_linkage.studies.paper_report import write_paper_report
    from safe_linkage.studies.paper_studies import FULL, QUICK

    if args.workers is not None:
        check_range('--workers', '', args.workers, 1, 1024)
    done = write_paper_report(args.outdir, QUICK if args.quick else FULL, args.workers)
    if args.json:
        print(json.dumps({'report': done.report, 'figures': list(done.figures),
                          'tables': list(done.tables), 'cases': done.cases,
                          'elapsed_s': done.elapsed_s}))
    else:
        print(f'{done.report}: {len(done.figures)} figures, {len(done.tables)} CSV files, '
              f'{done.cases} impacts in {done.elapsed_s:.1f} s')
    return 0


def _cmd_bag(args: argparse.Namespace) -> int:
    from safe_linkage.bag import format_info, open_bag, reindex

    if args.bag_command == 'info':
        reader = open_bag(args.bag)
        _warn(reader.warnings)
        print(format_info(reader), end='')
    else:
        result = reindex(args.bag)
        _warn(result.warnings)
        meta = result.metadata
        rewritten = ', '.join(result.rewritten) or 'none (already indexed)'
        print(f'reindexed {result.path}: {meta.message_count} messages on '
              f'{len(meta.topics_with_message_count)} topics; files rewritten: {rewritten}')
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from safe_linkage.bag.analysis_report import (format_analysis, format_comparison,
                                                  write_csv)
    from safe_linkage.bag.analyze import analyze_bag, AnalyzeSettings, compare
    from safe_linkage.core.events import DetectorSettings

    check_range('--impact', '', args.impact, 1, math.inf)
    settings = AnalyzeSettings(
        accel_topic=args.topic_accel, force_topic=args.topic_force, units=args.units,
        cfc=args.cfc, accel_on=args.accel_on,
        detector=DetectorSettings(on_threshold=args.force_on, off_threshold=args.force_off,
                                  merge_window=args.merge_window))
    keep = bool(args.csv or args.plot)
    analyses = [analyze_bag(b, settings, progress=args.progress, keep_series=keep)
                for b in args.bags]
    comparison = compare(analyses, args.impact) if args.compare else None
    for a in analyses:
        _warn(a.warnings)
    if args.csv:
        write_csv(analyses, args.csv)
    if args.plot:
        from safe_linkage.bag.analysis_plots import plot_analyses
        plot_analyses(analyses, args.plot)
    if args.json:
        payload = {'bags': [a.to_dict() for a in analyses],
                   'comparison': comparison.to_dict() if comparison else None}
        print(json.dumps(payload))
    else:
        print('\n\n'.join(format_analysis(a) for a in analyses))
        if comparison is not None:
            print()
            print(format_comparison(comparison))
    return 0


def _warn(warnings: Sequence[str]) -> None:
    for text in warnings:
        print(f'warning: {text}', file=sys.stderr)


_COMMANDS = {'simulate': _cmd_simulate, 'hic': _cmd_hic, 'fields': _cmd_fields,
             'reproduce': _cmd_reproduce, 'bag': _cmd_bag, 'analyze': _cmd_analyze}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; return the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['run']:
        # The node suite parses its own options (and ROS arguments); rclpy loads only here.
        from safe_linkage.nodes.bringup import run
        return run(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except SafeLinkageError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        return 0
    except Exception as exc:  # noqa: B902 - the last resort: one line, never a traceback
        text = ' '.join(str(exc).split()) or 'no message'
        print(f'error: internal error ({type(exc).__name__}: {text}); please report it with '
              f'the command line that caused it', file=sys.stderr)
        return EXIT_USAGE


if __name__ == '__main__':
    sys.exit(main())
