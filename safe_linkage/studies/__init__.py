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

"""Studies built on the core: the paper's reference comparisons, sweeps, safe speed, preload."""

from safe_linkage.studies.min_preload import min_preload, MinPreload
from safe_linkage.studies.reproduce import PAPER_LOCKED, reference_report, write_report
from safe_linkage.studies.safe_speed import safe_speed, SafeSpeed
from safe_linkage.studies.sweep import parse_grid, sweep, SweepInterrupted

__all__ = ['PAPER_LOCKED', 'reference_report', 'write_report',
           'MinPreload', 'SafeSpeed', 'SweepInterrupted', 'min_preload', 'parse_grid',
           'safe_speed', 'sweep']
