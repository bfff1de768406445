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
``impact_monitor``: HIC36, HIC15 and peak contact force of every impact, live from the topics.

It feeds the head acceleration and the contact force to the core's event detector (the same
one ``safe-linkage analyze`` runs over bags), which pairs them by their stamps whatever
order they arrive in, up to ``max_delay``; it publishes one ``impact/report`` per event,
with the data quality of both streams and what is missing, and its own status on
``/diagnostics`` about once a second and at once when the level changes: a stream absent,
stalled or behind the other beyond the bound is WARN, naming the topic and its age. The
acceleration may be ``AccelStamped``, ``Imu`` or ``Vector3Stamped`` in m/s² or g, the force
``WrenchStamped`` or ``Vector3Stamped``, with an optional SAE J211 CFC filter: the options
of ``safe-linkage analyze``. Stopped by SIGINT or SIGTERM during a contact, it reports the
open event as truncated before it goes.

An impact's context (tip speed, preload x_so, threshold, payload, lock) is the value each
had at the impact's start stamp, held from the stamped streams ``tip/twist``,
``tensor_motor/joint_states`` and ``linkage/state`` (:mod:`safe_linkage.core.context`, as
``safe-linkage analyze`` reads it), never what arrived last: a report waits until every
context stream that has a publisher has passed its start, at most until the contact
streams are ``max_delay`` past its end (or ``event_timeout`` without any message); a
report made without one of them says so in its ``problems``.

