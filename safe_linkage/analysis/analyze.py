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
Offline analysis of recorded impacts: the live monitor's figures, recomputed from a bag.

:func:`analyze_bag` reads the head acceleration and the contact force of a bag with
:mod:`safe_linkage.bag.reader`, finds the impacts with the detector the live monitor runs
(:func:`~safe_linkage.core.events.detect_events`, so both report alike) and adds the context
of each impact from the other topics: tip speed, linkage threshold and preload at impact,
payload, lock, and the largest linkage rotation. The monitor's own ``impact/report`` found
in the bag is kept beside each impact, and each impact is judged as the monitor judges it:
the Prasad–Mertz ``ais3_risk`` from HIC36 and the ISO/TS 15066 assessment (``pfl``, for
:attr:`AnalyzeSettings.region`, the pressure over :attr:`AnalyzeSettings.contact_area_m2`;
:mod:`safe_linkage.core.pfl_measured`, the monitor's code). The records it returns are
:mod:`safe_linkage.analysis.records`'; :mod:`safe_linkage.analysis.compare` puts several bags
side by side.

Acceleration may come from any ``geometry_msgs/AccelStamped`` (``accel.linear``),
``sensor_msgs/Imu`` (``linear_acceleration``) or ``geometry_msgs/Vector3Stamped``
(``vector``) topic, in m/s² or g; the resultant of the three axes is used. Without a force
topic, impacts are found from the acceleration itself (:attr:`AnalyzeSettings.accel_on`).

Every message is placed at its header stamp, never at its log time. An impact's context is
the value each figure had at the impact's start stamp, held from the stamped streams
``tip/twist`` (speed), ``tensor_motor/joint_states`` (the preload x_so) and
``linkage/state`` (threshold, payload, lock) by :mod:`safe_linkage.core.context`, which the
live monitor reads it with too: the monitor's report and this analysis of the same bag
agree to the last digit. (The unstamped ``linkage/threshold``, ``tensor_motor/position``,
``arm/payload`` and ``linkage/locked`` are for plots.) ``time_base`` reports which clock the
bag's log times follow: ``/clock`` when it was recorded, else the acceleration topic's
stamps. Nothing here imports rclpy.
"""

from dataclasses import replace
import math
import os
from pathlib import Path
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.analysis.records import (AnalyzeSettings, BagAnalysis, ImpactAnalysis,
                                           ImpactSeries)
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.reader import BagReader, open_bag
from safe_linkage.core.context import (ImpactContext, joint_values, speed_values,
                                       state_values)
from safe_linkage.core.errors import DataError, ParameterError
from safe_linkage.core.events import (ACCEL_FIELDS, detect_events, DetectorSettings,
                                      FORCE_FIELDS, ImpactEvent)
from safe_linkage.core.injury import ACCEL_UNITS, cfc_filter
from safe_linkage.core.pfl import BodyRegion, region_for
from safe_linkage.core.pfl_measured import measured_assessment
from safe_linkage.core.report import parse_status
from safe_linkage.names import (CLOCK, CONTACT_WRENCH, HEAD_ACCEL, IMPACT_REPORT, JOINT_STATES,
                                LINKAGE_JOINT, LINKAGE_STATE, MOTOR_JOINT, MOTOR_STATE,
                                TIP_TWIST)

__all__ = ['ACCEL_TYPES', 'FORCE_TYPES', 'analyze_bag', 'PROGRESS_MIN_MESSAGES']

ACCEL_TYPES = ACCEL_FIELDS
"""Acceleration message types and the path to their three-axis vector (as the monitor)."""

FORCE_TYPES = FORCE_FIELDS
"""Force message types and the path to their three-axis vector (the magnitude is used)."""

PROGRESS_MIN_MESSAGES = 200_000
"""Bags with fewer messages to read than this show no progress bar."""

_REPORT_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
_CLOCK_TOPIC = CLOCK
_CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
_BETA_HORIZON = 0.5  # s after the last contact of an event within which max |beta| counts
_CONTEXT_TOPICS = (TIP_TWIST, MOTOR_STATE, LINKAGE_STATE, JOINT_STATES)
_CONTEXT_KEYS = {TIP_TWIST: ('impact_speed_mps',), MOTOR_STATE: ('preload_m',),
                 LINKAGE_STATE: ('threshold_nm', 'payload_kg', 'locked')}
"""The stamped streams of an impact's context and the keys each carries (as the monitor)."""


def _absolute(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def _stamp(msg: Any) -> float:
    s = msg.header.stamp
    return s.sec + 1e-9 * s.nanosec


def _vector(msg: Any, path: Sequence[str]) -> Tuple[float, float, float]:
    v = msg
    for name in path:
        v = getattr(v, name)
    return (v.x, v.y, v.z)


def _resolve_topics(reader: BagReader, settings: AnalyzeSettings
                    ) -> Tuple[str, str, Optional[str], Optional[str]]:
    topics = {name: info.topic_metadata.type for name, info in reader.topics.items()}
    path = reader.path
    accel = _absolute(settings.accel_topic or HEAD_ACCEL)
    usable = sorted(n for n, t in topics.items() if t in ACCEL_TYPES)
    if accel not in topics:
        raise BagError(f'{path}: no acceleration topic {accel} in the bag (topics of an '
                       f'acceleration type: {", ".join(usable) or "none"}; choose one as the '
                       f'acceleration topic)')
    if topics[accel] not in ACCEL_TYPES:
        raise BagError(f'{path}: {accel} is a {topics[accel]}, not one of '
                       f'{", ".join(sorted(ACCEL_TYPES))}')
    if not reader.topics[accel].message_count:
        raise BagError(f'{path}: {accel} holds no message')
    force: Optional[str]
    if settings.force_topic == '':
        force = None
    elif settings.force_topic is not None:
        force = _absolute(settings.force_topic)
        if force not in topics:
            usable_f = sorted(n for n, t in topics.items() if t in FORCE_TYPES)
            raise BagError(f'{path}: no force topic {force} in the bag (topics of a force '
                           f'type: {", ".join(usable_f) or "none"}; an empty force topic '
                           f'finds impacts from the acceleration)')
        if topics[force] not in FORCE_TYPES:
            raise BagError(f'{path}: {force} is a {topics[force]}, not one of '
                           f'{", ".join(sorted(FORCE_TYPES))}')
    else:
        default = accel[:-len(HEAD_ACCEL)] + CONTACT_WRENCH \
            if accel.endswith('/' + HEAD_ACCEL) else '/' + CONTACT_WRENCH
        force = default if topics.get(default) in FORCE_TYPES else None
    namespace = accel[:-len(HEAD_ACCEL)] if accel.endswith('/' + HEAD_ACCEL) else '/'
    return accel, topics[accel], force, namespace


def _read(reader: BagReader, wanted: Dict[str, str], progress: bool,
          warnings: List[str]) -> Dict[str, List[Tuple[int, Any]]]:
    """Return ``{topic: [(log time, decoded)]}`` for the wanted topics; skip what fails."""
    out: Dict[str, List[Tuple[int, Any]]] = {t: [] for t in wanted}
    total = sum(reader.topics[t].message_count for t in wanted)
    bar = _progress_bar(total, reader.path) if progress else None
    failed: Dict[str, int] = {}
    first_error: Dict[str, str] = {}
    try:
        for message in reader.messages(wanted):
            if bar is not None:
                bar.update(1)
            try:
                out[message.topic].append((message.log_time_ns, reader.decode(message)))
            except BagError as exc:
                failed[message.topic] = failed.get(message.topic, 0) + 1
                first_error.setdefault(message.topic, str(exc))
    finally:
        if bar is not None:
            bar.close()
    for topic, count in failed.items():
        warnings.append(f'{reader.path.name}: skipped {count} message(s) on {topic} that do '
                        f'not decode (first: {first_error[topic]})')
    return out


def _progress_bar(total: int, path: Path):
    if total < PROGRESS_MIN_MESSAGES or not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=f'reading {path.name}', unit='msg', file=sys.stderr,
                leave=False, mininterval=0.5)


def _series(samples: List[Tuple[int, Any]], extract) -> Tuple[np.ndarray, np.ndarray]:
    """Return (stamps [s], values) of a topic, in stamp order."""
    if not samples:
        return np.zeros(0), np.zeros(0)
    t = np.array([_stamp(m) for _, m in samples], dtype=float)
    values = np.array([extract(m) for _, m in samples], dtype=float)
    order = np.argsort(t, kind='stable')
    return t[order], values[order]


def _joint_extractor(name: str):
    def extract(msg: Any) -> float:
        names = list(msg.name)
        if name in names:
            return float(msg.position[names.index(name)])
        return math.nan
    return extract


# -- the analysis ---------------------------------------------------------------------


def analyze_bag(path: os.PathLike, settings: AnalyzeSettings = AnalyzeSettings(), *,
                progress: bool = False, keep_series: bool = True) -> BagAnalysis:
    """
    Find the impacts in a bag and compute their injury figures and context.

    Parameters
    ----------
    path
        Bag folder or ``.mcap`` file.
    settings
        Topics, units, filter and detection thresholds.
    progress
        Show a progress bar on standard error, for bags of at least
        :data:`PROGRESS_MIN_MESSAGES` messages read, when standard error is a terminal.
    keep_series
        Keep each impact's samples (for plots and CSV files).

    Returns
    -------
    BagAnalysis
        The impacts, the monitor's reports and what was skipped.

    Raises
    ------
    BagError
        The path is not a readable bag, or it lacks the acceleration (or named force)
        topic; the message names the path and the fault.

    """
    reader = open_bag(path)
    warnings = list(reader.warnings)
    accel_topic, accel_type, force_topic, ns = _resolve_topics(reader, settings)
    topics = {name: info.topic_metadata.type for name, info in reader.topics.items()}
    context = {key: ns + key for key in _CONTEXT_TOPICS}
    wanted = {accel_topic: accel_type}
    if force_topic:
        wanted[force_topic] = topics[force_topic]
    for topic in context.values():
        if topic in topics:
            wanted[topic] = topics[topic]
    reports = [n for n, t in topics.items() if t == _REPORT_TYPE and n.endswith(IMPACT_REPORT)]
    for topic in reports:
        wanted[topic] = _REPORT_TYPE
    data = _read(reader, wanted, progress, warnings)
    at, av = _acceleration(reader, data[accel_topic], accel_topic, accel_type, settings,
                           warnings)
    # Which clock the log times follow (reported; everything is placed by its stamp).
    clock = reader.topics.get(_CLOCK_TOPIC)
    time_base = _CLOCK_TOPIC if (topics.get(_CLOCK_TOPIC) == _CLOCK_TYPE and clock is not None
                                 and clock.message_count) else accel_topic
    mag = np.sqrt(np.sum(av * av, axis=1))
    ft, fv, events, detection = _detect(reader, data, topics, force_topic, at, av, mag,
                                        settings, warnings)
    ctx = _context_series(data, context)
    missing = [context[k] for k in _CONTEXT_TOPICS if not data.get(context[k])]
    if missing and detection == 'force':
        warnings.append(f'{reader.path.name}: no message on {", ".join(missing)}: the '
                        f'context figures from them are left empty')
    parsed = [parse_status(s) for topic in reports for _, msg in data[topic]
              for s in msg.status
              if 'impact' in s.name and any(kv.key == 'hic36' for kv in s.values)]
    impacts = _impacts(events, detection, ctx, parsed, (at, mag, ft, fv), settings,
                       keep_series)
    return BagAnalysis(
        path=reader.path, accel_topic=accel_topic, accel_type=accel_type,
        force_topic=force_topic, detection=detection, units=settings.units, cfc=settings.cfc,
        time_base=time_base, accel_samples=len(at), force_samples=len(ft),
        impacts=tuple(impacts), monitor_reports=tuple(parsed), warnings=tuple(warnings))


def _acceleration(reader: BagReader, samples: List[Tuple[int, Any]], topic: str,
                  msg_type: str, settings: AnalyzeSettings,
                  warnings: List[str]) -> Tuple[np.ndarray, np.ndarray]:
    """Return the acceleration's stamps [s] and three axes [m/s²], repeats dropped, filtered."""
    path = ACCEL_TYPES[msg_type]
    at, av = _series(samples, lambda m: _vector(m, path))
    if not len(at):
        raise BagError(f'{reader.path}: no readable message on {topic}')
    av = av.reshape(len(at), 3) * ACCEL_UNITS[settings.units]
    at, av = _drop_repeats(at, av, topic, reader.path.name, warnings)
    if settings.cfc is not None:
        if len(at) < 3:
            raise BagError(f'{reader.path}: the CFC filter needs at least 3 samples '
                           f'on {topic}')
        try:
            av = cfc_filter(at, av, settings.cfc)
        except (DataError, ParameterError) as exc:
            raise DataError(f'{reader.path}: CFC {settings.cfc:g} on {topic}: '
                            f'{exc}') from None
    return at, av


def _detect(reader: BagReader, data: Dict[str, List[Tuple[int, Any]]], topics: Dict[str, str],
            force_topic: str, at: np.ndarray, av: np.ndarray, mag: np.ndarray,
            settings: AnalyzeSettings, warnings: List[str]):
    """Return the force's stamps and magnitude [N], the events, and what found them."""
    if force_topic:
        force_path = FORCE_TYPES[topics[force_topic]]
        ft, fv = _series(data[force_topic], lambda m: _vector(m, force_path))
        fv = np.sqrt(np.sum(fv.reshape(len(ft), 3) ** 2, axis=1))
        ft, fv = _drop_repeats(ft, fv, force_topic, reader.path.name, warnings)
        return ft, fv, detect_events(ft, fv, at, av, settings.detector), 'force'
    # No force topic: detection from the acceleration itself.
    on = settings.accel_on_mps2
    det = DetectorSettings(on_threshold=on, off_threshold=0.5 * on,
                           merge_window=settings.detector.merge_window,
                           margin=settings.detector.margin)
    return np.zeros(0), np.zeros(0), detect_events(at, mag, at, av, det), 'acceleration'


def _impacts(events: Sequence[ImpactEvent], detection: str, ctx, parsed: List[Dict[str, Any]],
             samples: Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
             settings: AnalyzeSettings, keep_series: bool) -> List[ImpactAnalysis]:
    """Return each event as an impact: its figures, its context, the monitor's report."""
    at, mag, ft, fv = samples
    impacts = []
    margin = settings.detector.margin
    region = settings.region if settings.region is not None else region_for()
    for n, event in enumerate(events):
        nxt = events[n + 1].start_s if n + 1 < len(events) else math.inf
        series = None
        if keep_series:
            lo, hi = event.start_s - margin, event.end_s + margin
            ka = (at >= lo) & (at <= hi)
            kf = (ft >= lo) & (ft <= hi)
            series = ImpactSeries(at[ka], mag[ka], ft[kf], fv[kf])
        impacts.append(_impact(event, detection, ctx, min(nxt, event.end_s + _BETA_HORIZON),
                               _match(event, parsed), series, region,
                               settings.contact_area_m2))
    return impacts


def _drop_repeats(t: np.ndarray, v: np.ndarray, topic: str, name: str,
                  warnings: List[str]) -> Tuple[np.ndarray, np.ndarray]:
    """Drop samples whose stamp repeats the one before (the detector would skip them)."""
    if len(t) < 2:
        return t, v
    keep = np.concatenate(([True], np.diff(t) > 0))
    dropped = int(len(t) - np.count_nonzero(keep))
    if dropped:
        warnings.append(f'{name}: {dropped} message(s) on {topic} repeat the stamp before '
                        f'them; skipped')
    return t[keep], v[keep]


def _context_series(data: Dict[str, List[Tuple[int, Any]]], context: Dict[str, str]
                    ) -> Tuple[ImpactContext, Tuple[np.ndarray, np.ndarray]]:
    """Return the impacts' context streams, by stamp, and the linkage rotation series."""
    extract = {
        TIP_TWIST: lambda m: speed_values(m.twist.linear.x, m.twist.linear.y,
                                          m.twist.linear.z),
        MOTOR_STATE: lambda m: joint_values(m.name, m.position, MOTOR_JOINT),
        LINKAGE_STATE: lambda m: state_values([(kv.key, kv.value) for kv in m.status[0].values])
        if m.status else {},
    }
    streams = ImpactContext({context[name]: keys for name, keys in _CONTEXT_KEYS.items()})
    for name in _CONTEXT_KEYS:
        topic = context[name]
        for _, msg in data.get(topic, []):
            values = extract[name](msg)
            if values:
                streams.add(topic, _stamp(msg), values)
    beta = _series(data.get(context[JOINT_STATES], []), _joint_extractor(LINKAGE_JOINT))
    return streams, beta


def _match(event: ImpactEvent, reports: List[Dict[str, Any]]) -> Optional[Dict[str, Any]]:
    """Return the monitor report of the event: the one starting closest, within 5 ms."""
    best, best_gap = None, 0.005
    for report in reports:
        start = report.get('start_s')
        if isinstance(start, float) and abs(start - event.start_s) <= best_gap:
            best, best_gap = report, abs(start - event.start_s)
    return best


def _impact(event: ImpactEvent, detection: str,
            ctx: Tuple[ImpactContext, Tuple[np.ndarray, np.ndarray]],
            beta_until: float, monitor: Optional[Dict[str, Any]],
            series: Optional[ImpactSeries], region: BodyRegion,
            contact_area_m2: float) -> ImpactAnalysis:
    streams, (bt, bv) = ctx
    held = streams.at(event.start_s)
    k = (bt >= event.start_s) & (bt <= beta_until) & np.isfinite(bv)
    beta = float(np.max(np.abs(bv[k]))) if np.any(k) else None
    by_force = detection == 'force'
    # The monitor's assessment of the same figures (core/pfl_measured.py).
    judged = measured_assessment(event.peak_force_n if by_force else None, event.hic36,
                                 region, contact_area_m2)
    return ImpactAnalysis(
        index=event.index, start_s=event.start_s, end_s=event.end_s,
        duration_s=event.duration_s,
        figures=event.figures if by_force else replace(event.figures, peak_force_n=None),
        peak_force_time_s=event.peak_force_time_s if by_force else None,
        contacts=event.contacts,
        truncated=event.truncated,
        impact_speed_mps=held['impact_speed_mps'],
        threshold_nm=held['threshold_nm'],
        preload_m=held['preload_m'],
        payload_kg=held['payload_kg'],
        locked=held['locked'],
        max_linkage_angle_rad=beta, monitor=monitor, problems=event.problems,
        ais3_risk=judged.ais3_risk, pfl=judged.assessment, series=series)


# -- comparison -----------------------------------------------------------------------
