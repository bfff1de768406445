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
The levels of a check, one enumeration for the whole package.

They are ``diagnostic_msgs/DiagnosticStatus``'s numbers (a ``byte`` on the wire, which
rclpy gives as ``bytes`` of length one and rosbags as an int), so a :class:`Level` is what a
node puts in a status and what the controller's findings, the monitor's reports and the
bag analysis compare. ``Level(n).name`` is the name ``/diagnostics`` tools show.
"""

from enum import IntEnum
from typing import Union

__all__ = ['Level', 'OK', 'WARN', 'ERROR', 'STALE']


class Level(IntEnum):
    """A check's level: OK, WARN, ERROR (and STALE, for a status nobody updates)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3

    @classmethod
    def of(cls, value: Union[int, bytes, bytearray, list, tuple]) -> 'Level':
        """Return the level of a status's ``level`` as any reader gives it (byte or int)."""
        if isinstance(value, (bytes, bytearray, list, tuple)):
            if len(value) != 1:
                raise ValueError(f'a diagnostic level is one byte, not {value!r}')
            value = value[0]
        return cls(int(value))

    def wire(self) -> bytes:
        """Return the level as rclpy's ``DiagnosticStatus.level`` takes it (one byte)."""
        return bytes([int(self)])


OK, WARN, ERROR, STALE = Level.OK, Level.WARN, Level.ERROR, Level.STALE
