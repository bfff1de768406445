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
The preload controller without ROS: the :class:`Controller`, and its step at one instant.

A :class:`Controller` holds what the controller knows between messages (the estimator, the
watch, the payload fusion with its latch, the schedule); a node forwards each message to it
and publishes what it returns. Its step (:func:`control_step`) is a plain function of a
:class:`ControlState` and the sample.

Auto mode keeps the threshold at the rule's (:mod:`safe_linkage.core.preload.rule`) for
the present load, raised to the schedule's setpoint over the motion plan and, for a while
after a measured overload, to what covers it. Manual mode holds what the operator set, and
says where that does not cover the load or the plan.
"""

from dataclasses import dataclass
import math
from typing import Callable, List, Mapping, Optional, Sequence, Tuple

from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.levels import ERROR, OK, WARN
from safe_linkage.core.linkage import (linkage_load, LinkageLoad, preload_for_threshold,
                                       TensorMotor, threshold_for_preload)
from safe_linkage.core.preload.findings import Finding, summarize
from safe_linkage.core.preload.payload import (fuse_payload, PayloadEstimator, PayloadFusion,
                                               plan_payload)
from safe_linkage.core.preload.rule import required_preload
from safe_linkage.core.preload.schedule import (preload_speed, PreloadSchedule, Readiness,
                                                READY_SPEED_FRACTION)
from safe_linkage.core.preload.settings import ControllerSettings
from safe_linkage.core.preload.watch import (estimation_accel, HeldFinding, JointSample,
                                             LinkageWatch, NO_FINDING, NO_OVERLOAD, Overload,
                                             WatchLimits)
from safe_linkage.core.scenario import Scenario

__all__ = ['Controller', 'ControlState', 'ControlStep', 'control_step', 'check_manual']


@dataclass(frozen=True)
class ControlStep:
    """
    What one control step decides.

    Attributes
    ----------
    setpoint_m
        The preload setpoint, within ``[0, linkage.max_preload]`` [m].
    required_threshold_nm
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

    setpoint_m: float
    required_threshold_nm: float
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
    levels.append(check_manual(threshold, present.torque_nm, settings.margin))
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


def check_manual(held_threshold: float, load_nm: float, margin: float) -> Finding:
    """
    Return the finding on a manually held threshold [N·m] against a load [N·m].

    WARN when the threshold is below ``margin`` times the load: the linkage may open in work.
    """
    need = margin * abs(load_nm)
    if held_threshold < need:
        return Finding(WARN, f'manual threshold {held_threshold:.3f} N·m below margin x load '
                       f'= {margin:g} x {abs(load_nm):.3f} N·m = {need:.3f} N·m')
    return Finding(OK, 'manual')


ReplanCallback = Callable[[Scenario], None]
"""Called with the new planning scenario each time the controller replans."""


