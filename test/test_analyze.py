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
``safe-linkage analyze`` on bags written here in a recording's layout, without a recording.

No process and no DDS make these bags: the simulated ones hold real CDR
(``rclpy.serialization``) of the messages ``arm_sim`` would publish, built in this process
from :class:`~safe_linkage.core.live.LiveSimulator` samples with the node's own conversion
functions and in its order, one burst per simulation chunk followed by ``/clock``; their
``impact/report`` messages come from an ``ImpactMonitor`` node built in this process and fed
those same messages through its subscription callbacks, its reports heard on a real
subscription. One bag is logged as a recorder in wall time would log it (at half real
time), one as a recorder with ``use_sim_time`` would. A bag of the real suite, recorded by
a real recorder, is test_suite_bag's. The figures are checked against the offline
``simulate()`` and against the monitor's reports; the analysis and the monitor run the same
event detection and HIC on the same samples, so they must agree to round-off, not to a
percentage. Accelerometer bags hold a half-sine pulse whose HIC is known in closed form.
Every bad input goes through the real command-line process.
"""

import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from safe_linkage import names
from safe_linkage.analysis.analyze import analyze_bag
from safe_linkage.analysis.records import AnalyzeSettings
from safe_linkage.bag import BagWriter
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.impact import simulate
from safe_linkage.core.live import LiveSimulator, SAMPLE_FIELDS
from safe_linkage.core.motion import MotionSettings
from safe_linkage.core.scenario import load_scenario
from scipy.optimize import brentq
from support import safe_linkage, strict_json
from support.cdr import message, serialize, stamp
from support.tolerances import SHARED_CODE

# The simulated bags are made with arm_sim's own conversions and a real ImpactMonitor node:
# they, and the tests that read them, need rclpy; the accelerometer bags do not.
try:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from rclpy.serialization import deserialize_message
    from safe_linkage.nodes import cdr
    from safe_linkage.nodes import convert
    from safe_linkage.nodes.block_cdr import LINKAGE_STATE_KEYS, LINKAGE_STATE_STATUS
    from safe_linkage.nodes.impact_monitor import ImpactMonitor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64
except ImportError as missing:  # a dependency of the package: the tests that need it fail
    rclpy, NO_RCLPY = None, f'the simulated bags need rclpy (package.xml): {missing}'

G = 9.80665
WALL0 = 1_760_000_000_000_000_000  # ns, a wall-clock epoch time
CHUNK = 0.02  # s of simulated time per burst, as arm_sim's tick
SIM_END = 0.5  # s
LOCKED = {'linkage.locked': True}
FREE = {'linkage.locked': False, 'linkage.preload': 0.02}

TOPIC_TYPES = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/head/accel': 'geometry_msgs/msg/AccelStamped',
    '/contact/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/linkage/threshold': 'std_msgs/msg/Float64',
    '/tensor_motor/position': 'std_msgs/msg/Float64',
    '/tensor_motor/joint_states': 'sensor_msgs/msg/JointState',
    '/linkage/state': 'diagnostic_msgs/msg/DiagnosticArray',
    '/tip/twist': 'geometry_msgs/msg/TwistStamped',
    '/arm/payload': 'std_msgs/msg/Float64',
    '/linkage/locked': 'std_msgs/msg/Bool',
    '/impact/report': 'diagnostic_msgs/msg/DiagnosticArray',
}


def motion(speed):
    return MotionSettings(tip_speed=speed, rest_time=0.05, accel_time=0.1, cruise_time=0.05,
                          release_time=0.3)


def published(scenario):
    """
    Yield ``(kind, sim time of the burst end, topic, message)`` as arm_sim publishes them.

    ``kind`` is ``'latched'`` for the state published at start, ``'sample'`` for the
    measurements of a burst and ``'clock'`` for the ``/clock`` after each burst.
    """
    sim = LiveSimulator(scenario, motion(scenario.impact.speed), auto_cycle=False)
    assert sim.start_cycle()
    dyn = ArmDynamics(scenario)
    yield 'latched', 0.0, '/arm/payload', Float64(data=float(scenario.arm.payload))
    yield 'latched', 0.0, '/linkage/locked', Bool(data=bool(sim.locked))
    t_end = 0.0
    while t_end < SIM_END - 1e-12:
        t_end += CHUNK
        block = sim.advance(t_end)
        c = {name: block.values[:, i].tolist() for i, name in enumerate(SAMPLE_FIELDS)}
        for i, t in enumerate(block.t.tolist()):
            yield 'sample', t_end, '/head/accel', convert.accel(
                AccelStamped(), t, c['head_accel'][i], 'world')
            yield 'sample', t_end, '/contact/wrench', convert.wrench(
                WrenchStamped(), t, c['contact_force'][i], 'world')
            yield 'sample', t_end, '/joint_states', convert.joint_state(
                JointState(), t, (c['theta'][i], c['beta'][i], c['x_h'][i]),
                (c['theta_dot'][i], c['beta_dot'][i], c['x_h_dot'][i]),
                (c['base_torque'][i], c['linkage_torque'][i], c['neck_force'][i]))
            if block.coarse[i]:
                threshold = c['threshold'][i]
                THRESHOLDS.setdefault(scenario.linkage.locked, []).append((t, threshold))
                yield 'sample', t_end, '/linkage/threshold', Float64(
                    data=float(threshold) if math.isfinite(threshold) else math.inf)
                yield 'sample', t_end, '/tensor_motor/position', Float64(data=c['preload'][i])
                motor = JointState(name=['tensor_motor'], position=[c['preload'][i]],
                                   effort=[scenario.linkage.spring_stiffness * c['preload'][i]])
                motor.header.stamp = convert.stamp(t)
                yield 'sample', t_end, '/tensor_motor/joint_states', motor
                # linkage/state as arm_sim encodes it (texts of the threshold, the
                # scenario's payload and the lock), decoded as a subscriber gets it.
                locked = not math.isfinite(threshold)
                raw = cdr.diagnostic_arrays(
                    [t], 0, LINKAGE_STATE_STATUS, 'linkage', LINKAGE_STATE_KEYS,
                    [('inf' if locked else repr(float(threshold)),
                      repr(float(scenario.arm.payload)), 'true' if locked else 'false')])[0]
                yield 'sample', t_end, '/linkage/state', deserialize_message(
                    raw, DiagnosticArray)
                y = (c['theta'][i], c['beta'][i], 0.0, c['theta_dot'][i], c['beta_dot'][i],
                     0.0)
                yield 'sample', t_end, '/tip/twist', convert.twist(
                    TwistStamped(), t, *dyn.tip_velocity(y), 'world')
        yield 'clock', t_end, '/clock', Clock(clock=convert.stamp(sim.t))


THRESHOLDS = {}  # locked -> [(sample time, threshold)] as the simulator gave them


MONITOR_INPUT = {'/head/accel': '_on_accel', '/contact/wrench': '_on_wrench',
                 '/tip/twist': '_on_twist', '/tensor_motor/joint_states': '_on_motor_state',
                 '/linkage/state': '_on_linkage_state'}


def monitor_reports(messages):
    """Return the DiagnosticArrays a real ImpactMonitor publishes for these messages."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        monitor = ImpactMonitor(context=context)
        listener = rclpy.create_node('report_listener', context=context)
        heard = []
        from safe_linkage.nodes import topics
        listener.create_subscription(DiagnosticArray, names.IMPACT_REPORT, heard.append,
                                     topics.REPORT_QOS)
        for _, _, topic, msg in messages:
            callback = MONITOR_INPUT.get(topic)
            if callback:
                getattr(monitor, callback)(msg)
        expected = monitor.reports
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(listener)
        for _ in range(200):
            if len(heard) >= expected:
                break
            executor.spin_once(timeout_sec=0.05)
        assert len(heard) == expected and expected >= 1
        executor.shutdown()
        listener.destroy_node()
        monitor.destroy_node()
        return heard
    finally:
        rclpy.try_shutdown(context=context)


