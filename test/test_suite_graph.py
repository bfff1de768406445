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
import subprocess

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
import pytest
from safe_linkage import names
from safe_linkage.core.impact import simulate
from safe_linkage.core.linkage import linkage_load
from safe_linkage.core.motion import MotionSettings
from safe_linkage.core.scenario import load_scenario
from safe_linkage.nodes import topics
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger
from support import BIN, NodeProcess, strict_json, TIMEOUT
from support.graph import RESEND
from support.newton import distal_loads
from support.streams import describe_gaps, grid_gaps, pair_by_stamp, stream_holes
from support.tolerances import LIVE_GRID

pytestmark = [pytest.mark.slow, pytest.mark.e2e]


#: The impact monitor's documented default limits (docs/ros2.md): HIC36 and peak force [N]
#: above which an impact is WARN, ERROR.
HIC36_WARN, HIC36_ERROR, FORCE_WARN, FORCE_ERROR = 10.0, 100.0, 500.0, 1000.0


def expected_level(hic36, peak_force_n):
    """Return the level the monitor's rule gives an impact measured without problems."""
    if hic36 > HIC36_ERROR or peak_force_n > FORCE_ERROR:
        return DiagnosticStatus.ERROR
    if hic36 > HIC36_WARN or peak_force_n > FORCE_WARN:
        return DiagnosticStatus.WARN
    return DiagnosticStatus.OK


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


def start(procs, tmp_path, executable, *params):
    proc = NodeProcess(tmp_path, executable, *params)
    procs.append(proc)
    return proc


def test_reference_arm_impact_monitored_equals_offline(tmp_path, graph, procs):
    """The locked reference arm at its impact speed: the monitor's figures = simulate()."""
    reports = graph.collect(DiagnosticArray, names.IMPACT_REPORT, topics.REPORT_QOS,
                            report_values)
    # The figures, not the latency, are compared: the monitor waits up to 2 s (stamp time)
    # for the later stream, not its default 0.2 s. On a busy machine a reliable stream can
    # fall that far behind the other (a lost sample is sent again at the writer's next
    # heartbeat); the monitor then closes the impact as truncated, saying "contact force
    # stopped" (seen twice beside other test runs: a peak force of 400 N read before the
    # peak).
    start(procs, tmp_path, 'impact_monitor', 'use_sim_time:=true', 'max_delay:=2.0')
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true')
    assert graph.spin_until(lambda: graph.has_nodes('impact_monitor', 'preload_controller'))
    # The simulation starts once the monitor takes the contact streams (discovery can take
    # longer than the 1.6 s to the first contact on a busy machine).
    # At half of real time: the figures are on simulated time, and a busy machine's monitor
    # then keeps up with the 20 kHz contact streams (one that falls behind says so, and the
    # check below fails naming it).
    start(procs, tmp_path, 'arm_sim', 'linkage.locked:=true',
          'start_after_subscribers:=impact_monitor', 'real_time_factor:=0.5')
    assert graph.spin_until(lambda: reports, timeout=120.0), procs[-1].output()
    live = reports[0]
    # What the monitor measured is complete (else it says what it missed, and its figures
    # are not the impact's): checked before they are compared.
    assert (live['force_missing'], live['accel_missing'], live['problems']) == (0.0, 0.0, ''), \
        live
    offline = simulate(load_scenario('reference_arm').with_overrides(
        {'linkage.locked': True})).summary
    # The two differ by the live sampling (20 kHz grid from the dense output) and the
    # release instant (bisected): LIVE_GRID.
    print(f'live against offline: HIC36 {live["hic36"] / offline.hic36 - 1:.2e}, peak force '
          f'{live["peak_force_n"] / offline.peak_force_n - 1:.2e}, peak accel '
          f'{live["peak_accel_mps2"] / offline.peak_accel_mps2 - 1:.2e}, speed '
          f'{live["impact_speed_mps"] / 2.0 - 1:.2e}')
    assert live['hic36'] == pytest.approx(offline.hic36, rel=LIVE_GRID)
    assert live['peak_force_n'] == pytest.approx(offline.peak_force_n, rel=LIVE_GRID)
    assert live['peak_accel_mps2'] == pytest.approx(offline.peak_accel_mps2, rel=LIVE_GRID)
    # The tip speed at the last sample before contact is the cruise's (the drive's tracking
    # error, 1e-6 in test_live).
    assert live['impact_speed_mps'] == pytest.approx(2.0, rel=1e-5)
    assert live['locked'] in ('True', 'true', 1.0)
    # The level the monitor's documented limits give the offline figures: HIC36 about 21
    # (above 10) and 1.4 kN of peak force (above the 1 kN error limit): ERROR.
    assert expected_level(offline.hic36, offline.peak_force_n) == DiagnosticStatus.ERROR
    assert live['level'] == expected_level(offline.hic36, offline.peak_force_n)
    for p in procs:
        assert p.stop(signal.SIGINT) == 0, p.output()
        assert 'Traceback' not in p.output()


