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

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
import pytest
from safe_linkage import names
from safe_linkage.core.impact import simulate
from safe_linkage.core.scenario import load_scenario
from safe_linkage.nodes import topics
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger
from support import NodeProcess
from support.graph import RESEND
from support.newton import distal_loads
from support.tolerances import LIVE_GRID
from trajectory_msgs.msg import JointTrajectory

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

K_STRUCT = 7.4e4   # N·m/rad, the closed linkage's structural stiffness (model.md)
D_LINK = 1.0       # N·m·s/rad, the linkage damping (model.md)
OK, WARN, ERROR = 0, 1, 2
G = 9.80665        # m/s², the scenarios' gravity


def plan_of(msg):
    """Return ``(stamp [s], [(t, theta, theta', theta'')])`` of a motion/plan message."""
    t0 = stamp_s(msg.header)
    return t0, [(t0 + p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec,
                 p.positions[0], p.velocities[0], p.accelerations[0]) for p in msg.points]


def rule_requirement(scenario, points, margin=1.2, floor=0.5):
    """
    Return the preload [m] the controller's rule asks for at each plan point.

    The rule (docs/ros2.md, preload_controller): threshold = max(margin x torque, floor)
    over the torque the closed linkage carries, converted by equations (1)-(2) with the
    axial pull taken off: x_so = (threshold / r + pull) / K_s; the torque and the pull from
    Newton's law on the distal link's mass elements (test_preload's distal_loads). Between
    plan points 10 ms apart a requirement near its peak rises above both neighbours: the
    rule adds the parabola's overshoot, at most |second difference| / 8.
    """
    arm, link = scenario.arm, scenario.linkage
    g = G if arm.plane == 'vertical' else 0.0
    req = []
    for _, theta, rate, accel in points:
        torque, pull = distal_loads(arm, theta, rate, accel, 0.0, g)
        threshold = max(margin * abs(torque), floor)
        req.append(max(threshold / link.radius + pull, 0.0) / link.spring_stiffness)
    bend = [0.0] + [max(0.0, -(req[k + 1] - 2 * req[k] + req[k - 1])) / 8.0
                    if abs(points[k + 1][0] - points[k - 1][0] - 0.02) < 1e-6 else 0.0
                    for k in range(1, len(req) - 1)] + [0.0]
    return [r + b for r, b in zip(req, bend)]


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


#: How the controller's ERROR findings begin (core/preload/); every other finding it lists
#: is a WARN. Its status lists every finding above OK, the worst first, joined by '; '.
ERROR_FINDINGS = ('linkage open out of contact', 'refused:', 'the motion is under way but',
                  'the loads need x_so')


def level_of(message):
    """Return the level a controller status with these findings must have."""
    reasons = message.split('; ')
    return ERROR if any(r.startswith(ERROR_FINDINGS) for r in reasons) else WARN


def start(procs, tmp_path, executable, *params, remaps=()):
    proc = NodeProcess(tmp_path, executable, *params, remaps=remaps)
    procs.append(proc)
    return proc


