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

"""``hic``: the Head Injury Criterion of an accelerometer recording (CSV)."""

import argparse
import math

from safe_linkage.core.errors import check_range
from safe_linkage.core.export import json_text
from safe_linkage.core.injury import cfc_filter, hic
from safe_linkage.core.recording import read_accel_csv

__all__ = ['COMMANDS', 'add_parser', 'run']

COMMANDS = ('hic',)


def add_parser(sub) -> None:
    """Add ``hic`` to the subcommands ``sub``."""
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


def run(args: argparse.Namespace) -> int:
    """Print the HIC of the recording and its window; return the exit status."""
    check_range('--window', 's', args.window, 0.0, math.inf, low_open=True)
    if args.cfc is not None:
        check_range('--cfc', 'Hz', args.cfc, 0.0, math.inf, low_open=True)
    t, accel = read_accel_csv(args.file)
    if args.cfc is not None:
        accel = cfc_filter(t, accel, args.cfc)
    result = hic(t, accel, args.window, unit=args.units)
    if args.json:
        print(json_text({'hic': result.value, 't1_s': result.t1, 't2_s': result.t2,
                         'window_s': result.window}))
    else:
        print(f'HIC (window {1e3 * result.window:g} ms) = {result.value:.4f}, '
              f't1 = {result.t1:.6f} s, t2 = {result.t2:.6f} s')
    return 0
