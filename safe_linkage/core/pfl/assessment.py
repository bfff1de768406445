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
One impact's peak force judged against a body region's ISO/TS 15066 limits.

:func:`assess` returns a frozen :class:`PflAssessment` (``to_dict`` and ``key_values`` give
it as flat keys). A contact in this model is transient: the head is free to recoil on its
neck, nothing clamps it. The standard gives no transient values for the skull, the forehead
and the face: such contact is not permissible, and every assessment of them says so. They
are compared with their quasi-static values, the only ones the standard gives, never with
twice them.
"""

from dataclasses import dataclass, fields
import math
import textwrap
from typing import Any, Dict, Optional, Tuple

from safe_linkage.core.errors import check_range, ParameterError
from safe_linkage.core.export import export_value
from safe_linkage.core.pfl.limits import BodyRegion

__all__ = ['PflAssessment', 'PFL_FIELDS', 'PFL_TABLE_FIELDS', 'CONTACT_AREA_SOURCE',
           'TRANSIENT_CONTACT', 'assess']

CONTACT_AREA_SOURCE = ('cover.area: the contact model has one fixed contact area, it does '
                       'not compute one that changes with the compression')
"""How the pressure's contact area is found for a simulated impact."""

TRANSIENT_CONTACT = ('transient: the head is free to recoil on its neck spring, nothing '
                     'clamps it')
"""The kind of contact every impact of this model is, and why."""


@dataclass(frozen=True)
class PflAssessment:
    """
    One impact judged against a body region's limits, as ISO/TS 15066 judges it.

    Attributes
    ----------
    region, region_name
        The body region (its key and name).
    area, area_name
        The specific area whose pressure limit applies (by default the region's lowest).
    limits_file
        The limits file the region is from.
    contact
        The kind of contact: ``'transient'`` or ``'quasi-static'``.
    transient_permissible
        Whether the standard permits transient contact with the region.
    transient_rule
        The region's transient rule as a sentence (``not permissible`` for the head).
    limits_basis
        The values applied: ``'transient'`` (2 × the quasi-static ones) or
        ``'quasi-static'`` (a quasi-static contact, or a region with no transient values).
    peak_force_n
        The impact's peak contact force [N] (None when no force was measured).
    force_limit_n
        The force limit applied [N].
    quasi_static_force_limit_n, transient_force_limit_n
        The region's two force limits [N]; the transient one None where the standard gives
        none (``transient_rule`` says why).
    contact_area_m2, contact_area_source
        The contact area the pressure is over [m²] and where it comes from.
    peak_pressure_pa, pressure_limit_pa
        Peak pressure ``F / A`` and the limit applied [Pa] (1 N/cm² = 1e4 Pa).
    spring_constant_npm
        The region's spring constant ``k`` [N/m].
    energy_j, energy_limit_j
        The energy the region's linear spring holds at the peak force, ``F² / (2k)``, and
        the limit ``F_lim² / (2k)`` with ``F_lim`` the smaller of the force limit and
        ``p_lim A`` [J].
    force_ratio, pressure_ratio, energy_ratio
        Each figure over its limit [-] (None when no force was measured).
    within_limits
        Whether force and pressure are within the limits applied (None: not assessed).
    verdict
        ``'within limits'``, ``'exceeds limits'``, ``'not permissible'`` (a transient
        contact with a region that permits none) or ``'not assessed'``.
    reason
        The verdict in one sentence.

    """

    region: str
    region_name: str
    area: str
    area_name: str
    limits_file: str
    contact: str
    transient_permissible: bool
    transient_rule: str
    limits_basis: str
    peak_force_n: Optional[float]
    force_limit_n: float
    quasi_static_force_limit_n: float
    transient_force_limit_n: Optional[float]
    contact_area_m2: float
    contact_area_source: str
    peak_pressure_pa: Optional[float]
    pressure_limit_pa: float
    spring_constant_npm: float
    energy_j: Optional[float]
    energy_limit_j: float
    force_ratio: Optional[float]
    pressure_ratio: Optional[float]
    energy_ratio: Optional[float]
    within_limits: Optional[bool]
    verdict: str
    reason: str

    def to_dict(self) -> Dict[str, Any]:
        """Return the assessment as flat JSON-ready key-values (keys: :data:`PFL_FIELDS`)."""
        return {name: export_value(getattr(self, name)) for name in PFL_FIELDS}

    def key_values(self, prefix: str = 'pfl.') -> Tuple[Tuple[str, str], ...]:
        """
        Return the assessment as ``(key, text)`` pairs, e.g. for a diagnostic status.

        Parameters
        ----------
        prefix
            Put before every key.

        Returns
        -------
        tuple of (str, str)
            Every field, its value as a CSV cell writes it (full precision; None empty).

        """
        return tuple((f'{prefix}{name}', export_value(getattr(self, name), text=True))
                     for name in PFL_FIELDS)

    def text_lines(self) -> Tuple[str, ...]:
        """Return the assessment as the indented lines ``safe-linkage simulate`` prints."""
        head = (f'  ISO/TS 15066, {self.region_name.lower()} ({self.area_name.lower()}), '
                f'{self.contact} contact: {self.verdict}')
        lines = [head] + textwrap.wrap(self.reason, 92, initial_indent='    ',
                                       subsequent_indent='    ')
        if self.peak_force_n is None:
            return tuple(lines)
        basis = ('transient values (2 × the quasi-static ones)'
                 if self.limits_basis == 'transient' else 'quasi-static values'
                 + ('' if self.transient_permissible else
                    ', the only ones the standard gives for this region; no 2× applied'))
        lines += [
            f'    limits applied: the {basis}',
            f'    peak force      {self.peak_force_n:10.1f} N     of {self.force_limit_n:g} N'
            f'        {self.force_ratio:8.3f} ×',
            f'    peak pressure   {self.peak_pressure_pa / 1e4:10.2f} N/cm² of '
            f'{self.pressure_limit_pa / 1e4:g} N/cm²    {self.pressure_ratio:8.3f} ×   '
            f'(over {1e4 * self.contact_area_m2:g} cm², {self.contact_area_source.split(":")[0]})',
            f'    energy F²/(2k)  {self.energy_j:10.4g} J     of {self.energy_limit_j:.4g} J   '
            f"{self.energy_ratio:8.3f} ×   (the region's spring, k = "
            f'{self.spring_constant_npm / 1e3:g} N/mm)']
        return tuple(lines)