def write_sim_bag(path, overrides, recorder):
    """
    Record one approach and impact of the reference arm into a bag.

    ``recorder='wall'`` logs in wall time with the simulation at half real time (each burst
    logged when published, just before its clock); ``'sim'`` logs as a recorder with
    use_sim_time: at the last /clock value received.
    """
    scenario = load_scenario('reference_arm', overrides)
    messages = list(published(scenario))
    reports = monitor_reports(messages)
    last_clock = 0
    with BagWriter(path) as bag:
        for topic, kind in TOPIC_TYPES.items():
            bag.add_topic(topic, kind)
        for n, (kind, t_end, topic, msg) in enumerate(messages):
            if recorder == 'wall':
                log = WALL0 + int(2e9 * t_end) + 1000 * (n % 1000)
            else:
                log = last_clock
            bag.write(topic, serialize_message(msg), log)
            if kind == 'clock':
                last_clock = int(round(1e9 * t_end))
        for report in reports:
            log = WALL0 + int(2e9 * SIM_END) + 1 if recorder == 'wall' else last_clock
            bag.write('/impact/report', serialize_message(report), log)
    return scenario


@pytest.fixture(scope='module')
def sim_bags(tmp_path_factory):
    if rclpy is None:
        pytest.fail(NO_RCLPY)
    root = tmp_path_factory.mktemp('sim')
    bags = {}
    for name, overrides, recorder in (('locked', LOCKED, 'wall'), ('free', FREE, 'sim')):
        scenario = write_sim_bag(root / name, overrides, recorder)
        bags[name] = (root / name, simulate(scenario).summary)
    return bags


