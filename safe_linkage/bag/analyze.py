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
:mod:`safe_linkage.core.pfl_measured`, the monitor's code). :func:`compare` puts several bags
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

from dataclasses import dataclass, field, replace
import math
import os
from pathlib import Path
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.bag.errors import BagError
from safe_linkage.bag.reader import BagReader, open_bag
from safe_linkage.core.context import (ImpactContext, joint_values, speed_values,
                                       state_values)
from safe_linkage.core.errors import check_range, DataError, ParameterError
from safe_linkage.core.events import (ACCEL_FIELDS, detect_events, DetectorSettings,
                                      FORCE_FIELDS, ImpactEvent)
from safe_linkage.core.export import export_value
from safe_linkage.core.injury import ACCEL_UNITS, cfc_filter, HasImpactFigures, ImpactFigures
from safe_linkage.core.levels import Level
from safe_linkage.core.pfl import BodyRegion, PflAssessment, region_for
from safe_linkage.core.pfl_measured import (CONTACT_AREA, CONTACT_AREA_RANGE,
                                            measured_assessment)
from safe_linkage.core.report import parse_key_values
from safe_linkage.core.scenario import GRAVITY
from safe_linkage.names import (CLOCK, CONTACT_WRENCH, HEAD_ACCEL, IMPACT_REPORT, JOINT_STATES,
                                LINKAGE_JOINT, LINKAGE_STATE, MOTOR_JOINT, MOTOR_STATE,
                                TIP_TWIST)

__all__ = ['ACCEL_TYPES', 'FORCE_TYPES', 'AnalyzeSettings', 'ImpactSeries', 'ImpactAnalysis',
           'BagAnalysis', 'ComparisonRow', 'Comparison', 'analyze_bag',
           'compare', 'parse_report', 'PROGRESS_MIN_MESSAGES']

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


@dataclass(frozen=True)
class AnalyzeSettings:
    """
    What to read from a bag and how to find its impacts.

    Parameters
    ----------
    accel_topic
        Head-acceleration topic (default ``/head/accel``); a relative name gets a ``/``.
    force_topic
        Contact-force topic (default ``/contact/wrench`` when the bag has it); ``''``
        finds the impacts from the acceleration even when a force topic is there.
    units
        Unit of the recorded acceleration: ``'mps2'`` [m/s²] or ``'g'``.
    cfc
        SAE J211 channel frequency class to filter the acceleration with first [Hz], or
        None for no filter (the simulator's signals are exact); needs uniform sampling.
    accel_on
        Without a force topic: resultant acceleration above which an impact starts, in
        ``units``; it ends below half of it. Default 5 g.
    detector
        Force thresholds [N], merge window and margin [s] of the event detector (the
        monitor's defaults).
    region
        The body region of every impact's ISO/TS 15066 assessment
        (:func:`~safe_linkage.core.pfl_measured.measured_region`); None: the shipped
        file's default, the skull and forehead.
    contact_area_m2
        The contact area the assessment's pressure is over [m²] (a bag records no contact
        area: the cover's, by default the reference arm's 4 cm², as the monitor's
        ``pfl_contact_area``).

    """

    accel_topic: Optional[str] = None
    force_topic: Optional[str] = None
    units: str = 'mps2'
    cfc: Optional[float] = None
    accel_on: Optional[float] = None
    detector: DetectorSettings = DetectorSettings()
    region: Optional[BodyRegion] = None
    contact_area_m2: float = CONTACT_AREA

    def __post_init__(self) -> None:
        check_range('contact_area', 'm²', self.contact_area_m2, *CONTACT_AREA_RANGE)
        if self.units not in ACCEL_UNITS:
            raise ParameterError('units', '', self.units, "'mps2' or 'g'")
        if self.cfc is not None:
            check_range('cfc', 'Hz', self.cfc, 0.0, math.inf, low_open=True)
        if self.accel_on is not None:
            check_range('accel_on', self.units, self.accel_on, 0.0, math.inf,
                        low_open=True)

    @property
    def accel_on_mps2(self) -> float:
        """Return the acceleration on-threshold [m/s²]."""
        if self.accel_on is None:
            return 5.0 * GRAVITY
        return self.accel_on * ACCEL_UNITS[self.units]


@dataclass(frozen=True)
class ImpactSeries:
    """
    The samples of one impact (its margin included), for plots and CSV files.

    Attributes
    ----------
    accel_t, accel_mps2
        Sample times [s] and resultant head acceleration [m/s²] (after any CFC filter).
    force_t, force_n
        Sample times [s] and contact force magnitude [N]; empty without a force topic.

    """

    accel_t: np.ndarray
    accel_mps2: np.ndarray
    force_t: np.ndarray
    force_n: np.ndarray


