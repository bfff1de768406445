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
The watch on the linkage: out of contact it must be closed, and every sample is checked.

:func:`check_linkage` judges one measured sample (closed and within the margin, past
threshold / margin, or open); :class:`LinkageWatch` applies it to every sample with the
time a contact has to close (:data:`SETTLE_S`) and holds what it found, and the overload it
measured, for :data:`HOLD_S`.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple, Optional

from safe_linkage.core.levels import ERROR, OK, WARN
from safe_linkage.core.preload.findings import Finding
from safe_linkage.core.preload.schedule import PreloadSchedule

__all__ = ['JointSample', 'WatchLimits', 'Overload', 'HeldFinding', 'NO_OVERLOAD',
           'NO_FINDING', 'LinkageCheck', 'check_linkage', 'LinkageWatch',
           'estimation_accel', 'HOLD_S', 'SETTLE_S', 'CLEARLY_CLOSED']


class JointSample(NamedTuple):
    """
    One measured sample of the arm (a ``joint_states`` message).

    Attributes
    ----------
    t_s
        Its stamp [s, sim time].
    theta_rad, rate_rad_s
        Base angle [rad] and base rate [rad/s].
    beta_rad
        Linkage rotation [rad].
    effort_nm
        Linkage torque (the linkage joint's effort) [N·m].

    """

    t_s: float
    theta_rad: float
    rate_rad_s: float
    beta_rad: float = 0.0
    effort_nm: float = 0.0


@dataclass(frozen=True)
class WatchLimits:
    """
    What a sample of a closed linkage is judged by.

    Attributes
    ----------
    margin
        The rule's margin [-].
    structural_stiffness_nm_per_rad
        Stiffness below the threshold [N·m/rad].
    flex_tolerance_rad
        How far past the structural flex ``|beta|`` may be and still count as closed [rad].

    """

    margin: float
    structural_stiffness_nm_per_rad: float
    flex_tolerance_rad: float


class Overload(NamedTuple):
    """A measured overload: the threshold that covers it [N·m], held until ``until_s`` [s]."""

    threshold_nm: float
    until_s: float


class HeldFinding(NamedTuple):
    """A finding on a measured sample, reported until ``until_s`` [s, sim time]."""

    level: int
    message: str
    until_s: float

    @property
    def finding(self) -> Finding:
        """Return the finding without its time."""
        return Finding(self.level, self.message)


NO_OVERLOAD = Overload(0.0, -math.inf)
"""No overload measured."""

NO_FINDING = HeldFinding(OK, '', -math.inf)
"""No finding held."""


@dataclass(frozen=True)
class LinkageCheck:
    """
    The verdict on one measured sample of a linkage that must be closed.

    Attributes
    ----------
    level
        :data:`OK`, :data:`WARN` (the torque is past threshold / margin: the margin is used
        up) or :data:`ERROR` (the linkage is open).
    message
        What was measured, against what; empty when OK.
    required_nm
        Threshold that covers the measured torque with the margin [N·m].

    """

    level: int
    message: str
    required_nm: float


def check_linkage(effort: float, beta: float, threshold: float, margin: float,
                  structural_stiffness: float, flex_tolerance: float,
                  torque_tolerance: float = 0.01) -> LinkageCheck:
    """
    Check a sample of a linkage that is out of contact and so must be closed.

    Parameters
    ----------
    effort
        Measured linkage torque [N·m] (``joint_states`` effort).
    beta
        Measured linkage rotation [rad].
    threshold
        The linkage's threshold at that time [N·m].
    margin
        The rule's margin [-].
    structural_stiffness
        Stiffness below the threshold [N·m/rad]: the closed linkage flexes at most
        ``threshold / structural_stiffness``.
    flex_tolerance
        How far past that flex ``|beta|`` may be and still count as closed [rad].
    torque_tolerance
        Relative excess of ``margin * torque`` over the threshold still taken as within the
        margin [-]: the rule's load takes the weight at the closed angle, the measured one
        at the flexed angle (1e-4 relative), and a threshold reading a few ms older than the
        sample differs by up to 0.5 % while the motor moves.

    Returns
    -------
    LinkageCheck
        The verdict.

    """
    flex = threshold / structural_stiffness
    torque = abs(effort)
    need = margin * torque
    if abs(beta) > flex + flex_tolerance:
        return LinkageCheck(ERROR, (
            f'linkage open out of contact: |beta| = {abs(beta):.3g} rad beyond the structural '
            f'flex {flex:.3g} rad (+ {flex_tolerance:g}); torque {torque:.3f} N·m, threshold '
            f'{threshold:.3f} N·m, margin {margin:g}'), need)
    if torque * margin > threshold * (1.0 + torque_tolerance):
        return LinkageCheck(WARN, (
            f'linkage torque {torque:.3f} N·m above threshold / margin = {threshold:.3f} N·m '
            f'/ {margin:g}: raising the preload'), need)
    return LinkageCheck(OK, '', need)