def test_controller_holds_the_payload_and_the_linkage_opens_at_impact(tmp_path, graph, procs):
    """
    1 kg payload in the vertical plane, accelerating approach, free linkage, controller on.

    Every sample is paired by its stamp (``joint_states`` with ``tensor_motor/joint_states``,
    published from the same sample), never by counting messages across topics.

    Out of contact (at rest, in the approach, and in the stop and return after the impact
    once the linkage has closed again) the threshold the simulator reports stays at or above
    margin times the load the closed linkage must carry (gravity, payload and inertia, from
    Newton's law); the linkage stays closed until the first contact and opens in the impact.
    """
    margin = 1.2
    q = topics.MEASUREMENT_QOS
    joints = graph.collect(JointState, names.JOINT_STATES, q, lambda m: (
        stamp_ns(m.header), m.position[1], m.effort[1], m.position[0], m.velocity[0]))
    motor = graph.collect(JointState, names.MOTOR_STATE, q, lambda m: (
        stamp_ns(m.header), m.position[0]))
    forces = graph.collect(WrenchStamped, names.CONTACT_WRENCH, q, lambda m: (
        stamp_ns(m.header), m.wrench.force.y))
    reports = graph.collect(DiagnosticArray, names.IMPACT_REPORT, topics.REPORT_QOS,
                            report_values)
    scenario = ['arm.payload:=1.0', 'arm.plane:=vertical']
    start(procs, tmp_path, 'impact_monitor', 'use_sim_time:=true')
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'payload_mass:=1.0',
          f'margin:={margin}', *scenario)
    assert graph.spin_until(lambda: graph.has_nodes('impact_monitor', 'preload_controller'))
    # The arm waits at rest until every subscription here has matched the simulator's
    # publishers (discovery takes seconds on a busy machine); then ~/start_impact starts a
    # cycle, which begins with its rest so the controller sees the approach coming.
    # At half of real time, so that this process and the nodes keep up on a busy machine
    # (every sample is needed; the checks are on simulated time).
    start(procs, tmp_path, 'arm_sim', 'linkage.locked:=false', 'auto_cycle:=false',
          'motion.rest_time:=1.0', 'real_time_factor:=0.5', *scenario)
    subscriptions = list(graph.node.subscriptions)
    diagnostics = graph.collect(DiagnosticArray, names.DIAGNOSTICS, topics.COMMAND_QOS,
                                lambda m: m.status[0])
    assert graph.spin_until(lambda: all(sub.get_publisher_count() > 0
                                        for sub in subscriptions)
                            and any(d.level == DiagnosticStatus.OK for d in diagnostics
                                    if d.name == 'preload_controller')), diagnostics[-1:]
    # Every stream has delivered a sample (its reader has matched the simulator's writer).
    assert graph.spin_until(lambda: joints and motor and forces), (
        f'received {len(joints)} joint_states, {len(motor)} tensor motor states, '
        f'{len(forces)} contact forces', procs[-1].output())
    answer = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert answer.success, answer.message
    # The samples checked for losses: from the latest one received when the cycle was asked
    # for (the events above: every reader matched, the controller OK, the answer), on. The
    # first seconds of a match may still have holes (discovery is asymmetric: a writer can
    # send before it has matched a reader both ways, and that is lost, not said); what this
    # test checks is the cycle, which starts at the answer with its 1 s rest.
    matched = max(stream[-1][0] for stream in (joints, motor, forces))

    def contact():
        return next((t for t, f in forces if f > 0.0), None)

    def through(stream, t):
        return stream and stream[-1][0] >= t

    # Through the impact, the release (0.5 s), the stop (0.5 s), the return (1.5 s) and 0.7 s
    # at rest (auto_cycle is off): every stamped stream this test pairs has reached that
    # instant (the simulator goes on).
    assert graph.spin_until(lambda: reports and contact() is not None and all(
        through(s, contact() + 3_200_000_000) for s in (joints, motor, forces)),
        timeout=120.0), (
        f'received: {len(joints)} joint_states, {len(motor)} tensor motor states, '
        f'{len(forces)} contact forces, {len(reports)} reports; '
        f'contact at {contact()}', procs[-1].output())
    first_contact = contact()
    end = first_contact + 3_200_000_000
    # Nothing lost on the way: the coarse samples (2 ms) form an unbroken grid, and every one
    # has its joint state (arm_sim stamps both from the same sample).
    window = [m for m in motor if matched <= m[0] <= end]
    gaps = grid_gaps([m[0] for m in window], 2_000_000)
    assert not gaps, describe_gaps(names.MOTOR_STATE, gaps)
    for name, stream in ((names.JOINT_STATES, joints), (names.CONTACT_WRENCH, forces)):
        gaps = stream_holes([x[0] for x in stream if window[0][0] <= x[0] <= end])
        assert not gaps, describe_gaps(name, gaps)
    paired = pair_by_stamp([j for j in joints if window[0][0] <= j[0] <= end
                            and j[0] % 2_000_000 == 0],
                           window, (names.JOINT_STATES, names.MOTOR_STATE))
    # The threshold of each sample from the spring's compression x_so it reports, by
    # equations (1) and (2) with the axial pull on the distal side taken off the preload
    # (the model's centrifugal correction, and the weight along the distal link): the pull
    # is Newton's law on the distal link's mass elements (test_preload's distal_loads,
    # written independently of the code under test), floored at no pressing force.
    link = load_scenario('reference_arm').linkage

    def threshold(j, compression, accel):
        axial = distal_loads(arm, j[3], j[4], accel, 0.0, g, elements=400)[1]
        return link.radius * max(link.spring_stiffness * compression - axial, 0.0)

    approach_start = first_contact - 1_100_000_000   # accel_time 0.5 s + cruise 0.6 s
    assert paired[0][0][0] < approach_start - 900_000_000
    # The load the rule covers: the torque the closed linkage must carry for this motion,
    # from Newton's law on the distal link's mass elements and the payload (test_preload's
    # distal_loads, written independently of the code under test) with the linkage closed,
    # as the rule defines it, at the measured base angle and rate, with the base
    # acceleration from a five-point central difference of the measured rate (the base
    # follows a C2 plan: error O(h^4), h = 2 ms; where it and the three-point difference
    # disagree by 1e-3 rad/s², at the plan's joints, the sample is left out).
    arm = load_scenario('reference_arm').with_overrides({'arm.payload': 1.0}).arm
    g = load_scenario('reference_arm').impact.gravity
    k = link.structural_stiffness
    force_at = dict(forces)
    release_end = first_contact + 500_000_000   # motion.release_time: the base is free
    before, after = [], []
    for w in zip(paired, paired[1:], paired[2:], paired[3:], paired[4:]):
        j, (_, compression) = w[2]
        if w[4][0][0] - w[0][0][0] != 8_000_000 or force_at.get(j[0], 1.0) != 0.0:
            continue   # not five neighbouring samples, or in contact
        v = [x[0][4] for x in w]
        accel = (-v[4] + 8.0 * v[3] - 8.0 * v[1] + v[0]) / (12.0 * 2e-3)
        th = threshold(j, compression, accel)
        if first_contact <= j[0] < release_end or (j[0] >= release_end
                                                   and abs(j[1]) >= th / k):
            continue   # released, or the linkage still open after the impact
        if abs(accel - (v[3] - v[1]) / 4e-3) > 1e-3:
            continue   # the stencil spans a joint of the plan's segments (a jerk step)
        load = abs(distal_loads(arm, j[3], j[4], accel, 0.0, g, elements=400)[0])
        (before if j[0] < first_contact else after).append((j, load, th))
    assert len(before) > 1000   # the 1.1 s approach and the 1 s rest before it, at 500 Hz
    assert len(after) > 500     # the stop, the return and the rest, linkage closed, at 500 Hz
    ratios = [(th / (margin * load), j[0] * 1e-9, th, load) for j, load, th in before + after
              if load > 1e-6]
    worst = min(ratios)
    print(f'worst threshold / (margin x load) out of contact: {worst[0]:.6f} at t = '
          f'{worst[1]:.3f} s ({len(ratios)} samples)')
    # 1e-4: the simulator takes the axial weight at the flexed angle theta + beta (the
    # structural flex, ~1e-4 rad), the rule at the closed one (1e-5); the midpoint rule on
    # 400 elements adds 2e-6; the schedule itself is tight to the requirement at its peaks.
    assert worst[0] >= 1.0 - 1e-4, (
        f'threshold fell to {worst[0]:.5f} x margin x load at t = {worst[1]:.3f} s: '
        f'{worst[2]:.4f} N m over {worst[3]:.4f} N m')
    # What the linkage really carried (joint_states effort: the load plus the ringing of
    # the lightly damped closed linkage) stayed below the threshold: it never opened.
    assert max(abs(j[2]) / th for j, _, th in before) < 1.0
    # Closed until the first contact: the rotation is the structural spring's, below the
    # threshold's kink beta_0 = T_i / k (7.4e4 N m/rad), so far under a milliradian.
    assert all(abs(j[1]) < th / k for j, _, th in before)
    # The controller did its work: while the arm rested it brought the threshold down from
    # the simulator's own preload's (x_so = 10 mm) to margin x the static load (within
    # 1e-3: the flexed-angle detail above), before raising it ahead of the approach.
    rest = [(th, load) for j, load, th in before if j[0] < approach_start]
    assert any(th == pytest.approx(margin * load, rel=1e-3) for th, load in rest)
    assert min(th for th, _ in rest) < 0.7 * link.radius * link.spring_stiffness * link.preload
    # It opens at the impact: well past its kink within the first contact.
    during = [abs(j[1]) for j in joints if first_contact <= j[0] < first_contact + 50_000_000]
    assert max(during) > 0.05
    report = reports[0]
    assert report['locked'] in ('False', 'false', 0.0)
    assert report['payload_kg'] == pytest.approx(1.0)


