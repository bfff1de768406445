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

One module per group of commands, each with ``add_parser(sub)`` and ``run(args)``:

- ``simulate``: ``simulate`` (one impact), ``fields`` (every scenario key with its unit),
  ``urdf`` (the robot model of a scenario);
- ``hic``: ``hic`` (HIC of an accelerometer CSV);
- ``studies``: ``reference-table`` (the reference results beside the paper's),
  ``paper-studies`` (the paper's studies as a report), ``sweep`` (a grid of scenarios into
  a CSV), ``safe-speed``, ``min-preload``, and ``reproduce``, the deprecated spelling of
  the first two;
- ``bag``: ``bag info|reindex|play`` (rosbag2 bags; ``play`` publishes one onto the ROS 2
  graph), ``analyze`` (impacts in bags), ``view`` (a PNG of the arm from a bag);
- ``run``: the node suite (ROS 2).

``common`` holds what they share. The work of each command lives with its domain
(``core``, ``bag``, ``studies``, ``nodes``). A user's mistake prints ``error: ...`` and exits
with status 2.
"""

import argparse
import sys
from typing import Optional, Sequence

from safe_linkage.cli import bag, hic, run, simulate, studies
from safe_linkage.cli.common import EXIT_USAGE, parse_assignment
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.entry_points import missing_dependency

__all__ = ['main', 'build_parser', 'parse_assignment']

_GROUPS = (simulate, hic, studies, bag, run)

_COMMANDS = {name: group.run for group in _GROUPS for name in group.COMMANDS}
"""Command -> the function that runs its parsed arguments."""

_FORWARDED = {words: forward for group in (run, bag)
              for words, forward in group.FORWARDED.items()}
"""Leading words -> a command that parses its own arguments (and ROS arguments)."""


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``safe-linkage``."""
    parser = argparse.ArgumentParser(
        prog='safe-linkage',
        description='Flexible safety linkage: impact simulation and injury measures.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for group in _GROUPS:
        group.add_parser(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; return the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    for words, forward in _FORWARDED.items():
        if tuple(argv[:len(words)]) == words:
            return forward(argv[len(words):])
    args = build_parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except SafeLinkageError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        return 0
    except Exception as exc:  # noqa: B902 - the last resort: one line, never a traceback
        line = missing_dependency(exc, f'safe-linkage {args.command}') \
            if isinstance(exc, ModuleNotFoundError) else None
        if line is not None:   # a Python package this Python lacks
            print(line, file=sys.stderr)
            return 1
        text = ' '.join(str(exc).split()) or 'no message'
        print(f'error: internal error ({type(exc).__name__}: {text}); please report it with '
              f'the command line that caused it', file=sys.stderr)
        return EXIT_USAGE
