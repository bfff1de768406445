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
What an impact run gives: the time series, the summary figures, the result.

:func:`summarise` makes the summary of a simulated time series.
"""

import csv
from dataclasses import dataclass, field, fields
import math
from typing import Dict, Iterable, Optional, Tuple, Union

import numpy as np

from safe_linkage.core.events import ContactPhase
from safe_linkage.core.injury import (FIGURE_NAMES, HasImpactFigures, hic36_hic15,
                                      ImpactFigures)
from safe_linkage.core.integrate import SolverOptions, SolverStats
from safe_linkage.core.linkage import LinkageLaw, spring_compression
from safe_linkage.core.pfl import (assess, BodyRegion, CONTACT_AREA_SOURCE, PflAssessment,
                                   region_for)
from safe_linkage.core.risk import ais3_risk
from safe_linkage.core.scenario import Scenario

__all__ = ['TimeSeries', 'ImpactSummary', 'ImpactResult', 'SUMMARY_FIELDS', 'summarise']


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
