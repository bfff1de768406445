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

"""Contact phases, cut-off phases, and the streaming event detector against its definition."""

import numpy as np
import pytest
from safe_linkage import load_scenario, simulate
from safe_linkage.core.events import (contact_phases, detect_events, DetectorSettings,
                                      EventDetector)
from safe_linkage.core.injury import hic


def test_complete_and_cut_off_phases_are_told_apart():
    t = np.arange(10) * 1e-3
    accel = np.zeros(10)
    whole = contact_phases(t, [0, 5, 9, 3, 0, 0, 0, 0, 0, 0], accel)
    assert len(whole) == 1 and not whole[0].truncated
    end = contact_phases(t, [0, 5, 9, 3, 0, 0, 0, 2, 4, 6], accel)
    assert [p.truncated for p in end] == [False, True]
    assert end[1].peak_force_n == 6.0 and end[1].end_s == t[-1]
    start = contact_phases(t, [7, 5, 0, 0, 0, 0, 0, 0, 0, 0], accel)
    assert start[0].truncated


def test_a_run_ending_inside_the_contact_is_marked_truncated():
    full = simulate(load_scenario('reference_arm', {'impact.duration': 0.05}))
    assert not full.summary.contact_truncated
    assert not any(p.truncated for p in full.phases)
    # The free reference arm's first contact peaks after 4 ms (the full run says when), so
    # a 4 ms run ends inside its rise: cut off, its largest force the last one it has, and
    # short of the whole contact's peak.
    first = full.phases[0]
    assert first.peak_force_time_s > 0.004
    short = simulate(load_scenario('reference_arm', {'impact.duration': 0.004}))
    assert short.summary.contact_truncated
    assert short.phases[-1].truncated
    assert short.summary.peak_force_n == short.series.contact_force[-1]
    assert short.series.t[-1] == 0.004
    assert short.summary.peak_force_n < first.peak_force_n


# -- the streaming event detector -------------------------------------------------------

RATE = 20000.0  # Hz


def pulse_train(pulses, length=0.3, rate=RATE):
    """Force and acceleration of half-sine pulses ``(start, duration, peak force)``."""
    t = np.arange(int(length * rate)) / rate
    force = np.zeros_like(t)
    for start, duration, peak in pulses:
        inside = (t >= start) & (t <= start + duration)
        force[inside] = peak * np.sin(np.pi * (t[inside] - start) / duration)
    return t, force, force / 3.25  # a free head of 3.25 kg


def reference_events(t, force, accel, s):
    """
    Events written out from the settings' definitions, for whole arrays.

    On above on_threshold, off below off_threshold; a contact starting within the merge
    window of the last on-sample joins the event; figures over [start - margin,
    last on-sample + margin].
    """
    contacts, on = [], False
    for ti, fi in zip(t, force):
        if on:
            if fi < s.off_threshold:
                on = False
            else:
                contacts[-1][1] = ti
        elif fi > s.on_threshold:
            on = True
            contacts.append([ti, ti])
    events = []
    for start, end in contacts:
        if events and start - events[-1][1] <= s.merge_window:
            events[-1][1] = end
            events[-1][2] += 1
        else:
            events.append([start, end, 1])
    out = []
    for start, end, n in events:
        w = (t >= start - s.margin) & (t <= end + s.margin)
        out.append((start, end, n, float(np.max(force[w])),
                    hic(t[w], accel[w], 0.036).value))
    return out


def feed(detector, t, force, accel, lag=0):
    """Stream the samples as a monitor gets them: acceleration ``lag`` samples late."""
    events = []
    for i in range(len(t) + lag):
        if i < len(t):
            events += detector.add_force(t[i], force[i])
        if i >= lag:
            events += detector.add_accel(t[i - lag], accel[i - lag])
    return events + detector.flush()


def summary(events):
    return [(e.start_s, e.end_s, e.contacts, e.peak_force_n, e.hic36) for e in events]


PULSES = [(0.010, 0.004, 900.0), (0.030, 0.002, 60.0),   # a rebound 16 ms after: merged
          (0.120, 0.005, 400.0),                          # 85 ms later: an event of its own
          (0.200, 0.006, 4.0)]                            # never above on_threshold


