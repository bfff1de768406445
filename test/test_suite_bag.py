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
A bag recorded from the real running node suite, analysed offline.

``safe-linkage run --bag`` runs arm_sim, preload_controller, impact_monitor and the recorder
(a real rclpy graph, in one process); its bag is then analysed without ROS. The analysis
and the monitor run the same event detection and HIC (core/events/, core/injury.py) on
the same samples, so they must agree to round-off. Against the offline core
(``simulate()``) the reference is rebuilt from the scenario and the controller's rule, not
read back from the bag: the locked impact is the scenario's own; the free one at the
preload the rule asks for at impact (the arm cruising: no torque to carry, so the floor
min_threshold, plus the centrifugal pull, by equations (1)-(2)), which the bag's preload
must be too.
"""

import re

import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from safe_linkage.analysis.analyze import analyze_bag
from safe_linkage.core.impact import simulate
from safe_linkage.core.motion import MotionSettings
from safe_linkage.core.report import IMPACT_KEYS
from safe_linkage.core.scenario import load_scenario
from support.newton import distal_loads
from support.tolerances import LIVE_GRID, SHARED_CODE

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

# The live run against the offline one: LIVE_GRID; the approach's leftovers at contact (the
# closed linkage's ringing after the controller moved the motor in the cruise) are below
# 1e-4 here.
#: The controller's defaults (docs/ros2.md): margin over the load, floor of the threshold.
MARGIN, MIN_THRESHOLD = 1.2, 0.5


def rule_preload_at_impact(scenario):
    """
    Return the x_so [m] the controller's rule asks for as the arm reaches the head.

    The arm cruises (no base acceleration) in the horizontal plane: the closed linkage
    carries no torque, so the threshold is the floor; the centrifugal pull on the distal
    side is taken off the preload force (Newton's law on its mass elements, test_preload's
    distal_loads); equations (1)-(2): x_so = (T / r + pull) / K_s.
    """
    arm, link = scenario.arm, scenario.linkage
    reach = arm.l1 + arm.l2
    rate = MotionSettings(tip_speed=scenario.impact.speed).cruise_rate(reach)
    torque, pull = distal_loads(arm, 0.0, rate, 0.0, 0.0, 0.0)
    threshold = max(MARGIN * abs(torque), MIN_THRESHOLD)
    return (threshold / link.radius + pull) / link.spring_stiffness


@pytest.fixture(scope='module')
def suite_bag(suite_run):
    return suite_run[:2]


def controller_findings(bag):
    """Return what preload_controller said on /diagnostics other than OK: (log time, text)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    said = set()
    with RosbagsReader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == '/diagnostics']
        for conn, t, raw in reader.messages(connections=conns):
            for status in store.deserialize_cdr(raw, conn.msgtype).status:
                if 'preload_controller' in status.name and status.level != 0:
                    said.add((round(t * 1e-9, 3), status.message))
    return sorted(said)


#: What the controller says when it is behind the motion (its input or the motor late, on a
#: machine too busy for real time): it raises the preload on the torque it measures.
BEHIND = ('raising the preload', 'cannot serve it')


