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

It feeds ``head/accel`` and ``contact/wrench`` to the core's event detector (the same one
``safe-linkage analyze`` runs over bags) and publishes one ``impact/report`` per event.
"""

from collections import deque
import math
from typing import Deque, List, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.events import DetectorSettings, EventDetector, ImpactEvent
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.params import declare_float, values_of
from safe_linkage.nodes.runner import events_executor, run_node
from std_msgs.msg import Bool, Float64

__all__ = ['ImpactMonitor', 'main', 'event_level', 'event_values']

_LEVELS = {DiagnosticStatus.OK: 'OK', DiagnosticStatus.WARN: 'WARN',
           DiagnosticStatus.ERROR: 'ERROR'}


def event_level(event: ImpactEvent, limits: dict) -> bytes:
    """Return OK, WARN or ERROR for an event against HIC36 and peak-force limits."""
    if event.hic36 > limits['hic36_error'] or event.peak_force_n > limits['peak_force_error']:
        return DiagnosticStatus.ERROR
    if event.hic36 > limits['hic36_warn'] or event.peak_force_n > limits['peak_force_warn']:
        return DiagnosticStatus.WARN
    return DiagnosticStatus.OK


def event_values(event: ImpactEvent, context: dict) -> dict:
    """Return the report's key-value figures of one event and its context at impact."""
    values = {
        'event': event.index,
        'start_s': event.start_s,
        'hic36': event.hic36, 'hic36_t1': event.hic36_t1_s, 'hic36_t2': event.hic36_t2_s,
        'hic15': event.hic15, 'hic15_t1': event.hic15_t1_s, 'hic15_t2': event.hic15_t2_s,
        'peak_force_n': event.peak_force_n, 'peak_accel_mps2': event.peak_accel_mps2,
        'duration_s': event.duration_s, 'contacts': event.contacts,
        'truncated': event.truncated,
    }
    values.update(context)
    return values