def latest(values, predicate=lambda v: True):
    """Return the last value that satisfies ``predicate``, or None."""
    for v in reversed(values):
        if predicate(v):
            return v
    return None


def refused(graph, node, **values):
    """Set parameters that must be refused; return the reason."""
    (result,) = graph.set_parameters(node, **values)
    assert not result.successful, f'{values} was accepted'
    assert result.reason
    return result.reason


def test_arm_sim_parameters_and_services(tmp_path, graph, procs):
    """Through the real parameter services and the node's services, arm_sim alone."""
    motor = graph.collect(Float64, names.MOTOR_POSITION, topics.MEASUREMENT_QOS,
                          lambda m: m.data)
    locked = graph.collect(Bool, names.LINKAGE_LOCKED, topics.STATE_QOS, lambda m: m.data)
    joints = graph.collect(JointState, names.JOINT_STATES, topics.MEASUREMENT_QOS,
                           lambda m: (tuple(m.position), tuple(m.velocity)))
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false')
    assert graph.spin_until(lambda: motor and locked and joints)
    link = load_scenario('reference_arm').linkage
    assert motor[-1] == link.preload and locked[-1] is False
    # Refused, with the reason, and nothing changes: beyond the spring's usable travel
    # (inside the descriptor's range, so the node's own check refuses it), outside the
    # range, of the wrong type, read-only.
    reason = refused(graph, 'arm_sim', preload=0.07)
    assert 'preload' in reason and ' m' in reason and '0.06' in reason
    assert 'preload' in refused(graph, 'arm_sim', preload=-0.001)
    assert refused(graph, 'arm_sim', preload='deep')
    assert refused(graph, 'arm_sim', contact_rate=5000.0)
    assert 'arm.m1' in refused(graph, 'arm_sim', **{'arm.m1': -1.0})
    assert graph.get_parameters('arm_sim', 'preload', 'contact_rate', 'arm.m1') == {
        'preload': link.preload, 'contact_rate': 20000.0, 'arm.m1': 3.0}
    # And the motor stays where it was: the next 100 samples (0.2 s of simulated time,
    # however long a busy machine takes), every one at the preload.
    count = len(motor)
    assert graph.spin_until(lambda: len(motor) > count + 100), len(motor) - count
    assert set(motor[count:]) == {link.preload}
    # Valid: the motor moves to the new preload at its speed limit.
    (ok,) = graph.set_parameters('arm_sim', preload=0.005)
    assert ok.successful, ok.reason
    assert graph.spin_until(lambda: motor[-1] == pytest.approx(0.005, abs=1e-12))
    # linkage/lock, like the prototype's bolts: the topic and the parameter follow.
    answer = graph.call(SetBool, '/linkage/lock', SetBool.Request(data=True),
                        resend=RESEND)
    assert answer.success, answer.message
    assert graph.spin_until(lambda: locked[-1] is True)
    assert graph.get_parameters('arm_sim', 'linkage.locked') == {'linkage.locked': True}
    answer = graph.call(SetBool, '/linkage/lock', SetBool.Request(data=False),
                        resend=RESEND)
    assert answer.success and graph.spin_until(lambda: locked[-1] is False)
    # ~/start_impact starts a cycle, once; ~/reset brings the arm back to rest.
    answer = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert answer.success, answer.message
    again = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert not again.success and 'under way' in again.message
    assert graph.spin_until(lambda: abs(joints[-1][1][0]) > 1.0)   # cruising
    answer = graph.call(Trigger, '/arm_sim/reset', Trigger.Request())
    assert answer.success, answer.message
    theta0 = MotionSettings().start_angle(0.7)
    # At rest in the start pose (to rounding: the base is held by its drive's equation).
    assert graph.spin_until(lambda: abs(joints[-1][0][0] - theta0) < 1e-12
                            and joints[-1][1][0] == 0.0)
    # And it stays there: the next 0.2 s of simulated time (100 samples), however long a
    # busy machine takes to run them.
    count = len(joints)
    assert graph.spin_until(lambda: len(joints) > count + 100), len(joints) - count
    assert all(j[1][0] == 0.0 and abs(j[0][0] - theta0) < 1e-12 for j in joints[count:])
    assert procs[0].stop(signal.SIGINT) == 0 and 'Traceback' not in procs[0].output()


