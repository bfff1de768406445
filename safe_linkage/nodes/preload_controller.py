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

The rule and every check are the core's (:mod:`safe_linkage.core.preload`, one concern a
module: rule, schedule, payload, watch, controller, prediction): required threshold =
``margin`` times the torque the closed linkage carries (never below ``min_threshold``), plus
the axial pull, converted to x_so with equations (1)-(2). The controller schedules the
preload over ``motion/plan`` so the speed-limited tensor motor is there before the load is,
and plans for the largest payload its sources give (``payload_mass``, the latched
``arm/payload``, and its own least-squares estimate from the measured linkage torque). It
checks itself on every sample it receives: out of contact a closed linkage carries less than
threshold / margin and flexes no more than the structural spring allows. It publishes
whether the preload is in place for the planned motion on ``preload_controller/ready``
(latched), which ``arm_sim`` waits for before an approach.

The node forwards every message to the ROS-free
:class:`~safe_linkage.core.preload.controller.Controller`, which holds the estimator, the
watch, the payload fusion and the schedule, and publishes what it returns; it keeps the
timers, the wall-clock input watch, the impact prediction's background thread and the
parameters (declared from :class:`~safe_linkage.core.preload.settings.ControllerSettings`).

With a body region (``pfl_region``), it publishes the ISO/TS 15066 permissible speed of the
motion ahead, by the energy model and by the simulated contact at its present preload
(:mod:`safe_linkage.studies.permissible`), and goes WARN on /diagnostics when the planned
impact speed (``impact.speed``) exceeds either. It never changes the motion for it.

The control step runs on the simulation clock: once per ``1 / rate`` of joint_states stamps.
"""

import dataclasses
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
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.levels import ERROR, Level, WARN
from safe_linkage.core.pfl_measured import measured_region
from safe_linkage.core.preload.controller import Controller, ControlStep
from safe_linkage.core.preload.prediction import ImpactTable, prediction_tables
from safe_linkage.core.preload.settings import ControllerSettings, MODES
from safe_linkage.core.preload.watch import JointSample
from safe_linkage.core.scenario import Linkage, Scenario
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

_SETTINGS = tuple(f.name for f in dataclasses.fields(ControllerSettings))
"""The parameters that are :class:`ControllerSettings`' fields."""

_LATEST = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)


def _declare_settings(node: Node, payload_kg: float, link: Linkage) -> None:
    """
    Declare a parameter for every settings field: its default, unit, range and description.

    All of them are :class:`ControllerSettings`'; two defaults are the scenario's (the payload
    declared, and the manual x_so its ``linkage.preload``), and ``manual_preload``'s bound is
    the spring's (its usable compression is checked at a change).
    """
    defaults = ControllerSettings()
    from_scenario = {'payload_mass': payload_kg, 'manual_preload': link.preload}
    for name in _SETTINGS:
        text = ControllerSettings.DESCRIPTIONS[name]
        default = from_scenario.get(name, getattr(defaults, name))
        if name == 'mode':
            node.declare_parameter(name, default, describe(
                text, kind=str, constraints=' or '.join(repr(m) for m in MODES)))
            continue
        unit, low, high = ControllerSettings.RANGES[name]
        constraints = ''
        if name == 'manual_preload':
            high, constraints = link.spring_free_length, 'at most linkage.max_preload'
        declare_float(node, name, default, text, unit, low, high,
                      read_only=name in ControllerSettings.READ_ONLY, constraints=constraints)


