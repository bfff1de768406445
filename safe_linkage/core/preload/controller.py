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
The preload controller's step: its settings, and the setpoint and findings at one instant.

Auto mode keeps the threshold at the rule's (:mod:`safe_linkage.core.preload.rule`) for
the present load, raised to the schedule's setpoint over the motion plan and, for a while
after a measured overload, to what covers it. Manual mode holds what the operator set, and
says where that does not cover the load or the plan.
"""

from dataclasses import dataclass
import math
from typing import List, Optional, Sequence, Tuple

from safe_linkage.core.errors import check_range, ParameterError, SafeLinkageError
from safe_linkage.core.linkage import (linkage_load, LinkageLoad, preload_for_threshold,
                                       TensorMotor, threshold_for_preload)
from safe_linkage.core.preload.findings import ERROR, Finding, OK, summarize, WARN
from safe_linkage.core.preload.payload import PayloadFusion
from safe_linkage.core.preload.rule import PreloadRule, required_preload
from safe_linkage.core.preload.schedule import (plan_schedule, preload_speed, PreloadSchedule,
                                                Readiness, READY_SPEED_FRACTION,
                                                SCHEDULE_GRID, SCHEDULE_SPEED_FRACTION)
from safe_linkage.core.preload.watch import (HeldFinding, JointSample, NO_FINDING,
                                             NO_OVERLOAD, Overload)
from safe_linkage.core.scenario import Linkage, Scenario

__all__ = ['MODES', 'ControllerSettings', 'ControlState', 'ControlStep', 'control_step',
           'check_manual']


MODES = ('auto', 'manual')
"""The controller's modes: follow the loads, or hold what the operator set."""


@dataclass(frozen=True)
class ControllerSettings:
    """
    The preload controller's settings (its ROS parameters), checked on construction.

    Each range is :attr:`RANGES`' (the parameter descriptors take theirs from it). Limits
    that depend on the spring are checked against a linkage by :meth:`checked_for`.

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
    margin: float = 1.2
    min_threshold: float = 0.5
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
        'margin': ('', 1.0, 10.0),
        'min_threshold': ('N·m', 0.0, 1000.0),
        'manual_preload': ('m', 0.0, math.inf),
        'manual_threshold': ('N·m', 0.0, 1000.0),
        'input_timeout': ('s', 0.01, 60.0),
        'lead_time': ('s', 0.0, 10.0),
        'rate': ('Hz', 1.0, 1000.0),
        'flex_tolerance': ('rad', 0.0, 1.0),
    }
    """``{name: (unit, low, high)}``: closed ranges. ``manual_preload``'s upper bound is the
    spring's usable compression, see :meth:`checked_for`."""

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


@dataclass(frozen=True)
class ControlStep:
    """
    What one control step decides.

    Attributes
    ----------
    setpoint
        The preload setpoint, within ``[0, linkage.max_preload]`` [m].
    required_threshold
        The threshold the step asks for [N·m].
    load_nm
        The torque the closed linkage carries now [N·m].
    readiness
        Whether the motor is where the plan needs it; None without a plan or a motor
        position.
    level
        The worst finding: :data:`OK`, :data:`WARN` or :data:`ERROR`.
    message
        Every finding above OK, the worst first, joined by ``'; '``; ``'manual'`` or
        ``'following the loads'`` when there is none.
    findings
        Every finding of the step but the measured samples' (the state's ``check``), so a
        later sample's finding can be reported with them.

    """

    setpoint: float
    required_threshold: float
    load_nm: float
    readiness: Optional[Readiness]
    level: int
    message: str
    findings: Tuple[Finding, ...] = ()


@dataclass(frozen=True)
class ControlState:
    """
    What a control step knows besides the sample: settings, plan, motor, payload, the watch.

    Attributes
    ----------
    settings
        The controller's settings.
    scenario
        The planning scenario (the payload planned for).
    motor
        The tensor motor (its speed limit).
    payload
        The fused payload, whose verdict is one of the findings.
    schedule
        The schedule over the motion plan, None without one.
    motor_position_m
        The motor's preload [m], None when not received.
    overload
        The measured overload the watch holds.
    check
        The last finding on a measured sample the watch holds.
    lag_s
        How far the step runs behind the simulator [s] (nan when not known).

    """

    settings: ControllerSettings
    scenario: Scenario
    motor: TensorMotor
    payload: PayloadFusion
    schedule: Optional[PreloadSchedule] = None
    motor_position_m: Optional[float] = None
    overload: Overload = NO_OVERLOAD
    check: HeldFinding = NO_FINDING
    lag_s: float = math.nan


