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
The impact monitor as its own process, fed by a sensor feeder process of its own.

The feeder (``monitor_feeder.py``) publishes a 10 kHz contact force and head acceleration
of a 10 ms half-sine, 1000 N and 60 g, stamped in sim time with ``/clock``; the expectations
are computed here from the same samples: HIC by brute force over every pair of samples,
the peak force as the largest sample.
"""

import json
import math
import signal
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from safe_linkage import names
from safe_linkage.analysis.analyze import analyze_bag
from safe_linkage.analysis.records import AnalyzeSettings
from safe_linkage.core.report import parse_status
from safe_linkage.nodes import topics
from support import monitor_feeder, NodeProcess, Process

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

FEEDER = monitor_feeder.__file__
BOUND = 0.2  # s, the monitor's max_delay in these tests (its default)


def brute_force_hic(t, accel_g, window=0.036, grid=2e-6):
    """
    HIC by brute force: every pair of points of a fine grid of the interpolated signal.

    HIC is of the linearly interpolated signal (in g) with its window anywhere; the grid
    (2 µs) stands for "anywhere". Only where the signal is not zero can a best window lie
    (time at zero acceleration lowers the average), so the grid spans that.
    """
    t = np.asarray(t, dtype=float)
    a = np.abs(np.asarray(accel_g, dtype=float))
    nonzero = np.flatnonzero(a > 0)
    lo, hi = t[max(nonzero[0] - 1, 0)], t[min(nonzero[-1] + 1, len(t) - 1)]
    tg = np.arange(lo, hi + grid / 2, grid)
    ag = np.interp(tg, t, a)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (ag[1:] + ag[:-1]) * grid)))
    best = 0.0
    for i in range(len(tg) - 1):
        j = np.arange(i + 1, min(len(tg), i + 1 + int(window / grid)))
        dt = tg[j] - tg[i]
        best = max(best, float(np.max(dt * ((cum[j] - cum[i]) / dt) ** 2.5)))
    return best


def feeder_process(tmp_path, plan, name='feeder'):
    """Start the feeder process with its plan."""
    path = tmp_path / f'{name}.json'
    path.write_text(json.dumps(plan))
    return Process([sys.executable, FEEDER, path], name=name, logs=tmp_path)


def listen(graph):
    """Return the lists the reports and the monitor's /diagnostics statuses go to."""
    reports = graph.collect(DiagnosticArray, names.IMPACT_REPORT, topics.REPORT_QOS,
                            lambda m: [parse_status(s) for s in m.status])
    status = graph.collect(DiagnosticArray, names.DIAGNOSTICS, topics.COMMAND_QOS,
                           lambda m: {s.name: parse_status(s) for s in m.status
                                      if s.name.startswith('impact_monitor')})
    return reports, status


def flat(reports):
    return [r for batch in reports for r in batch]


def report_of(reports, run):
    """Return the one report of the run (its pulse starts after t0), or fail naming it."""
    r = monitor_feeder.run_settings(run)
    found = [x for x in flat(reports) if r['t0'] <= x['start_s'] < r['t0'] + 0.9]
    assert len(found) == 1, (r['t0'], [(x['start_s'], x['message']) for x in flat(reports)])
    return found[0]


def expected(run):
    tf, force, ta, accel = monitor_feeder.samples(run)
    ok = np.isfinite(accel)
    return brute_force_hic(ta[ok], accel[ok]), float(np.max(force))


def start_pair(tmp_path, graph, procs, plan, *params):
    monitor = NodeProcess(tmp_path, 'impact_monitor', 'use_sim_time:=true', *params)
    procs.append(monitor)
    assert graph.spin_until(lambda: graph.has_nodes('impact_monitor')), monitor.output()
    feeder = feeder_process(tmp_path, plan)
    procs.append(feeder)
    return monitor, feeder


