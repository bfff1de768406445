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
Preload planning: the torque the linkage must carry, the threshold that holds it, the x_so.

The linkage must stay closed while the arm works, so its threshold must exceed the torque
across it: the distal side's inertia times the base acceleration plus, in a vertical plane,
its weight's moment. What the threshold is made of, the preload force, is reduced by the
axial force that pulls the faces apart (the distal side's centrifugal pull and, in a
vertical plane, the component of its weight along the link). The rule: required threshold
``T = max(margin * load, floor)``, then ``x_so = (T / r + F_axial) / K_s`` from equations
(1)-(2). Since the tensor motor is speed-limited, a schedule over the known motion ahead
raises the preload early enough for the motor to be there before the load is.

Also here: a table of predicted impact figures against tip speed and preload, computed once
with the core model and interpolated, so a controller can say what a head impact would do
now at no cost per message.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import check_range
from safe_linkage.core.linkage import axial_separating_force
from safe_linkage.core.scenario import Scenario

__all__ = ['PreloadRule', 'LinkageLoad', 'linkage_load', 'required_preload',
           'preload_schedule', 'ImpactTable', 'impact_table']


@dataclass(frozen=True)
class PreloadRule:
    """
    How much threshold to keep above the load.

    Parameters
    ----------
    margin
        Required threshold over the load [-], at least 1.
    min_threshold
        Floor of the required threshold [N·m], for loads the model does not see (sensor
        noise, small disturbances).

    """

    margin: float = 1.2
    min_threshold: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, 'margin', check_range('margin', '', self.margin, 1.0, 10.0))
        object.__setattr__(self, 'min_threshold', check_range(
            'min_threshold', 'N·m', self.min_threshold, 0.0, 1000.0))

    def threshold(self, load_nm: float) -> float:
        """Return the required threshold [N·m] for a load [N·m]."""
        return max(self.margin * abs(load_nm), self.min_threshold)


@dataclass(frozen=True)
class LinkageLoad:
    """
    Loads on a closed linkage at one instant.

    Attributes
    ----------
    torque_nm
        Torque across the linkage needed to keep it closed [N·m] (magnitude).
    axial_n
        Force along the distal link pulling the faces apart [N] (negative pushes them
        together).

    """

    torque_nm: float
    axial_n: float


def linkage_load(scenario: Scenario, theta: float, rate: float, accel: float,
                 beta: float = 0.0) -> LinkageLoad:
    """
    Return the loads on the linkage for a base motion, the linkage closed.

    With the linkage closed (``beta'' = 0``), the second equation of motion gives the torque
    across it: ``(m22 + l1 a cos beta) theta'' + l1 a sin(beta) theta'^2
    + g a sin(theta + beta)`` (``a``: the distal first moment; gravity only in the vertical
    plane, along +x). The axial force is the distal side's centrifugal pull
    ``m omega² r_c`` plus, in the vertical plane, its weight along the link
    ``m g cos(theta + beta)``.

    Parameters
    ----------
    scenario
        Arm, payload and plane.
    theta, rate, accel
        Base angle [rad], rate [rad/s] and acceleration [rad/s²].
    beta
        Linkage rotation [rad] (0 when closed).

    Returns
    -------
    LinkageLoad
        Torque [N·m] and axial force [N].

    """
    p = ArmDynamics(scenario).rhs_parameters()
    cb = math.cos(beta)
    torque = ((p['m22'] + p['l1a'] * cb) * accel + p['l1a'] * math.sin(beta) * rate * rate
              + p['ga'] * math.sin(theta + beta))
    # As the dynamics reduce the threshold: the pull and the weight only where the scenario
    # has them (linkage.centrifugal, linkage.axial_weight, the vertical plane).
    axial = axial_separating_force(p['m_dist'], rate, math.sqrt(p['rc_a'] + p['rc_b'] * cb),
                                   p['w_dist'], math.cos(theta + beta))
    return LinkageLoad(abs(torque), axial)


def required_preload(scenario: Scenario, load: LinkageLoad, rule: PreloadRule) -> float:
    """
    Return the spring compression ``x_so`` [m] that holds a load with the rule's margin.

    Not clipped to the motor's travel: compare with ``linkage.max_preload`` to know whether
    the spring can hold it.
    """
    link = scenario.linkage
    force = rule.threshold(load.torque_nm) / link.radius + load.axial_n
    return max(force, 0.0) / link.spring_stiffness