def run_cli(*args, env=None):
    return safe_linkage('analyze', *args, env=env)


def rel(a, b):
    return abs(a - b) / abs(b)


# -- a bag of the live simulator's messages against the offline core and the monitor -------

#: The live simulation against the offline run: the approach here (0.1 s of acceleration,
#: 0.05 s of cruise) leaves the closed linkage ringing at contact and the tip up to 2e-4
#: off the cruise speed, far more than test_live's gentle approach (1e-5); HIC moves with
#: the speed to a power of about 2.5, and the ringing shifts the free linkage's opening.
#: 1 % stands for those leftovers of the approach, on top of the 20 kHz grid's 1e-3.
APPROACH_LEFTOVERS = 0.01


@pytest.mark.e2e
@pytest.mark.parametrize('name', ['locked', 'free'])
def test_a_bag_of_the_live_simulator_agrees_with_the_offline_core(sim_bags, name):
    path, offline = sim_bags[name]
    analysis = analyze_bag(path)
    assert analysis.detection == 'force' and analysis.time_base == '/clock'
    first = analysis.impacts[0]
    for key in ('hic36', 'hic15', 'peak_force_n', 'peak_accel_mps2',
                'max_linkage_angle_rad'):
        assert rel(getattr(first, key), getattr(offline, key)) < APPROACH_LEFTOVERS, key
    # The tip speed at the last sample before contact: the cruise's, but for the ringing.
    assert rel(first.impact_speed_mps, 2.0) < 1e-3
    assert first.locked is (name == 'locked')
    assert first.payload_kg == 0.0
    if name == 'locked':
        assert first.threshold_nm == math.inf
    else:
        assert first.preload_m == pytest.approx(0.02, rel=1e-9)
        # The live threshold includes the centrifugal correction of the moving arm, so it
        # is checked against the simulator's value at the last sample before impact, and
        # against the static threshold k r x_so of the offline core within 3 %.
        before = [v for t, v in THRESHOLDS[False] if t <= first.start_s]
        assert rel(first.threshold_nm, before[-1]) < 1e-3
        assert rel(first.threshold_nm, offline.threshold_nm) < 0.03
    # The HIC window lies inside the first contact.
    assert first.start_s <= first.hic36_t1_s < first.hic36_t2_s <= first.end_s


# The analysis and the monitor share core/events/ and core/injury.py and see the same
# samples (the bag holds the bytes the monitor was fed): SHARED_CODE.