def test_the_arrival_order_no_longer_decides_the_answer(tmp_path, graph, procs):
    """In step, either stream up to the bound late, randomly interleaved: the same HIC36."""
    orders = ([{'order': 'step'}] * 3
              + [{'order': late, 'delay': d} for late in ('accel_late', 'force_late')
                 for d in (0.06, BOUND - 0.001)]
              + [{'order': 'random', 'seed': s} for s in range(5)])
    runs = [dict(o, t0=1.0 + k) for k, o in enumerate(orders)]
    reports, _ = listen(graph)
    start_pair(tmp_path, graph, procs, {'runs': runs})
    assert graph.spin_until(lambda: len(flat(reports)) >= len(runs), timeout=180), \
        [x['message'] for x in flat(reports)]
    hic36, peak = expected(runs[0])
    assert 100.0 < hic36 < 130.0  # the 10 ms, 60 g half-sine: about 115.6
    got = []
    for run in runs:
        rep = report_of(reports, run)
        # 1 %: the bound (the brute force's 2 µs grid is far finer). 0.5 %: the
        # peak force is a sample of the feeder's.
        assert rep['hic36'] == pytest.approx(hic36, rel=0.01), (run, rep['message'])
        assert rep['peak_force_n'] == pytest.approx(peak, rel=0.005), run
        assert rep['measured'] is True and rep['problems'] == '', (run, rep['problems'])
        assert rep['accel_rate_hz'] == pytest.approx(10000.0, rel=1e-6)
        assert rep['accel_missing'] == rep['force_missing'] == 0
        got.append(rep['hic36'])
        print(f'{run["order"]:>10} {run.get("delay", 0.0):6.3f} s: HIC36 {rep["hic36"]:.4f} '
              f'(brute force {hic36:.4f}), peak force {rep["peak_force_n"]:.2f} N')
    # The same samples in any order give the same figures, to rounding of the stamps.
    assert max(got) - min(got) <= 1e-9 * hic36, got


def test_what_is_missing_or_bad_is_reported_never_hic_zero_at_ok(tmp_path, graph, procs):
    runs = [
        {'t0': 1.0, 'accel_stop': 0.025},                   # stops at the pulse's peak
        {'t0': 2.0, 'accel_gap': [0.0225, 0.0275]},          # 5 ms inside the pulse
        {'t0': 3.0, 'accel_rate': 1000.0},                  # a 1 kHz accelerometer
        {'t0': 4.0, 'accel_nan': [240, 241, 250]},          # NaN samples in the pulse
        {'t0': 5.0, 'order': 'accel_late', 'delay': 2 * BOUND, 'post': 0.6},
        {'t0': 6.0, 'accel': False},                        # no acceleration at all
    ]
    reports, _ = listen(graph)
    start_pair(tmp_path, graph, procs, {'runs': runs})
    assert graph.spin_until(lambda: len(flat(reports)) >= len(runs), timeout=180), \
        [x['message'] for x in flat(reports)]
    error, warn = DiagnosticStatus.ERROR[0], DiagnosticStatus.WARN[0]
    for run in runs:
        rep = report_of(reports, run)
        # Every one is an impact of 1000 N; none is OK.
        assert rep['peak_force_n'] == pytest.approx(1000.0, rel=0.005), run
        assert rep['level'] >= warn and rep['problems'], (run, rep['message'])
    stopped, gap, slow, nans, late, absent = (report_of(reports, r) for r in runs)
    for name, rep in zip(('stopped', 'gap', 'slow', 'nans', 'late', 'absent'),
                         (stopped, gap, slow, nans, late, absent)):
        print(f'{name:>8}: {rep["message"]}')
    for rep in (stopped, late, absent):
        assert math.isnan(rep['hic36']) and rep['measured'] is False
        assert rep['level'] == error and 'HIC not measured' in rep['problems']
        assert 'not measured' in rep['message']
    assert 'covers only' in stopped['problems']
    assert 'no head acceleration' in absent['problems']
    # The gap: 50 samples missing, inside the HIC window; HIC of what arrived.
    assert gap['accel_missing'] == 50 and 'gap' in gap['problems']
    assert gap['hic36_gap_s'] == pytest.approx(0.0051, rel=1e-3)
    assert gap['hic36'] == pytest.approx(expected(runs[1])[0], rel=0.01)
    assert slow['accel_rate_hz'] == pytest.approx(1000.0, rel=1e-6)
    assert 'below min_accel_rate' in slow['problems']
    assert slow['hic36'] == pytest.approx(expected(runs[2])[0], rel=0.01)
    assert nans['accel_not_finite_in_event'] == 3 and nans['accel_missing'] == 3
    assert nans['hic36'] == pytest.approx(expected(runs[3])[0], rel=0.01)


