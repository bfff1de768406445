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

The rule is the core's (:mod:`safe_linkage.core.preload`): required threshold = ``margin``
times the torque the closed linkage carries (never below ``min_threshold``), plus the axial
force that pulls the faces apart, converted to x_so with equations (1)-(2). The controller
learns the motion ahead from ``motion/plan`` (the simulator's planned base trajectory,
latched) and schedules the preload early enough that the speed-limited tensor motor is
there before the load is; the present joint state covers what the plan does not.
"""

import math
import threading
import time
from typing import List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.linkage import TensorMotor
from safe_linkage.core.preload import (impact_table, ImpactTable, linkage_load,
                                       preload_schedule, PreloadRule, required_preload)
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.params import (declare_float, declare_scenario, describe,
                                       scenario_overrides, values_of)
from safe_linkage.nodes.runner import run_node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from trajectory_msgs.msg import JointTrajectory

__all__ = ['PreloadController', 'main']

_SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
_PRELOADS = (0.0, 0.002, 0.005, 0.01, 0.02, 0.04, 0.06)
_GRID = 0.01   # the schedule's time step [s]
_LATEST = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)


class PreloadController(Node):
    """Sets the tensor motor so the threshold sits just above the loads."""

    def __init__(self, **kwargs) -> None:
        super().__init__('preload_controller', **kwargs)
        self.scenario = declare_scenario(self)
        link = self.scenario.linkage
        declare_float(self, 'payload_mass', self.scenario.arm.payload,
                      'payload at the distal tip the loads are planned for (may change at '
                      'run time)', 'kg', 0.0, 1000.0)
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
                      'how much earlier than the motor needs the preload is raised', 's',
                      0.0, 10.0)
        declare_float(self, 'rate', 50.0, 'control and publishing rate (wall clock)', 'Hz',
                      1.0, 1000.0, read_only=True)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.pub_setpoint = self.create_publisher(Float64, topics.MOTOR_SETPOINT,
                                                  topics.COMMAND_QOS)
        self.pub_required = self.create_publisher(Float64, topics.REQUIRED_THRESHOLD,
                                                  topics.COMMAND_QOS)
        self.pub_hic = self.create_publisher(Float64, topics.PREDICTED_HIC36, topics.COMMAND_QOS)
        self.pub_force = self.create_publisher(Float64, topics.PREDICTED_PEAK_FORCE,
                                               topics.COMMAND_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                              topics.COMMAND_QOS)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, _LATEST)
        self.create_subscription(JointTrajectory, topics.MOTION_PLAN, self._on_plan,
                                 topics.STATE_QOS)
        self.create_subscription(Bool, topics.LINKAGE_LOCKED, self._on_locked, topics.STATE_QOS)
        self.create_subscription(Float64, topics.MOTOR_POSITION, self._on_motor, _LATEST)

        self._joints: Optional[JointState] = None
        self._joints_wall = None
        self._plan_points: List[tuple] = []
        self._schedule = None
        self._locked = self.scenario.linkage.locked
        self._motor_position = None
        self.setpoint: Optional[float] = None
        self.required_threshold = None
        self.state = ('waiting for joint_states', DiagnosticStatus.WARN)
        self._table_lock = threading.Lock()
        self._tables = {}
        self._table_version = 0
        self._rebuild()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = self.create_timer(1.0 / self.get_parameter('rate').value, self._tick,
                                       clock=steady)

    # -- configuration ------------------------------------------------------------------

    def _planning_scenario(self, changes: dict = None):
        changes = changes or {}
        overrides = dict(scenario_overrides([Parameter(k, value=v)
                                             for k, v in changes.items()]))
        payload = changes.get('payload_mass', self.get_parameter('payload_mass').value)
        overrides['arm.payload'] = payload
        return self.scenario.with_overrides(overrides)

    def _validate(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = values_of(parameters)
        try:
            scenario = self._planning_scenario(changes)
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
            top = scenario.linkage.radius * scenario.linkage.spring_stiffness * \
                scenario.linkage.max_preload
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
        self._rebuild()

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
        self._joints = msg
        self._joints_wall = time.monotonic()

    def _on_plan(self, msg: JointTrajectory) -> None:
        self._plan_points = convert.plan_points(msg)
        self._build_schedule()

    def _on_locked(self, msg: Bool) -> None:
        self._locked = bool(msg.data)

    def _on_motor(self, msg: Float64) -> None:
        self._motor_position = msg.data

    def _build_schedule(self) -> None:
        points = self._plan_points
        if not points:
            self._schedule = None
            return
        t0, t1 = points[0][0], points[-1][0]
        n = int(round((t1 - t0) / _GRID)) + 1
        times = t0 + _GRID * np.arange(n)
        required = np.zeros(n)
        planned = np.zeros(n, dtype=bool)
        for t, p, v, a in points:
            k = int(round((t - t0) / _GRID))
            if 0 <= k < n:
                load = linkage_load(self.planning, p, v, a)
                required[k] = required_preload(self.planning, load, self.rule)
                planned[k] = True
        # Between plan points a requirement near its peak rises above both neighbours; a
        # parabola through three points overshoots them by at most |second difference|/8.
        # Only where three neighbouring grid times all have plan points (not across a
        # released stretch, which has none, nor a sparse plan's empty grid times).
        if n >= 3:
            bend = np.zeros(n)
            inner = planned[:-2] & planned[1:-1] & planned[2:]
            second = required[2:] - 2.0 * required[1:-1] + required[:-2]
            bend[1:-1] = np.where(inner, np.maximum(0.0, -second) / 8.0, 0.0)
            required = required + bend
        speed = 0.9 * self.motor.motor.max_speed * self.motor.metres_per_radian
        setpoints = preload_schedule(times, required, speed,
                                     self.get_parameter('lead_time').value)
        self._schedule = (times, setpoints, required, points)

    # -- the loop -----------------------------------------------------------------------

    def _tick(self) -> None:
        try:
            self._control()
        except _rclpy.RCLError:
            # SIGINT or SIGTERM shut the context down while this tick published; spin ends
            # right after. With the context valid it is an error.
            if self.context.ok():
                raise

    def _control(self) -> None:
        now = time.monotonic()
        timeout = self.get_parameter('input_timeout').value
        if self._joints is None or now - self._joints_wall > timeout:
            age = math.inf if self._joints is None else now - self._joints_wall
            if self.setpoint is not None:
                self.pub_setpoint.publish(Float64(data=float(self.setpoint)))
            self.state = (f'joint_states stale ({age:.2f} s > input_timeout {timeout:g} s): '
                          f'holding the last setpoint', DiagnosticStatus.ERROR)
            self._publish_diagnostics(age)
            return
        joints = self._joints
        t = convert.seconds(joints.header.stamp)
        theta = joints.position[0]
        rate = joints.velocity[0]
        link = self.planning.linkage
        level, message = DiagnosticStatus.OK, 'following the loads'
        if self.get_parameter('mode').value == 'manual':
            threshold = self.get_parameter('manual_threshold').value
            if threshold > 0:
                load = linkage_load(self.planning, theta, rate, 0.0)
                setpoint = (threshold / link.radius + load.axial_n) / link.spring_stiffness
                self.required_threshold = threshold
            else:
                setpoint = self.get_parameter('manual_preload').value
                self.required_threshold = link.radius * link.spring_stiffness * setpoint
            message = 'manual'
        else:
            accel = self._plan_accel(t)
            present = linkage_load(self.planning, theta, rate, accel)
            setpoint = required_preload(self.planning, present, self.rule)
            self.required_threshold = self.rule.threshold(present.torque_nm)
            planned = self._planned(t)
            if planned is None:
                level, message = DiagnosticStatus.WARN, ('no motion plan on motion/plan: only '
                                                         'the present load is covered')
            else:
                setpoint = max(setpoint, planned)
        if setpoint > link.max_preload:
            level = DiagnosticStatus.WARN
            message = (f'the loads need x_so = {1e3 * setpoint:.2f} mm, beyond the '
                       f'usable {1e3 * link.max_preload:.2f} mm of the spring: the linkage '
                       'may open in work')
        self.setpoint = min(max(setpoint, 0.0), link.max_preload)
        self.pub_setpoint.publish(Float64(data=float(self.setpoint)))
        self.pub_required.publish(Float64(data=float(self.required_threshold)))
        self._publish_prediction(joints)
        self.state = (message, level)
        self._publish_diagnostics(now - self._joints_wall)

    def _plan_accel(self, t: float) -> float:
        if self._schedule is None:
            return 0.0
        points = self._schedule[3]
        times = [p[0] for p in points]
        k = int(np.searchsorted(times, t))
        if k <= 0 or k >= len(points) or times[k] - times[k - 1] > 1.5 * _GRID:
            return 0.0
        return points[k][3]

    def _planned(self, t: float) -> Optional[float]:
        if self._schedule is None:
            return None
        times, setpoints = self._schedule[0], self._schedule[1]
        if t > times[-1]:
            return float(setpoints[-1])
        return float(np.interp(t, times, setpoints))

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

    def _publish_diagnostics(self, age: float) -> None:
        message, level = self.state
        values = {'mode': self.get_parameter('mode').value,
                  'setpoint_m': self.setpoint if self.setpoint is not None else float('nan'),
                  'required_threshold_nm': self.required_threshold
                  if self.required_threshold is not None else float('nan'),
                  'payload_kg': float(self.planning.arm.payload),
                  'margin': float(self.rule.margin),
                  'input_age_s': float(age),
                  'plan_points': len(self._plan_points)}
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [convert.status('preload_controller', level, message, values)]
        self.pub_diag.publish(msg)


def main(args=None) -> None:
    """Run the preload controller (the Jazzy node pattern)."""
    run_node(PreloadController, args)


if __name__ == '__main__':
    main()
