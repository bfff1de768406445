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
Injury measures: the Head Injury Criterion, SAE J211 CFC filtering and peak figures.

HIC is the maximum over ``t1 < t2 <= t1 + W`` of ``(t2 - t1) * mean(a)^2.5`` with ``a`` the
resultant acceleration in units of standard gravity, linearly interpolated between samples.
The maximum is taken over continuous ``t1`` and ``t2``, not only sample instants. HIC is
smooth in each end (``a`` is continuous), so an optimum is one of:

1. A window of full length ``W``, found exactly (between breakpoints the integral over a
   sliding window is quadratic in its start), or the whole record when it is shorter.
2. An end at the record's start or end, the other stationary: ``a(t) = 0.6 mean(a)``.
3. Both ends stationary, ``a(t1) = a(t2) = 0.6 mean(a)``, with ``a`` rising at ``t1`` and
   falling at ``t2`` (the second-order condition), so on a rising and a falling segment
   that share a level of ``a``, each at least ``0.6 (H0/W)^0.4`` for any lower bound
   ``H0``. Each such pair of segments gives its roots in closed form.

Listing every candidate of each kind is exhaustive, and costs about linear time in the
number of samples for pulses (each level is crossed a few times only).
"""

from dataclasses import dataclass, fields
import math
from typing import Dict, Optional, Tuple

import numpy as np

from safe_linkage.core.errors import check_range, DataError, ParameterError
from safe_linkage.core.kernel import loaded_kernel
from safe_linkage.core.scenario import GRAVITY

__all__ = ['HicResult', 'ImpactFigures', 'HasImpactFigures', 'FIGURE_NAMES', 'hic',
           'hic36_hic15', 'cfc_filter', 'resultant', 'with_zero_crossings', 'GRAVITY',
           'MAX_ACCEL_G', 'MIN_SAMPLE_SPACING', 'MAX_ABS_TIME', 'ACCEL_UNITS']

ACCEL_UNITS = {'mps2': 1.0, 'g': GRAVITY}
"""The units an acceleration record may come in, and the size of each [m/s²]."""

MAX_ACCEL_G = 1.0e6
"""Largest acceleration magnitude HIC accepts [g]; real head impacts stay below 1e4 g."""

MIN_SAMPLE_SPACING = 1.0e-12
"""Smallest time between samples [s]; finer than any recorder or integrator step."""

MAX_ABS_TIME = 1.0e6
"""Largest magnitude of a sample time [s] (about 11 days)."""


@dataclass(frozen=True)
class HicResult:
    """
    A Head Injury Criterion value and its window.

    Attributes
    ----------
    value
        HIC [-] (acceleration in g, time in s).
    t1, t2
        Start and end of the maximising window [s].
    window
        The window limit ``W`` used [s].

    """

    value: float
    t1: float
    t2: float
    window: float


@dataclass(frozen=True)
class ImpactFigures:
    """
    The injury figures of one impact: the record that every kind of impact embeds.

    A simulated impact (:class:`~safe_linkage.core.impact.ImpactSummary`), an event the
    monitor finds (:class:`~safe_linkage.core.events.ImpactEvent`) and an impact found in a
    bag (:class:`~safe_linkage.analysis.analyze.ImpactAnalysis`) each hold one, as ``figures``,
    and show its fields as attributes of their own (:class:`HasImpactFigures`).

    Attributes
    ----------
    peak_force_n
        Largest contact force [N]; NaN when no force sample covers the impact, None where
        no force was measured at all (a bag's impacts found from the acceleration).
    peak_accel_mps2
        Largest head acceleration magnitude [m/s²] (NaN without acceleration).
    hic36, hic36_t1_s, hic36_t2_s
        HIC with a 36 ms window, and its window [-, s, s]; NaN when not measured.
    hic15, hic15_t1_s, hic15_t2_s
        The same with a 15 ms window.

    """

    peak_force_n: Optional[float]
    peak_accel_mps2: float
    hic36: float
    hic36_t1_s: float
    hic36_t2_s: float
    hic15: float
    hic15_t1_s: float
    hic15_t2_s: float

    @classmethod
    def of(cls, peak_force_n: Optional[float], peak_accel_mps2: float, h36: HicResult,
           h15: HicResult) -> 'ImpactFigures':
        """Return the figures from the peaks and the two HIC results."""
        return cls(peak_force_n, peak_accel_mps2, h36.value, h36.t1, h36.t2, h15.value,
                   h15.t1, h15.t2)

    def to_dict(self) -> Dict[str, Optional[float]]:
        """Return the figures as a plain dictionary, in the order of the fields."""
        return {name: getattr(self, name) for name in FIGURE_NAMES}


FIGURE_NAMES = tuple(f.name for f in fields(ImpactFigures))
"""The fields of :class:`ImpactFigures`, in order."""


def _figure(name: str, doc: str) -> property:
    return property(lambda self: getattr(self.figures, name), doc=doc)


class HasImpactFigures:
    """
    The fields of an :class:`ImpactFigures` attribute ``figures``, as attributes of their own.

    A record that embeds the figures inherits from this, so ``record.hic36`` is
    ``record.figures.hic36`` (read-only).
    """

    figures: ImpactFigures
    peak_force_n = _figure('peak_force_n', 'Largest contact force [N] (see ImpactFigures).')
    peak_accel_mps2 = _figure('peak_accel_mps2', 'Largest head acceleration [m/s²].')
    hic36 = _figure('hic36', 'HIC over a 36 ms window [-].')
    hic36_t1_s = _figure('hic36_t1_s', 'Start of the HIC36 window [s].')
    hic36_t2_s = _figure('hic36_t2_s', 'End of the HIC36 window [s].')
    hic15 = _figure('hic15', 'HIC over a 15 ms window [-].')
    hic15_t1_s = _figure('hic15_t1_s', 'Start of the HIC15 window [s].')
    hic15_t2_s = _figure('hic15_t2_s', 'End of the HIC15 window [s].')


def resultant(accel: np.ndarray) -> np.ndarray:
    """Return the magnitude of an acceleration: ``|a|`` for 1-D, the row norm for 2-D."""
    a = np.asarray(accel, dtype=float)
    if a.ndim == 1:
        return np.abs(a)
    if a.ndim == 2:
        return np.sqrt(np.sum(a * a, axis=1))
    raise DataError(f'acceleration must be 1-D or 2-D (samples x axes), got shape {a.shape}')


def _check_series(time: np.ndarray, accel: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time, dtype=float)
    a = np.asarray(accel, dtype=float)
    if t.ndim != 1:
        raise DataError(f'time must be 1-D, got shape {t.shape}')
    if a.shape[0] != t.shape[0]:
        raise DataError(f'time has {t.shape[0]} samples but acceleration has {a.shape[0]}')
    if t.shape[0] < 2:
        raise DataError(f'at least 2 samples are needed, got {t.shape[0]}')
    if not np.all(np.isfinite(t)):
        raise DataError('time contains a non-finite value')
    if not np.all(np.isfinite(a)):
        bad = int(np.argmax(~np.isfinite(a).reshape(a.shape[0], -1).all(axis=1)))
        raise DataError(f'acceleration is not finite at sample {bad} (t = {t[bad]!r} s)')
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        bad = int(np.argmax(steps <= 0.0))
        raise DataError(f'time must increase strictly; sample {bad + 1} (t = {t[bad + 1]!r} s) '
                        f'does not come after t = {t[bad]!r} s')
    if np.max(np.abs(t)) > MAX_ABS_TIME:
        raise DataError(f'time reaches {float(np.max(np.abs(t))):.6g} s; valid range: '
                        f'|t| <= {MAX_ABS_TIME:g} s')
    if np.min(steps) < MIN_SAMPLE_SPACING:
        bad = int(np.argmin(steps))
        raise DataError(f'samples {bad} and {bad + 1} are {float(steps[bad]):.3g} s apart; '
                        f'valid range: at least {MIN_SAMPLE_SPACING:g} s')
    return t, a


def hic(time: np.ndarray, accel: np.ndarray, window: float = 0.036,
        unit: str = 'mps2') -> HicResult:
    """
    Return the Head Injury Criterion of a sampled acceleration.

    Parameters
    ----------
    time
        Sample times [s], strictly increasing, any spacing.
    accel
        Acceleration, 1-D (its magnitude is used) or 2-D ``(samples, axes)`` (the resultant
        is used), in ``unit``.
    window
        Window limit ``W`` [s]: 0.036 for HIC36, 0.015 for HIC15.
    unit
        ``'mps2'`` for [m/s²] or ``'g'`` for units of standard gravity.

    Returns
    -------
    HicResult
        HIC with its window ``t1``, ``t2`` [s].

    """
    check_range('HIC window', 's', window, 0.0, math.inf, low_open=True)
    t, magnitude = _magnitude_record(time, accel, unit)
    return _hic_result(t, magnitude, float(window))


def hic36_hic15(time: np.ndarray, accel: np.ndarray) -> Tuple[HicResult, HicResult]:
    """
    Return HIC36 and HIC15 of a sampled acceleration [m/s²] (see :func:`hic`).

    HIC15 <= HIC36 always; when the HIC36 window fits in 15 ms it is the HIC15 window too,
    and HIC15 is not computed again. The record is checked and prepared once for both.
    """
    t, magnitude = _magnitude_record(time, accel, 'mps2')
    h36 = _hic_result(t, magnitude, 0.036)
    h15 = h36 if h36.t2 - h36.t1 <= 0.015 else _hic_result(t, magnitude, 0.015)
    return h36, h15


def _magnitude_record(time: np.ndarray, accel: np.ndarray,
                      unit: str) -> Tuple[np.ndarray, np.ndarray]:
    """Check a record; return its times [s] and the magnitude [g] HIC integrates."""
    if unit not in ACCEL_UNITS:
        raise ParameterError('acceleration unit', '', unit, "'mps2' or 'g'")
    t, a = _check_series(time, accel)
    if unit == 'mps2':
        a = a / GRAVITY
    peak = float(np.max(resultant(a)))
    if peak > MAX_ACCEL_G:
        scale, label = (1.0, 'g') if unit == 'g' else (GRAVITY, 'm/s²')
        raise DataError(f'acceleration magnitude = {peak * scale:.6g} {label} is invalid; valid '
                        f'range: [0, {MAX_ACCEL_G * scale:g}] {label} (no head impact comes '
                        f'near it, and beyond it HIC leaves floating point)')
    if a.ndim == 1:
        # HIC is of the magnitude of the interpolated signal: where a single-axis signal
        # changes sign the magnitude touches zero between the samples, so the crossings
        # are inserted before taking |a|.
        t, a = with_zero_crossings(t, a)
    return t, resultant(a)


def _hic_result(t: np.ndarray, magnitude: np.ndarray, window: float) -> HicResult:
    """Return HIC of a prepared record, compiled where this process has the kernel."""
    compiled = loaded_kernel()
    if compiled is not None:
        value, t1, t2 = compiled.hic(t, magnitude, window)
    else:
        with np.errstate(divide='ignore', invalid='ignore'):
            value, t1, t2 = _hic(t, magnitude, window)
    return HicResult(float(value), float(t1), float(t2), window)


def with_zero_crossings(time: np.ndarray, signal: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return a signed 1-D signal with a sample added at each zero crossing between samples.

    The linear interpolant is unchanged, and its magnitude ``|a|`` becomes the linear
    interpolant of the new samples' magnitudes.

    Parameters
    ----------
    time
        Sample times [s], strictly increasing.
    signal
        The signal at those times (any unit).

    Returns
    -------
    tuple of numpy.ndarray
        ``(time, signal)`` with the crossings inserted, in time order.

    """
    t = np.asarray(time, dtype=float)
    a = np.asarray(signal, dtype=float)
    k = np.flatnonzero(a[:-1] * a[1:] < 0.0)
    if k.shape[0] == 0:
        return t, a
    frac = a[k] / (a[k] - a[k + 1])
    # Strictly inside the segment, so the times stay strictly increasing.
    tz = t[k] + frac * (t[k + 1] - t[k])
    inside = (tz > t[k]) & (tz < t[k + 1])
    k, tz = k[inside], tz[inside]
    return np.insert(t, k + 1, tz), np.insert(a, k + 1, 0.0)


def _hic(t: np.ndarray, a: np.ndarray, w: float) -> Tuple[float, float, float]:
    """
    Return ``(HIC, t1, t2)`` of the magnitude ``a`` [g] sampled at ``t`` [s], window ``w``.

    Written in the numpy that numba compiles too (no lists of arrays, no keyword sorts):
    the compiled kernel runs this same function once it is loaded. The candidates are
    taken kind by kind (see the module's text), the best so far kept as
    ``(rank, span, area, t1, t2)`` with ``rank = area⁵ / span³`` (HIC², no fractional
    powers).
    """
    dt = np.diff(t)
    slope = np.diff(a) / dt
    cum = np.concatenate((np.zeros(1), np.cumsum(0.5 * (a[:-1] + a[1:]) * dt)))
    t0, t_end = t[0], t[-1]
    # t1 + W - t1 may exceed W by the rounding of the times.
    limit = w + 4.0 * np.spacing(max(abs(t0), abs(t_end)))
    best = (-1.0, 1.0, 0.0, t0, t0)
    if t_end - t0 > w:
        best = _full_windows(t, a, slope, cum, w, best, limit)
    else:
        best = _better(best, t[:1], t[-1:], cum[-1:], limit)
    # Single segments: cheap, and a lower bound that helps the pruning below.
    short = np.flatnonzero(dt <= w)
    best = _better(best, t[short], t[short + 1], cum[short + 1] - cum[short], limit)
    if best[0] <= 0.0:
        return 0.0, t0, t0
    # 2. Any other optimum has an end inside the record with dHIC/dt = 0 there, which is
    #    a(t) = 0.6 mean(a), and the second-order condition needs a rising at t1 and
    #    falling at t2. With mean(a) >= (H/W)^0.4 >= (H0/W)^0.4 only segments reaching
    #    0.6 (H0/W)^0.4 can hold such an end.
    threshold = 0.6 * (_value(best) / w) ** 0.4
    high = np.maximum(a[:-1], a[1:]) >= threshold
    rise = np.flatnonzero(high & (slope > 0.0))
    fall = np.flatnonzero(high & (slope < 0.0))
    best = _one_end_stationary(t, a, dt, slope, cum, rise, fall, best, limit)
    best = _both_ends_stationary(t, a, dt, slope, cum, rise, fall, w, best, limit)
    return _value(best), best[3], best[4]


def _full_windows(t, a, slope, cum, w: float, best, limit: float):
    """
    Return the better of ``best`` and the best window of full length ``w``, found exactly.

    Between breakpoints (sample times and sample times less ``w``) both ends stay on one
    segment each, so ``I(t1 + w) - I(t1)`` is quadratic in ``t1``: its maximum is at a
    breakpoint or where ``a(t1 + w) = a(t1)``.
    """
    n = t.shape[0]
    t0, t_end = t[0], t[-1]
    brk = _merge_sorted(t, t - w)
    brk = brk[(brk >= t0) & (brk <= t_end - w)]
    if brk.shape[0] < 2:
        brk = np.array([t0, t_end - w])
    mid = 0.5 * (brk[:-1] + brk[1:])
    p = np.minimum(np.maximum(_search_sorted(t, mid) - 1, 0), n - 2)
    q = np.minimum(np.maximum(_search_sorted(t, mid + w) - 1, 0), n - 2)
    # a(t1 + W) - a(t1) = 0 on the interval, linear in t1.
    num = a[q] - slope[q] * (t[q] - w) - a[p] + slope[p] * t[p]
    root = -num / (slope[q] - slope[p])
    inside = np.isfinite(root) & (root > brk[:-1]) & (root < brk[1:])
    # Each start lies on segment p (its end on segment q) of its interval.
    first = np.concatenate((brk[:-1], brk[-1:], root[inside]))
    ps = np.concatenate((p, p[-1:], p[inside]))
    qs = np.concatenate((q, q[-1:], q[inside]))
    u1 = first - t[ps]
    u2 = first + w - t[qs]
    area = (cum[qs] + a[qs] * u2 + 0.5 * slope[qs] * u2 * u2
            - cum[ps] - a[ps] * u1 - 0.5 * slope[ps] * u1 * u1)
    k = np.argmax(area)
    # At a fixed span HIC grows with the integral: the best of them is enough. No rounding
    # past the record's end.
    return _better(best, first[k:k + 1], np.minimum(first[k:k + 1] + w, t_end),
                   area[k:k + 1], limit)


def _merge_sorted(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return the values of two increasing arrays in increasing order."""
    # Two sorted runs: a stable sort merges them in linear time (the kernel: a merge loop).
    both = np.concatenate((a, b))
    return both[np.argsort(both, kind='mergesort')]


def _search_sorted(values: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Return ``np.searchsorted(values, keys, side='right')`` for non-decreasing ``keys``."""
    # The kernel walks both arrays once instead of bisecting for each key.
    return np.searchsorted(values, keys, side='right')


def _one_end_stationary(t, a, dt, slope, cum, rise, fall, best, limit: float):
    """
    Return the better of ``best`` and the windows with one end at the record's edge.

    2a. t1 at the record's start, t2 stationary on a falling segment q:
    ``0.7 s v² + (0.4 a_q + s E) v + (a_q E - 0.6 K) = 0``, ``E = t_q - t0``, ``K = I_q``.
    2b. t2 at the record's end, t1 stationary on a rising segment p:
    ``-0.7 s u² + (s D - 0.4 a_p) u + (a_p D - 0.6 J) = 0``, ``D = t_end - t_p``,
    ``J = I_end - I_p``.
    """
    t0, t_end = t[0], t[-1]
    # Both kinds in one solve: the falling segments first, then the rising ones.
    seg = np.concatenate((fall, rise))
    at_start = np.arange(seg.shape[0]) < fall.shape[0]
    gap = np.where(at_start, t[seg] - t0, t_end - t[seg])
    sign = np.where(at_start, 1.0, -1.0)
    s_seg, a_seg = slope[seg], a[seg]
    for x in _quadratic_roots(0.7 * sign * s_seg, sign * (0.4 * a_seg) + s_seg * gap,
                              a_seg * gap - 0.6 * np.where(at_start, cum[seg],
                                                           cum[-1] - cum[seg])):
        x = _on_segment(x, dt[seg])
        inner = t[seg] + x
        level = _cum_on(cum, a, slope, seg, x)
        best = _better(best, np.where(at_start, t0, inner), np.where(at_start, inner, t_end),
                       np.where(at_start, level, cum[-1] - level), limit)
    return best


def _both_ends_stationary(t, a, dt, slope, cum, rise, fall, w: float, best, limit: float):
    """
    Return the better of ``best`` and the windows with both ends stationary.

    2c. ``a(t1) = a(t2) = 0.6 mean(a)`` with t1 on a rising segment p and t2 on a falling
    one q, so the two segments share a level of ``a``.
    """
    p, q = _level_pairs(a, rise, fall)
    keep = (q > p) & (t[q] - t[p + 1] <= w)
    p, q = p[keep], q[keep]
    if p.shape[0]:
        for u, v in _interior_roots(a[p], slope[p], a[q], slope[q], t[q] - t[p],
                                    cum[q] - cum[p]):
            u, v = _on_segment(u, dt[p]), _on_segment(v, dt[q])
            best = _better(best, t[p] + u, t[q] + v,
                           _cum_on(cum, a, slope, q, v) - _cum_on(cum, a, slope, p, u), limit)
    return best


def _better(best, t1, t2, area, w: float):
    """
    Return the better of ``best`` and the best candidate window no longer than ``w`` [s].

    ``best`` is ``(rank, span, area, t1, t2)`` with ``rank = area⁵ / span³`` (HIC²); among
    equal ranks the earlier candidate stays.
    """
    area = np.maximum(area, 0.0)
    span = t2 - t1
    # NaN (no root) compares false, so it never counts.
    ok = (span > 0.0) & (span <= w)
    if not ok.any():
        return best
    span = np.where(ok, span, 1.0)
    area2 = area * area
    rank = np.where(ok, area2 * area2 * area / (span * span * span), -1.0)
    k = np.argmax(rank)
    if rank[k] > best[0]:
        return (rank[k], span[k], area[k], t1[k], t2[k])
    return best


def _value(best) -> float:
    """Return the HIC of a window ``(rank, span, area, t1, t2)``."""
    if best[0] < 0.0:
        return 0.0
    return best[1] * (best[2] / best[1]) ** 2.5


def _on_segment(u: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Keep offsets inside their segment ``[0, length]`` (NaN elsewhere)."""
    # A root on a segment's end may come out a rounding error outside it.
    slack = 1e-9 * length
    return np.where((u >= -slack) & (u <= length + slack),
                    np.minimum(np.maximum(u, 0.0), length), np.nan)


def _cum_on(cum, a, slope, k, u):
    """Integral of ``a`` from the record's start to offset ``u`` into segment ``k``."""
    return cum[k] + a[k] * u + 0.5 * slope[k] * u * u


def _level_pairs(a: np.ndarray, rise: np.ndarray,
                 fall: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return every (rising segment, falling segment) pair whose ranges of ``a`` overlap.

    Two ranges overlap when the lower end of one lies in the other: for each segment the
    partners are a contiguous run of the other kind sorted by lower end, so the pairs come
    out of two sorted searches without forming all pairs.
    """
    if rise.shape[0] == 0 or fall.shape[0] == 0:
        return rise[:0], fall[:0]
    lo_r, hi_r = a[rise], a[rise + 1]
    lo_f, hi_f = a[fall + 1], a[fall]
    order_r = np.argsort(lo_r, kind='mergesort')
    order_f = np.argsort(lo_f, kind='mergesort')
    sorted_r, sorted_f = lo_r[order_r], lo_f[order_f]
    # Rising segments whose lower end lies in [lo_f, hi_f] ...
    r_lo = np.searchsorted(sorted_r, lo_f, side='left')
    r_hi = np.searchsorted(sorted_r, hi_f, side='right')
    # ... and falling segments whose lower end lies in (lo_r, hi_r].
    f_lo = np.searchsorted(sorted_f, lo_r, side='right')
    f_hi = np.searchsorted(sorted_f, hi_r, side='right')
    i1, j1 = _expand(r_lo, r_hi)
    i2, j2 = _expand(f_lo, f_hi)
    p = np.concatenate((rise[order_r[j1]], rise[i2]))
    q = np.concatenate((fall[i1], fall[order_f[j2]]))
    return p, q


def _expand(lo: np.ndarray, hi: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Return ``(i, j)`` for every ``j`` in ``range(lo[i], hi[i])``, over all ``i``."""
    counts = np.maximum(hi - lo, 0)
    total = counts.sum()
    owner = np.repeat(np.arange(lo.shape[0]), counts)
    offset = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, lo[owner] + offset


def _interior_roots(ap, sp, aq, sq, d, j):
    """
    Return the (u, v) pairs solving a(t1) = a(t2) = 0.6 mean(a) inside a segment pair.

    With ``t1 = t_p + u``, ``t2 = t_q + v``, ``a(t1) = ap + sp u``, ``a(t2) = aq + sq v``,
    ``d = t_q - t_p`` and ``j = I_q - I_p``. The first condition makes one unknown linear in
    the other (dividing by the steeper slope); the second is then quadratic.
    """
    use_q = np.abs(sq) >= np.abs(sp)
    # v = c0 + c1 u when dividing by sq; u = e0 + e1 v when dividing by sp.
    c0, c1 = (ap - aq) / sq, sp / sq
    qa = sp * (c1 - 1.0) - 0.3 * (sq * c1 * c1 - sp)
    qb = ap * (c1 - 1.0) + sp * (d + c0) - 0.6 * (aq * c1 + sq * c0 * c1 - ap)
    qc = ap * (d + c0) - 0.6 * (j + aq * c0 + 0.5 * sq * c0 * c0)
    ru1, ru2 = _quadratic_roots(qa, qb, qc)
    e0, e1 = (aq - ap) / sp, sq / sp
    ra = sq * (1.0 - e1) - 0.3 * (sq - sp * e1 * e1)
    rb = aq * (1.0 - e1) + sq * (d - e0) - 0.6 * (aq - ap * e1 - sp * e0 * e1)
    rc = aq * (d - e0) - 0.6 * (j - ap * e0 - 0.5 * sp * e0 * e0)
    rv1, rv2 = _quadratic_roots(ra, rb, rc)
    return ((np.where(use_q, ru1, e0 + e1 * rv1), np.where(use_q, c0 + c1 * ru1, rv1)),
            (np.where(use_q, ru2, e0 + e1 * rv2), np.where(use_q, c0 + c1 * ru2, rv2)))


def _quadratic_roots(qa: np.ndarray, qb: np.ndarray, qc: np.ndarray):
    """Return the real roots of ``qa u² + qb u + qc = 0`` elementwise (NaN where none)."""
    disc = qb * qb - 4.0 * qa * qc
    sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    linear = np.abs(qa) < 1e-300
    # Stable form: q = -(b + sign(b) sqrt(disc)) / 2, roots q/a and c/q.
    q = -0.5 * (qb + np.copysign(sq, qb))
    r1 = np.where(linear, -qc / qb, q / qa)
    r2 = np.where(linear, np.nan, qc / q)
    return r1, r2


def cfc_filter(time: np.ndarray, signal: np.ndarray, cfc: float,
               padding: float = 0.010) -> np.ndarray:
    """
    Filter a uniformly sampled signal with the SAE J211 channel frequency class ``cfc``.

    A 2-pole Butterworth low-pass with corner ``2.0775 * cfc`` [Hz] is run forward and
    backward (zero phase), after padding each end with its odd reflection.

    Parameters
    ----------
    time
        Sample times [s]; must be uniformly spaced.
    signal
        1-D signal or 2-D ``(samples, axes)``; each axis is filtered.
    cfc
        Channel frequency class, e.g. 1000 for head acceleration [Hz].
    padding
        Length of the reflected padding at each end [s]; at least 0.010.

    Returns
    -------
    numpy.ndarray
        The filtered signal, same shape.

    """
    from scipy.signal import butter, filtfilt

    check_range('CFC padding', 's', padding, 0.010, math.inf)
    t, x = _check_series(time, signal)
    steps = np.diff(t)
    mean_step = (t[-1] - t[0]) / (t.shape[0] - 1)
    jitter = float(np.max(np.abs(steps - mean_step)) / mean_step)
    if jitter > 1e-3:
        raise DataError(f'CFC filtering needs uniform sampling; the sample spacing varies by '
                        f'{100 * jitter:.3g} % of its mean {mean_step:.6g} s')
    fs = 1.0 / mean_step
    corner = 2.0775 * check_range('CFC class', 'Hz', cfc, 0.0, math.inf, low_open=True)
    if corner >= 0.5 * fs:
        raise ParameterError('CFC class', 'Hz', cfc, f'(0, {0.5 * fs / 2.0775:.6g})',
                             f'the corner 2.0775*CFC must lie below half the sample rate '
                             f'{fs:.6g} Hz')
    b, a = butter(2, corner, fs=fs)
    pad = int(math.ceil(padding * fs))
    pad_width = [(pad, pad)] + [(0, 0)] * (x.ndim - 1)
    padded = np.pad(x, pad_width, mode='reflect', reflect_type='odd')
    filtered = filtfilt(b, a, padded, axis=0, padlen=0)
    return filtered[pad:pad + x.shape[0]]
