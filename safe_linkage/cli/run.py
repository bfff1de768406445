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
``run``: the whole node suite in one process (ROS 2).

The suite parses its own options (and ROS arguments): ``FORWARDED`` hands it the raw
arguments before the parser of ``safe-linkage`` sees them, and rclpy loads only then. So this
module has no ``run(args)``; its parser entry is for the list of commands only.
"""

from typing import List

__all__ = ['COMMANDS', 'FORWARDED', 'add_parser']

COMMANDS = ()


def _run(argv: List[str]) -> int:
    from safe_linkage.nodes.bringup import run
    return run(argv)


FORWARDED = {('run',): _run}
"""Leading words -> the function that takes the remaining arguments unparsed."""


def add_parser(sub) -> None:
    """Add ``run`` to the subcommands ``sub`` (for the list; its options are its own)."""
    sub.add_parser('run', help='run the whole node suite in one process (ROS 2)',
                   add_help=False,
                   description='See `safe-linkage run --help`.')