def test_controller_and_monitor_parameters(tmp_path, graph, procs):
    """Valid changes take effect, invalid ones are refused and change nothing."""
    required = graph.collect(Float64, 'preload_controller/required_threshold',
                             topics.COMMAND_QOS, lambda m: m.data)
    threshold = graph.collect(Float64, names.LINKAGE_THRESHOLD, topics.MEASUREMENT_QOS,
                              lambda m: m.data)
    reports = graph.collect(DiagnosticArray, names.IMPACT_REPORT, topics.REPORT_QOS,
                            report_values)
    # The stamped threshold (linkage/state), as the monitor reads an impact's context.
    states = graph.collect(DiagnosticArray, names.LINKAGE_STATE, topics.MEASUREMENT_QOS,
                           lambda m: (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                                      report_values(m)['threshold_nm']))
    start(procs, tmp_path, 'impact_monitor', 'use_sim_time:=true')
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'arm.plane:=vertical')
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', 'arm.plane:=vertical',
          'start_after_subscribers:=impact_monitor')
    assert graph.spin_until(lambda: required and threshold)
    scenario = load_scenario('reference_arm').with_overrides({'arm.plane': 'vertical'})

    def static_required(payload):
        # margin x the static torque at the start pose, from the core's rule (its own test
        # checks it against Newton's law); the start pose is the one the simulator rests in.
        arm = scenario.arm
        theta = MotionSettings().start_angle(arm.l1 + arm.l2)
        load = linkage_load(scenario.with_overrides({'arm.payload': payload}), theta, 0.0,
                            0.0)
        return max(1.2 * load.torque_nm, 0.5)

    expected = static_required(0.0)
    assert graph.spin_until(lambda: required[-1] == pytest.approx(expected, rel=1e-9))
    # Refused, nothing changes.
    assert 'margin' in refused(graph, 'preload_controller', margin=0.5)
    assert 'mode' in refused(graph, 'preload_controller', mode='bogus')
    assert 'manual_threshold' in refused(graph, 'preload_controller',
                                         manual_threshold=500.0)
    assert 'manual_preload' in refused(graph, 'preload_controller', manual_preload=0.07)
    # The requirement stays: its next 10 control steps (0.2 s of simulated time), each.
    count = len(required)
    assert graph.spin_until(lambda: len(required) > count + 10), len(required) - count
    assert all(r == pytest.approx(static_required(0.0), rel=1e-9) for r in required[count:])
    assert graph.get_parameters('preload_controller', 'margin', 'mode') == {
        'margin': 1.2, 'mode': 'auto'}
    # payload_mass takes effect at run time.
    (ok,) = graph.set_parameters('preload_controller', payload_mass=2.0)
    assert ok.successful, ok.reason
    expected = static_required(2.0)
    assert graph.spin_until(lambda: required[-1] == pytest.approx(expected, rel=1e-9))
    # Manual threshold: the simulator's threshold follows it once the motor is there (with
    # the payload the simulator really carries, so the axial loads agree; 1e-4: it takes
    # the axial weight at the flexed angle theta + beta, the controller at theta).
    results = graph.set_parameters('preload_controller', payload_mass=0.0, mode='manual',
                                   manual_threshold=5.0)
    assert all(r.successful for r in results), [r.reason for r in results]
    assert graph.spin_until(lambda: threshold[-1] == pytest.approx(5.0, rel=1e-4)), \
        threshold[-1]
    # The monitor: inconsistent limits are refused; a lower HIC36 error limit applies to
    # the next impact (the free reference arm at 5 N m: HIC36 about 8, so above 1).
    assert 'hic36_warn' in refused(graph, 'impact_monitor', hic36_warn=200.0)
    assert graph.get_parameters('impact_monitor', 'hic36_warn') == {'hic36_warn': 10.0}
    results = graph.set_parameters('impact_monitor', hic36_warn=0.5, hic36_error=1.0)
    assert all(r.successful for r in results), [r.reason for r in results]
    answer = graph.call(Trigger, '/arm_sim/start_impact', Trigger.Request())
    assert answer.success, answer.message
    assert graph.spin_until(lambda: reports, timeout=120.0)
    assert reports[0]['hic36'] > 1.0 and reports[0]['level'] == DiagnosticStatus.ERROR
    # The threshold at the impact's start stamp: the simulator's there, held from its last
    # linkage/state sample at or before the start. Its distance from the manual 5 N·m is how
    # closely the controller, a control step apart and late by its input's age, follows the
    # axial pull of the moving arm: timing, not a figure to hold to a percentage. It cannot
    # be more than that whole pull's change from rest: the distal side's centrifugal pull at
    # the impact speed plus its full weight, times r.
    t_start = reports[0]['start_s']
    assert graph.spin_until(lambda: states and states[-1][0] >= t_start)
    held = [value for stamp, value in states if stamp <= t_start][-1]
    at_impact = reports[0]['threshold_nm']
    assert at_impact == held
    assert at_impact in threshold, at_impact
    arm, link = scenario.arm, scenario.linkage
    omega = MotionSettings().cruise_rate(arm.l1 + arm.l2)
    pull = arm.m2 * omega ** 2 * (arm.l1 + arm.l2 / 2) + arm.m2 * scenario.impact.gravity
    print(f'threshold at impact {at_impact:.4f} N·m (manual 5 N·m, bound +-'
          f'{link.radius * pull:.3f} N·m)')
    assert abs(at_impact - 5.0) <= link.radius * pull