HOLD_S = 2.0
"""How long a measured overload keeps the preload raised, and its finding stays [s, sim time]."""

SETTLE_S = 0.3
"""After a released stretch (the contact), the time the linkage has to close again [s]."""

CLEARLY_CLOSED = 0.98
"""
Largest torque over threshold of a sample the payload estimate takes [-].

The 2 % cover the threshold's reading arriving a few ms apart from the sample's; an open
linkage caps the torque at the threshold and would bias the estimate low.
"""


class LinkageWatch:
    """
    The check on every measured sample of a linkage that must be closed, and what it holds.

    Out of contact the linkage must be closed (:func:`check_linkage`). A sample where the
    plan says nothing (released, or unplanned) gives the linkage :data:`SETTLE_S` to close
    again; a WARN or an ERROR raises the preload to cover what was measured and keeps its
    finding for :data:`HOLD_S`. Which samples feed the payload estimate is
    :func:`estimation_accel`'s call, not the watch's.

    Attributes
    ----------
    overload
        The measured overload held.
    check
        The worst recent finding, held.

    """

    def __init__(self) -> None:
        self.overload: Overload = NO_OVERLOAD
        self.check: HeldFinding = NO_FINDING
        self._released_until = -math.inf

    def examine(self, sample: JointSample, threshold: Optional[float],
                schedule: Optional[PreloadSchedule],
                limits: WatchLimits) -> Optional[LinkageCheck]:
        """
        Check one sample; return its finding when it is above OK, else None.

        Parameters
        ----------
        sample
            The measured sample.
        threshold
            The linkage's threshold [N·m], None when not received.
        schedule
            The schedule over the motion plan, None without one.
        limits
            Margin, structural stiffness and flex tolerance.

        Returns
        -------
        LinkageCheck or None
            A WARN or an ERROR to report now.

        """
        t = sample.t_s
        accel = schedule.accel_at(t) if schedule is not None else None
        if accel is None:
            # Released (the contact) or unplanned: the linkage may open; give it time to
            # close again once the base is driven.
            self._released_until = t + SETTLE_S
            return None
        if threshold is None or not math.isfinite(threshold):
            return None
        check = _check(sample, threshold, limits)
        if t < self._released_until:
            if check.level == ERROR:
                return None   # still open from the contact, within the time it has to close
            self._released_until = -math.inf
        if check.level == OK:
            return None
        # The margin is used up or the linkage is open: say so now and raise the preload
        # to cover what was measured, for a while.
        held = self.overload.threshold_nm if t < self.overload.until_s else 0.0
        self.overload = Overload(max(check.required_nm, held), t + HOLD_S)
        if check.level >= self.check.level or t >= self.check.until_s:
            self.check = HeldFinding(check.level, check.message, t + HOLD_S)
        return check


def estimation_accel(sample: JointSample, threshold: Optional[float],
                     schedule: Optional[PreloadSchedule],
                     limits: WatchLimits) -> Optional[float]:
    """
    Return the plan's base acceleration [rad/s²] where the payload estimate takes a sample.

    The estimate takes only samples that are clearly closed (the check OK and the torque at
    most :data:`CLEARLY_CLOSED` of the threshold), where the plan is the motion the arm
    really follows (not the nominal plan after a contact: a wrong acceleration would bias
    it). And only in an approach plan (from rest into motion), before its contact: after a
    contact the closed linkage rings for seconds (light damping), and the samples that ring
    past :data:`CLEARLY_CLOSED` are cut on one side only, which biases it as well. None for
    every other sample.
    """
    if schedule is None or threshold is None or not math.isfinite(threshold):
        return None
    accel = schedule.accel_at(sample.t_s)
    if accel is None or abs(sample.effort_nm) > CLEARLY_CLOSED * threshold \
            or not schedule.approach or not schedule.unbroken_at(sample.t_s):
        return None
    return accel if _check(sample, threshold, limits).level == OK else None


def _check(sample: JointSample, threshold: float, limits: WatchLimits) -> LinkageCheck:
    return check_linkage(sample.effort_nm, sample.beta_rad, threshold, limits.margin,
                         limits.structural_stiffness_nm_per_rad, limits.flex_tolerance_rad)