class Listener:
    """What the suite publishes, as this process received it, stamped."""

    def __init__(self, graph):
        q = topics.MEASUREMENT_QOS
        self.joints = graph.collect(JointState, names.JOINT_STATES, q, lambda m: (
            stamp_s(m.header), m.position[0], m.position[1], m.velocity[0], m.velocity[1],
            m.effort[1]))
        self.contacts = graph.collect(WrenchStamped, names.CONTACT_WRENCH, q, lambda m: (
            stamp_s(m.header), m.wrench.force.y))
        self.diagnostics = graph.collect(DiagnosticArray, names.DIAGNOSTICS,
                                         topics.COMMAND_QOS, lambda m: m)
        self.graph = graph

    def statuses(self, name):
        return [s for s in (status_of(m, name) for m in self.diagnostics) if s]

    def last(self, name):
        got = self.statuses(name)
        return got[-1] if got else None

    def first_contacts(self, apart=1.0):
        """
        Return the stamps where a cycle's contact begins.

        The force rising from zero, later contacts within ``apart`` [s] (the distal link
        swinging back into the head within the release) left out.
        """
        out, before = [], 0.0
        for t, f in sorted(self.contacts):
            if f > 0.0 and before <= 0.0 and (not out or t > out[-1] + apart):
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
    ready = graph.collect(DiagnosticStatus, names.CONTROLLER_READY, topics.STATE_QOS,
                          lambda m: (m.level[0], m.message,
                                     {kv.key: kv.value for kv in m.values}))
    plans = graph.collect(JointTrajectory, names.MOTION_PLAN, topics.STATE_QOS, plan_of)
    scenario = ['arm.payload:=4.0']
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'payload_mass:=4.0',
          *scenario)
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', 'motion.rest_time:=0.5',
          *scenario)
    # At rest the controller brings the preload down to the floor (0.5 N·m: 0.41 mm).
    floor = 0.5 / (0.028 * 44000.0)
    wait_ok(graph, listen, 'preload_controller')
    motor = graph.collect(Float64, names.MOTOR_POSITION, topics.MEASUREMENT_QOS,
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
    # The controller's reason names the preload the motion needs at a time of the plan and
    # the motor's time: that preload is the rule's at that point of the plan it was
    # answering (its plan_stamp), computed here from Newton's law (0.005 mm: the message's
    # rounding; the quadrature of distal_loads adds 1e-6 relative).
    heavy = load_scenario('reference_arm').with_overrides({'arm.payload': 4.0})
    by_stamp = {round(stamp, 6): points for stamp, points in plans}
    waiting = [(m, v) for level, m, v in ready if level == WARN and 'the motor needs' in m]
    assert waiting, ready
    checked, peak = 0, 0.0
    for message, values in waiting:
        found = re.search(r'needs x_so = ([\d.]+) mm at t = ([\d.]+) s', message)
        points = by_stamp.get(round(float(values['plan_stamp']), 6))
        if points is None:   # a plan sent before this process subscribed
            continue
        need = rule_requirement(heavy, points)
        k = min(range(len(points)), key=lambda i: abs(points[i][0] - float(found.group(2))))
        assert abs(points[k][0] - float(found.group(2))) < 1e-3, (message, points[k])
        mm = 1e3 * need[k]
        assert float(found.group(1)) == pytest.approx(mm, abs=0.005 + 1e-6 * mm), message
        checked += 1
        peak = max(peak, max(need))
    assert checked, (waiting, sorted(by_stamp))
    print(f'{checked} waiting reasons checked; the plan needs at most x_so = '
          f'{1e3 * peak:.2f} mm')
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


@pytest.mark.parametrize('declared', [0.0, 2.0])
def test_wrong_payload_is_found_and_the_linkage_stays_closed(tmp_path, graph, procs, declared):
    """
    The arm carries 1 kg; the controller is told less (0) or more (2 kg), arm/payload hidden.

    With only its declared value and its estimate, the controller must find the truth: the
    estimate within 10 % of 1 kg, WARN naming both values before the first approach, and
    the linkage closed in every approach (planned for the largest: the estimate or the
    declared value).
    """
    truth = 1.0
    listen = Listener(graph)
    estimates = graph.collect(Float64, '/preload_controller/estimated_payload',
                              topics.STATE_QOS, lambda m: m.data)
    scenario = ['arm.plane:=vertical']
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true',
          f'payload_mass:={declared}', *scenario,
          remaps=['arm/payload:=hidden/arm_payload'])
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', 'motion.rest_time:=1.0',
          f'arm.payload:={truth}', *scenario)
    contacts = []
    for cycle in range(2):
        assert graph.spin_until(lambda: graph.call(
            Trigger, '/arm_sim/start_impact', Trigger.Request()).success, timeout=60.0)
        assert graph.spin_until(lambda: len(listen.first_contacts()) > cycle, timeout=120.0), \
            procs[-1].output()
        contacts = listen.first_contacts()
        assert graph.spin_until(lambda: listen.joints[-1][0] > contacts[cycle] + 0.01)
    disagree = [(stamp_s(m.header), status_of(m, 'preload_controller'))
                for m in listen.diagnostics if status_of(m, 'preload_controller')
                and 'payload sources disagree' in status_of(m, 'preload_controller')[1]]
    assert disagree, listen.statuses('preload_controller')[-5:]
    warned_at, (level, message, _) = disagree[0]
    # WARN, or ERROR when the linkage opened before the estimate settled (the message then
    # lists that first and the disagreement after it): the level its findings give, and an
    # ERROR only with a received sample that shows the linkage open before it.
    assert level == level_of(message), message
    if level == ERROR:
        assert message.startswith('linkage open out of contact'), message
        assert open_before(listen.joints, 0.0, warned_at), f'ERROR with no open sample: {message}'
    assert f'declared {declared:.3f} kg' in message and re.search(
        r'estimate (0\.9|1\.0)\d* kg', message), message
    alarms = [stamp_s(m.header) for m in listen.diagnostics
              if (status_of(m, 'preload_controller') or (0,))[0] != OK]
    for k, contact in enumerate(contacts):
        approach = contact - 1.1   # accel_time 0.5 s + cruise_time 0.6 s
        gap = coverage(listen.joints, approach, contact - 0.01)
        assert gap < 2e-3 + 1e-6, f'approach {k}: joint_states lost, gap {gap:.4f} s'
        opened = open_before(listen.joints, approach, contact - 1e-4)
        # Closed in every approach after the estimate settled; an approach before it may
        # open only with the suite already at WARN or ERROR.
        if approach > warned_at:
            assert not opened, f'approach {k}: {len(opened)} open samples, first {opened[0]}'
        elif opened:
            assert any(t < opened[0][0] for t in alarms), f'approach {k} opened while OK'
    error = abs(estimates[-1] - truth) / truth
    print(f'declared {declared} kg: estimate {estimates[-1]:.4f} kg (error {100 * error:.2f} '
          f'%), WARN at t = {warned_at:.3f} s sim, first approach at '
          f'{contacts[0] - 1.1:.3f} s')
    assert error < 0.10
    last = listen.last('preload_controller')
    assert float(last[2]['payload_planned_kg']) >= max(declared, 0.9 * truth)