def test_stale_joint_states_hold_the_setpoint_and_report_error(tmp_path, graph, procs):
    """The simulator frozen (SIGSTOP): ERROR and the held setpoint; it recovers by itself."""
    setpoints = graph.collect(Float64, names.MOTOR_SETPOINT, topics.COMMAND_QOS,
                              lambda m: m.data)
    diagnostics = graph.collect(DiagnosticArray, names.DIAGNOSTICS, topics.COMMAND_QOS,
                                lambda m: m.status[0])
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'input_timeout:=0.3')
    sim = start(procs, tmp_path, 'arm_sim')
    ok = DiagnosticStatus.OK
    assert graph.spin_until(lambda: latest(diagnostics) and latest(diagnostics).level == ok)
    assert graph.spin_until(lambda: setpoints), 'no tensor_motor/setpoint received'
    sim.send(signal.SIGSTOP)
    assert graph.spin_until(lambda: latest(diagnostics).level == DiagnosticStatus.ERROR)
    stale = latest(diagnostics)
    assert 'stale' in stale.message
    # Stale said: the controller holds its last setpoint from here on. Which one it holds
    # its ERROR status says (setpoint_m); setpoints still in flight from before may differ
    # (no order across topics), so from the first held one received on, every setpoint is
    # that one: ten more of them (0.2 s of its 50 Hz loop, however long a busy machine
    # takes).
    held = float({kv.key: kv.value for kv in stale.values}['setpoint_m'])
    count = len(setpoints)

    def first_held():
        return next((k for k in range(count, len(setpoints)) if setpoints[k] == held), None)

    assert graph.spin_until(lambda: first_held() is not None
                            and len(setpoints) > first_held() + 10), (held, setpoints[count:])
    assert set(setpoints[first_held():]) == {held}, (held, setpoints[count:])
    sim.send(signal.SIGCONT)
    assert graph.spin_until(lambda: latest(diagnostics).level == ok)