def test_no_acceleration_stream_is_warned_on_diagnostics_with_bounded_memory(
        tmp_path, graph, procs):
    run = {'t0': 1.0, 'accel': False, 'pre': 0.5, 'post': 1.5, 'realtime': True}
    reports, status = listen(graph)
    start_pair(tmp_path, graph, procs, {'runs': [run]}, 'stream_timeout:=0.5')

    def streams():
        return [s['impact_monitor: streams'] for s in status if 'impact_monitor: streams' in s]

    assert graph.spin_until(lambda: flat(reports), timeout=120)
    rep = flat(reports)[0]
    assert math.isnan(rep['hic36']) and rep['level'] == DiagnosticStatus.ERROR[0]
    assert rep['peak_force_n'] == pytest.approx(1000.0, rel=0.005)
    assert graph.spin_until(
        lambda: any('head/accel' in s['message'] and 'absent' in s['message']
                    and s['level'] == DiagnosticStatus.WARN[0] for s in streams()))
    # The force stream stops when the run is sent: once all of it is in, stalled, named
    # with its age.
    sent = len(monitor_feeder.samples(run)[0])
    assert graph.spin_until(lambda: any(
        'contact/wrench: stalled' in s['message'] and s['force_messages'] == sent
        for s in streams()), timeout=60), [(s['force_messages'], s['message'])
                                           for s in streams()[-3:]]
    seen = [s['force_buffered'] for s in streams()]
    r = monitor_feeder.run_settings(run)
    # Held at most: the impact (pulse + merge window + margins) and the delay bound it
    # waits for acceleration; out of impacts, the 5 ms margin.
    bound = (r['duration'] + 0.036 + 2 * 0.005 + BOUND) * r['rate'] + 2
    assert len(seen) >= 2 and max(seen) <= bound, seen
    assert seen[-1] <= 0.005 * r['rate'] + 2
    last = [s['impact_monitor: last impact'] for s in status
            if 'impact_monitor: last impact' in s][-1]
    assert last['level'] == DiagnosticStatus.ERROR[0] and 'not measured' in last['message']


def test_imu_in_g_with_cfc_1000_agrees_with_analyze_of_the_same_samples(tmp_path, graph,
                                                                        procs):
    from rclpy.serialization import serialize_message
    from safe_linkage.bag import BagWriter
    from safe_linkage.nodes import convert
    from sensor_msgs.msg import Imu
    from geometry_msgs.msg import WrenchStamped

    run = {'t0': 1.0, 'pre': 0.05, 'post': 0.1, 'noise_g': 2.0, 'ring_g': 10.0, 'seed': 7}
    tf, force, ta, accel = monitor_feeder.samples(run)
    bag = tmp_path / 'same'
    with BagWriter(bag) as writer:
        writer.add_topic('/head/accel', 'sensor_msgs/msg/Imu')
        writer.add_topic('/contact/wrench', 'geometry_msgs/msg/WrenchStamped')
        for t, a in zip(ta, accel):
            msg = Imu()
            msg.header.stamp = convert.stamp(t)
            msg.linear_acceleration.y = float(a)
            writer.write('/head/accel', serialize_message(msg), int(round(t * 1e9)))
        for t, f in zip(tf, force):
            msg = WrenchStamped()
            msg.header.stamp = convert.stamp(t)
            msg.wrench.force.y = float(f)
            writer.write('/contact/wrench', serialize_message(msg), int(round(t * 1e9)))
    offline = analyze_bag(bag, AnalyzeSettings(units='g', cfc=1000.0))
    assert len(offline.impacts) == 1
    want = offline.impacts[0]
    reports, _ = listen(graph)
    start_pair(tmp_path, graph, procs,
               {'runs': [run], 'accel_type': 'Imu', 'units': 'g'},
               'accel_type:=Imu', 'units:=g', 'cfc:=1000.0')
    assert graph.spin_until(lambda: flat(reports), timeout=120)
    rep = flat(reports)[0]
    # The bag's whole record and the monitor's impact (with 20 ms either side) are filtered
    # by the same zero-phase filter; its memory (about 0.1 ms) dies out long before, so
    # only rounding (and stamps through nanoseconds) separates them: 1e-6 relative.
    assert rep['hic36'] == pytest.approx(want.hic36, rel=1e-6)
    assert rep['peak_accel_mps2'] == pytest.approx(want.peak_accel_mps2, rel=1e-6)
    assert rep['peak_force_n'] == pytest.approx(want.peak_force_n, rel=1e-9)
    # The filter did something: unfiltered, the 10 g ringing at 3 kHz (above the 2 kHz
    # corner) raises the peak acceleration by more than 3 %.
    raw = analyze_bag(bag, AnalyzeSettings(units='g')).impacts[0]
    assert raw.peak_accel_mps2 > 1.03 * want.peak_accel_mps2


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_during_a_contact_reports_the_open_impact_as_truncated(tmp_path, graph, procs,
                                                                      sig):
    run = {'t0': 1.0, 'hold': 60.0, 'rate': 1000.0, 'realtime': True}
    reports, status = listen(graph)
    monitor, _ = start_pair(tmp_path, graph, procs, {'runs': [run]})
    assert graph.spin_until(lambda: any(
        s.get('impact_monitor: streams', {}).get('event_open') is True for s in status)), \
        monitor.output()
    assert not flat(reports)
    assert monitor.stop(sig) == 0, monitor.output()
    assert graph.spin_until(lambda: flat(reports), timeout=10), monitor.output()
    rep = flat(reports)[0]
    assert rep['truncated'] is True and 'monitor stopped' in rep['problems']
    assert rep['peak_force_n'] == pytest.approx(100.0, rel=1e-9)
    assert 'Traceback' not in monitor.output()
