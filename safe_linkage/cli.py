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
``bag info|reindex|play`` (rosbag2 bags; ``play`` publishes one onto the ROS 2 graph);
the studies ``sweep`` (a grid of scenarios into a CSV), ``safe-speed`` and
``min-preload``. A user's mistake prints ``error: ...`` and exits
with status 2.
"""

import argparse
import json
import math
import os
import sys
from typing import Any, Dict, Optional, Sequence

from safe_linkage.core.errors import check_range, DataError, SafeLinkageError, ScenarioError
from safe_linkage.core.impact import DEFAULT_BATCH_SIZE, simulate
from safe_linkage.core.injury import cfc_filter, hic
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.recording import read_accel_csv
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


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``safe-linkage``."""
    parser = argparse.ArgumentParser(
        prog='safe-linkage',
        description='Flexible safety linkage: impact simulation and injury measures.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    sim = sub.add_parser('simulate', help='simulate one impact and summarise it',
                         description='Simulate one impact of the arm on the head dummy.')
    _add_scenario_options(sim)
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

    bag_p = sub.add_parser('bag', help='rosbag2 bags: info, reindex, play',
                           description='Inspect, repair or play a rosbag2 MCAP bag.')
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
    bag_sub.add_parser('play', help='publish a bag onto the graph as `ros2 bag play` (ROS 2)',
                       add_help=False, description='See `safe-linkage bag play --help`.')
    _add_analyze(sub)
    _add_sweep(sub)
    _add_safe_speed(sub)
    _add_min_preload(sub)
    _add_urdf(sub)
    _add_view(sub)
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
        from safe_linkage.bag.analysis_plots import plot_simulation
        _write_out(args.plot, lambda path: plot_simulation(result, path))
    payload = dict(summary, scenario=scenario.name,
                   solver={'steps': result.stats.steps, 'rejected': result.stats.rejected,
                           'evaluations': result.stats.evaluations,
                           'rtol': result.options.rtol, 'atol': result.options.atol})
    if args.json_file:
        _write_out(args.json_file, lambda path: _dump_json(payload, path))
    if args.json:
        print(json.dumps(payload))
    else:
        print(result.summary_text())
    _warn(result.warnings(duration_name='--duration'))
    return 0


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


