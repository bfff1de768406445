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
integrator) and publishes ``/clock`` and every measurement stamped in simulated time. Its
own timers run on the steady clock, so ``use_sim_time:=true`` (set for every node of a
launch) does not make it wait for the ``/clock`` only it publishes. Run:
``ros2 run safe_linkage arm_sim --ros-args --params-file config/reference_arm.yaml``.

With a preload controller on the graph it waits at rest before each approach until the
controller says the preload is in place (``preload_controller/ready``, the interlock), and
holds the arm at rest at the end of the cycle when the controller's setpoints stop (the
watchdog). ``linkage/lock`` on an open linkage is deferred until it has closed. Its parts:
:mod:`~safe_linkage.core.hold`, :mod:`.block_cdr`, :mod:`.markers`, :mod:`.matching`.
"""

import collections
import math
import sys
import time
from typing import List, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as WallClock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from safe_linkage import names
from safe_linkage.core.errors import ParameterError, SafeLinkageError
from safe_linkage.core.hold import HoldDecision, HoldPolicy, HoldSettings, Readiness, RUNNING
from safe_linkage.core.levels import Level
from safe_linkage.core.live import LiveSimulator, SAMPLE_FIELDS, SampleBlock, SamplingSettings
from safe_linkage.core.motion import MotionSettings
from safe_linkage.nodes import convert, matching, topics
from safe_linkage.nodes.block_cdr import BlockEncoder, COARSE, FINE
from safe_linkage.nodes.markers import arm_markers
from safe_linkage.nodes.params import (declare_float, declare_scenario, declare_setting,
                                       describe, scenario_overrides, values_of)
from safe_linkage.nodes.robot_state import RobotStatePublisher
from safe_linkage.nodes.runner import events_executor, run_node, shutting_down_ok
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

__all__ = ['ArmSim', 'main']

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
_MAX_LAG = 2.0        # behind the wall clock by more than this, real time starts over [s]


class ArmSim(Node):
    """The simulated arm, linkage, tensor motor and head dummy, publishing in sim time."""

    def __init__(self, **kwargs) -> None:
        super().__init__(names.ARM_SIM, **kwargs)
        sampling = self._declare_parameters()
        self._awaited = [n.strip() for n in
                         self.get_parameter('start_after_subscribers').value.split(',')
                         if n.strip()]
        self._wait_began = time.monotonic()
        self._wait_warned = False
        self.sim = LiveSimulator(self.scenario, self._motion(), sampling,
                                 auto_cycle=self.get_parameter('auto_cycle').value)
        self.sim.set_target(self.get_parameter('preload').value)
        self._sequence = self._parse_sequence(self.get_parameter('cycle_sequence').value)
        self._encoder = BlockEncoder(self.scenario)
        self.hold = HoldPolicy(self._hold_settings())
        self._create_interfaces()
        self._steady = WallClock(clock_type=ClockType.STEADY_TIME)
        self._guard = RUNNING
        self._guard_sent = None
        self._lock_deferred = False
        self.robot_state = RobotStatePublisher(self)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._apply_sequence()

        self._plan_version = -1
        self._cycle = self.sim.cycle
        self._next_marker = 0.0
        self._wall0 = time.monotonic()
        self._sim0 = self.sim.t
        self.setpoints_refused = 0
        self.published = 0
        self._flushed = False
        self._publish_state()
        self._publish_plan()
        self.robot_state.publish_model(self.sim.t)
        self.timer = self.create_timer(_TICK if self.rtf > 0 else 0.001, self._tick,
                                       clock=self._steady)
        self.guard_timer = self.create_timer(1.0, self._guard_tick, clock=self._steady)
        self._log_start()

    def _declare_parameters(self) -> SamplingSettings:
        """Declare every parameter (the scenario's too); return the sampling settings."""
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
        declare_setting(self, 'interlock', HoldSettings, 'interlock',
                        'while a preload controller is on the graph, wait at rest before each '
                        'approach until preload_controller/ready says the preload is in '
                        'place; false for experiments')
        declare_setting(self, 'setpoint_timeout', HoldSettings, 'setpoint_timeout')
        self.declare_parameter('cycle_sequence', '', describe(
            'linkage state for successive cycles, e.g. "locked,free" (then kept); empty leaves '
            'it to linkage.locked and linkage/lock', kind=str,
            constraints="comma-separated 'locked' or 'free'"))
        sampling = SamplingSettings(
            fine_rate=declare_setting(
                self, 'contact_rate', SamplingSettings, 'fine_rate',
                'sample rate of head/accel and contact/wrench in and near contact (the other '
                'measurement topics keep sample_rate)', read_only=True,
                constraints='a multiple of sample_rate'),
            coarse_rate=declare_setting(self, 'sample_rate', SamplingSettings, 'coarse_rate',
                                        read_only=True),
            contact_margin=declare_setting(self, 'contact_margin', SamplingSettings,
                                           'contact_margin', read_only=True))
        self.marker_rate = declare_float(self, 'marker_rate', 30.0,
                                         'visualization_markers rate in simulated time', 'Hz',
                                         1.0, 1000.0, read_only=True)
        self.declare_parameter('start_after_subscribers', '', describe(
            'comma-separated node names (e.g. "impact_monitor,bag_recorder"): the simulation '
            'starts once each of them subscribes to head/accel and contact/wrench and every '
            "subscription of this node's topics seen has matched, so they miss no sample; "
            'a wait longer than 5 s is WARN on /diagnostics, naming whom it waits for; empty '
            'starts at once', kind=str, read_only=True))
        return sampling

    def _create_interfaces(self) -> None:
        """Create the publishers, subscriptions and services."""
        # Messages published per topic (absolute names): what a subscriber should have.
        self.counts = collections.Counter()
        self.pub_clock = self.create_publisher(Clock, names.CLOCK, topics.CLOCK_QOS)
        q = topics.MEASUREMENT_QOS
        self.pub_joints = self.create_publisher(JointState, names.JOINT_STATES, q)
        self.pub_wrench = self.create_publisher(WrenchStamped, names.CONTACT_WRENCH, q)
        self.pub_accel = self.create_publisher(AccelStamped, names.HEAD_ACCEL, q)
        self.pub_threshold = self.create_publisher(Float64, names.LINKAGE_THRESHOLD, q)
        self.pub_motor = self.create_publisher(Float64, names.MOTOR_POSITION, q)
        self.pub_motor_state = self.create_publisher(JointState, names.MOTOR_STATE, q)
        self.pub_twist = self.create_publisher(TwistStamped, names.TIP_TWIST, q)
        self.pub_linkage_state = self.create_publisher(DiagnosticArray, names.LINKAGE_STATE, q)
        self._pubs = {key: (pub, pub.topic_name) for key, pub in (
            ('accel', self.pub_accel), ('wrench', self.pub_wrench), ('joints', self.pub_joints),
            ('threshold', self.pub_threshold), ('motor', self.pub_motor),
            ('motor_state', self.pub_motor_state), ('twist', self.pub_twist),
            ('linkage_state', self.pub_linkage_state))}
        self.pub_payload = self.create_publisher(Float64, names.ARM_PAYLOAD, topics.STATE_QOS)
        self.pub_locked = self.create_publisher(Bool, names.LINKAGE_LOCKED, topics.STATE_QOS)
        self.pub_plan = self.create_publisher(JointTrajectory, names.MOTION_PLAN,
                                              topics.STATE_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, names.MARKERS,
                                                 topics.COMMAND_QOS)
        self.create_subscription(Float64, names.MOTOR_SETPOINT, self._on_setpoint,
                                 topics.COMMAND_QOS)
        self.create_service(Trigger, names.START_IMPACT, self._on_start_impact)
        self.create_service(Trigger, names.RESET, self._on_reset)
        self.create_service(SetBool, names.LINKAGE_LOCK_SERVICE, self._on_lock)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                              topics.COMMAND_QOS)
        self.create_subscription(DiagnosticStatus, names.CONTROLLER_READY, self._on_ready,
                                 topics.STATE_QOS)

    def _log_start(self) -> None:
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
            # What the simulator's set_target and set_scenario would refuse, checked before
            # anything changes (they change the simulator as they check).
            link = scenario.linkage
            preload = changes.get('preload', self.sim.target)
            if preload > link.max_preload:
                raise ParameterError('preload', 'm', preload, f'[0, {link.max_preload:g}]',
                                     'the usable compression of the spring, '
                                     'linkage.max_preload')
            # The motor may still be on its way from a higher preload: the spring holds that.
            held = self.sim.preload
            if 'linkage.max_preload' in changes and link.max_preload < held:
                raise ParameterError('linkage.max_preload', 'm', link.max_preload,
                                     f'[{held:g}, {link.spring_free_length:g})',
                                     'at least the preload the spring holds now')
            self._motion(changes).start_angle(scenario.arm.l1 + scenario.arm.l2)
            if 'cycle_sequence' in changes:
                self._parse_sequence(changes['cycle_sequence'])
            self._hold_settings(changes)
            if changes.get('linkage.locked') is True and not self.sim.locked \
                    and not self.sim.closed:
                raise SafeLinkageError(
                    f'linkage.locked = True is refused now: {self._open_text()}; '
                    'linkage/lock defers the lock until the linkage has closed')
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
            self._encoder.set_scenario(self.scenario)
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
                self.timer = self.create_timer(_TICK if self.rtf > 0 else 0.001, self._tick,
                                               clock=self._steady)
        if 'auto_cycle' in changes:
            self.sim.auto_cycle = changes['auto_cycle']
        if 'cycle_sequence' in changes:
            self._sequence = self._parse_sequence(changes['cycle_sequence'])
        if 'interlock' in changes or 'setpoint_timeout' in changes:
            self.hold.settings = self._hold_settings()

    def _hold_settings(self, changes: dict = None) -> HoldSettings:
        values = {k: self.get_parameter(k).value for k in ('interlock', 'setpoint_timeout')}
        values.update({k: v for k, v in (changes or {}).items() if k in values})
        return HoldSettings(**values)

    # -- inputs -----------------------------------------------------------------------

    def _on_setpoint(self, msg: Float64) -> None:
        self.hold.on_setpoint(time.monotonic())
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
        refusal = self.hold.refusal(self._controller_present())
        if refusal:
            response.success = False
            response.message = refusal
            return response
        response.success = self.sim.start_cycle(rest=True)
        response.message = (f'cycle started at t = {self.sim.t:.3f} s: approach at t = '
                            f'{self.sim.plan.segments[1].t0:.3f} s, contact at t = '
                            f'{self.sim.plan.segments[2].t1:.3f} s' if response.success
                            else f'a cycle is under way (phase {self.sim.phase}); set '
                                 'auto_cycle false to trigger each impact')
        wait = self.hold.hold_reason(time.monotonic(), self._controller_present())
        if wait:
            response.message += f'; {wait}'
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
        if request.data and not self.sim.locked and not self.sim.closed:
            # A bolt cannot go in while the faces are apart: the lock waits for the linkage
            # to close (checked after every integration step).
            text = self._open_text()
            self.sim.request_lock(True)
            self._lock_deferred = True
            response.success = True
            response.message = f'lock deferred: {text}; it locks when the linkage has closed'
            self.get_logger().warn(response.message)
            return response
        self.sim.lock_pending = None
        self._lock_deferred = False
        result = self.set_parameters([Parameter('linkage.locked', value=bool(request.data))])[0]
        response.success = result.successful
        response.message = ('linkage locked' if request.data else 'linkage free') \
            if result.successful else result.reason
        return response

    def _open_text(self) -> str:
        row = self.sim.current()
        beta = row[SAMPLE_FIELDS.index('beta')]
        flex = row[SAMPLE_FIELDS.index('threshold')] / self.scenario.linkage.structural_stiffness
        return (f'the linkage is open (|beta| = {abs(beta):.4g} rad beyond its structural '
                f'flex {flex:.4g} rad)')

    # -- interlock and watchdog -------------------------------------------------------

    def _on_ready(self, msg: DiagnosticStatus) -> None:
        stamp = math.nan
        for kv in msg.values:
            if kv.key == 'plan_stamp':
                stamp = float(kv.value)
        self.hold.on_readiness(Readiness(
            int(Level.of(msg.level)), msg.message, stamp))

    def _controller_present(self) -> bool:
        return self.count_publishers(names.CONTROLLER_READY) > 0

    def _guard_step(self) -> None:
        """Before each simulation step: hold at rest or not, and report the change."""
        decision = self.hold.decide(time.monotonic(), self._controller_present(),
                                    self.sim.phase == 'rest', self._lock_deferred,
                                    self.sim.locked)
        self.sim.hold_at_rest = decision.hold_at_rest
        if decision.apply_lock:
            self._lock_deferred = False
            self.set_parameters([Parameter('linkage.locked', value=True)])
            self.get_logger().info('deferred lock applied: the linkage has closed')
        self._report(decision)

    def _report(self, decision: HoldDecision) -> None:
        """Keep the decision; publish it at once on a change of level (else once a second)."""
        self._guard = decision
        if decision.level != self._guard_sent:
            self._publish_guard()

    def _guard_tick(self) -> None:
        with shutting_down_ok(self):
            self._publish_guard()

    def _publish_guard(self) -> None:
        decision = self._guard
        self._guard_sent = decision.level
        values = {'phase': self.sim.phase, 'holding_at_rest': decision.holding,
                  **self.hold.values(time.monotonic(), self._controller_present()),
                  'holds': self.sim.holds,
                  'motor_position_m': float(self.sim.preload),
                  'motor_target_m': float(self.sim.target),
                  'locked': bool(self.sim.locked), 'lock_deferred': self._lock_deferred,
                  'waiting_for_subscribers': ', '.join(self._awaited)}
        msg = DiagnosticArray()
        msg.header.stamp = convert.stamp(self.sim.t)
        msg.status = [convert.status(names.ARM_SIM, decision.level, decision.message, values)]
        self._send(self.pub_diag, msg)

    def _apply_sequence(self) -> None:
        if self._sequence:
            index = min(self.sim.cycle, len(self._sequence)) - 1
            locked = self._sequence[max(index, 0)]
            if locked != self.sim.locked:
                self.set_parameters([Parameter('linkage.locked', value=locked)])

    # -- the loop ---------------------------------------------------------------------

    def _tick(self) -> None:
        # SIGINT or SIGTERM shut the context down at any moment, also while a tick publishes
        # its samples; spin ends right after.
        with shutting_down_ok(self):
            if self._awaited and not self._subscribed():
                return
            self._guard_step()
            self._advance()

    def waiting_for(self, nodes: Sequence[str], topics: Sequence[str] = ()) -> str:
        """
        Return whom the start still waits for, in words, or '' when nobody.

        Parameters
        ----------
        nodes
            Node names that must subscribe to every one of ``topics``.
        topics
            Topic names (absolute) of this node's publishers; empty: head/accel and
            contact/wrench.

        Returns
        -------
        str
            As :func:`.matching.waiting_for`.

        """
        return matching.waiting_for(self, nodes, topics or (
            self.pub_accel.topic_name, self.pub_wrench.topic_name))

    def _subscribed(self) -> bool:
        """Return whether the awaited nodes are there; else say whom it waits for."""
        reason = self.waiting_for(self._awaited)
        waited = time.monotonic() - self._wait_began
        if not reason:
            self.get_logger().info(f'{", ".join(self._awaited)} subscribed: starting at t = '
                                   f'{self.sim.t:.3f} s')
            self._awaited = []
            self._wall0, self._sim0 = time.monotonic(), self.sim.t
            self._guard = RUNNING
            self._publish_guard()
            return True
        decision = HoldPolicy.waiting(reason, waited)
        if decision.level != RUNNING.level and not self._wait_warned:
            self._wait_warned = True
            self.get_logger().warn(decision.message)
        self._report(decision)
        return False

    def _advance(self) -> None:
        if self.rtf > 0:
            target = self._sim0 + (time.monotonic() - self._wall0) * self.rtf
            if target - self.sim.t > _MAX_LAG:
                # Far behind (the machine was stopped or very busy): do not try to catch up.
                # Less than that (a contact stretch that took longer than real time) is made
                # up over the next ticks, so that simulated time keeps up with the wall clock.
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
        self._send(self.pub_clock, Clock(clock=convert.stamp(self.sim.t)))
        if self.sim.plan_version != self._plan_version:
            self._publish_plan()
        if self.sim.cycle != self._cycle:
            self._cycle = self.sim.cycle
            self._apply_sequence()

    def _publish_block(self, block: SampleBlock) -> None:
        """
        Publish a block of samples, each sample's messages in one order.

        The messages are encoded for the whole block at once (:mod:`.block_cdr`) and
        published as bytes: rclpy's own conversion of a Python message costs several times
        more than the publishing itself, and in contact there are 20,000 samples a second.
        """
        n = len(block)
        if not n:
            return
        self.published += n
        rows = self._encoder.encode(block)
        coarse = block.coarse.tolist()
        pubs = self._pubs
        fine_pubs = tuple((pubs[k][0], rows[k], pubs[k][1]) for k in FINE)
        # The stamped context (linkage_state, tensor_motor/joint_states, tip/twist) of a
        # sample goes out with its other coarse topics: a monitor reads it by stamp.
        coarse_pubs = tuple((pubs[k][0], rows[k], pubs[k][1]) for k in COARSE)
        times = block.t.tolist()
        counts = self.counts
        k = 0
        for i in range(n):
            for pub, data, name in fine_pubs:
                pub.publish(data[i])
                counts[name] += 1
            if coarse[i]:
                for pub, data, name in coarse_pubs:
                    pub.publish(data[k])
                    counts[name] += 1
                k += 1
            if times[i] >= self._next_marker:
                self._next_marker = times[i] + 1.0 / self.marker_rate
                self._send(self.pub_markers, self._markers(block, i))
        counts['contact_samples'] += int(np.count_nonzero(block.column('contact_force') > 0.0))

    def flush(self) -> None:
        """
        Wait (up to 10 s in all) until every reliable reader has what was published.

        What was published but not yet acknowledged would go with the publishers. Called
        after a stop, before the node is destroyed, while rclpy is still up (run_node's
        ``before_destroy``; bringup keeps its context up too): once rclpy is shut down the
        wait cannot be made.
        """
        matching.wait_acked(self, [pub for pub, _ in self._pubs.values()], 10.0)
        self._flushed = True

    def destroy_node(self) -> None:
        """Say how many messages went out on each measurement topic, then destroy the node."""
        line = 'arm_sim: published ' + ', '.join(
            f'{topic} {count}' for topic, count in sorted(self.counts.items()))
        if self.context.ok():
            self.get_logger().info(line)
        else:  # rclpy is shut down and /rosout is gone
            print(f'[arm_sim] {line}', file=sys.stderr, flush=True)
        if not self._flushed and self.context.ok():
            self.flush()
        super().destroy_node()

    def _send(self, pub, msg) -> None:
        """Publish one message and count it (the measurement blocks count their own)."""
        pub.publish(msg)
        self.counts[pub.topic_name] += 1

    def _publish_state(self) -> None:
        self._send(self.pub_payload, Float64(data=float(self.scenario.arm.payload)))
        self._send(self.pub_locked, Bool(data=bool(self.sim.locked)))

    def _publish_plan(self) -> None:
        self._plan_version = self.sim.plan_version
        self.hold.on_plan(convert.seconds(convert.stamp(self.sim.t)))
        plan = self.sim.plan
        end = min(plan.end, self.sim.t + 60.0)
        points = plan.points(self.sim.t, end, 0.01)
        last = plan.segments[-1]
        if end == plan.end and last.coefficients is not None and (
                not points or points[-1][0] < end - 1e-9):
            # The plan's own end (the arm at rest in the start pose) is a point too: the
            # grid stops up to 10 ms short of it, where the load is still changing.
            points.append((end,) + tuple(last.evaluate(end)))
        self._send(self.pub_plan, convert.plan_message(self.sim.t, points))
        self._publish_state()

    def _markers(self, block: SampleBlock, i: int) -> MarkerArray:
        theta, beta, x_h, force = (float(block.column(name)[i]) for name in (
            'theta', 'beta', 'x_h', 'contact_force'))
        return arm_markers(self.scenario.arm, float(block.t[i]), theta, beta, x_h, force)


def main(args=None) -> None:
    """Run the arm simulator (the Jazzy node pattern)."""
    run_node(ArmSim, args, executor=events_executor, before_destroy=ArmSim.flush)


if __name__ == '__main__':
    main()
