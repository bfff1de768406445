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
Commands on one scenario: ``simulate`` (one impact), ``fields`` (every key) and ``urdf``.

``urdf`` is here, not with the bag commands: like ``simulate`` it reads a scenario
(``--scenario``, ``--payload``, ``--set``) and needs no bag.
"""

import argparse
import os
import sys

from safe_linkage.cli.common import (add_pfl_options, add_scenario_options,
                                     parse_assignment, pfl_region, scenario_overrides, warn,
                                     write_out)
from safe_linkage.core.errors import DataError
from safe_linkage.core.export import json_text, write_json
from safe_linkage.core.impact import simulate
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.scenario import field_catalogue, load_scenario, scenario_search_path

__all__ = ['COMMANDS', 'add_parser', 'run']

COMMANDS = ('simulate', 'fields', 'urdf')


def add_parser(sub) -> None:
    """Add ``simulate``, ``fields`` and ``urdf`` to the subcommands ``sub``."""
    sim = sub.add_parser('simulate', help='simulate one impact and summarise it',
                         description='Simulate one impact of the arm on the head dummy.')
    add_scenario_options(sim)
    add_pfl_options(sim)
    sim.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    sim.add_argument('--json-file', metavar='FILE',
                     help='also write the --json summary to a file')
    sim.add_argument('--csv', metavar='FILE', help='write the time series to a CSV file')
    sim.add_argument('--plot', metavar='FILE.png',
                     help='plot contact force and head acceleration against time')

    sub.add_parser('fields', help='list every scenario key with its unit',
                   description='Every key accepted in a scenario file or by --set.')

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


def run(args: argparse.Namespace) -> int:
    """Run ``simulate``, ``fields`` or ``urdf``; return the exit status."""
    return {'simulate': _simulate, 'fields': _fields, 'urdf': _urdf}[args.command](args)


def _simulate(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, scenario_overrides(args))
    region = pfl_region(args)
    if args.plot:
        _check_image_format(args.plot)
    result = simulate(scenario, options=SolverOptions(rtol=args.rtol), region=region)
    summary = result.summary.to_dict()
    if args.csv:
        write_out(args.csv, result.series.to_csv)
    if args.plot:
        from safe_linkage.analysis.plots import plot_simulation
        write_out(args.plot, lambda path: plot_simulation(result, path))
    payload = dict(summary, scenario=scenario.name,
                   solver={'steps': result.stats.steps, 'rejected': result.stats.rejected,
                           'evaluations': result.stats.evaluations,
                           'rtol': result.options.rtol, 'atol': result.options.atol})
    if args.json_file:
        write_out(args.json_file, lambda path: write_json(payload, path))
    if args.json:
        print(json_text(payload))
    else:
        print(result.summary_text())
    warn(result.warnings(duration_name='--duration'))
    return 0


def _check_image_format(path: str) -> None:
    """Refuse an image file name whose suffix matplotlib cannot write, before simulating."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = os.path.splitext(path)[1].lower().lstrip('.')
    if suffix not in formats:
        raise DataError(f'--plot {path!r}: unknown image format {suffix or "(none)"!r}; the '
                        f'file name must end in one of: .{", .".join(formats)}')


def _fields(args: argparse.Namespace) -> int:
    for key, (unit, doc) in field_catalogue().items():
        print(f'{key:36s} [{unit or "-"}]  {doc}')
    print('\nscenario folders searched by name:')
    for folder in scenario_search_path():
        print(f'  {folder}')
    return 0


def _urdf(args: argparse.Namespace) -> int:
    from safe_linkage.description.robot_model import urdf_text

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
