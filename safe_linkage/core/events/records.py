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
What the event detector reads and reports.

The message fields it reads a vector from, its settings, an impact event and the data
quality of each of its streams.
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

from safe_linkage.core.injury import HasImpactFigures, ImpactFigures

__all__ = ['ImpactEvent', 'DetectorSettings', 'SampleCounts', 'StreamQuality', 'ACCEL_FIELDS',
           'FORCE_FIELDS', 'GAP_FACTOR', 'RATE_TOLERANCE', 'REJECTED_KEPT']


ACCEL_FIELDS = {
    'geometry_msgs/msg/AccelStamped': ('accel', 'linear'),
    'sensor_msgs/msg/Imu': ('linear_acceleration',),
    'geometry_msgs/msg/Vector3Stamped': ('vector',),
}
"""Acceleration message types and the path to their three-axis vector."""

FORCE_FIELDS = {
    'geometry_msgs/msg/WrenchStamped': ('wrench', 'force'),
    'geometry_msgs/msg/Vector3Stamped': ('vector',),
}
"""Force message types and the path to their three-axis vector (the magnitude is used)."""

GAP_FACTOR = 1.5
"""A step between samples longer than this many times the stream's own step is a gap."""

RATE_TOLERANCE = 1e-3
"""A rate this close below ``min_accel_rate`` counts as at it: stamps carry nanoseconds and
floating-point rounding (a 10 kHz stream measures 9999.99 Hz)."""

REJECTED_KEPT = 10_000
"""Rejected samples remembered per stream (by stamp) to count them per event."""


@dataclass(frozen=True)
class StreamQuality:
    """
    What one stream held over an event.

    Attributes
    ----------
    samples
        Samples used, margins included.
    rate_hz
        Sample rate seen over the contacts: one over the median step between samples
        [Hz]; NaN with fewer than two samples.
    missing
        Samples missing over the contacts: for every step longer than
        :data:`GAP_FACTOR` times the median step, the samples that step skips.
    max_gap_s
        Longest step between samples over the contacts [s] (0 with fewer than two).
    out_of_order, duplicated, not_finite
        Samples set aside whose stamps fall in the event (an earlier stamp than one
        already received, a repeated stamp, a NaN or infinite value).
    first_s, last_s
        First and last sample time in the event's span [s]; NaN when there is none.

    """

    samples: int
    rate_hz: float
    missing: int
    max_gap_s: float
    out_of_order: int
    duplicated: int
    not_finite: int
    first_s: float
    last_s: float


@dataclass(frozen=True)
class ImpactEvent(HasImpactFigures):
    """
    One impact as the monitor and the bag analysis see it: a contact and its rebounds.

    Attributes
    ----------
    index
        Running number of the event, from 1.
    start_s, end_s
        First and last force sample above the on-threshold [s].
    figures
        Peak contact force [N] (NaN without force samples), peak head acceleration
        magnitude [m/s²] (NaN without acceleration), HIC36 and HIC15 over the event's
        acceleration with their windows [-, s, s], NaN when the acceleration does not
        cover the contacts (see ``problems``); each is an attribute of the event too
        (``event.hic36``).
    peak_force_time_s
        When the peak force occurred [s].
    contacts
        Number of separate contacts merged into the event (rebounds inside the window).
    truncated
        True when the data ended (or the monitor stopped, or a stream stopped) while the
        force was still above the off-threshold, so the figures may not be final.
    force, accel
        Data quality of each stream over the event (None in events built by hand).
    hic36_gap_s
        Longest step between acceleration samples inside the HIC36 window [s].
    problems
        What makes the figures doubtful, in words; empty when none. ``measured`` tells
        whether HIC could be computed at all.
    contact_spans
        ``(start, end)`` of each contact [s].

    """

    index: int
    start_s: float
    end_s: float
    figures: ImpactFigures
    peak_force_time_s: float
    contacts: int
    truncated: bool = False
    force: Optional[StreamQuality] = None
    accel: Optional[StreamQuality] = None
    hic36_gap_s: float = 0.0
    problems: Tuple[str, ...] = ()
    contact_spans: Tuple[Tuple[float, float], ...] = ()

    @property
    def duration_s(self) -> float:
        """Return the time from the first to the last sample above the on-threshold [s]."""
        return self.end_s - self.start_s

    @property
    def measured(self) -> bool:
        """Whether HIC was computed (the acceleration covered every contact)."""
        return math.isfinite(self.hic36)


@dataclass(frozen=True)
class DetectorSettings:
    """
    How contact events are found in force and acceleration streams.

    Parameters
    ----------
    on_threshold
        Force above which a contact starts [N].
    off_threshold
        Force below which it ends [N] (hysteresis), at most ``on_threshold``.
    merge_window
        A new contact within this time of the last one's end belongs to the same event
        [s] (the HIC36 window: its rebounds count in its HIC).
    margin
        Acceleration kept before the start and after the end of an event [s].
    max_delay
        How far one stream may run behind the other in stamp time and still be paired
        [s]: an event waits for the later stream until the earlier one is this far past
        what it needs, then closes with what arrived (and says what is missing).
    min_accel_rate
        Acceleration sample rate below which an event's HIC is doubtful [Hz] (SAE J211
        asks 10 kHz for CFC 1000).
    cfc
        SAE J211 channel frequency class to filter the acceleration with [Hz], or None.
        Each event's acceleration is filtered (zero phase) when it closes, with
        ``cfc_context`` of samples either side; the event waits for them.
    cfc_context
        Acceleration filtered beyond each end of an event and then cut off [s].
    max_event
        An event longer than this is closed (truncated) and a new one starts, so memory
        stays bounded during a contact that never ends [s].

    """

    on_threshold: float = 5.0
    off_threshold: float = 2.0
    merge_window: float = 0.036
    margin: float = 0.005
    max_delay: float = 0.2
    min_accel_rate: float = 10000.0
    cfc: Optional[float] = None
    cfc_context: float = 0.02
    max_event: float = 5.0

    def __post_init__(self) -> None:
        from safe_linkage.core.errors import check_range
        check_range('on_threshold', 'N', self.on_threshold, 0.0, 1e7, low_open=True)
        check_range('off_threshold', 'N', self.off_threshold, 0.0, self.on_threshold)
        check_range('merge_window', 's', self.merge_window, 0.0, 10.0)
        check_range('margin', 's', self.margin, 0.0, 1.0)
        check_range('max_delay', 's', self.max_delay, 0.0, 10.0)
        check_range('min_accel_rate', 'Hz', self.min_accel_rate, 0.0, 1e7)
        if self.cfc is not None:
            check_range('cfc', 'Hz', self.cfc, 0.0, 1e6, low_open=True)
        check_range('cfc_context', 's', self.cfc_context, 0.010, 1.0)
        check_range('max_event', 's', self.max_event, 0.0, 600.0, low_open=True)

    @property
    def accel_context(self) -> float:
        """Return the acceleration an event needs beyond its ends [s]."""
        return self.margin + (self.cfc_context if self.cfc is not None else 0.0)


@dataclass
class SampleCounts:
    """Samples the detector set aside, by reason (never fatal)."""

    accepted: int = 0
    out_of_order: int = 0
    duplicated: int = 0
    not_finite: int = 0
