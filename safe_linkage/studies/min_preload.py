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
The lowest preload that holds a payload through a motion cycle, and what it costs.

The rule is the preload controller's (:mod:`safe_linkage.core.preload.rule`): at every instant
of the nominal cycle (:func:`~safe_linkage.core.motion.approach_plan`) the linkage load
follows from the base motion, and the preload must give ``margin`` times its torque (at
least ``min_threshold``) after the axial pull. Here the whole cycle is planned offline
and one fixed preload is sized for its worst instant, rounded up to a resolution. Its
cost is the impact it allows: HIC36 and peak force at a given speed, beside the softest
linkage (no preload) and the locked one.
"""

from dataclasses import dataclass
import math
from typing import Dict

import numpy as np

from safe_linkage.core.errors import check_range, ParameterError
from safe_linkage.core.impact import ImpactSummary, simulate
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.linkage import linkage_load, threshold_for_preload
from safe_linkage.core.motion import approach_plan, MotionSettings
from safe_linkage.core.preload.rule import PreloadRule, required_preload
from safe_linkage.core.scenario import Scenario
from scipy.optimize import minimize_scalar

__all__ = ['MinPreload', 'PlannedPreload', 'min_preload', 'planned_preload',
           'cycle_requirement', 'permissible_speeds']

_SAMPLES = 400
"""Samples per driven segment before the worst one is refined."""


@dataclass(frozen=True)
class MinPreload:
    """
    The lowest preload for a motion, and the impacts it allows.

    Attributes
    ----------
    preload_m
        The preload ``x_so``, rounded up to ``resolution_m`` [m].
    required_m
        The rule's exact requirement at the worst instant [m].
    resolution_m
        Preload step of the answer [m].
    threshold_nm
        Static threshold at ``preload_m``, ``r K_s x_so`` [N·m].
    binding_segment, binding_time_s
        Segment of the cycle (``'accelerate'``, ``'cruise'``, ``'stop'``, ...) and time
        from the cycle's start [s] of the worst instant.
    load_torque_nm, load_axial_n
        Linkage torque [N·m] and axial pull [N] at that instant.
    impact_speed_mps
        Speed of the impact the cost is given for [m/s].
    impact, impact_free, impact_locked
        Impact summaries at ``preload_m``, with no preload, and locked.

    """

    preload_m: float
    required_m: float
    resolution_m: float
    threshold_nm: float
    binding_segment: str
    binding_time_s: float
    load_torque_nm: float
    load_axial_n: float
    impact_speed_mps: float
    impact: ImpactSummary
    impact_free: ImpactSummary
    impact_locked: ImpactSummary

    def to_dict(self) -> Dict[str, object]:
        """Return the figures as a JSON-ready dictionary."""
        return {'preload_m': self.preload_m, 'required_preload_m': self.required_m,
                'resolution_m': self.resolution_m, 'threshold_nm': self.threshold_nm,
                'binding_segment': self.binding_segment,
                'binding_time_s': self.binding_time_s,
                'load_torque_nm': self.load_torque_nm, 'load_axial_n': self.load_axial_n,
                'impact_speed_mps': self.impact_speed_mps,
                'hic36': self.impact.hic36, 'peak_force_n': self.impact.peak_force_n,
                'hic36_no_preload': self.impact_free.hic36,
                'peak_force_n_no_preload': self.impact_free.peak_force_n,
                'hic36_locked': self.impact_locked.hic36,
                'peak_force_n_locked': self.impact_locked.peak_force_n}


def cycle_requirement(scenario: Scenario, motion: MotionSettings,
                      rule: PreloadRule) -> tuple:
    """
    Return the rule's largest required preload over the nominal cycle, and where.

    Each driven segment is sampled, and its worst sample refined by a bounded scalar
    search (the requirement is smooth inside a segment), so the peak of a quintic is not
    missed between samples.

    Returns
    -------
    tuple
        ``(required x_so [m], segment kind, time [s], LinkageLoad)``.

    """
    reach = scenario.arm.l1 + scenario.arm.l2
    plan = approach_plan(motion, reach, 0.0)

    def need(seg, t: float):
        theta, rate, accel = seg.evaluate(t)
        load = linkage_load(scenario, theta, rate, accel)
        return required_preload(scenario, load, rule), load

    best = (-math.inf, '', 0.0, None)
    for seg in plan.segments:
        if seg.coefficients is None or not math.isfinite(seg.t1) or seg.t1 <= seg.t0:
            continue
        times = np.linspace(seg.t0, seg.t1, _SAMPLES)
        values = [need(seg, t)[0] for t in times]
        k = int(np.argmax(values))
        t_best, x_best = float(times[k]), values[k]
        lo, hi = times[max(k - 1, 0)], times[min(k + 1, len(times) - 1)]
        if hi > lo:
            found = minimize_scalar(lambda t: -need(seg, t)[0], bounds=(lo, hi),
                                    method='bounded', options={'xatol': 1e-9})
            if -found.fun > x_best:
                t_best, x_best = float(found.x), float(-found.fun)
        if x_best > best[0]:
            best = (x_best, seg.kind, t_best, need(seg, t_best)[1])
    return best


@dataclass(frozen=True)
class PlannedPreload:
    """
    The preload the controller's rule plans for a payload and motion, on a grid.

    Attributes
    ----------
    preload_m
        The rule's requirement rounded up to ``resolution_m`` [m].
    required_m
        The exact requirement at the worst instant [m].
    resolution_m
        The grid [m].
    segment, time_s
        Where in the cycle the worst instant is, and when from its start [s].
    load
        The linkage load there (``torque_nm``, ``axial_n``).

    """

    preload_m: float
    required_m: float
    resolution_m: float
    segment: str
    time_s: float
    load: object


def planned_preload(scenario: Scenario, motion: MotionSettings = MotionSettings(),
                    rule: PreloadRule = PreloadRule(),
                    resolution: float = 1e-4) -> PlannedPreload:
    """
    Return the lowest preload, on a grid of ``resolution``, that holds the cycle's loads.

    Parameters
    ----------
    scenario
        Arm, payload, plane and linkage (its preload and lock are not used).
    motion
        The motion cycle.
    rule
        Margin over the load and threshold floor (the preload controller's).
    resolution
        Preload step [m] (e.g. the tensor motor's resolution).

    Returns
    -------
    PlannedPreload
        The preload and the worst instant that sets it.

    """
    link = scenario.linkage
    resolution = check_range('resolution', 'm', resolution, 1e-7, 0.01)
    required, kind, t_bind, load = cycle_requirement(scenario, motion, rule)
    steps = required / resolution
    # Round up, but a requirement on the grid to rounding error stays where it is.
    preload = resolution * math.ceil(steps - 1e-9 * max(1.0, steps))
    if preload > link.max_preload:
        raise ParameterError('required preload', 'm', round(preload, 9),
                             f'[0, linkage.max_preload = {link.max_preload:g}]',
                             f'the {kind} segment needs it for a load of '
                             f'{load.torque_nm:.3g} N·m: the spring cannot hold this payload '
                             f'and motion')
    return PlannedPreload(preload, required, resolution, kind, t_bind, load)


def min_preload(scenario: Scenario, motion: MotionSettings = MotionSettings(),
                rule: PreloadRule = PreloadRule(), resolution: float = 1e-4,
                impact_speed: float = None,
                options: SolverOptions = SolverOptions(), region=None) -> MinPreload:
    """
    Return the lowest preload, on a grid of ``resolution``, that holds the cycle's loads.

    Parameters
    ----------
    scenario
        Arm, payload, plane, linkage and head (its preload and lock are not used).
    motion
        The motion cycle.
    rule
        Margin over the load and threshold floor (the preload controller's).
    resolution
        Preload step of the answer [m] (e.g. the tensor motor's resolution).
    impact_speed
        Speed of the impact whose HIC36 is the cost [m/s]; the motion's tip speed by
        default.
    options
        Error control of the impact runs.
    region
        The body region of the impacts' ISO/TS 15066 assessment (their ``pfl``; see
        :func:`~safe_linkage.core.impact.simulate`).

    Returns
    -------
    MinPreload
        The preload, its threshold, the worst instant and the impacts.

    """
    link = scenario.linkage
    plan = planned_preload(scenario, motion, rule, resolution)
    preload, required, resolution = plan.preload_m, plan.required_m, plan.resolution_m
    kind, t_bind, load = plan.segment, plan.time_s, plan.load
    speed = motion.tip_speed if impact_speed is None else impact_speed
    base = scenario.with_overrides({'impact.speed': speed, 'linkage.locked': False})
    runs = [simulate(base.with_overrides(o), options=options, region=region).summary for o in (
        {'linkage.preload': preload}, {'linkage.preload': 0.0}, {'linkage.locked': True})]
    threshold = threshold_for_preload(link, preload)
    return MinPreload(preload, required, resolution, threshold, kind, t_bind, load.torque_nm,
                      load.axial_n, speed, *runs)


def permissible_speeds(scenario: Scenario, found: MinPreload, region,
                       tolerance: float = None, options: SolverOptions = SolverOptions(),
                       workers: int = 2) -> tuple:
    """
    Return the ISO/TS 15066 permissible speed at the found preload, with none, and locked.

    The preload's cost in the standard's terms: the largest speed at which the simulated
    contact stays within ``region``'s limits (:func:`~safe_linkage.studies.safe_speed.
    pfl_safe_speeds`), for the three linkages of ``found``.

    Parameters
    ----------
    scenario
        The scenario ``found`` was sized for.
    found
        :func:`min_preload`'s answer.
    region
        The body region.
    tolerance
        Width of the final speed brackets [m/s] (default: the PFL search's).
    options
        Error control of the impact runs.
    workers
        Processes.

    Returns
    -------
    tuple of PflSafeSpeed
        This preload, no preload, locked.

    """
    from safe_linkage.studies.safe_speed import PFL_TOLERANCE, pfl_safe_speeds

    base = scenario.with_overrides({'linkage.locked': False})
    linkages = [base.with_overrides({'linkage.preload': found.preload_m}),
                base.with_overrides({'linkage.preload': 0.0}),
                base.with_overrides({'linkage.locked': True})]
    return tuple(pfl_safe_speeds([(s, region) for s in linkages],
                                 PFL_TOLERANCE if tolerance is None else tolerance, options,
                                 workers))