@pytest.mark.e2e
@pytest.mark.parametrize('name', ['locked', 'free'])
def test_the_analysis_equals_the_monitor_fed_the_same_messages(sim_bags, name):
    path, _ = sim_bags[name]
    analysis = analyze_bag(path)
    assert len(analysis.monitor_reports) == len(analysis.impacts) >= 1
    for impact in analysis.impacts:
        report = impact.monitor
        assert report is not None
        assert report['index'] == impact.index
        for key, mine in (('hic36', impact.hic36), ('hic15', impact.hic15),
                          ('peak_force_n', impact.peak_force_n),
                          ('peak_accel_mps2', impact.peak_accel_mps2),
                          ('duration_s', impact.duration_s),
                          ('hic36_t1_s', impact.hic36_t1_s), ('hic36_t2_s', impact.hic36_t2_s),
                          ('impact_speed_mps', impact.impact_speed_mps),
                          ('preload_m', impact.preload_m)):
            assert mine == pytest.approx(report[key], rel=SHARED_CODE, abs=0.0), key
        assert report['locked'] is impact.locked
        if math.isfinite(report['threshold_nm']):
            assert impact.threshold_nm == pytest.approx(report['threshold_nm'],
                                                        rel=SHARED_CODE), 'threshold_nm'
        else:
            assert impact.threshold_nm == math.inf
        # The same ISO/TS 15066 assessment and AIS risk: every pfl.* key the monitor wrote,
        # the same text or, for a number, the same number to round-off.
        assert impact.ais3_risk == pytest.approx(report['ais3_risk'], rel=SHARED_CODE)
        ours = {key: as_report(text) for key, text in impact.pfl.key_values()}
        theirs = {key: value for key, value in report.items() if key.startswith('pfl.')}
        assert set(ours) == set(theirs) and len(ours) == 26
        for key, value in ours.items():
            if isinstance(value, float):
                assert value == pytest.approx(theirs[key], rel=SHARED_CODE), key
            else:
                assert value == theirs[key], key
        assert report['pfl.verdict'] == 'not permissible'   # the head: transient contact


def as_report(text):
    """Return a key-value text as a parsed report holds it (bool, float, else the text)."""
    if text in ('true', 'false'):
        return text == 'true'
    try:
        return float(text)
    except ValueError:
        return text


@pytest.mark.e2e
def test_compare_reductions_match_the_offline_core(sim_bags):
    locked, offline_locked = sim_bags['locked']
    free, offline_free = sim_bags['free']
    out = run_cli(locked, free, '--compare', '--json')
    assert out.returncode == 0, out.stderr
    payload = strict_json(out.stdout)
    rows = {r['key']: r for r in payload['comparison']['rows']}
    for key in ('hic36', 'hic15', 'peak_force_n', 'peak_accel_mps2'):
        expected = 100.0 * (1.0 - getattr(offline_free, key) / getattr(offline_locked, key))
        assert rows[key]['reduction_pct'][0] is None
        # Each figure within APPROACH_LEFTOVERS of its offline one: the percentage within
        # 100 (free / locked) 2 APPROACH_LEFTOVERS points.
        ratio = getattr(offline_free, key) / getattr(offline_locked, key)
        assert abs(rows[key]['reduction_pct'][1] - expected) < \
            100 * ratio * 2 * APPROACH_LEFTOVERS, key
    assert rows['hic36']['reduction_pct'][1] > 30.0  # the free linkage does help
    # Both the offline and the monitor's figures are in the JSON, equal to round-off (the
    # same code on the same samples; JSON keeps every digit).
    first = payload['bags'][1]['impacts'][0]
    assert first['hic36'] == pytest.approx(first['monitor']['hic36'], rel=SHARED_CODE)
    assert payload['bags'][0]['impacts'][0]['threshold_nm'] is None  # inf: locked
    text = run_cli(locked, free, '--compare')
    assert text.returncode == 0 and 'reduction vs locked' in text.stdout


