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
Contact events: the phases during which the tip presses on the head, and impact events.

``contact_phases`` splits a whole simulated series into runs of contact. ``EventDetector``
finds impact events in live streams (force with hysteresis; rebounds within the HIC window
belong to the same event) with bounded memory, for the monitor node; ``detect_events`` runs
the same detector over whole recordings, for the bag analysis, so both report alike.
"""

import bisect
from dataclasses import dataclass
import math
from typing import List, Tuple

import numpy as np

__all__ = ['ContactPhase', 'contact_phases', 'ImpactEvent', 'DetectorSettings', 'SampleCounts',
           'EventDetector', 'detect_events']


@dataclass(frozen=True)
class ContactPhase:
    """
    One uninterrupted contact.

    Attributes
    ----------
    start_s, end_s
        First and last sample time with a positive contact force [s].
    peak_force_n
        Largest contact force in the phase [N].
    peak_force_time_s
        When it occurred [s].
    peak_accel_mps2
        Largest head acceleration magnitude in the phase [m/s²].
    truncated
        Whether the record cuts the phase off: the force is still above the threshold at
        its first or last sample. The phase's figures are then only what the record holds
        (its true peak may lie outside), never final ones.

    """

    start_s: float
    end_s: float
    peak_force_n: float
    peak_force_time_s: float
    peak_accel_mps2: float
    truncated: bool = False


def contact_phases(time: np.ndarray, force: np.ndarray, accel: np.ndarray,
                   threshold: float = 0.0) -> List[ContactPhase]:
    """
    Split a recording into contact phases: runs of samples with force above ``threshold``.

    Parameters
    ----------
    time
        Sample times [s].
    force
        Contact force [N].
    accel
        Head acceleration [m/s²] (1-D, or 2-D samples x axes for the resultant).
    threshold
        Force above which the tip counts as touching [N].

    Returns
    -------
    list of ContactPhase
        The phases in time order; one still on at the first or last sample is marked
        ``truncated``.

    """
    t = np.asarray(time, dtype=float)
    f = np.asarray(force, dtype=float)
    a = np.asarray(accel, dtype=float)
    mag = np.abs(a) if a.ndim == 1 else np.sqrt(np.sum(a * a, axis=1))
    touching = np.concatenate(([False], f > threshold, [False]))
    edges = np.flatnonzero(np.diff(touching.astype(np.int8)))
    phases = []
    for start, stop in zip(edges[::2], edges[1::2]):
        k = start + int(np.argmax(f[start:stop]))
        cut = bool(start == 0 or stop == f.shape[0])
        phases.append(ContactPhase(float(t[start]), float(t[stop - 1]), float(f[k]),
                                   float(t[k]), float(np.max(mag[start:stop])), cut))
    return phases


@dataclass(frozen=True)
class ImpactEvent:
    """
    One impact as the monitor and the bag analysis see it: a contact and its rebounds.

    Attributes
    ----------
    index
        Running number of the event, from 1.
    start_s, end_s
        First and last force sample above the on-threshold [s].
    hic36, hic36_t1_s, hic36_t2_s
        HIC with a 36 ms window over the event's acceleration, and its window [-, s, s].
    hic15, hic15_t1_s, hic15_t2_s
        The same with a 15 ms window.
    peak_force_n
        Largest contact force [N].
    peak_force_time_s
        When it occurred [s].
    peak_accel_mps2
        Largest head acceleration magnitude [m/s²].
    contacts
        Number of separate contacts merged into the event (rebounds inside the window).
    truncated
        True when the data ended while the force was still above the off-threshold, so the
        figures may not be final.

    """

    index: int
    start_s: float
    end_s: float
    hic36: float
    hic36_t1_s: float
    hic36_t2_s: float
    hic15: float
    hic15_t1_s: float
    hic15_t2_s: float
    peak_force_n: float
    peak_force_time_s: float
    peak_accel_mps2: float
    contacts: int
    truncated: bool = False

    @property
    def duration_s(self) -> float:
        """Return the time from the first to the last sample above the on-threshold [s]."""
        return self.end_s - self.start_s


@dataclass(frozen=True)
class DetectorSettings:
    """
    How contact events are found in force and acceleration streams.

    Parameters
    ----------
    on_threshold
        Force above which a contact starts [N].
    off_threshold
        Force below which it ends [N] (hysteresis), at most ``on_threshold``.
    merge_window
        A new contact within this time of the last one's end belongs to the same event
        [s] (the HIC36 window: its rebounds count in its HIC).
    margin
        Acceleration kept before the start and after the end of an event [s].

    """

    on_threshold: float = 5.0
    off_threshold: float = 2.0
    merge_window: float = 0.036
    margin: float = 0.005

    def __post_init__(self) -> None:
        from safe_linkage.core.errors import check_range
        check_range('on_threshold', 'N', self.on_threshold, 0.0, 1e7, low_open=True)
        check_range('off_threshold', 'N', self.off_threshold, 0.0, self.on_threshold)
        check_range('merge_window', 's', self.merge_window, 0.0, 10.0)
        check_range('margin', 's', self.margin, 0.0, 1.0)


@dataclass
class SampleCounts:
    """Samples the detector set aside, by reason (never fatal)."""

    accepted: int = 0
    out_of_order: int = 0
    duplicated: int = 0
    not_finite: int = 0


class _Stream:
    """A time-ordered sample buffer that counts and drops bad samples."""

    def __init__(self, width: int) -> None:
        self.t: List[float] = []
        self.v: List[tuple] = []
        self.width = width
        self.counts = SampleCounts()
        self.last = -np.inf

    def add(self, t: float, values: tuple) -> bool:
        if not (math.isfinite(t) and all(math.isfinite(x) for x in values)):
            self.counts.not_finite += 1
            return False
        if t == self.last:
            self.counts.duplicated += 1
            return False
        if t < self.last:
            self.counts.out_of_order += 1
            return False
        self.last = t
        self.t.append(t)
        self.v.append(values)
        self.counts.accepted += 1
        return True

    def drop_before(self, t: float) -> None:
        k = bisect.bisect_left(self.t, t)
        if k:
            del self.t[:k]
            del self.v[:k]

    def window(self, t0: float, t1: float) -> Tuple[np.ndarray, np.ndarray]:
        lo = bisect.bisect_left(self.t, t0)
        hi = bisect.bisect_right(self.t, t1)
        return (np.array(self.t[lo:hi], dtype=float),
                np.array(self.v[lo:hi], dtype=float).reshape(hi - lo, self.width))


class EventDetector:
    """
    Find impact events in streams of contact force and head acceleration, sample by sample.

    Feed force and acceleration samples as they come (each stream in time order; bad,
    duplicated and out-of-order samples are counted in :attr:`force_counts` and
    :attr:`accel_counts` and skipped); :meth:`add_force` and :meth:`add_accel` return the
    events that closed. Memory is bounded: only the open event and a margin are kept.

    Parameters
    ----------
    settings
        Thresholds, merge window and margin.

    """

    def __init__(self, settings: DetectorSettings = DetectorSettings()) -> None:
        self.settings = settings
        self._force = _Stream(1)
        self._accel = _Stream(3)
        self._count = 0
        self._start = None
        self._last_on = None
        self._in_contact = False
        self._contacts = 0

    @property
    def force_counts(self) -> SampleCounts:
        """Return what happened to the force samples."""
        return self._force.counts

    @property
    def accel_counts(self) -> SampleCounts:
        """Return what happened to the acceleration samples."""
        return self._accel.counts

    @property
    def in_event(self) -> bool:
        """Whether an event is under way."""
        return self._start is not None

    def add_force(self, t: float, force: float) -> List[ImpactEvent]:
        """Add a contact-force sample [s, N]; return the events that closed."""
        t = float(t)
        force = float(force)
        if not self._force.add(t, (force,)):
            return []
        s = self.settings
        closed = []
        if self._in_contact:
            if force < s.off_threshold:
                self._in_contact = False
            else:
                self._last_on = t
        elif force > s.on_threshold:
            if self._start is not None and t - self._last_on > s.merge_window:
                # Past the merge window: the open event (held open only while the
                # acceleration margin comes in) ends before this contact starts one.
                closed.append(self._close(truncated=False))
            self._in_contact = True
            self._contacts += 1
            self._last_on = t
            if self._start is None:
                self._start = t
        return closed + self._close_if_due()

    def add_accel(self, t: float, accel) -> List[ImpactEvent]:
        """Add a head-acceleration sample [s, m/s²] (a scalar or up to three axes)."""
        values = np.atleast_1d(np.asarray(accel, dtype=float))
        row = tuple(values.tolist()) + (0.0,) * (3 - values.size)
        self._accel.add(float(t), row[:3])
        return self._close_if_due()

    def flush(self) -> List[ImpactEvent]:
        """Close an open event at the end of the data (truncated if still in contact)."""
        if self._start is None:
            return []
        return [self._close(truncated=self._in_contact)]

    def _close_if_due(self) -> List[ImpactEvent]:
        s = self.settings
        if self._start is None:
            # Keep only what a future event's margin needs: an event starts at a force
            # sample after the last one. Acceleration that runs more than a merge window
            # ahead of a stalled force stream goes too, so neither buffer grows without it.
            horizon = self._force.last - s.margin
            self._force.drop_before(horizon)
            self._accel.drop_before(max(horizon, self._accel.last - s.merge_window - s.margin))
            return []
        if self._in_contact:
            return []
        due = self._last_on + s.merge_window
        if self._force.last >= due and self._accel.last >= self._last_on + s.margin:
            return [self._close(truncated=False)]
        return []

    def _close(self, truncated: bool) -> ImpactEvent:
        from safe_linkage.core.injury import hic

        s = self.settings
        t0, t1 = self._start, self._last_on
        tf, f = self._force.window(t0 - s.margin, t1 + s.margin)
        ta, a = self._accel.window(t0 - s.margin, t1 + s.margin)
        self._count += 1
        k = int(np.argmax(f[:, 0])) if len(f) else 0
        mag = np.sqrt(np.sum(a * a, axis=1)) if len(a) else np.zeros(0)
        if len(ta) >= 2:
            h36 = hic(ta, a, 0.036)
            h15 = h36 if h36.t2 - h36.t1 <= 0.015 else hic(ta, a, 0.015)
            figures = (h36.value, h36.t1, h36.t2, h15.value, h15.t1, h15.t2)
        else:
            figures = (0.0, t0, t0, 0.0, t0, t0)
        event = ImpactEvent(
            self._count, t0, t1, *figures,
            peak_force_n=float(f[k, 0]) if len(f) else 0.0,
            peak_force_time_s=float(tf[k]) if len(tf) else t0,
            peak_accel_mps2=float(np.max(mag)) if len(mag) else 0.0,
            contacts=self._contacts, truncated=truncated)
        self._start = None
        self._last_on = None
        self._contacts = 0
        horizon = t1 + s.margin
        self._force.drop_before(horizon)
        self._accel.drop_before(horizon)
        return event


def detect_events(force_t: np.ndarray, force: np.ndarray, accel_t: np.ndarray,
                  accel: np.ndarray,
                  settings: DetectorSettings = DetectorSettings()) -> List[ImpactEvent]:
    """
    Find the impact events in whole recordings, as the live monitor would have.

    Parameters
    ----------
    force_t, force
        Contact-force sample times [s] and values [N].
    accel_t, accel
        Head-acceleration sample times [s] and values [m/s²] (1-D, or samples x axes).
    settings
        Detection settings.

    Returns
    -------
    list of ImpactEvent
        The events in time order; the last one is truncated if the data end in contact.

    """
    detector = EventDetector(settings)
    events: List[ImpactEvent] = []
    ft = np.asarray(force_t, dtype=float)
    fv = np.asarray(force, dtype=float)
    at = np.asarray(accel_t, dtype=float)
    av = np.asarray(accel, dtype=float)
    # Interleave both streams in time order, as they would arrive live.
    order = np.argsort(np.concatenate((ft, at)), kind='stable')
    n = len(ft)
    for i in order:
        if i < n:
            events.extend(detector.add_force(ft[i], fv[i]))
        else:
            events.extend(detector.add_accel(at[i - n], av[i - n]))
    events.extend(detector.flush())
    return events
