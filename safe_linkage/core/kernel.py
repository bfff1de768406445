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
The choice between the compiled kernel and the interpreted path, and the kernel's front.

The compiled kernel (:mod:`~safe_linkage.core.compiled`, numba) runs the same equations and
the same integrator step as the interpreted path, some 20-50 times faster, and agrees with
it to rounding. It costs a start-up, though: importing numba and loading the cached machine
code take about a second, far more than one impact takes interpreted. So ``kernel='auto'``
(the default of every caller) loads it only where it pays: for work known to be large (a
batch or sweep of :data:`INTERPRETED_BUDGET` steps or more, the live simulator), and for
single impacts once a process has loaded it or has integrated that many steps interpreted.
``'compiled'`` loads it at once, ``'numpy'`` never; the environment variable
``SAFE_LINKAGE_KERNEL`` (``auto``, ``compiled``, ``numpy``) overrides ``'auto'``.

If numba is missing, or loading or compiling fails, every caller runs the interpreted path
and one warning says why: the results are the same, only slower.
"""

import logging
import os
import threading
from typing import Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics, DrivePlan, equation_constants
from safe_linkage.core.errors import ParameterError

__all__ = ['KERNELS', 'KERNEL_ENV', 'INTERPRETED_BUDGET', 'Kernel', 'CompiledRhs',
           'choose', 'resolve', 'load', 'loaded_kernel', 'check_kernel', 'count_interpreted',
           'main']

KERNELS = ('auto', 'compiled', 'numpy')
"""The values of every ``kernel`` argument."""

KERNEL_ENV = 'SAFE_LINKAGE_KERNEL'
"""Environment variable that overrides ``kernel='auto'``."""

INTERPRETED_BUDGET = 20_000
"""Integration steps a process runs interpreted before ``'auto'`` loads the kernel [-].

About a second of interpreted work (30-50 µs a step), the kernel's start-up: a process
never spends much more than twice what it would with the better choice made in advance.
"""

_log = logging.getLogger('safe_linkage.kernel')


def check_kernel(kernel: str) -> str:
    """Return ``kernel`` if it is one of :data:`KERNELS`, else raise a ParameterError."""
    if kernel not in KERNELS:
        raise ParameterError('kernel', '', kernel, ', '.join(repr(k) for k in KERNELS))
    return kernel


class Kernel:
    """
    The compiled entry points, with the arrays they take built from core types.

    Parameters
    ----------
    entries
        ``(rhs, step, impact, hic)`` of :data:`~safe_linkage.core.compiled.ENTRIES`.

    """

    def __init__(self, entries) -> None:
        self._rhs, self._step, self._impact, self._hic = entries

    def hic(self, t: np.ndarray, magnitude: np.ndarray, window: float) -> Tuple[float, ...]:
        """Return ``(HIC, t1, t2)``: :func:`~safe_linkage.core.injury._hic`, compiled."""
        return self._hic(np.ascontiguousarray(t, dtype=float),
                         np.ascontiguousarray(magnitude, dtype=float), float(window))

    def parameters(self, dynamics: ArmDynamics, preload: Optional[float] = None,
                   locked: Optional[bool] = None, base_torque: float = 0.0) -> np.ndarray:
        """Return the kernel's parameter array: :class:`EquationConstants` as floats."""
        constants = equation_constants(dynamics.rhs_parameters(preload, locked, base_torque))
        return np.array(constants, dtype=float)

    def derivative_function(self, dynamics: ArmDynamics, preload: Optional[float] = None,
                            locked: Optional[bool] = None, base_torque: float = 0.0,
                            drive: Optional[DrivePlan] = None) -> 'CompiledRhs':
        """Return :meth:`ArmDynamics.derivative_function`'s function, compiled and stepped."""
        knots, coeffs = dynamics.contact.arrays()
        plan = np.zeros(0) if drive is None else np.array(drive, dtype=float)
        if plan.shape[0] not in (0, 9):
            raise ParameterError('drive plan length', '', plan.shape[0], '9',
                                 '(t0, c0, ..., c5, kp, kd)')
        return CompiledRhs(self, self.parameters(dynamics, preload, locked, base_torque),
                           knots, coeffs, plan)

    def impact(self, dynamics: ArmDynamics, t_end: float, options, contact_max_step: float,
               margin: float, fractions: Sequence[float]) -> Tuple:
        """
        Integrate one impact from its initial state as :func:`~.impact.simulate` does.

        Returns
        -------
        tuple
            ``(status, t, rows, steps, rejected, evaluations, t_stop, h)``: one of
            :mod:`~safe_linkage.core.integrate`'s ``IMPACT_OK``, ``IMPACT_UNDERFLOW`` and
            ``IMPACT_BUDGET``, the sample times [s] and rows (state, then the derivative
            function's output), the work done, and where and with which step proposal [s]
            it stopped.

        """
        knots, coeffs = dynamics.contact.arrays()
        return self._impact(self.parameters(dynamics), knots, coeffs,
                            np.array(dynamics.initial_state(), dtype=float), float(t_end),
                            float(options.rtol), float(options.atol), float(options.max_step),
                            float(options.first_step), int(options.max_steps),
                            float(contact_max_step), float(margin),
                            np.array(fractions, dtype=float))