def test_lock_during_an_impact_waits_until_the_linkage_has_closed(tmp_path, graph, procs):
    """linkage/lock while the impact has opened the linkage: deferred, no force above free."""
    listen = Listener(graph)
    locked = graph.collect(Bool, names.LINKAGE_LOCKED, topics.STATE_QOS, lambda m: m.data)
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', 'linkage.locked:=false')
    assert graph.spin_until(lambda: listen.joints and locked)
    answer = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert answer.success, answer.message
    assert graph.spin_until(lambda: any(
        is_open(j[5], j[2], j[4]) and abs(j[2]) > 0.01 for j in listen.joints[-50:]),
        timeout=120.0)
    answer = graph.call(SetBool, '/linkage/lock', SetBool.Request(data=True),
                        resend=RESEND)
    assert answer.success and 'deferred' in answer.message, answer.message
    assert 'beta' in answer.message
    assert graph.spin_until(lambda: locked[-1] is True, timeout=60.0)
    contact = listen.first_contacts()[0]
    assert graph.spin_until(lambda: listen.joints[-1][0] > contact + 1.0)
    free = simulate(load_scenario('reference_arm').with_overrides(
        {'linkage.locked': False})).summary.peak_force_n
    peak = max(f for _, f in listen.contacts)
    # Live against offline: LIVE_GRID (the 20 kHz grid reads a peak low, never high; the
    # approach's leftovers at contact add below 1e-5).
    assert peak <= free * (1 + LIVE_GRID), \
        f'contact force {peak:.1f} N above the free peak {free:.1f} N'
    # Locked once closed: from then on the samples are the structural spring's.
    print(f'lock mid-impact: peak contact force {peak:.1f} N, free impact {free:.1f} N')


def test_manual_threshold_below_the_load_warns(tmp_path, graph, procs):
    """Manual 1 N·m with 1 kg in the vertical plane: WARN naming margin x load."""
    listen = Listener(graph)
    scenario = ['arm.plane:=vertical', 'arm.payload:=1.0']
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'mode:=manual',
          'manual_threshold:=1.0', 'payload_mass:=1.0', *scenario)
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', *scenario)
    assert graph.spin_until(lambda: any('manual threshold' in s[1] for s in
                                        listen.statuses('preload_controller')))
    level, message, _ = next(s for s in listen.statuses('preload_controller')
                             if 'manual threshold' in s[1])
    # The manual threshold below margin x load is a WARN; the status is ERROR only if it
    # also lists the linkage open (it may have opened already).
    assert level == level_of(message), message
    load = float(re.search(r'x ([\d.]+) N·m =', message).group(1))
    # The static load at the start pose from Newton's law (test_preload's distal_loads).
    from safe_linkage.core.motion import MotionSettings
    arm = load_scenario('reference_arm').with_overrides({'arm.payload': 1.0}).arm
    theta0 = MotionSettings().start_angle(arm.l1 + arm.l2)
    want = abs(distal_loads(arm, theta0, 0.0, 0.0, 0.0, G)[0])
    # 1e-3 N·m: the message's rounding.
    assert load == pytest.approx(want, abs=1e-3)
    # Held this low (1 N·m under a load above it) the linkage opens at rest too: ERROR,
    # naming the open linkage, with the manual finding beside it.
    assert want > 1.0
    assert graph.spin_until(lambda: any(
        s[0] == ERROR and 'linkage open out of contact' in s[1] and 'manual threshold' in s[1]
        for s in listen.statuses('preload_controller'))), \
        listen.statuses('preload_controller')[-3:]