def preload_schedule(times: Sequence[float], required: Sequence[float], speed: float,
                     lead: float = 0.0) -> np.ndarray:
    """
    Return the lowest preload setpoints that a speed-limited motor can follow in time.

    ``x(t) = max over t' >= t of (x_req(t') - v * max(0, t' - t - lead))``: every later
    requirement is met by moving at the speed limit ``v`` from now on, ``lead`` seconds
    early (for latency). A motor that tracks ``x`` at its speed limit stays at or above the
    requirement at every sample.

    Parameters
    ----------
    times
        Uniformly spaced sample times [s].
    required
        Required preload at each time [m].
    speed
        The motor's preload speed limit [m/s].
    lead
        Extra time to be early by [s].

    Returns
    -------
    numpy.ndarray
        The setpoint at each time [m].

    """
    t = np.asarray(times, dtype=float)
    req = np.asarray(required, dtype=float)
    check_range('tensor motor speed', 'm/s', speed, 0.0, math.inf, low_open=True)
    if t.size == 0:
        return req.copy()
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    k = int(math.ceil(lead / dt - 1e-9)) if lead > 0 else 0
    # Within the lead no credit for motion is taken: a sliding maximum over it.
    padded = np.concatenate((req, np.full(k, req[-1])))
    ahead = np.max(np.lib.stride_tricks.sliding_window_view(padded, k + 1), axis=1)
    out = ahead.copy()
    drop = speed * dt
    for i in range(len(out) - 2, -1, -1):
        out[i] = max(out[i], out[i + 1] - drop)
    return out


@dataclass(frozen=True)
class ImpactTable:
    """
    Predicted head-impact figures on a grid of tip speeds and preloads.

    Attributes
    ----------
    speeds
        Tip speeds [m/s], increasing.
    preloads
        Spring compressions x_so [m], increasing.
    hic36
        HIC36 at each (speed, preload) [-].
    peak_force
        Peak contact force at each (speed, preload) [N].

    """

    speeds: np.ndarray
    preloads: np.ndarray
    hic36: np.ndarray
    peak_force: np.ndarray

    def predict(self, speed: float, preload: float) -> Tuple[float, float]:
        """Return ``(hic36, peak_force_n)`` at a tip speed [m/s] and preload [m]."""
        return (_bilinear(self.speeds, self.preloads, self.hic36, speed, preload),
                _bilinear(self.speeds, self.preloads, self.peak_force, speed, preload))


def _bilinear(xs: np.ndarray, ys: np.ndarray, table: np.ndarray, x: float,
              y: float) -> float:
    x = min(max(x, xs[0]), xs[-1])
    y = min(max(y, ys[0]), ys[-1])
    i = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2))
    j = int(np.clip(np.searchsorted(ys, y) - 1, 0, len(ys) - 2))
    u = (x - xs[i]) / (xs[i + 1] - xs[i])
    v = (y - ys[j]) / (ys[j + 1] - ys[j])
    return float((1 - u) * (1 - v) * table[i, j] + u * (1 - v) * table[i + 1, j]
                 + (1 - u) * v * table[i, j + 1] + u * v * table[i + 1, j + 1])


def impact_table(scenario: Scenario, speeds: Sequence[float], preloads: Sequence[float],
                 duration: float = 0.03, workers: Optional[int] = 1) -> ImpactTable:
    """
    Simulate a head impact at every (tip speed, preload) pair and tabulate the figures.

    Parameters
    ----------
    scenario
        Arm, payload, cover, head and linkage (its lock state is kept).
    speeds
        Tip speeds [m/s], increasing, at least two.
    preloads
        Spring compressions [m], increasing, at least two.
    duration
        Simulated time after first contact [s]; the first impact's pulse is what counts.
    workers
        Processes for the batch (1: in this process).

    Returns
    -------
    ImpactTable
        The grid and its figures (``hic36`` and ``peak_force``, speeds along axis 0).

    """
    from safe_linkage.core.impact import simulate_batch

    sp = np.asarray(speeds, dtype=float)
    pl = np.asarray(preloads, dtype=float)
    cases = [scenario.with_overrides({'impact.speed': float(v), 'linkage.preload': float(x),
                                      'impact.duration': duration})
             for v in sp for x in pl]
    results = simulate_batch(cases, workers=workers)
    hic36 = np.array([r.summary.hic36 for r in results]).reshape(len(sp), len(pl))
    force = np.array([r.summary.peak_force_n for r in results]).reshape(len(sp), len(pl))
    return ImpactTable(sp, pl, hic36, force)
