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


"""The graph tests' own loss checks find every kind of hole they claim to (no ROS needed)."""

import pytest

rclpy = pytest.importorskip('rclpy')  # support.graph imports rclpy
from support.graph import grid_gaps, pair_by_stamp, stream_holes  # noqa: E402, I100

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
