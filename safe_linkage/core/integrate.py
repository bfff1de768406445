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
The one integrator: an adaptive Dormand-Prince 5(4) Runge-Kutta method on plain floats.

It is used two ways: :func:`integrate` runs a whole impact, and :class:`Integrator` advances
step by step so that a live simulation can change its inputs (preload, lock, base torque)
between steps by handing it a new derivative function.

A derivative function returns the ``n`` state derivatives followed by any number of extra
outputs (contact force, linkage torque, ...); the extras at each accepted point come for free
from the first-same-as-last stage and are recorded with the state.

The step (:func:`~safe_linkage.core.dopri.step_function`, with the trial step and the
interpolant written out for ``n`` components) is written once and runs two ways:
interpreted, calling a Python derivative function, and compiled into the kernel of
:mod:`~safe_linkage.core.compiled`, which hands :class:`Integrator` a derivative function
that carries its own compiled step. :func:`integrate_batch` runs many systems in lockstep
on numpy arrays, the same arithmetic term for term.
"""

from dataclasses import dataclass
from functools import lru_cache
import math
from typing import Callable, List, Sequence, Tuple

import numpy as np

from safe_linkage.core.dopri import (attempt_arrays, attempt_function, grow_ratio,
                                     hermite_arrays, hermite_function, shrink_ratio,
                                     step_function, STEP_OK)
from safe_linkage.core.elementwise import ARRAY_OPS, SCALAR_OPS
from safe_linkage.core.errors import check_range, ParameterError, SolverError

__all__ = ['SolverOptions', 'SolverStats', 'IntegrationResult', 'Integrator', 'integrate',
           'BatchIntegration', 'integrate_batch', 'budget_message', 'underflow_message',
           'IMPACT_OK', 'IMPACT_UNDERFLOW', 'IMPACT_BUDGET']

RhsFunction = Callable[[float, Sequence[float]], Tuple[float, ...]]

IMPACT_OK, IMPACT_UNDERFLOW, IMPACT_BUDGET = 0, 1, 2
"""Outcomes of a whole compiled impact run: finished, a step size underflow, the step budget
used up."""


def _apply(rhs, t, y):
    """Call a Python derivative function in the ``f(data, t, y)`` form of the step."""
    return rhs(t, y)


@lru_cache(maxsize=None)
def _interpreted_step(n: int):
    return step_function(attempt_function(n, _apply), n, SCALAR_OPS)


@dataclass(frozen=True)
class SolverOptions:
    """
    Error control of the integrator.

    Parameters
    ----------
    rtol
        Relative tolerance per step [-].
    atol
        Absolute tolerance per step, in the units of each state component.
    max_step
        Largest step [s].
    first_step
        Trial size of the first step [s].
    max_steps
        Budget of step attempts (accepted plus rejected) of one run [-]: a run that needs
        more ends in a :class:`~safe_linkage.core.errors.SolverError` instead of going on
        for hours. The default allows a 10 s run at the largest step with room to spare
        (about 6 s of work at 30 µs per step).

    """

    rtol: float = 1e-7
    atol: float = 1e-10
    max_step: float = 2e-4
    first_step: float = 1e-6
    max_steps: int = 200_000

    def __post_init__(self) -> None:
        check_range('rtol', '', self.rtol, 0.0, 1.0, low_open=True)
        check_range('atol', '', self.atol, 0.0, 1.0, low_open=True)
        check_range('max_step', 's', self.max_step, 0.0, 10.0, low_open=True)
        check_range('first_step', 's', self.first_step, 0.0, 10.0, low_open=True)
        check_range('max_steps', '', self.max_steps, 1, 1e9)


@dataclass(frozen=True)
class SolverStats:
    """Work done by one integration."""

    steps: int
    rejected: int
    evaluations: int


@dataclass(frozen=True)
class IntegrationResult:
    """Accepted points of an integration: time [s], states, extras, statistics."""

    t: np.ndarray
    y: np.ndarray
    extras: np.ndarray
    stats: SolverStats


class Integrator:
    """
    Adaptive Dormand-Prince 5(4) stepper on a state of ``n`` floats.

    Parameters
    ----------
    rhs
        Derivative function ``f(t, y)`` returning ``n`` derivatives then extras.
    t0
        Initial time [s].
    y0
        Initial state.
    options
        Error control.

    """

    def __init__(self, rhs: RhsFunction, t0: float, y0: Sequence[float],
                 options: SolverOptions = SolverOptions()) -> None:
        self.options = options
        self.n = len(y0)
        self.t = float(t0)
        self.y: Tuple[float, ...] = tuple(float(v) for v in y0)
        self.h = min(options.first_step, options.max_step)
        self.steps = 0
        self.rejected = 0
        self.evaluations = 0
        self.previous: Tuple[float, Tuple[float, ...], Tuple[float, ...]] = None
        self._step = _interpreted_step(self.n)
        self._hermite = hermite_function(self.n)
        self.set_rhs(rhs)

    def set_rhs(self, rhs: RhsFunction) -> None:
        """
        Switch to a new derivative function (new inputs) from the current time on.

        A derivative function may carry its own compiled step: a ``step`` attribute taking
        ``(t, y, k1, h, t_limit, max_step, rtol, atol)`` and returning what
        the step of :func:`step_function` returns (the kernel's derivative functions do).
        """
        self.rhs = rhs
        self._compiled_step = getattr(rhs, 'step', None)
        self.k1 = rhs(self.t, self.y)
        self.evaluations += 1

    @property
    def extras(self) -> Tuple[float, ...]:
        """Return the extra outputs of the derivative function at the current point."""
        return self.k1[self.n:]

    @property
    def derivative(self) -> Tuple[float, ...]:
        """Return the state derivative at the current point."""
        return self.k1[:self.n]

    def step(self, t_limit: float = math.inf, max_step: float = None) -> None:
        """
        Take one accepted step, never past ``t_limit`` [s].

        Parameters
        ----------
        t_limit
            The step ends at this time [s] at the latest.
        max_step
            A tighter step limit than the options' for this step [s], e.g. during contact.

        """
        rtol, atol = self.options.rtol, self.options.atol
        if max_step is None or max_step > self.options.max_step:
            max_step = self.options.max_step
        if self._compiled_step is None:
            out = self._step(self.rhs, self.t, self.y, self.k1, self.h, t_limit, max_step,
                             rtol, atol)
        else:
            out = self._compiled_step(self.t, self.y, self.k1, self.h, t_limit, max_step,
                                      rtol, atol)
        status, t_new, y_new, k_new, self.h, attempts = out
        self.evaluations += 6 * attempts
        if status != STEP_OK:
            self.rejected += attempts
            raise SolverError(underflow_message(self.t))
        self.rejected += attempts - 1
        self.previous = (self.t, self.y, self.k1)
        self.t, self.y, self.k1 = t_new, y_new, k_new
        self.steps += 1

    def interpolate(self, t: float) -> Tuple[float, ...]:
        """
        Return the state at a time inside the last step, by cubic Hermite interpolation.

        The interpolant matches the state and its derivative at both ends of the step, so
        it is accurate to fourth order in the step size like the method itself.
        """
        t0, y0, f0 = self.previous
        h = self.t - t0
        s = (t - t0) / h
        if not 0.0 <= s <= 1.0:
            raise ParameterError('interpolation time', 's', t, f'[{t0!r}, {self.t!r}]',
                                 'the last step')
        return self._hermite(y0, f0, self.y, self.k1, h, s)

    def advance_to(self, t_target: float, points: List[tuple] = None) -> None:
        """
        Integrate up to exactly ``t_target`` [s].

        Parameters
        ----------
        t_target
            End time [s], not before the current time.
        points
            If given, ``(t, y, extras)`` of every accepted point is appended to it.

        """
        budget = self.steps + self.rejected + self.options.max_steps
        while self.t < t_target:
            if self.steps + self.rejected >= budget:
                raise SolverError(budget_message(self.options.max_steps, self.t, t_target,
                                                 min(self.h, self.options.max_step)))
            self.step(t_target)
            if points is not None:
                points.append((self.t, self.y, self.k1[self.n:]))

    def stats(self) -> SolverStats:
        """Return the work done so far."""
        return SolverStats(self.steps, self.rejected, self.evaluations)


def integrate(rhs: RhsFunction, t0: float, y0: Sequence[float], t_end: float,
              options: SolverOptions = SolverOptions()) -> IntegrationResult:
    """
    Integrate from ``t0`` to ``t_end`` and return every accepted point.

    Parameters
    ----------
    rhs
        Derivative function ``f(t, y)`` returning the derivatives then extras.
    t0, t_end
        Start and end time [s].
    y0
        Initial state.
    options
        Error control.

    Returns
    -------
    IntegrationResult
        Times, states and extras of the initial and every accepted point.

    """
    stepper = Integrator(rhs, t0, y0, options)
    points = [(stepper.t, stepper.y, stepper.extras)]
    stepper.advance_to(t_end, points)
    t = np.fromiter((p[0] for p in points), dtype=float, count=len(points))
    y = np.array([p[1] for p in points], dtype=float)
    extras = np.array([p[2] for p in points], dtype=float).reshape(len(points), -1)
    return IntegrationResult(t, y, extras, stepper.stats())


@dataclass(frozen=True)
class BatchIntegration:
    """
    Accepted points of a lockstep batch integration, all members mixed.

    Attributes
    ----------
    member
        Index of the member each row belongs to.
    t
        Time of each row [s].
    values
        One row per point: the state then the derivative function's output at that point.
    steps, rejected, evaluations
        Work per member.

    """

    member: np.ndarray
    t: np.ndarray
    values: np.ndarray
    steps: np.ndarray
    rejected: np.ndarray
    evaluations: np.ndarray

    def rows_of(self, index: int) -> Tuple[np.ndarray, np.ndarray]:
        """Return ``(t, values)`` of one member in time order."""
        order = self._order
        lo, hi = self._bounds[index], self._bounds[index + 1]
        return self.t[order[lo:hi]], self.values[order[lo:hi]]

    def __post_init__(self) -> None:
        order = np.lexsort((self.t, self.member))
        object.__setattr__(self, '_order', order)
        counts = np.bincount(self.member, minlength=self.steps.shape[0])
        object.__setattr__(self, '_bounds', np.concatenate(([0], np.cumsum(counts))))


def integrate_batch(make_rhs: Callable[[np.ndarray], RhsFunction], y0: Sequence[np.ndarray],
                    t_end: np.ndarray, options: SolverOptions = SolverOptions(),
                    step_limit: Callable = None, dense: Callable = None,
                    fractions: Sequence[float] = ()) -> BatchIntegration:
    """
    Integrate many independent systems in lockstep, each with its own adaptive step.

    Every member takes the Dormand-Prince step it would take alone (same tableau, error
    norm and step-size rule as :class:`Integrator`); the arrays only share the loop.

    Parameters
    ----------
    make_rhs
        ``make_rhs(members)`` returns the derivative function on arrays for the members
        with those indices (called again as members finish).
    y0
        Initial state, one array per component, all members starting at t = 0.
    t_end
        End time of each member [s].
    options
        Error control, the same for every member.
    step_limit
        ``step_limit(k)`` gives a per-member step limit [s] from the derivative output at
        the current point (e.g. shorter near contact); ``None`` for the options' limit.
    dense
        ``dense(k_start, k_end)`` gives a mask of accepted steps to sample inside, at
        ``fractions`` of the step, with the cubic Hermite interpolant.
    fractions
        Where inside a step to sample, in (0, 1).

    Returns
    -------
    BatchIntegration
        Every accepted (and interpolated) point of every member.

    """
    run = _Lockstep(make_rhs, y0, t_end, options)
    while run.members.shape[0]:
        trial = run.trial(step_limit)
        run.check(trial)
        if dense is not None and fractions:
            run.sample_inside(trial, dense, fractions)
        run.accept(trial)
    return run.result()


@dataclass(frozen=True)
class _Trial:
    """One lockstep trial step: sizes, ends, results and which members accept it."""

    hh: np.ndarray
    t_new: np.ndarray
    y_new: np.ndarray
    k7: np.ndarray
    ok: np.ndarray
    last: np.ndarray


class _Lockstep:
    """The state of :func:`integrate_batch`: the members still running, and the output."""

    def __init__(self, make_rhs, y0, t_end, options: SolverOptions) -> None:
        self.make_rhs = make_rhs
        self.options = options
        self.n = len(y0)
        count = int(np.asarray(y0[0]).shape[0])
        self.members = np.arange(count)
        self.t = np.zeros(count)
        self.end = np.asarray(t_end, dtype=float).copy()
        # The state is one (n, members) array and the outputs one (outputs, members) array,
        # so that each stage is a few whole-array operations whatever n is.
        self.y = np.array([np.asarray(c, dtype=float) for c in y0])
        self.h = np.full(count, min(options.first_step, options.max_step))
        self.steps = np.zeros(count, dtype=np.int64)
        self.rejected = np.zeros(count, dtype=np.int64)
        self.evaluations = np.ones(count, dtype=np.int64)
        self.f = _stacked(make_rhs(self.members))
        self.k1 = self.f(self.t, self.y)
        self.out_member = [self.members]
        self.out_t = [self.t.copy()]
        self.out_values = [np.concatenate((self.y, self.k1))]

    def trial(self, step_limit) -> _Trial:
        """Try one step on every member; return the trial and update the step sizes."""
        options = self.options
        t, h = self.t, self.h
        limit = options.max_step if step_limit is None else np.minimum(step_limit(self.k1),
                                                                       options.max_step)
        hh = np.minimum(h, limit)
        last = t + hh >= self.end
        hh = np.where(last, self.end - t, hh)
        t_new = np.where(last, self.end, t + hh)
        y_new, k7, acc = attempt_arrays(self.f, t, self.y, self.k1, hh, t_new, options.rtol,
                                        options.atol)
        self.evaluations[self.members] += 6
        err = np.sqrt(acc / self.n)
        ok = err <= 1.0
        with np.errstate(divide='ignore'):
            shrink = shrink_ratio(err, ARRAY_OPS)
        self.h = np.where(ok, np.where(last, h, hh * grow_ratio(err, ARRAY_OPS)), hh * shrink)
        return _Trial(hh, t_new, y_new, k7, ok, last)

    def check(self, trial: _Trial) -> None:
        """Raise a SolverError naming the member whose step underflowed or budget ran out."""
        ok, h, t, members, options = trial.ok, self.h, self.t, self.members, self.options
        if np.any(h[~ok] < 1e-14 * np.maximum(1.0, t[~ok])):
            k = int(np.argmin(np.where(ok, np.inf, h)))
            raise SolverError(underflow_message(float(t[k])), member=int(members[k]))
        over = self.steps[members] + self.rejected[members] >= options.max_steps
        if np.any(over):
            k = int(np.argmax(over))
            raise SolverError(budget_message(options.max_steps, float(t[k]),
                                             float(self.end[k]),
                                             float(min(h[k], options.max_step))),
                              member=int(members[k]))
        self.steps[members[ok]] += 1
        self.rejected[members[~ok]] += 1

    def sample_inside(self, trial: _Trial, dense: Callable, fractions) -> None:
        """Add interpolated points inside the accepted steps ``dense`` selects."""
        inside = trial.ok & dense(self.k1, trial.k7)
        if not inside.any():
            return
        n, members = self.n, self.members
        sel = np.flatnonzero(inside)
        ys0, f0 = self.y[:, sel], self.k1[:n, sel]
        ys1, f1 = trial.y_new[:, sel], trial.k7[:n, sel]
        hs = trial.hh[sel]
        f_sel = _stacked(self.make_rhs(members[sel]))
        for frac in fractions:
            ts = self.t[sel] + frac * hs
            ys = hermite_arrays(ys0, f0, ys1, f1, hs, frac)
            ks = f_sel(ts, ys)
            self.evaluations[members[sel]] += 1
            self.out_member.append(members[sel])
            self.out_t.append(ts)
            self.out_values.append(np.concatenate((ys, ks)))

    def accept(self, trial: _Trial) -> None:
        """Record the accepted points, move those members on and retire the finished."""
        ok, members = trial.ok, self.members
        sel = np.flatnonzero(ok)
        self.out_member.append(members[sel])
        self.out_t.append(trial.t_new[sel])
        self.out_values.append(np.concatenate((trial.y_new[:, sel], trial.k7[:, sel])))
        self.t = np.where(ok, trial.t_new, self.t)
        self.y = np.where(ok, trial.y_new, self.y)
        self.k1 = np.where(ok, trial.k7, self.k1)
        done = ok & trial.last
        if done.any():
            keep = ~done
            self.members, self.t, self.end = members[keep], self.t[keep], self.end[keep]
            self.h, self.y, self.k1 = self.h[keep], self.y[:, keep], self.k1[:, keep]
            if self.members.shape[0]:
                self.f = _stacked(self.make_rhs(self.members))

    def result(self) -> BatchIntegration:
        """Return every recorded point of every member."""
        return BatchIntegration(np.concatenate(self.out_member), np.concatenate(self.out_t),
                                # Rows contiguous: each member's rows are gathered later.
                                np.concatenate([v.T for v in self.out_values]), self.steps,
                                self.rejected, self.evaluations)


def _stacked(rhs: RhsFunction) -> Callable:
    """Wrap a derivative function on arrays to return its outputs as one 2-D array."""
    def stacked(t, y):
        return np.array(rhs(t, y))

    return stacked


def underflow_message(t: float) -> str:
    """Return the message of a step whose size fell below rounding at ``t`` [s]."""
    return (f'step size underflow at t = {t!r} s: the equations are too stiff there, or not '
            f'finite')


def budget_message(max_steps: int, t: float, t_end: float, h: float) -> str:
    """Return the message of a run that used up its step budget."""
    return (f'the integrator used its budget of {max_steps} steps by t = {t:.6g} s of '
            f'{t_end:.6g} s (step size then {h:.3g} s): the run is too long, or its '
            f'equations too stiff, for that budget')
