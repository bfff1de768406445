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
The preload controller's safety functions on a real graph, every node its own process.

``arm_sim``, ``preload_controller`` (and ``impact_monitor``) run as their console scripts;
this process listens, calls services and sends signals, as a user's tools would. Whether
the linkage is open is read from each ``joint_states`` sample alone: a closed linkage is the
structural spring, so its effort is ``k beta + D beta'`` (k = 7.4e4 N·m/rad, D = 1 N·m·s/rad,
the model's published values); an open one carries the far softer preloaded-spring torque.
No figure here comes from the node under test.
"""

import math
import re
import signal

import pytest

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402, I100
from graph_support import BIN, Graph, NodeProcess  # noqa: E402
from safe_linkage.core.impact import simulate  # noqa: E402
from safe_linkage.core.scenario import load_scenario  # noqa: E402
from safe_linkage.nodes import topics  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool, Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402, I100

pytestmark = pytest.mark.slow

K_STRUCT = 7.4e4   # N·m/rad, the closed linkage's structural stiffness (model.md)
D_LINK = 1.0       # N·m·s/rad, the linkage damping (model.md)
OK, WARN, ERROR = 0, 1, 2


class Process(NodeProcess):
    """A node's console script with remappings too."""

    def __init__(self, tmp_path, executable, *params, remaps=()):
        super().__init__(tmp_path, executable, *params)
        if remaps:
            self.stop(signal.SIGKILL)
            self.log = open(self.log_path, 'w')
            args = [str(BIN / executable), '--ros-args']
            for r in remaps:
                args += ['-r', r]
            for p in params:
                args += ['-p', p]
            import subprocess
            self.proc = subprocess.Popen(args, cwd=tmp_path, stdout=self.log,
                                         stderr=subprocess.STDOUT)


def is_open(effort, beta, beta_rate):
    """Whether one sample shows the linkage open: its torque is not the structural spring's."""
    spring = K_STRUCT * beta + D_LINK * beta_rate
    # 1e-6 relative (plus 1e-9 N·m): rounding of the simulator's own sum; an opening of even
    # 1e-6 rad past the kink changes the torque by ~0.07 N·m on a few N·m.
    return abs(spring - effort) > 1e-6 * abs(spring) + 1e-9


def stamp_s(header):
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def status_of(msg, name):
    for s in msg.status:
        if s.name == name:
            values = {kv.key: kv.value for kv in s.values}
            return (s.level[0] if isinstance(s.level, bytes) else s.level, s.message, values)
    return None


@pytest.fixture
def graph():
    g = Graph('controller_test')
    yield g
    g.close()


@pytest.fixture
def procs():
    started = []
    yield started
    for p in reversed(started):
        p.stop(signal.SIGINT)


def start(procs, tmp_path, executable, *params, remaps=()):
    proc = Process(tmp_path, executable, *params, remaps=remaps)
    procs.append(proc)
    return proc


class Listener:
    """What the suite publishes, as this process received it, stamped."""

    def __init__(self, graph):
        q = topics.MEASUREMENT_QOS
        self.joints = graph.collect(JointState, topics.JOINT_STATES, q, lambda m: (
            stamp_s(m.header), m.position[0], m.position[1], m.velocity[0], m.velocity[1],
            m.effort[1]))
        self.contacts = graph.collect(WrenchStamped, topics.CONTACT_WRENCH, q, lambda m: (
            stamp_s(m.header), m.wrench.force.y))
        self.diagnostics = graph.collect(DiagnosticArray, topics.DIAGNOSTICS,
                                         topics.COMMAND_QOS, lambda m: m)
        self.graph = graph

    def statuses(self, name):
        return [s for s in (status_of(m, name) for m in self.diagnostics) if s]

    def last(self, name):
        got = self.statuses(name)
        return got[-1] if got else None

    def first_contacts(self):
        """Return the stamps where the contact force rises from zero."""
        out, before = [], 0.0
        for t, f in sorted(self.contacts):
            if f > 0.0 and before <= 0.0:
                out.append(t)
            before = f
        return out


def open_before(joints, t_from, t_to):
    """Return the samples in [t_from, t_to) that show the linkage open."""
    return [j for j in joints if t_from <= j[0] < t_to and is_open(j[5], j[2], j[4])]


def coverage(joints, t_from, t_to, period=2e-3):
    """Return the largest gap between received samples in [t_from, t_to] [s]."""
    stamps = sorted(j[0] for j in joints if t_from <= j[0] <= t_to)
    if len(stamps) < 2:
        return math.inf
    return max(b - a for a, b in zip(stamps, stamps[1:]))


