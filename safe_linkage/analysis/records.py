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
The records of a bag's analysis: its settings, each impact and the whole bag.

What :func:`~safe_linkage.analysis.analyze.analyze_bag` returns; ``to_dict`` is the form
``analyze --json`` writes (strict JSON: null for NaN and infinity), with the one impact
report's keys (:mod:`safe_linkage.core.report`).
"""


from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

import numpy as np

from safe_linkage.core.errors import check_range, ParameterError
from safe_linkage.core.events import DetectorSettings
from safe_linkage.core.export import export_value
from safe_linkage.core.injury import ACCEL_UNITS, HasImpactFigures, ImpactFigures
from safe_linkage.core.pfl import BodyRegion, PflAssessment
from safe_linkage.core.pfl_measured import CONTACT_AREA, CONTACT_AREA_RANGE
from safe_linkage.core.scenario import GRAVITY

__all__ = ['AnalyzeSettings', 'ImpactSeries', 'ImpactAnalysis', 'BagAnalysis']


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
