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

"""The preload controller's settings: each parameter's default, unit, range and text, once."""

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from safe_linkage.core.errors import check_range, ParameterError, SafeLinkageError
from safe_linkage.core.linkage import TensorMotor, threshold_for_preload
from safe_linkage.core.preload.rule import PreloadRule
from safe_linkage.core.preload.schedule import (plan_schedule, preload_speed, PreloadSchedule,
                                                SCHEDULE_GRID, SCHEDULE_SPEED_FRACTION)
from safe_linkage.core.scenario import Linkage, Scenario

__all__ = ['MODES', 'ControllerSettings']


MODES = ('auto', 'manual')
"""The controller's modes: follow the loads, or hold what the operator set."""


@dataclass(frozen=True)
class ControllerSettings:
    """
    The preload controller's settings (its ROS parameters), checked on construction.

    Each field's default is written here once, its range in :attr:`RANGES` and what it is
    in :attr:`DESCRIPTIONS`: the node declares its parameters from them (the rule's two
    take theirs from :class:`PreloadRule`). Limits that depend on the spring are checked
    against a linkage by :meth:`checked_for`.

    Parameters
    ----------
    payload_mass
        Payload at the distal tip, as declared [kg].
    payload_tolerance
        Largest difference between payload sources that still agrees [kg].
    margin
        Required threshold over the load [-].
    min_threshold
        Floor of the required threshold [N·m].
    mode
        ``'auto'`` follows the loads; ``'manual'`` holds ``manual_threshold`` if it is above
        0, else ``manual_preload``.
    manual_preload
        x_so held in manual mode [m].
    manual_threshold
        Threshold held in manual mode [N·m] (0: use ``manual_preload``).
    input_timeout
        Age of joint_states (wall clock) past which it is stale [s].
    lead_time
        How much earlier than the motor needs the preload is raised [s, sim time].
    rate
        Control rate in simulated time [Hz].
    flex_tolerance
        How far the linkage rotation may pass the structural flex out of contact before
        the linkage counts as open [rad].

    Raises
    ------
    ParameterError
        For a value outside its range, naming it, its unit, the value and the range.
    SafeLinkageError
        For an unknown mode.

    """

    payload_mass: float = 0.0
    payload_tolerance: float = 0.2
    margin: float = PreloadRule.margin
    min_threshold: float = PreloadRule.min_threshold
    mode: str = 'auto'
    manual_preload: float = 0.0
    manual_threshold: float = 0.0
    input_timeout: float = 0.5
    lead_time: float = 0.3
    rate: float = 50.0
    flex_tolerance: float = 1e-4

    RANGES = {
        'payload_mass': ('kg', 0.0, 1000.0),
        'payload_tolerance': ('kg', 0.0, 1000.0),
        **PreloadRule.RANGES,
        'manual_preload': ('m', 0.0, math.inf),
        'manual_threshold': ('N·m', 0.0, 1000.0),
        'input_timeout': ('s', 0.01, 60.0),
        'lead_time': ('s', 0.0, 10.0),
        'rate': ('Hz', 1.0, 1000.0),
        'flex_tolerance': ('rad', 0.0, 1.0),
    }
    """``{name: (unit, low, high)}``: closed ranges. ``manual_preload``'s upper bound is the
    spring's usable compression, see :meth:`checked_for`."""

    DESCRIPTIONS = {
        'payload_mass': 'payload at the distal tip, as declared (the one payload parameter; '
                        'arm.payload at start-up is an alias)',
        'payload_tolerance': 'largest difference between payload sources (payload_mass, '
                             'arm/payload, the estimate) that still agrees; beyond it WARN '
                             'and plan for the largest',
        'margin': 'required threshold over the load',
        'min_threshold': 'floor of the required threshold',
        'mode': "'auto' follows the loads; 'manual' holds manual_threshold if it is above 0, "
                'else manual_preload',
        'manual_preload': 'x_so held in manual mode',
        'manual_threshold': 'threshold held in manual mode (0: use manual_preload)',
        'input_timeout': 'joint_states older than this (wall clock) is stale: the setpoint is '
                         'held and /diagnostics reports ERROR',
        'lead_time': 'how much earlier than the motor needs the preload is raised (sim time)',
        'rate': 'control rate, in simulated time (joint_states stamps)',
        'flex_tolerance': 'how far the linkage rotation may pass the structural flex '
                          'threshold / k out of contact before the linkage counts as open',
    }
    """``{name: what it is}``, as the parameter descriptions say it (the unit apart)."""

    READ_ONLY = frozenset({'rate'})
    """The settings that can only be set at start-up."""

    def __post_init__(self) -> None:
        PreloadRule(self.margin, self.min_threshold)   # its checks first, with its messages
        if self.mode not in MODES:
            raise SafeLinkageError(f"mode = {self.mode!r} is invalid; valid: 'auto' or 'manual'")
        for name, (unit, low, high) in self.RANGES.items():
            object.__setattr__(self, name, check_range(name, unit, getattr(self, name), low,
                                                       high))

    @property
    def rule(self) -> PreloadRule:
        """Return the rule these settings give (margin and floor)."""
        return PreloadRule(self.margin, self.min_threshold)

    def checked_for(self, linkage: Linkage) -> 'ControllerSettings':
        """
        Return these settings after checking the manual values against a linkage's spring.

        Raises
        ------
        ParameterError
            When ``manual_preload`` exceeds ``linkage.max_preload``, or ``manual_threshold``
            the threshold at it (equations (1)-(2)).

        """
        if self.manual_preload > linkage.max_preload:
            raise ParameterError('manual_preload', 'm', self.manual_preload,
                                 f'[0, {linkage.max_preload:g}]',
                                 'the usable compression of the spring, linkage.max_preload')
        top = threshold_for_preload(linkage, linkage.max_preload)
        if self.manual_threshold > top:
            raise ParameterError('manual_threshold', 'N·m', self.manual_threshold,
                                 f'[0, {top:.4g}]', 'r K_s linkage.max_preload')
        return self

    def schedule(self, scenario: Scenario, points: Sequence[tuple], motor: TensorMotor,
                 stamp: float = 0.0) -> Optional['PreloadSchedule']:
        """
        Return the controller's schedule over a plan's points, or None for an empty plan.

        :func:`plan_schedule` with these settings' rule and lead, on a grid of
        :data:`SCHEDULE_GRID`, for a motor at :data:`SCHEDULE_SPEED_FRACTION` of the tensor
        motor's preload speed limit.

        Parameters
        ----------
        scenario
            The planning scenario (the payload planned for).
        points
            ``(t, theta, theta', theta'')`` of the plan [s, rad, rad/s, rad/s²].
        motor
            The tensor motor.
        stamp
            The plan's stamp [s].

        Returns
        -------
        PreloadSchedule or None
            The schedule.

        """
        return plan_schedule(scenario, self.rule, points,
                             preload_speed(motor, SCHEDULE_SPEED_FRACTION), self.lead_time,
                             SCHEDULE_GRID, stamp)
