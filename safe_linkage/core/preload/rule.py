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
The preload controller's rule: how much threshold to keep above the load, and the x_so of it.

Required threshold ``T = max(margin * load, min_threshold)``, then
``x_so = (T / r + F_axial) / K_s`` from equations (1)-(2)
(:func:`safe_linkage.core.linkage.preload_for_threshold`), with the loads of
:func:`safe_linkage.core.linkage.linkage_load`.
"""

from dataclasses import dataclass

from safe_linkage.core.errors import check_range
from safe_linkage.core.linkage import LinkageLoad, preload_for_threshold
from safe_linkage.core.scenario import Scenario

__all__ = ['PreloadRule', 'required_preload']


@dataclass(frozen=True)
class PreloadRule:
    """
    How much threshold to keep above the load.

    Parameters
    ----------
    margin
        Required threshold over the load [-], at least 1.
    min_threshold
        Floor of the required threshold [N·m], for loads the model does not see (sensor
        noise, small disturbances).

    """

    margin: float = 1.2
    min_threshold: float = 0.5

    RANGES = {'margin': ('', 1.0, 10.0), 'min_threshold': ('N·m', 0.0, 1000.0)}
    """``{name: (unit, low, high)}``: closed ranges."""

    def __post_init__(self) -> None:
        for name, (unit, low, high) in self.RANGES.items():
            object.__setattr__(self, name, check_range(name, unit, getattr(self, name), low,
                                                       high))

    def threshold(self, load_nm: float) -> float:
        """Return the required threshold [N·m] for a load [N·m]."""
        return max(self.margin * abs(load_nm), self.min_threshold)


def required_preload(scenario: Scenario, load: LinkageLoad, rule: PreloadRule) -> float:
    """
    Return the spring compression ``x_so`` [m] that holds a load with the rule's margin.

    Not clipped to the motor's travel: compare with ``linkage.max_preload`` to know whether
    the spring can hold it.
    """
    return preload_for_threshold(scenario.linkage, rule.threshold(load.torque_nm), load.axial_n)
