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
The impact model and its integrator compiled with numba: the same functions, not a copy.

Importing this module imports numba; :mod:`~safe_linkage.core.kernel` does so only when
the compiled kernel is wanted, and falls back to the interpreted path when it fails.

Nothing here states physics or numerics: :func:`~safe_linkage.core.dynamics.equations`,
the linkage's torque law, the contact table's evaluation, the base drive and the
integrator's step (:func:`~safe_linkage.core.dopri.step_function`) are compiled as they
are, with :data:`~safe_linkage.core.elementwise.SCALAR_OPS` itself as their elementary
operations (numba learns its type here: each method compiles to the float function it
stands for). HIC (:func:`~safe_linkage.core.injury.hic`) compiles as it stands too, with
two of its primitives, a merge and a search of sorted arrays, given loops here that return
numpy's results in linear time. What is written here is the glue: the entry points'
plain-array arguments and the whole-impact loop, which samples as
:func:`~safe_linkage.core.impact.simulate` does.

Functions reach compiled code only by name or as closure variables, never as argument
values: numba would embed a value's address, and such code cannot be cached.

Compiled code is cached on disk, in a folder named by a hash of every source compiled into
it (:data:`SOURCE_KEYS`, with numba's version): under ``$NUMBA_CACHE_DIR/safe_linkage``
when that is set, else ``~/.cache/safe_linkage/kernel`` (``$XDG_CACHE_HOME``), else in
``__pycache__`` next to this file; with none writable it compiles at every start. numba's own
locators key the cache by this file's path and check this file alone for changes; keyed by
the sources instead, an edit of the physics compiles anew rather than loading a stale
kernel, and every install of the same sources (the venv, a colcon install, a read-only
one) shares one cache, which ``./scripts/bootstrap`` fills. The model and HIC have a key
each, so an edit of one leaves the other's cache in place.
"""

import hashlib
import importlib
import math
import os
import tempfile
from typing import Optional

import numba
from numba import types
from numba.core import caching
from numba.extending import models, overload, overload_method, register_jitable
from numba.extending import register_model, typeof_impl
from numba.np.unsafe.ndarray import to_fixed_tuple
import numpy as np

from safe_linkage.core import contact, dopri, dynamics, injury, linkage, motion
from safe_linkage.core.elementwise import SCALAR_OPS
from safe_linkage.core.integrate import IMPACT_BUDGET, IMPACT_OK, IMPACT_UNDERFLOW

__all__ = ['SOURCE_KEYS', 'ENTRIES', 'CACHING', 'ROW_WIDTH', 'STATE_SIZE', 'PLAN_SIZE']

STATE_SIZE = 6
"""Components of the impact model's state."""

ROW_WIDTH = STATE_SIZE + STATE_SIZE + len(dynamics.EXTRA_NAMES)
"""Columns of a sample row: the state, then the derivative function's output."""

PLAN_SIZE = 9
"""Length of a drive plan ``(t0, c0, ..., c5, kp, kd)``."""

_MODEL_MODULES = ('elementwise', 'linkage', 'contact', 'motion', 'dynamics', 'dopri',
                  'integrate', 'compiled')
_HIC_MODULES = ('injury', 'compiled')


def _source_key(names) -> str:
    """Return a hash of numba's version and the source of the named core modules."""
    digest = hashlib.sha256(numba.__version__.encode())
    for name in names:
        module = importlib.import_module(f'safe_linkage.core.{name}')
        spec = module.__spec__
        data = spec.loader.get_data(spec.origin) if spec and spec.origin else b''
        digest.update(name.encode() + b'\0' + data + b'\0')
    return digest.hexdigest()


SOURCE_KEYS = (_source_key(_MODEL_MODULES), _source_key(_HIC_MODULES))
"""Hashes of the sources compiled into the model's entry points and into HIC's: the names
of their cache folders."""


# IEEE arithmetic, as numpy's: a division by zero gives inf or NaN where Python would raise
# (HIC's candidate roots rely on it; the equations and the step never divide by zero).
_OPTIONS = {'error_model': 'numpy'}
_jit = numba.njit(**_OPTIONS)


def _cache_root() -> Optional[str]:
    """Return the writable folder the kernel's caches go under, or None if there is none."""
    if numba.config.CACHE_DIR:
        candidates = [os.path.join(numba.config.CACHE_DIR, 'safe_linkage')]
    else:
        home = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'),
                                                                '.cache')
        candidates = [os.path.join(home, 'safe_linkage', 'kernel')]
    # Last, next to this file (numba's own first choice), where the home has no room.
    candidates.append(os.path.join(os.path.dirname(os.path.abspath(__file__)), '__pycache__',
                                   'safe_linkage-kernel'))
    for root in candidates:
        try:
            os.makedirs(root, exist_ok=True)
            tempfile.TemporaryFile(dir=root).close()
        except OSError:
            continue
        return root
    return None


CACHE_ROOT = _cache_root()
"""Where the compiled code is cached (None: nowhere writable, compiled at every start)."""

CACHING = CACHE_ROOT is not None
"""Whether the compiled entry points are cached on disk."""