def _check_image_format(path: str) -> None:
    """Refuse an image file name whose suffix matplotlib cannot write, before simulating."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = os.path.splitext(path)[1].lower().lstrip('.')
    if suffix not in formats:
        raise DataError(f'--plot {path!r}: unknown image format {suffix or "(none)"!r}; the '
                        f'file name must end in one of: .{", .".join(formats)}')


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


def _add_scenario_options(parser: argparse.ArgumentParser, speed: bool = True) -> None:
    """Add the scenario options of ``simulate`` (and the studies) to a parser."""
    parser.add_argument('--scenario', default='reference_arm', metavar='NAME|FILE',
                        help='scenario name (reference_arm, testbed) or YAML file '
                             '(default: %(default)s)')
    parser.add_argument('--preload', type=float, metavar='M',
                        help='spring compression x_so [m] (linkage.preload)')
    parser.add_argument('--locked', action=argparse.BooleanOptionalAction, default=None,
                        help='lock the linkage (rigid arm) or free it (linkage.locked)')
    parser.add_argument('--cover-thickness', type=float, metavar='M',
                        help='foam cover thickness [m], 0 for none (cover.thickness)')
    if speed:
        parser.add_argument('--impact-speed', type=float, metavar='M_PER_S',
                            help='tip speed at first contact [m/s] (impact.speed)')
    parser.add_argument('--payload', type=float, metavar='KG',
                        help='payload at the distal tip [kg] (arm.payload)')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='simulated time [s] (impact.duration)')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='set any scenario field, e.g. --set head.mass=4.5 (repeatable; '
                             'see `safe-linkage fields`)')
    parser.add_argument('--rtol', type=float, default=SolverOptions.rtol,
                        help='integrator relative tolerance (default: %(default)g)')


def _study_overrides(args: argparse.Namespace) -> Dict[str, Any]:
    if not hasattr(args, 'impact_speed'):
        args.impact_speed = None
    return _overrides(args)


def _add_sweep(sub) -> None:
    sw = sub.add_parser(
        'sweep', help='simulate a grid of scenarios into a CSV, resumable, local or on Dask',
        description='Simulate every case of a grid over scenario fields (the product of the '
                    '--grid axes, the first outermost) and write one CSV row per case: its '
                    'inputs and the `simulate --json` figures. Finished chunks are flushed '
                    'as they come: rerun the same command after an interruption to resume '
                    'without recomputing them.')
    _add_scenario_options(sw)
    sw.add_argument('--grid', action='append', default=[], required=True,
                    metavar='KEY=V1,V2,...|KEY=START:STOP:COUNT',
                    help='one axis of the grid: listed values, or COUNT evenly spaced values '
                         'from START to STOP inclusive (repeatable)')
    sw.add_argument('--out', required=True, metavar='FILE.csv', help='the result file')
    sw.add_argument('--workers', type=int, metavar='N',
                    help='local worker processes (default: all cores)')
    sw.add_argument('--dask', metavar='SCHEDULER_ADDRESS',
                    help='run the chunks on a Dask distributed cluster, e.g. '
                         'tcp://10.0.0.5:8786')
    sw.add_argument('--chunk', type=int, default=DEFAULT_BATCH_SIZE, metavar='N',
                    help='cases per lockstep batch and per flush (default: %(default)s)')
    sw.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                    help='progress bar on standard error (default: on a terminal)')


def _cmd_sweep(args: argparse.Namespace) -> int:
    from safe_linkage.studies.sweep import grid_size, parse_grid, sweep, SweepInterrupted

    grid = parse_grid(args.grid)
    overrides = _study_overrides(args)
    both = sorted(set(grid) & set(overrides))
    if both:
        raise ScenarioError(f'{both[0]!r} is both swept (--grid) and fixed (--set or its '
                            f'option); give it once')
    check_range('--chunk', '', args.chunk, 1, 1e6)
    if args.workers is not None:
        check_range('--workers', '', args.workers, 1, 1024)
    base = load_scenario(args.scenario, overrides)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    counts: Dict[str, int] = {}
    try:
        rows = sweep(base, grid, options=SolverOptions(rtol=args.rtol), workers=args.workers,
                     out=args.out, dask=args.dask, chunk_size=args.chunk, progress=progress,
                     counts=counts)
    except SweepInterrupted as stop:
        print(f'interrupted: {stop.done} of {stop.total} cases are in {stop.path}; run the '
              f'same command again to resume', file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return 130
    truncated = sum(1 for r in rows if r['contact_truncated'])
    print(f'{len(rows)} cases ({" x ".join(str(len(v)) for v in grid.values())} = '
          f'{grid_size(grid)}) in {args.out}: {counts["computed"]} computed, '
          f'{counts["resumed"]} resumed from an earlier run')
    if truncated:
        print(f'warning: {truncated} cases end while the tip still presses on the head: their '
              f'peaks and HIC are not final (sweep a longer impact.duration)', file=sys.stderr)
    return 0


def _add_safe_speed(sub) -> None:
    sp = sub.add_parser(
        'safe-speed', help='highest impact speed with HIC36 (or peak force) within a limit',
        description='Find the highest impact speed at which HIC36 (or the peak contact '
                    'force) of the run stays at or below a limit, by bracketing and '
                    'bisection on the model.')
    _add_scenario_options(sp, speed=False)
    sp.add_argument('--metric', choices=('hic36', 'peak-force'), default='hic36',
                    help='the measure to limit (default: %(default)s)')
    sp.add_argument('--limit', type=float, metavar='VALUE',
                    help='largest acceptable value: HIC36 [-] (default 10) or peak force [N] '
                         '(required with --metric peak-force)')
    sp.add_argument('--tolerance', type=float, default=0.01, metavar='M_PER_S',
                    help='width of the final speed bracket [m/s] (default: %(default)s)')
    sp.add_argument('--json', action='store_true', help='print the result as one JSON object')


def _cmd_safe_speed(args: argparse.Namespace) -> int:
    from safe_linkage.studies.safe_speed import safe_speed

    if args.limit is None:
        if args.metric != 'hic36':
            raise ScenarioError('--metric peak-force needs --limit N (the largest acceptable '
                                'peak contact force [N])')
        args.limit = 10.0
    scenario = load_scenario(args.scenario, _study_overrides(args))
    found = safe_speed(scenario, args.limit, args.metric, args.tolerance,
                       SolverOptions(rtol=args.rtol))
    if args.json:
        print(json.dumps(dict(found.to_dict(), scenario=scenario.name)))
    else:
        unit = ' N' if args.metric == 'peak-force' else ''
        s = found.summary
        print(f'scenario {scenario.name}: safe speed {found.speed_mps:.4f} m/s '
              f'({args.metric} <= {found.limit:g}{unit}, to {found.tolerance_mps:g} m/s)')
        print(f'  at {found.speed_mps:.4f} m/s: HIC36 {s.hic36:.3f}, peak force '
              f'{s.peak_force_n:.1f} N, peak head acceleration {s.peak_accel_mps2:.1f} m/s²')
        print(f'  at {found.upper_speed_mps:.4f} m/s: {args.metric} '
              f'{found.upper_value:.4g}{unit} (above the limit)')
        print(f'  {found.simulations} impacts simulated')
    if found.summary.contact_truncated:
        print('warning: the run ends while the tip still presses on the head; run longer '
              'with --duration', file=sys.stderr)
    return 0


def _add_min_preload(sub) -> None:
    from safe_linkage.core.motion import MotionSettings
    from safe_linkage.core.preload import PreloadRule

    mp = sub.add_parser(
        'min-preload', help='lowest preload that holds a payload through a motion cycle',
        description='The lowest preload x_so that keeps the linkage closed through a motion '
                    "cycle with the preload controller's rule (threshold >= margin x load, "
                    'at least --min-threshold, after the axial pull), planned offline; '
                    'with its threshold and the HIC36 and peak force it allows at an impact '
                    'speed, beside no preload and a locked linkage.')
    _add_scenario_options(mp)
    defaults, rule = MotionSettings(), PreloadRule()
    for name, unit, doc in (('tip_speed', 'm/s', 'tip speed while cruising into the head'),
                            ('rest_time', 's', 'rest before the approach'),
                            ('accel_time', 's', 'time to reach the cruise speed'),
                            ('cruise_time', 's', 'time at cruise speed before the head'),
                            ('release_time', 's', 'time released after contact'),
                            ('stop_time', 's', 'shortest time to stop after the release'),
                            ('return_time', 's', 'shortest time to return to the start')):
        mp.add_argument('--' + name.replace('_', '-'), type=float, dest=name,
                        default=getattr(defaults, name), metavar=unit.upper().replace('/', '_'),
                        help=f'{doc} [{unit}] (default: %(default)g)')
    mp.add_argument('--margin', type=float, default=rule.margin,
                    help='required threshold over the load [-] (default: %(default)g)')
    mp.add_argument('--min-threshold', type=float, default=rule.min_threshold,
                    metavar='N_M', help='floor of the threshold [N·m] (default: %(default)g)')
    mp.add_argument('--resolution', type=float, default=1e-4, metavar='M',
                    help='preload step of the answer [m] (default: %(default)g)')
    mp.add_argument('--json', action='store_true', help='print the result as one JSON object')


def _cmd_min_preload(args: argparse.Namespace) -> int:
    from safe_linkage.core.motion import MotionSettings
    from safe_linkage.core.preload import PreloadRule
    from safe_linkage.studies.min_preload import min_preload

    speed = args.impact_speed
    args.impact_speed = None
    scenario = load_scenario(args.scenario, _study_overrides(args))
    motion = MotionSettings(**{name: getattr(args, name) for name in MotionSettings.RANGES})
    rule = PreloadRule(args.margin, args.min_threshold)
    found = min_preload(scenario, motion, rule, args.resolution, speed,
                        SolverOptions(rtol=args.rtol))
    if args.json:
        print(json.dumps(dict(found.to_dict(), scenario=scenario.name)))
        return 0
    print(f'scenario {scenario.name}, payload {scenario.arm.payload:g} kg, cruise '
          f'{motion.tip_speed:g} m/s: lowest preload x_so = {1e3 * found.preload_m:.4g} mm '
          f'(step {1e3 * found.resolution_m:g} mm; the rule needs '
          f'{1e3 * found.required_m:.4g} mm)')
    print(f'  threshold T_i = {found.threshold_nm:.3f} N·m; worst load in the '
          f'{found.binding_segment} segment at {found.binding_time_s:.3f} s: '
          f'{found.load_torque_nm:.3f} N·m, axial pull {found.load_axial_n:.2f} N '
          f'(margin {rule.margin:g}, floor {rule.min_threshold:g} N·m)')
    print(f'  impact at {found.impact_speed_mps:g} m/s:     HIC36   peak force')
    for label, s in (('this preload', found.impact), ('no preload', found.impact_free),
                     ('locked', found.impact_locked)):
        print(f'    {label:14s} {s.hic36:12.3f} {s.peak_force_n:10.1f} N')
    print(f'  cost of the preload: HIC36 +{found.impact.hic36 - found.impact_free.hic36:.3f} '
          f'over no preload')
    return 0


def _add_urdf(sub) -> None:
    ur = sub.add_parser('urdf', help='the robot model (URDF) of a scenario',
                        description='Print (or write) the URDF that arm_sim publishes on '
                                    'robot_description: links, masses, cover, head dummy, '
                                    'the linkage as a revolute joint; joint names as in '
                                    'joint_states, world z up (REP 103).')
    ur.add_argument('--scenario', default='reference_arm', metavar='NAME|FILE',
                    help='scenario name or YAML / ROS parameter file (default: %(default)s)')
    ur.add_argument('--payload', type=float, metavar='KG', help='payload at the tip [kg]')
    ur.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                    help='set any scenario field (repeatable; see `safe-linkage fields`)')
    ur.add_argument('--output', '-o', metavar='FILE.urdf', help='write here, not to stdout')


def _cmd_urdf(args: argparse.Namespace) -> int:
    from safe_linkage.robot_model import urdf_text

    overrides = dict(parse_assignment(text) for text in args.set)
    if args.payload is not None:
        overrides['arm.payload'] = args.payload
    text = urdf_text(load_scenario(args.scenario, overrides=overrides))
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        with open(args.output, 'w', encoding='utf-8') as stream:
            stream.write(text)
    except OSError as exc:
        raise DataError(f'cannot write {args.output!r}: {exc.strerror}') from None
    return 0


def _add_view(sub) -> None:
    vw = sub.add_parser('view', help="a PNG of the arm and one impact's plots, from a bag",
                        description='Draw the robot model of a bag of `safe-linkage run '
                                    '--bag` at its recorded joint states (world axes, z up) '
                                    'beside the contact force, head acceleration and '
                                    'threshold of one impact.')
    vw.add_argument('bag', metavar='BAG', help='bag folder or .mcap file')
    vw.add_argument('out', metavar='OUT.png', help='the image to write')
    vw.add_argument('--impact', type=int, default=1, metavar='N',
                    help='which contact (default: %(default)s)')


def _cmd_view(args: argparse.Namespace) -> int:
    from safe_linkage.bag.view import render_view

    drawn = render_view(args.bag, args.out, args.impact)
    print(f'{args.out}: contact at t = {drawn["t_contact_s"]:.4f} s, peak force '
          f'{drawn["peak_force_n"]:.1f} N')
    return 0


_COMMANDS = {'simulate': _cmd_simulate, 'hic': _cmd_hic, 'fields': _cmd_fields,
             'reproduce': _cmd_reproduce, 'bag': _cmd_bag, 'analyze': _cmd_analyze}
_COMMANDS.update({'sweep': _cmd_sweep, 'safe-speed': _cmd_safe_speed,
                  'min-preload': _cmd_min_preload, 'urdf': _cmd_urdf,
                  'view': _cmd_view})


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; return the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['run']:
        # The node suite parses its own options (and ROS arguments); rclpy loads only here.
        from safe_linkage.nodes.bringup import run
        return run(argv[1:])
    if argv[:2] == ['bag', 'play']:
        # A player node, with options (and ROS arguments) of its own; rclpy loads only here.
        from safe_linkage.nodes.bag_player import play
        return play(argv[2:])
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
