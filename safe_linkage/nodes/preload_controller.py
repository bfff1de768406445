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

The control step runs on the simulation clock: once per ``1 / rate`` of joint_states stamps.
"""

import math
import threading
import time
from typing import List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.linkage import TensorMotor
from safe_linkage.core.preload import (check_linkage, check_manual, ERROR, fuse_payload,
                                       impact_table, ImpactTable, linkage_load, OK,
                                       PayloadEstimator, plan_schedule, preload_for_threshold,
                                       PreloadRule, Readiness, required_preload,
                                       threshold_for_preload, WARN)
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.params import (declare_float, declare_scenario, describe,
                                       scenario_overrides, start_up_override, values_of)
from safe_linkage.nodes.runner import events_executor, run_node, shutting_down_ok
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from trajectory_msgs.msg import JointTrajectory

__all__ = ['PreloadController', 'main']

_SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
_PRELOADS = (0.0, 0.002, 0.005, 0.01, 0.02, 0.04, 0.06)
_GRID = 0.01   # the schedule's time step [s]
_LATEST = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
_HOLD = 2.0           # how long a measured overload keeps the preload raised [s, sim time]
_SETTLE = 0.3         # after a contact, time the linkage has to close again [s, sim time]
_CLEARLY_CLOSED = 0.98   # a sample the estimate takes: torque at most this x threshold
_LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR'}


class PreloadController(Node):
    """Sets the tensor motor so the threshold sits just above the loads."""

    def __init__(self, **kwargs) -> None:
        super().__init__('preload_controller', **kwargs)
        # One payload parameter: payload_mass. arm.payload is not declared; given at start-up
        # it is the same quantity and must agree.
        self.scenario = declare_scenario(self, skip=('arm.payload',))
        given = start_up_override(self, 'arm.payload')
        default = self.scenario.arm.payload if given is None else float(given.value)
        link = self.scenario.linkage
        payload = declare_float(self, 'payload_mass', default,
                                'payload at the distal tip, as declared (the one payload '
                                'parameter; arm.payload at start-up is an alias)', 'kg',
                                0.0, 1000.0)
        if given is not None and abs(float(given.value) - payload) > 1e-12:
            raise SafeLinkageError(
                f'arm.payload = {given.value!r} kg disagrees with payload_mass = {payload!r} '
                'kg; preload_controller has one payload parameter: set payload_mass')
        declare_float(self, 'payload_tolerance', 0.2,
                      'largest difference between payload sources (payload_mass, arm/payload, '
                      'the estimate) that still agrees; beyond it WARN and plan for the '
                      'largest', 'kg', 0.0, 1000.0)
        declare_float(self, 'margin', 1.2, 'required threshold over the load', '', 1.0, 10.0)
        declare_float(self, 'min_threshold', 0.5, 'floor of the required threshold', 'N·m',
                      0.0, 1000.0)
        self.declare_parameter('mode', 'auto', describe(
            "'auto' follows the loads; 'manual' holds manual_threshold if it is above 0, "
            'else manual_preload', kind=str, constraints="'auto' or 'manual'"))
        declare_float(self, 'manual_preload', link.preload, 'x_so held in manual mode', 'm',
                      0.0, link.spring_free_length, constraints='at most linkage.max_preload')
        declare_float(self, 'manual_threshold', 0.0,
                      'threshold held in manual mode (0: use manual_preload)', 'N·m', 0.0,
                      1000.0)
        declare_float(self, 'input_timeout', 0.5,
                      'joint_states older than this (wall clock) is stale: the setpoint is '
                      'held and /diagnostics reports ERROR', 's', 0.01, 60.0)
        declare_float(self, 'lead_time', 0.3,
                      'how much earlier than the motor needs the preload is raised (sim time)',
                      's', 0.0, 10.0)
        declare_float(self, 'rate', 50.0, 'control rate, in simulated time (joint_states '
                      'stamps)', 'Hz', 1.0, 1000.0, read_only=True)
        declare_float(self, 'flex_tolerance', 1e-4,
                      'how far the linkage rotation may pass the structural flex threshold / '
                      'k out of contact before the linkage counts as open', 'rad', 0.0, 1.0)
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
        self._approach_plan = False
        self._schedule = None
        self._locked = self.scenario.linkage.locked
        self._motor_position = None
        self._threshold = None
        self._latched_payload = None
        self._estimator = PayloadEstimator(self.scenario)
        self._estimate = self._estimator.estimate()
        self._fusion = fuse_payload(payload, None, None, 0.2)
        self._next_control = -math.inf
        self._overload = (0.0, -math.inf)     # (required threshold N·m, until t)
        self._check = (OK, '', -math.inf)     # (level, message, until t)
        self._released_until = -math.inf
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
        self.timer = self.create_timer(1.0 / self.get_parameter('rate').value, self._tick,
                                       clock=steady)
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

    def _validate(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = values_of(parameters)
        try:
            if 'arm.payload' in changes:
                raise SafeLinkageError('arm.payload is not a preload_controller parameter: '
                                       'set payload_mass [kg]')
            scenario = self._planning_scenario(
                changes, changes.get('payload_mass', self.get_parameter('payload_mass').value))
            PreloadRule(changes.get('margin', self.get_parameter('margin').value),
                        changes.get('min_threshold', self.get_parameter('min_threshold').value))
            mode = changes.get('mode', self.get_parameter('mode').value)
            if mode not in ('auto', 'manual'):
                raise SafeLinkageError(f"mode = {mode!r} is invalid; valid: 'auto' or 'manual'")
            manual = changes.get('manual_preload', self.get_parameter('manual_preload').value)
            if manual > scenario.linkage.max_preload:
                raise SafeLinkageError(
                    f'manual_preload = {manual!r} m is invalid; valid range: [0, '
                    f'{scenario.linkage.max_preload:g}] m (the usable compression of the spring, '
                    'linkage.max_preload)')
            top = threshold_for_preload(scenario.linkage, scenario.linkage.max_preload)
            threshold = changes.get('manual_threshold',
                                    self.get_parameter('manual_threshold').value)
            if threshold > top:
                raise SafeLinkageError(
                    f'manual_threshold = {threshold!r} N·m is invalid; valid range: [0, '
                    f'{top:.4g}] N·m (r K_s linkage.max_preload)')
        except (SafeLinkageError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: List[Parameter]) -> None:
        overrides = scenario_overrides(parameters)
        if overrides:
            self.scenario = self.scenario.with_overrides(overrides)
            self._estimator = PayloadEstimator(self.scenario)
        self._fuse()
        self._rebuild()

    def _fuse(self) -> bool:
        """Fuse the payload sources; return whether the planned payload changed."""
        est = self._estimate
        fusion = fuse_payload(self.get_parameter('payload_mass').value, self._latched_payload,
                              est.mass_kg if est.settled else None,
                              self.get_parameter('payload_tolerance').value)
        if fusion.planned_kg != self._fusion.planned_kg and 'estimate' in fusion.sources \
                and fusion.planned_kg == fusion.sources['estimate']:
            # Planning for the estimate: rounded up to 10 g, so its noise does not rebuild
            # the schedule at every step.
            planned = math.ceil(fusion.planned_kg * 100.0 - 1e-9) / 100.0
            fusion = type(fusion)(planned, fusion.sources, fusion.level, fusion.message)
        changed = abs(fusion.planned_kg - self._fusion.planned_kg) > 1e-12
        self._fusion = fusion
        return changed

    def _rebuild(self) -> None:
        """Recompute the planning scenario, the schedule and (in the background) the tables."""
        self.planning = self._planning_scenario()
        self.rule = PreloadRule(self.get_parameter('margin').value,
                                self.get_parameter('min_threshold').value)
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
        preloads = [x for x in _PRELOADS if x <= scenario.linkage.max_preload]
        try:
            free = impact_table(scenario.with_overrides({'linkage.locked': False}), _SPEEDS,
                                preloads)
            locked = impact_table(scenario.with_overrides({'linkage.locked': True}), _SPEEDS,
                                  preloads[:2])
        except SafeLinkageError as exc:
            self.get_logger().warn(f'no impact prediction: {exc}')
            return
        with self._table_lock:
            if version == self._table_version:
                self._tables = {False: free, True: locked}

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
            period = 1.0 / self.get_parameter('rate').value
            self._next_control = max(self._next_control + period, t) \
                if t - self._next_control < period else t + period
            self._control()

    def _on_plan(self, msg: JointTrajectory) -> None:
        self._plan_points = convert.plan_points(msg)
        self._plan_stamp = convert.seconds(msg.header.stamp)
        points = self._plan_points
        self._approach_plan = bool(points) and points[0][2] == 0.0 and points[0][3] == 0.0 \
            and any(p[2] != 0.0 for p in points)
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
        speed = 0.9 * self.motor.motor.max_speed * self.motor.metres_per_radian
        self._schedule = plan_schedule(self.planning, self.rule, self._plan_points, speed,
                                       self.get_parameter('lead_time').value, _GRID,
                                       self._plan_stamp)

    # -- the checks on every sample -------------------------------------------------------

    def _examine(self, msg: JointState, t: float) -> None:
        """Check the linkage and feed the estimator with one measured sample."""
        if len(msg.position) < 2 or len(msg.effort) < 2 or self._locked:
            return
        accel = self._schedule.accel_at(t) if self._schedule is not None else None
        if accel is None:
            # Released (the contact) or unplanned: the linkage may open; give it time to
            # close again once the base is driven.
            self._released_until = t + _SETTLE
            return
        theta, beta, effort = msg.position[0], msg.position[1], msg.effort[1]
        threshold = self._threshold
        if threshold is None or not math.isfinite(threshold):
            return
        margin = self.rule.margin
        check = check_linkage(effort, beta, threshold, margin,
                              self.scenario.linkage.structural_stiffness,
                              self.get_parameter('flex_tolerance').value)
        if t < self._released_until:
            if check.level == ERROR:
                return   # still open from the contact, within the time it has to close
            self._released_until = -math.inf
        if check.level == OK:
            # The estimate takes only samples that are clearly closed (the torque at most
            # 98 % of the threshold: the 2 % cover the threshold's reading arriving a few ms
            # apart from the sample's; an open linkage caps the torque at the threshold and
            # would bias it low), where the plan is the motion the arm really follows (not
            # the nominal plan after a contact: a wrong acceleration would bias it too).
            # And only in an approach plan (from rest into motion), before its contact: after
            # a contact the closed linkage rings for seconds (light damping), and the samples
            # that ring past 98 % are cut on one side only, which biases it as well.
            if abs(effort) <= _CLEARLY_CLOSED * threshold and self._approach_plan \
                    and self._schedule.unbroken_at(t):
                self._estimator.add(theta, msg.velocity[0], accel, beta, effort)
            return
        # The margin is used up or the linkage is open: say so now and raise the preload
        # to cover what was measured, for a while.
        self._overload = (max(check.required_nm, self._overload[0]
                              if t < self._overload[1] else 0.0), t + _HOLD)
        if check.level >= self._check[0] or t >= self._check[2]:
            self._check = (check.level, check.message, t + _HOLD)
        self._set_state(check.message, check.level)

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
        timeout = self.get_parameter('input_timeout').value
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
        theta, rate = joints.position[0], joints.velocity[0]
        link = self.planning.linkage
        levels = [(self._fusion.level, self._fusion.message)]
        accel = self._schedule.accel_at(t) if self._schedule is not None else None
        present = linkage_load(self.planning, theta, rate, accel or 0.0)
        self._load = present.torque_nm
        ready = None
        if self.get_parameter('mode').value == 'manual':
            threshold = self.get_parameter('manual_threshold').value
            if threshold > 0:
                setpoint = preload_for_threshold(link, threshold, present.axial_n)
            else:
                setpoint = self.get_parameter('manual_preload').value
                threshold = threshold_for_preload(link, setpoint, present.axial_n)
            self.required_threshold = threshold
            levels.append(check_manual(threshold, present.torque_nm, self.rule.margin))
            if self._schedule is not None:
                peak = max(self._schedule.required)
                if setpoint < peak - 1e-6:
                    levels.append((WARN, f'manual x_so {1e3 * setpoint:.2f} mm below the '
                                   f'{1e3 * peak:.2f} mm the planned motion needs'))
        else:
            setpoint = required_preload(self.planning, present, self.rule)
            self.required_threshold = self.rule.threshold(present.torque_nm)
            if self._schedule is None:
                levels.append((WARN, 'no motion plan on motion/plan: only the present load '
                               'is covered'))
            else:
                setpoint = max(setpoint, self._schedule.setpoint_at(t))
        need, until = self._overload
        if t < until and self.get_parameter('mode').value == 'auto':
            # A measured overload raises the preload in auto mode; manual mode holds what
            # it was told (for experiments) and reports only.
            setpoint = max(setpoint, preload_for_threshold(link, need, present.axial_n))
            self.required_threshold = max(self.required_threshold, need)
        if self.get_parameter('mode').value == 'manual' and self._motor_position is not None:
            # Manual: ready once the motor holds the operator's x_so (whether that covers the
            # load is the WARN above, not the interlock's call).
            gap = min(setpoint, link.max_preload) - self._motor_position
            speed = self.motor.motor.max_speed * self.motor.metres_per_radian
            ready = Readiness(OK if gap <= 1e-6 else WARN, (
                f'manual: x_so {1e3 * self._motor_position:.2f} mm' if gap <= 1e-6 else
                f'waiting: the motor moves to the manual x_so {1e3 * setpoint:.2f} mm'),
                setpoint, max(gap, 0.0) / speed, 0.0)
        elif self._schedule is not None and self._motor_position is not None:
            # 0.95 of the speed limit: the schedule assumes 0.9, so a motor that follows it a
            # control step late is still ready.
            speed = 0.95 * self.motor.motor.max_speed * self.motor.metres_per_radian
            ready = self._schedule.readiness(t, self._motor_position, link.max_preload, speed)
            if ready.level == ERROR:
                levels.append((ERROR, ready.message))
            elif ready.level == WARN and rate != 0.0:
                # The arm moves while the motor cannot be in time (interlock off, or no
                # arm_sim that waits): the motor cannot serve this motion.
                levels.append((ERROR, 'the motion is under way but the motor cannot serve '
                               'it: ' + ready.message.replace('waiting: ', '')))
        if setpoint > link.max_preload:
            levels.append((ERROR, f'the loads need x_so = {1e3 * setpoint:.2f} mm, beyond the '
                           f'usable {1e3 * link.max_preload:.2f} mm of the spring: the linkage '
                           'may open in work'))
        lead = self.get_parameter('lead_time').value
        if self._lag > lead:
            levels.append((WARN, f'control lags {self._lag:.3f} s of sim time behind the '
                           f'simulator, more than lead_time {lead:g} s'))
        if t < self._check[2]:
            levels.append(self._check[:2])
        self.setpoint = min(max(setpoint, 0.0), link.max_preload)
        self.pub_setpoint.publish(Float64(data=float(self.setpoint)))
        self.pub_required.publish(Float64(data=float(self.required_threshold)))
        self._publish_prediction(joints)
        self._ready = ready
        self._publish_ready()
        level = max(lv for lv, _ in levels)
        # Every finding, the worst first: an ERROR does not hide a WARN's reason.
        messages = [m for lv, m in sorted(levels, key=lambda x: -x[0]) if lv > OK and m]
        default = 'manual' if self.get_parameter('mode').value == 'manual' else \
            'following the loads'
        self._set_state('; '.join(messages) if messages else default, level)

    def _set_state(self, message: str, level: int) -> None:
        self.state = (message, level)
        if level != self._sent_level:
            self._publish_diagnostics()   # at once on a change of level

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
        message, level = self.state
        self._sent_level = level
        nan = float('nan')
        age = math.inf if self._joints_wall is None else time.monotonic() - self._joints_wall
        est = self._estimate
        sources = self._fusion.sources
        values = {'mode': self.get_parameter('mode').value,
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
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [convert.status('preload_controller', level, message, values)]
        self.pub_diag.publish(msg)


def main(args=None) -> None:
    """Run the preload controller (the Jazzy node pattern)."""
    run_node(PreloadController, args, executor=events_executor)


if __name__ == '__main__':
    main()
