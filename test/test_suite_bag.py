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
and the monitor run the same event detection and HIC (core/events.py, core/injury.py) on
the same samples, so they must agree to round-off. Against the offline core
(``simulate()``) the reference is rebuilt from the scenario and the controller's rule, not
read back from the bag: the locked impact is the scenario's own; the free one at the
preload the rule asks for at impact (the arm cruising: no torque to carry, so the floor
min_threshold, plus the centrifugal pull, by equations (1)-(2)), which the bag's preload
must be too.
"""

import json
import subprocess

import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from safe_linkage.bag.analyze import analyze_bag
from safe_linkage.core.impact import simulate
from safe_linkage.core.motion import MotionSettings
from safe_linkage.core.scenario import load_scenario
from support import BIN
from support.tolerances import LIVE_GRID, SHARED_CODE
from test_preload import distal_loads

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
def suite_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('suite')
    bag, report = out / 'bag', out / 'report.json'
    done = subprocess.run(
        [str(BIN / 'safe-linkage'), 'run', '--scenario', 'reference_arm', '--cycles',
         'locked,free', '--duration', '6.5', '--bag', str(bag), '--report', str(report)],
        capture_output=True, text=True, timeout=300, cwd=out)
    assert done.returncode == 0, done.stdout + done.stderr
    return bag, json.loads(report.read_text())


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
        # The monitor took every sample the recorder did (it says how many it took in the
        # event, and what it missed), so their figures are the same numbers.
        assert float(live['force_missing']) == float(live['accel_missing']) == 0.0, live
        for key, ours in (('hic36', impact.hic36), ('peak_force_n', impact.peak_force_n),
                          ('peak_accel_mps2', impact.peak_accel_mps2),
                          ('hic15', impact.hic15), ('hic36_t1', impact.hic36_t1_s),
                          ('hic36_t2', impact.hic36_t2_s), ('duration_s', impact.duration_s),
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
    # The bag's preload at impact is the rule's: the motor stands at the setpoint of the
    # present load, computed from the measured rate (the drive tracks the cruise to 1e-6,
    # which moves the centrifugal pull by 2e-6).
    print(f'x_so at the free impact: {1e3 * free.preload_m:.5f} mm in the bag, the rule '
          f'{1e3 * preload:.5f} mm')
    assert free.preload_m == pytest.approx(preload, rel=1e-5)
    assert free.impact_speed_mps == pytest.approx(base.impact.speed, rel=1e-5)
    offline = simulate(base.with_overrides({'linkage.locked': False,
                                            'linkage.preload': preload})).summary
    print(f'free against offline: HIC36 {free.hic36 / offline.hic36 - 1:.2e}, peak force '
          f'{free.peak_force_n / offline.peak_force_n - 1:.2e}')
    assert free.hic36 == pytest.approx(offline.hic36, rel=LIVE_GRID)
    assert free.peak_force_n == pytest.approx(offline.peak_force_n, rel=LIVE_GRID)
