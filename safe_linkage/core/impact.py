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
Impact runs: one with ``simulate``, many with ``simulate_batch``.

``simulate(scenario)`` integrates one impact and summarises it; ``simulate_batch`` runs many
at once on arrays, in chunks spread over worker processes.
"""

from concurrent.futures import ProcessPoolExecutor
import csv
from dataclasses import dataclass, field, fields
import math
import multiprocessing
import os
import sys
from typing import Dict, Iterable, List, Optional, Tuple, Union

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics, BatchDynamics
from safe_linkage.core.errors import check_range, SolverError
from safe_linkage.core.events import contact_phases, ContactPhase
from safe_linkage.core.injury import (FIGURE_NAMES, HasImpactFigures, hic36_hic15,
                                      ImpactFigures)
from safe_linkage.core.integrate import (budget_message, IMPACT_BUDGET, IMPACT_UNDERFLOW,
                                         integrate_batch, Integrator, SolverOptions,
                                         SolverStats, underflow_message)
from safe_linkage.core.kernel import check_kernel, choose, count_interpreted, Kernel, resolve
from safe_linkage.core.linkage import LinkageLaw, spring_compression
from safe_linkage.core.pfl import (assess, BodyRegion, CONTACT_AREA_SOURCE, PflAssessment,
                                   region_for)
from safe_linkage.core.risk import ais3_risk
from safe_linkage.core.scenario import Scenario

__all__ = ['TimeSeries', 'ImpactSummary', 'ImpactResult', 'simulate', 'simulate_batch',
           'likely_cause', 'DEFAULT_CONTACT_MAX_STEP', 'DEFAULT_CONTACT_SUBSTEPS',
           'DEFAULT_BATCH_SIZE', 'SUMMARY_FIELDS']

DEFAULT_CONTACT_MAX_STEP = 2e-4
"""Step limit while the tip is within reach of the head [s]."""

DEFAULT_CONTACT_SUBSTEPS = 3
"""Interpolated samples added inside each step near contact: resolve peaks and HIC."""

DEFAULT_BATCH_SIZE = 1000
"""Most scenarios integrated together in one lockstep batch.

Larger batches spread numpy's per-call cost over more members: 1000 runs about a fifth
faster a case than 250, at about 200 MB of time series per batch of 50 ms impacts.
"""


@dataclass(frozen=True)
class TimeSeries:
    """
    The time series of one impact, one sample per accepted integration step.

    Attributes
    ----------
    t
        Time since first contact [s].
    theta, beta, x_h
        Arm angle [rad], linkage rotation [rad], head displacement [m].
    theta_dot, beta_dot, x_h_dot
        Their rates [rad/s, rad/s, m/s].
    contact_force
        Tip-head contact force [N].
    head_accel
        Head acceleration along its axis [m/s²].
    linkage_torque
        Torque across the linkage, elastic plus damping [N·m].
    threshold
        Current torque threshold after the centrifugal correction [N·m] (inf when locked).
    penetration
        Tip position along the head axis less the head displacement [m].

    """

    t: np.ndarray
    theta: np.ndarray
    beta: np.ndarray
    x_h: np.ndarray
    theta_dot: np.ndarray
    beta_dot: np.ndarray
    x_h_dot: np.ndarray
    contact_force: np.ndarray
    head_accel: np.ndarray
    linkage_torque: np.ndarray
    threshold: np.ndarray
    penetration: np.ndarray

    UNITS = {'t': 's', 'theta': 'rad', 'beta': 'rad', 'x_h': 'm', 'theta_dot': 'rad/s',
             'beta_dot': 'rad/s', 'x_h_dot': 'm/s', 'contact_force': 'N',
             'head_accel': 'm/s^2', 'linkage_torque': 'N*m', 'threshold': 'N*m',
             'penetration': 'm'}

    def columns(self) -> Dict[str, np.ndarray]:
        """Return the series as an ordered mapping of name to array."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def to_csv(self, path: str) -> None:
        """Write the series to a CSV file, one column per quantity, units in the header."""
        cols = self.columns()
        with open(path, 'w', newline='', encoding='utf-8') as stream:
            writer = csv.writer(stream)
            writer.writerow([f'{name} [{self.UNITS[name]}]' for name in cols])
            for row in zip(*(c.tolist() for c in cols.values())):
                writer.writerow([repr(v) for v in row])


