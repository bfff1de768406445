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
Impact runs: one with :func:`simulate`, many with :func:`simulate_batch`.

``simulate(scenario)`` integrates one impact and summarises it; ``simulate_batch`` runs many
at once on arrays, in chunks spread over worker processes.
"""

from concurrent.futures import ProcessPoolExecutor
import math
import multiprocessing
import os
import sys
from typing import Iterable, List, Optional, Tuple, Union

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics, BatchDynamics
from safe_linkage.core.errors import check_range, SolverError
from safe_linkage.core.events import contact_phases
from safe_linkage.core.impact.records import ImpactResult, summarise, TimeSeries
from safe_linkage.core.integrate import (budget_message, IMPACT_BUDGET, IMPACT_UNDERFLOW,
                                         integrate_batch, Integrator, SolverOptions,
                                         SolverStats, underflow_message)
from safe_linkage.core.kernel import check_kernel, choose, count_interpreted, Kernel, resolve
from safe_linkage.core.pfl import BodyRegion, region_for
from safe_linkage.core.scenario import Scenario

__all__ = ['simulate', 'simulate_batch', 'likely_cause', 'DEFAULT_CONTACT_MAX_STEP',
           'DEFAULT_CONTACT_SUBSTEPS', 'DEFAULT_BATCH_SIZE']


DEFAULT_CONTACT_MAX_STEP = 2e-4
"""Step limit while the tip is within reach of the head [s]."""

DEFAULT_CONTACT_SUBSTEPS = 3
"""Interpolated samples added inside each step near contact: resolve peaks and HIC."""

DEFAULT_BATCH_SIZE = 1000
"""Most scenarios integrated together in one lockstep batch.