def test_controller_killed_arm_holds_at_rest_then_recovers(tmp_path, graph, procs):
    """SIGKILL of the controller: arm_sim ERROR and at rest; a new controller: it runs."""
    listen = Listener(graph)
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true')
    controller = procs[-1]
    start(procs, tmp_path, 'arm_sim', 'setpoint_timeout:=0.5')
    wait_ok(graph, listen, 'arm_sim')
    # Mid-run: once arm_sim has had setpoints and the arm has moved.
    assert graph.spin_until(lambda: math.isfinite(float(
        listen.last('arm_sim')[2]['setpoint_age_s'])))
    assert graph.spin_until(lambda: any(j[3] != 0.0 for j in listen.joints[-20:]))
    controller.stop(signal.SIGKILL)
    assert graph.spin_until(lambda: (listen.last('arm_sim') or (0,))[0] == ERROR), \
        (listen.last('arm_sim'), procs[-1].output()[-2000:])
    level, message, _ = listen.last('arm_sim')
    assert 'no tensor_motor/setpoint' in message and 'held at rest' in message

    # At rest by the end of the cycle (at most 4.1 s of sim time), and it stays there.
    def held():
        return [stamp_s(m.header) for m in listen.diagnostics
                if (status_of(m, 'arm_sim') or (0, '', {}))[2].get('phase') == 'rest'
                and status_of(m, 'arm_sim')[0] == ERROR]

    assert graph.spin_until(held, timeout=60.0)
    t_rest = held()[0]   # arm_sim stamps its diagnostics with the simulated time
    assert graph.spin_until(lambda: listen.joints[-1][0] > t_rest + 2.0)
    # 1e-9 rad/s: the rounding of the base drive's equation holding the start pose.
    moving = [j for j in listen.joints if j[0] > t_rest and abs(j[3]) > 1e-9]
    assert not moving, f'moving while held: {moving[0]}'
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true')
    wait_ok(graph, listen, 'arm_sim')
    t_ok = listen.joints[-1][0]
    assert graph.spin_until(lambda: any(j[3] != 0.0 for j in listen.joints
                                        if j[0] > t_ok), timeout=60.0)


def test_every_node_runs_with_use_sim_time(tmp_path, graph, procs):
    """use_sim_time:=true on every node: the clock runs, the controller acts, an impact."""
    listen = Listener(graph)
    reports = graph.collect(DiagnosticArray, names.IMPACT_REPORT, topics.REPORT_QOS,
                            lambda m: m)
    setpoints = graph.collect(Float64, names.MOTOR_SETPOINT, topics.COMMAND_QOS,
                              lambda m: m.data)
    sim_time = 'use_sim_time:=true'
    start(procs, tmp_path, 'impact_monitor', sim_time)
    start(procs, tmp_path, 'preload_controller', sim_time)
    start(procs, tmp_path, 'bag_recorder', sim_time, f'bag_path:={tmp_path / "bag"}')
    start(procs, tmp_path, 'arm_sim', sim_time)
    assert graph.spin_until(lambda: reports and setpoints, timeout=120.0), \
        [p.output()[-500:] for p in procs]
    assert graph.spin_until(lambda: graph.has_nodes('impact_monitor', 'preload_controller',
                                                    'bag_recorder', 'arm_sim'))

    def stamps():
        return [stamp_s(m.header) for m in listen.diagnostics
                if status_of(m, 'preload_controller')]

    # Its diagnostics are stamped on the simulated clock, which runs.
    assert graph.spin_until(lambda: stamps() and max(stamps()) > 0.0), stamps()
    for p in procs:
        assert p.stop(signal.SIGINT) == 0, p.output()
        assert 'Traceback' not in p.output()
