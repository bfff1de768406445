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
``preload_controller``: keeps the linkage's threshold just above the payload and inertial loads.

The rule and every check are the core's (:mod:`safe_linkage.core.preload`): required
threshold = ``margin`` times the torque the closed linkage carries (never below
``min_threshold``), plus the axial pull, converted to x_so with equations (1)-(2). The
controller schedules the preload over ``motion/plan`` so the speed-limited tensor motor is
there before the load is, and plans for the largest payload its sources give (``payload_mass``,
the latched ``arm/payload``, and its own least-squares estimate from the measured linkage
torque). It checks itself on every sample it receives: out of contact a closed linkage
carries less than threshold / margin and flexes no more than the structural spring allows.
It publishes whether the preload is in place for the planned motion on
``preload_controller/ready`` (latched), which ``arm_sim`` waits for before an approach.

With a body region (``pfl_region``), it publishes the ISO/TS 15066 permissible speed of the
motion ahead, by the energy model and by the simulated contact at its present preload
(:mod:`safe_linkage.studies.permissible`), and goes WARN on /diagnostics when the planned
impact speed (``impact.speed``) exceeds either. It never changes the motion for it.

The control step runs on the simulation clock: once per ``1 / rate`` of joint_states stamps.
"""

import math
import sys
import threading
import time
from typing import List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from safe_linkage import names
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.linkage import TensorMotor
from safe_linkage.core.pfl_measured import measured_region
from safe_linkage.core.preload import (control_step, ControllerSettings, ControlStep, ERROR,
                                       fuse_payload, ImpactTable, LinkageWatch, OK,
                                       PayloadEstimator, plan_payload, prediction_tables,
                                       Readiness, summarize, WARN)
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.params import (declare_float, declare_pfl, declare_scenario, describe,
                                       PFL_PARAMETERS, pfl_values, scenario_overrides,
                                       start_up_override, values_of)
from safe_linkage.nodes.runner import events_executor, run_node, shutting_down_ok
from safe_linkage.studies.permissible import PermissibleSpeed, PermissibleSpeedWatch
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from trajectory_msgs.msg import JointTrajectory

__all__ = ['PreloadController', 'main']

_SETTINGS = ('payload_mass', 'payload_tolerance', 'margin', 'min_threshold', 'mode',
             'manual_preload', 'manual_threshold', 'input_timeout', 'lead_time', 'rate',
             'flex_tolerance')
"""The parameters that are :class:`ControllerSettings`' fields."""

_LATEST = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
_LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR'}


def _declare(node: Node, name: str, default: float, description: str,
             read_only: bool = False) -> float:
    """Declare a float parameter with the unit and range of its settings field."""
    unit, low, high = ControllerSettings.RANGES[name]
    return declare_float(node, name, default, description, unit, low, high,
                         read_only=read_only)