Every report carries the impact's ISO/TS 15066 assessment (``pfl.*``, from
:mod:`safe_linkage.core.pfl_measured`, as ``analyze`` writes it) and the Prasad–Mertz
``ais3_risk`` from HIC36, for the body region of ``pfl_region`` in ``pfl_limits``, the
pressure over ``pfl_contact_area``; an impact over the region's limits is WARN. Transient
contact with the skull, the forehead or the face is reported ``not permissible`` whatever
the force (the standard gives no transient values for them), with how it compares with
their quasi-static values.
"""

from collections import deque
from dataclasses import replace
import math
import sys
import time
from typing import Deque, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from safe_linkage import names
from safe_linkage.core.context import ImpactContext
from safe_linkage.core.errors import ParameterError
from safe_linkage.core.events import DetectorSettings, EventDetector, ImpactEvent
from safe_linkage.core.injury import ACCEL_UNITS
from safe_linkage.core.levels import Level, OK, WARN
from safe_linkage.core.pfl import BodyRegion
from safe_linkage.core.pfl_measured import (CONTACT_AREA, CONTACT_AREA_RANGE,
                                            measured_assessment, measured_region, MeasuredPfl,
                                            report_values)
from safe_linkage.core.report import event_level, event_values, ImpactLimits
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.params import (declare, declare_float, declare_pfl, describe,
                                       PFL_PARAMETERS, pfl_values, values_of)
from safe_linkage.nodes.runner import events_executor, run_node
from sensor_msgs.msg import JointState

__all__ = ['ImpactMonitor', 'main']

_DIAGNOSTICS_PERIOD = 1.0  # s of wall time between /diagnostics statuses at a steady level
_CHECK_PERIOD = 0.1  # s of wall time between checks of the streams
_RESTART_KEYS = ('force_on', 'force_off', 'merge_window', 'max_delay', 'min_accel_rate')
_CONTEXT_HORIZON = 30.0  # s of stamp time of context samples kept (an event lasts < 5 s)
# The ROS parameter of each DetectorSettings field: the core names the quantity, a refusal
# names the parameter the user set.
_DETECTOR_PARAMETERS = {'on_threshold': 'force_on', 'off_threshold': 'force_off',
                        'merge_window': 'merge_window', 'max_delay': 'max_delay',
                        'min_accel_rate': 'min_accel_rate', 'cfc': 'cfc'}


class _StreamWatch:
    """Arrivals of one input stream, for its status on /diagnostics."""

    def __init__(self, topic: str, kind: str) -> None:
        self.topic = topic
        self.kind = kind
        self.messages = 0
        self.lost = 0  # messages the middleware says will never arrive
        self.arrived = None  # monotonic time of the last message
        self.stamp = -math.inf  # newest stamp
        self.window: Deque[float] = deque(maxlen=100_000)  # stamps since the last status

    def seen(self, stamp: float) -> None:
        self.messages += 1
        self.arrived = time.monotonic()
        self.window.append(stamp)
        if stamp > self.stamp:
            self.stamp = stamp

    def rate(self) -> float:
        """Return the rate of the stamps seen since the last call [Hz], NaN if too few."""
        stamps = list(self.window)
        self.window.clear()
        if len(stamps) < 2 or max(stamps) <= min(stamps):
            return math.nan
        return (len(stamps) - 1) / (max(stamps) - min(stamps))


class ImpactMonitor(Node):
    """Detects impacts and reports their injury figures, and what keeps it from them."""

    def __init__(self, **kwargs) -> None:
        super().__init__(names.IMPACT_MONITOR, **kwargs)
        self._declare_parameters()
        self.pfl_region = self._pfl_region()
        self._accel_kind = self._choice('accel_type', 'AccelStamped', convert.ACCEL_MESSAGES,
                                        'message type of head/accel')
        self._force_kind = self._choice('force_type', 'WrenchStamped', convert.FORCE_MESSAGES,
                                        'message type of contact/wrench (its force '
                                        'magnitude is used)')
        units = self._choice('units', 'mps2', ACCEL_UNITS, 'unit of the head acceleration: mps2 '
                             '(m/s²) or g')
        self._scale = ACCEL_UNITS[units]
        self.limits()   # consistent limits from the start, as at every change
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.detector = EventDetector(self._settings())
        self.events: Deque[ImpactEvent] = deque(maxlen=1000)
        self.recent_reports: Deque[dict] = deque(maxlen=1000)
        self.reports = 0
        self._held: List[ImpactEvent] = []   # closed, waiting for their context
        self._started = time.monotonic()
        self._last_impact: Optional[Tuple[bytes, str, dict]] = None
        self._level: Optional[bytes] = None
        self._published_at = -math.inf
        self.pub_report = self.create_publisher(DiagnosticArray, names.IMPACT_REPORT,
                                                topics.REPORT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                              topics.COMMAND_QOS)
        self._subscribe()
        # Wall-clock checks: a stalled stream must be seen even when /clock stalls too.
        self.create_timer(_CHECK_PERIOD, self._check,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _declare_parameters(self) -> None:
        """
        Declare the detector's, the limits' and the ISO/TS 15066 parameters.

        Each default is the core's own, written once: ``DetectorSettings``' and
        ``ImpactLimits``' fields.
        """
        det, lim = DetectorSettings(), ImpactLimits()
        declare_float(self, 'force_on', det.on_threshold,
                      'contact force above which an impact starts', 'N', 0.0, 1e6,
                      constraints='greater than 0 and than force_off')
        declare_float(self, 'force_off', det.off_threshold,
                      'contact force below which a contact ends', 'N', 0.0, 1e6,
                      constraints='at most force_on')
        declare_float(self, 'merge_window', det.merge_window,
                      'a contact this soon after the last one belongs to the same impact', 's',
                      0.0, 10.0)
        declare_float(self, 'hic36_warn', lim.hic36_warn, 'HIC36 above which an impact is WARN',
                      '', 0.0, 1e6)
        declare_float(self, 'hic36_error', lim.hic36_error,
                      'HIC36 above which an impact is ERROR', '', 0.0, 1e6)
        declare_float(self, 'peak_force_warn', lim.peak_force_warn,
                      'peak contact force above which an impact is WARN (site-specific)', 'N',
                      0.0, 1e7)
        declare_float(self, 'peak_force_error', lim.peak_force_error,
                      'peak contact force above which an impact is ERROR (site-specific)', 'N',
                      0.0, 1e7)
        declare_float(self, 'max_delay', det.max_delay,
                      'how far (in stamp time) one stream may lag the other and still be '
                      'paired; an impact waits this long for the later stream', 's', 0.0, 10.0)
        declare_float(self, 'stream_timeout', 0.5,
                      'wall-clock time without a message after which a stream is stalled '
                      '(WARN)', 's', 0.01, 60.0, constraints='wall clock')
        declare_float(self, 'event_timeout', 5.0,
                      'wall-clock time without a message on either stream after which an open '
                      'impact is closed with what arrived', 's', 0.1, 600.0,
                      constraints='wall clock')
        declare_float(self, 'min_accel_rate', det.min_accel_rate,
                      'head acceleration sample rate below which an impact is WARN (SAE J211: '
                      '10 kHz for CFC 1000)', 'Hz', 0.0, 1e7)
        declare_float(self, 'cfc', 0.0,
                      'SAE J211 channel frequency class the head acceleration is filtered '
                      'with, zero phase, per impact; 0: no filter', 'Hz', 0.0, 1e5,
                      read_only=True, constraints='0 or the class, e.g. 1000')
        declare_pfl(self, 'body region every impact is assessed against (ISO/TS 15066), a '
                    'key of the limits file; empty: its default_region (skull_forehead)',
                    'a region of pfl_limits')
        declare_float(self, 'pfl_contact_area', CONTACT_AREA,
                      'contact area the peak force is spread over for the ISO/TS 15066 '
                      "pressure (a force sensor measures none: the cover's, cover.area)",
                      'm²', *CONTACT_AREA_RANGE)

    def _subscribe(self) -> None:
        """Subscribe to the context streams, then to the contact streams."""
        q = topics.MEASUREMENT_QOS
        # The context streams first: a simulator that starts once this node takes the contact
        # streams (start_after_subscribers) finds these matched too.
        self._context_subs = [
            self.create_subscription(TwistStamped, names.TIP_TWIST, self._on_twist, q),
            self.create_subscription(JointState, names.MOTOR_STATE, self._on_motor_state, q),
            self.create_subscription(DiagnosticArray, names.LINKAGE_STATE,
                                     self._on_linkage_state, q)]
        twist, motor, state = (sub.topic_name for sub in self._context_subs)
        self.impact_context = ImpactContext(
            {twist: ('impact_speed_mps',), motor: ('preload_m',),
             state: ('threshold_nm', 'payload_kg', 'locked')}, horizon=_CONTEXT_HORIZON)
        accel_cls, self._accel_path = convert.ACCEL_MESSAGES[self._accel_kind]
        force_cls, self._force_path = convert.FORCE_MESSAGES[self._force_kind]
        accel_sub = self.create_subscription(
            accel_cls, names.HEAD_ACCEL, self._on_accel, q,
            event_callbacks=SubscriptionEventCallbacks(message_lost=self._lost('accel')))
        force_sub = self.create_subscription(
            force_cls, names.CONTACT_WRENCH, self._on_wrench, q,
            event_callbacks=SubscriptionEventCallbacks(message_lost=self._lost('force')))
        self._watch = {'force': _StreamWatch(force_sub.topic_name, self._force_kind),
                       'accel': _StreamWatch(accel_sub.topic_name, self._accel_kind)}

    def _lost(self, name: str):
        def on_lost(info) -> None:
            # Samples a writer dropped before this reader took them: the figures of an
            # impact they belonged to are not whole. Said at once, and for the rest of the run.
            self._watch[name].lost = info.total_count
            self._publish_status(force=True)
        return on_lost

    def _choice(self, name: str, default: str, choices, description: str) -> str:
        names = ', '.join(repr(c) for c in choices)
        value = declare(self, name, default, describe(
            description, kind=str, read_only=True, constraints=f'one of {names}'))
        if value not in choices:
            raise ParameterError(name, '', value, f'one of {names}')
        return value

    def _settings(self, changes: Optional[dict] = None) -> DetectorSettings:
        """
        Return the detector's settings with ``changes``; a refusal names the parameter.

        ``None``: the parameters as they are (at start-up, where both thresholds may have
        been given, force_off is the one said to be outside its range).
        """
        start_up, changes = changes is None, changes or {}

        def get(name):
            return changes.get(name, self.get_parameter(name).value)

        cfc = get('cfc')
        try:
            return DetectorSettings(on_threshold=get('force_on'),
                                    off_threshold=get('force_off'),
                                    merge_window=get('merge_window'),
                                    max_delay=get('max_delay'),
                                    min_accel_rate=get('min_accel_rate'),
                                    cfc=cfc if cfc > 0.0 else None)
        except ParameterError as exc:
            raise self._as_parameter(exc, get('force_on'), get('force_off'),
                                     start_up or 'force_off' in changes) from None

    def _as_parameter(self, exc: ParameterError, on: float, off: float,
                      off_set: bool) -> ParameterError:
        """Return the core's refusal of a settings field as the refusal of its parameter."""
        if exc.quantity == 'on_threshold' or (exc.quantity == 'off_threshold' and not off_set):
            # The core checks force_off against force_on; set alone (or to 0), force_on is the
            # one refused, from force_off (above 0) to the top of its descriptor's range.
            top = self.describe_parameter('force_on').floating_point_range[0].to_value
            if off > 0.0:
                return ParameterError('force_on', 'N', on, f'[{off:g}, {top:g}]',
                                      'at least force_off')
            return ParameterError('force_on', 'N', on, f'(0, {top:g}]')
        reason = exc.reason or ('at most force_on' if exc.quantity == 'off_threshold' else None)
        return ParameterError(_DETECTOR_PARAMETERS.get(exc.quantity, exc.quantity), exc.unit,
                              exc.value, exc.valid_range, reason)

    def _pfl_region(self, changes: Optional[dict] = None) -> BodyRegion:
        """Return the body region assessed (with ``changes``); a refusal names the parameter."""
        get = pfl_values(self, changes)
        return measured_region(get['limits'], get['region'], get['area'], PFL_PARAMETERS)

    def limits(self, changes: Optional[dict] = None) -> ImpactLimits:
        """Return the HIC36 and peak-force limits in force (with ``changes``)."""
        changes = changes or {}
        return ImpactLimits(**{k: changes.get(k, self.get_parameter(k).value) for k in
                               ('hic36_warn', 'hic36_error', 'peak_force_warn',
                                'peak_force_error')})

    def _validate(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = values_of(parameters)
        try:
            self._settings(changes)
            self.limits(changes)
            if set(PFL_PARAMETERS.values()) & set(changes):
                self._pfl_region(changes)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: List[Parameter]) -> None:
        changed = set(values_of(parameters))
        if set(_RESTART_KEYS) & changed:
            # The detector's thresholds hold from the next event on.
            self.detector.settings = self._settings()
        if set(PFL_PARAMETERS.values()) & changed:
            self.pfl_region = self._pfl_region()   # from the next report on

    def close(self, reason: str = '') -> List[ImpactEvent]:
        """
        Report the events still open (the end of the data or a stop; truncated if in contact).

        Parameters
        ----------
        reason
            Why they are closed now, for the reports' problems.

        Returns
        -------
        list of ImpactEvent
            The events reported.

        """
        self._hold(self.detector.flush(reason))
        return self._release(force=True)

    def stop(self) -> None:
        """Report what is open as truncated and wait for the reports to be delivered."""
        events = self.close('monitor stopped during the impact')
        self._publish_status(force=True)
        line = 'impact_monitor: took ' + ', '.join(
            f'{w.topic} {w.messages}' for w in self._watch.values())
        print(f'[impact_monitor] {line}', file=sys.stderr, flush=True)
        if events:
            self.pub_report.wait_for_all_acked(Duration(seconds=2.0))

    # -- inputs -------------------------------------------------------------------------

    def _on_accel(self, msg) -> None:
        v = convert.vector(msg, self._accel_path)
        t = convert.seconds(msg.header.stamp)
        self._watch['accel'].seen(t)
        s = self._scale
        self._hold(self.detector.add_accel(t, (v[0] * s, v[1] * s, v[2] * s)))
        self._release()

    def _on_wrench(self, msg) -> None:
        f = convert.vector(msg, self._force_path)
        t = convert.seconds(msg.header.stamp)
        self._watch['force'].seen(t)
        self._hold(self.detector.add_force(t, math.sqrt(f[0] * f[0] + f[1] * f[1]
                                                        + f[2] * f[2])))
        self._release()

    def _on_twist(self, msg: TwistStamped) -> None:
        self._context_sample(self._context_subs[0], msg.header.stamp,
                             convert.twist_context(msg))

    def _on_motor_state(self, msg: JointState) -> None:
        self._context_sample(self._context_subs[1], msg.header.stamp,
                             convert.motor_context(msg))

    def _on_linkage_state(self, msg: DiagnosticArray) -> None:
        self._context_sample(self._context_subs[2], msg.header.stamp,
                             convert.linkage_state_context(msg))

    def _context_sample(self, sub, stamp, values: dict) -> None:
        if values:
            self.impact_context.add(sub.topic_name, convert.seconds(stamp), values)
            self._release()

    # -- the streams' status --------------------------------------------------------------

    def stream_problems(self) -> List[str]:
        """Return what is wrong with the input streams now, naming topic and age."""
        out = []
        now = time.monotonic()
        timeout = self.get_parameter('stream_timeout').value
        bound = self.get_parameter('max_delay').value
        watches = self._watch
        for name, other in (('force', 'accel'), ('accel', 'force')):
            w, o = watches[name], watches[other]
            if w.lost:
                out.append(f'{w.topic}: {w.lost} messages lost on the way (never arrived)')
            if w.arrived is None:
                if now - self._started > timeout:
                    out.append(f'{w.topic}: no message in {now - self._started:.1f} s since '
                               f'the start (absent)')
                continue
            silent = now - w.arrived
            if silent > timeout:
                out.append(f'{w.topic}: stalled, last message {silent:.1f} s ago (stamp '
                           f'{w.stamp:.6f} s)')
            lag = o.stamp - w.stamp
            if o.arrived is not None and lag > bound:
                out.append(f'{w.topic}: {lag:.3f} s behind {o.topic} in stamp time '
                           f'(max_delay = {bound:g} s)')
        return out

    def _check(self) -> None:
        timeout = self.get_parameter('event_timeout').value
        now = time.monotonic()
        if (self.detector.in_event or self._held) and all(
                w.arrived is None or now - w.arrived > timeout for w in self._watch.values()):
            self.close(f'no message on either stream for {timeout:g} s (event_timeout): '
                       f'closed with what arrived')
        self._publish_status()

    def _publish_status(self, force: bool = False) -> None:
        problems = self.stream_problems()
        level = WARN if problems else OK
        now = time.monotonic()
        if not force and level == self._level and now - self._published_at < \
                _DIAGNOSTICS_PERIOD:
            return
        self._level = level
        self._published_at = now
        clock_now = self.get_clock().now().nanoseconds * 1e-9
        values = {}
        buffered = dict(zip(('force', 'accel'), self.detector.buffered))
        counts = {'force': self.detector.force_counts, 'accel': self.detector.accel_counts}
        for name, w in self._watch.items():
            c = counts[name]
            values.update({
                f'{name}_topic': w.topic, f'{name}_type': w.kind,
                f'{name}_messages': w.messages, f'{name}_lost': w.lost,
                f'{name}_rate_hz': w.rate(),
                f'{name}_last_stamp_s': w.stamp,
                f'{name}_age_s': clock_now - w.stamp,
                f'{name}_silent_s': math.nan if w.arrived is None else now - w.arrived,
                f'{name}_buffered': buffered[name],
                f'{name}_out_of_order': c.out_of_order, f'{name}_duplicated': c.duplicated,
                f'{name}_not_finite': c.not_finite})
        values['event_open'] = self.detector.in_event
        values['reports_waiting_for_context'] = len(self._held)
        values['reports'] = self.reports
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        streams = convert.status('impact_monitor: streams', level,
                                 '; '.join(problems) or 'both streams arriving', values)
        impact_level, line, judged = self._last_impact or (OK,
                                                           'no impact yet', {})
        impact = convert.status('impact_monitor: last impact', impact_level, line, judged)
        msg.status = [streams, impact]
        self.pub_diag.publish(msg)

    # -- reports --------------------------------------------------------------------------

    def _hold(self, events: List[ImpactEvent]) -> None:
        """Keep closed events until their context is there (see :meth:`_release`)."""
        self._held.extend(events)

    def _release(self, force: bool = False) -> List[ImpactEvent]:
        """
        Report the held events whose context has come, in their order; return them.

        An event waits while a context stream with a publisher (or samples seen) has not yet
        passed its start stamp, and the contact streams are at most ``max_delay`` past its
        end; ``force`` (a stop, the end of the data, ``event_timeout``) reports them all.
        """
        if not self._held:
            return []
        for sub in self._context_subs:
            if sub.get_publisher_count() > 0:
                self.impact_context.expect(sub.topic_name)
        bound = self.get_parameter('max_delay').value
        newest = max(self.detector.newest)
        done = []
        while self._held:
            event = self._held[0]
            behind = self.impact_context.behind(event.start_s)
            if behind and not force and newest - event.end_s <= bound:
                break
            self._held.pop(0)
            self._report(event, behind)
            done.append(event)
        if done:
            self._publish_status(force=True)
        return done

    def _context_of(self, event: ImpactEvent, behind: List[str]) -> Tuple[dict, List[str]]:
        """Return the event's context values and what is doubtful about them."""
        held = self.impact_context.at(event.start_s)
        context = {key: (math.nan if value is None else value) for key, value in held.items()}
        problems = []
        for topic in behind:
            since = self.impact_context.held_from(topic, event.start_s)
            keys = ', '.join(self._stream_keys(topic))
            newest = self.impact_context.newest(topic)
            problems.append(
                f'context: {topic} has no sample at or after the impact start '
                f'({event.start_s:.6f} s; its newest is {newest:.6f} s): {keys} '
                + (f'held from {since:.6f} s' if since is not None else 'unknown'))
        return context, problems

    def _stream_keys(self, topic: str) -> tuple:
        for sub, keys in zip(self._context_subs, (('impact_speed_mps',), ('preload_m',),
                                                  ('threshold_nm', 'payload_kg', 'locked'))):
            if sub.topic_name == topic:
                return keys
        return ()

    def _report(self, event: ImpactEvent, behind: List[str]) -> None:
        self.events.append(event)
        self.reports += 1
        context, problems = self._context_of(event, behind)
        if problems:
            event = replace(event, problems=event.problems + tuple(problems))
        counts = {}
        for name, c in (('force', self.detector.force_counts),
                        ('accel', self.detector.accel_counts)):
            counts[f'{name}_out_of_order'] = c.out_of_order
            counts[f'{name}_duplicated'] = c.duplicated
            counts[f'{name}_not_finite'] = c.not_finite
        values = event_values(event, context)
        values.update(counts)
        pfl = measured_assessment(event.peak_force_n, event.hic36, self.pfl_region,
                                  self.get_parameter('pfl_contact_area').value)
        values.update(report_values(pfl))
        level = event_level(event, self.limits(), pfl)
        hic36 = (f'{event.hic36:.2f} ({1e3 * event.hic36_t1_s:.1f}-'
                 f'{1e3 * event.hic36_t2_s:.1f} ms)' if event.measured
                 else 'not measured')
        locked = context['locked']
        lock = 'locked' if locked is True else 'free' if locked is False else 'lock unknown'
        line = (f'impact {event.index}: HIC36 {hic36}, HIC15 '
                f'{event.hic15:.2f}, peak force {event.peak_force_n:.1f} N, peak accel '
                f'{event.peak_accel_mps2:.1f} m/s², at {context["impact_speed_mps"]:.3f} '
                f'm/s, {lock}, threshold {context["threshold_nm"]:.3g} N·m, '
                f'{_pfl_text(pfl)}: {Level.of(level).name}'
                + (' (truncated)' if event.truncated else '')
                + (f' [{"; ".join(event.problems)}]' if event.problems else ''))
        msg = DiagnosticArray()
        msg.header.stamp = convert.stamp(event.start_s)
        msg.status = [convert.status(f'impact_monitor: impact {event.index}', level, line,
                                     values)]
        self.pub_report.publish(msg)
        self.recent_reports.append({'level': Level.of(level).name, 'line': line,
                                    'values': values})
        if level == OK:
            self.get_logger().info(line)
        else:
            self.get_logger().warning(line)
        self._last_impact = (level, line, report_values(pfl))


def _pfl_text(pfl: MeasuredPfl) -> str:
    """Return the ISO/TS 15066 verdict of a report's line, with the force over its limit."""
    a = pfl.assessment
    ratio = '' if a.force_ratio is None else (
        f', force {a.force_ratio:.3g} × {a.force_limit_n:g} N')
    within = '' if a.within_limits is None or a.verdict != 'not permissible' else (
        ', within its quasi-static limits' if a.within_limits
        else ', over its quasi-static limits')
    return f'ISO/TS 15066 {a.region}: {a.verdict}{within}{ratio}, p(AIS>=3) {pfl.ais3_risk:.3g}'


def main(args=None) -> None:
    """Run the impact monitor (the Jazzy node pattern; a stop reports the open impact)."""
    run_node(ImpactMonitor, args, executor=events_executor, before_destroy=ImpactMonitor.stop)


if __name__ == '__main__':
    main()