PFL_FIELDS = tuple(f.name for f in fields(PflAssessment))
"""The keys of :meth:`PflAssessment.to_dict`, in order."""

PFL_TABLE_FIELDS = ('region', 'area', 'contact', 'limits_basis', 'force_limit_n',
                    'pressure_limit_pa', 'force_ratio', 'peak_pressure_pa', 'pressure_ratio',
                    'energy_j', 'energy_limit_j', 'energy_ratio', 'within_limits', 'verdict')
"""The fields of an assessment a table of many impacts needs (a sweep's CSV columns): the
region and what varies from impact to impact, not the sentences that do not."""


def assess(peak_force_n: Optional[float], region: BodyRegion, contact_area_m2: float,
           contact_area_source: str = CONTACT_AREA_SOURCE,
           contact: str = 'transient') -> PflAssessment:
    """
    Judge one impact's peak force against a body region's limits.

    Parameters
    ----------
    peak_force_n
        The impact's peak contact force [N]; None or NaN when no force was measured.
    region
        The body region (see :func:`region_for`); its most restrictive area's pressure
        limit applies, or its one area after :meth:`BodyRegion.only`.
    contact_area_m2
        The contact area the force is spread over [m²].
    contact_area_source
        Where the area comes from (said in the record).
    contact
        ``'transient'`` (the body free to recoil: every impact of this model) or
        ``'quasi-static'`` (clamped).

    Returns
    -------
    PflAssessment
        The figures, their ratios to the limits and the verdict.

    """
    if contact not in ('transient', 'quasi-static'):
        raise ParameterError('contact', '', contact, "'transient' or 'quasi-static'")
    area_m2 = check_range('contact_area', 'm²', contact_area_m2, 0.0, math.inf, low_open=True)
    area = region.area()
    basis, force_limit, pressure_limit = region.limits(contact)
    k = region.spring_constant_npm
    governing = min(force_limit, pressure_limit * area_m2)
    energy_limit = governing * governing / (2.0 * k)
    common = {
        'region': region.key, 'region_name': region.name, 'area': area.key,
        'area_name': area.name, 'limits_file': region.limits_file, 'contact': contact,
        'transient_permissible': region.transient_permissible,
        'transient_rule': region.transient_rule(), 'limits_basis': basis,
        'force_limit_n': force_limit, 'quasi_static_force_limit_n': region.force_limit_n,
        'transient_force_limit_n': region.transient_force_limit_n,
        'contact_area_m2': area_m2, 'contact_area_source': contact_area_source,
        'pressure_limit_pa': pressure_limit, 'spring_constant_npm': k,
        'energy_limit_j': energy_limit}
    if peak_force_n is None or not math.isfinite(float(peak_force_n)):
        return PflAssessment(
            peak_force_n=None, peak_pressure_pa=None, energy_j=None, force_ratio=None,
            pressure_ratio=None, energy_ratio=None, within_limits=None,
            verdict='not assessed',
            reason='no contact force was measured, so force, pressure and energy cannot be '
                   'set against the limits', **common)
    force = check_range('peak_force', 'N', peak_force_n, 0.0)
    pressure = force / area_m2
    energy = force * force / (2.0 * k)
    force_ratio = force / force_limit
    pressure_ratio = pressure / pressure_limit
    within = force_ratio <= 1.0 and pressure_ratio <= 1.0
    over = _over_text(force_ratio, pressure_ratio)
    if contact == 'transient' and not region.transient_permissible:
        verdict = 'not permissible'
        reason = (f'transient contact with the {region.name.lower()} is not permissible '
                  f'(ISO/TS 15066 gives no transient values for it); against its quasi-static '
                  f'values, applied unchanged (no 2×), the impact is '
                  + ('within them' if within else f'over them ({over})'))
    elif within:
        verdict = 'within limits'
        reason = (f'force and pressure are within the {basis} limits of the '
                  f'{region.name.lower()}')
    else:
        verdict = 'exceeds limits'
        reason = f'the impact exceeds the {basis} limits of the {region.name.lower()} ({over})'
    return PflAssessment(
        peak_force_n=force, peak_pressure_pa=pressure, energy_j=energy,
        force_ratio=force_ratio, pressure_ratio=pressure_ratio,
        energy_ratio=energy / energy_limit, within_limits=within, verdict=verdict,
        reason=reason, **common)


def _over_text(force_ratio: float, pressure_ratio: float) -> str:
    parts = []
    if force_ratio > 1.0:
        parts.append(f'force {force_ratio:.3g} × its limit')
    if pressure_ratio > 1.0:
        parts.append(f'pressure {pressure_ratio:.3g} × its limit')
    return ', '.join(parts)
