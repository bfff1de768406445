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

from typing import Any, Dict, Iterable, Tuple

from safe_linkage.core.export import export_value

__all__ = ['IMPACT_KEYS', 'FORMER_KEYS', 'to_text', 'from_text', 'parse_key_values']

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
