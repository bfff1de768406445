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
must agree with the monitor's own ``impact/report`` in the same bag, and with the offline
core (``simulate()``), within 1 % (the issue's bound).
"""

import json
import subprocess

import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from safe_linkage.bag.analyze import analyze_bag
from safe_linkage.core.impact import simulate
from safe_linkage.core.scenario import load_scenario
from support import BIN

pytestmark = [pytest.mark.slow, pytest.mark.e2e]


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
    for impact, live, printed in zip(impacts, recorded, report['impacts']):
        for key, ours in (('hic36', impact.hic36), ('peak_force_n', impact.peak_force_n),
                          ('peak_accel_mps2', impact.peak_accel_mps2),
                          ('hic15', impact.hic15)):
            assert ours == pytest.approx(float(live[key]), rel=0.01), key
            # The printed report and the recorded message carry the same number, the
            # message as text (repr, 17 digits): 1e-9 is text round-off, nothing more.
            assert float(printed[key]) == pytest.approx(float(live[key]), rel=1e-9)
        assert impact.impact_speed_mps == pytest.approx(float(live['impact_speed_mps']),
                                                        rel=0.01)
        assert impact.preload_m == pytest.approx(float(live['preload_m']), rel=0.01)
        threshold = float(live['threshold_nm'])
        # 1 %, the bound; 1e-3 N m absolute for a threshold at or near zero, where a
        # relative bound means nothing (the floor is 0.5 N m).
        assert impact.threshold_nm == pytest.approx(threshold, rel=0.01, abs=1e-3)
    # Against the offline core: the locked impact is the scenario's own (the arm reaches the
    # head at the impact speed, linkage closed); the free one at the preload and speed the
    # bag shows at impact.
    locked, free = impacts[:2]
    offline = simulate(base.with_overrides({'linkage.locked': True})).summary
    assert locked.hic36 == pytest.approx(offline.hic36, rel=0.01)
    assert locked.peak_force_n == pytest.approx(offline.peak_force_n, rel=0.01)
    offline = simulate(base.with_overrides({
        'linkage.locked': False, 'linkage.preload': free.preload_m,
        'impact.speed': free.impact_speed_mps})).summary
    assert free.hic36 == pytest.approx(offline.hic36, rel=0.01)
    assert free.peak_force_n == pytest.approx(offline.peak_force_n, rel=0.01)