class Controller:
    """
    The preload controller without ROS: what it holds between messages, and its answers.

    It holds the payload estimator, the linkage watch, the payload fusion with its latch on
    the last settled estimate, and the schedule over the motion plan. A node forwards every
    message to it (:meth:`take_sample`, :meth:`take_plan`, :meth:`take_payload`, ...) and
    publishes what :meth:`step` and :meth:`take_sample` return.

    Parameters
    ----------
    scenario
        The scenario as declared (its payload is not the one planned for: see
        :attr:`fusion`).
    settings
        The controller's settings.
    on_replan
        Called with the planning scenario at construction and each time it is rebuilt
        (e.g. to recompute the impact prediction for it).

    Attributes
    ----------
    planning
        The scenario planned for: the declared one with the fused payload.
    fusion
        The payload planned for and what every source said.
    estimate
        The estimator's last estimate (at the last control step).
    schedule
        The schedule over the motion plan, None without one.
    last_step
        The last control step's decision, None before the first.

    """

    def __init__(self, scenario: Scenario, settings: ControllerSettings,
                 on_replan: Optional[ReplanCallback] = None) -> None:
        self.scenario = scenario
        self.settings = settings
        self._on_replan = on_replan
        self.estimator = PayloadEstimator(scenario)
        self.estimate = self.estimator.estimate()
        self.watch = LinkageWatch()
        self.latched_payload_kg: Optional[float] = None
        # The last estimate that settled [kg]: planned for until a new one settles, so that
        # a window whose spread grows (samples near a contact) does not drop the plan back
        # to a declared payload the estimate has shown wrong.
        self.settled_kg: Optional[float] = None
        self.fusion = fuse_payload(settings.payload_mass, None, None,
                                   settings.payload_tolerance)
        self.plan_points: List[tuple] = []
        self.plan_stamp = math.nan
        self.schedule: Optional[PreloadSchedule] = None
        self.locked = scenario.linkage.locked
        self.motor_position_m: Optional[float] = None
        self.threshold_nm: Optional[float] = None
        self.last_step: Optional[ControlStep] = None
        self._replan()

    # -- configuration ------------------------------------------------------------------

    def planning_for(self, overrides: Mapping[str, object], payload_kg: float) -> Scenario:
        """Return the declared scenario with ``overrides`` and a payload [kg] in place."""
        return self.scenario.with_overrides({**overrides, 'arm.payload': payload_kg})

    def configure(self, settings: ControllerSettings,
                  scenario: Optional[Scenario] = None) -> None:
        """
        Take new settings and, where given, a new declared scenario; then replan.

        A new scenario is a new arm: the estimator starts again and the settled estimate
        is forgotten.
        """
        self.settings = settings
        if scenario is not None:
            self.scenario = scenario
            self.estimator = PayloadEstimator(scenario)
            self.settled_kg = None
        self._fuse()
        self._replan()

    # -- inputs -------------------------------------------------------------------------

    def take_plan(self, points: Sequence[tuple], stamp: float) -> None:
        """Take a motion plan: ``(t, theta, theta', theta'')`` points and its stamp [s]."""
        self.plan_points = list(points)
        self.plan_stamp = float(stamp)
        self._build_schedule()

    def take_payload(self, payload_kg: float) -> None:
        """Take the simulator's latched ``arm/payload`` [kg]; replan if the plan changes."""
        self.latched_payload_kg = float(payload_kg)
        if self._fuse():
            self._replan()

    def take_locked(self, locked: bool) -> None:
        """Take whether the linkage is locked (a locked linkage is not watched)."""
        self.locked = bool(locked)

    def take_motor_position(self, preload_m: float) -> None:
        """Take the tensor motor's preload [m]."""
        self.motor_position_m = float(preload_m)

    def take_threshold(self, threshold_nm: float) -> None:
        """Take the linkage's threshold [N·m]."""
        self.threshold_nm = float(threshold_nm)

    def take_sample(self, sample: JointSample) -> Optional[Finding]:
        """
        Check one measured sample and feed the estimate; return what to report now, or None.

        The watch's finding on the sample, when above OK, is reported at once beside what
        the last control step found (the watch's held finding in place of the one that step
        saw): a sample's finding does not hide the others until the next step.
        """
        if self.locked:
            return None
        limits = WatchLimits(self.settings.margin, self.scenario.linkage.structural_stiffness,
                             self.settings.flex_tolerance)
        check = self.watch.examine(sample, self.threshold_nm, self.schedule, limits)
        accel = estimation_accel(sample, self.threshold_nm, self.schedule, limits)
        if accel is not None:
            self.estimator.add(sample.theta_rad, sample.rate_rad_s, accel, sample.beta_rad,
                               sample.effort_nm)
        if check is None:
            return None
        others = self.last_step.findings if self.last_step is not None else ()
        return summarize((*others, self.watch.check.finding), check.message)

    def step(self, sample: JointSample, lag_s: float = math.nan) -> ControlStep:
        """
        Take one control step at a sample: the estimate, the payload planned for, the step.

        Parameters
        ----------
        sample
            The measured sample (its time, base angle and rate).
        lag_s
            How far the step runs behind the simulator [s] (nan when not known).

        Returns
        -------
        ControlStep
            The setpoint, the required threshold and every finding.

        """
        self.estimate = self.estimator.estimate()
        if self._fuse():
            self._replan()
        state = ControlState(self.settings, self.planning, self.motor, self.fusion,
                             self.schedule, self.motor_position_m, self.watch.overload,
                             self.watch.check, lag_s)
        self.last_step = control_step(state, sample)
        return self.last_step

    # -- the payload latch and the plan ---------------------------------------------------

    def _fuse(self) -> bool:
        """Fuse the payload sources; return whether the planned payload changed."""
        est = self.estimate
        if est.settled:
            self.settled_kg = est.mass_kg
        fusion = fuse_payload(self.settings.payload_mass, self.latched_payload_kg,
                              self.settled_kg, self.settings.payload_tolerance)
        fusion = plan_payload(fusion, self.fusion.planned_kg)
        changed = abs(fusion.planned_kg - self.fusion.planned_kg) > 1e-12
        self.fusion = fusion
        return changed

    def _replan(self) -> None:
        """Rebuild the planning scenario, the motor and the schedule; tell ``on_replan``."""
        self.planning = self.planning_for({}, self.fusion.planned_kg)
        self.motor = TensorMotor(self.planning.motor, self.planning.linkage.max_preload)
        self.dynamics = ArmDynamics(self.planning)
        self._build_schedule()
        if self._on_replan is not None:
            self._on_replan(self.planning)

    def _build_schedule(self) -> None:
        self.schedule = self.settings.schedule(self.planning, self.plan_points, self.motor,
                                               self.plan_stamp)