def test_bag_analysis_equals_the_monitor_and_the_core(suite_bag):
    bag, report = suite_bag
    analysis = analyze_bag(bag)
    assert not analysis.warnings
    impacts = analysis.impacts
    # The locked impact, then the free one and its later contacts (the head rebounding,
    # the released arm coming back): each beyond the merge window, so an impact of its own.
    assert impacts[0].locked is True and impacts[1].locked is False
    assert all(i.locked is False for i in impacts[1:])
    # The monitor's report as recorded in the bag (read here with rosbags, independently of
    # the analysis), and as the run printed it.
    recorded = []
    with RosbagsReader(bag) as reader:
        store = get_typestore(Stores.ROS2_JAZZY)
        conns = [c for c in reader.connections if c.topic == '/impact/report']
        for conn, _, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            recorded.append({kv.key: kv.value for kv in msg.status[0].values})
    assert len(recorded) == len(report['impacts']) == len(impacts)
    base = load_scenario('reference_arm')
    for n, (impact, live, printed) in enumerate(zip(impacts, recorded, report['impacts']), 1):
        # One report: every figure of it under the same key live, in the report file and
        # offline.
        assert set(IMPACT_KEYS) <= set(live) & set(printed) & set(impact.to_dict()), n
        # The monitor took every sample the recorder did (it says how many it took in the
        # event, and what it missed), so their figures are the same numbers.
        assert float(live['force_missing']) == float(live['accel_missing']) == 0.0, live
        for key, ours in (('hic36', impact.hic36), ('peak_force_n', impact.peak_force_n),
                          ('peak_accel_mps2', impact.peak_accel_mps2),
                          ('hic15', impact.hic15), ('hic36_t1_s', impact.hic36_t1_s),
                          ('hic36_t2_s', impact.hic36_t2_s), ('duration_s', impact.duration_s),
                          ('impact_speed_mps', impact.impact_speed_mps),
                          ('preload_m', impact.preload_m)):
            assert ours == pytest.approx(float(live[key]), rel=SHARED_CODE), (n, key)
            # The printed report and the recorded message carry the same number, both as
            # text of every digit (repr): equal.
            if key in printed:
                assert float(printed[key]) == float(live[key]), (n, key)
        assert impact.threshold_nm == pytest.approx(float(live['threshold_nm']),
                                                    rel=SHARED_CODE), n
    # Against the offline core, the reference from the scenario and the rule alone: the
    # locked impact is the scenario's own (the arm reaches the head at the impact speed,
    # linkage closed); the free one at the preload the rule asks for at impact, and at the
    # scenario's impact speed.
    locked, free = impacts[:2]
    offline = simulate(base.with_overrides({'linkage.locked': True})).summary
    print(f'locked against offline: HIC36 {locked.hic36 / offline.hic36 - 1:.2e}, peak force '
          f'{locked.peak_force_n / offline.peak_force_n - 1:.2e}')
    assert locked.hic36 == pytest.approx(offline.hic36, rel=LIVE_GRID)
    assert locked.peak_force_n == pytest.approx(offline.peak_force_n, rel=LIVE_GRID)
    preload = rule_preload_at_impact(base)
    print(f'x_so at the free impact: {1e3 * free.preload_m:.5f} mm in the bag, the rule '
          f'{1e3 * preload:.5f} mm')
    behind = [(t, m) for t, m in controller_findings(bag)
              if t <= free.start_s and any(b in m for b in BEHIND)]
    if not behind:
        # The bag's preload at impact is the rule's: the motor stands at the setpoint of the
        # present load, computed from the measured rate (the drive tracks the cruise to
        # 1e-6, which moves the centrifugal pull by 2e-6).
        assert free.preload_m == pytest.approx(preload, rel=1e-5), controller_findings(bag)
    else:
        # A machine too busy for real time: the controller fell behind the motion and said
        # so on /diagnostics (recorded, before the impact). It then holds a preload above
        # the rule's, never below (the linkage stays closed out of contact), and the
        # simulator is checked at the preload it really had.
        print(f'the controller was behind the motion: {behind[:3]}')
        assert free.preload_m > preload * (1 - 1e-5), behind
        preload = free.preload_m
    assert free.impact_speed_mps == pytest.approx(base.impact.speed, rel=1e-5)
    offline = simulate(base.with_overrides({'linkage.locked': False,
                                            'linkage.preload': preload})).summary
    print(f'free against offline: HIC36 {free.hic36 / offline.hic36 - 1:.2e}, peak force '
          f'{free.peak_force_n / offline.peak_force_n - 1:.2e}')
    assert free.hic36 == pytest.approx(offline.hic36, rel=LIVE_GRID)
    assert free.peak_force_n == pytest.approx(offline.peak_force_n, rel=LIVE_GRID)


def published_by_arm_sim(output):
    """Return ``{topic: count}`` of arm_sim's closing line ("arm_sim: published ...")."""
    line = re.search(r'arm_sim: published (.*)', output)
    assert line, output[-3000:]
    return {k: int(v) for k, v in re.findall(r'(/\S+) (\d+)', line.group(1))}


