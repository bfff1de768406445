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
What a recorded run shows: the analysis of a bag, read with :mod:`safe_linkage.bag`.

- ``analyze``: :func:`~safe_linkage.analysis.analyze.analyze_bag`, the impacts of a bag with
  the monitor's detector, their figures and their context by stamp.
- ``records``: its settings and what it returns (``AnalyzeSettings``, ``ImpactAnalysis``,
  ``BagAnalysis``), with the one impact report's keys (:mod:`safe_linkage.core.report`).
- ``compare``: several bags side by side.
- ``outputs``: the analysis as text and ``impacts.csv``.
- ``plots``: plots of the impacts and of a simulation.
- ``view``: the robot model and one impact's plots from a bag, as one picture.

Nothing here imports rclpy.
"""