def test_monitor_refuses_inconsistent_force_thresholds_by_their_names(tmp_path, graph, procs):
    """The reason names the parameter the user set, its unit and its valid range."""
    start(procs, tmp_path, 'impact_monitor')
    reason = refused(graph, 'impact_monitor', force_off=10.0)
    assert reason.startswith('force_off = 10.0 N is invalid') and '[0, 5] N' in reason
    reason = refused(graph, 'impact_monitor', force_on=1.0)
    assert reason.startswith('force_on = 1.0 N is invalid') and '[2, 1e+06] N' in reason
    assert graph.get_parameters('impact_monitor', 'force_on', 'force_off') == {
        'force_on': 5.0, 'force_off': 2.0}


def test_bringup_stopped_during_a_contact_reports_the_impact_as_cut_short(tmp_path, graph):
    """
    ``safe-linkage run`` interrupted (SIGINT) in contact: the open impact is reported.

    As the monitor node alone does on a stop: the report (stdout and ``--report``) has the
    impact, marked truncated, with the stop among its problems. The arm reaches the head
    0.01 s of simulated time after the start (no rest, no cruise, the shortest
    acceleration) and runs at a thousandth of real time, so a contact (about 13 ms of
    simulated time) lasts seconds of wall time, long enough to signal it in contact on a
    busy machine; the test signals once it has received a contact force above the
    monitor's ``force_on`` (5 N), and the stamps say how far in the contact that was.
    """
    force_on = 5.0   # N, the monitor's default
    forces = graph.collect(WrenchStamped, names.CONTACT_WRENCH, topics.MEASUREMENT_QOS,
                           lambda m: (stamp_ns(m.header), math.hypot(
                               m.wrench.force.x, m.wrench.force.y, m.wrench.force.z)))
    report = tmp_path / 'report.json'
    log = tmp_path / 'run.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen(
            [str(BIN / 'safe-linkage'), 'run', '--no-controller', '--duration', '1000',
             '--real-time-factor', '0.001', '--report', str(report), '--ros-args',
             '-p', 'motion.rest_time:=0.0', '-p', 'motion.accel_time:=0.01',
             '-p', 'motion.cruise_time:=0.0'],
            cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT)
    try:
        in_contact = graph.spin_until(lambda: forces and forces[-1][1] > force_on,
                                      timeout=120.0)
        seen = list(forces)
        proc.send_signal(signal.SIGINT)
        status = proc.wait(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=TIMEOUT)
    text = log.read_text()
    above = [t for t, f in seen if f > force_on]
    assert in_contact, (f'no contact force above {force_on} N received '
                        f'({len(seen)} samples, last {seen[-1:]})\n{text}')
    print(f'signalled at stamp {seen[-1][0] * 1e-9:.6f} s, {len(above)} samples above '
          f'{force_on} N since {above[0] * 1e-9:.6f} s')
    assert status == 130, f'exit status {status}\n{text}'
    assert 'Traceback' not in text, text
    impacts = strict_json(report.read_text())['impacts']
    assert len(impacts) == 1, (impacts, text)
    impact = impacts[0]
    assert impact['truncated'] is True, (impact, text)
    assert 'monitor stopped during the impact' in impact['problems'], impact
    assert impact['peak_force_n'] > force_on, impact
    assert '1 impact(s):' in text and '(truncated)' in text, text


@pytest.mark.parametrize('param, text', [
    ('force_off:=10.0', 'force_off = 10.0 N is invalid; valid range: [0, 5] N'),
    ('hic36_warn:=200.0', 'hic36_warn = 200.0 is invalid; valid range: [0, hic36_error = '
                          '100.0]'),
    ('peak_force_error:=400.0', 'peak_force_warn = 500.0 N is invalid; valid range: [0, '
                                'peak_force_error = 400.0] N')])
def test_monitor_refuses_inconsistent_start_up_values_by_their_names(tmp_path, param, text):
    """At start-up as at run time: one ``error:`` line naming the parameter, status 2."""
    proc = NodeProcess(tmp_path, 'impact_monitor', param)
    try:
        proc.popen.wait(timeout=TIMEOUT)  # a node that accepts them runs on: the wait fails
    finally:
        status = proc.stop()
    out = proc.output()
    assert status == 2, out
    assert f'error: {text}' in out and 'Traceback' not in out, out
