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
``arm_sim``: the simulated arm with the linkage, its tensor motor and the head dummy.

It owns time: it steps :class:`~safe_linkage.core.live.LiveSimulator` (the core's one
integrator) and publishes ``/clock`` and every measurement stamped in simulated time. Run:
``ros2 run safe_linkage arm_sim --ros-args --params-file config/reference_arm.yaml``.
"""

import math
import time
from typing import List

from geometry_msgs.msg import AccelStamped, Point, TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from safe_linkage import frames
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.live import LiveSimulator, SAMPLE_FIELDS, SampleBlock, SamplingSettings
from safe_linkage.core.motion import MotionSettings
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.params import (declare_float, declare_scenario, describe,
                                       scenario_overrides, values_of)
from safe_linkage.nodes.robot_state import RobotStatePublisher
from safe_linkage.nodes.runner import events_executor, run_node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, ColorRGBA, Float64
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

__all__ = ['ArmSim', 'main']

FRAME = frames.WORLD
MOTION_KEYS = ('rest_time', 'accel_time', 'cruise_time', 'release_time', 'stop_time',
               'return_time')
_MOTION_DOC = {
    'rest_time': 'time at rest in the start pose before each approach',
    'accel_time': 'time to reach the cruise tip speed (impact.speed)',
    'cruise_time': 'time at cruise speed before the tip meets the head',
    'release_time': 'time the base is released (no actuator torque) after first contact',
    'stop_time': 'shortest time to bring the arm to rest after the release',
    'return_time': 'shortest time to return to the start pose',
}
_TICK = 0.01          # wall-clock period of the simulation loop [s]
_MAX_CHUNK = 0.02     # most simulated time per tick [s], so the executor stays responsive


class ArmSim(Node):
    """The simulated arm, linkage, tensor motor and head dummy, publishing in sim time."""

    def __init__(self, **kwargs) -> None:
        super().__init__('arm_sim', **kwargs)
        self.scenario = declare_scenario(self)
        link = self.scenario.linkage
        declare_float(self, 'preload', float(link.preload),
                      'tensor motor target x_so while no controller sends '
                      'tensor_motor/setpoint; a change at run time moves the motor at its '
                      'speed limit', 'm', 0.0, link.spring_free_length,
                      constraints='at most linkage.max_preload')
        self.rtf = declare_float(self, 'real_time_factor', 1.0,
                                 'simulated seconds per wall-clock second; 0 runs as fast as '
                                 'the computer allows', '', 0.0, 100.0)
        defaults = MotionSettings()
        for key in MOTION_KEYS:
            low, high = MotionSettings.RANGES[key][1:3]
            declare_float(self, f'motion.{key}', getattr(defaults, key), _MOTION_DOC[key], 's',
                          low, high)
        self.declare_parameter('auto_cycle', True, describe(
            'repeat the motion cycle; false waits at rest for ~/start_impact', kind=bool))
        self.declare_parameter('cycle_sequence', '', describe(
            'linkage state for successive cycles, e.g. "locked,free" (then kept); empty leaves '
            'it to linkage.locked and linkage/lock', kind=str,
            constraints="comma-separated 'locked' or 'free'"))
        fine = declare_float(self, 'contact_rate', 20000.0,
                             'sample rate of head/accel, contact/wrench and joint_states in '
                             'and near contact', 'Hz', 10000.0, 1e6, read_only=True,
                             constraints='a multiple of sample_rate')
        coarse = declare_float(self, 'sample_rate', 500.0, 'sample rate away from contact',
                               'Hz', 1.0, 20000.0, read_only=True)
        margin = declare_float(self, 'contact_margin', 0.01,
                               'gap below which the fine sample rate applies', 'm', 0.0, 1.0,
                               read_only=True)
        self.marker_rate = declare_float(self, 'marker_rate', 30.0,
                                         'visualization_markers rate in simulated time', 'Hz',
                                         1.0, 1000.0, read_only=True)
        self.sim = LiveSimulator(self.scenario, self._motion(),
                                 SamplingSettings(fine_rate=fine, coarse_rate=coarse,
                                                  contact_margin=margin),
                                 auto_cycle=self.get_parameter('auto_cycle').value)
        self.sim.set_target(self.get_parameter('preload').value)
        self._sequence = self._parse_sequence(self.get_parameter('cycle_sequence').value)
        self._dyn = ArmDynamics(self.scenario)

        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, topics.CLOCK_QOS)
        q = topics.MEASUREMENT_QOS
        self.pub_joints = self.create_publisher(JointState, topics.JOINT_STATES, q)
        self.pub_wrench = self.create_publisher(WrenchStamped, topics.CONTACT_WRENCH, q)
        self.pub_accel = self.create_publisher(AccelStamped, topics.HEAD_ACCEL, q)
        self.pub_threshold = self.create_publisher(Float64, topics.LINKAGE_THRESHOLD, q)
        self.pub_motor = self.create_publisher(Float64, topics.MOTOR_POSITION, q)
        self.pub_twist = self.create_publisher(TwistStamped, topics.TIP_TWIST, q)
        self.pub_payload = self.create_publisher(Float64, topics.ARM_PAYLOAD, topics.STATE_QOS)
        self.pub_locked = self.create_publisher(Bool, topics.LINKAGE_LOCKED, topics.STATE_QOS)
        self.pub_plan = self.create_publisher(JointTrajectory, topics.MOTION_PLAN,
                                              topics.STATE_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, topics.MARKERS,
                                                 topics.COMMAND_QOS)
        self.create_subscription(Float64, topics.MOTOR_SETPOINT, self._on_setpoint,
                                 topics.COMMAND_QOS)
        self.create_service(Trigger, topics.START_IMPACT, self._on_start_impact)
        self.create_service(Trigger, topics.RESET, self._on_reset)
        self.create_service(SetBool, topics.LINKAGE_LOCK_SERVICE, self._on_lock)
        self.robot_state = RobotStatePublisher(self)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._apply_sequence()

        self._msgs = (JointState(), WrenchStamped(), AccelStamped(), TwistStamped())
        self._plan_version = -1
        self._cycle = self.sim.cycle
        self._next_marker = 0.0
        self._wall0 = time.monotonic()
        self._sim0 = self.sim.t
        self.setpoints_refused = 0
        self.published = 0
        self._publish_state()
        self._publish_plan()
        self.robot_state.publish_model(self.sim.t)
        self.timer = self.create_timer(_TICK if self.rtf > 0 else 0.001, self._tick)
        segments = self.sim.plan.segments
        when = (f'first contact at t = {segments[2].t1:.2f} s (sim time)' if len(segments) > 2
                else 'waiting at rest for ~/start_impact')
        self.get_logger().info(
            f'arm_sim: scenario {self.scenario.name}, linkage '
            f'{"locked" if self.sim.locked else "free"}, x_so {1e3 * self.sim.preload:.2f} mm, '
            f'{when}')

    # -- parameters -------------------------------------------------------------------

    def _motion(self, changes: dict = None) -> MotionSettings:
        values = {k: self.get_parameter(f'motion.{k}').value for k in MOTION_KEYS}
        for key, value in (changes or {}).items():
            if key.startswith('motion.'):
                values[key[len('motion.'):]] = value
        speed = (changes or {}).get('impact.speed', self.scenario.impact.speed)
        motion = MotionSettings(tip_speed=speed, **values)
        return motion

    @staticmethod
    def _parse_sequence(text: str) -> List[bool]:
        items = [x.strip().lower() for x in text.split(',') if x.strip()]
        bad = [x for x in items if x not in ('locked', 'free')]
        if bad:
            raise SafeLinkageError(f'cycle_sequence = {text!r} is invalid: {bad[0]!r} is '
                                   "neither 'locked' nor 'free'")
        return [x == 'locked' for x in items]

    def _validate(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = values_of(parameters)
        try:
            scenario = self.scenario.with_overrides(scenario_overrides(parameters))
            preload = changes.get('preload', self.sim.target)
            if preload > scenario.linkage.max_preload:
                raise SafeLinkageError(
                    f'preload = {preload!r} m is invalid; valid range: [0, '
                    f'{scenario.linkage.max_preload:g}] m (the usable compression of the spring, '
                    'linkage.max_preload)')
            # The motor may still be on its way from a higher preload: the spring holds that.
            held = self.sim.preload
            if 'linkage.max_preload' in changes and scenario.linkage.max_preload < held:
                raise SafeLinkageError(
                    f'linkage.max_preload = {scenario.linkage.max_preload!r} m is invalid; '
                    f'valid range: [{held:g}, {scenario.linkage.spring_free_length:g}) m '
                    '(at least the preload the spring holds now)')
            self._motion(changes).start_angle(scenario.arm.l1 + scenario.arm.l2)
            if 'cycle_sequence' in changes:
                self._parse_sequence(changes['cycle_sequence'])
        except (SafeLinkageError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: List[Parameter]) -> None:
        changes = values_of(parameters)
        overrides = scenario_overrides(parameters)
        if overrides:
            locked_only = set(overrides) == {'linkage.locked'}
            self.scenario = self.scenario.with_overrides(overrides)
            if 'linkage.locked' in overrides:
                self.sim.set_locked(overrides['linkage.locked'])
            if not locked_only:
                self.sim.set_scenario(self.scenario)
                self._dyn = ArmDynamics(self.scenario)
            self._publish_state()
        if 'preload' in changes:
            self.sim.set_target(changes['preload'])
        if any(k.startswith('motion.') for k in changes) or 'impact.speed' in changes:
            self.sim.set_motion(self._motion())
        if 'real_time_factor' in changes:
            paced = self.rtf > 0
            self.rtf = changes['real_time_factor']
            self._wall0, self._sim0 = time.monotonic(), self.sim.t
            if paced != (self.rtf > 0):
                # Paced runs tick every 10 ms; "as fast as possible" every millisecond.
                self.destroy_timer(self.timer)
                self.timer = self.create_timer(_TICK if self.rtf > 0 else 0.001, self._tick)
        if 'auto_cycle' in changes:
            self.sim.auto_cycle = changes['auto_cycle']
        if 'cycle_sequence' in changes:
            self._sequence = self._parse_sequence(changes['cycle_sequence'])

    # -- inputs -----------------------------------------------------------------------

    def _on_setpoint(self, msg: Float64) -> None:
        try:
            self.sim.set_target(msg.data)
        except SafeLinkageError as exc:
            self.setpoints_refused += 1
            self.get_logger().warn(f'tensor_motor/setpoint refused: {exc}',
                                   throttle_duration_sec=1.0)

    def _on_start_impact(self, request: Trigger.Request,
                         response: Trigger.Response) -> Trigger.Response:
        # The cycle begins with its rest, so the preload controller, which reads the plan,
        # has rest_time to set the preload before the approach loads the linkage.
        response.success = self.sim.start_cycle(rest=True)
        response.message = (f'cycle started at t = {self.sim.t:.3f} s: approach at t = '
                            f'{self.sim.plan.segments[1].t0:.3f} s, contact at t = '
                            f'{self.sim.plan.segments[2].t1:.3f} s' if response.success
                            else f'a cycle is under way (phase {self.sim.phase}); set '
                                 'auto_cycle false to trigger each impact')
        return response

    def _on_reset(self, request: Trigger.Request,
                  response: Trigger.Response) -> Trigger.Response:
        self.sim.reset()
        self._next_marker = self.sim.t
        self.robot_state.reset(self.sim.t)
        response.success = True
        response.message = f'arm at rest in the start pose at t = {self.sim.t:.3f} s'
        return response

    def _on_lock(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        result = self.set_parameters([Parameter('linkage.locked', value=bool(request.data))])[0]
        response.success = result.successful
        response.message = ('linkage locked' if request.data else 'linkage free') \
            if result.successful else result.reason
        return response

    def _apply_sequence(self) -> None:
        if self._sequence:
            index = min(self.sim.cycle, len(self._sequence)) - 1
            locked = self._sequence[max(index, 0)]
            if locked != self.sim.locked:
                self.set_parameters([Parameter('linkage.locked', value=locked)])

    # -- the loop ---------------------------------------------------------------------

    def _tick(self) -> None:
        try:
            self._advance()
        except _rclpy.RCLError:
            # SIGINT or SIGTERM shut the context down at any moment, also while a tick
            # publishes its samples; spin ends right after. With the context valid it is an
            # error.
            if self.context.ok():
                raise

    def _advance(self) -> None:
        if self.rtf > 0:
            target = self._sim0 + (time.monotonic() - self._wall0) * self.rtf
            if target - self.sim.t > 0.25:
                # Far behind (the machine is busy): do not try to catch up in a burst.
                self._wall0, self._sim0 = time.monotonic(), self.sim.t
                target = self.sim.t + _MAX_CHUNK
            target = min(target, self.sim.t + _MAX_CHUNK)
            if target <= self.sim.t:
                return
        else:
            target = self.sim.t + _MAX_CHUNK
        block = self.sim.advance(target)
        self._publish_block(block)
        self.robot_state.publish(block)
        self.pub_clock.publish(Clock(clock=convert.stamp(self.sim.t)))
        if self.sim.plan_version != self._plan_version:
            self._publish_plan()
        if self.sim.cycle != self._cycle:
            self._cycle = self.sim.cycle
            self._apply_sequence()

    def _publish_block(self, block: SampleBlock) -> None:
        if not len(block):
            return
        joints, wrench, accel, twist = self._msgs
        cols = block.values
        c = {name: cols[:, i].tolist() for i, name in enumerate(SAMPLE_FIELDS)}
        coarse = block.coarse.tolist()
        self.published += len(block)
        for i, t in enumerate(block.t.tolist()):
            self.pub_accel.publish(convert.accel(accel, t, c['head_accel'][i], frames.HEAD))
            self.pub_wrench.publish(convert.wrench_vector(wrench, t, frames.tip_in_tip_frame(
                c['theta'][i], c['beta'][i], (0.0, c['contact_force'][i])), frames.TIP))
            self.pub_joints.publish(convert.joint_state(
                joints, t, (c['theta'][i], c['beta'][i], c['x_h'][i]),
                (c['theta_dot'][i], c['beta_dot'][i], c['x_h_dot'][i]),
                (c['base_torque'][i], c['linkage_torque'][i], c['neck_force'][i])))
            if coarse[i]:
                threshold = c['threshold'][i]
                self.pub_threshold.publish(Float64(
                    data=float(threshold) if math.isfinite(threshold) else math.inf))
                self.pub_motor.publish(Float64(data=c['preload'][i]))
                y = (c['theta'][i], c['beta'][i], 0.0, c['theta_dot'][i], c['beta_dot'][i], 0.0)
                self.pub_twist.publish(convert.twist_vector(twist, t, frames.to_world(
                    self.scenario.arm.plane, self._dyn.tip_velocity(y)), FRAME))
            if t >= self._next_marker:
                self._next_marker = t + 1.0 / self.marker_rate
                self.pub_markers.publish(self._markers(t, c, i))

    def _publish_state(self) -> None:
        self.pub_payload.publish(Float64(data=float(self.scenario.arm.payload)))
        self.pub_locked.publish(Bool(data=bool(self.sim.locked)))

    def _publish_plan(self) -> None:
        self._plan_version = self.sim.plan_version
        plan = self.sim.plan
        end = min(plan.end, self.sim.t + 60.0)
        points = plan.points(self.sim.t, end, 0.01)
        last = plan.segments[-1]
        if end == plan.end and last.coefficients is not None and (
                not points or points[-1][0] < end - 1e-9):
            # The plan's own end (the arm at rest in the start pose) is a point too: the
            # grid stops up to 10 ms short of it, where the load is still changing.
            points.append((end,) + tuple(last.evaluate(end)))
        self.pub_plan.publish(convert.plan_message(self.sim.t, points))
        self._publish_state()

    def _markers(self, t: float, c: dict, i: int) -> MarkerArray:
        arm = self.scenario.arm
        theta, beta, x_h = c['theta'][i], c['beta'][i], c['x_h'][i]

        def point(x: float, y: float) -> Point:
            # The core's plane in world axes (REP 103, z up).
            wx, wy, wz = frames.to_world(arm.plane, (x, y))
            return Point(x=wx, y=wy, z=wz)

        joint_xy = (arm.l1 * math.cos(theta), arm.l1 * math.sin(theta))
        tip_xy = (joint_xy[0] + arm.l2 * math.cos(theta + beta),
                  joint_xy[1] + arm.l2 * math.sin(theta + beta))
        joint, tip = point(*joint_xy), point(*tip_xy)
        stamp = convert.stamp(t)
        opened = abs(beta) > 1e-3

        def marker(mid: int, kind: int, scale: float, rgb: tuple) -> Marker:
            m = Marker()
            m.header.stamp = stamp
            m.header.frame_id = FRAME
            m.ns = 'safe_linkage'
            m.id = mid
            m.type = kind
            m.action = Marker.ADD
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = scale
            m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
            return m

        links = marker(0, Marker.LINE_LIST, 0.03, (0.6, 0.6, 0.7))
        links.points = [Point(), joint, joint, tip]
        hinge = marker(1, Marker.SPHERE, 0.05, (1.0, 0.3, 0.1) if opened else (0.2, 0.8, 0.2))
        hinge.pose.position = joint
        head = marker(2, Marker.SPHERE, 0.16, (0.95, 0.8, 0.6))
        head.pose.position = point(arm.l1 + arm.l2, x_h + frames.HEAD_RADIUS)
        arrow = marker(3, Marker.ARROW, 0.01, (0.9, 0.1, 0.1))
        arrow.scale.y = arrow.scale.z = 0.02
        length = 1e-4 * c['contact_force'][i]
        arrow.points = [tip, point(tip_xy[0], tip_xy[1] + length)]
        return MarkerArray(markers=[links, hinge, head, arrow])


def main(args=None) -> None:
    """Run the arm simulator (the Jazzy node pattern)."""
    run_node(ArmSim, args, executor=events_executor)


if __name__ == '__main__':
    main()