class ImpactMonitor(Node):
    """Detects impacts and reports their injury figures."""

    def __init__(self, **kwargs) -> None:
        super().__init__('impact_monitor', **kwargs)
        declare_float(self, 'force_on', 5.0, 'contact force above which an impact starts', 'N',
                      0.0, 1e6, constraints='greater than 0 and than force_off')
        declare_float(self, 'force_off', 2.0, 'contact force below which a contact ends', 'N',
                      0.0, 1e6, constraints='at most force_on')
        declare_float(self, 'merge_window', 0.036,
                      'a contact this soon after the last one belongs to the same impact', 's',
                      0.0, 10.0)
        declare_float(self, 'hic36_warn', 10.0, 'HIC36 above which an impact is WARN', '', 0.0,
                      1e6)
        declare_float(self, 'hic36_error', 100.0, 'HIC36 above which an impact is ERROR', '',
                      0.0, 1e6)
        declare_float(self, 'peak_force_warn', 500.0,
                      'peak contact force above which an impact is WARN (site-specific)', 'N',
                      0.0, 1e7)
        declare_float(self, 'peak_force_error', 1000.0,
                      'peak contact force above which an impact is ERROR (site-specific)', 'N',
                      0.0, 1e7)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.detector = EventDetector(self._settings())
        self.events: Deque[ImpactEvent] = deque(maxlen=1000)
        self.recent_reports: Deque[dict] = deque(maxlen=1000)
        self.reports = 0
        self._twist: Deque[Tuple[float, float]] = deque(maxlen=5000)
        self._latest = {'threshold_nm': math.nan, 'preload_m': math.nan,
                        'payload_kg': math.nan, 'locked': False}
        # Unstamped values, with the latest stamp seen on any topic when they arrived.
        self._history: Deque[Tuple[float, str, float]] = deque(maxlen=2000)
        self._now = -math.inf
        self.pub_report = self.create_publisher(DiagnosticArray, topics.IMPACT_REPORT,
                                                topics.REPORT_QOS)
        q = topics.MEASUREMENT_QOS
        self.create_subscription(AccelStamped, topics.HEAD_ACCEL, self._on_accel, q)
        self.create_subscription(WrenchStamped, topics.CONTACT_WRENCH, self._on_wrench, q)
        self.create_subscription(TwistStamped, topics.TIP_TWIST, self._on_twist, q)
        self.create_subscription(Float64, topics.LINKAGE_THRESHOLD, self._on_threshold, q)
        self.create_subscription(Float64, topics.MOTOR_POSITION, self._on_motor, q)
        self.create_subscription(Float64, topics.ARM_PAYLOAD, self._on_payload, topics.STATE_QOS)
        self.create_subscription(Bool, topics.LINKAGE_LOCKED, self._on_locked, topics.STATE_QOS)

    def _settings(self, changes: dict = None) -> DetectorSettings:
        changes = changes or {}

        def get(name):
            return changes.get(name, self.get_parameter(name).value)

        return DetectorSettings(on_threshold=get('force_on'), off_threshold=get('force_off'),
                                merge_window=get('merge_window'))

    def limits(self) -> dict:
        """Return the HIC36 and peak-force limits in force."""
        return {k: self.get_parameter(k).value for k in
                ('hic36_warn', 'hic36_error', 'peak_force_warn', 'peak_force_error')}

    def _validate(self, parameters: List[Parameter]) -> SetParametersResult:
        changes = values_of(parameters)
        try:
            on = changes.get('force_on', self.get_parameter('force_on').value)
            off = changes.get('force_off', self.get_parameter('force_off').value)
            if off > on and 'force_off' not in changes:
                raise SafeLinkageError(f'force_on = {on!r} N is invalid; valid range: '
                                       f'[{off:g}, 1e+06] N (at least force_off)')
            if off > on:
                raise SafeLinkageError(f'force_off = {off!r} N is invalid; valid range: [0, '
                                       f'{on:g}] N (at most force_on)')
            if on <= 0.0:
                raise SafeLinkageError(f'force_on = {on!r} N is invalid; valid range: '
                                       '(0, 1e+06] N')
            self._settings(changes)
            limits = self.limits()
            limits.update({k: v for k, v in changes.items() if k in limits})
            for kind, unit in (('hic36', ''), ('peak_force', ' N')):
                if limits[f'{kind}_warn'] > limits[f'{kind}_error']:
                    raise SafeLinkageError(
                        f'{kind}_warn = {limits[kind + "_warn"]!r}{unit} is invalid; valid '
                        f'range: [0, {kind}_error = {limits[kind + "_error"]!r}]{unit}')
        except (SafeLinkageError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: List[Parameter]) -> None:
        if {'force_on', 'force_off', 'merge_window'} & set(values_of(parameters)):
            # The detector's thresholds hold from the next event on.
            self.detector.settings = self._settings()

    def close(self) -> List[ImpactEvent]:
        """Report an event still open at the end of the data (truncated if in contact)."""
        events = self.detector.flush()
        self._report(events)
        return events

    # -- inputs -------------------------------------------------------------------------

    def _on_accel(self, msg: AccelStamped) -> None:
        a = msg.accel.linear
        self._now = max(self._now, convert.seconds(msg.header.stamp))
        self._report(self.detector.add_accel(convert.seconds(msg.header.stamp),
                                             (a.x, a.y, a.z)))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        t = convert.seconds(msg.header.stamp)
        self._now = max(self._now, t)
        self._report(self.detector.add_force(t, math.sqrt(f.x * f.x + f.y * f.y + f.z * f.z)))

    def _on_twist(self, msg: TwistStamped) -> None:
        v = msg.twist.linear
        t = convert.seconds(msg.header.stamp)
        self._now = max(self._now, t)
        self._twist.append((t, math.hypot(v.x, v.y, v.z)))

    def _on_threshold(self, msg: Float64) -> None:
        self._latest['threshold_nm'] = msg.data
        self._history.append((self._now, 'threshold_nm', msg.data))

    def _on_motor(self, msg: Float64) -> None:
        self._latest['preload_m'] = msg.data
        self._history.append((self._now, 'preload_m', msg.data))

    def _on_payload(self, msg: Float64) -> None:
        self._latest['payload_kg'] = msg.data
        self._history.append((self._now, 'payload_kg', msg.data))

    def _on_locked(self, msg: Bool) -> None:
        self._latest['locked'] = bool(msg.data)
        self._history.append((self._now, 'locked', bool(msg.data)))

    def _snapshot(self, t: float) -> dict:
        """Return the context at the start of an event: speed, threshold, preload, ..."""
        speed = math.nan
        for stamp, value in reversed(self._twist):
            if stamp <= t:
                speed = value
                break
        context = dict(self._latest)
        found = set()
        for stamp, key, value in reversed(self._history):
            if stamp <= t and key not in found:
                context[key] = value
                found.add(key)
        context['impact_speed_mps'] = speed
        return context

    def _report(self, events: List[ImpactEvent]) -> None:
        for event in events:
            self.events.append(event)
            self.reports += 1
            context = self._snapshot(event.start_s)
            counts = {}
            for name, c in (('force', self.detector.force_counts),
                            ('accel', self.detector.accel_counts)):
                counts[f'{name}_out_of_order'] = c.out_of_order
                counts[f'{name}_duplicated'] = c.duplicated
                counts[f'{name}_not_finite'] = c.not_finite
            values = event_values(event, context)
            values.update(counts)
            level = event_level(event, self.limits())
            line = (f'impact {event.index}: HIC36 {event.hic36:.2f} '
                    f'({1e3 * event.hic36_t1_s:.1f}-{1e3 * event.hic36_t2_s:.1f} ms), HIC15 '
                    f'{event.hic15:.2f}, peak force {event.peak_force_n:.1f} N, peak accel '
                    f'{event.peak_accel_mps2:.1f} m/s², at {context["impact_speed_mps"]:.3f} '
                    f'm/s, {"locked" if context["locked"] else "free"}, threshold '
                    f'{context["threshold_nm"]:.3g} N·m: {_LEVELS[level]}'
                    + (' (truncated)' if event.truncated else ''))
            msg = DiagnosticArray()
            msg.header.stamp = convert.stamp(event.start_s)
            msg.status = [convert.status(f'impact_monitor: impact {event.index}', level, line,
                                         values)]
            self.pub_report.publish(msg)
            self.recent_reports.append({'level': _LEVELS[level], 'line': line,
                                        'values': values})
            self.get_logger().info(line)


def main(args=None) -> None:
    """Run the impact monitor (the Jazzy node pattern)."""
    run_node(ImpactMonitor, args, executor=events_executor)


if __name__ == '__main__':
    main()
