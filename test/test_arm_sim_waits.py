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
``arm_sim`` waiting for a subscriber that does not come says so on ``/diagnostics``.

As in a launch with ``record:=true`` whose recorder died at start: ``arm_sim`` set to
start once ``bag_recorder`` subscribes (``start_after_subscribers``) must not wait in
silence. Its status names whom it waits for from the start, is WARN after 5 s (wall
clock), and the simulation has not started (no ``/clock``); once the recorder comes, it
starts and the status is OK again. Real processes on an isolated graph.
"""

import pytest
from support import NodeProcess

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402, I100
from rosgraph_msgs.msg import Clock  # noqa: E402
from safe_linkage import names  # noqa: E402
from safe_linkage.core.levels import Level, OK, WARN  # noqa: E402
from safe_linkage.nodes import topics  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.e2e]


def level(status):
    return Level.of(status.level)


def test_waiting_for_a_subscriber_that_does_not_come_is_warn_naming_it(graph, procs,
                                                                       tmp_path):
    statuses = graph.collect(DiagnosticArray, names.DIAGNOSTICS, topics.COMMAND_QOS,
                             lambda m: [(level(s), s.message) for s in m.status
                                        if s.name == 'arm_sim'])
    clock = graph.collect(Clock, names.CLOCK, topics.CLOCK_QOS)
    procs.append(NodeProcess(tmp_path, 'arm_sim', 'start_after_subscribers:=bag_recorder'))
    seen = []

    def warned():
        seen[:] = [s for batch in statuses for s in batch]
        return any(lvl == WARN and 'bag_recorder' in text for lvl, text in seen)

    assert graph.spin_until(warned, timeout=90.0), seen
    first_warn = next(i for i, (lvl, _) in enumerate(seen) if lvl == WARN)
    # Before the WARN: OK, but saying already for whom it waits; the WARN says how long.
    assert all(lvl == OK for lvl, _ in seen[:first_warn]), seen
    assert any('waiting for bag_recorder to subscribe' in text for _, text in seen), seen
    assert 'not started after' in seen[first_warn][1], seen[first_warn]
    assert not clock, 'the simulation ran while it waited'
    # The recorder comes: the simulation starts, and the status is OK again.
    procs.append(NodeProcess(tmp_path, 'bag_recorder', f'bag_path:={tmp_path / "bag"}'))

    def started():
        warned()
        return clock and seen and seen[-1] == (OK, 'running')

    assert graph.spin_until(started, timeout=90.0), seen[-5:]