def wait_ok(graph, listen, name, timeout=60.0):
    assert graph.spin_until(lambda: (listen.last(name) or (None,))[0] == OK, timeout), \
        listen.last(name)


def test_heavy_payload_from_the_floor_waits_for_the_preload(tmp_path, graph, procs):
    """
    4 kg started with ~/start_impact after 0.5 s rest from the floor preload: it waits.

    The motor needs about 1.3 s from the floor (0.4 mm) to the 11 mm the approach needs
    and the rest gives 0.5 s: the interlock holds the arm at rest until the preload is in
    place, and the linkage stays closed up to the contact.
    """
    listen = Listener(graph)
    ready = graph.collect(DiagnosticStatus, topics.CONTROLLER_READY, topics.STATE_QOS,
                          lambda m: (m.level[0], m.message))
    scenario = ['arm.payload:=4.0']
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'payload_mass:=4.0',
          *scenario)
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', 'motion.rest_time:=0.5',
          *scenario)
    # At rest the controller brings the preload down to the floor (0.5 N·m: 0.41 mm).
    floor = 0.5 / (0.028 * 44000.0)
    wait_ok(graph, listen, 'preload_controller')
    motor = graph.collect(Float64, topics.MOTOR_POSITION, topics.MEASUREMENT_QOS,
                          lambda m: m.data)
    assert graph.spin_until(lambda: motor and abs(motor[-1] - floor) < 1e-6), motor[-1:]
    answer = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert answer.success, answer.message
    assert graph.spin_until(lambda: listen.first_contacts(), timeout=120.0), \
        procs[-1].output()
    contact = listen.first_contacts()[0]
    graph.spin_until(lambda: listen.joints and listen.joints[-1][0] > contact)
    held = [s for s in listen.statuses('arm_sim') if 'holding at rest' in s[1]]
    assert held, 'arm_sim never held the approach'
    assert all(s[2]['phase'] == 'rest' for s in held)
    # The controller's reason names the preload the motion needs and the motor's time.
    waiting = [m for level, m in ready if level == WARN]
    needs = [float(re.search(r'needs x_so = ([\d.]+) mm', m).group(1)) for m in waiting
             if 'the motor needs' in m]
    # min_preload's figure for this payload and motion is 10.95 mm at its peak; the binding
    # requirement named may be just before the peak.
    assert needs and max(needs) > 10.0, ready
    # Started 0.5 s before a 1.1 s approach; held at least one more rest (0.5 s).
    start_t = min(j[0] for j in listen.joints)
    assert contact - start_t > 0.5 + 1.1 + 0.5 - 0.05
    gap = coverage(listen.joints, contact - 1.1, contact - 0.01)
    assert gap < 2e-3 + 1e-6, f'joint_states samples lost before contact: gap {gap:.4f} s'
    opened = open_before(listen.joints, start_t, contact - 1e-4)
    assert not opened, f'{len(opened)} open samples before contact, first {opened[0]}'


def test_a_payload_the_spring_cannot_hold_is_refused(tmp_path, graph, procs):
    """30 kg needs 65 mm in the approach, beyond the 60 mm of the spring: ERROR, no motion."""
    listen = Listener(graph)
    scenario = ['arm.payload:=30.0']
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'payload_mass:=30.0',
          *scenario)
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', *scenario)
    wait_ok(graph, listen, 'preload_controller')
    answer = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert answer.success, answer.message
    assert graph.spin_until(lambda: (listen.last('preload_controller') or (0,))[0] == ERROR)
    level, message, values = listen.last('preload_controller')
    assert 'x_so = 65.' in message and '60.00 mm' in message, message
    assert values['ready'] == 'ERROR'
    # Refused, with the reason, while the arm stays at rest.
    assert graph.spin_until(lambda: 'refused' in graph.call(
        Trigger, '/arm_sim/start_impact', Trigger.Request()).message, timeout=10.0)
    answer = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert not answer.success and 'x_so = 65.' in answer.message, answer.message
    t0 = listen.joints[-1][0]
    assert graph.spin_until(lambda: listen.joints[-1][0] > t0 + 2.0)
    moving = [j for j in listen.joints if j[3] != 0.0]
    assert not moving, f'the arm moved: {moving[0]}'
    assert listen.last('arm_sim')[0] == ERROR
