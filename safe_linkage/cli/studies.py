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
The studies: ``reference-table``, ``paper-studies``, ``sweep``, ``safe-speed``, ``min-preload``.

``reproduce`` is the former spelling of the first two (without OUTDIR the table, with it the
studies); it still works, with a deprecation line on standard error, for one release.
"""

import argparse
import sys
from typing import Dict, Optional

from safe_linkage.cli.common import (add_pfl_options, add_scenario_options, flag_names,
                                     pfl_region, scenario_overrides)
from safe_linkage.core.errors import check_range, DataError, ScenarioError
from safe_linkage.core.export import json_text
from safe_linkage.core.impact import DEFAULT_BATCH_SIZE
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.scenario import load_scenario

__all__ = ['COMMANDS', 'REPRODUCE_DEPRECATED', 'add_parser', 'run']

COMMANDS = ('reference-table', 'paper-studies', 'reproduce', 'sweep', 'safe-speed',
            'min-preload')

REPRODUCE_DEPRECATED = ('safe-linkage: "reproduce" is deprecated and goes in the next '
                        'release; use "reference-table" or "paper-studies OUTDIR"')
"""The line ``reproduce`` prints on standard error before it runs."""


def add_parser(sub) -> None:
    """Add the study commands to the subcommands ``sub``."""
    table = sub.add_parser(
        'reference-table', help="the reference arm's results beside the paper's",
        description='Simulate the reference arm locked and with preloads of 10-60 mm, '
                    'compare the locked case with the published figures, print the table '
                    'and write it (report.md, report.json) to --out.')
    table.add_argument('--out', default='out', metavar='DIR',
                       help='folder for report.md and report.json of the table (default: '
                            '%(default)s)')
    table.add_argument('--json', action='store_true', help='print the table as JSON')

    studies = sub.add_parser(
        'paper-studies', help="the paper's theoretical studies as a report",
        description="Regenerate the paper's theoretical studies with this model, as "
                    'OUTDIR/report.md with a PNG figure and a CSV per study.')
    studies.add_argument('outdir', metavar='OUTDIR',
                         help="folder for the studies' report.md, figures and CSV files")
    studies.add_argument('--quick', action='store_true',
                         help='two or so points per axis, a fast check of the pipeline (not '
                              'the report)')
    studies.add_argument('--workers', type=int, metavar='N',
                         help='processes for the batch of impacts (default: all cores)')
    studies.add_argument('--json', action='store_true', help='print the files written as JSON')

    _add_reproduce(sub)
    _add_sweep(sub)
    _add_safe_speed(sub)
    _add_min_preload(sub)


def run(args: argparse.Namespace) -> int:
    """Run the study command ``args.command``; return the exit status."""
    return {'reference-table': _reference_table, 'paper-studies': _paper_studies,
            'reproduce': _reproduce, 'sweep': _sweep, 'safe-speed': _safe_speed,
            'min-preload': _min_preload}[args.command](args)


def _reference_table(args: argparse.Namespace) -> int:
    return _write_reference_table(args.out, args.json)


def _paper_studies(args: argparse.Namespace) -> int:
    return _write_paper_studies(args.outdir, args.quick, args.workers, args.json)


def _write_reference_table(folder: str, as_json: bool) -> int:
    from safe_linkage.studies.reproduce import reference_report, write_report

    report = reference_report()
    paths = write_report(report, folder)
    if as_json:
        print(json_text(report))
    else:
        print(open(paths[0], encoding='utf-8').read())
        print(f'written: {", ".join(paths)}')
    return 0


def _write_paper_studies(outdir: str, quick: bool, workers: Optional[int],
                         as_json: bool) -> int:
    from safe_linkage.studies.paper_report import write_paper_report
    from safe_linkage.studies.paper_studies import FULL, QUICK

    if workers is not None:
        check_range('--workers', '', workers, 1, 1024)
    done = write_paper_report(outdir, QUICK if quick else FULL, workers)
    if as_json:
        print(json_text({'report': done.report, 'figures': list(done.figures),
                         'tables': list(done.tables), 'cases': done.cases,
                         'elapsed_s': done.elapsed_s}))
    else:
        print(f'{done.report}: {len(done.figures)} figures, {len(done.tables)} CSV files, '
              f'{done.cases} impacts in {done.elapsed_s:.1f} s')
    return 0


def _add_reproduce(sub) -> None:
    rep = sub.add_parser('reproduce',
                         help='deprecated: use "reference-table" or "paper-studies OUTDIR"',
                         description='Deprecated, goes in the next release: without OUTDIR '
                                     'it is "reference-table", with OUTDIR '
                                     '"paper-studies OUTDIR". With OUTDIR: regenerate the '
                                     "paper's theoretical studies with this model, as "
                                     'OUTDIR/report.md with a PNG figure and a CSV per '
                                     'study. Without: simulate the reference arm locked and '
                                     'with preloads of 10-60 mm, compare the locked case '
                                     'with the published figures, print the table and write '
                                     'it to --out.')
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


def _reproduce(args: argparse.Namespace) -> int:
    print(REPRODUCE_DEPRECATED, file=sys.stderr)
    if args.outdir is not None:
        if args.out is not None:
            raise DataError('reproduce: --out is the folder of the table without OUTDIR; '
                            'with OUTDIR the report goes to OUTDIR')
        return _write_paper_studies(args.outdir, args.quick, args.workers, args.json)
    if args.quick or args.workers is not None:
        raise DataError('reproduce: --quick and --workers apply to the studies report; '
                        'give its folder, OUTDIR')
    return _write_reference_table(args.out or 'out', args.json)


def _add_sweep(sub) -> None:
    sw = sub.add_parser(
        'sweep', help='simulate a grid of scenarios into a CSV, resumable, local or on Dask',
        description='Simulate every case of a grid over scenario fields (the product of the '
                    '--grid axes, the first outermost) and write one CSV row per case: its '
                    'inputs and the `simulate --json` figures. Finished chunks are flushed '
                    'as they come: rerun the same command after an interruption to resume '
                    'without recomputing them.')
    add_scenario_options(sw)
    add_pfl_options(sw)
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


def _sweep(args: argparse.Namespace) -> int:
    from safe_linkage.studies.sweep import grid_size, parse_grid, sweep, SweepInterrupted

    grid = parse_grid(args.grid)
    overrides = scenario_overrides(args)
    both = sorted(set(grid) & set(overrides))
    if both:
        raise ScenarioError(f'{both[0]!r} is both swept (--grid) and fixed (--set or its '
                            f'option); give it once')
    check_range('--chunk', '', args.chunk, 1, 1e6)
    if args.workers is not None:
        check_range('--workers', '', args.workers, 1, 1024)
    base = load_scenario(args.scenario, overrides)
    region = pfl_region(args)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    counts: Dict[str, int] = {}
    try:
        rows = sweep(base, grid, options=SolverOptions(rtol=args.rtol), workers=args.workers,
                     out=args.out, dask=args.dask, chunk_size=args.chunk, progress=progress,
                     counts=counts, region=region)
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
    verdicts: Dict[str, int] = {}
    for r in rows:
        verdicts[r['pfl.verdict']] = verdicts.get(r['pfl.verdict'], 0) + 1
    print(f'ISO/TS 15066, {region.name.lower()} ({region.area().name.lower()}): '
          + ', '.join(f'{n} {v}' for v, n in sorted(verdicts.items()))
          + ('' if region.transient_permissible else
             f' ({sum(1 for r in rows if r["pfl.within_limits"])} within the quasi-static '
             f'limits; transient contact with it is not permissible)'))
    if truncated:
        print(f'warning: {truncated} cases end while the tip still presses on the head: their '
              f'peaks and HIC are not final (sweep a longer impact.duration)', file=sys.stderr)
    return 0


def _add_safe_speed(sub) -> None:
    sp = sub.add_parser(
        'safe-speed', help='highest impact speed with HIC36, peak force or ISO/TS 15066 '
                           'limits met',
        description='Find the highest impact speed at which HIC36 (or the peak contact '
                    'force) of the run stays at or below a limit, by bracketing and '
                    'bisection on the model. With --criterion pfl: the highest speed at '
                    "which the simulated contact stays within a body region's ISO/TS 15066 "
                    'force and pressure limits, with the linkage locked and free at its '
                    "planned preload, beside the standard's energy-model speed.")
    add_scenario_options(sp, speed=False)
    add_pfl_options(sp)
    sp.add_argument('--criterion', '--metric', dest='metric',
                    choices=('hic36', 'peak-force', 'pfl'), default='hic36',
                    help='what to limit: HIC36, the peak force, or the ISO/TS 15066 limits of '
                         '--region (default: %(default)s; --metric is the former spelling)')
    sp.add_argument('--limit', type=float, metavar='VALUE',
                    help='largest acceptable value: HIC36 [-] (default 10) or peak force [N] '
                         '(required with --criterion peak-force; pfl takes its limits from '
                         'the limits file)')
    sp.add_argument('--tolerance', type=float, metavar='M_PER_S',
                    help='width of the final speed bracket [m/s] (default: 0.01; 0.001 with '
                         '--criterion pfl)')
    sp.add_argument('--workers', type=int, metavar='N',
                    help='processes for --criterion pfl (default: 2, the locked and the free '
                         'search side by side)')
    sp.add_argument('--json', action='store_true', help='print the result as one JSON object')


def _safe_speed(args: argparse.Namespace) -> int:
    from safe_linkage.studies.safe_speed import safe_speed

    if args.metric == 'pfl':
        return _pfl_safe_speed(args)
    _refuse_pfl_options(args, '--workers')
    tolerance = 0.01 if args.tolerance is None else args.tolerance
    limit = args.limit
    if limit is None:
        if args.metric != 'hic36':
            raise ScenarioError('--metric peak-force needs --limit N (the largest acceptable '
                                'peak contact force [N])')
        limit = 10.0
    scenario = load_scenario(args.scenario, scenario_overrides(args))
    with flag_names({'metric': '--metric', f'limit ({args.metric})': f'--limit ({args.metric})',
                     'tolerance': '--tolerance'}):
        found = safe_speed(scenario, limit, args.metric, tolerance,
                           SolverOptions(rtol=args.rtol))
    if args.json:
        print(json_text(dict(found.to_dict(), scenario=scenario.name)))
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


def _pfl_safe_speed(args: argparse.Namespace) -> int:
    from safe_linkage.studies.safe_speed import PFL_TOLERANCE, pfl_speed_report

    if args.limit is not None:
        raise ScenarioError('--criterion pfl takes its limits from the limits file (--limits, '
                            '--region, --area); --limit is for hic36 and peak-force')
    if args.locked is not None:
        raise ScenarioError('--criterion pfl searches both the locked and the free linkage; '
                            'leave out --locked / --no-locked (--preload sets the free one)')
    if args.workers is not None:
        check_range('--workers', '', args.workers, 1, 1024)
    scenario = load_scenario(args.scenario, scenario_overrides(args))
    region = pfl_region(args)
    tolerance = PFL_TOLERANCE if args.tolerance is None else args.tolerance
    with flag_names({'tolerance': '--tolerance', 'resolution': '--preload'}):
        report = pfl_speed_report(scenario, region, args.preload, tolerance,
                                  SolverOptions(rtol=args.rtol), args.workers or 2)
    if args.json:
        print(json_text(dict(report.to_dict(), scenario=scenario.name)))
    else:
        print(_pfl_speed_text(scenario, report))
    truncated = [label for label, found in (('locked', report.locked), ('free', report.free))
                 if found.summary.contact_truncated or found.upper_summary.contact_truncated]
    if truncated:
        print(f'warning: the {" and ".join(truncated)} run ends while the tip still presses on '
              f'the head; its peak force may not be final (run longer with --duration)',
              file=sys.stderr)
    return 0


def _pfl_speed_text(scenario, report) -> str:
    from safe_linkage.studies.safe_speed import WHY_THEY_DIFFER
    import textwrap

    region, area = report.region, report.region.area()
    pfl = report.locked.summary.pfl
    e = report.energy
    rule = ('transient contact not permissible (the standard gives no transient values); '
            'held to the quasi-static limits, no 2×'
            if not region.transient_permissible else
            f'transient contact: {region.transient_factor:g} × the quasi-static limits')
    lines = [
        f'scenario {scenario.name}, payload {scenario.arm.payload:g} kg: ISO/TS 15066, '
        f'{region.name.lower()} ({area.name.lower()})',
        f'  {rule}:',
        f'    {pfl.force_limit_n:g} N and {pfl.pressure_limit_pa / 1e4:g} N/cm² over '
        f'{1e4 * pfl.contact_area_m2:g} cm² (cover.area)',
        f'  permissible speed by simulation (to {report.locked.tolerance_mps:g} m/s):']
    free_label = (f'free, x_so = {1e3 * report.preload_m:.4g} mm '
                  f'({report.preload_source})')
    for label, found in (('locked', report.locked), (free_label, report.free)):
        s, u = found.summary, found.upper_summary
        lines.append(f'    {label:34s} {found.speed_mps:7.4f} m/s   peak force '
                     f'{s.peak_force_n:6.1f} N ({s.pfl.force_ratio:.4f} ×); at '
                     f'{found.upper_speed_mps:.4f} m/s {u.peak_force_n:.1f} N')
    lines += [
        '  permissible speed by the energy model (Annex A.3):',
        f'    m_R = M/2 + m_L = {e.moving_mass_kg:g}/2 + {e.payload_kg:g} = '
        f'{e.robot_mass_kg:g} kg, m_H = {e.body_mass_kg:g} kg, μ = {e.reduced_mass_kg:.4g} '
        f'kg, k = {e.spring_constant_npm / 1e3:g} N/mm',
        f'    v_rel,max = {e.max_speed_mps:.4f} m/s ({e.governing} limit; from the '
        f'{"pressure" if e.governing == "force" else "force"}: '
        f'{max(e.force_speed_mps, e.pressure_speed_mps):.4f} m/s), the same locked and free']
    lines += textwrap.wrap('why they differ: ' + WHY_THEY_DIFFER, 92, initial_indent='  ',
                           subsequent_indent='  ')
    lines.append(f'  {report.locked.simulations + report.free.simulations} impacts simulated')
    return '\n'.join(lines)


def _refuse_pfl_options(args: argparse.Namespace, *more: str) -> None:
    """Refuse the options that only ``--criterion pfl`` reads, when it is not chosen."""
    for flag in ('--region', '--area', '--limits', *more):
        if getattr(args, flag[2:].replace('-', '_')) is not None:
            raise ScenarioError(f'{flag} applies to --criterion pfl only')


def _verdict_text(pfl) -> str:
    """Return the verdict, and for a region with no transient values how it compares."""
    if pfl.transient_permissible or pfl.within_limits is None:
        return pfl.verdict
    return (f'{pfl.verdict} ({"within" if pfl.within_limits else "over"} the quasi-static '
            f'limits)')


def _add_min_preload(sub) -> None:
    from safe_linkage.core.motion import MotionSettings
    from safe_linkage.core.preload.rule import PreloadRule

    mp = sub.add_parser(
        'min-preload', help='lowest preload that holds a payload through a motion cycle',
        description='The lowest preload x_so that keeps the linkage closed through a motion '
                    "cycle with the preload controller's rule (threshold >= margin x load, "
                    'at least --min-threshold, after the axial pull), planned offline; '
                    'with its threshold and the HIC36 and peak force it allows at an impact '
                    'speed, beside no preload and a locked linkage.')
    add_scenario_options(mp)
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
    mp.add_argument('--criterion', choices=('hic36', 'pfl'), default='hic36',
                    help="the preload's cost: HIC36 and peak force at the impact speed, or "
                         'also the ISO/TS 15066 verdict of --region and the permissible '
                         'speed with this preload, none and locked (default: %(default)s)')
    add_pfl_options(mp)
    mp.add_argument('--tolerance', type=float, metavar='M_PER_S',
                    help='with --criterion pfl: width of the permissible speed brackets [m/s] '
                         '(default: 0.001)')
    mp.add_argument('--workers', type=int, metavar='N',
                    help='with --criterion pfl: processes for the three searches (default: 2)')
    mp.add_argument('--json', action='store_true', help='print the result as one JSON object')


def _min_preload(args: argparse.Namespace) -> int:
    from safe_linkage.core.motion import MotionSettings
    from safe_linkage.core.preload.rule import PreloadRule
    from safe_linkage.studies.min_preload import min_preload, permissible_speeds

    pfl = args.criterion == 'pfl'
    if not pfl:
        _refuse_pfl_options(args, '--tolerance', '--workers')
    if args.workers is not None:
        check_range('--workers', '', args.workers, 1, 1024)
    # --impact-speed is the speed of the study's impact, not the scenario's.
    scenario = load_scenario(args.scenario, scenario_overrides(args, speed=False))
    motion = MotionSettings(**{name: getattr(args, name) for name in MotionSettings.RANGES})
    rule = PreloadRule(args.margin, args.min_threshold)
    region = pfl_region(args)
    with flag_names({'resolution': '--resolution', 'tolerance': '--tolerance'}):
        found = min_preload(scenario, motion, rule, args.resolution, args.impact_speed,
                            SolverOptions(rtol=args.rtol), region=region)
        speeds = (permissible_speeds(scenario, found, region, args.tolerance,
                                     SolverOptions(rtol=args.rtol), args.workers or 2)
                  if pfl else None)
    if args.json:
        out = dict(found.to_dict(), scenario=scenario.name)
        if pfl:
            out['pfl'] = {'region': region.key, 'area': region.area().key,
                          'transient_rule': region.transient_rule(),
                          **{f'{label}': dict(i.pfl.to_dict(), permissible_speed_mps=v.speed_mps,
                                              permissible_upper_speed_mps=v.upper_speed_mps)
                             for label, i, v in zip(('this_preload', 'no_preload', 'locked'),
                                                    (found.impact, found.impact_free,
                                                     found.impact_locked), speeds)}}
        print(json_text(out))
        return 0
    print(f'scenario {scenario.name}, payload {scenario.arm.payload:g} kg, cruise '
          f'{motion.tip_speed:g} m/s: lowest preload x_so = {1e3 * found.preload_m:.4g} mm '
          f'(step {1e3 * found.resolution_m:g} mm; the rule needs '
          f'{1e3 * found.required_m:.4g} mm)')
    print(f'  threshold T_i = {found.threshold_nm:.3f} N·m; worst load in the '
          f'{found.binding_segment} segment at {found.binding_time_s:.3f} s: '
          f'{found.load_torque_nm:.3f} N·m, axial pull {found.load_axial_n:.2f} N '
          f'(margin {rule.margin:g}, floor {rule.min_threshold:g} N·m)')
    impacts = (('this preload', found.impact), ('no preload', found.impact_free),
               ('locked', found.impact_locked))
    print(f'  impact at {found.impact_speed_mps:g} m/s:     HIC36   peak force'
          + (f'   ISO/TS 15066, {region.name.lower()}' if pfl else ''))
    for label, s in impacts:
        line = f'    {label:14s} {s.hic36:12.3f} {s.peak_force_n:10.1f} N'
        if pfl:
            line += (f'   {s.pfl.force_ratio:6.2f} × {s.pfl.force_limit_n:g} N: '
                     f'{_verdict_text(s.pfl)}')
        print(line)
    cost = f'  cost of the preload: HIC36 +{found.impact.hic36 - found.impact_free.hic36:.3f}'
    if not pfl:
        print(cost + ' over no preload')
        return 0
    print(f'  permissible speed, {region.name.lower()} ({region.area().name.lower()}); '
          f'{region.transient_rule()}:')
    for (label, _), v in zip(impacts, speeds):
        print(f'    {label:14s} {v.speed_mps:8.4f} m/s (at {v.upper_speed_mps:.4f} m/s over)')
    print(f'{cost}, permissible speed {speeds[0].speed_mps - speeds[1].speed_mps:+.4f} m/s '
          f'over no preload')
    return 0