class CompiledRhs:
    """
    A derivative function evaluated by the kernel, carrying its compiled step.

    Called as ``f(t, y)`` it returns what the interpreted derivative function returns;
    :class:`~safe_linkage.core.integrate.Integrator` steps it with :meth:`step`.
    """

    __slots__ = ('_rhs', '_step', '_params', '_knots', '_coeffs', '_plan')

    def __init__(self, kernel: Kernel, params: np.ndarray, knots: np.ndarray,
                 coeffs: np.ndarray, plan: np.ndarray) -> None:
        self._rhs, self._step = kernel._rhs, kernel._step
        self._params, self._knots, self._coeffs, self._plan = params, knots, coeffs, plan

    def __call__(self, t: float, y: Sequence[float]) -> Tuple[float, ...]:
        """Return the six derivatives and the extras at ``(t, y)``."""
        return self._rhs(self._params, self._knots, self._coeffs, self._plan, float(t),
                         tuple(y))

    def step(self, t, y, k1, h, t_limit, max_step, rtol, atol):
        """Take one step: :func:`~safe_linkage.core.dopri.step_function`'s, compiled."""
        return self._step(self._params, self._knots, self._coeffs, self._plan, t, y, k1, h,
                          float(t_limit), float(max_step), rtol, atol)


class _Loader:
    """Loads the kernel once per process; counts the interpreted work of ``'auto'``."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._kernel: Optional[Kernel] = None
        self._failed = False
        self.interpreted_steps = 0

    @property
    def loaded(self) -> Optional[Kernel]:
        return self._kernel

    def load(self) -> Optional[Kernel]:
        with self._lock:
            if self._kernel is None and not self._failed:
                self._kernel = self._try_load()
                self._failed = self._kernel is None
            return self._kernel

    def _try_load(self) -> Optional[Kernel]:
        try:
            from safe_linkage.core import compiled
        except Exception as exc:  # noqa: B902 - numba missing, or failing to load (llvmlite)
            _log.warning('safe_linkage: the compiled kernel is unavailable (%s: %s); the '
                         'impact model runs interpreted: same results, slower',
                         type(exc).__name__, exc)
            return None
        kernel = Kernel(compiled.ENTRIES)
        try:
            # Compile (or load from the cache) and check on one short impact now, so that a
            # failure falls back here instead of in the middle of a caller's work.
            _probe(kernel)
        except Exception as exc:  # noqa: B902 - numba's errors have no common base
            _log.warning('safe_linkage: compiling the kernel failed (%s: %s); the impact '
                         'model runs interpreted: same results, slower',
                         type(exc).__name__, str(exc).splitlines()[0] if str(exc) else '')
            return None
        if not compiled.CACHING:
            _log.warning('safe_linkage: no writable cache directory for the compiled kernel '
                         '(set NUMBA_CACHE_DIR): it is compiled again at every start')
        return kernel


def _probe(kernel: Kernel) -> None:
    """
    Run every entry point once and check it against the interpreted path; raise if it differs.

    A few steps of the reference arm into its contact, with the base free and driven, and
    HIC of a record: the same numbers to 1e-12 relative (the paths agree bit for bit; see
    test_kernel.py), or a RuntimeError naming the first quantity that differs.
    """
    from safe_linkage.core.injury import _hic
    from safe_linkage.core.integrate import Integrator, SolverOptions
    from safe_linkage.core.motion import Segment
    from safe_linkage.core.scenario import load_scenario

    dynamics = ArmDynamics(load_scenario('reference_arm', {'impact.duration': 0.002}))
    _, t, rows, *_ = kernel.impact(dynamics, 0.002, SolverOptions(), 2e-4, 1e-3, (0.5,))
    accel = np.abs(rows[:, 11]) / 9.80665
    with np.errstate(divide='ignore', invalid='ignore'):
        _agree('HIC', kernel.hic(t, accel, 0.036), _hic(t, accel, 0.036))
    segment = Segment('cruise', 0.0, 1.0, (0.0, 1.0, 0.0, 0.0, 0.0, 0.0))
    for drive in (None, segment.tracking_plan(1.0, 1.0)):
        steppers = [Integrator(f, 0.0, dynamics.initial_state()) for f in (
            kernel.derivative_function(dynamics, drive=drive),
            dynamics.derivative_function(drive=drive))]
        for _ in range(20):
            for stepper in steppers:
                stepper.step(0.002)
            compiled, interpreted = steppers
            _agree('the state', (compiled.t,) + compiled.y + compiled.k1,
                   (interpreted.t,) + interpreted.y + interpreted.k1)


def _agree(what: str, got, expected) -> None:
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    if not np.allclose(got, expected, rtol=1e-12, atol=0.0, equal_nan=True):
        raise RuntimeError(f'{what} from the compiled kernel, {got.tolist()}, differs from the '
                           f'interpreted {expected.tolist()}')


_LOADER = _Loader()


def load() -> Optional[Kernel]:
    """Return the compiled kernel, loading it on the first call; None where unavailable."""
    return _LOADER.load()


def loaded_kernel() -> Optional[Kernel]:
    """Return the compiled kernel if this process has loaded it (never loads it)."""
    return _LOADER.loaded


def choose(kernel: str = 'auto', steps: int = 0, single: bool = False) -> Optional[Kernel]:
    """
    Return the compiled kernel to run work with, or None to run it interpreted.

    Parameters
    ----------
    kernel
        One of :data:`KERNELS`; ``'auto'`` may be overridden by ``SAFE_LINKAGE_KERNEL`` (an
        unknown value there is refused with a ParameterError).
    steps
        Integration steps the work is expected to take [-]: ``'auto'`` loads the kernel
        for work of :data:`INTERPRETED_BUDGET` steps or more.
    single
        Whether the work is one impact, whose numbers are the same to the last bit on
        either path: then ``'auto'`` also takes the kernel when this process has loaded it,
        or has run :data:`INTERPRETED_BUDGET` steps interpreted. (A batch runs in lockstep
        when interpreted, which rounds a few ulp differently: its choice depends on its own
        size alone, so that the same batch gives the same numbers in any process.)

    Returns
    -------
    Kernel or None
        The kernel, or None for the interpreted path.

    """
    check_kernel(kernel)
    if kernel == 'auto':
        kernel = os.environ.get(KERNEL_ENV, '').strip().lower() or 'auto'
        if kernel not in KERNELS:
            raise ParameterError(KERNEL_ENV, '', kernel, ', '.join(repr(k) for k in KERNELS),
                                 'the environment variable')
    if kernel == 'numpy':
        return None
    if kernel == 'compiled' or steps >= INTERPRETED_BUDGET:
        return load()
    if single and (_LOADER.loaded is not None
                   or _LOADER.interpreted_steps + steps >= INTERPRETED_BUDGET):
        return load()
    return None


def resolve(kernel: str, steps: int) -> str:
    """
    Return ``'compiled'`` or ``'numpy'``: :func:`choose`'s decision for a batch, as a name.

    Work split into jobs (worker processes, a Dask cluster) carries this name, so that
    every job takes the path the whole batch takes; the kernel, when chosen, is loaded here.
    """
    return 'numpy' if choose(kernel, steps) is None else 'compiled'


def count_interpreted(steps: int) -> None:
    """Add interpreted integration steps to the process's count (see :func:`choose`)."""
    _LOADER.interpreted_steps += int(steps)


def main() -> int:
    """
    Load the kernel, compiling it into its cache if needed.

    Says one line when it compiled (the cache gained files), nothing when the cache held
    these sources already, so that a bootstrap with nothing to do stays quiet.
    """
    logging.basicConfig(format='%(message)s')
    before = _cache_files()
    kernel = load()
    if kernel is None:
        return 0  # the warning said why; everything runs interpreted
    from safe_linkage.core import compiled
    if compiled.CACHE_ROOT is not None and _cache_files() <= before:
        return 0
    where = compiled.CACHE_ROOT or 'nowhere (compiled at every start)'
    print(f'safe_linkage: compiled kernel ready, cached in {where}')
    return 0


def _cache_files() -> set:
    """Return the paths of the files under the kernel's cache (empty where it has none)."""
    try:
        from safe_linkage.core import compiled
    except Exception:  # noqa: B902 - numba missing: load() says so
        return set()
    root = compiled.CACHE_ROOT
    if root is None or not os.path.isdir(root):
        return set()
    return {os.path.join(d, f) for d, _, files in os.walk(root) for f in files}
