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
The impact event detector: live (:class:`EventDetector`) and over recordings.

It finds impact events in live streams (force with hysteresis; rebounds within the HIC
window belong to the same event) with bounded memory, for the monitor node. It pairs the
force and the acceleration by their stamps whatever order they arrive in (up to a stated
delay bound), reports the data quality of every event and says what is missing instead of
reporting a HIC it could not measure. ``detect_events`` runs the same detector over whole
recordings, for the bag analysis, so both report alike.
"""

import bisect
from collections import deque
from dataclasses import dataclass, field
import math
from typing import Deque, List, Optional, Tuple

import numpy as np

from safe_linkage.core.events.records import (DetectorSettings, GAP_FACTOR, ImpactEvent,
                                              RATE_TOLERANCE, REJECTED_KEPT, SampleCounts,
                                              StreamQuality)
from safe_linkage.core.injury import cfc_filter, hic36_hic15, HicResult, ImpactFigures

__all__ = ['EventDetector', 'detect_events']


class _Stream:
    """A time-ordered sample buffer that counts and drops bad samples."""

    def __init__(self, width: int) -> None:
        self.t: List[float] = []
        self.v: List[tuple] = []
        self.width = width
        self.counts = SampleCounts()
        self.last = -np.inf
        # (stamp, reason) of rejected samples with a finite stamp, newest last.
        self.rejected: Deque[Tuple[float, str]] = deque(maxlen=REJECTED_KEPT)

    def add(self, t: float, values: tuple) -> bool:
        if not math.isfinite(t):
            self.counts.not_finite += 1
            return False
        if not all(math.isfinite(x) for x in values):
            self.counts.not_finite += 1
            self.rejected.append((t, 'not_finite'))
            return False
        if t == self.last:
            self.counts.duplicated += 1
            self.rejected.append((t, 'duplicated'))
            return False
        if t < self.last:
            self.counts.out_of_order += 1
            self.rejected.append((t, 'out_of_order'))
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

    def rejected_in(self, t0: float, t1: float) -> dict:
        out = {'out_of_order': 0, 'duplicated': 0, 'not_finite': 0}
        for t, reason in self.rejected:
            if t0 <= t <= t1:
                out[reason] += 1
        return out


@dataclass
class _Pending:
    """An event the force has finished (or that was cut off), waiting for acceleration."""

    start: float
    end: float
    spans: List[List[float]]
    truncated: bool = False
    problems: List[str] = field(default_factory=list)


class EventDetector:
    """
    Find impact events in streams of contact force and head acceleration, sample by sample.

    Feed force and acceleration samples as they come: each stream in its own time order
    (bad, duplicated and out-of-order samples are counted in :attr:`force_counts` and
    :attr:`accel_counts` and skipped), the two streams in any order relative to each other
    as long as neither runs more than ``settings.max_delay`` behind the other in stamp time.
    The force finds the contacts; an event closes when the force has passed its merge
    window and the acceleration has passed its end (plus the margin and any filter
    context), or, when one stream lags beyond the bound, with what arrived and its
    ``problems`` saying what is missing. :meth:`add_force` and :meth:`add_accel` return the
    events that closed. Memory is bounded: only open events, a margin and the delay bound
    of samples are kept, and an event is cut at ``max_event``.

    Parameters
    ----------
    settings
        Thresholds, merge window, margin, delay bound and filter.

    """

    def __init__(self, settings: DetectorSettings = DetectorSettings()) -> None:
        self.settings = settings
        self._force = _Stream(1)
        self._accel = _Stream(3)
        self._count = 0
        self._open: Optional[_Pending] = None
        self._in_contact = False
        self._pending: List[_Pending] = []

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
        """Whether an event is under way or waiting for its acceleration."""
        return self._open is not None or bool(self._pending)

    @property
    def buffered(self) -> Tuple[int, int]:
        """Return the samples held: (force, acceleration)."""
        return len(self._force.t), len(self._accel.t)

    @property
    def newest(self) -> Tuple[float, float]:
        """Return the newest stamp accepted on each stream [s]: (force, acceleration)."""
        return self._force.last, self._accel.last

    def add_force(self, t: float, force: float) -> List[ImpactEvent]:
        """Add a contact-force sample [s, N]; return the events that closed."""
        t = float(t)
        force = float(force)
        if not self._force.add(t, (force,)):
            return self._collect()
        s = self.settings
        ev = self._open
        if ev is not None and not self._in_contact and t - ev.end > s.merge_window:
            self._finish()
            ev = None
        if ev is not None and t - ev.start > s.max_event:
            ev.problems.append(f'contact longer than max_event = {s.max_event:g} s: cut at '
                               f'{ev.end:.6f} s')
            self._finish(truncated=self._in_contact)
            ev = None
            if self._in_contact:
                self._open = ev = _Pending(t, t, [[t, t]])
        if self._in_contact:
            if force < s.off_threshold:
                self._in_contact = False
            else:
                ev.end = t
                ev.spans[-1][1] = t
        elif force > s.on_threshold:
            self._in_contact = True
            if ev is None:
                self._open = _Pending(t, t, [[t, t]])
            else:
                ev.end = t
                ev.spans.append([t, t])
        return self._collect()

    def add_accel(self, t: float, accel) -> List[ImpactEvent]:
        """Add a head-acceleration sample [s, m/s²] (a scalar or up to three axes)."""
        values = np.atleast_1d(np.asarray(accel, dtype=float))
        row = tuple(values.tolist()) + (0.0,) * (3 - values.size)
        self._accel.add(float(t), row[:3])
        return self._collect()

    def flush(self, reason: str = '') -> List[ImpactEvent]:
        """
        Close every open event with what arrived (the end of the data, or a stop).

        Parameters
        ----------
        reason
            Why, for the events' ``problems`` (e.g. the monitor was stopped); empty at
            the end of a recording.

        Returns
        -------
        list of ImpactEvent
            The events, an event still in contact marked truncated.

        """
        if self._open is not None:
            if reason:
                self._open.problems.append(reason)
            self._finish(truncated=self._in_contact)
            self._in_contact = False
        events = [self._close(p) for p in self._pending]
        self._pending = []
        return events

    def _finish(self, truncated: bool = False) -> None:
        ev = self._open
        ev.truncated = ev.truncated or truncated
        self._pending.append(ev)
        self._open = None

    def _collect(self) -> List[ImpactEvent]:
        s = self.settings
        ctx = s.accel_context
        f_last, a_last = self._force.last, self._accel.last
        newest = max(f_last, a_last)
        if self._open is not None and a_last - f_last > s.max_delay:
            # The force stream is behind the acceleration beyond the bound: it stopped
            # or is too late to pair; what it gave is reported, not held for ever.
            self._open.problems.append(
                f'contact force stopped: its last sample ({f_last:.6f} s) is '
                f'{a_last - f_last:.3g} s behind the acceleration (max_delay = '
                f'{s.max_delay:g} s)')
            self._finish(truncated=self._in_contact)
            self._in_contact = False
        closed = []
        while self._pending:
            p = self._pending[0]
            need = p.end + ctx
            if a_last >= need or newest - need > s.max_delay:
                closed.append(self._close(self._pending.pop(0)))
            else:
                break
        # Keep only what an open or future event can need.
        first = self._open if not self._pending else self._pending[0]
        if first is not None:
            self._force.drop_before(first.start - s.margin)
            self._accel.drop_before(first.start - ctx)
        else:
            # A future event starts at a force sample after the last one; acceleration
            # more than the delay bound ahead of a stalled force stream is dropped too.
            self._force.drop_before(f_last - s.margin)
            self._accel.drop_before(max(f_last, a_last - s.max_delay) - ctx)
        return closed

    def _quality(self, stream: _Stream, t: np.ndarray, spans, lo: float,
                 hi: float) -> StreamQuality:
        steps = []
        for a, b in spans:
            # Steps between samples that overlap the contact [a, b].
            k0 = max(int(np.searchsorted(t, a, side='right')) - 1, 0)
            k1 = min(int(np.searchsorted(t, b, side='left')), len(t) - 1)
            if k1 > k0:
                steps.append(np.diff(t[k0:k1 + 1]))
        steps = np.concatenate(steps) if steps else np.zeros(0)
        if len(steps):
            step = float(np.median(steps))
            rate = 1.0 / step if step > 0 else math.inf
            long = steps[steps > GAP_FACTOR * step]
            missing = int(np.sum(np.round(long / step) - 1))
            max_gap = float(np.max(steps))
        else:
            rate, missing, max_gap = math.nan, 0, 0.0
        bad = stream.rejected_in(lo, hi)
        return StreamQuality(len(t), rate, missing, max_gap, bad['out_of_order'],
                             bad['duplicated'], bad['not_finite'],
                             float(t[0]) if len(t) else math.nan,
                             float(t[-1]) if len(t) else math.nan)

    def _close(self, p: _Pending) -> ImpactEvent:
        from safe_linkage.core.errors import SafeLinkageError

        s = self.settings
        t0, t1 = p.start, p.end
        lo, hi = t0 - s.margin, t1 + s.margin
        problems = list(p.problems)
        tf, f = self._force.window(lo, hi)
        ta, a = self._accel.window(t0 - s.accel_context, t1 + s.accel_context)
        self._count += 1
        nan = math.nan
        h36 = h15 = HicResult(nan, nan, nan, 0.036)
        hic36_gap = 0.0
        if s.cfc is not None and len(ta) >= 3:
            try:
                a = cfc_filter(ta, a, s.cfc)
            except SafeLinkageError as exc:
                problems.append(f'head acceleration: CFC {s.cfc:g} not applicable: {exc}')
                ta, a = ta[:0], a[:0]
        keep = (ta >= lo) & (ta <= hi)
        ta, a = ta[keep], a[keep]
        fq = self._quality(self._force, tf, p.spans, lo, hi)
        aq = self._quality(self._accel, ta, p.spans, lo, hi)
        mag = np.sqrt(np.sum(a * a, axis=1))
        step = 1.0 / aq.rate_hz if aq.rate_hz > 0 else 0.0
        slack = GAP_FACTOR * step
        if len(ta) < 2:
            problems.append(f'no head acceleration over the impact (none within max_delay = '
                            f'{s.max_delay:g} s of it): HIC not measured')
        elif ta[0] > t0 + slack or ta[-1] < t1 - slack:
            problems.append(f'head acceleration covers only {ta[0]:.6f}-{ta[-1]:.6f} s of '
                            f'the contact {t0:.6f}-{t1:.6f} s: HIC not measured')
        else:
            try:
                h36, h15 = hic36_hic15(ta, a)
                inside = (ta[1:] > h36.t1) & (ta[:-1] < h36.t2)
                if np.any(inside):
                    hic36_gap = float(np.max(np.diff(ta)[inside]))
            except SafeLinkageError as exc:
                problems.append(f'head acceleration: HIC not computed: {exc}')
        if h36.value == h36.value:
            if aq.rate_hz < s.min_accel_rate * (1.0 - RATE_TOLERANCE):
                problems.append(f'head acceleration at {aq.rate_hz:.6g} Hz, below '
                                f'min_accel_rate = {s.min_accel_rate:g} Hz')
            if step and hic36_gap > slack:
                problems.append(f'head acceleration: a gap of {hic36_gap:.3g} s inside the '
                                f'HIC36 window ({step:.3g} s between samples)')
        for name, q in (('contact force', fq), ('head acceleration', aq)):
            bad = q.missing + q.out_of_order + q.duplicated + q.not_finite
            if bad:
                problems.append(f'{name}: {q.missing} samples missing, {q.out_of_order} out '
                                f'of order, {q.duplicated} duplicated, {q.not_finite} not '
                                f'finite in the impact')
        k = int(np.argmax(f[:, 0])) if len(f) else 0
        figures = ImpactFigures.of(float(f[k, 0]) if len(f) else nan,
                                   float(np.max(mag)) if len(mag) else nan, h36, h15)
        event = ImpactEvent(
            self._count, t0, t1, figures,
            peak_force_time_s=float(tf[k]) if len(tf) else t0,
            contacts=len(p.spans), truncated=p.truncated, force=fq, accel=aq,
            hic36_gap_s=hic36_gap, problems=tuple(problems),
            contact_spans=tuple((float(x), float(y)) for x, y in p.spans))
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
    # Interleave both streams in time order (any order within the delay bound gives the
    # same events).
    order = np.argsort(np.concatenate((ft, at)), kind='stable')
    n = len(ft)
    for i in order:
        if i < n:
            events.extend(detector.add_force(ft[i], fv[i]))
        else:
            events.extend(detector.add_accel(at[i - n], av[i - n]))
    events.extend(detector.flush())
    return events