class PreloadController(Node):
    """Sets the tensor motor so the threshold sits just above the loads."""

    def __init__(self, **kwargs) -> None:
        super().__init__(names.PRELOAD_CONTROLLER, **kwargs)
        # One payload parameter: payload_mass. arm.payload is not declared; given at start-up
        # it is the same quantity and must agree.
        self.scenario = declare_scenario(self, skip=('arm.payload',))
        given = start_up_override(self, 'arm.payload')
        default = self.scenario.arm.payload if given is None else float(given.value)
        link = self.scenario.linkage
        payload = _declare(self, 'payload_mass', default,
                           'payload at the distal tip, as declared (the one payload '
                           'parameter; arm.payload at start-up is an alias)')
        if given is not None and abs(float(given.value) - payload) > 1e-12:
            raise SafeLinkageError(
                f'arm.payload = {given.value!r} kg disagrees with payload_mass = {payload!r} '
                'kg; preload_controller has one payload parameter: set payload_mass')
        _declare(self, 'payload_tolerance', 0.2,
                 'largest difference between payload sources (payload_mass, arm/payload, '
                 'the estimate) that still agrees; beyond it WARN and plan for the largest')
        _declare(self, 'margin', 1.2, 'required threshold over the load')
        _declare(self, 'min_threshold', 0.5, 'floor of the required threshold')
        self.declare_parameter('mode', 'auto', describe(
            "'auto' follows the loads; 'manual' holds manual_threshold if it is above 0, "
            'else manual_preload', kind=str, constraints="'auto' or 'manual'"))
        declare_float(self, 'manual_preload', link.preload, 'x_so held in manual mode', 'm',
                      0.0, link.spring_free_length, constraints='at most linkage.max_preload')
        _declare(self, 'manual_threshold', 0.0,
                 'threshold held in manual mode (0: use manual_preload)')
        _declare(self, 'input_timeout', 0.5,
                 'joint_states older than this (wall clock) is stale: the setpoint is held '
                 'and /diagnostics reports ERROR')
        _declare(self, 'lead_time', 0.3,
                 'how much earlier than the motor needs the preload is raised (sim time)')
        _declare(self, 'rate', 50.0, 'control rate, in simulated time (joint_states stamps)',
                 read_only=True)
        _declare(self, 'flex_tolerance', 1e-4,
                 'how far the linkage rotation may pass the structural flex threshold / k out '
                 'of contact before the linkage counts as open')
        declare_pfl(self, 'body region whose ISO/TS 15066 permissible speed is published '
                    'and checked against the planned impact speed (WARN above it); empty: '
                    'none', 'empty or a region of pfl_limits')
        self._pfl_watch = self._pfl_watch_for()
        self._pfl: Optional[PermissibleSpeed] = None
        self._pfl_sent = None
        # Declared values are within the descriptors' ranges, which are the settings'; the
        # limits from the spring are checked at a change (manual mode reports at run time
        # what the spring cannot hold).
        self.settings = self._settings()
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.pub_setpoint = self.create_publisher(Float64, topics.MOTOR_SETPOINT,
                                                  topics.COMMAND_QOS)
        self.pub_required = self.create_publisher(Float64, topics.REQUIRED_THRESHOLD,
                                                  topics.COMMAND_QOS)
        self.pub_hic = self.create_publisher(Float64, topics.PREDICTED_HIC36, topics.COMMAND_QOS)
        self.pub_force = self.create_publisher(Float64, topics.PREDICTED_PEAK_FORCE,
                                               topics.COMMAND_QOS)
        self.pub_estimate = self.create_publisher(Float64, topics.ESTIMATED_PAYLOAD,
                                                  topics.STATE_QOS)
        self.pub_permissible = self.create_publisher(Float64, topics.PERMISSIBLE_SPEED,
                                                     topics.STATE_QOS)
        self.pub_permissible_energy = self.create_publisher(
            Float64, topics.PERMISSIBLE_SPEED_ENERGY_MODEL, topics.STATE_QOS)
        self.pub_ready = self.create_publisher(DiagnosticStatus, topics.CONTROLLER_READY,
                                               topics.STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                              topics.COMMAND_QOS)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, _LATEST)
        self.create_subscription(JointTrajectory, topics.MOTION_PLAN, self._on_plan,
                                 topics.STATE_QOS)
        self.create_subscription(Bool, topics.LINKAGE_LOCKED, self._on_locked, topics.STATE_QOS)
        self.create_subscription(Float64, topics.MOTOR_POSITION, self._on_motor, _LATEST)
        self.create_subscription(Float64, topics.LINKAGE_THRESHOLD, self._on_threshold,
                                 _LATEST)
        self.create_subscription(Float64, topics.ARM_PAYLOAD, self._on_payload,
                                 topics.STATE_QOS)

        self._joints: Optional[JointState] = None
        self._joints_wall = None
        self._plan_points: List[tuple] = []
        self._plan_stamp = math.nan
        self._schedule = None
        self._locked = self.scenario.linkage.locked
        self._motor_position = None
        self._threshold = None
        self._latched_payload = None
        self._estimator = PayloadEstimator(self.scenario)
        self._estimate = self._estimator.estimate()
        # The last estimate that settled [kg]: planned for until a new one settles, so that
        # a window whose spread grows (samples near a contact) does not drop the plan back
        # to a declared payload the estimate has shown wrong.
        self._settled_kg: Optional[float] = None
        self._fusion = fuse_payload(payload, None, None, 0.2)
        self._next_control = -math.inf
        # Control steps taken and the joint_states stamps of the first and the last [s]: the
        # closing line says them, so the rate can be checked on stamps (simulated time).
        self.steps = 0
        self._step_stamps = (math.nan, math.nan)
        self._watch = LinkageWatch()
        self._step: Optional[ControlStep] = None
        self._last_t = -math.inf
        self._lag = math.nan
        self._load = math.nan
        self._ready: Optional[Readiness] = None
        self._ready_sent = None
        self.setpoint: Optional[float] = None
        self.required_threshold = None
        self.state = ('waiting for joint_states', WARN)
        self._sent_level = None
        self._table_lock = threading.Lock()
        self._tables = {}
        self._table_version = 0
        self._rebuild()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = self.create_timer(1.0 / self.settings.rate, self._tick, clock=steady)
        self.diag_timer = self.create_timer(1.0, self._diag_tick, clock=steady)

    # -- configuration ------------------------------------------------------------------

    def _planning_scenario(self, changes: dict = None, payload: float = None):
        changes = changes or {}
        overrides = dict(scenario_overrides([Parameter(k, value=v)
                                             for k, v in changes.items()]))
        if payload is None:
            payload = self._fusion.planned_kg if hasattr(self, '_fusion') else \
                changes.get('payload_mass', self.get_parameter('payload_mass').value)
        overrides['arm.payload'] = payload
        return self.scenario.with_overrides(overrides)

    def _settings(self, changes: dict = None) -> ControllerSettings:
        """Return the settings of the parameters, with ``changes`` in place of theirs."""
        changes = changes or {}
        return ControllerSettings(**{name: changes.get(name, self.get_parameter(name).value)
                                     for name in _SETTINGS})

    def _pfl_watch_for(self, changes: dict = None) -> Optional[PermissibleSpeedWatch]:
        """Return the permissible-speed watch of the pfl_* parameters (None: no region)."""
        get = pfl_values(self, changes)
        if not get['region']:
            return None
        return PermissibleSpeedWatch(measured_region(get['limits'], get['region'],
                                                     get['area'], PFL_PARAMETERS))

    def _validate(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = values_of(parameters)
        try:
            if set(PFL_PARAMETERS.values()) & set(changes):
                self._pfl_watch_for(changes)
            if 'arm.payload' in changes:
                raise SafeLinkageError('arm.payload is not a preload_controller parameter: '
                                       'set payload_mass [kg]')
            scenario = self._planning_scenario(
                changes, changes.get('payload_mass', self.get_parameter('payload_mass').value))
            self._settings(changes).checked_for(scenario.linkage)
        except (SafeLinkageError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: List[Parameter]) -> None:
        if set(PFL_PARAMETERS.values()) & set(values_of(parameters)):
            if self._pfl_watch is not None:
                self._pfl_watch.close()
            self._pfl_watch, self._pfl, self._pfl_sent = self._pfl_watch_for(), None, None
        self.settings = self._settings()
        overrides = scenario_overrides(parameters)
        if overrides:
            self.scenario = self.scenario.with_overrides(overrides)
            self._estimator = PayloadEstimator(self.scenario)
            self._settled_kg = None
        self._fuse()
        self._rebuild()

    def _fuse(self) -> bool:
        """Fuse the payload sources; return whether the planned payload changed."""
        est = self._estimate
        if est.settled:
            self._settled_kg = est.mass_kg
        fusion = fuse_payload(self.settings.payload_mass, self._latched_payload,
                              self._settled_kg, self.settings.payload_tolerance)
        fusion = plan_payload(fusion, self._fusion.planned_kg)
        changed = abs(fusion.planned_kg - self._fusion.planned_kg) > 1e-12
        self._fusion = fusion
        return changed

    def _rebuild(self) -> None:
        """Recompute the planning scenario, the schedule and (in the background) the tables."""
        self.planning = self._planning_scenario()
        self.rule = self.settings.rule
        self.motor = TensorMotor(self.planning.motor, self.planning.linkage.max_preload)
        self._dyn = ArmDynamics(self.planning)
        self._build_schedule()
        self._table_version += 1
        version = self._table_version
        scenario = self.planning
        thread = threading.Thread(target=self._compute_tables, args=(scenario, version),
                                  daemon=True)
        thread.start()

    def _compute_tables(self, scenario, version: int) -> None:
        try:
            tables = prediction_tables(scenario)
        except SafeLinkageError as exc:
            self.get_logger().warn(f'no impact prediction: {exc}')
            return
        with self._table_lock:
            if version == self._table_version:
                self._tables = tables

    # -- inputs -------------------------------------------------------------------------

    def _on_joints(self, msg: JointState) -> None:
        # SIGINT or SIGTERM shut the context down while the control step published; spin
        # ends right after.
        with shutting_down_ok(self):
            self._take_joints(msg)

    def _take_joints(self, msg: JointState) -> None:
        t = convert.seconds(msg.header.stamp)
        if t < self._last_t:
            return   # an older sample than one already used (best effort reorders nothing)
        self._last_t = t
        self._joints = msg
        self._joints_wall = time.monotonic()
        self._examine(msg, t)
        if t >= self._next_control:
            period = 1.0 / self.settings.rate
            self._next_control = max(self._next_control + period, t) \
                if t - self._next_control < period else t + period
            self._control()

    def _on_plan(self, msg: JointTrajectory) -> None:
        self._plan_points = convert.plan_points(msg)
        self._plan_stamp = convert.seconds(msg.header.stamp)
        self._build_schedule()
        self._ready_sent = None   # answer for the new plan at the next step

    def _on_locked(self, msg: Bool) -> None:
        self._locked = bool(msg.data)

    def _on_motor(self, msg: Float64) -> None:
        self._motor_position = msg.data

    def _on_threshold(self, msg: Float64) -> None:
        self._threshold = msg.data

    def _on_payload(self, msg: Float64) -> None:
        self._latched_payload = float(msg.data)
        if self._fuse():
            self._rebuild()

    def _build_schedule(self) -> None:
        self._schedule = self.settings.schedule(self.planning, self._plan_points, self.motor,
                                                self._plan_stamp)

    # -- the checks on every sample -------------------------------------------------------

    def _examine(self, msg: JointState, t: float) -> None:
        """Check the linkage and feed the estimator with one measured sample."""
        if len(msg.position) < 2 or len(msg.effort) < 2 or self._locked:
            return
        check = self._watch.examine(t, msg.position[0], msg.velocity[0], msg.position[1],
                                    msg.effort[1], self._threshold, self._schedule,
                                    self.rule.margin,
                                    self.scenario.linkage.structural_stiffness,
                                    self.settings.flex_tolerance, self._estimator)
        if check is not None:
            # Reported at once, beside what the last control step found (the watch's held
            # finding in place of the one that step saw): a sample's finding does not hide
            # the others until the next step.
            others = self._step.findings if self._step is not None else ()
            level, message = summarize((*others, self._watch.check[:2]), check.message)
            self._set_state(message, level)

    # -- the loop -----------------------------------------------------------------------

    def _tick(self) -> None:
        with shutting_down_ok(self):
            self._watch_input()

    def _diag_tick(self) -> None:
        with shutting_down_ok(self):
            self._publish_diagnostics()
            self._publish_ready(force=True)

    def _watch_input(self) -> None:
        """Wall clock: stale joint_states hold the last setpoint and report ERROR."""
        now = time.monotonic()
        timeout = self.settings.input_timeout
        if self._joints is not None and now - self._joints_wall <= timeout:
            return
        age = math.inf if self._joints is None else now - self._joints_wall
        if self.setpoint is not None:
            self.pub_setpoint.publish(Float64(data=float(self.setpoint)))
        self._set_state(f'joint_states stale ({age:.2f} s > input_timeout {timeout:g} s): '
                        'holding the last setpoint', ERROR if self._joints is not None
                        else WARN)

    def _control(self) -> None:
        joints = self._joints
        t = convert.seconds(joints.header.stamp)
        if self.get_parameter('use_sim_time').value:
            self._lag = max(self.get_clock().now().nanoseconds * 1e-9 - t, 0.0)
        est = self._estimator.estimate()
        self._estimate = est
        if math.isfinite(est.mass_kg):
            self.pub_estimate.publish(Float64(data=float(est.mass_kg)))
        if self._fuse():
            self._rebuild()
        self.steps += 1
        self._step_stamps = (t if self.steps == 1 else self._step_stamps[0], t)
        step = control_step(self.settings, self.planning, self._schedule, t,
                            joints.position[0], joints.velocity[0], self._motor_position,
                            self.motor, self._fusion, self._watch.overload,
                            self._watch.check, self._lag)
        self._step = step
        self._load = step.load_nm
        self.required_threshold = step.required_threshold
        self.setpoint = step.setpoint
        self.pub_setpoint.publish(Float64(data=float(self.setpoint)))
        self.pub_required.publish(Float64(data=float(self.required_threshold)))
        self._publish_prediction(joints)
        self._publish_permissible()
        self._ready = step.readiness
        self._publish_ready()
        self._set_state(step.message, step.level)

    def _set_state(self, message: str, level: int) -> None:
        self.state = (message, level)
        if self._reported_state()[1] != self._sent_level:
            self._publish_diagnostics()   # at once on a change of level

    def _reported_state(self):
        """Return the state with the planned speed's ISO/TS 15066 verdict: (message, level)."""
        message, level = self.state
        if self._pfl is None:
            return message, level
        exceeded, text = self._pfl.exceeded_by(self.planning.impact.speed)
        if not exceeded:
            return message, level   # the speeds are in the status's values
        # The findings above OK, the worst first.
        joined = f'{message}; {text}' if level >= WARN else f'{text}; {message}'
        return joined, max(level, WARN)

    def _publish_permissible(self) -> None:
        """With a pfl_region: publish the permissible speed at the present preload."""
        watch = self._pfl_watch
        if watch is None:
            return
        preload = self._motor_position if self._motor_position is not None else self.setpoint
        self._pfl = watch.update(self.planning, bool(self._locked), float(preload))
        energy, simulated = self._pfl.energy_model_mps, self._pfl.simulated_mps
        sent = (repr(energy), repr(simulated))
        if sent == self._pfl_sent:
            return
        self._pfl_sent = sent
        self.pub_permissible_energy.publish(Float64(data=float(energy)))
        if math.isfinite(simulated):
            self.pub_permissible.publish(Float64(data=float(simulated)))

    def _publish_ready(self, force: bool = False) -> None:
        ready = self._ready
        if ready is None:
            return
        key = (ready.level, self._plan_stamp)
        if not force and key == self._ready_sent:
            return
        self._ready_sent = key
        self.pub_ready.publish(convert.status(
            'preload_controller/ready', ready.level, ready.message,
            {'plan_stamp': float(self._plan_stamp), 'required_preload_m': ready.required_m,
             'time_needed_s': ready.time_needed_s, 'time_left_s': ready.time_left_s,
             'motor_position_m': float(self._motor_position)}))

    def _publish_prediction(self, joints: JointState) -> None:
        with self._table_lock:
            table: Optional[ImpactTable] = self._tables.get(self._locked)
        if table is None:
            return
        y = tuple(joints.position[:3]) + tuple(joints.velocity[:3])
        speed = math.hypot(*self._dyn.tip_velocity(y))
        preload = self._motor_position if self._motor_position is not None else self.setpoint
        hic36, force = table.predict(speed, preload)
        self.pub_hic.publish(Float64(data=float(hic36)))
        self.pub_force.publish(Float64(data=float(force)))

    def _publish_diagnostics(self) -> None:
        message, level = self._reported_state()
        self._sent_level = level
        nan = float('nan')
        age = math.inf if self._joints_wall is None else time.monotonic() - self._joints_wall
        est = self._estimate
        sources = self._fusion.sources
        values = {'mode': self.settings.mode,
                  'required_threshold_nm': float(self.required_threshold)
                  if self.required_threshold is not None else nan,
                  'actual_threshold_nm': float(self._threshold)
                  if self._threshold is not None else nan,
                  'load_nm': float(self._load),
                  'margin': float(self.rule.margin),
                  'payload_planned_kg': float(self._fusion.planned_kg),
                  'payload_declared_kg': float(sources.get('declared', nan)),
                  'payload_arm_kg': float(sources.get('arm/payload', nan)),
                  'payload_estimate_kg': float(est.mass_kg),
                  'payload_estimate_stderr_kg': float(est.stderr_kg),
                  'payload_estimate_settled': bool(est.settled),
                  'motor_position_m': float(self._motor_position)
                  if self._motor_position is not None else nan,
                  'setpoint_m': float(self.setpoint) if self.setpoint is not None else nan,
                  'ready': _LEVEL_NAMES[self._ready.level] if self._ready else 'unknown',
                  'control_lag_s': float(self._lag),
                  'input_age_s': float(age),
                  'plan_points': len(self._plan_points)}
        pfl = self._pfl
        values.update({
            'pfl_region': pfl.region if pfl is not None else '',
            'planned_speed_mps': float(self.planning.impact.speed),
            'permissible_speed_mps': pfl.simulated_mps if pfl is not None else nan,
            'permissible_speed_locked': pfl.locked if pfl is not None else None,
            'permissible_speed_preload_m': pfl.preload_m if pfl is not None else nan,
            'permissible_speed_energy_model_mps': pfl.energy_model_mps if pfl is not None
            else nan})
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [convert.status(names.PRELOAD_CONTROLLER, level, message, values)]
        self.pub_diag.publish(msg)

    def destroy_node(self) -> None:
        """Say how many control steps it took on which stamps, then destroy the node."""
        first, last = self._step_stamps
        print(f'[preload_controller] preload_controller: {self.steps} control steps on '
              f'joint_states stamps {first!r} to {last!r} s (rate {self.settings.rate:g} Hz '
              'of simulated time)', file=sys.stderr, flush=True)
        if self._pfl_watch is not None:
            self._pfl_watch.close()
        super().destroy_node()


def main(args=None) -> None:
    """Run the preload controller (the Jazzy node pattern)."""
    run_node(PreloadController, args, executor=events_executor)


if __name__ == '__main__':
    main()