@dataclass(frozen=True)
class ImpactSummary(HasImpactFigures):
    """
    Summary figures of one impact (the fields of ``safe-linkage simulate --json``).

    Attributes
    ----------
    figures
        Peak contact force [N], peak head acceleration magnitude [m/s²], HIC36 and HIC15
        with their windows [s] over the whole run; each is an attribute of the summary too
        (``summary.hic36``).
    max_linkage_angle_rad
        Largest linkage rotation magnitude [rad].
    contact_phases
        Number of separate contact phases.
    first_impact_peak_force_n, first_impact_peak_accel_mps2
        Peaks within the first contact phase [N, m/s²].
    threshold_nm
        Static torque threshold of the linkage [N·m] (None when locked).
    preload_m
        Spring compression ``x_so`` [m].
    locked
        Whether the linkage was locked.
    contact_truncated
        Whether the run ended while the tip still pressed on the head. The last phase, and
        with it the peaks and HIC, then hold only what happened before the end: they are
        lower bounds, not final figures (run longer).
    max_spring_compression_m
        Largest total spring compression ``x_so + 2 r sin(b/2)`` reached [m] (the preload
        when locked).
    stop_reached
        Whether the linkage reached its mechanical stop (spring solid or rotation limit),
        beyond which it is as stiff as a locked one.
    stop_time_s
        First sample time at the stop [s] (None when not reached).
    stop_cause
        ``'spring solid'`` or ``'rotation limit'``: what the stop is (None when locked).
    ais3_risk
        Prasad–Mertz probability of a head injury of AIS 3 or more, from HIC36 [-]
        (:func:`~safe_linkage.core.risk.ais3_risk`).
    pfl
        The impact judged against a body region's ISO/TS 15066 limits (by default the
        skull and forehead; :class:`~safe_linkage.core.pfl.PflAssessment`).

    """

    figures: ImpactFigures
    max_linkage_angle_rad: float
    contact_phases: int
    first_impact_peak_force_n: float
    first_impact_peak_accel_mps2: float
    threshold_nm: Optional[float]
    preload_m: float
    locked: bool
    contact_truncated: bool = False
    max_spring_compression_m: float = 0.0
    stop_reached: bool = False
    stop_time_s: Optional[float] = None
    stop_cause: Optional[str] = None
    ais3_risk: float = 0.0
    pfl: Optional[PflAssessment] = None

    def to_dict(self) -> Dict[str, object]:
        """
        Return the summary as a plain dictionary (JSON-ready); keys: :data:`SUMMARY_FIELDS`.

        ``pfl`` is the assessment's own flat dictionary (``PflAssessment.to_dict``), or None.
        """
        # Every other field is a plain value: no deep copy (asdict's) is needed.
        out = {name: getattr(self, name) for name in SUMMARY_FIELDS}
        out['pfl'] = None if self.pfl is None else self.pfl.to_dict()
        return out


SUMMARY_FIELDS = FIGURE_NAMES + tuple(f.name for f in fields(ImpactSummary)
                                      if f.name != 'figures')
"""The keys of :meth:`ImpactSummary.to_dict`, in order: the figures, then the rest
(``pfl`` last: a dictionary of :data:`~safe_linkage.core.pfl.PFL_FIELDS`)."""


