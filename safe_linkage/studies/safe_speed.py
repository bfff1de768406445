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
The highest safe impact speed: where an injury measure reaches its limit.

The measure (HIC36 or peak contact force) of the whole run is found by simulating the
scenario at trial speeds: a bracket is found by doubling or halving from the scenario's
own speed, then bisected until it is no wider than the tolerance. The answer is the
bracket's lower end, a speed simulated to be at or below the limit; the upper end,
at most one tolerance higher, was simulated to be above it.
"""

from dataclasses import dataclass
import math
from typing import Dict, Optional, Tuple

from safe_linkage.core.errors import check_range, ParameterError, SafeLinkageError
from safe_linkage.core.impact import ImpactSummary, simulate
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.scenario import Scenario

__all__ = ['METRICS', 'SafeSpeed', 'safe_speed', 'MAX_SPEED', 'MIN_SPEED']

METRICS = {'hic36': ('hic36', ''), 'peak-force': ('peak_force_n', 'N')}
"""Measures the search can limit: name -> (summary field, unit)."""

MAX_SPEED = 20.0
"""Highest speed tried [m/s]: the top of ``impact.speed``'s range."""

MIN_SPEED = 1e-3
"""Lowest speed tried [m/s]."""


@dataclass(frozen=True)
class SafeSpeed:
    """
    The result of a safe-speed search.

    Attributes
    ----------
    speed_mps
        Highest speed found with the measure at or below the limit [m/s].
    metric, limit
        The measure (``'hic36'`` or ``'peak-force'``) and its limit (-, or [N]).
    tolerance_mps
        Largest gap between ``speed_mps`` and ``upper_speed_mps`` [m/s].
    upper_speed_mps
        The lowest speed simulated above the limit [m/s].
    value, upper_value
        The measure at ``speed_mps`` and at ``upper_speed_mps``.
    summary
        The impact summary at ``speed_mps`` (HIC36, peak force, ...).
    simulations
        Number of impacts simulated.

    """

    speed_mps: float
    metric: str
    limit: float
    tolerance_mps: float
    upper_speed_mps: float
    value: float
    upper_value: float
    summary: ImpactSummary
    simulations: int

    def to_dict(self) -> Dict[str, object]:
        """Return the figures as a JSON-ready dictionary."""
        s = self.summary
        return {'safe_speed_mps': self.speed_mps, 'metric': self.metric, 'limit': self.limit,
                'tolerance_mps': self.tolerance_mps, 'value': self.value,
                'upper_speed_mps': self.upper_speed_mps, 'upper_value': self.upper_value,
                'hic36': s.hic36, 'peak_force_n': s.peak_force_n,
                'peak_accel_mps2': s.peak_accel_mps2, 'contact_truncated': s.contact_truncated,
                'simulations': self.simulations}


def safe_speed(scenario: Scenario, limit: float = 10.0, metric: str = 'hic36',
               tolerance: float = 0.01, options: SolverOptions = SolverOptions()) -> SafeSpeed:
    """
    Return the highest impact speed at which a measure stays at or below a limit.

    Parameters
    ----------
    scenario
        Arm, payload, cover, linkage and head; its ``impact.speed`` is the first trial.
    limit
        Largest acceptable value of the measure (HIC36 [-] or peak force [N]).
    metric
        ``'hic36'`` or ``'peak-force'``.
    tolerance
        Width of the final bracket [m/s].
    options
        Error control of the integrator.

    Returns
    -------
    SafeSpeed
        The speed, the bracket and the figures there.

    """
    if metric not in METRICS:
        raise ParameterError('metric', '', metric, ' or '.join(METRICS))
    field, unit = METRICS[metric]
    limit = check_range(f'limit ({metric})', unit, limit, 0.0, math.inf, low_open=True)
    tolerance = check_range('tolerance', 'm/s', tolerance, 1e-6, 1.0)
    cache: Dict[float, ImpactSummary] = {}

    def measure(speed: float) -> Tuple[float, ImpactSummary]:
        if speed not in cache:
            cache[speed] = simulate(scenario.with_overrides({'impact.speed': speed}),
                                    options=options).summary
        return getattr(cache[speed], field), cache[speed]

    lo: Optional[float] = None
    hi: Optional[float] = None
    v = min(max(scenario.impact.speed, MIN_SPEED), MAX_SPEED)
    if measure(v)[0] <= limit:
        lo = v
        while hi is None:
            if lo >= MAX_SPEED:
                raise SafeLinkageError(
                    f'{metric} stays at or below {limit:g} up to {MAX_SPEED:g} m/s, the '
                    f"largest impact.speed: no speed limit within the model's range")
            v = min(2.0 * lo, MAX_SPEED)
            if measure(v)[0] <= limit:
                lo = v
            else:
                hi = v
    else:
        hi = v
        while lo is None:
            if hi <= MIN_SPEED:
                raise SafeLinkageError(
                    f'{metric} = {measure(hi)[0]:.4g} exceeds {limit:g} even at '
                    f'{MIN_SPEED:g} m/s: no safe speed for this scenario')
            v = max(0.5 * hi, MIN_SPEED)
            if measure(v)[0] <= limit:
                lo = v
            else:
                hi = v
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if measure(mid)[0] <= limit:
            lo = mid
        else:
            hi = mid
    value, summary = measure(lo)
    return SafeSpeed(lo, metric, limit, tolerance, hi, value, measure(hi)[0], summary,
                     len(cache))