def control_step(state: ControlState, sample: JointSample) -> ControlStep:
    """
    Return the setpoint, the required threshold and the findings of one control step.

    Auto mode: the preload for the present load, raised to the schedule's setpoint and, for
    a while after a measured overload, to what covers it. Manual mode: what the operator
    set, with a WARN where it does not cover the load or the plan.

    Parameters
    ----------
    state
        Settings, planning scenario, schedule, motor, payload and what the watch holds.
    sample
        The measured sample the step is taken at (its time, base angle and rate).

    Returns
    -------
    ControlStep
        The decision.

    """
    settings, schedule, t = state.settings, state.schedule, sample.t_s
    link = state.scenario.linkage
    manual = settings.mode == 'manual'
    levels = [Finding(state.payload.level, state.payload.message)]
    accel = schedule.accel_at(t) if schedule is not None else None
    present = linkage_load(state.scenario, sample.theta_rad, sample.rate_rad_s, accel or 0.0)
    if manual:
        setpoint, required_threshold = _manual(state, present, levels)
    else:
        setpoint, required_threshold = _auto(state, present, t, levels)
    ready = _readiness(state, setpoint, sample, levels)
    if setpoint > link.max_preload:
        levels.append(Finding(ERROR, f'the loads need x_so = {1e3 * setpoint:.2f} mm, beyond '
                              f'the usable {1e3 * link.max_preload:.2f} mm of the spring: the '
                              'linkage may open in work'))
    if state.lag_s > settings.lead_time:
        levels.append(Finding(WARN, f'control lags {state.lag_s:.3f} s of sim time behind the '
                              f'simulator, more than lead_time {settings.lead_time:g} s'))
    findings = tuple(levels)
    if t < state.check.until_s:
        levels.append(state.check.finding)
    level, message = summarize(levels, 'manual' if manual else 'following the loads')
    return ControlStep(min(max(setpoint, 0.0), link.max_preload), required_threshold,
                       present.torque_nm, ready, level, message, findings)


def _manual(state: ControlState, present: LinkageLoad,
            levels: List[Finding]) -> Tuple[float, float]:
    """Return the manual setpoint [m] and threshold [N·m]; add its findings to ``levels``."""
    settings, link = state.settings, state.scenario.linkage
    threshold = settings.manual_threshold
    if threshold > 0:
        setpoint = preload_for_threshold(link, threshold, present.axial_n)
    else:
        setpoint = settings.manual_preload
        threshold = threshold_for_preload(link, setpoint, present.axial_n)
    levels.append(Finding(*check_manual(threshold, present.torque_nm, settings.margin)))
    if state.schedule is not None:
        peak = state.schedule.peak_required
        if setpoint < peak - 1e-6:
            levels.append(Finding(WARN, f'manual x_so {1e3 * setpoint:.2f} mm below the '
                                  f'{1e3 * peak:.2f} mm the planned motion needs'))
    # A measured overload is reported, not acted on: manual mode holds what it was told
    # (for experiments).
    return setpoint, threshold


def _auto(state: ControlState, present: LinkageLoad, t: float,
          levels: List[Finding]) -> Tuple[float, float]:
    """Return the auto setpoint [m] and required threshold [N·m]; add its findings."""
    rule, schedule = state.settings.rule, state.schedule
    setpoint = required_preload(state.scenario, present, rule)
    required_threshold = rule.threshold(present.torque_nm)
    if schedule is None:
        levels.append(Finding(WARN, 'no motion plan on motion/plan: only the present load '
                              'is covered'))
    else:
        setpoint = max(setpoint, schedule.setpoint_at(t))
    need, until = state.overload
    if t < until:
        # A measured overload raises the preload in auto mode.
        setpoint = max(setpoint, preload_for_threshold(state.scenario.linkage, need,
                                                       present.axial_n))
        required_threshold = max(required_threshold, need)
    return setpoint, required_threshold


def _readiness(state: ControlState, setpoint: float, sample: JointSample,
               levels: List[Finding]) -> Optional[Readiness]:
    """Return whether the motor is where the plan (or the operator) needs it; add findings."""
    position, link, motor = state.motor_position_m, state.scenario.linkage, state.motor
    if position is None:
        return None
    if state.settings.mode == 'manual':
        # Manual: ready once the motor holds the operator's x_so (whether that covers the
        # load is the WARN above, not the interlock's call).
        gap = min(setpoint, link.max_preload) - position
        return Readiness(OK if gap <= 1e-6 else WARN, (
            f'manual: x_so {1e3 * position:.2f} mm' if gap <= 1e-6 else
            f'waiting: the motor moves to the manual x_so {1e3 * setpoint:.2f} mm'),
            setpoint, max(gap, 0.0) / preload_speed(motor), 0.0)
    if state.schedule is None:
        return None
    ready = state.schedule.readiness(sample.t_s, position, link.max_preload,
                                     preload_speed(motor, READY_SPEED_FRACTION))
    if ready.level == ERROR:
        levels.append(Finding(ERROR, ready.message))
    elif ready.level == WARN and sample.rate_rad_s != 0.0:
        # The arm moves while the motor cannot be in time (interlock off, or no arm_sim
        # that waits): the motor cannot serve this motion.
        levels.append(Finding(ERROR, 'the motion is under way but the motor cannot serve it: '
                              + ready.message.replace('waiting: ', '')))
    return ready


def check_manual(held_threshold: float, load_nm: float, margin: float) -> Tuple[int, str]:
    """
    Return ``(level, message)`` for a manually held threshold [N·m] against a load [N·m].

    WARN when the threshold is below ``margin`` times the load: the linkage may open in work.
    """
    need = margin * abs(load_nm)
    if held_threshold < need:
        return WARN, (f'manual threshold {held_threshold:.3f} N·m below margin x load = '
                      f'{margin:g} x {abs(load_nm):.3f} N·m = {need:.3f} N·m')
    return OK, 'manual'