@dataclass(frozen=True)
class ImpactResult:
    """
    Everything one impact run produced.

    Attributes
    ----------
    scenario
        The scenario simulated.
    summary
        Summary figures.
    phases
        The contact phases.
    series
        The time series (``None`` when a batch run was asked not to keep it).
    options
        Solver options used.
    contact_max_step
        Step limit near contact used [s].
    stats
        Solver statistics.
    kernel
        What integrated it: ``'compiled'`` (the kernel of :mod:`~safe_linkage.core.compiled`)
        or ``'numpy'`` (interpreted, alone or in a lockstep batch).

    """

    scenario: Scenario
    summary: ImpactSummary
    phases: Tuple[ContactPhase, ...]
    series: Optional[TimeSeries] = field(repr=False)
    options: SolverOptions
    contact_max_step: float
    stats: SolverStats
    kernel: str = 'numpy'

    def summary_text(self) -> str:
        """
        Return the summary as the lines ``safe-linkage simulate`` prints.

        Returns
        -------
        str
            The linkage state, peaks, HIC36 and HIC15 with their windows, the AIS≥3 risk,
            the largest linkage angle and spring compression, the mechanical stop, every
            contact phase and the ISO/TS 15066 assessment, one figure a line (no final
            newline).

        """
        s = self.summary
        link = 'locked' if s.locked else (f'free, x_so = {1e3 * s.preload_m:.3g} mm, '
                                          f'T_i = {s.threshold_nm:.3g} N·m')
        lines = [
            f'scenario {self.scenario.name}: linkage {link}',
            f'  peak contact force     {s.peak_force_n:10.1f} N',
            f'  peak head acceleration {s.peak_accel_mps2:10.1f} m/s²',
            f'  HIC36                  {s.hic36:10.3f}  (t1 = {1e3 * s.hic36_t1_s:.3f} ms, '
            f't2 = {1e3 * s.hic36_t2_s:.3f} ms)',
            f'  HIC15                  {s.hic15:10.3f}  (t1 = {1e3 * s.hic15_t1_s:.3f} ms, '
            f't2 = {1e3 * s.hic15_t2_s:.3f} ms)',
            f'  p(AIS>=3) from HIC36   {s.ais3_risk:10.3g}  (Prasad–Mertz)',
            f'  max linkage angle      {s.max_linkage_angle_rad:10.4f} rad',
            f'  max spring compression {1e3 * s.max_spring_compression_m:10.2f} mm',
            f'  contact phases         {s.contact_phases:10d}',
        ]
        if s.stop_reached:
            lines.append(f'  mechanical stop        reached at {1e3 * s.stop_time_s:.2f} ms '
                         f'({s.stop_cause})')
        for i, phase in enumerate(self.phases, start=1):
            cut = ' (truncated by the end of the run: not final)' if phase.truncated else ''
            lines.append(f'    #{i}: {1e3 * phase.start_s:8.2f} - {1e3 * phase.end_s:8.2f} ms, '
                         f'peak {phase.peak_force_n:.1f} N, {phase.peak_accel_mps2:.1f} m/s²'
                         f'{cut}')
        if s.pfl is not None:
            lines.extend(s.pfl.text_lines())
        if s.contact_truncated:
            lines.append('  truncated: the contact was still on when the run ended; the peaks, '
                         'HIC and ISO/TS 15066 ratios above are lower bounds, not final figures')
        return '\n'.join(lines)

    def warnings(self, duration_name: str = 'impact.duration') -> Tuple[str, ...]:
        """
        Return what a user must know before trusting the figures of the run.

        Parameters
        ----------
        duration_name
            How the advice names the run's duration: the scenario key by default; a
            command line passes its own option for it.

        Returns
        -------
        tuple of str
            One sentence each, none when the figures hold: the run ended during a contact
            (its peaks and HIC are not final), the linkage reached its mechanical stop.

        """
        s = self.summary
        out = []
        if s.contact_truncated:
            last = self.phases[-1]
            out.append(f'the run ends at {1e3 * self.scenario.impact.duration:g} ms while the '
                       f'tip still presses on the head (contact from '
                       f'{1e3 * last.start_s:.2f} ms); its peak force, acceleration and HIC '
                       f'are not final (run longer with {duration_name})')
        if s.stop_reached:
            link = self.scenario.linkage
            what = (f'the spring went solid at {1e3 * link.solid_compression:g} mm of '
                    f'compression' if s.stop_cause == 'spring solid' else
                    f'the mechanism reached its rotation limit of '
                    f'{math.degrees(link.max_rotation):g}°')
            out.append(f'the linkage reached its mechanical stop at '
                       f'{1e3 * s.stop_time_s:.2f} ms ({what}); from there on it transmits '
                       f'the impact like a locked linkage')
        return tuple(out)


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


def summarise(scenario: Scenario, series: TimeSeries, phases: Iterable[ContactPhase],
              region: Union[BodyRegion, str, None] = None) -> ImpactSummary:
    """Return the summary figures of a simulated time series (PFL for ``region``)."""
    region = region_for(region)
    phases = list(phases)
    h36, h15 = hic36_hic15(series.t, series.head_accel)
    first = phases[0] if phases else None
    locked = scenario.linkage.locked
    law = LinkageLaw(scenario.linkage)
    link = scenario.linkage
    if locked:
        compression, stop_index, cause = link.preload, None, None
    else:
        # The faces open by b = |beta| - beta_0 once past the structural flex beta_0.
        opening = np.maximum(np.abs(series.beta) - series.threshold / link.structural_stiffness,
                             0.0)
        stop = law.stop_opening
        held = float(min(np.max(opening), stop))
        compression = spring_compression(link.preload, link.radius, held)
        at_stop = np.flatnonzero(opening >= stop)
        stop_index = int(at_stop[0]) if at_stop.shape[0] else None
        cause = law.stop_cause
    peak_force = float(np.max(series.contact_force))
    return ImpactSummary(
        figures=ImpactFigures.of(peak_force, float(np.max(np.abs(series.head_accel))), h36,
                                 h15),
        max_linkage_angle_rad=float(np.max(np.abs(series.beta))),
        contact_phases=len(phases),
        first_impact_peak_force_n=first.peak_force_n if first else 0.0,
        first_impact_peak_accel_mps2=first.peak_accel_mps2 if first else 0.0,
        threshold_nm=None if locked else law.threshold,
        preload_m=scenario.linkage.preload,
        locked=locked,
        contact_truncated=any(p.truncated for p in phases),
        max_spring_compression_m=float(compression),
        stop_reached=stop_index is not None,
        stop_time_s=None if stop_index is None else float(series.t[stop_index]),
        stop_cause=cause,
        ais3_risk=ais3_risk(h36.value),
        pfl=assess(peak_force, region, scenario.cover.area, CONTACT_AREA_SOURCE))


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
