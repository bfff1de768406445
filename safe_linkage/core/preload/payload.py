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
The payload the controller plans for: its own estimate and every other source, fused.

:class:`PayloadEstimator` fits the payload by least squares over closed-linkage samples of
the measured linkage torque; :func:`fuse_payload` plans for the largest source
(``payload_mass``, the latched ``arm/payload``, the settled estimate) and says where two
disagree; :func:`plan_payload` rounds a newly planned estimate up to 10 g.
"""

from collections import deque
from dataclasses import dataclass, field
import math
from typing import Deque, Dict, Optional, Tuple

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import check_range
from safe_linkage.core.levels import OK, WARN
from safe_linkage.core.linkage import closed_torque_from
from safe_linkage.core.scenario import Scenario

__all__ = ['PayloadEstimate', 'PayloadEstimator', 'PayloadFusion', 'fuse_payload',
           'plan_payload']


@dataclass(frozen=True)
class PayloadEstimate:
    """
    The least-squares payload from the measured linkage torque.

    Attributes
    ----------
    mass_kg
        Estimated payload [kg] (nan before any informative sample).
    stderr_kg
        Its standard error from the residuals [kg] (inf with fewer than three samples).
    samples
        Informative closed-linkage samples in the window.
    settled
        Whether ``stderr_kg`` is within the estimator's tolerance with enough samples.

    """

    mass_kg: float
    stderr_kg: float
    samples: int
    settled: bool


class PayloadEstimator:
    """
    Least squares for the payload over a window of closed-linkage samples.

    With the linkage closed, its torque is linear in the payload ``m`` for a known motion:
    ``S(theta, theta', theta'', beta; m) = S0 + m S1`` (:func:`closed_linkage_torque` at
    payload 0 and the difference to payload 1, exact since ``m22`` and the first moment are
    linear in ``m``), and the measured restoring torque is ``-S``. So
    ``m = sum(S1 y) / sum(S1²)`` with ``y = -effort - S0``. Samples whose ``|S1|`` is below
    ``min_sensitivity`` (no motion and no gravity: nothing to learn) are left out.

    Parameters
    ----------
    scenario
        Arm and plane (its payload is not used).
    window
        Most recent informative samples kept.
    min_samples
        Samples needed before the estimate counts as settled.
    tolerance
        Standard error below which it is settled [kg].
    min_sensitivity
        Smallest ``|S1|`` that counts [N·m/kg].

    """

    def __init__(self, scenario: Scenario, window: int = 2000, min_samples: int = 50,
                 tolerance: float = 0.02, min_sensitivity: float = 0.05) -> None:
        check_range('estimator window', 'samples', window, 3, 1e7)
        check_range('estimator tolerance', 'kg', tolerance, 0.0, 1e3, low_open=True)
        self._p0 = ArmDynamics(scenario.with_overrides({'arm.payload': 0.0})).rhs_parameters()
        self._p1 = ArmDynamics(scenario.with_overrides({'arm.payload': 1.0})).rhs_parameters()
        self.min_samples = int(min_samples)
        self.tolerance = float(tolerance)
        self.min_sensitivity = float(min_sensitivity)
        self._xy: Deque[Tuple[float, float]] = deque(maxlen=int(window))

    def add(self, theta: float, rate: float, accel: float, beta: float,
            effort: float) -> bool:
        """Add one closed-linkage sample [rad, rad/s, rad/s², rad, N·m]; return if it counted."""
        s0 = closed_torque_from(self._p0, theta, rate, accel, beta)
        s1 = closed_torque_from(self._p1, theta, rate, accel, beta) - s0
        if not (abs(s1) >= self.min_sensitivity and math.isfinite(effort)):
            return False
        self._xy.append((s1, -effort - s0))
        return True

    def clear(self) -> None:
        """Forget every sample (e.g. after the arm changed)."""
        self._xy.clear()

    def estimate(self) -> PayloadEstimate:
        """Return the estimate over the window."""
        n = len(self._xy)
        if n == 0:
            return PayloadEstimate(math.nan, math.inf, 0, False)
        xy = np.array(self._xy)
        x, y = xy[:, 0], xy[:, 1]
        sxx = float(np.dot(x, x))
        m = float(np.dot(x, y)) / sxx
        if n < 3:
            return PayloadEstimate(m, math.inf, n, False)
        resid = y - m * x
        stderr = math.sqrt(float(np.dot(resid, resid)) / (n - 1) / sxx)
        return PayloadEstimate(m, stderr, n, n >= self.min_samples
                               and stderr <= self.tolerance)


@dataclass(frozen=True)
class PayloadFusion:
    """
    The payload planned for, and what every source said.

    Attributes
    ----------
    planned_kg
        The largest of the sources that have a value [kg].
    sources
        ``{name: value [kg]}`` of the sources with a value (declared, arm/payload, estimate).
    level
        :data:`OK` when they agree within the tolerance, else :data:`WARN`.
    message
        What disagrees, naming both values; empty when they agree.

    """

    planned_kg: float
    sources: Dict[str, float] = field(default_factory=dict)
    level: int = OK
    message: str = ''


def fuse_payload(declared: float, latched: Optional[float], estimate: Optional[float],
                 tolerance: float) -> PayloadFusion:
    """
    Return the payload to plan for: the largest source; WARN where two disagree.

    Two sources disagree when they differ by more than ``tolerance``. The plan takes the
    largest of the declared and the latched values; the estimate raises it only when it
    exceeds them by more than the tolerance (within it, it agrees, and its noise does not
    move the plan).

    Parameters
    ----------
    declared
        The controller's ``payload_mass`` [kg].
    latched
        The simulator's ``arm/payload`` [kg], None when not received.
    estimate
        The settled online estimate [kg], None before it settles.
    tolerance
        Largest difference two sources may have and still agree [kg].

    Returns
    -------
    PayloadFusion
        The planned payload and the verdict.

    """
    check_range('payload_tolerance', 'kg', tolerance, 0.0, math.inf)
    sources = {'declared': float(declared)}
    if latched is not None:
        sources['arm/payload'] = float(latched)
    planned = max(sources.values())
    if estimate is not None and math.isfinite(estimate):
        sources['estimate'] = float(estimate)
        if estimate > planned + tolerance:
            planned = float(estimate)
    names = list(sources)
    worst = None
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            gap = abs(sources[a] - sources[b])
            if gap > tolerance and (worst is None or gap > worst[0]):
                worst = (gap, a, b)
    planned = max(planned, 0.0)
    if worst is None:
        return PayloadFusion(planned, sources)
    _, a, b = worst
    return PayloadFusion(planned, sources, WARN, (
        f'payload sources disagree: {a} {sources[a]:.3f} kg, {b} {sources[b]:.3f} kg '
        f'(tolerance {tolerance:g} kg); planning for {planned:.3f} kg'))


def plan_payload(fusion: PayloadFusion, previous_kg: float) -> PayloadFusion:
    """
    Return the fusion to plan with: a newly planned estimate rounded up to 10 g.

    When the plan moves to the estimate (the largest source, and not the payload planned
    for so far, ``previous_kg`` [kg]), its value is rounded up to the next 10 g, so the
    estimate's noise does not rebuild the schedule at every control step. Any other fusion
    is planned with as it is.
    """
    if fusion.planned_kg != previous_kg and 'estimate' in fusion.sources \
            and fusion.planned_kg == fusion.sources['estimate']:
        planned = math.ceil(fusion.planned_kg * 100.0 - 1e-9) / 100.0
        return PayloadFusion(planned, fusion.sources, fusion.level, fusion.message)
    return fusion