def test_streaming_equals_batch_and_the_written_out_definition():
    t, force, accel = pulse_train(PULSES)
    settings = DetectorSettings()
    batch = detect_events(t, force, t, accel, settings)
    want = reference_events(t, force, accel, settings)
    assert [e[:3] for e in summary(batch)] == [w[:3] for w in want]
    # The same arithmetic on the same samples: equal to rounding.
    got = [x for e in summary(batch) for x in e[3:]]
    assert got == pytest.approx([x for w in want for x in w[3:]], rel=1e-12)
    assert [e.contacts for e in batch] == [2, 1] and [e.index for e in batch] == [1, 2]
    # Streamed live, the acceleration arriving up to 3 ms behind the force: the same.
    for lag in (0, 7, 60):
        assert summary(feed(EventDetector(settings), t, force, accel, lag)) == summary(batch)


def test_hysteresis_holds_a_contact_between_the_thresholds():
    settings = DetectorSettings(on_threshold=5.0, off_threshold=2.0, merge_window=0.0)
    t = np.arange(12) * 1e-3
    # Dips to 3 N (between the thresholds) do not end the contact; 1 N does.
    force = [0, 6, 3, 6, 3, 1, 0, 6, 4, 1, 0, 0]
    events = detect_events(t, force, t, np.zeros(12), settings)
    assert [(e.start_s, e.end_s, e.contacts) for e in events] == [
        (t[1], t[4], 1), (t[7], t[8], 1)]
    # With no hysteresis (off = on), the dip at 3 N splits the first contact in two.
    plain = detect_events(t, force, t, np.zeros(12),
                          DetectorSettings(on_threshold=5.0, off_threshold=5.0,
                                           merge_window=0.0))
    assert [(e.start_s, e.end_s) for e in plain] == [(t[1], t[1]), (t[3], t[3]),
                                                     (t[7], t[7])]


def test_rebounds_inside_the_merge_window_merge_and_outside_do_not():
    t, force, accel = pulse_train([(0.01, 0.003, 500.0), (0.04, 0.003, 200.0)])
    # The second contact starts 27 ms after the first one's last on-sample.
    assert len(detect_events(t, force, t, accel, DetectorSettings(merge_window=0.036))) == 1
    assert len(detect_events(t, force, t, accel, DetectorSettings(merge_window=0.02))) == 2


def test_a_run_ending_in_contact_gives_a_truncated_event():
    t, force, accel = pulse_train([(0.09, 0.02, 500.0)], length=0.1)
    events = detect_events(t, force, t, accel)
    assert len(events) == 1 and events[0].truncated


def test_memory_stays_bounded_over_a_long_stream():
    detector = EventDetector()
    settings = detector.settings
    bound = int(settings.margin * RATE) + 2
    sizes = []
    # 10^6 samples with no contact: 5e5 on each stream, 25 s at 20 kHz.
    for i in range(500_000):
        ti = i / RATE
        detector.add_force(ti, 0.5)
        detector.add_accel(ti, (0.1, 0.0, 0.0))
        if i % 50_000 == 0:
            sizes.append((len(detector._force.t), len(detector._accel.t)))
    assert max(max(s) for s in sizes) <= bound
    assert detector.force_counts.accepted == detector.accel_counts.accepted == 500_000
    # One stream stalled (a dead accelerometer topic, then a dead force topic): neither
    # buffer grows beyond the margin (and the delay bound for acceleration running ahead).
    stalled = EventDetector()
    for i in range(100_000):
        stalled.add_force(i / RATE, 0.5)
    assert len(stalled._force.t) <= bound
    ahead = EventDetector()
    for i in range(100_000):
        ahead.add_accel(i / RATE, 0.1)
    assert len(ahead._accel.t) <= int((settings.margin + settings.max_delay) * RATE) + 2