@dataclass(frozen=True)
class ImpactAnalysis(HasImpactFigures):
    """
    One impact found in a bag, with its context at impact.

    Attributes
    ----------
    index
        Running number in the bag, from 1.
    start_s, end_s, duration_s
        First and last sample above the on-threshold, and the time between [s].
    figures
        HIC36 and HIC15 with their windows [-, s, s], the largest contact force [N] (None
        when impacts were found from the acceleration) and the largest resultant head
        acceleration [m/s²]; each is an attribute of the impact too (``impact.hic36``).
    peak_force_time_s
        When the largest contact force occurred [s]; None when impacts were found from
        the acceleration.
    contacts
        Contacts merged into the impact (rebounds within the merge window).
    truncated
        The recording ended during the impact.
    impact_speed_mps
        Tip speed at the start of the impact, from ``tip/twist`` [m/s], or None.
    threshold_nm
        Linkage breakaway threshold at impact [N·m] (inf when locked), from
        ``linkage/state``, or None.
    preload_m
        Spring compression x_so at impact, from ``tensor_motor/joint_states`` [m], or None.
    payload_kg
        Payload at impact [kg], from ``linkage/state``, or None.
    locked
        Whether the linkage was locked at impact, from ``linkage/state``, or None when not
        recorded. Each of these is held by stamp: the stream's last sample at or before the
        impact's start (None without one).
    max_linkage_angle_rad
        Largest |beta| of ``linkage_joint`` from the start of the impact until the next
        impact starts, at most 0.5 s after its last contact [rad], or None.
    monitor
        The live monitor's ``impact/report`` values for this impact, or None.
    problems
        What makes the figures doubtful (the detector's words, as the monitor reports
        them): acceleration missing (HIC NaN), gaps, a low sample rate, bad samples.
    ais3_risk
        Prasad–Mertz ``p(AIS >= 3)`` from HIC36 [-] (NaN when HIC36 was not measured).
    pfl
        The impact against the body region's ISO/TS 15066 limits, as the monitor judges it
        (``not assessed`` when impacts were found from the acceleration: no force).
    series
        The impact's samples.

    """

    index: int
    start_s: float
    end_s: float
    duration_s: float
    figures: ImpactFigures
    peak_force_time_s: Optional[float]
    contacts: int
    truncated: bool
    impact_speed_mps: Optional[float]
    threshold_nm: Optional[float]
    preload_m: Optional[float]
    payload_kg: Optional[float]
    locked: Optional[bool]
    max_linkage_angle_rad: Optional[float]
    monitor: Optional[Dict[str, Any]] = None
    problems: Tuple[str, ...] = ()
    ais3_risk: Optional[float] = None
    pfl: Optional[PflAssessment] = None
    series: Optional[ImpactSeries] = field(default=None, repr=False, compare=False)

    @property
    def peak_accel_g(self) -> float:
        """Return the largest resultant head acceleration in units of g."""
        return self.peak_accel_mps2 / GRAVITY

    def to_dict(self) -> Dict[str, Any]:
        """Return the figures as JSON-ready values (non-finite numbers become None)."""
        out: Dict[str, Any] = {}
        for name in _ANALYSIS_KEYS:
            value = getattr(self, name)
            out[name] = list(value) if name == 'problems' else export_value(value)
        out['peak_accel_g'] = export_value(self.peak_accel_g)
        out['ais3_risk'] = export_value(self.ais3_risk)
        out['pfl'] = None if self.pfl is None else self.pfl.to_dict()
        return out


_ANALYSIS_KEYS = ('index', 'start_s', 'end_s', 'duration_s', 'hic36', 'hic36_t1_s',
                  'hic36_t2_s', 'hic15', 'hic15_t1_s', 'hic15_t2_s', 'peak_force_n',
                  'peak_force_time_s', 'peak_accel_mps2', 'contacts', 'truncated',
                  'impact_speed_mps', 'threshold_nm', 'preload_m', 'payload_kg', 'locked',
                  'max_linkage_angle_rad', 'monitor', 'problems')
"""The keys of :meth:`ImpactAnalysis.to_dict` before ``peak_accel_g``, ``ais3_risk`` and
``pfl`` (a dictionary of :data:`~safe_linkage.core.pfl.PFL_FIELDS`), in order."""


