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
The one impact report: its keys, their units, and its text form.

``impact_monitor`` publishes each impact on ``impact/report`` as a
``diagnostic_msgs/DiagnosticStatus`` whose key-values are :data:`IMPACT_KEYS` (with the
streams' own figures and the ISO/TS 15066 assessment, ``pfl.*``, after them); ``analyze``
writes the same keys for the same figures (``ImpactAnalysis``, ``impacts.csv``, ``--json``)
and reads a recorded report back with :func:`parse_key_values`. A value is text in a
key-value: :func:`to_text` writes it (a float with every digit, ``repr``, so it reads back
exactly; a bool ``true``/``false``; a figure that does not exist empty), :func:`from_text`
reads it.

Keys before this release (:data:`FORMER_KEYS`: ``event``, ``hic36_t1``, ...) are read as
their new names for one release, so a bag recorded before still analyses.
"""

from dataclasses import dataclass
from typing import Any, Dict, Iterable, Optional, Tuple

from safe_linkage.core.errors import check_range, ParameterError
from safe_linkage.core.events import ImpactEvent
from safe_linkage.core.export import export_value
from safe_linkage.core.levels import ERROR, Level, OK, WARN
from safe_linkage.core.pfl_measured import MeasuredPfl

__all__ = ['IMPACT_KEYS', 'FORMER_KEYS', 'ImpactLimits', 'event_level', 'event_values',
           'to_text', 'from_text', 'parse_key_values', 'parse_status']

IMPACT_KEYS: Dict[str, Tuple[str, str]] = {
    'index': ('-', 'the impact in the run, from 1'),
    'start_s': ('s', 'stamp of the first contact sample above the on-threshold'),
    'duration_s': ('s', 'from the start to the last contact sample of the impact'),
    'hic36': ('-', 'HIC of the head acceleration, window at most 36 ms'),
    'hic36_t1_s': ('s', "start of HIC36's window (stamp)"),
    'hic36_t2_s': ('s', "end of HIC36's window (stamp)"),
    'hic15': ('-', 'HIC, window at most 15 ms'),
    'hic15_t1_s': ('s', "start of HIC15's window (stamp)"),
    'hic15_t2_s': ('s', "end of HIC15's window (stamp)"),
    'peak_force_n': ('N', 'largest contact force'),
    'peak_accel_mps2': ('m/s^2', 'largest head acceleration'),
    'contacts': ('-', 'contacts merged into the impact'),
    'truncated': ('-', 'the record ended during the impact'),
    'impact_speed_mps': ('m/s', "tip speed at the start (held from tip/twist's stamps)"),
    'preload_m': ('m', 'x_so at the start, the tensor motor position'),
    'threshold_nm': ('N*m', 'T_i at the start; null (infinite) for a locked linkage'),
    'payload_kg': ('kg', 'payload carried at the start'),
    'locked': ('-', 'the linkage locked at the start'),
    'ais3_risk': ('-', 'Prasad-Mertz probability of AIS 3+ head injury from HIC36'),
    'problems': ('-', 'what makes the figures doubtful, or empty'),
}
"""The figures every impact report carries, live and offline: key -> (unit, meaning)."""

FORMER_KEYS = {'event': 'index', 'hic36_t1': 'hic36_t1_s', 'hic36_t2': 'hic36_t2_s',
               'hic15_t1': 'hic15_t1_s', 'hic15_t2': 'hic15_t2_s'}
"""The live report's keys before they were the offline analysis's: read for one release."""


def to_text(value: Any) -> str:
    """Return a report value as key-value text (:func:`~safe_linkage.core.export.export_value`)."""
    return export_value(value, text=True)


def from_text(text: str) -> Any:
    """Return a key-value's value: ``true``/``false`` a bool, a number a float, else text."""
    if text in ('true', 'false'):
        return text == 'true'
    try:
        return float(text)
    except ValueError:
        return text


def parse_key_values(pairs: Iterable[Tuple[str, str]]) -> Dict[str, Any]:
    """
    Return ``{key: value}`` of a report's key-value pairs, former keys under their new names.

    A pair under a former key gives way to the same figure under its new key.
    """
    out: Dict[str, Any] = {}
    former: Dict[str, Any] = {}
    for key, text in pairs:
        if key in FORMER_KEYS:
            former[FORMER_KEYS[key]] = from_text(text)
        else:
            out[key] = from_text(text)
    for key, value in former.items():
        out.setdefault(key, value)
    return out


def parse_status(status: Any) -> Dict[str, Any]:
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
        (:func:`parse_key_values`: ``true`` and ``false`` as bool,
        numbers as float, ``inf`` and ``nan`` too, else the text; a report recorded with the
        former keys under the new ones).

    """
    out: Dict[str, Any] = {'name': status.name, 'level': int(Level.of(status.level)),
                           'message': status.message}
    out.update(parse_key_values((kv.key, kv.value) for kv in status.values))
    return out


@dataclass(frozen=True)
class ImpactLimits:
    """
    The HIC36 and peak-force limits an impact's level is judged by, checked.

    Parameters
    ----------
    hic36_warn, hic36_error
        HIC36 above which an impact is WARN, ERROR; the first at most the second.
    peak_force_warn, peak_force_error
        Peak contact force above which an impact is WARN, ERROR [N]; the first at most the
        second.

    """

    hic36_warn: float = 10.0
    hic36_error: float = 100.0
    peak_force_warn: float = 500.0
    peak_force_error: float = 1000.0

    def __post_init__(self) -> None:
        """Refuse a WARN limit above its ERROR limit, naming both parameters."""
        for kind, unit in (('hic36', ''), ('peak_force', 'N')):
            warn, error = getattr(self, f'{kind}_warn'), getattr(self, f'{kind}_error')
            check_range(f'{kind}_error', unit, error, 0.0)
            if not 0.0 <= warn <= error:
                raise ParameterError(f'{kind}_warn', unit, warn,
                                     f'[0, {kind}_error = {error!r}]')


def event_level(event: ImpactEvent, limits: ImpactLimits,
                pfl: Optional[MeasuredPfl] = None) -> Level:
    """
    Return OK, WARN or ERROR for an event against HIC36, peak-force and ISO/TS 15066 limits.

    An impact whose HIC could not be measured is ERROR (its injury figure is unknown); one
    with doubtful data (``event.problems``), or whose force or pressure exceeds the body
    region's limits (``pfl``), is at least WARN.
    """
    if not event.measured:
        return ERROR
    if event.hic36 > limits.hic36_error or event.peak_force_n > limits.peak_force_error:
        return ERROR
    if (event.hic36 > limits.hic36_warn or event.peak_force_n > limits.peak_force_warn
            or event.problems or event.truncated
            or (pfl is not None and pfl.assessment.within_limits is False)):
        return WARN
    return OK


def event_values(event: ImpactEvent, context: dict) -> dict:
    """Return the report's key-value figures of one event and its context at impact."""
    values = {
        'index': event.index,
        'start_s': event.start_s,
        'hic36': event.hic36, 'hic36_t1_s': event.hic36_t1_s, 'hic36_t2_s': event.hic36_t2_s,
        'hic15': event.hic15, 'hic15_t1_s': event.hic15_t1_s, 'hic15_t2_s': event.hic15_t2_s,
        'peak_force_n': event.peak_force_n, 'peak_accel_mps2': event.peak_accel_mps2,
        'duration_s': event.duration_s, 'contacts': event.contacts,
        'truncated': event.truncated, 'measured': event.measured,
        'hic36_gap_s': event.hic36_gap_s,
    }
    for name, q in (('force', event.force), ('accel', event.accel)):
        if q is None:
            continue
        values.update({f'{name}_samples': q.samples, f'{name}_rate_hz': q.rate_hz,
                       f'{name}_missing': q.missing, f'{name}_max_gap_s': q.max_gap_s,
                       f'{name}_out_of_order_in_event': q.out_of_order,
                       f'{name}_duplicated_in_event': q.duplicated,
                       f'{name}_not_finite_in_event': q.not_finite})
    values['problems'] = '; '.join(event.problems)
    values.update(context)
    return values
