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
The tests' own helpers do what they claim (no ROS needed).

The loss checks find every kind of hole; the process wrapper ends what it started, killing
what does not end; the CDR maker writes the wire format.
"""

import signal
import struct
import sys
import time

import pytest
from support import cdr, Process, TIMEOUT
from support.streams import grid_gaps, pair_by_stamp, stream_holes

MS = 1_000_000
FINE = 50_000


def coarse(start, stop):
    return list(range(start * MS, stop * MS + 1, 2 * MS))


def test_grid_gaps_counts_the_missing_coarse_samples():
    stamps = coarse(0, 20)
    assert grid_gaps(stamps, 2 * MS) == []
    holed = [t for t in stamps if t not in (6 * MS, 8 * MS, 16 * MS)]
    assert grid_gaps(holed, 2 * MS) == [(4 * MS, 10 * MS, 2), (14 * MS, 18 * MS, 1)]


def test_stream_holes_accepts_both_grids_and_their_joints():
    fine = list(range(11 * MS + FINE, 14 * MS, FINE))   # a fine stretch between 10 and 14 ms
    stamps = sorted(set(coarse(0, 30)) | set(fine))
    assert stream_holes(stamps) == []


def test_stream_holes_finds_fine_and_coarse_losses():
    fine = list(range(11 * MS + FINE, 14 * MS, FINE))
    stamps = sorted(set(coarse(0, 30)) | set(fine))
    lost_fine = [t for t in stamps if t not in (12 * MS + 5 * FINE, 12 * MS + 6 * FINE)]
    assert stream_holes(lost_fine) == [(12 * MS + 4 * FINE, 12 * MS + 7 * FINE, 2)]
    lost_coarse = [t for t in stamps if t != 20 * MS]
    assert stream_holes(lost_coarse) == [(18 * MS, 22 * MS, 1)]


def test_pair_by_stamp_names_the_unpaired_samples():
    a = [(t, 'a') for t in coarse(0, 10)]
    b = [(t, 'b') for t in coarse(0, 10) if t != 4 * MS]
    with pytest.raises(AssertionError, match=r'1 of 6 joint_states samples have no tensor'):
        pair_by_stamp(a, b, ('joint_states', 'tensor_motor/joint_states'))
    pairs = pair_by_stamp(a, a, ('x', 'y'))
    assert [p[0][0] for p in pairs] == coarse(0, 10)


# -- the process wrapper and the CDR maker -----------------------------------------------------

HOLD_OUT = ('import signal, sys, time\n'
            'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
            'print("ready", flush=True)\n'
            'time.sleep(600)\n')


def ready(proc):
    """Wait (bounded) until the child says it ignores SIGINT; return whether it did."""
    deadline = time.monotonic() + TIMEOUT
    while 'ready' not in proc.output() and proc.running() and time.monotonic() < deadline:
        time.sleep(0.02)
    return 'ready' in proc.output()


def test_stop_kills_what_does_not_end_and_says_so(tmp_path):
    proc = Process([sys.executable, '-c', HOLD_OUT], name='stubborn', logs=tmp_path)
    assert ready(proc), proc.output()
    assert proc.stop(signal.SIGINT, timeout=0.5) is None  # it ignored SIGINT: killed
    assert not proc.running() and proc.popen.returncode == -signal.SIGKILL
    assert proc.stop() == -signal.SIGKILL  # stopping again gives the status again


def test_stop_of_a_group_leaves_none_of_it(tmp_path):
    # The child starts a grandchild that ignores SIGINT; the group's stop ends both.
    code = ('import subprocess, sys, time\n'
            f'subprocess.Popen([sys.executable, "-c", {HOLD_OUT!r}])\n'
            'time.sleep(600)\n')
    proc = Process([sys.executable, '-c', code], name='family', logs=tmp_path, group=True)
    assert ready(proc), proc.output()
    assert proc.stop(signal.SIGINT, timeout=0.5) == -signal.SIGINT
    assert not proc.group_alive()


def test_merged_and_separate_output(tmp_path):
    code = 'import sys; print("out"); print("err", file=sys.stderr)'
    merged = Process([sys.executable, '-c', code], name='merged', logs=tmp_path)
    apart = Process([sys.executable, '-c', code], name='apart', logs=tmp_path, merge=False)
    assert merged.stop(None) == 0 and apart.stop(None) == 0
    assert sorted(merged.output().split()) == ['err', 'out'] and merged.stderr() == ''
    assert apart.stdout() == 'out\n' and apart.stderr() == 'err\n'
    assert '--- apart stderr ---\nerr' in apart.output()


def test_cdr_of_a_message_is_the_wire_format_written_out():
    # CDR: the little-endian encapsulation header, then each field at its natural alignment
    # counted from after the header (spelled out here, not by an encoder).
    assert cdr.serialize(cdr.message('std_msgs/msg/Float64', data=1.5)) == (
        b'\x00\x01\x00\x00' + struct.pack('<d', 1.5))
    raw = cdr.serialize(cdr.message('geometry_msgs/msg/Vector3Stamped',
                                    header={'stamp': cdr.stamp(2.25), 'frame_id': 'ab'},
                                    vector={'z': -1.0}))
    header = struct.pack('<iII', 2, 250_000_000, 3) + b'ab\x00'
    assert raw == b'\x00\x01\x00\x00' + header + b'\x00' + struct.pack('<3d', 0, 0, -1)
    assert cdr.deserialize(raw, 'geometry_msgs/msg/Vector3Stamped').vector.z == -1.0
    with pytest.raises(AssertionError, match=r"has no field \['force'\]"):
        cdr.message('std_msgs/msg/Float64', force=1.0)
