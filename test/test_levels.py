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


"""The one enumeration of diagnostic levels against diagnostic_msgs's own numbers."""

import pytest
from safe_linkage.core.levels import ERROR, Level, OK, STALE, WARN


def test_the_levels_are_diagnostic_msgs_numbers_and_names():
    # diagnostic_msgs/msg/DiagnosticStatus.msg: OK=0, WARN=1, ERROR=2, STALE=3.
    assert [(int(v), v.name) for v in (OK, WARN, ERROR, STALE)] == [
        (0, 'OK'), (1, 'WARN'), (2, 'ERROR'), (3, 'STALE')]
    assert max(OK, WARN, ERROR) is ERROR   # the worst is the largest


@pytest.mark.parametrize('given', [2, b'\x02', bytearray(b'\x02'), [2], (2,)])
def test_a_level_reads_as_every_reader_gives_it(given):
    # rclpy gives a byte field as bytes of length one, rosbags as an int.
    assert Level.of(given) is ERROR
    assert ERROR.wire() == b'\x02'


@pytest.mark.parametrize('given', [b'', b'\x01\x02', 7])
def test_a_level_that_is_not_one_says_so(given):
    with pytest.raises(ValueError):
        Level.of(given)


def test_the_levels_are_the_message_definitions_own():
    from diagnostic_msgs.msg import DiagnosticStatus
    for level in Level:
        assert getattr(DiagnosticStatus, level.name) == level.wire()
