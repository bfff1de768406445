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
Power and force limiting (PFL) after ISO/TS 15066:2016, Annex A: limits, verdicts, energy model.

The limits of every body region (Table A.2: the force limit of the region and the pressure
limit of each of its areas; Table A.3: its spring constant ``k`` and effective mass
``m_H``; the transient rule) are data, ``config/iso_ts_15066.yaml``, loaded and checked like
a scenario by :func:`load_limits`. :func:`assess` judges one impact's peak force against a
region and returns a frozen :class:`PflAssessment` (``to_dict`` and ``key_values`` give it
as flat keys). :func:`energy_model` is the standard's own estimate (Annex A.3) of the
largest permissible relative speed::

    E = F²/(2k) = (p A)²/(2k) = ½ μ v_rel²,   μ = (1/m_H + 1/m_R)⁻¹,   m_R = M/2 + m_L
    v_rel,max = F_max / √(μ k) = p_max A / √(μ k)   (the smaller of the two)

A contact in this model is transient: the head is free to recoil on its neck, nothing
clamps it. The standard gives no transient values for the skull, the forehead and the face:
such contact is not permissible, and every assessment of them says so. They are compared
with their quasi-static values, the only ones the standard gives, never with twice them.

Modules: ``limits`` (the regions and their limits, from ``config/iso_ts_15066.yaml``),
``assessment`` (an impact's verdict), ``energy`` (the Annex A.3 energy model). Their public
names are this package's.
"""

from safe_linkage.core.pfl.assessment import (assess, CONTACT_AREA_SOURCE, PFL_FIELDS,
                                              PFL_TABLE_FIELDS, PflAssessment,
                                              TRANSIENT_CONTACT)
from safe_linkage.core.pfl.energy import arm_masses, energy_model, EnergyModel
from safe_linkage.core.pfl.limits import (BodyArea, BodyRegion, DEFAULT_LIMITS, DEFAULT_REGION,
                                          Limits, limits_from_dict, load_limits, region_for,
                                          resolve_limits)

__all__ = [
    'BodyArea', 'BodyRegion', 'Limits', 'PflAssessment', 'EnergyModel', 'PFL_FIELDS',
    'PFL_TABLE_FIELDS',
    'DEFAULT_LIMITS', 'DEFAULT_REGION', 'CONTACT_AREA_SOURCE', 'TRANSIENT_CONTACT',
    'load_limits', 'limits_from_dict', 'resolve_limits', 'region_for', 'assess',
    'energy_model', 'arm_masses',
]
