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
safe_linkage: a spring-preloaded flexible safety linkage for collaborative robot arms.

The public API for scripts and notebooks::

    from safe_linkage import load_scenario, simulate
    result = simulate(load_scenario('reference_arm', overrides={'linkage.locked': True}))
    print(result.summary.peak_force_n, result.summary.hic36)

What the package holds:

- ``core``: the ROS-free physics and analysis (scenarios, linkage, contact, dynamics, the
  integrator, impacts, HIC, contact events, the live simulation, preload planning, the
  ISO/TS 15066 assessment and the AIS risk).
- ``bag``: rosbag2 MCAP bags without ROS (write, read, reindex, info, play schedule) and
  the offline analysis of recorded impacts (``analyze``, its text, CSV and plots).
- ``studies``: the paper's studies, the reference table, sweeps, the safe speed and the
  minimum preload.
- ``nodes``: the ROS 2 nodes (rclpy glue over the core) and ``bringup``.
- ``cli``: the ``safe-linkage`` command line (``__main__``: ``python -m safe_linkage``).
- ``names``: topic, service, node, joint and frame names; ``description``: the frames and
  the transforms from the core's plane (``frames``), the URDF (``robot_model``).

Everything outside ``safe_linkage.nodes`` is ROS-free.
"""

__version__ = '0.1.0'

# Everything loads on first use (PEP 562): the console scripts (entry_points) import this
# package before anything else, and a Python package missing there must be their own one
# line, not a traceback from here; and nodes should not pay at start-up for scipy.optimize,
# the study modules and their imports.
_CORE = ('cfc_filter', 'DataError', 'hic', 'HicResult', 'ImpactResult', 'ImpactSummary',
         'load_scenario', 'ParameterError', 'SafeLinkageError', 'Scenario', 'ScenarioError',
         'simulate', 'simulate_batch', 'SolverOptions')
_STUDIES = {'min_preload': 'safe_linkage.studies.min_preload',
            'safe_speed': 'safe_linkage.studies.safe_speed',
            'sweep': 'safe_linkage.studies.sweep'}


def __getattr__(name: str):
    """Return a public name, importing its module on first use (PEP 562)."""
    import importlib
    if name in _CORE:
        return getattr(importlib.import_module('safe_linkage.core'), name)
    if name in _STUDIES:
        return getattr(importlib.import_module(_STUDIES[name]), name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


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
    '__version__',
    'cfc_filter',
    'hic',
    'load_scenario',
    'min_preload',
    'safe_speed',
    'simulate',
    'simulate_batch',
    'sweep',
]