@dataclass(frozen=True)
class BagAnalysis:
    """
    The impacts of one bag and how they were found.

    Attributes
    ----------
    path
        The bag.
    accel_topic, accel_type
        Topic and type the acceleration came from.
    force_topic
        Topic the force came from, or None when impacts were found from the acceleration.
    detection
        ``'force'`` or ``'acceleration'``.
    units
        Unit the acceleration was recorded in (``'mps2'`` or ``'g'``).
    cfc
        The CFC class applied [Hz], or None.
    time_base
        The clock the bag's log times follow: ``'/clock'`` when it was recorded, else the
        acceleration topic (its stamps); every figure is placed by its header stamp.
    accel_samples, force_samples
        Samples read.
    impacts
        The impacts in time order.
    monitor_reports
        Every ``impact/report`` status of the bag, parsed (see :func:`parse_report`).
    warnings
        What was unusual or skipped: a bag not finalised, bytes cut off, messages that did
        not decode, missing context topics.

    """

    path: Path
    accel_topic: str
    accel_type: str
    force_topic: Optional[str]
    detection: str
    units: str
    cfc: Optional[float]
    time_base: str
    accel_samples: int
    force_samples: int
    impacts: Tuple[ImpactAnalysis, ...]
    monitor_reports: Tuple[Dict[str, Any], ...]
    warnings: Tuple[str, ...]

    @property
    def name(self) -> str:
        """Return a short name: the bag folder's (or the file's stem)."""
        return self.path.stem if self.path.is_file() else self.path.name

    def to_dict(self) -> Dict[str, Any]:
        """Return the analysis as JSON-ready values."""
        return {
            'path': str(self.path), 'name': self.name,
            'accel_topic': self.accel_topic, 'accel_type': self.accel_type,
            'force_topic': self.force_topic, 'detection': self.detection,
            'units': self.units, 'cfc': self.cfc, 'time_base': self.time_base,
            'accel_samples': self.accel_samples, 'force_samples': self.force_samples,
            'impacts': [i.to_dict() for i in self.impacts],
            'monitor_reports': [{k: export_value(v) for k, v in r.items()}
                                for r in self.monitor_reports],
            'warnings': list(self.warnings),
        }


# -- reading --------------------------------------------------------------------------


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


def parse_report(status: Any) -> Dict[str, Any]:
    """
    Return the key-values of one ``impact/report`` status as numbers and booleans.

    Parameters
    ----------
    status
        A decoded ``diagnostic_msgs/DiagnosticStatus``.

    Returns
    -------
    dict
        ``name``, ``level`` and ``message``, then each key with its value
        (:func:`safe_linkage.core.report.parse_key_values`: ``true`` and ``false`` as bool,
        numbers as float, ``inf`` and ``nan`` too, else the text; a report recorded with the
        former keys under the new ones).

    """
    out: Dict[str, Any] = {'name': status.name, 'level': int(Level.of(status.level)),
                           'message': status.message}
    out.update(parse_key_values((kv.key, kv.value) for kv in status.values))
    return out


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

    # Acceleration [m/s²], three axes, at its stamps.
    accel_path = ACCEL_TYPES[accel_type]
    scale = ACCEL_UNITS[settings.units]
    at, av = _series(data[accel_topic], lambda m: _vector(m, accel_path))
    if not len(at):
        raise BagError(f'{reader.path}: no readable message on {accel_topic}')
    av = av.reshape(len(at), 3) * scale
    at, av = _drop_repeats(at, av, accel_topic, reader.path.name, warnings)
    if settings.cfc is not None:
        if len(at) < 3:
            raise BagError(f'{reader.path}: the CFC filter needs at least 3 samples '
                           f'on {accel_topic}')
        try:
            av = cfc_filter(at, av, settings.cfc)
        except (DataError, ParameterError) as exc:
            raise DataError(f'{reader.path}: CFC {settings.cfc:g} on {accel_topic}: '
                            f'{exc}') from None

    # Which clock the log times follow (reported; everything is placed by its stamp).
    clock = reader.topics.get(_CLOCK_TOPIC)
    time_base = _CLOCK_TOPIC if (topics.get(_CLOCK_TOPIC) == _CLOCK_TYPE and clock is not None
                                 and clock.message_count) else accel_topic

    # Force [N] (magnitude) or detection from the acceleration.
    mag = np.sqrt(np.sum(av * av, axis=1))
    if force_topic:
        force_path = FORCE_TYPES[topics[force_topic]]
        ft, fv = _series(data[force_topic], lambda m: _vector(m, force_path))
        fv = np.sqrt(np.sum(fv.reshape(len(ft), 3) ** 2, axis=1))
        ft, fv = _drop_repeats(ft, fv, force_topic, reader.path.name, warnings)
        events = detect_events(ft, fv, at, av, settings.detector)
        detection = 'force'
    else:
        on = settings.accel_on_mps2
        det = DetectorSettings(on_threshold=on, off_threshold=0.5 * on,
                               merge_window=settings.detector.merge_window,
                               margin=settings.detector.margin)
        ft, fv = np.zeros(0), np.zeros(0)
        events = detect_events(at, mag, at, av, det)
        detection = 'acceleration'

    ctx = _context_series(data, context)
    missing = [context[k] for k in _CONTEXT_TOPICS if not data.get(context[k])]
    if missing and detection == 'force':
        warnings.append(f'{reader.path.name}: no message on {", ".join(missing)}: the '
                        f'context figures from them are left empty')
    parsed = []
    for topic in reports:
        for _, msg in data[topic]:
            parsed.extend(parse_report(s) for s in msg.status
                          if 'impact' in s.name and any(kv.key == 'hic36' for kv in s.values))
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
    return BagAnalysis(
        path=reader.path, accel_topic=accel_topic, accel_type=accel_type,
        force_topic=force_topic, detection=detection, units=settings.units, cfc=settings.cfc,
        time_base=time_base, accel_samples=len(at), force_samples=len(ft),
        impacts=tuple(impacts), monitor_reports=tuple(parsed), warnings=tuple(warnings))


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