def _cache_class(key: str):
    """Return a numba function cache kept in the folder of ``key``, stamped with it."""

    class Locator(caching._CacheLocator):
        """The folder of ``key`` under :data:`CACHE_ROOT`, for any install of the sources."""

        def __init__(self, py_func, py_file) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno

        def get_cache_path(self) -> str:
            return os.path.join(CACHE_ROOT, key[:32])

        def get_source_stamp(self) -> str:
            return key

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            locator = cls(py_func, py_file)
            try:
                locator.ensure_cache_path()
            except OSError:
                return None
            return locator

    class Impl(caching.CompileResultCacheImpl):
        """numba's cache of compile results, found by :class:`Locator` alone."""

        _locator_classes = [Locator]

    class Cache(caching.FunctionCache):
        """numba's function cache on :class:`Impl`."""

        _impl_class = Impl

    return Cache


def _cached(key: str):
    """Return a decorator: compile a function, cached under ``key`` where that is possible."""

    def decorate(function):
        dispatcher = numba.njit(**_OPTIONS)(function)
        if CACHING:
            # numba's own enable_caching(), with this cache class in place of its default
            # (which would raise, finding no locator, if the folder went read-only since).
            try:
                dispatcher._cache = _cache_class(key)(function)
            except RuntimeError:
                pass
        return dispatcher

    return decorate


# The functions the compiled code calls by name compile as they are.
for _function in (contact.bisect_right_of, contact.table_force, linkage.restoring_torque,
                  linkage.effective_preload_force, linkage.axial_separating_force,
                  motion.quintic_state, motion.tracking_acceleration, dynamics.equations,
                  dopri.grow_ratio, dopri.shrink_ratio, injury._hic, injury._full_windows,
                  injury._one_end_stationary, injury._both_ends_stationary, injury._better,
                  injury._value, injury._on_segment, injury._cum_on, injury._level_pairs,
                  injury._expand, injury._interior_roots, injury._quadratic_roots):
    register_jitable(**_OPTIONS)(_function)


class _ScalarOpsType(types.Dummy):
    """numba's type of SCALAR_OPS: no data, each method the float function it stands for."""

    def __init__(self) -> None:
        super().__init__('ScalarOps')


_SCALAR_OPS_TYPE = _ScalarOpsType()
register_model(_ScalarOpsType)(models.OpaqueModel)


@typeof_impl.register(type(SCALAR_OPS))
def _typeof_scalar_ops(value, context):
    return _SCALAR_OPS_TYPE


# What SCALAR_OPS does, compiled: builtin max and min keep the first argument on ties and
# NaN, as numba's do.
@overload_method(_ScalarOpsType, 'cos')
def _cos(ops, x):
    return lambda ops, x: math.cos(x)


@overload_method(_ScalarOpsType, 'sin')
def _sin(ops, x):
    return lambda ops, x: math.sin(x)


@overload_method(_ScalarOpsType, 'sqrt')
def _sqrt(ops, x):
    return lambda ops, x: math.sqrt(x)


@overload_method(_ScalarOpsType, 'copysign')
def _copysign(ops, x, y):
    return lambda ops, x, y: math.copysign(x, y)


@overload_method(_ScalarOpsType, 'maximum')
def _maximum(ops, a, b):
    return lambda ops, a, b: max(a, b)


@overload_method(_ScalarOpsType, 'minimum')
def _minimum(ops, a, b):
    return lambda ops, a, b: min(a, b)


@overload_method(_ScalarOpsType, 'absolute')
def _absolute(ops, x):
    return lambda ops, x: abs(x)


@overload_method(_ScalarOpsType, 'where')
def _where(ops, condition, if_true, if_false):
    return lambda ops, condition, if_true, if_false: if_true if condition else if_false


@overload(contact.contact_force)
def _contact_force(law, penetration):
    # In the kernel a contact law is the table of ContactLaw.arrays().
    if isinstance(law, types.BaseTuple):
        return lambda law, penetration: contact.table_force(law, penetration)
    return None


@overload(injury._merge_sorted)
def _merge_sorted(a, b):
    def merge(a, b):
        out = np.empty(a.shape[0] + b.shape[0])
        i = j = 0
        for k in range(out.shape[0]):
            if j == b.shape[0] or (i < a.shape[0] and a[i] <= b[j]):
                out[k] = a[i]
                i += 1
            else:
                out[k] = b[j]
                j += 1
        return out
    return merge


@overload(injury._search_sorted)
def _search_sorted(values, keys):
    def search(values, keys):
        out = np.empty(keys.shape[0], dtype=np.intp)
        i = 0
        for k in range(keys.shape[0]):
            # The first index whose value is above the key, as bisect_right finds it.
            while i < values.shape[0] and not keys[k] < values[i]:
                i += 1
            out[k] = i
        return out
    return search


_FLOATS = len(dynamics.EquationConstants._fields) - 2
_LOCKED, _SLIDING = _FLOATS, _FLOATS + 1