def test_every_topic_is_in_the_bag_from_its_first_sample(suite_run):
    bag, _, output = suite_run
    published = published_by_arm_sim(output)
    counts, first, stamps = {}, {}, {}
    store = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(bag) as reader:
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic in ('/joint_states', '/tf', '/head/accel'):
                msg = store.deserialize_cdr(raw, conn.msgtype)
                header = msg.transforms[0].header if conn.topic == '/tf' else msg.header
                stamps.setdefault(conn.topic, []).append(
                    header.stamp.sec * 1_000_000_000 + header.stamp.nanosec)
            first.setdefault(conn.topic, len(first))
    assert {'/tf', '/tf_static', '/joint_states', '/head/accel'} <= set(published)
    # Latched topics (depth 1): what was published before the recorder subscribed reaches
    # it as the last value alone. Every other topic: exactly what arm_sim published.
    latched = {'/arm/payload', '/linkage/locked', '/motion/plan', '/robot_description',
               '/tf_static'}
    shared = {'/diagnostics'}   # every node publishes there
    exact = {t: n for t, n in published.items() if t not in latched | shared}
    assert {t: counts.get(t, 0) for t in exact} == exact
    for topic in latched:
        assert 1 <= counts.get(topic, 0) <= published[topic], topic
    # From the first sample: joint_states on its 500 Hz grid from the first step on, none
    # missing; /tf at joint_states stamps from the first one; the contact stream from the
    # same first stamp.
    # (Sorted: a bag is in log-time order, and the recorder logs at /clock's value, the
    # same for every sample of one burst.)
    grid = sorted(stamps['/joint_states'])
    assert grid == [grid[0] + 2_000_000 * k for k in range(len(grid))]
    assert grid[0] == 2_000_000   # the first step of 2 ms of simulated time
    assert min(stamps['/tf']) == grid[0] and set(stamps['/tf']) <= set(grid)
    assert min(stamps['/head/accel']) == grid[0]


def live_value(text):
    """Return a key-value of the recorded report as the monitor meant it (bool or float)."""
    return text == 'true' if text in ('true', 'false') else float(text)


def test_the_report_and_the_analysis_agree_exactly_on_every_context(suite_run):
    bag, printed, _ = suite_run
    analysis = analyze_bag(bag)
    recorded = []
    store = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == '/impact/report']
        for conn, _, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            recorded.append({kv.key: kv.value for kv in msg.status[0].values})
    assert len(recorded) == len(analysis.impacts) >= 2
    keys = ('impact_speed_mps', 'preload_m', 'threshold_nm', 'payload_kg', 'locked')
    for impact, live, json_report in zip(analysis.impacts, recorded, printed['impacts']):
        ours = {key: getattr(impact, key) for key in keys}
        assert None not in ours.values(), ours
        # Held by stamp from the same samples on both sides: the same numbers, to the last
        # bit (the report's texts are repr of float64, which reads back exactly).
        assert {key: live_value(live[key]) for key in keys} == ours
        # And the report file says the same, in strict JSON (an infinite threshold, a
        # locked linkage's, is null there as in analyze --json).
        assert {key: json_report[key] for key in keys} == \
            {key: impact.to_dict()[key] for key in keys}
        # The ISO/TS 15066 assessment and the AIS risk: the same keys, and the same values
        # (the texts exactly; a number to round-off, its peak force being the monitor's
        # to SHARED_CODE), in the report message, the report file and the analysis.
        pfl_keys = {key for key in live if key.startswith('pfl.')}
        ours = dict(impact.pfl.key_values())
        assert set(ours) == pfl_keys and len(pfl_keys) == 26
        assert {key for key in json_report if key.startswith('pfl.')} == pfl_keys
        mine = impact.to_dict()['pfl']
        for key in sorted(pfl_keys):
            name = key[len('pfl.'):]
            if isinstance(getattr(impact.pfl, name), float):
                assert float(ours[key]) == pytest.approx(float(live[key]), rel=SHARED_CODE), key
                assert mine[name] == pytest.approx(json_report[key], rel=SHARED_CODE), key
            else:
                assert ours[key] == live[key], key
                assert mine[name] == json_report[key], key
        assert impact.ais3_risk == pytest.approx(float(live['ais3_risk']), rel=SHARED_CODE)
        assert impact.ais3_risk == pytest.approx(json_report['ais3_risk'], rel=SHARED_CODE)
        # Transient contact with the head, whatever its force: not permissible.
        assert live['pfl.verdict'] == 'not permissible', live['pfl.reason']
        assert live['pfl.transient_force_limit_n'] == '' and \
            json_report['pfl.transient_force_limit_n'] is None
