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

Modules:

- ``errors``: the exception hierarchy (quantity, unit, value, valid range).
- ``scenario``: frozen, validated parameter sets, loaded from YAML with overrides.
- ``linkage``: equations (1)-(6), the torque law with its stop, the tensor motor, the loads
  a closed linkage carries for a base motion.
- ``contact``: the cover (Avalle foam, or an elastomer layer confined by its bonded faces) in
  series with the skull spring.
- ``dynamics``: the 3-DOF equations of motion, on floats or on arrays (``elementwise``).
- ``integrate``: the adaptive Dormand-Prince integrator, whole runs and step by step.
- ``dopri``: the Dormand-Prince 5(4) step itself (tableau, trial step, interpolant), written
  once for the interpreted path, the compiled kernel and the lockstep batch.
- ``kernel``: the choice between the compiled kernel and the interpreted path (``kernel=``
  of ``simulate``, ``simulate_batch``, sweeps and the live simulator), and the kernel's front.
- ``compiled``: those same equations, integrator step and HIC compiled with numba (imported
  only when the kernel is wanted).
- ``impact``: ``simulate`` and ``simulate_batch`` (``runs``), the time series and the summary
  (``records``).
- ``injury``: HIC (any window, t1/t2), the SAE J211 CFC filter, and ``ImpactFigures``,
  the one record of an impact's figures.
- ``pfl``: ISO/TS 15066 power and force limiting (a package: ``limits``, ``assessment``,
  ``energy``): the body-region limits (loaded from
  ``config/iso_ts_15066.yaml``), an impact's verdict, the Annex A.3 energy model.
- ``pfl_measured``: the ISO/TS 15066 assessment and AIS risk of a measured impact, as the
  monitor and the bag analysis both report it (the pressure over a configured area).
- ``risk``: injury risk curves (the Prasad–Mertz AIS≥3 risk from HIC36).
- ``sensor``: an accelerometer's band and range applied to a simulated acceleration, and the
  first peak of a record.
- ``events``: contact phases (``phases``), and the event detector the monitor and the bag
  analysis share (``detector``, its settings and records in ``records``).
- ``live``: the impact model stepped on with a motion cycle and run-time inputs (arm_sim).
- ``motion``: the base joint's motion cycle.
- ``hold``: when the simulated arm is held at rest (the interlock and the watchdog), as a
  frozen decision.
- ``preload``: the preload controller's rule, schedule, payload estimate, watch, control step
  and impact prediction, a module each (the loads they plan for are ``linkage``'s).
- ``export``: the one way a figure is written to JSON or CSV.

Nothing here imports rclpy.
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