COMPARED = (('hic36', 'HIC36', ''), ('hic15', 'HIC15', ''), ('peak_force_n', 'peak force', 'N'),
            ('peak_accel_mps2', 'peak head acceleration', 'm/s²'),
            ('max_linkage_angle_rad', 'max linkage rotation', 'rad'))


@dataclass(frozen=True)
class ComparisonRow:
    """
    One figure across bags.

    Attributes
    ----------
    key, label, unit
        Field of :class:`ImpactAnalysis`, its name and unit.
    values
        The figure in each bag (None where a bag lacks it).
    reduction_pct
        ``100 * (1 - value / first bag's value)`` for each bag [%]; None for the first bag
        and where a value is missing or the first is zero.

    """

    key: str
    label: str
    unit: str
    values: Tuple[Optional[float], ...]
    reduction_pct: Tuple[Optional[float], ...]


@dataclass(frozen=True)
class Comparison:
    """
    The same impact of several bags side by side, against the first bag.

    Attributes
    ----------
    names
        Bag names, the baseline first.
    impact
        Which impact of each bag is compared (from 1).
    rows
        One row per compared figure.
    context
        ``locked``, ``preload_m``, ``threshold_nm`` and ``impact_speed_mps`` of each bag's
        impact.

    """

    names: Tuple[str, ...]
    impact: int
    rows: Tuple[ComparisonRow, ...]
    context: Dict[str, Tuple[Any, ...]]

    def to_dict(self) -> Dict[str, Any]:
        """Return the comparison as JSON-ready values."""
        return {'names': list(self.names), 'impact': self.impact,
                'rows': [{'key': r.key, 'label': r.label, 'unit': r.unit,
                          'values': [export_value(v) for v in r.values],
                          'reduction_pct': [export_value(v) for v in r.reduction_pct]}
                         for r in self.rows],
                'context': {k: [export_value(v) for v in vs] for k, vs in self.context.items()}}


def compare(analyses: Sequence[BagAnalysis], impact: int = 1) -> Comparison:
    """
    Put the ``impact``-th impact of each bag side by side, with the reduction against the first.

    Parameters
    ----------
    analyses
        At least two analysed bags; the first is the baseline (e.g. the locked linkage).
    impact
        Which impact of each bag, from 1.

    Returns
    -------
    Comparison
        The figures and reductions.

    Raises
    ------
    DataError
        Fewer than two bags, or a bag with fewer impacts than ``impact``.

    """
    if len(analyses) < 2:
        raise DataError('a comparison needs at least two bags')
    chosen = []
    for a in analyses:
        if len(a.impacts) < impact:
            raise DataError(f'{a.path}: the comparison needs impact {impact}, the bag has '
                            f'{len(a.impacts)} impact(s)')
        chosen.append(a.impacts[impact - 1])
    rows = []
    for key, label, unit in COMPARED:
        values = tuple(getattr(i, key) for i in chosen)
        base = values[0]
        reductions: List[Optional[float]] = [None]
        for v in values[1:]:
            ok = base is not None and v is not None and base != 0.0
            reductions.append(100.0 * (1.0 - v / base) if ok else None)
        rows.append(ComparisonRow(key, label, unit, values, tuple(reductions)))
    context = {k: tuple(getattr(i, k) for i in chosen)
               for k in ('locked', 'preload_m', 'threshold_nm', 'impact_speed_mps')}
    return Comparison(tuple(a.name for a in analyses), impact, tuple(rows), context)
