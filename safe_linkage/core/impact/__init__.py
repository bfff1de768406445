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
Impact runs and what they give.

- ``runs``: :func:`simulate` one impact, :func:`simulate_batch` many (lockstep on arrays,
  or the compiled kernel, in chunks over worker processes).
- ``records``: :class:`TimeSeries`, :class:`ImpactSummary`, :class:`ImpactResult` and
  :func:`~.records.summarise`.

Their public names are this package's.
"""

from safe_linkage.core.impact.records import (ImpactResult, ImpactSummary, SUMMARY_FIELDS,
                                              TimeSeries)
from safe_linkage.core.impact.runs import (DEFAULT_BATCH_SIZE, DEFAULT_CONTACT_MAX_STEP,
                                           DEFAULT_CONTACT_SUBSTEPS, likely_cause, simulate,
                                           simulate_batch)

__all__ = ['TimeSeries', 'ImpactSummary', 'ImpactResult', 'simulate', 'simulate_batch',
           'likely_cause', 'DEFAULT_CONTACT_MAX_STEP', 'DEFAULT_CONTACT_SUBSTEPS',
           'DEFAULT_BATCH_SIZE', 'SUMMARY_FIELDS']
