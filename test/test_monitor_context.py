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
The impact monitor's context of an impact, read by stamp, whatever the arrival order.

The monitor runs as its own process; this test publishes, on a graph of its own, a 10 ms
half-sine contact (1000 N, 50 g, 10 kHz) and the context streams ``tip/twist``,
``tensor_motor/joint_states`` and ``linkage/state`` at 500 Hz with values that change at
every sample (a preload ramping fast, as before a contact). The contact streams are sent
first, past the impact's end (so the impact closes before any context sample came), the
context streams only then, interleaved at random across the three topics, then the rest of
the contact streams. The report's context must be each stream's last sample at or before
the impact's start stamp, computed here from the samples sent: not what arrived last. A
context stream that stops before the impact is waited for within the bound and then said
in the report.
"""

import math
import random

import pytest
from support import NodeProcess

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402, I100
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped  # noqa: E402
from safe_linkage import names  # noqa: E402
from safe_linkage.core.report import parse_status  # noqa: E402
from safe_linkage.nodes import convert, topics  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

T0, PULSE, DURATION = 1.0, 1.05, 0.010     # s: first sample, start and length of the pulse
RATE, COARSE = 10000.0, 500.0               # Hz: contact streams, context streams
FORCE_ON = 5.0                              # N, the monitor's default force_on
G = 9.80665


def force_at(t):
    u = (t - PULSE) / DURATION
    return 1000.0 * math.sin(math.pi * u) if 0.0 <= u <= 1.0 else 0.0


def context_at(t):
    """Return the context values of the sample stamped ``t`` (each changes every sample)."""
    return {'impact_speed_mps': 2.0 - 3.0 * (t - T0), 'preload_m': 0.01 + 0.1 * (t - T0),
            'threshold_nm': 123.0 * (t - T0), 'payload_kg': 0.7 + (t - T0),
            'locked': int(round(t * COARSE)) % 2 == 1}


def stamp_of(t):
    return convert.seconds(convert.stamp(t))


def messages(t, values, streams):
    """Return ``[(stream, message)]`` of one context sample stamped ``t``."""
    out = []
    if 'twist' in streams:
        twist = TwistStamped()
        twist.header.stamp = convert.stamp(t)
        twist.twist.linear.x = values['impact_speed_mps']
        out.append(('twist', twist))
    if 'motor' in streams:
        motor = JointState(name=['tensor_motor'], position=[values['preload_m']],
                           effort=[0.0])
        motor.header.stamp = convert.stamp(t)
        out.append(('motor', motor))
    if 'state' in streams:
        state = DiagnosticArray()
        state.header.stamp = convert.stamp(t)
        state.status = [DiagnosticStatus(name='arm_sim: linkage state', values=[
            KeyValue(key='threshold_nm', value=repr(values['threshold_nm'])),
            KeyValue(key='payload_kg', value=repr(values['payload_kg'])),
            KeyValue(key='locked', value='true' if values['locked'] else 'false')])]
        out.append(('state', state))
    return out


def run_monitor(graph, procs, tmp_path, context_until):
    """Feed one impact, the context streams after it; return the report's values."""
    monitor = NodeProcess(tmp_path, 'impact_monitor')
    procs.append(monitor)
    q = topics.MEASUREMENT_QOS
    node = graph.node
    pubs = {'force': node.create_publisher(WrenchStamped, names.CONTACT_WRENCH, q),
            'accel': node.create_publisher(AccelStamped, names.HEAD_ACCEL, q),
            'twist': node.create_publisher(TwistStamped, names.TIP_TWIST, q),
            'motor': node.create_publisher(JointState, names.MOTOR_STATE, q),
            'state': node.create_publisher(DiagnosticArray, names.LINKAGE_STATE, q)}
    reports = graph.collect(DiagnosticArray, names.IMPACT_REPORT, topics.REPORT_QOS,
                            lambda m: [parse_status(s) for s in m.status])
    assert graph.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values())
                            and graph.subscribed(names.IMPACT_REPORT)), monitor.output()

    def contact(k0, k1):
        for k in range(k0, k1):
            t = T0 + k / RATE
            f = WrenchStamped()
            f.header.stamp = convert.stamp(t)
            f.wrench.force.y = force_at(t)
            a = AccelStamped()
            a.header.stamp = convert.stamp(t)
            a.accel.linear.y = 50.0 * G * force_at(t) / 1000.0
            pubs['force'].publish(f)
            pubs['accel'].publish(a)
            if k % 200 == 0:
                graph.spin_for(0.0)

    # The contact streams first, to 1.15 s: the impact (1.05-1.06 s) closes in the detector
    # before any context sample has come, and the contact streams are still within the
    # bound (max_delay, 0.2 s) of its end.
    split = int(round(0.15 * RATE)) + 1
    contact(0, split)
    # Then the context streams, late, in a random order across the three topics.
    rng = random.Random(7)
    queues = {name: [] for name in ('twist', 'motor', 'state')}
    for k in range(int(round(0.4 * COARSE)) + 1):
        t = T0 + k / COARSE
        streams = ('twist', 'motor') if t > context_until else ('twist', 'motor', 'state')
        for name, msg in messages(t, context_at(t), streams):
            queues[name].append(msg)
    while any(queues.values()):
        name = rng.choice([k for k, v in queues.items() if v])
        pubs[name].publish(queues[name].pop(0))
    # The rest of the contact streams, to 1.4 s: past the bound after the impact.
    contact(split, int(round(0.4 * RATE)) + 1)
    assert graph.spin_until(lambda: reports, timeout=60.0), monitor.output()
    [[report]] = reports
    return report


def expected_context(start):
    """Return the context held at ``start``: the last context stamp at or before it."""
    k = math.floor(round((start - T0) * COARSE, 6))
    return context_at(T0 + k / COARSE)


def first_contact_stamp():
    k = 0
    while force_at(T0 + k / RATE) <= FORCE_ON:
        k += 1
    return stamp_of(T0 + k / RATE)


def test_the_context_is_held_at_the_impact_start_whatever_comes_first(graph, procs,
                                                                      tmp_path):
    report = run_monitor(graph, procs, tmp_path, context_until=math.inf)
    start = first_contact_stamp()
    assert report['start_s'] == start
    want = expected_context(start)
    # Stamps are nanoseconds and values pass through float64 and repr: equal exactly.
    for key in ('impact_speed_mps', 'preload_m', 'threshold_nm', 'payload_kg'):
        assert report[key] == pytest.approx(want[key], rel=0, abs=0), key
    assert report['locked'] is want['locked']
    assert 'context' not in report['problems'], report['problems']
    # Not the last sample that arrived, nor one after the start.
    assert report['preload_m'] != context_at(T0 + 0.4)['preload_m']


def test_a_context_stream_that_stopped_is_said_in_the_report(graph, procs, tmp_path):
    # linkage/state stops at 1.03 s, before the impact: the report waits for it no longer
    # than the contact streams' bound past the impact, then says so, at least WARN.
    report = run_monitor(graph, procs, tmp_path, context_until=1.03)
    start = first_contact_stamp()
    held = context_at(T0 + round(0.03 * COARSE) / COARSE)
    assert report['threshold_nm'] == held['threshold_nm']
    assert report['preload_m'] == expected_context(start)['preload_m']
    assert 'context: /linkage/state has no sample at or after the impact start' in \
        report['problems'], report['problems']
    assert report['level'] >= 1
