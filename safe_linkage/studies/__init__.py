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
Studies built on the core: the paper's, sweeps, the safe speed and the minimum preload.

Modules:

- ``reproduce``: the reference table (the reference arm locked and free, beside the
  published figures).
- ``paper_studies``: the paper's studies as cases of the model; ``paper_figures`` draws
  them; ``paper_report`` runs them all into a Markdown report, whose section texts are
  ``report_sections`` and ``report_testbed``.
- ``testbed``: the pendulum testbed against the prototype's measured impacts, each
  candidate cause of a difference as a named variant of the testbed; ``pendulum``: its
  swing (the impact speed from the release, the linkage's load on the way).
- ``sweep``: a grid over any scenario fields into a resumable CSV, local or on Dask.
- ``safe_speed``: the highest impact speed within an injury limit.
- ``permissible``: the ISO/TS 15066 permissible speed of the motion ahead, kept up to date
  with the preload (the preload controller's, both methods).
- ``min_preload``: the lowest preload that holds a payload through a motion cycle.
"""

from safe_linkage.studies.min_preload import min_preload, MinPreload
from safe_linkage.studies.paper_report import PaperReport, write_paper_report
from safe_linkage.studies.reproduce import PAPER_LOCKED, reference_report, write_report
from safe_linkage.studies.safe_speed import safe_speed, SafeSpeed
from safe_linkage.studies.sweep import parse_grid, sweep, SweepInterrupted

__all__ = ['PAPER_LOCKED', 'PaperReport', 'reference_report', 'write_paper_report',
           'write_report', 'MinPreload', 'SafeSpeed', 'SweepInterrupted', 'min_preload',
           'parse_grid', 'safe_speed', 'sweep']
