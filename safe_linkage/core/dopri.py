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
The Dormand-Prince 5(4) step, written once: its tableau, its trial step and interpolant.

:func:`step_function` builds the one adaptive step on a trial step of
:func:`attempt_function` (written out for ``n`` components); it runs interpreted in
:class:`~safe_linkage.core.integrate.Integrator` and compiled in the kernel of
:mod:`~safe_linkage.core.compiled`. :func:`attempt_arrays` and :func:`hermite_arrays` are
the same arithmetic, term for term, on ``(n, members)`` arrays, for a batch in lockstep
(:func:`~safe_linkage.core.integrate.integrate_batch`). The step ratios after an accepted
and a rejected step are :func:`grow_ratio` and :func:`shrink_ratio`.
"""

from functools import lru_cache
from typing import Callable

import numpy as np

__all__ = ['STEP_OK', 'STEP_UNDERFLOW', 'grow_ratio', 'shrink_ratio', 'attempt_function',
           'hermite_function', 'step_function', 'attempt_arrays', 'hermite_arrays']

STEP_OK = 0
"""Status of a step (:func:`step_function`): accepted."""

STEP_UNDERFLOW = 1
"""Status of a step (:func:`step_function`): its size fell below rounding at the current time."""

# Dormand-Prince 5(4) tableau.
_C2, _C3, _C4, _C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4, _E5, _E6, _E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525,
                                -1 / 40)


def grow_ratio(err, ops):
    """Step ratio after an accepted step with error norm ``err`` (at most 5x)."""
    # The floor stands for err = 0: the ratio is then capped at 5 all the same.
    return ops.minimum(5.0, 0.9 * ops.maximum(err, 1e-10) ** -0.2)


def shrink_ratio(err, ops):
    """Step ratio after a rejected step with error norm ``err`` > 1 (at least 0.2x)."""
    return ops.maximum(0.2, 0.9 * err ** -0.2)


@lru_cache(maxsize=None)
def _generated(n: int):
    """Return ``(make_attempt, hermite)`` written out for a state of ``n`` components."""
    r = range(n)

    def comb(stage, coeffs):
        terms = ' + '.join(f'{c} * k{j}[{{i}}]' for j, c in coeffs)
        return [f'        {stage}_{i} = y[{i}] + h * ({terms.format(i=i)})' for i in r]

    def vec(stage):
        return '(' + ', '.join(f'{stage}_{i}' for i in r) + (',)' if n == 1 else ')')

    lines = ['def make_attempt(f):', '    def attempt(data, t, y, k1, h, t_new, rtol, atol):']
    lines += comb('s2', [(1, '_A21')])
    lines.append(f'        k2 = f(data, t + _C2 * h, {vec("s2")})')
    lines += comb('s3', [(1, '_A31'), (2, '_A32')])
    lines.append(f'        k3 = f(data, t + _C3 * h, {vec("s3")})')
    lines += comb('s4', [(1, '_A41'), (2, '_A42'), (3, '_A43')])
    lines.append(f'        k4 = f(data, t + _C4 * h, {vec("s4")})')
    lines += comb('s5', [(1, '_A51'), (2, '_A52'), (3, '_A53'), (4, '_A54')])
    lines.append(f'        k5 = f(data, t + _C5 * h, {vec("s5")})')
    lines += comb('s6', [(1, '_A61'), (2, '_A62'), (3, '_A63'), (4, '_A64'), (5, '_A65')])
    lines.append(f'        k6 = f(data, t + h, {vec("s6")})')
    lines += comb('yn', [(1, '_B1'), (3, '_B3'), (4, '_B4'), (5, '_B5'), (6, '_B6')])
    lines.append(f'        k7 = f(data, t_new, {vec("yn")})')
    lines.append('        acc = 0.0')
    for i in r:
        lines.append(f'        e = h * (_E1 * k1[{i}] + _E3 * k3[{i}] + _E4 * k4[{i}]'
                     f' + _E5 * k5[{i}] + _E6 * k6[{i}] + _E7 * k7[{i}])')
        # max(|y|, |y_new|) as arithmetic, so the same code runs on floats and arrays.
        lines.append(f'        a = abs(y[{i}])')
        lines.append(f'        b = abs(yn_{i})')
        lines.append('        e = e / (atol + rtol * 0.5 * (a + b + abs(a - b)))')
        lines.append('        acc += e * e')
    lines.append(f'        return {vec("yn")}, k7, acc')
    lines.append('    return attempt')
    lines.append('')
    lines.append('def hermite(y0, f0, y1, f1, h, s):')
    lines.append('    s2 = s * s')
    lines.append('    s3 = s2 * s')
    lines.append('    h00 = 2.0 * s3 - 3.0 * s2 + 1.0')
    lines.append('    h10 = (s3 - 2.0 * s2 + s) * h')
    lines.append('    h01 = -2.0 * s3 + 3.0 * s2')
    lines.append('    h11 = (s3 - s2) * h')
    for i in r:
        lines.append(f'    v_{i} = h00 * y0[{i}] + h10 * f0[{i}] + h01 * y1[{i}] + h11 * f1[{i}]')
    lines.append(f'    return {vec("v")}')
    namespace = {name: value for name, value in globals().items() if name.startswith('_')}
    exec('\n'.join(lines), namespace)  # noqa: S102 - generated from constants above only
    return namespace['make_attempt'], namespace['hermite']


@lru_cache(maxsize=None)
def attempt_function(n: int, f: Callable):
    """
    Return ``attempt(data, t, y, k1, h, t_new, rtol, atol) -> (y_new, k7, sum_sq_err)``.

    One Dormand-Prince trial step written out for a state of ``n`` components, calling the
    derivative function as ``f(data, t, y)``: unrolled arithmetic on locals runs several
    times faster in CPython than loops over components, and compiles as it stands (``f`` is
    a closure variable, so a compiler calls it directly). Each component may be a float or
    a numpy array (a batch of systems in lockstep).
    """
    return _generated(n)[0](f)


def hermite_function(n: int):
    """
    Return ``hermite(y0, f0, y1, f1, h, s)``, the cubic Hermite interpolant of ``n`` components.

    At fraction ``s`` of a step of length ``h`` from ``(y0, f0)`` to ``(y1, f1)``: it matches
    the state and its derivative at both ends, so it is accurate to fourth order in the step
    size like the method itself.
    """
    return _generated(n)[1]


def step_function(attempt, n: int, ops):
    """
    Return the one Dormand-Prince step, built on a trial step of :func:`attempt_function`.

    ``step(data, t, y, k1, h, t_limit, max_step, rtol, atol)`` takes one accepted step from
    ``t`` with the derivative output ``k1`` there, trying ``h`` (the last accepted step's
    proposal) at most ``max_step`` long, never past ``t_limit`` [s]. :class:`Integrator`
    runs it interpreted; the compiled kernel compiles the same function (``attempt``,
    ``n`` and ``ops`` are closure variables).

    It returns ``(status, t_new, y_new, k_new, h_next, attempts)``: :data:`STEP_OK` with
    the new point, the next step's proposal and the trials it took (the last one accepted),
    or :data:`STEP_UNDERFLOW` with the point unchanged.
    """

    def dp_step(data, t, y, k1, h, t_limit, max_step, rtol, atol):
        h_next = h
        h = ops.minimum(h, max_step)
        last = False
        if t + h >= t_limit:
            h = t_limit - t
            last = True
        attempts = 0
        while True:
            t_new = t_limit if last else t + h
            y_new, k7, acc = attempt(data, t, y, k1, h, t_new, rtol, atol)
            attempts += 1
            err_norm = ops.sqrt(acc / n)
            if err_norm <= 1.0:
                if not last:
                    h_next = h * grow_ratio(err_norm, ops)
                return STEP_OK, t_new, y_new, k7, h_next, attempts
            h *= shrink_ratio(err_norm, ops)
            last = False
            if h < 1e-14 * ops.maximum(1.0, ops.absolute(t)):
                return STEP_UNDERFLOW, t, y, k1, h_next, attempts

    return dp_step


def attempt_arrays(f, t, y, k1, h, t_new, rtol, atol):
    """
    One Dormand-Prince trial step of a batch: ``(y_new, k7, sum_sq_err)``.

    The arithmetic of :func:`attempt_function`, term for term in the same order, on the
    state as one ``(n, members)`` array instead of ``n`` separate components.
    """
    n = y.shape[0]
    d1 = k1[:n]
    k2 = f(t + _C2 * h, y + h * (_A21 * d1))
    d2 = k2[:n]
    k3 = f(t + _C3 * h, y + h * (_A31 * d1 + _A32 * d2))
    d3 = k3[:n]
    k4 = f(t + _C4 * h, y + h * (_A41 * d1 + _A42 * d2 + _A43 * d3))
    d4 = k4[:n]
    k5 = f(t + _C5 * h, y + h * (_A51 * d1 + _A52 * d2 + _A53 * d3 + _A54 * d4))
    d5 = k5[:n]
    k6 = f(t + h, y + h * (_A61 * d1 + _A62 * d2 + _A63 * d3 + _A64 * d4 + _A65 * d5))
    d6 = k6[:n]
    y_new = y + h * (_B1 * d1 + _B3 * d3 + _B4 * d4 + _B5 * d5 + _B6 * d6)
    k7 = f(t_new, y_new)
    e = h * (_E1 * d1 + _E3 * d3 + _E4 * d4 + _E5 * d5 + _E6 * d6 + _E7 * k7[:n])
    a = np.abs(y)
    b = np.abs(y_new)
    e = e / (atol + rtol * 0.5 * (a + b + np.abs(a - b)))
    return y_new, k7, np.add.reduce(e * e, axis=0)


def hermite_arrays(y0, f0, y1, f1, h, s):
    """Return the interpolant of :func:`hermite_function` on ``(n, members)`` arrays."""
    s2 = s * s
    s3 = s2 * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = (s3 - 2.0 * s2 + s) * h
    h01 = -2.0 * s3 + 3.0 * s2
    h11 = (s3 - s2) * h
    return h00 * y0 + h10 * f0 + h01 * y1 + h11 * f1
