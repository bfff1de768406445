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
What the controller finds: the levels of a finding, the record, and how findings are summed up.

Every check of the preload controller (the payload sources, the schedule's readiness, the
measured samples, the spring's limit, the control lag) is a :class:`Finding`; a report
names every one above OK, the worst first (:func:`summarize`).
"""

from typing import NamedTuple, Sequence, Tuple

from safe_linkage.core.levels import OK

__all__ = ['Finding', 'summarize']


class Finding(NamedTuple):
    """
    One finding: its level and its reason.

    Attributes
    ----------
    level
        :data:`OK`, :data:`WARN` or :data:`ERROR`.
    message
        The reason, naming what was measured against what (may be empty when OK).

    """

    level: int
    message: str


def summarize(findings: Sequence[Tuple[int, str]], default: str) -> Finding:
    """
    Return the worst level of findings and every reason, worst first.

    An ERROR does not hide a WARN's reason: the message joins the reasons of every finding
    above :data:`OK` by ``'; '``, the worst first (in their order within a level);
    ``default`` when there is none.
    """
    level = max(lv for lv, _ in findings)
    messages = [m for lv, m in sorted(findings, key=lambda x: -x[0]) if lv > OK and m]
    return Finding(level, '; '.join(messages) if messages else default)
