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
The preload controller's core, ROS-free: one concern a module.

- ``rule``: the rule, required threshold = ``max(margin x load, min_threshold)``, and its x_so
  (the loads and equations (1)-(2) are :mod:`safe_linkage.core.linkage`'s).
- ``schedule``: the preload raised early enough over a motion plan for a speed-limited motor,
  and whether the motor is ready for it.
- ``payload``: the payload planned for: the least-squares estimate and every source fused.
- ``watch``: the check that the linkage is closed out of contact, on every sample.
- ``controller``: the ROS-free ``Controller`` (what the node forwards every message to) and
  its control step.
- ``settings``: the controller's settings, each default, unit, range and description once.
- ``prediction``: predicted head-impact figures against tip speed and preload.
- ``findings``: the levels, the record of a finding, and how findings are summed up.

Import each name from its module; this package re-exports nothing.
"""
