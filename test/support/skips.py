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
The skips of a run, checked against a list of the expected ones (a pytest plugin).

A skip is for an external tool that is absent (the ``ros2`` command line not built, a
message package with no wheel), never for a defect of the package; but a skip looks the
same either way in pytest's summary. With ``SAFE_LINKAGE_EXPECTED_SKIPS=FILE`` in the
environment every skip of the run is printed with its reason and the entry of ``FILE`` that
expects it, and a skip no entry expects fails the run (exit status 1); a file that does
not parse is a usage error (status 4). ``.ci/run`` sets it to ``.ci/expected-skips.yaml``.
Without it nothing changes. (A variable, not a command-line option: ``conftest.py`` loads
this plugin once the collection reaches ``test/``, after pytest has parsed its arguments
when none names a path.)

The file is a YAML list; each entry names the skips it expects and says why::

    - name: tf2_msgs
      tests: test/test_frames_bag.py::*     # fnmatch pattern(s) of test ids
      reason: tf2_msgs is not installed      # text the skip's reason contains
      why: the ros-jazzy-* wheels on PyPI lack tf2_msgs; ...

An entry that expects nothing in a run is said (it may be one to drop), not a failure.
"""

from dataclasses import dataclass
import fnmatch
import os
from typing import List, Optional, Tuple

import pytest

__all__ = ['ExpectedSkip', 'load_expected', 'SkipLedger', 'VARIABLE']

#: The environment variable that names the file of expected skips.
VARIABLE = 'SAFE_LINKAGE_EXPECTED_SKIPS'


@dataclass(frozen=True)
class ExpectedSkip:
    """One entry of the list: the tests it covers, the reason's text, and why."""

    name: str
    tests: Tuple[str, ...]
    reason: str
    why: str

    def expects(self, nodeid: str, reason: str) -> bool:
        """Return whether this entry covers a skip of ``nodeid`` for ``reason``."""
        return self.reason in reason and any(fnmatch.fnmatchcase(nodeid, pattern)
                                             for pattern in self.tests)


def load_expected(path: str) -> List[ExpectedSkip]:
    """Return the entries of an expected-skips file; raise UsageError naming what is wrong."""
    import yaml
    try:
        with open(path, encoding='utf-8') as stream:
            doc = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError) as exc:
        raise pytest.UsageError(f'{VARIABLE}={path}: {exc}') from None
    if doc is None:
        return []
    if not isinstance(doc, list):
        raise pytest.UsageError(f'{VARIABLE}={path}: a list of entries is expected, '
                                f'not {type(doc).__name__}')
    entries = []
    for k, item in enumerate(doc, 1):
        missing = [key for key in ('name', 'tests', 'reason', 'why')
                   if not isinstance(item, dict) or not item.get(key)]
        if missing:
            raise pytest.UsageError(f'{VARIABLE}={path}: entry {k} lacks {missing}')
        tests = item['tests']
        tests = (tests,) if isinstance(tests, str) else tuple(str(t) for t in tests)
        entries.append(ExpectedSkip(str(item['name']), tests, str(item['reason']),
                                    ' '.join(str(item['why']).split())))
    return entries


def _reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        text = str(longrepr[2])
    else:
        text = str(longrepr)
    return text[len('Skipped: '):] if text.startswith('Skipped: ') else text


class SkipLedger:
    """Collects the run's skips; says each, and fails the run on one nobody expects."""

    def __init__(self, path: str, expected: List[ExpectedSkip]) -> None:
        self.path = path
        self.expected = expected
        self.skips: List[Tuple[str, str, Optional[ExpectedSkip]]] = []

    def _add(self, nodeid: str, reason: str) -> None:
        entry = next((e for e in self.expected if e.expects(nodeid, reason)), None)
        self.skips.append((nodeid, reason, entry))

    def pytest_runtest_logreport(self, report) -> None:
        if report.skipped and not hasattr(report, 'wasxfail') and report.when in (
                'setup', 'call'):
            self._add(report.nodeid, _reason(report))

    def pytest_collectreport(self, report) -> None:
        if report.skipped:   # a whole module skipped while it was collected
            self._add(report.nodeid, _reason(report))

    @property
    def unexpected(self) -> List[Tuple[str, str]]:
        """Return ``(test id, reason)`` of each skip no entry expects."""
        return [(nodeid, reason) for nodeid, reason, entry in self.skips if entry is None]

    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session) -> None:
        # A run whose only module was skipped collected nothing (status 5): still a failure.
        if self.unexpected and session.exitstatus in (pytest.ExitCode.OK,
                                                      pytest.ExitCode.NO_TESTS_COLLECTED):
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter) -> None:
        write = terminalreporter.write_line
        terminalreporter.section(f'skips, against {self.path}')
        for nodeid, reason, entry in self.skips:
            said = f'expected ({entry.name})' if entry else 'UNEXPECTED'
            write(f'{said}: {nodeid}: {reason}')
        for entry in self.expected:
            hits = sum(1 for _, _, e in self.skips if e is entry)
            write(f'{entry.name}: {hits} skip(s) expected: {entry.why}'
                  if hits else f'{entry.name}: expected skips, none seen (drop the entry '
                               f'once they are gone for good): {entry.why}')
        if self.unexpected:
            write(f'{len(self.unexpected)} unexpected skip(s): the run fails; a skip is for '
                  'an absent external tool only (add an entry with why, or fix the test)',
                  red=True, bold=True)
        else:
            write(f'{len(self.skips)} skip(s), all expected', green=True)


def pytest_configure(config) -> None:
    path = os.environ.get(VARIABLE)
    if path:
        config.pluginmanager.register(SkipLedger(path, load_expected(path)), 'skip-ledger')
