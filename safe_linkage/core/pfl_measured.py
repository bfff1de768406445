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
The ISO/TS 15066 assessment of a measured impact, as the monitor and ``analyze`` report it.

A measured contact force has no contact area: the pressure is over a configured one (the
monitor's ``pfl_contact_area``, ``analyze --contact-area``; by default the reference arm's
cover, 4 cm²). Both call :func:`measured_assessment` on an impact's peak force and HIC36 and
write :func:`report_values`, so the live report and the offline analysis of the same impact
carry the same keys and the same values. The assessment itself is
:func:`safe_linkage.core.pfl.assess`.
"""

from dataclasses import dataclass
import math
from typing import Any, Dict, Mapping, Optional

from safe_linkage.core.errors import check_range, LimitsError, ParameterError
from safe_linkage.core.pfl import assess, BodyRegion, PFL_FIELDS, PflAssessment, region_for
from safe_linkage.core.risk import ais3_risk

__all__ = ['CONTACT_AREA', 'CONTACT_AREA_RANGE', 'MEASURED_AREA_SOURCE', 'MeasuredPfl',
           'measured_assessment', 'measured_region', 'report_values']

CONTACT_AREA = 4.0e-4
"""The contact area a measured impact's pressure is over by default [m²]: the reference
arm's cover (``config/reference_arm.yaml``, ``cover.area``)."""

CONTACT_AREA_RANGE = (1.0e-5, 0.01)
"""The valid contact areas [m²], those of ``cover.area``."""

MEASURED_AREA_SOURCE = ('configured: a measured force has no contact area; the one given '
                        "(the monitor's pfl_contact_area, analyze --contact-area), the "
                        "cover's")
"""How the pressure's contact area is found for a measured impact."""


@dataclass(frozen=True)
class MeasuredPfl:
    """
    One measured impact's assessment and head-injury risk.

    Attributes
    ----------
    assessment
        The impact against the body region's limits.
    ais3_risk
        Prasad–Mertz ``p(AIS >= 3)`` from HIC36 [-]; NaN when HIC36 was not measured.

    """

    assessment: PflAssessment
    ais3_risk: float


def measured_region(limits: Optional[str], region: Optional[str], area: Optional[str],
                    names: Mapping[str, str]) -> BodyRegion:
    """
    Return the body region a monitor or an analysis assesses, refusals naming its options.

    Parameters
    ----------
    limits
        The limits file, a name or a path (None or ``''``: the shipped one).
    region, area
        A region of the file and one of its areas (None or ``''``: the file's default
        region, the region's lowest pressure limit).
    names
        ``{'limits': ..., 'region': ..., 'area': ...}``: the parameter or option each is
        given by, named in the error.

    Returns
    -------
    BodyRegion
        The region. A region or an area not in the file, or a limits file that cannot be
        read or understood, raises :class:`~safe_linkage.core.errors.ParameterError` naming
        the parameter, the value and what is valid.

    """
    try:
        return region_for(region or None, limits or None, area or None)
    except ParameterError as exc:
        quantity = names.get(exc.quantity, exc.quantity)
        if exc.quantity not in ('region', 'area'):
            # A bad value inside the file: the file is what the user set.
            raise ParameterError(names['limits'], '', limits, 'a valid limits file',
                                 str(exc)) from None
        raise ParameterError(quantity, exc.unit, exc.value, exc.valid_range,
                             exc.reason) from None
    except LimitsError as exc:
        raise ParameterError(names['limits'], '', limits, 'a YAML limits file or a name on '
                             'the configuration path; empty: the shipped iso_ts_15066',
                             str(exc)) from None


def measured_assessment(peak_force_n: Optional[float], hic36: float, region: BodyRegion,
                        contact_area_m2: float = CONTACT_AREA) -> MeasuredPfl:
    """
    Judge a measured impact against a body region, and its AIS≥3 risk from HIC36.

    Parameters
    ----------
    peak_force_n
        The impact's peak contact force [N]; None or NaN when no force was measured.
    hic36
        Its HIC36 [-]; NaN when not measured.
    region
        The body region (:func:`measured_region`).
    contact_area_m2
        The configured contact area [m²], within :data:`CONTACT_AREA_RANGE`.

    Returns
    -------
    MeasuredPfl
        The assessment (the contact transient: the head is free to recoil) and the risk.

    """
    area = check_range('contact_area', 'm²', contact_area_m2, *CONTACT_AREA_RANGE)
    force = None if peak_force_n is None or not math.isfinite(peak_force_n) else peak_force_n
    hic = math.nan if hic36 is None else float(hic36)
    risk = ais3_risk(hic) if math.isfinite(hic) and hic >= 0.0 else math.nan
    return MeasuredPfl(assess(force, region, area, MEASURED_AREA_SOURCE), risk)


def report_values(measured: MeasuredPfl) -> Dict[str, Any]:
    """
    Return ``ais3_risk`` and the assessment's ``pfl.*`` as a report's key-values.

    Parameters
    ----------
    measured
        The impact's assessment and risk.

    Returns
    -------
    dict
        ``{'ais3_risk': float, 'pfl.region': str, ...}``: every field of the assessment
        (:data:`~safe_linkage.core.pfl.PFL_FIELDS`) with its value, None where there is
        none; a key-value's text is the value as a CSV cell writes it (a float's repr,
        ``true``/``false``, None empty), as :meth:`PflAssessment.key_values` gives it.

    """
    a = measured.assessment
    return {'ais3_risk': float(measured.ais3_risk),
            **{f'pfl.{name}': getattr(a, name) for name in PFL_FIELDS}}
