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
The ROS-free core: every piece of physics and analysis, once.

Modules: ``errors`` (exception hierarchy), ``scenario`` (validated parameter sets),
``linkage`` (equations (1)-(6), torque law, tensor motor), ``contact`` (foam cover in series
with the skull), ``dynamics`` (3-DOF equations of motion), ``integrate`` (the adaptive
integrator), ``impact`` (whole runs and batches), ``injury`` (HIC, CFC filter) and
``events`` (contact phases). Nothing here imports rclpy.
"""

from safe_linkage.core.errors import DataError, ParameterError, SafeLinkageError, ScenarioError
from safe_linkage.core.impact import ImpactResult, ImpactSummary, simulate, simulate_batch
from safe_linkage.core.injury import cfc_filter, hic, HicResult
from safe_linkage.core.integrate import SolverOptions
from safe_linkage.core.scenario import load_scenario, Scenario

__all__ = [
    'DataError',
    'HicResult',
    'ImpactResult',
    'ImpactSummary',
    'ParameterError',
    'SafeLinkageError',
    'Scenario',
    'ScenarioError',
    'SolverOptions',
    'cfc_filter',
    'hic',
    'load_scenario',
    'simulate',
    'simulate_batch',
]
