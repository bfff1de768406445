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
What the command groups share: scenario options, ``--set`` parsing, output files, warnings.

Also ``flag_names``, which renames a library's quantity to the option a user typed in the
error of a rejected value (the library names the quantity, the command line its option).
"""

import argparse
from contextlib import contextmanager
import os
import sys
from typing import Any, Callable, Dict, Iterator, Mapping, Sequence, Tuple

from safe_linkage.core.errors import DataError, ParameterError, ScenarioError
from safe_linkage.core.integrate import SolverOptions

__all__ = ['EXIT_USAGE', 'add_pfl_options', 'add_scenario_options', 'flag_names',
           'parse_assignment', 'pfl_region', 'scenario_overrides', 'warn',
           'write_out']

EXIT_USAGE = 2
"""Exit status of a user's mistake (as argparse's)."""


def parse_assignment(text: str) -> Tuple[str, Any]:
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


def add_scenario_options(parser: argparse.ArgumentParser, speed: bool = True) -> None:
    """
    Add the scenario options of ``simulate`` (and the studies) to a parser.

    Parameters
    ----------
    parser
        The command's parser.
    speed
        Whether to offer ``--impact-speed`` (a study that searches the speed does not).

    """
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


def scenario_overrides(args: argparse.Namespace, speed: bool = True) -> Dict[str, Any]:
    """
    Return the scenario overrides of the options ``add_scenario_options`` added.

    Parameters
    ----------
    args
        The parsed command line (read, never changed).
    speed
        Whether ``--impact-speed`` sets ``impact.speed`` (a study may use it otherwise).

    Returns
    -------
    dict
        ``--set`` assignments in order, then the named options that were given.

    """
    out: Dict[str, Any] = {}
    for text in args.set:
        key, value = parse_assignment(text)
        out[key] = value
    named = {'linkage.preload': args.preload, 'linkage.locked': args.locked,
             'cover.thickness': args.cover_thickness,
             'impact.speed': getattr(args, 'impact_speed', None) if speed else None,
             'arm.payload': args.payload, 'impact.duration': args.duration}
    out.update({k: v for k, v in named.items() if v is not None})
    return out


def add_pfl_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--region``, ``--area`` and ``--limits``: what the ISO/TS 15066 verdict is for."""
    parser.add_argument('--region', metavar='NAME',
                        help='body region of the ISO/TS 15066 assessment, a key of the '
                             'limits file (default: its default_region, skull_forehead)')
    parser.add_argument('--area', metavar='NAME',
                        help="the region's area whose pressure limit applies (default: its "
                             'lowest, e.g. temple for skull_forehead)')
    parser.add_argument('--limits', metavar='NAME|FILE',
                        help='the ISO/TS 15066 limits file: a YAML file or a name on the '
                             'configuration path (default: iso_ts_15066, the shipped one)')


def pfl_region(args: argparse.Namespace):
    """Return the body region ``add_pfl_options``'s options choose."""
    from safe_linkage.core.pfl import region_for

    with flag_names({'region': '--region', 'area': '--area'}):
        return region_for(args.region, args.limits, args.area)


@contextmanager
def flag_names(flags: Mapping[str, str]) -> Iterator[None]:
    """
    Name the option, not the library's quantity, in a value error raised inside the block.

    Parameters
    ----------
    flags
        Quantity as the library names it -> the option (or the text) to name instead.
        Errors about any other quantity pass unchanged.

    """
    try:
        yield
    except ParameterError as exc:
        if exc.quantity not in flags:
            raise
        raise ParameterError(flags[exc.quantity], exc.unit, exc.value, exc.valid_range,
                             exc.reason) from None


def write_out(path: str, writer: Callable[[str], None]) -> None:
    """
    Call ``writer(path)``, turning a missing folder or an OS error into a ``DataError``.

    Parameters
    ----------
    path
        The file to write.
    writer
        Writes the file.

    """
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise DataError(f'cannot write {path!r}: folder {folder!r} does not exist')
    try:
        writer(path)
    except OSError as exc:
        raise DataError(f'cannot write {path!r}: {exc.strerror}') from None


def warn(warnings: Sequence[str]) -> None:
    """Print each text on standard error as ``warning: ...``."""
    for text in warnings:
        print(f'warning: {text}', file=sys.stderr)