Larger batches spread numpy's per-call cost over more members: 1000 runs about a fifth
faster a case than 250, at about 200 MB of time series per batch of 50 ms impacts.
"""


def simulate(scenario: Scenario, *, options: SolverOptions = SolverOptions(),
             contact_max_step: float = DEFAULT_CONTACT_MAX_STEP,
             contact_substeps: int = DEFAULT_CONTACT_SUBSTEPS,
             contact_margin: float = 1e-3,
             region: Union[BodyRegion, str, None] = None,
             kernel: str = 'auto') -> ImpactResult:
    """
    Simulate one impact from first contact for ``scenario.impact.duration`` seconds.

    Parameters
    ----------
    scenario
        The validated scenario.
    options
        Error control of the integrator.
    contact_max_step
        Step limit while the tip is in contact or within ``contact_margin`` of it [s].
    contact_substeps
        Samples added inside each step near contact, from the integrator's interpolant.
    contact_margin
        Gap below which the contact step limit and substeps apply [m].
    region
        The body region the summary's ISO/TS 15066 assessment is for: a
        :class:`~safe_linkage.core.pfl.BodyRegion`, its key in the shipped limits file, or
        None for the skull and forehead.
    kernel
        ``'auto'``, ``'compiled'`` or ``'numpy'``: run the compiled kernel or the
        interpreted path (:mod:`~safe_linkage.core.kernel`; the same numbers to rounding).

    Returns
    -------
    ImpactResult
        Time series, summary, phases, options and solver statistics.

    """
    fractions = _contact_sampling(contact_max_step, contact_substeps, contact_margin)
    region = region_for(region)
    compiled = choose(kernel, _expected_steps(scenario, options), single=True)
    dyn = ArmDynamics(scenario)
    if compiled is not None:
        t, v, stats = _compiled_run(compiled, scenario, dyn, options, contact_max_step,
                                    contact_margin, fractions)
    else:
        t, v, stats = _interpreted_run(scenario, dyn, options, contact_max_step,
                                       contact_margin, fractions)
        count_interpreted(stats.steps + stats.rejected)
    return _result(scenario, t, v, options, contact_max_step, stats, keep_series=True,
                   region=region, kernel='numpy' if compiled is None else 'compiled')


def _expected_steps(scenario: Scenario, options: SolverOptions) -> int:
    """Return a lower bound of the steps one impact takes: its duration at the largest."""
    return int(scenario.impact.duration / options.max_step)


def _interpreted_run(scenario: Scenario, dyn: ArmDynamics, options: SolverOptions,
                     contact_max_step: float, contact_margin: float,
                     fractions: Tuple[float, ...]) -> Tuple[np.ndarray, np.ndarray,
                                                            SolverStats]:
    """Integrate one impact with the interpreted integrator: times, rows, statistics."""
    stepper = Integrator(dyn.derivative_function(), 0.0, dyn.initial_state(), options)
    end = scenario.impact.duration
    rows = [stepper.y + stepper.k1]
    times = [stepper.t]
    rhs = stepper.rhs
    extra = 0
    while stepper.t < end:
        if stepper.steps + stepper.rejected >= options.max_steps:
            raise SolverError(f'{scenario.name}: '
                              + budget_message(options.max_steps, stepper.t, end,
                                               min(stepper.h, options.max_step))
                              + f'; {likely_cause(scenario)}')
        near = _near(stepper.k1, contact_margin)
        try:
            stepper.step(end, contact_max_step if near else None)
        except SolverError as exc:
            raise SolverError(f'{scenario.name}: {exc}; {likely_cause(scenario)}') from None
        if fractions and (near or _near(stepper.k1, contact_margin)):
            # Dense output inside steps near contact: peaks and HIC see the pulse finely
            # without the cost of shorter steps.
            t0 = stepper.previous[0]
            h = stepper.t - t0
            for frac in fractions:
                ts = t0 + frac * h
                ys = stepper.interpolate(ts)
                times.append(ts)
                rows.append(ys + rhs(ts, ys))
                extra += 1
        times.append(stepper.t)
        rows.append(stepper.y + stepper.k1)
    work = stepper.stats()
    stats = SolverStats(work.steps, work.rejected, work.evaluations + extra)
    return np.array(times), np.array(rows), stats


def _compiled_run(kernel: Kernel, scenario: Scenario, dyn: ArmDynamics,
                  options: SolverOptions, contact_max_step: float, contact_margin: float,
                  fractions: Tuple[float, ...], label: Optional[str] = None,
                  member: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray, SolverStats]:
    """
    Integrate one impact with the compiled kernel, as :func:`_interpreted_run` does.

    A SolverError starts with ``label`` (the scenario's name by default) and carries
    ``member``.
    """
    end = scenario.impact.duration
    status, t, v, steps, rejected, evaluations, t_stop, h = kernel.impact(
        dyn, end, options, contact_max_step, contact_margin, fractions)
    if status in (IMPACT_BUDGET, IMPACT_UNDERFLOW):
        what = (budget_message(options.max_steps, t_stop, end, min(h, options.max_step))
                if status == IMPACT_BUDGET else underflow_message(t_stop))
        raise SolverError(f'{label or scenario.name}: {what}; {likely_cause(scenario)}',
                          member=member)
    return t, v, SolverStats(int(steps), int(rejected), int(evaluations))


def likely_cause(scenario: Scenario) -> str:
    """
    Name the scenario's fastest time scale: what makes an explicit integrator crawl.

    Parameters
    ----------
    scenario
        The scenario.

    Returns
    -------
    str
        A sentence naming the quantities behind the fastest rate and that rate [1/s].

    """
    dyn = ArmDynamics(scenario)
    head, link = scenario.head, scenario.linkage
    # The distal side's inertia about the linkage, as seen with the rest of the arm free.
    (m11, m12), (_, m22) = dyn.mass_matrix(0.0)
    inertia = m22 - m12 * m12 / m11 if m11 > 0.0 else m22
    inertia = max(inertia, 1e-12)
    rates = {
        'head.skull_stiffness against head.mass': math.sqrt(head.skull_stiffness / head.mass),
        'head.neck_damping against head.mass': head.neck_damping / head.mass,
        'head.neck_stiffness against head.mass': math.sqrt(head.neck_stiffness / head.mass),
        'linkage.structural_stiffness against the distal inertia (arm.m2, arm.l2, '
        'arm.payload)': math.sqrt(link.structural_stiffness / inertia),
        'linkage.damping against the distal inertia (arm.m2, arm.l2, arm.payload)':
            link.damping / inertia,
    }
    name, rate = max(rates.items(), key=lambda item: item[1])
    return (f'the fastest time scale is {name} ({rate:.3g} 1/s, so steps of about '
            f'{3.0 / rate:.2g} s); a lighter mass, stiffer spring or higher damping than any '
            f'real arm or head is the likely cause')


def _contact_sampling(max_step: float, substeps: int, margin: float) -> Tuple[float, ...]:
    """Check the contact sampling settings; return where inside a step to add samples."""
    check_range('contact_max_step', 's', max_step, 0.0, 1.0, low_open=True)
    check_range('contact_margin', 'm', margin, 0.0, 1.0)
    substeps = int(check_range('contact_substeps', '', substeps, 0, 100))
    return tuple(i / (substeps + 1) for i in range(1, substeps + 1))


def _near(k, margin: float):
    """Whether the tip is in contact or within ``margin`` of it (k[9] is the penetration)."""
    return k[9] > -margin


def _result(scenario: Scenario, t: np.ndarray, v: np.ndarray, options: SolverOptions,
            contact_max_step: float, stats: SolverStats, keep_series: bool,
            region: BodyRegion, kernel: str = 'numpy') -> ImpactResult:
    # Columns of v: the six states, the six derivatives, then the extras of the dynamics.
    series = TimeSeries(
        t=t, theta=v[:, 0], beta=v[:, 1], x_h=v[:, 2], theta_dot=v[:, 3], beta_dot=v[:, 4],
        x_h_dot=v[:, 5], head_accel=v[:, 11], contact_force=v[:, 12],
        linkage_torque=v[:, 13], threshold=v[:, 14], penetration=v[:, 15])
    phases = tuple(contact_phases(series.t, series.contact_force, series.head_accel))
    return ImpactResult(scenario, summarise(scenario, series, phases, region), phases,
                        series if keep_series else None, options, contact_max_step, stats,
                        kernel)


def _simulate_chunk(job) -> List[ImpactResult]:
    scenarios, options, contact_max_step, fractions, margin, keep_series, first, region, \
        kernel = job
    compiled = choose(kernel)
    if compiled is not None:
        return [_compiled_member(compiled, s, options, contact_max_step, fractions, margin,
                                 keep_series, first + i, region)
                for i, s in enumerate(scenarios)]
    run = _lockstep_chunk(scenarios, options, contact_max_step, fractions, margin, first)
    count_interpreted(int(np.sum(run.steps) + np.sum(run.rejected)))
    results = []
    for i, scenario in enumerate(scenarios):
        t, v = run.rows_of(i)
        stats = SolverStats(int(run.steps[i]), int(run.rejected[i]), int(run.evaluations[i]))
        results.append(_result(scenario, t, v, options, contact_max_step, stats, keep_series,
                               region))
    return results


def _compiled_member(compiled: Kernel, scenario: Scenario, options: SolverOptions,
                     contact_max_step: float, fractions: Tuple[float, ...], margin: float,
                     keep_series: bool, index: int, region: BodyRegion) -> ImpactResult:
    """Run one member of a batch with the compiled kernel, naming it if it fails."""
    t, v, stats = _compiled_run(compiled, scenario, ArmDynamics(scenario), options,
                                contact_max_step, margin, fractions,
                                f'{scenario.name} (scenario {index} of the batch)', index)
    return _result(scenario, t, v, options, contact_max_step, stats, keep_series, region,
                   'compiled')


def _lockstep_chunk(scenarios: List[Scenario], options: SolverOptions,
                    contact_max_step: float, fractions: Tuple[float, ...], margin: float,
                    first: int):
    """Integrate a chunk of scenarios in lockstep on numpy arrays (the interpreted path)."""
    batch = BatchDynamics(scenarios)
    try:
        return integrate_batch(
            batch.derivative_function, batch.initial_state(),
            np.array([s.impact.duration for s in scenarios]), options,
            step_limit=lambda k: np.where(_near(k, margin), contact_max_step, np.inf),
            dense=lambda k0, k1: _near(k0, margin) | _near(k1, margin),
            fractions=fractions)
    except SolverError as exc:
        if exc.member is None:
            raise
        bad = scenarios[exc.member]
        raise SolverError(f'{bad.name} (scenario {first + exc.member} of the batch): {exc}; '
                          f'{likely_cause(bad)}', member=first + exc.member) from None


def simulate_batch(scenarios: Iterable[Scenario], *, workers: Optional[int] = None,
                   options: SolverOptions = SolverOptions(),
                   contact_max_step: float = DEFAULT_CONTACT_MAX_STEP,
                   contact_substeps: int = DEFAULT_CONTACT_SUBSTEPS,
                   contact_margin: float = 1e-3,
                   keep_series: bool = False,
                   batch_size: int = DEFAULT_BATCH_SIZE,
                   region: Union[BodyRegion, str, None] = None,
                   kernel: str = 'auto') -> List[ImpactResult]:
    """
    Simulate many scenarios at once.

    The scenarios are integrated together on arrays, each with its own adaptive steps
    (the same method, tolerances and contact sampling as :func:`simulate`), in chunks
    spread over worker processes.

    Parameters
    ----------
    scenarios
        The scenarios; results come back in the same order.
    workers
        Number of processes; all cores by default, 1 runs in this process.
    options
        Error control of the integrator, for every run.
    contact_max_step, contact_substeps, contact_margin
        Contact sampling, as for :func:`simulate`.
    keep_series
        Whether to return the time series too (memory grows with the batch).
    batch_size
        Most scenarios integrated together in one lockstep batch [-].
    region
        The body region of every summary's ISO/TS 15066 assessment, as for
        :func:`simulate`.
    kernel
        ``'auto'``, ``'compiled'`` or ``'numpy'``, as for :func:`simulate`. The compiled
        kernel runs each member as :func:`simulate` does (the same numbers to the last
        bit); the interpreted path runs a chunk in lockstep on numpy arrays.

    Returns
    -------
    list of ImpactResult
        One result per scenario, in order.

    """
    scenarios = list(scenarios)
    fractions = _contact_sampling(contact_max_step, contact_substeps, contact_margin)
    region = region_for(region)
    check_kernel(kernel)
    if not scenarios:
        return []
    if workers is None:
        workers = os.cpu_count() or 1
    workers = int(check_range('workers', '', workers, 1, 1024))
    batch_size = int(check_range('batch_size', '', batch_size, 1, 1e6))
    # Chunks small enough to balance the workers, large enough to keep arrays long.
    size = max(1, min(batch_size, math.ceil(len(scenarios) / workers)))
    # One choice for every chunk, made (and the kernel loaded) before the workers fork.
    kernel = resolve(kernel, sum(_expected_steps(s, options) for s in scenarios))
    jobs = [(scenarios[i:i + size], options, contact_max_step, fractions, contact_margin,
             keep_series, i, region, kernel) for i in range(0, len(scenarios), size)]
    if workers == 1 or len(jobs) == 1:
        return [r for job in jobs for r in _simulate_chunk(job)]
    # Fork is cheap and the core holds no threads; elsewhere use the platform default.
    context = multiprocessing.get_context('fork' if sys.platform.startswith('linux') else None)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context) as pool:
        return [r for chunk in pool.map(_simulate_chunk, jobs) for r in chunk]
