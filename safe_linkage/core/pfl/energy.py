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
The energy model of ISO/TS 15066, Annex A.3: the largest permissible relative speed.

::

    E = F²/(2k) = (p A)²/(2k) = ½ μ v_rel²,   μ = (1/m_H + 1/m_R)⁻¹,   m_R = M/2 + m_L
    v_rel,max = F_max / √(μ k) = p_max A / √(μ k)   (the smaller of the two)
"""

from dataclasses import dataclass, fields
import math
from typing import Any, Dict, Tuple

from safe_linkage.core.errors import check_range, ParameterError
from safe_linkage.core.export import export_value
from safe_linkage.core.pfl.limits import BodyRegion

__all__ = ['EnergyModel', 'energy_model', 'arm_masses']


@dataclass(frozen=True)
class EnergyModel:
    """
    The energy model of ISO/TS 15066, Annex A.3: the largest permissible relative speed.

    Attributes
    ----------
    region, region_name, area, area_name
        The body region and the area whose pressure limit applies.
    moving_mass_kg, payload_kg
        ``M``, the total mass of the robot's moving parts, and ``m_L``, the payload with
        the tool [kg].
    robot_mass_kg
        ``m_R = M/2 + m_L`` [kg].
    body_mass_kg
        ``m_H``, the region's effective mass [kg].
    reduced_mass_kg
        ``μ = (1/m_H + 1/m_R)⁻¹`` [kg].
    spring_constant_npm
        ``k`` [N/m].
    limits_basis
        ``'transient'`` or ``'quasi-static'``, as for :class:`PflAssessment`.
    transient_rule
        The region's transient rule as a sentence.
    force_limit_n, pressure_limit_pa, contact_area_m2
        The limits applied [N, Pa] and the smaller contact area ``A`` [m²].
    force_speed_mps, pressure_speed_mps
        ``F_max / √(μk)`` and ``p_max A / √(μk)`` [m/s].
    max_speed_mps
        ``v_rel,max``, the smaller of the two [m/s].
    governing
        ``'force'`` or ``'pressure'``: which limit sets ``max_speed_mps``.
    energy_limit_j
        ``½ μ v_rel,max²`` [J], the limit energy ``F²/(2k)`` of the governing limit.

    """

    region: str
    region_name: str
    area: str
    area_name: str
    moving_mass_kg: float
    payload_kg: float
    robot_mass_kg: float
    body_mass_kg: float
    reduced_mass_kg: float
    spring_constant_npm: float
    limits_basis: str
    transient_rule: str
    force_limit_n: float
    pressure_limit_pa: float
    contact_area_m2: float
    force_speed_mps: float
    pressure_speed_mps: float
    max_speed_mps: float
    governing: str
    energy_limit_j: float

    def to_dict(self) -> Dict[str, Any]:
        """Return the figures as a flat JSON-ready dictionary."""
        return {f.name: export_value(getattr(self, f.name)) for f in fields(self)}


def energy_model(region: BodyRegion, moving_mass_kg: float, payload_kg: float,
                 contact_area_m2: float, contact: str = 'transient') -> EnergyModel:
    """
    Return the standard's largest permissible relative speed for a robot and a region.

    Parameters
    ----------
    region
        The body region (its most restrictive area's pressure limit applies, or its one
        area after :meth:`BodyRegion.only`).
    moving_mass_kg
        ``M``, the total mass of the moving parts of the robot [kg].
    payload_kg
        ``m_L``, the payload including the tool [kg].
    contact_area_m2
        ``A``, the smaller of the robot's and the body's contact areas [m²].
    contact
        ``'transient'`` or ``'quasi-static'``: which limits apply (a region with no
        transient values is held to its quasi-static ones, never twice them).

    Returns
    -------
    EnergyModel
        ``m_R``, ``μ``, the speeds from the force and the pressure limit, and the smaller.

    """
    if contact not in ('transient', 'quasi-static'):
        raise ParameterError('contact', '', contact, "'transient' or 'quasi-static'")
    big_m = check_range('moving mass M', 'kg', moving_mass_kg, 0.0, math.inf, low_open=True)
    m_l = check_range('payload m_L', 'kg', payload_kg, 0.0)
    area_m2 = check_range('contact_area', 'm²', contact_area_m2, 0.0, math.inf, low_open=True)
    m_r = big_m / 2.0 + m_l
    m_h = region.effective_mass_kg
    mu = 1.0 / (1.0 / m_h + 1.0 / m_r)
    k = region.spring_constant_npm
    basis, force_limit, pressure_limit = region.limits(contact)
    root = math.sqrt(mu * k)
    v_force = force_limit / root
    v_pressure = pressure_limit * area_m2 / root
    v_max = min(v_force, v_pressure)
    area = region.area()
    return EnergyModel(
        region=region.key, region_name=region.name, area=area.key, area_name=area.name,
        moving_mass_kg=big_m, payload_kg=m_l, robot_mass_kg=m_r, body_mass_kg=m_h,
        reduced_mass_kg=mu, spring_constant_npm=k, limits_basis=basis,
        transient_rule=region.transient_rule(), force_limit_n=force_limit,
        pressure_limit_pa=pressure_limit, contact_area_m2=area_m2, force_speed_mps=v_force,
        pressure_speed_mps=v_pressure, max_speed_mps=v_max,
        governing='force' if v_force <= v_pressure else 'pressure',
        energy_limit_j=0.5 * mu * v_max * v_max)


def arm_masses(scenario) -> Tuple[float, float]:
    """
    Return ``(M, m_L)`` of a scenario's arm as the standard defines them [kg].

    ``M`` is the total mass of the robot's moving parts: both links and the extra mass on
    the proximal link (``arm.m1 + arm.m2 + arm.proximal_mass``); ``m_L`` the payload with
    the tool (``arm.payload``). The standard's ``m_R = M/2 + m_L`` knows nothing of the
    linkage: it is the same for a locked and a free one.
    """
    arm = scenario.arm
    return arm.m1 + arm.m2 + arm.proximal_mass, arm.payload