def test_bad_samples_are_counted_and_skipped_not_fatal():
    t, force, accel = pulse_train(PULSES[:1], length=0.06)
    clean = summary(detect_events(t, force, t, accel))
    detector = EventDetector()
    events = []
    for i in range(len(t)):
        events += detector.add_force(t[i], force[i])
        events += detector.add_accel(t[i], accel[i])
        if i == 100:
            events += detector.add_force(t[i], 1e4)         # the same time again
            events += detector.add_force(t[i] - 1e-3, 1e4)  # from the past
            events += detector.add_force(float('nan'), 1e4)
            events += detector.add_force(t[i] + 1e-6, float('inf'))
            events += detector.add_accel(t[i], (float('nan'), 0.0, 0.0))
            events += detector.add_accel(t[i] - 1e-3, 1e3)
            events += detector.add_accel(t[i], 1e3)
    events += detector.flush()
    assert summary(events) == clean
    f, a = detector.force_counts, detector.accel_counts
    assert (f.accepted, f.duplicated, f.out_of_order, f.not_finite) == (len(t), 1, 1, 2)
    assert (a.accepted, a.duplicated, a.out_of_order, a.not_finite) == (len(t), 1, 1, 1)


# -- order-free pairing, what is missing, data quality --------------------------------------

def merged(t, force, accel, keys_f, keys_a):
    """Feed both streams merged by publication keys (each stream stays in its order)."""
    detector = EventDetector()
    order = np.argsort(np.concatenate((keys_f, keys_a)), kind='stable')
    n = len(t)
    events = []
    for i in order:
        if i < n:
            events += detector.add_force(t[i], force[i])
        else:
            events += detector.add_accel(t[i - n], accel[i - n])
    return events + detector.flush(), detector


def test_arrival_order_and_delay_within_the_bound_do_not_change_the_events():
    t, force, accel = pulse_train(PULSES)
    want = summary(detect_events(t, force, t, accel))
    bound = DetectorSettings().max_delay
    rng = np.random.default_rng(16)
    for delay in (0.0, 0.06, bound - 1e-3):
        for late in ('force', 'accel'):
            kf = t + (delay if late == 'force' else 0.0)
            ka = t + (delay if late == 'accel' else 0.0)
            events, _ = merged(t, force, accel, kf, ka)
            assert summary(events) == want, (late, delay)
    for _ in range(5):
        # A random merge of the two in-order streams: a random walk of the lag.
        pick = rng.permutation(np.r_[np.zeros(len(t)), np.ones(len(t))])
        keys = np.arange(2 * len(t), dtype=float)
        events, _ = merged(t, force, accel, keys[pick == 0], keys[pick == 1])
        assert summary(events) == want


def test_acceleration_later_than_the_bound_gives_hic_nan_and_says_why():
    t, force, accel = pulse_train(PULSES[:1], length=0.6)
    bound = DetectorSettings().max_delay
    events, _ = merged(t, force, accel, t, t + bound + 0.05)
    assert len(events) == 1
    e = events[0]
    assert np.isnan(e.hic36) and not e.measured
    assert e.peak_force_n == pytest.approx(900.0, rel=1e-3)
    assert any('HIC not measured' in p for p in e.problems)


def test_no_acceleration_reports_the_impact_with_hic_nan():
    t, force, _ = pulse_train(PULSES[:1], length=0.1)
    events = detect_events(t, force, [], np.zeros((0, 3)))
    assert len(events) == 1
    assert np.isnan(events[0].hic36) and events[0].peak_force_n == pytest.approx(900, rel=1e-3)
    assert 'no head acceleration' in events[0].problems[0]


def test_acceleration_stopping_mid_contact_gives_hic_nan():
    t, force, accel = pulse_train(PULSES[:1], length=0.3)
    stop = t < 0.012
    events = detect_events(t, force, t[stop], accel[stop])
    assert len(events) == 1 and np.isnan(events[0].hic36)
    assert 'covers only' in ' '.join(events[0].problems)