@_jit
def _constants(params):
    """Return the EquationConstants of a parameter array (the two flags last, as 0 or 1)."""
    return dynamics.EquationConstants(*to_fixed_tuple(params[:_FLOATS], _FLOATS),
                                      params[_LOCKED] != 0.0, params[_SLIDING] != 0.0)


@_jit
def _free(data, t, y):
    """Return the derivatives and extras with the base free: ``data = (constants, table)``."""
    p, table = data
    return dynamics.equations(t, y, p, table, None, SCALAR_OPS)


@_jit
def _driven(data, t, y):
    """Return the derivatives and extras with the base driven: ``data = (p, table, plan)``."""
    p, table, plan = data
    return dynamics.equations(t, y, p, table, plan, SCALAR_OPS)


def _stepper(f):
    return _jit(dopri.step_function(_jit(dopri.attempt_function(STATE_SIZE, f)),
                                    STATE_SIZE, SCALAR_OPS))


_STEP_FREE = _stepper(_free)
_STEP_DRIVEN = _stepper(_driven)
_HERMITE = _jit(dopri.hermite_function(STATE_SIZE))


@_jit
def _more_rows(times, rows):
    """Return the sample arrays with twice the room, the samples so far kept."""
    n = times.shape[0]
    more_t = np.empty(2 * n)
    more_rows = np.empty((2 * n, rows.shape[1]))
    more_t[:n] = times
    more_rows[:n] = rows
    return more_t, more_rows


@_jit
def _put(rows, i, y, k):
    """Write the state and the derivative output as row ``i``."""
    for j in range(STATE_SIZE):
        rows[i, j] = y[j]
    for j in range(len(k)):
        rows[i, STATE_SIZE + j] = k[j]


@_cached(SOURCE_KEYS[0])
def rhs(params, knots, coeffs, plan, t, y):
    """Return the derivative function's output at ``(t, y)``; ``plan`` empty: base free."""
    p = _constants(params)
    if plan.shape[0]:
        return _driven((p, (knots, coeffs), to_fixed_tuple(plan, PLAN_SIZE)), t, y)
    return _free((p, (knots, coeffs)), t, y)


@_cached(SOURCE_KEYS[0])
def step(params, knots, coeffs, plan, t, y, k1, h, t_limit, max_step, rtol, atol):
    """Take one step of :func:`~safe_linkage.core.dopri.step_function` from ``t``."""
    p = _constants(params)
    if plan.shape[0]:
        data = (p, (knots, coeffs), to_fixed_tuple(plan, PLAN_SIZE))
        return _STEP_DRIVEN(data, t, y, k1, h, t_limit, max_step, rtol, atol)
    return _STEP_FREE((p, (knots, coeffs)), t, y, k1, h, t_limit, max_step, rtol, atol)


@_cached(SOURCE_KEYS[0])
def impact(params, knots, coeffs, y0, t_end, rtol, atol, max_step, first_step,
           max_steps, contact_max_step, margin, fractions):
    """Integrate one impact, sampled as simulate() does (see Kernel.impact)."""
    data = (_constants(params), (knots, coeffs))
    t = 0.0
    y = to_fixed_tuple(y0, STATE_SIZE)
    k1 = _free(data, t, y)
    h = min(first_step, max_step)
    steps, rejected, evaluations, count = 0, 0, 1, 0
    times = np.empty(1024)
    rows = np.empty((1024, ROW_WIDTH))
    times[0] = t
    _put(rows, 0, y, k1)
    count = 1
    status = IMPACT_OK
    while t < t_end:
        if steps + rejected >= max_steps:
            status = IMPACT_BUDGET
            break
        # As simulate(): the contact step limit in and near contact, samples from the
        # interpolant inside every step with either end there.
        near = k1[9] > -margin
        limit = min(contact_max_step, max_step) if near else max_step
        ok, t_new, y_new, k_new, h, attempts = _STEP_FREE(data, t, y, k1, h, t_end, limit,
                                                          rtol, atol)
        evaluations += 6 * attempts
        if ok != dopri.STEP_OK:
            rejected += attempts
            status = IMPACT_UNDERFLOW
            break
        rejected += attempts - 1
        steps += 1
        if count + fractions.shape[0] + 1 > times.shape[0]:
            times, rows = _more_rows(times, rows)
        if fractions.shape[0] and (near or k_new[9] > -margin):
            span = t_new - t
            for frac in fractions:
                ts = t + frac * span
                ys = _HERMITE(y, k1, y_new, k_new, span, (ts - t) / span)
                times[count] = ts
                _put(rows, count, ys, _free(data, ts, ys))
                count += 1
                evaluations += 1
        times[count] = t_new
        _put(rows, count, y_new, k_new)
        count += 1
        t, y, k1 = t_new, y_new, k_new
    return (status, times[:count].copy(), rows[:count].copy(), steps, rejected,
            evaluations, t, h)


@_cached(SOURCE_KEYS[1])
def hic(t, a, w):
    """Return ``(HIC, t1, t2)``: :func:`~safe_linkage.core.injury._hic`."""
    return injury._hic(t, a, w)


ENTRIES = (rhs, step, impact, hic)
"""``(rhs, step, impact, hic)``: the compiled entry points, on plain arrays and floats."""
