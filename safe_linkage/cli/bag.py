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
Commands on rosbag2 bags: ``bag info|reindex|play``, ``analyze`` and ``view``.

``bag play`` publishes onto the ROS 2 graph with options (and ROS arguments) of its own:
``FORWARDED`` hands it the raw arguments before this parser sees them, and rclpy loads only
then. The others run without ROS.
"""

import argparse
import math
from typing import List

from safe_linkage.cli.common import add_pfl_options, flag_names, pfl_region, warn
from safe_linkage.core.errors import check_range
from safe_linkage.core.export import json_text

__all__ = ['COMMANDS', 'FORWARDED', 'add_parser', 'run']

COMMANDS = ('bag', 'analyze', 'view')


def _play(argv: List[str]) -> int:
    from safe_linkage.nodes.bag_player import play
    return play(argv)


FORWARDED = {('bag', 'play'): _play}
"""Leading words -> the function that takes the remaining arguments unparsed."""


def add_parser(sub) -> None:
    """Add ``bag``, ``analyze`` and ``view`` to the subcommands ``sub``."""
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
    _add_view(sub)


def run(args: argparse.Namespace) -> int:
    """Run ``bag info|reindex``, ``analyze`` or ``view``; return the exit status."""
    return {'bag': _bag, 'analyze': _analyze, 'view': _view}[args.command](args)


def _bag(args: argparse.Namespace) -> int:
    from safe_linkage.bag import format_info, open_bag, reindex

    if args.bag_command == 'info':
        reader = open_bag(args.bag)
        warn(reader.warnings)
        print(format_info(reader), end='')
    else:
        result = reindex(args.bag)
        warn(result.warnings)
        meta = result.metadata
        rewritten = ', '.join(result.rewritten) or 'none (already indexed)'
        print(f'reindexed {result.path}: {meta.message_count} messages on '
              f'{len(meta.topics_with_message_count)} topics; files rewritten: {rewritten}')
    return 0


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
    add_pfl_options(an)
    an.add_argument('--contact-area', type=float, default=4.0e-4, metavar='M2',
                    help='contact area the ISO/TS 15066 pressure is over [m²]: a bag records '
                         "none, give the cover's (default: %(default)g, the reference arm's, "
                         "as the monitor's pfl_contact_area)")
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


def _analyze(args: argparse.Namespace) -> int:
    from safe_linkage.analysis.analyze import analyze_bag
    from safe_linkage.analysis.compare import compare
    from safe_linkage.analysis.outputs import format_analysis, format_comparison, write_csv
    from safe_linkage.analysis.records import AnalyzeSettings
    from safe_linkage.core.events import DetectorSettings

    check_range('--impact', '', args.impact, 1, math.inf)
    detector = DetectorSettings(on_threshold=args.force_on, off_threshold=args.force_off,
                                merge_window=args.merge_window)
    region = pfl_region(args)
    with flag_names({'units': '--units', 'cfc': '--cfc', 'accel_on': '--accel-on',
                     'contact_area': '--contact-area'}):
        settings = AnalyzeSettings(
            accel_topic=args.topic_accel, force_topic=args.topic_force, units=args.units,
            cfc=args.cfc, accel_on=args.accel_on, detector=detector, region=region,
            contact_area_m2=args.contact_area)
    keep = bool(args.csv or args.plot)
    analyses = [analyze_bag(b, settings, progress=args.progress, keep_series=keep)
                for b in args.bags]
    comparison = compare(analyses, args.impact) if args.compare else None
    for a in analyses:
        warn(a.warnings)
    if args.csv:
        write_csv(analyses, args.csv)
    if args.plot:
        from safe_linkage.analysis.plots import plot_analyses
        plot_analyses(analyses, args.plot)
    if args.json:
        payload = {'bags': [a.to_dict() for a in analyses],
                   'comparison': comparison.to_dict() if comparison else None}
        print(json_text(payload))
    else:
        print('\n\n'.join(format_analysis(a) for a in analyses))
        if comparison is not None:
            print()
            print(format_comparison(comparison))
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


def _view(args: argparse.Namespace) -> int:
    from safe_linkage.analysis.view import render_view

    drawn = render_view(args.bag, args.out, args.impact)
    print(f'{args.out}: contact at t = {drawn["t_contact_s"]:.4f} s, peak force '
          f'{drawn["peak_force_n"]:.1f} N')
    return 0
