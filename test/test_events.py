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

"""Contact phases, and phases that the end (or the start) of a record cuts off."""

import numpy as np
from safe_linkage import load_scenario, simulate
from safe_linkage.core.events import contact_phases


def test_complete_and_cut_off_phases_are_told_apart():
    t = np.arange(10) * 1e-3
    accel = np.zeros(10)
    whole = contact_phases(t, [0, 5, 9, 3, 0, 0, 0, 0, 0, 0], accel)
    assert len(whole) == 1 and not whole[0].truncated
    end = contact_phases(t, [0, 5, 9, 3, 0, 0, 0, 2, 4, 6], accel)
    assert [p.truncated for p in end] == [False, True]
    assert end[1].peak_force_n == 6.0 and end[1].end_s == t[-1]
    start = contact_phases(t, [7, 5, 0, 0, 0, 0, 0, 0, 0, 0], accel)
    assert start[0].truncated


def test_a_run_ending_inside_the_contact_is_marked_truncated():
    # The full first impact of the free reference arm peaks near 6 ms (about 1068 N); a
    # 4 ms run sees only its rise.
    short = simulate(load_scenario('reference_arm', {'impact.duration': 0.004}))
    assert short.summary.contact_truncated
    assert short.phases[-1].truncated
    assert short.summary.peak_force_n < 0.5 * 1068
    full = simulate(load_scenario('reference_arm', {'impact.duration': 0.05}))
    assert not full.summary.contact_truncated
    assert not any(p.truncated for p in full.phases)