@pytest.mark.e2e
def test_text_csv_and_plots(sim_bags, tmp_path):
    locked, offline = sim_bags['locked']
    free, _ = sim_bags['free']
    out = run_cli(locked, free, '--csv', tmp_path / 'csv', '--plot', tmp_path / 'plots')
    assert out.returncode == 0, out.stderr
    assert 'HIC36' in out.stdout and 'monitor' in out.stdout
    import csv
    with open(tmp_path / 'csv' / 'impacts.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert rows[0]['bag'] == 'locked'
    assert rel(float(rows[0]['hic36']), offline.hic36) < APPROACH_LEFTOVERS
    # The ISO/TS 15066 columns, by hand: the skull and forehead's 130 N and 110 N/cm² over
    # the default 4 cm².
    force = float(rows[0]['peak_force_n'])
    assert rows[0]['pfl.region'] == 'skull_forehead' and rows[0]['pfl.area'] == 'temple'
    assert rows[0]['pfl.verdict'] == 'not permissible'
    assert rows[0]['pfl.within_limits'] == ('true' if force <= 130.0 else 'false')
    assert float(rows[0]['pfl.force_ratio']) == pytest.approx(force / 130.0, rel=1e-12)
    assert float(rows[0]['pfl.peak_pressure_pa']) == pytest.approx(force / 4e-4, rel=1e-12)
    assert float(rows[0]['pfl.energy_j']) == pytest.approx(force ** 2 / 3e5, rel=1e-12)
    assert 'ISO/TS 15066, skull and forehead (temple), transient contact: not permissible' \
        in out.stdout and 'p(AIS>=3)' in out.stdout
    with open(tmp_path / 'csv' / 'locked_impact1.csv', newline='') as stream:
        series = list(csv.DictReader(stream))
    peak = max(float(r['force_n']) for r in series if r['force_n'])
    assert rel(peak, offline.peak_force_n) < APPROACH_LEFTOVERS
    for image in ('locked_impact1.png', 'free_impact1.png', 'overlay.png'):
        data = (tmp_path / 'plots' / image).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000


@pytest.mark.e2e
def test_the_region_options_and_strict_json(sim_bags):
    locked, _ = sim_bags['locked']
    out = run_cli(locked, '--json', '--region', 'chest', '--area', 'pectoral_muscle',
                  '--contact-area', '0.001')
    assert out.returncode == 0, out.stderr
    first = strict_json(out.stdout)['bags'][0]['impacts'][0]
    pfl = first['pfl']
    assert (pfl['region'], pfl['area'], pfl['contact_area_m2']) == \
        ('chest', 'pectoral_muscle', 0.001)
    # The chest permits transient contact: twice its 140 N and 170 N/cm².
    assert pfl['limits_basis'] == 'transient' and pfl['force_limit_n'] == 280.0
    assert pfl['pressure_limit_pa'] == pytest.approx(340e4, rel=1e-15)
    assert pfl['force_ratio'] == pytest.approx(first['peak_force_n'] / 280.0, rel=1e-12)
    assert pfl['verdict'] == ('within limits' if pfl['within_limits'] else 'exceeds limits')
    assert 0.0 <= first['ais3_risk'] < 1.0
    assert first['threshold_nm'] is None  # inf, locked: null in strict JSON
    # The head's missing transient limit is null too.
    head = strict_json(run_cli(locked, '--json').stdout)['bags'][0]['impacts'][0]['pfl']
    assert head['transient_force_limit_n'] is None and head['verdict'] == 'not permissible'
    one_error_line(run_cli(locked, '--region', 'elbow'), "--region = 'elbow' is invalid",
                   "'skull_forehead'")
    one_error_line(run_cli(locked, '--region', 'face', '--area', 'temple'),
                   "--area = 'temple' is invalid", "'masticatory_muscle'")
    one_error_line(run_cli(locked, '--contact-area', '1'), '--contact-area = 1.0 m² is invalid')


@pytest.mark.e2e
def test_analyze_runs_without_rclpy(sim_bags):
    path, offline = sim_bags['free']
    blocked = ['rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'geometry_msgs', 'std_msgs',
               'sensor_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'builtin_interfaces']
    code = ('import sys\n'
            f'for name in {blocked!r}:\n'
            '    sys.modules[name] = None\n'
            'from safe_linkage.cli import main\n'
            f'status = main(["analyze", {str(path)!r}, "--json"])\n'
            f'assert not any(sys.modules.get(n) for n in {blocked!r})\n'
            'sys.exit(status)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    first = strict_json(out.stdout)['bags'][0]['impacts'][0]
    assert rel(first['hic36'], offline.hic36) < APPROACH_LEFTOVERS


# -- real accelerometers: a half-sine pulse ---------------------------------------------------


def half_sine_constant():
    """Return c with HIC = c * T * A^2.5 for a half-sine of length T and peak A [g]."""
    # Best window: symmetric, half-angle phi with tan(phi) = 5/3 phi (d/dphi of
    # sin^2.5(phi) / phi^1.5 vanishes); HIC = (2 T / pi) A^2.5 sin^2.5(phi) / phi^1.5.
    phi = brentq(lambda p: math.tan(p) - 5.0 / 3.0 * p, 0.5, 1.5)
    return 2.0 / math.pi * math.sin(phi) ** 2.5 / phi ** 1.5, 2.0 * phi / math.pi


def test_half_sine_constant():
    c, fraction = half_sine_constant()
    assert c == pytest.approx(0.414646, abs=2e-6)
    assert 0.6 < fraction < 0.8  # the window spans this share of the pulse


PULSE_A = 60.0  # g
PULSE_T = 0.010  # s
PULSE_START = 0.100  # s
RATE = 20000.0  # Hz
AXES = np.array([0.6, 0.0, 0.8])  # unit direction of the pulse


def pulse_samples(ringing=0.0):
    """Return times [s] and three-axis acceleration [g]: a half-sine, optional 5 kHz ringing."""
    t = np.arange(0, int(0.25 * RATE)) / RATE
    inside = (t >= PULSE_START) & (t <= PULSE_START + PULSE_T)
    a = np.where(inside, PULSE_A * np.sin(np.pi * (t - PULSE_START) / PULSE_T), 0.0)
    noise = np.where(inside, ringing * np.sin(2 * np.pi * 5000.0 * t), 0.0)
    return t, (a + noise)[:, None] * AXES[None, :]


def write_accel_bag(path, kind, ringing=0.0):
    t, xyz = pulse_samples(ringing)
    topic = '/sensor/imu' if kind == 'imu' else '/sensor/accel'
    with BagWriter(path) as bag:
        bag.add_topic(topic, 'sensor_msgs/msg/Imu' if kind == 'imu'
                      else 'geometry_msgs/msg/Vector3Stamped')
        for ti, (x, y, z) in zip(t.tolist(), xyz.tolist()):
            if kind == 'imu':
                msg = message('sensor_msgs/msg/Imu', header={'stamp': stamp(ti)},
                              linear_acceleration={'x': x, 'y': y, 'z': z})
            else:
                msg = message('geometry_msgs/msg/Vector3Stamped', header={'stamp': stamp(ti)},
                              vector={'x': x, 'y': y, 'z': z})
            bag.write(topic, serialize(msg), WALL0 + int(1e9 * ti) + 50_000)
    return topic


@pytest.mark.parametrize('kind', ['imu', 'vector3'])
def test_accelerometer_bag_half_sine_hic(tmp_path, kind):
    topic = write_accel_bag(tmp_path / kind, kind)
    out = run_cli(tmp_path / kind, '--topic-accel', topic, '--units', 'g', '--json')
    assert out.returncode == 0, out.stderr
    bag = strict_json(out.stdout)['bags'][0]
    assert bag['detection'] == 'acceleration' and bag['force_topic'] is None
    [impact] = bag['impacts']
    c, fraction = half_sine_constant()
    expected = c * PULSE_T * PULSE_A ** 2.5
    assert rel(impact['hic36'], expected) < 0.002
    assert rel(impact['hic15'], expected) < 0.002  # the window (7 ms) is under 15 ms
    assert impact['hic36_t1_s'] + impact['hic36_t2_s'] == pytest.approx(
        2 * PULSE_START + PULSE_T, abs=1e-4)
    assert impact['hic36_t2_s'] - impact['hic36_t1_s'] == pytest.approx(
        fraction * PULSE_T, abs=1e-4)
    assert rel(impact['peak_accel_mps2'], PULSE_A * G) < 1e-3
    assert impact['peak_force_n'] is None
    # Read in m/s² instead, the same numbers are g: HIC scales by g^-2.5.
    out = run_cli(tmp_path / kind, '--topic-accel', topic, '--json', '--accel-on', '49')
    plain = strict_json(out.stdout)['bags'][0]['impacts'][0]
    assert rel(plain['hic36'], expected * G ** -2.5) < 0.002


def test_cfc_1000_removes_ringing_on_uniform_data(tmp_path):
    topic = write_accel_bag(tmp_path / 'ringing', 'imu', ringing=15.0)
    raw = run_cli(tmp_path / 'ringing', '--topic-accel', topic, '--units', 'g', '--json')
    filtered = run_cli(tmp_path / 'ringing', '--topic-accel', topic, '--units', 'g',
                       '--cfc', '1000', '--json')
    assert raw.returncode == 0 and filtered.returncode == 0, filtered.stderr
    raw_i = strict_json(raw.stdout)['bags'][0]['impacts'][0]
    f_i = strict_json(filtered.stdout)['bags'][0]['impacts'][0]
    # 5 kHz lies well above the CFC 1000 corner (2077.5 Hz): a 2-pole Butterworth run
    # both ways passes 1 / (1 + (5000 / 2077.5)^4) = 3 % of it.
    assert raw_i['peak_accel_g'] > PULSE_A + 3.0
    # 1 %: what is left of the ringing, 3 % of 15 g = 0.45 g (0.75 % of the peak); the
    # 10 ms pulse itself (its energy below 100 Hz) passes unchanged to 1e-6.
    assert abs(f_i['peak_accel_g'] - PULSE_A) < 0.01 * PULSE_A
    c, _ = half_sine_constant()
    # HIC averages |a| over its 7 ms window, 35 periods of the 5 kHz ringing, whose
    # filtered remainder (0.75 % of the peak at most) then averages out: 1 % is its bound at
    # the peak, not averaged.
    assert rel(f_i['hic36'], c * PULSE_T * PULSE_A ** 2.5) < 0.01


@pytest.mark.e2e
def test_cfc_needs_uniform_sampling(sim_bags):
    path, _ = sim_bags['locked']  # 500 Hz away from contact, 20 kHz near it
    out = run_cli(path, '--cfc', '1000')
    assert out.returncode == 2
    lines = (out.stdout + out.stderr).splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: ')
    assert str(path) in lines[0] and 'uniform sampling' in lines[0]


# -- bad input ---------------------------------------------------------------------------------


def one_error_line(out, *expected):
    lines = (out.stdout + out.stderr).splitlines()
    assert out.returncode == 2, out
    assert len(lines) == 1, lines
    assert lines[0].startswith('error: ') and 'Traceback' not in lines[0]
    for text in expected:
        assert text in lines[0], lines[0]


@pytest.fixture(scope='module')
def bad_inputs(sim_bags, tmp_path_factory):
    root = tmp_path_factory.mktemp('bad')
    good, _ = sim_bags['locked']
    mcap = good / 'locked_0.mcap'
    cases = {}
    (root / 'empty').mkdir()
    cases['empty'] = (root / 'empty', 'empty folder')
    (root / 'notes.txt').write_text('not a bag\n')
    cases['not a bag file'] = (root / 'notes.txt', 'not an MCAP file')
    (root / 'folder').mkdir()
    (root / 'folder' / 'readme.md').write_text('hello\n')
    cases['not a bag folder'] = (root / 'folder', 'not a bag')
    cases['missing'] = (root / 'nowhere', 'no such bag')
    cut = root / 'cut_header.mcap'
    cut.write_bytes(mcap.read_bytes()[:12])
    cases['truncated to nothing'] = (cut, 'truncated MCAP')
    broken = root / 'broken'
    shutil.copytree(good, broken)
    data = bytearray((broken / 'locked_0.mcap').read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes(64)  # inside a chunk: its CRC no longer holds
    (broken / 'locked_0.mcap').write_bytes(bytes(data))
    cases['corrupted'] = (broken, 'damaged')
    wrong = root / 'wrong_meta'
    shutil.copytree(good, wrong)
    meta = (wrong / 'metadata.yaml').read_text()
    import yaml
    doc = yaml.safe_load(meta)
    doc['rosbag2_bagfile_information']['message_count'] += 5
    (wrong / 'metadata.yaml').write_text(yaml.safe_dump(doc))
    cases['metadata disagrees'] = (wrong, 'disagrees with the files')
    no_topics = root / 'no_topics'
    with BagWriter(no_topics) as bag:
        bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        bag.write('/clock', serialize(message('rosgraph_msgs/msg/Clock')), WALL0)
    cases['no needed topics'] = (no_topics, 'no acceleration topic /head/accel')
    return cases


@pytest.mark.e2e
@pytest.mark.parametrize('case', ['empty', 'not a bag file', 'not a bag folder', 'missing',
                                  'truncated to nothing', 'corrupted', 'metadata disagrees',
                                  'no needed topics'])
def test_bad_input_gives_one_error_line(bad_inputs, case):
    path, expected = bad_inputs[case]
    one_error_line(run_cli(path), str(path), expected)


@pytest.mark.e2e
def test_missing_named_force_topic(sim_bags):
    path, _ = sim_bags['locked']
    one_error_line(run_cli(path, '--topic-force', '/nope'), str(path), 'no force topic /nope')


@pytest.mark.e2e
def test_bag_cut_short_is_analysed_with_a_warning(sim_bags, tmp_path):
    good, offline = sim_bags['locked']
    data = (good / 'locked_0.mcap').read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:int(0.8 * len(data))])
    out = run_cli(cut, '--json')
    assert out.returncode == 0, out.stderr
    warnings = out.stderr.splitlines()
    assert warnings and all(w.startswith('warning: ') for w in warnings)
    assert any('not finalised' in w and 'skipped the last' in w for w in warnings)
    bag = strict_json(out.stdout)['bags'][0]
    assert bag['warnings']
    first = bag['impacts'][0]
    assert rel(first['hic36'], offline.hic36) < APPROACH_LEFTOVERS
    # The file and its analysis hold less than the whole recording.
    full = strict_json(run_cli(good, '--json').stdout)['bags'][0]
    assert bag['accel_samples'] < full['accel_samples']


def test_context_is_held_by_stamp_whatever_the_log_time(tmp_path):
    # Wall-time log, the simulation at half real time: the preload (tensor_motor/joint_states,
    # stamped) changes from 10 to 30 mm at 90 ms sim time, 10 ms before the pulse. Its
    # messages are logged late (a second after the impact) and in reverse order: the value
    # held at the impact's start stamp is the 30 mm one all the same. The unstamped
    # tensor_motor/position, logged at once and saying 10 mm, is not the context.
    path = tmp_path / 'mapped'
    t, xyz = pulse_samples()
    motor = []
    with BagWriter(path) as bag:
        for topic, kind in (('/sensor/imu', 'sensor_msgs/msg/Imu'),
                            ('/clock', 'rosgraph_msgs/msg/Clock'),
                            ('/tensor_motor/position', 'std_msgs/msg/Float64'),
                            ('/tensor_motor/joint_states', 'sensor_msgs/msg/JointState')):
            bag.add_topic(topic, kind)
        for k, (ti, row) in enumerate(zip(t.tolist(), xyz.tolist())):
            log = WALL0 + int(2e9 * ti) + 30_000
            msg = message('sensor_msgs/msg/Imu', header={'stamp': stamp(ti)},
                          linear_acceleration={'x': row[0], 'y': row[1], 'z': row[2]})
            bag.write('/sensor/imu', serialize(msg), log)
            if k % 100 == 0:  # every 5 ms
                x_so = 0.01 if ti < 0.09 else 0.03
                bag.write('/tensor_motor/position', serialize(message(
                    'std_msgs/msg/Float64', data=0.01)), log + 10_000)
                motor.append((ti, x_so))
                bag.write('/clock', serialize(message('rosgraph_msgs/msg/Clock',
                                                      clock=stamp(ti))), log + 20_000)
        late = WALL0 + int(2e9 * t[-1]) + 1_000_000_000
        for n, (ti, x_so) in enumerate(reversed(motor)):
            bag.write('/tensor_motor/joint_states', serialize(message(
                'sensor_msgs/msg/JointState', header={'stamp': stamp(ti)},
                name=['tensor_motor'], position=[x_so], velocity=[], effort=[])), late + n)
    analysis = analyze_bag(path, AnalyzeSettings(accel_topic='sensor/imu', units='g'))
    assert analysis.time_base == '/clock'
    [impact] = analysis.impacts
    assert impact.preload_m == 0.03
    assert impact.locked is None and impact.threshold_nm is None


@pytest.mark.e2e
def test_impacts_from_acceleration_on_a_simulated_bag(sim_bags):
    path, offline = sim_bags['free']
    analysis = analyze_bag(path, AnalyzeSettings(force_topic=''))
    assert analysis.detection == 'acceleration'
    assert rel(analysis.impacts[0].hic36, offline.hic36) < APPROACH_LEFTOVERS
    assert analysis.impacts[0].peak_force_n is None


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-v']))
