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
The node suite on a real, isolated rclpy graph, each node in its own process.

``arm_sim``, ``preload_controller`` and ``impact_monitor`` run as their console scripts (what
``ros2 run`` starts), on this session's domain; this process only listens, calls services
and sets parameters, as a user's tools would. The expectations come from the offline core
(``simulate()``) and from the measured topics themselves, never from the node under test.
"""

import math
import signal

import pytest

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402, I100
from graph_support import Graph, NodeProcess  # noqa: E402
from safe_linkage.core.impact import simulate  # noqa: E402
from safe_linkage.core.scenario import load_scenario  # noqa: E402
from safe_linkage.nodes import topics  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool, Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402, I100

pytestmark = pytest.mark.slow


def report_values(msg):
    """Return the first status of an impact report as ``{key: float or str}``."""
    out = {}
    for kv in msg.status[0].values:
        try:
            out[kv.key] = float(kv.value)
        except ValueError:
            out[kv.key] = kv.value
    out['level'] = msg.status[0].level
    return out


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


@pytest.fixture
def graph():
    g = Graph('suite_test')
    yield g
    g.close()


@pytest.fixture
def procs():
    started = []
    yield started
    for p in reversed(started):
        p.stop(signal.SIGINT)


def start(procs, tmp_path, executable, *params):
    proc = NodeProcess(tmp_path, executable, *params)
    procs.append(proc)
    return proc


def test_reference_arm_impact_monitored_equals_offline(tmp_path, graph, procs):
    """The locked reference arm at its impact speed: the monitor's figures = simulate()."""
    reports = graph.collect(DiagnosticArray, topics.IMPACT_REPORT, topics.REPORT_QOS,
                            report_values)
    start(procs, tmp_path, 'impact_monitor', 'use_sim_time:=true')
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true')
    assert graph.spin_until(lambda: graph.has_nodes('impact_monitor', 'preload_controller'))
    start(procs, tmp_path, 'arm_sim', 'linkage.locked:=true')
    assert graph.spin_until(lambda: reports, timeout=120.0), procs[-1].output()
    live = reports[0]
    offline = simulate(load_scenario('reference_arm').with_overrides(
        {'linkage.locked': True})).summary
    # 1 %: the bound for live vs offline; the two differ by the live sampling
    # (20 kHz grid from the dense output) and the release instant (bisected), ~0.01 %.
    assert live['hic36'] == pytest.approx(offline.hic36, rel=0.01)
    assert live['peak_force_n'] == pytest.approx(offline.peak_force_n, rel=0.01)
    assert live['peak_accel_mps2'] == pytest.approx(offline.peak_accel_mps2, rel=0.01)
    assert live['impact_speed_mps'] == pytest.approx(2.0, rel=0.01)
    assert live['locked'] in ('True', 'true', 1.0)
    # HIC36 of the locked reference arm is above the paper's limit of 10: WARN, not OK.
    assert live['level'] != DiagnosticStatus.OK
    for p in procs:
        assert p.stop(signal.SIGINT) == 0
        assert 'Traceback' not in p.output()


def test_controller_holds_the_payload_and_the_linkage_opens_at_impact(tmp_path, graph, procs):
    """
    1 kg payload in the vertical plane, accelerating approach, free linkage, controller on.

    Out of contact the threshold the simulator reports stays at or above margin times the
    torque the closed linkage actually carries (its joint_states effort: gravity, payload
    and inertia, as the simulator computes them); the linkage stays closed until the first
    contact and opens in the impact.
    """
    margin = 1.2
    q = topics.MEASUREMENT_QOS
    joints = graph.collect(JointState, topics.JOINT_STATES, q, lambda m: (
        stamp_ns(m.header), m.position[1], m.effort[1]))
    thresholds = graph.collect(Float64, topics.LINKAGE_THRESHOLD, q, lambda m: m.data)
    forces = graph.collect(WrenchStamped, topics.CONTACT_WRENCH, q, lambda m: (
        stamp_ns(m.header), m.wrench.force.y))
    reports = graph.collect(DiagnosticArray, topics.IMPACT_REPORT, topics.REPORT_QOS,
                            report_values)
    scenario = ['arm.payload:=1.0', 'arm.plane:=vertical']
    start(procs, tmp_path, 'impact_monitor', 'use_sim_time:=true')
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'payload_mass:=1.0',
          f'margin:={margin}', *scenario)
    assert graph.spin_until(lambda: graph.has_nodes('impact_monitor', 'preload_controller'))
    start(procs, tmp_path, 'arm_sim', 'linkage.locked:=false', 'motion.rest_time:=1.0',
          *scenario)
    assert graph.spin_until(lambda: reports, timeout=120.0), procs[-1].output()
    graph.spin_for(0.5)
    first_contact = min(t for t, f in forces if f > 0.0)
    # The simulator publishes linkage/threshold on its coarse grid (every 40th sample of the
    # 20 kHz one, 500 Hz): pair each with the joint state of that sample, in order.
    coarse = [j for j in joints if round(j[0] / 50_000) % 40 == 0]
    assert len(thresholds) >= len([j for j in coarse if j[0] <= first_contact])
    before = [(j, th) for j, th in zip(coarse, thresholds) if j[0] < first_contact]
    assert len(before) > 500   # 1 s rest + 1.1 s approach at 500 Hz
    worst = min(th / (margin * abs(j[2])) for j, th in before if abs(j[2]) > 1e-6)
    assert worst >= 1.0, f'threshold fell to {worst:.3f} x margin x load out of contact'
    # Closed until the first contact: the rotation is the structural spring's, below the
    # threshold's kink beta_0 = T_i / k (7.4e4 N m/rad), so far under a milliradian.
    k = load_scenario('reference_arm').linkage.structural_stiffness
    assert max(abs(j[1]) for j, _ in before) < max(th for _, th in before) / k
    assert all(abs(j[1]) < th / k for j, th in before)
    # The controller did its work: the threshold it set in the approach is far below the
    # one the simulator starts with (x_so = 10 mm), yet the linkage held.
    start_threshold = before[0][1]
    approach = [th for j, th in before if j[0] > first_contact - 600_000_000]
    assert max(approach) < 0.5 * start_threshold
    # It opens at the impact: well past its kink within the first contact.
    during = [abs(b) for t, b, _ in joints if first_contact <= t < first_contact + 50_000_000]
    assert max(during) > 0.05
    report = reports[0]
    assert report['locked'] in ('False', 'false', 0.0)
    assert report['payload_kg'] == pytest.approx(1.0)
