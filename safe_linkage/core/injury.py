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
The maximum is taken over continuous ``t1`` and ``t2``, not only sample instants:

1. The best window of full length ``W`` is found exactly (between breakpoints the
   integral over a sliding window is quadratic in its start).
2. Unless ``t1`` is the record's start, optimality needs ``a(t1) >= 0.6 * mean(a)`` (else
   moving ``t1`` later would raise HIC) and ``mean(a) >= (H/W)^0.4``; the same holds for
   ``t2``. So only segments reaching ``0.6 (H0/W)^0.4`` can hold either end.
3. When few segments qualify (sparse or short pulses), every kind of optimum is listed in
   closed form: both ends at samples, one end at a sample and the other stationary inside a
   segment, or both stationary inside segments. That search is exhaustive.
4. When many qualify (densely sampled pulses), the best pair on a regular grid of them
   starts a coordinate ascent, each step exact over one end, finished by Newton's method on
   the optimality conditions ``a(t1) = a(t2) = 0.6 * mean(a)``.
"""

from dataclasses import dataclass
import math
from typing import Tuple

import numpy as np

from safe_linkage.core.errors import check_range, DataError, ParameterError
from safe_linkage.core.scenario import GRAVITY

__all__ = ['HicResult', 'hic', 'cfc_filter', 'resultant', 'with_zero_crossings', 'GRAVITY',
           'MAX_ACCEL_G', 'MIN_SAMPLE_SPACING', 'MAX_ABS_TIME']

MAX_ACCEL_G = 1.0e6
"""Largest acceleration magnitude HIC accepts [g]; real head impacts stay below 1e4 g."""

MIN_SAMPLE_SPACING = 1.0e-12
"""Smallest time between samples [s]; finer than any recorder or integrator step."""

MAX_ABS_TIME = 1.0e6
"""Largest magnitude of a sample time [s] (about 11 days)."""

_PAIR_POINTS = 320
_EXHAUSTIVE_SEGMENTS = 160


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
    if unit not in ('mps2', 'g'):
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
    return _hic(t, resultant(a), float(window))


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


def _hic(t: np.ndarray, a: np.ndarray, w: float) -> HicResult:
    n = t.shape[0]
    dt = np.diff(t)
    slope = np.diff(a) / dt
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (a[:-1] + a[1:]) * dt)))
    t0, t_end = t[0], t[-1]

    def cum_at(tq: np.ndarray) -> np.ndarray:
        k = np.minimum(np.maximum(np.searchsorted(t, tq, side='right') - 1, 0), n - 2)
        u = tq - t[k]
        return cum[k] + a[k] * u + 0.5 * slope[k] * u * u

    def value(t1, t2, i1, i2):
        # Callers pass spans > 0 only.
        span = t2 - t1
        return span * (np.maximum(i2 - i1, 0.0) / span) ** 2.5

    # 1. The best full-length window, exactly: between breakpoints (sample times and sample
    #    times less W) both ends stay on one segment each, so I(t1 + W) - I(t1) is quadratic.
    if t_end - t0 > w:
        brk = np.sort(np.concatenate((t, t - w)))
        brk = brk[(brk >= t0) & (brk <= t_end - w)]
        if brk.shape[0] < 2:
            brk = np.array([t0, t_end - w])
        mid = 0.5 * (brk[:-1] + brk[1:])
        p = np.minimum(np.maximum(np.searchsorted(t, mid, side='right') - 1, 0), n - 2)
        q = np.minimum(np.maximum(np.searchsorted(t, mid + w, side='right') - 1, 0), n - 2)
        # a(t1 + W) - a(t1) = 0 on the interval, linear in t1.
        with np.errstate(divide='ignore', invalid='ignore'):
            num = a[q] - slope[q] * (t[q] - w) - a[p] + slope[p] * t[p]
            root = -num / (slope[q] - slope[p])
        inside = np.isfinite(root) & (root > brk[:-1]) & (root < brk[1:])
        # Each start lies on segment p (its end on segment q) of its interval.
        starts = np.concatenate((brk[:-1], brk[-1:], root[inside]))
        ps = np.concatenate((p, p[-1:], p[inside]))
        qs = np.concatenate((q, q[-1:], q[inside]))
        u1 = starts - t[ps]
        u2 = starts + w - t[qs]
        # At a fixed span HIC grows with the integral, so maximise that and raise once.
        area = (cum[qs] + a[qs] * u2 + 0.5 * slope[qs] * u2 * u2
                - cum[ps] - a[ps] * u1 - 0.5 * slope[ps] * u1 * u1)
        k_best = int(np.argmax(area))
        t_best = float(starts[k_best])
        t_stop = min(t_best + w, float(t_end))  # no rounding past the record
        best = (float(value(t_best, t_best + w, 0.0, area[k_best])), t_best, t_stop)
    else:
        best = (float(value(t0, t_end, cum[0], cum[-1])), float(t0), float(t_end))
    lags = np.where(dt <= w, value(t[:-1], t[1:], cum[:-1], cum[1:]), 0.0)
    k = int(np.argmax(lags))
    if lags[k] > best[0]:
        best = (float(lags[k]), float(t[k]), float(t[k + 1]))
    if best[0] <= 0.0:
        return HicResult(0.0, float(t0), float(t0), w)
    full_window = best

    # 2. Segments that can hold an end of the optimal window.
    threshold = 0.6 * (best[0] / w) ** 0.4
    seg_ok = np.maximum(a[:-1], a[1:]) >= threshold
    seg_ok[0] = True
    seg_ok[-1] = True
    segs = np.flatnonzero(seg_ok)
    if segs.shape[0] <= _EXHAUSTIVE_SEGMENTS:
        h, t1, t2 = _hic_exhaustive(t, a, dt, slope, cum, w, best, segs, value)
        return HicResult(h, t1, t2, w)

    # 3a. Starting points: the best full-length window, the best single segment, a window
    #     ending at the peak sample, and the best pair of candidate samples (HIC² =
    #     area⁵ / span³ ranks pairs without fractional powers).
    k_peak = int(np.argmax(a))
    starts_found = [full_window, best, (0.0, float(t[k_peak]), float(t[k_peak]))]
    points = np.zeros(n, dtype=bool)
    points[:-1] |= seg_ok
    points[1:] |= seg_ok
    cand = np.flatnonzero(points)
    if cand.shape[0] > _PAIR_POINTS:
        # Densely sampled: a regular subset of the samples is a fine enough grid.
        cand = cand[np.linspace(0, cand.shape[0] - 1, _PAIR_POINTS).astype(int)]
        tc, cc = t[cand], cum[cand]
    else:
        # Sparsely sampled: add points inside the segments, so that the grid of pairs
        # also sees optima far from any pair of samples.
        per = max(1, min(16, _PAIR_POINTS // max(segs.shape[0], 1)))
        frac = np.arange(1, per) / per
        u = dt[segs][:, None] * frac[None, :]
        inner_t = (t[segs][:, None] + u).ravel()
        inner_c = (cum[segs][:, None] + a[segs][:, None] * u
                   + 0.5 * slope[segs][:, None] * u * u).ravel()
        tc = np.concatenate((t[cand], inner_t))
        cc = np.concatenate((cum[cand], inner_c))
        order = np.argsort(tc, kind='stable')
        tc, cc = tc[order], cc[order]
    block = 256
    pair = (-1.0, 0, 0)
    for lo in range(0, cand.shape[0] - 1, block):
        hi = min(lo + block, cand.shape[0])
        col_hi = int(np.searchsorted(tc, tc[hi - 1] + w, side='right'))
        span = tc[lo + 1:col_hi][None, :] - tc[lo:hi][:, None]
        area = np.maximum(cc[lo + 1:col_hi][None, :] - cc[lo:hi][:, None], 0.0)
        ok = (span > 0.0) & (span <= w)
        span = np.where(ok, span, 1.0)
        area2 = area * area
        rank = np.where(ok, area2 * area2 * area / (span * span * span), -1.0)
        k = int(np.argmax(rank))
        if rank.flat[k] > pair[0]:
            r, c = divmod(k, rank.shape[1])
            pair = (float(rank.flat[k]), lo + r, lo + 1 + c)
    if pair[0] > 0.0:
        t1, t2 = float(tc[pair[1]]), float(tc[pair[2]])
        starts_found.append((float(value(t1, t2, cc[pair[1]], cc[pair[2]])), t1, t2))

    # 3b. Coordinate ascent, each step exact over one end.
    seg_t, seg_a, seg_s, seg_c = t[segs], a[segs], slope[segs], cum[segs]
    seg_end = t[segs + 1]

    def best_t1(t2: float) -> Tuple[float, float]:
        low = max(t0, t2 - w)
        i2 = float(cum_at(np.array([t2]))[0])
        mask = (seg_end > low) & (seg_t < t2)
        tp, al, s, ip, te = seg_t[mask], seg_a[mask], seg_s[mask], seg_c[mask], seg_end[mask]
        d0 = t2 - tp
        roots = _quadratic_roots(-0.7 * s, s * d0 - 0.4 * al, al * d0 - 0.6 * (i2 - ip))
        c = np.concatenate(([low], tp, te, tp + roots[0], tp + roots[1]))
        c = np.minimum(np.maximum(c, low), t2)
        c = c[c < t2]
        if c.shape[0] == 0:
            return 0.0, low
        h = value(c, np.full_like(c, t2), cum_at(c), i2)
        k = int(np.argmax(h))
        return float(h[k]), float(c[k])

    def best_t2(t1: float) -> Tuple[float, float]:
        high = min(t_end, t1 + w)
        i1 = float(cum_at(np.array([t1]))[0])
        mask = (seg_end > t1) & (seg_t < high)
        tq, al, s, iq, te = seg_t[mask], seg_a[mask], seg_s[mask], seg_c[mask], seg_end[mask]
        e0 = tq - t1
        roots = _quadratic_roots(0.7 * s, 0.4 * al + s * e0, al * e0 - 0.6 * (iq - i1))
        c = np.concatenate(([high], tq, te, tq + roots[0], tq + roots[1]))
        c = np.minimum(np.maximum(c, t1), high)
        c = c[c > t1]
        if c.shape[0] == 0:
            return 0.0, high
        h = value(np.full_like(c, t1), c, i1, cum_at(c))
        k = int(np.argmax(h))
        return float(h[k]), float(c[k])

    def polish(t1: float, t2: float):
        """Newton on the interior optimality conditions a(t1) = a(t2) = 0.6 mean(a)."""
        p = min(max(int(np.searchsorted(t, t1, side='right')) - 1, 0), n - 2)
        q = min(max(int(np.searchsorted(t, t2, side='right')) - 1, 0), n - 2)
        if p == q:
            return None
        ap, sp, tp, ip = a[p], slope[p], t[p], cum[p]
        aq, sq, tq, iq = a[q], slope[q], t[q], cum[q]
        for _ in range(8):
            u, v = t1 - tp, t2 - tq
            a1, a2 = ap + sp * u, aq + sq * v
            area = (iq + aq * v + 0.5 * sq * v * v) - (ip + ap * u + 0.5 * sp * u * u)
            span = t2 - t1
            g1 = a1 * span - 0.6 * area
            g2 = a2 * span - 0.6 * area
            j11, j12 = sp * span - 0.4 * a1, a1 - 0.6 * a2
            j21, j22 = 0.6 * a1 - a2, sq * span + 0.4 * a2
            det = j11 * j22 - j12 * j21
            if det == 0.0:
                return None
            d1 = (g1 * j22 - g2 * j12) / det
            d2 = (j11 * g2 - j21 * g1) / det
            t1, t2 = t1 - d1, t2 - d2
            if not (t[p] <= t1 <= t[p + 1] and t[q] <= t2 <= t[q + 1] and 0.0 < t2 - t1 <= w):
                return None
            if abs(d1) + abs(d2) <= 1e-15 * max(1.0, abs(t2)):
                break
        u, v = t1 - tp, t2 - tq
        area = (iq + aq * v + 0.5 * sq * v * v) - (ip + ap * u + 0.5 * sp * u * u)
        return float(value(t1, t2, 0.0, area)), float(t1), float(t2)

    result = full_window
    visited = set()
    for h0, t1, t2 in sorted(starts_found, reverse=True):
        current = (h0, t1, t2)
        for _ in range(200):
            # The ascent is deterministic in t2: a t2 seen before retraces an earlier path.
            key = round(current[2], 13)
            if key in visited:
                break
            visited.add(key)
            h_a, t1 = best_t1(current[2])
            h_b, t2 = best_t2(t1)
            polished = polish(t1, t2)
            if polished is not None and polished[0] > h_b:
                h_b, t1, t2 = polished
            if h_b <= current[0] * (1.0 + 1e-11):
                break
            current = (h_b, t1, t2)
        if current[0] > result[0]:
            result = current
    return HicResult(result[0], result[1], result[2], w)


def _hic_exhaustive(t, a, dt, slope, cum, w, best, segs, value):
    """
    Return the exact optimum when few segments qualify, by listing every kind of optimum.

    Each is in closed form on the piecewise-linear signal: (a) both ends at samples; (b) t1
    at a sample, t2 stationary inside a segment; (c) the mirror of (b); (d) both stationary
    inside segments, a(t1) = a(t2) = 0.6 mean(a). With the full-length windows (``best``
    already holds the best of those) this is exhaustive. Blocks of pairs whose upper bound
    cannot beat the best so far are skipped.
    """
    n = t.shape[0]
    threshold = 0.6 * (best[0] / w) ** 0.4
    pts = np.unique(np.concatenate(([0], np.flatnonzero(a >= threshold), [n - 1])))
    candidates = [best]
    top = [best[0]]
    seg_t, seg_h, seg_a, seg_s, seg_c = t[segs], dt[segs], a[segs], slope[segs], cum[segs]
    pt_t, pt_c = t[pts], cum[pts]
    range_max = _RangeMax(a)

    def promising(r0, r1, c0, c1):
        """Whether windows from [r0, r1] to [c0, c1] might beat the best so far."""
        longest = min(c1 - r0, w)
        i0 = max(int(np.searchsorted(t, r0, side='right')) - 1, 0)
        i1 = min(int(np.searchsorted(t, c1, side='left')), n - 1)
        a_max = range_max(i0, i1)
        # h = span * mean^2.5 <= span * max(a)^2.5, and h <= area^2.5 / span^1.5.
        bound = longest * a_max ** 2.5
        shortest = c0 - r1
        if shortest > 0.0:
            area = cum[i1] - cum[i0]
            bound = min(bound, area ** 2.5 / shortest ** 1.5)
        return bound > top[0]

    def keep_best(t1, t2, area):
        ok = (t2 > t1) & (t2 - t1 <= w) & np.isfinite(t1) & np.isfinite(t2)
        if not ok.any():
            return
        t1, t2, area = t1[ok], t2[ok], area[ok]
        span = t2 - t1
        area = np.maximum(area, 0.0)
        rank = area * area * area * area * area / (span * span * span)  # HIC², no powers
        k = int(np.argmax(rank))
        candidates.append((float(value(t1[k], t2[k], 0.0, area[k])), float(t1[k]),
                           float(t2[k])))
        top[0] = max(top[0], candidates[-1][0])

    def cum_on(k_seg, u):
        return seg_c[k_seg] + seg_a[k_seg] * u + 0.5 * seg_s[k_seg] * u * u

    # (a) sample pairs: first a sparse subset, for a strong bound early, then all.
    sparse = np.unique(np.linspace(0, pt_t.shape[0] - 1, min(pt_t.shape[0], 200)).astype(int))
    for rows, cols in _window_blocks(pt_t[sparse], pt_t[sparse], pt_t[sparse], w):
        t1, t2 = pt_t[sparse][rows][:, None], pt_t[sparse][cols][None, :]
        keep_best(*np.broadcast_arrays(t1, t2),
                  pt_c[sparse][cols][None, :] - pt_c[sparse][rows][:, None])
    for rows, cols in _window_blocks(pt_t, pt_t, pt_t, w, promising):
        t1, t2 = pt_t[rows][:, None], pt_t[cols][None, :]
        keep_best(*np.broadcast_arrays(t1, t2), pt_c[cols][None, :] - pt_c[rows][:, None])
    with np.errstate(divide='ignore', invalid='ignore'):
        # (b) t1 = sample, t2 = t_q + u on segment q: 0.7 s u² + (0.4 al + s E) u
        #     + (al E - 0.6 K) = 0 with E = t_q - t1 and K = I_q - I1.
        for rows, cols in _window_blocks(pt_t, pt_t, seg_t, w, promising, seg_t + seg_h):
            t1, i1 = pt_t[rows][:, None], pt_c[rows][:, None]
            q = np.arange(cols.start, cols.stop)[None, :]
            e0, k0 = seg_t[q] - t1, seg_c[q] - i1
            for u in _quadratic_roots(0.7 * seg_s[q] + 0 * t1,
                                      0.4 * seg_a[q] + seg_s[q] * e0,
                                      seg_a[q] * e0 - 0.6 * k0):
                u = np.where((u >= 0.0) & (u <= seg_h[q]), u, np.nan)
                keep_best(np.broadcast_to(t1, u.shape), seg_t[q] + u, cum_on(q, u) - i1)
        # (c) t2 = sample, t1 = t_p + u on segment p: -0.7 s u² + (s D - 0.4 al) u
        #     + (al D - 0.6 J) = 0 with D = t2 - t_p and J = I2 - I_p.
        for rows, cols in _window_blocks(seg_t, seg_t + seg_h, pt_t, w, promising):
            p = np.arange(rows.start, rows.stop)[:, None]
            t2, i2 = pt_t[cols][None, :], pt_c[cols][None, :]
            d0, j0 = t2 - seg_t[p], i2 - seg_c[p]
            for u in _quadratic_roots(-0.7 * seg_s[p] + 0 * t2,
                                      seg_s[p] * d0 - 0.4 * seg_a[p],
                                      seg_a[p] * d0 - 0.6 * j0):
                u = np.where((u >= 0.0) & (u <= seg_h[p]), u, np.nan)
                keep_best(seg_t[p] + u, np.broadcast_to(t2, u.shape), i2 - cum_on(p, u))
        # (d) both inside segments p < q.
        for rows, cols in _window_blocks(seg_t, seg_t + seg_h, seg_t, w, promising,
                                         seg_t + seg_h):
            p = np.arange(rows.start, rows.stop)[:, None]
            q = np.arange(cols.start, cols.stop)[None, :]
            for u, v in _interior_roots(seg_a[p], seg_s[p], seg_a[q], seg_s[q],
                                        seg_t[q] - seg_t[p], seg_c[q] - seg_c[p]):
                ok = (u >= 0.0) & (u <= seg_h[p]) & (v >= 0.0) & (v <= seg_h[q]) & (q > p)
                u, v = np.where(ok, u, np.nan), np.where(ok, v, np.nan)
                keep_best(seg_t[p] + u, seg_t[q] + v, cum_on(q, v) - cum_on(p, u))
    return max(candidates)


def _window_blocks(row_start: np.ndarray, row_end: np.ndarray, col_t: np.ndarray, w: float,
                   promising=None, col_end: np.ndarray = None, block: int = 96):
    """
    Yield ``(rows, cols)`` slices covering every row-column pair that can form a window.

    Rows span ``[row_start, row_end]`` (a sample: both equal; a segment: its ends); a column
    at ``col_t`` (ending at ``col_end``) qualifies when it is not before the row's start and
    not beyond its end + w. ``promising(r0, r1, c0, c1)`` may veto a block of pairs.
    """
    col_end = col_t if col_end is None else col_end
    for lo in range(0, row_start.shape[0], block):
        hi = min(lo + block, row_start.shape[0])
        start = int(np.searchsorted(col_t, row_start[lo], side='left'))
        stop = int(np.searchsorted(col_t, row_end[hi - 1] + w, side='right'))
        for c_lo in range(start, stop, block):
            c_hi = min(c_lo + block, stop)
            if promising is None or promising(row_start[lo], row_end[hi - 1], col_t[c_lo],
                                              col_end[c_hi - 1]):
                yield slice(lo, hi), slice(c_lo, c_hi)


class _RangeMax:
    """Maximum of an array over index ranges, by a sparse table (O(1) per query)."""

    def __init__(self, values: np.ndarray) -> None:
        self.levels = [values]
        span = 1
        while 2 * span <= values.shape[0]:
            prev = self.levels[-1]
            self.levels.append(np.maximum(prev[:-span], prev[span:]))
            span *= 2

    def __call__(self, i0: int, i1: int) -> float:
        k = (i1 - i0 + 1).bit_length() - 1
        level = self.levels[k]
        return float(max(level[i0], level[i1 - (1 << k) + 1]))


def _interior_roots(ap, sp, aq, sq, d, j):
    """
    Yield the (u, v) pairs solving a(t1) = a(t2) = 0.6 mean(a) inside a segment pair.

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
    roots_u = _quadratic_roots(qa, qb, qc)
    e0, e1 = (aq - ap) / sp, sq / sp
    ra = sq * (1.0 - e1) - 0.3 * (sq - sp * e1 * e1)
    rb = aq * (1.0 - e1) + sq * (d - e0) - 0.6 * (aq - ap * e1 - sp * e0 * e1)
    rc = aq * (d - e0) - 0.6 * (j - ap * e0 - 0.5 * sp * e0 * e0)
    roots_v = _quadratic_roots(ra, rb, rc)
    for ru, rv in zip(roots_u, roots_v):
        u = np.where(use_q, ru, e0 + e1 * rv)
        v = np.where(use_q, c0 + c1 * ru, rv)
        yield u, v


def _quadratic_roots(qa: np.ndarray, qb: np.ndarray, qc: np.ndarray):
    """Return the real roots of ``qa u² + qb u + qc = 0`` elementwise (NaN where none)."""
    with np.errstate(divide='ignore', invalid='ignore'):
        disc = qb * qb - 4.0 * qa * qc
        sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        linear = np.abs(qa) < 1e-300
        # Stable form: q = -(b + sign(b) sqrt(disc)) / 2, roots q/a and c/q.
        q = -0.5 * (qb + np.copysign(sq, qb))
        r1 = np.where(linear, -qc / qb, q / qa)
        r2 = np.where(linear, np.nan, qc / q)
    return [r1, r2]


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