class PreloadController(Node):
    """Sets the tensor motor so the threshold sits just above the loads."""

    def __init__(self, **kwargs) -> None:
        super().__init__(names.PRELOAD_CONTROLLER, **kwargs)
        # One payload parameter: payload_mass. arm.payload is not declared; given at start-up
        # it is the same quantity and must agree.
        scenario = declare_scenario(self, skip=('arm.payload',))
        given = start_up_override(self, 'arm.payload')
        default = scenario.arm.payload if given is None else float(given.value)
        _declare_settings(self, default, scenario.linkage)
        payload = self.get_parameter('payload_mass').value
        if given is not None and abs(float(given.value) - payload) > 1e-12:
            raise SafeLinkageError(
                f'arm.payload = {given.value!r} kg disagrees with payload_mass = {payload!r} '
                'kg; preload_controller has one payload parameter: set payload_mass')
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
        self._table_lock = threading.Lock()
        self._tables = {}
        self._table_version = 0
        self.controller = Controller(scenario, self.settings, on_replan=self._start_tables)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._create_topics()

        self._joints: Optional[JointState] = None
        self._joints_wall = None
        self._next_control = -math.inf
        # Control steps taken and the joint_states stamps of the first and the last [s]: the
        # closing line says them, so the rate can be checked on stamps (simulated time).
        self.steps = 0
        self._step_stamps = (math.nan, math.nan)
        self._step: Optional[ControlStep] = None
        self._last_t = -math.inf
        self._lag = math.nan
        self._ready_sent = None
        self.state = ('waiting for joint_states', WARN)
        self._sent_level = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = self.create_timer(1.0 / self.settings.rate, self._tick, clock=steady)
        self.diag_timer = self.create_timer(1.0, self._diag_tick, clock=steady)

    def _create_topics(self) -> None:
        self.pub_setpoint = self.create_publisher(Float64, names.MOTOR_SETPOINT,
                                                  topics.COMMAND_QOS)
        self.pub_required = self.create_publisher(Float64, names.REQUIRED_THRESHOLD,
                                                  topics.COMMAND_QOS)
        self.pub_hic = self.create_publisher(Float64, names.PREDICTED_HIC36, topics.COMMAND_QOS)
        self.pub_force = self.create_publisher(Float64, names.PREDICTED_PEAK_FORCE,
                                               topics.COMMAND_QOS)
        self.pub_estimate = self.create_publisher(Float64, names.ESTIMATED_PAYLOAD,
                                                  topics.STATE_QOS)
        self.pub_permissible = self.create_publisher(Float64, names.PERMISSIBLE_SPEED,
                                                     topics.STATE_QOS)
        self.pub_permissible_energy = self.create_publisher(
            Float64, names.PERMISSIBLE_SPEED_ENERGY_MODEL, topics.STATE_QOS)
        self.pub_ready = self.create_publisher(DiagnosticStatus, names.CONTROLLER_READY,
                                               topics.STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                              topics.COMMAND_QOS)
        self.create_subscription(JointState, names.JOINT_STATES, self._on_joints, _LATEST)
        self.create_subscription(JointTrajectory, names.MOTION_PLAN, self._on_plan,
                                 topics.STATE_QOS)
        self.create_subscription(Bool, names.LINKAGE_LOCKED, self._on_locked, topics.STATE_QOS)
        self.create_subscription(Float64, names.MOTOR_POSITION, self._on_motor, _LATEST)
        self.create_subscription(Float64, names.LINKAGE_THRESHOLD, self._on_threshold,
                                 _LATEST)
        self.create_subscription(Float64, names.ARM_PAYLOAD, self._on_payload,
                                 topics.STATE_QOS)

    # -- configuration ------------------------------------------------------------------

    @property
    def setpoint(self) -> Optional[float]:
        """Return the last control step's setpoint [m], None before the first."""
        return self._step.setpoint_m if self._step is not None else None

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
            overrides = dict(scenario_overrides([Parameter(k, value=v)
                                                 for k, v in changes.items()]))
            scenario = self.controller.planning_for(
                overrides, changes.get('payload_mass', self.get_parameter('payload_mass').value))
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
        scenario = self.controller.scenario.with_overrides(overrides) if overrides else None
        self.controller.configure(self.settings, scenario)

    def _start_tables(self, scenario: Scenario) -> None:
        """Recompute the impact prediction for a new planning scenario, in the background."""
        self._table_version += 1
        thread = threading.Thread(target=self._compute_tables,
                                  args=(scenario, self._table_version), daemon=True)
        thread.start()

    def _compute_tables(self, scenario: Scenario, version: int) -> None:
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
        self.controller.take_plan(convert.plan_points(msg), convert.seconds(msg.header.stamp))
        self._ready_sent = None   # answer for the new plan at the next step

    def _on_locked(self, msg: Bool) -> None:
        self.controller.take_locked(msg.data)

    def _on_motor(self, msg: Float64) -> None:
        self.controller.take_motor_position(msg.data)

    def _on_threshold(self, msg: Float64) -> None:
        self.controller.take_threshold(msg.data)

    def _on_payload(self, msg: Float64) -> None:
        self.controller.take_payload(msg.data)

    def _examine(self, msg: JointState, t: float) -> None:
        """Check the linkage and feed the estimator with one measured sample."""
        if len(msg.position) < 2 or len(msg.effort) < 2:
            return
        found = self.controller.take_sample(JointSample(t, msg.position[0], msg.velocity[0],
                                                        msg.position[1], msg.effort[1]))
        if found is not None:
            self._set_state(found.message, found.level)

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
        self.steps += 1
        self._step_stamps = (t if self.steps == 1 else self._step_stamps[0], t)
        step = self.controller.step(JointSample(t, joints.position[0], joints.velocity[0]),
                                    self._lag)
        self._step = step
        est = self.controller.estimate
        if math.isfinite(est.mass_kg):
            self.pub_estimate.publish(Float64(data=float(est.mass_kg)))
        self.pub_setpoint.publish(Float64(data=float(step.setpoint_m)))
        self.pub_required.publish(Float64(data=float(step.required_threshold_nm)))
        self._publish_prediction(joints)
        self._publish_permissible()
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
        exceeded, text = self._pfl.exceeded_by(self.controller.planning.impact.speed)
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
        ctl = self.controller
        preload = ctl.motor_position_m if ctl.motor_position_m is not None else self.setpoint
        self._pfl = watch.update(ctl.planning, bool(ctl.locked), float(preload))
        energy, simulated = self._pfl.energy_model_mps, self._pfl.simulated_mps
        sent = (repr(energy), repr(simulated))
        if sent == self._pfl_sent:
            return
        self._pfl_sent = sent
        self.pub_permissible_energy.publish(Float64(data=float(energy)))
        if math.isfinite(simulated):
            self.pub_permissible.publish(Float64(data=float(simulated)))

    def _publish_ready(self, force: bool = False) -> None:
        ready = self._step.readiness if self._step is not None else None
        if ready is None:
            return
        ctl = self.controller
        key = (ready.level, ctl.plan_stamp)
        if not force and key == self._ready_sent:
            return
        self._ready_sent = key
        self.pub_ready.publish(convert.status(
            'preload_controller/ready', ready.level, ready.message,
            {'plan_stamp': float(ctl.plan_stamp), 'required_preload_m': ready.required_m,
             'time_needed_s': ready.time_needed_s, 'time_left_s': ready.time_left_s,
             'motor_position_m': float(ctl.motor_position_m)}))

    def _publish_prediction(self, joints: JointState) -> None:
        ctl = self.controller
        with self._table_lock:
            table: Optional[ImpactTable] = self._tables.get(ctl.locked)
        if table is None:
            return
        y = tuple(joints.position[:3]) + tuple(joints.velocity[:3])
        speed = math.hypot(*ctl.dynamics.tip_velocity(y))
        preload = ctl.motor_position_m if ctl.motor_position_m is not None else self.setpoint
        hic36, force = table.predict(speed, preload)
        self.pub_hic.publish(Float64(data=float(hic36)))
        self.pub_force.publish(Float64(data=float(force)))

    def _publish_diagnostics(self) -> None:
        message, level = self._reported_state()
        self._sent_level = level
        ctl, step, nan = self.controller, self._step, math.nan
        age = math.inf if self._joints_wall is None else time.monotonic() - self._joints_wall
        est, sources = ctl.estimate, ctl.fusion.sources
        ready = step.readiness if step is not None else None
        values = {'mode': self.settings.mode,
                  'required_threshold_nm': _number(step and step.required_threshold_nm),
                  'actual_threshold_nm': _number(ctl.threshold_nm),
                  'load_nm': _number(step and step.load_nm),
                  'margin': float(self.settings.margin),
                  'payload_planned_kg': float(ctl.fusion.planned_kg),
                  'payload_declared_kg': float(sources.get('declared', nan)),
                  'payload_arm_kg': float(sources.get('arm/payload', nan)),
                  'payload_estimate_kg': float(est.mass_kg),
                  'payload_estimate_stderr_kg': float(est.stderr_kg),
                  'payload_estimate_settled': bool(est.settled),
                  'motor_position_m': _number(ctl.motor_position_m),
                  'setpoint_m': _number(self.setpoint),
                  'ready': Level.of(ready.level).name if ready else 'unknown',
                  'control_lag_s': float(self._lag),
                  'input_age_s': float(age),
                  'plan_points': len(ctl.plan_points)}
        pfl = self._pfl
        values.update({
            'pfl_region': pfl.region if pfl is not None else '',
            'planned_speed_mps': float(ctl.planning.impact.speed),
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


def _number(value: Optional[float]) -> float:
    """Return a value as a float, nan for None (not known yet)."""
    return math.nan if value is None else float(value)


def main(args=None) -> None:
    """Run the preload controller (the Jazzy node pattern)."""
    run_node(PreloadController, args, executor=events_executor)


if __name__ == '__main__':
    main()