def test_force_stopping_mid_contact_closes_a_truncated_event():
    t, force, accel = pulse_train(PULSES[:1], length=0.5)
    stop = t < 0.012
    detector = EventDetector()
    events = []
    for i in range(len(t)):
        if stop[i]:
            events += detector.add_force(t[i], force[i])
        events += detector.add_accel(t[i], accel[i])
    assert len(events) == 1 and events[0].truncated
    assert 'contact force stopped' in ' '.join(events[0].problems)


def test_a_gap_inside_the_pulse_is_counted_and_flagged():
    t, force, accel = pulse_train([(0.01, 0.010, 1000.0)], length=0.1, rate=10000.0)
    keep = ~((t >= 0.0125) & (t < 0.0175))   # 5 ms, 50 samples
    e, = detect_events(t, force, t[keep], accel[keep])
    assert e.accel.missing == 50 and e.accel.rate_hz == pytest.approx(10000.0, rel=1e-6)
    assert e.force.missing == 0
    assert e.hic36_gap_s == pytest.approx(0.0051, rel=1e-6)
    assert np.isfinite(e.hic36)
    assert any('gap' in p for p in e.problems)


def test_a_slow_acceleration_stream_is_flagged_and_nan_samples_are_counted():
    t, force, accel = pulse_train([(0.01, 0.010, 1000.0)], length=0.1, rate=10000.0)
    slow = np.arange(len(t)) % 10 == 0   # 1 kHz
    e, = detect_events(t, force, t[slow], accel[slow])
    assert e.accel.rate_hz == pytest.approx(1000.0, rel=1e-6) and e.accel.missing == 0
    assert any('below min_accel_rate' in p for p in e.problems)
    bad = accel.copy()
    bad[[140, 141, 150]] = np.nan
    e, = detect_events(t, force, t, bad)
    assert e.accel.not_finite == 3 and e.accel.missing == 3
    assert np.isfinite(e.hic36) and e.problems


def test_cfc_in_the_detector_equals_filtering_the_whole_record():
    from safe_linkage.core.injury import cfc_filter
    t, force, accel = pulse_train([(0.05, 0.010, 1000.0)], length=0.2)
    rng = np.random.default_rng(3)
    noisy = accel + 20.0 * rng.standard_normal(len(t))
    whole = cfc_filter(t, noisy, 1000.0)
    want, = detect_events(t, force, t, whole)
    got, = detect_events(t, force, t, noisy, DetectorSettings(cfc=1000.0))
    # The filter's memory (time constant about 0.1 ms) has died out over the 20 ms of
    # context, so only rounding separates the two: 1e-9 relative.
    assert got.hic36 == pytest.approx(want.hic36, rel=1e-9)
    assert got.peak_accel_mps2 == pytest.approx(want.peak_accel_mps2, rel=1e-9)
    raw, = detect_events(t, force, t, noisy)
    assert abs(raw.peak_accel_mps2 - got.peak_accel_mps2) > 1.0  # the filter did something


def test_an_endless_contact_is_cut_and_memory_stays_bounded():
    settings = DetectorSettings(max_event=0.5)
    detector = EventDetector(settings)
    events = []
    sizes = []
    for i in range(int(2.2 * RATE)):
        ti = i / RATE
        events += detector.add_force(ti, 100.0)
        events += detector.add_accel(ti, 10.0)
        sizes.append(max(detector.buffered))
    assert len(events) == 4 and all(e.truncated for e in events)
    assert max(sizes) <= int((settings.max_event + settings.max_delay + 0.01) * RATE)


def test_a_later_long_contact_gets_the_acceleration_of_its_whole_duration():
    # A short first impact, then a 100 ms second contact 0.2 s later, the acceleration
    # arriving 0.15 s behind the force: the second event's HIC is that of all its samples.
    t, force, accel = pulse_train([(0.01, 0.004, 900.0), (0.2, 0.1, 80.0)], length=0.6)
    events, _ = merged(t, force, accel, t, t + 0.15)
    assert len(events) == 2 and not events[1].problems
    second = events[1]
    w = (t >= second.start_s - 0.005) & (t <= second.end_s + 0.005)
    assert second.duration_s > 0.09
    assert second.hic36 == pytest.approx(hic(t[w], accel[w], 0.036).value, rel=1e-12)
