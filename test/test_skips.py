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
The check of the skips (``SAFE_LINKAGE_EXPECTED_SKIPS``, ``support/skips.py``) on real pytest runs.

Each case runs pytest as its own process on a small test folder written here, with the
plugin, and checks its exit status and what it says; and ``.ci/expected-skips.yaml`` itself
parses and names real test files.
"""

import fnmatch
import subprocess
import sys

import pytest
from support import ROOT
from support.skips import load_expected, VARIABLE

TESTS = """
import pytest

def test_passes():
    pass

def test_tool_absent():
    pytest.skip('the frobnicator is not installed')

def test_other_reason():
    pytest.skip('something else')
"""

ENTRY = """
- name: frobnicator
  tests: ["test_sample.py::test_tool_absent"]
  reason: frobnicator is not installed
  why: an external tool the sample needs
"""


def run_pytest(folder, *args, expected=None, plugin=True):
    """Run pytest with the plugin (``-p``) on ``folder``; return the completed process."""
    env = {'PATH': '/usr/bin:/bin', 'PYTHONPATH': str(ROOT / 'test')}
    if expected:
        env[VARIABLE] = expected
    load = ['-p', 'support.skips'] if plugin else []
    return subprocess.run(
        [sys.executable, '-m', 'pytest', *load, '-p', 'no:cacheprovider', '-q', *args],
        cwd=folder, capture_output=True, text=True, timeout=300, env=env)


@pytest.fixture
def sample(tmp_path):
    (tmp_path / 'pytest.ini').write_text('[pytest]\n')
    (tmp_path / 'test_sample.py').write_text(TESTS)
    return tmp_path


def test_without_the_variable_a_skip_changes_nothing(sample):
    done = run_pytest(sample)
    assert done.returncode == 0, done.stdout
    assert 'skips, against' not in done.stdout


def test_an_unexpected_skip_fails_the_run_and_is_named(sample):
    (sample / 'skips.yaml').write_text(ENTRY)
    done = run_pytest(sample, expected='skips.yaml')
    assert done.returncode == 1, done.stdout
    out = done.stdout
    assert ('expected (frobnicator): test_sample.py::test_tool_absent: the frobnicator is '
            'not installed') in out
    assert 'UNEXPECTED: test_sample.py::test_other_reason: something else' in out
    assert '1 unexpected skip(s): the run fails' in out


def test_expected_skips_alone_pass_and_each_is_said_with_why(sample):
    (sample / 'skips.yaml').write_text(ENTRY)
    done = run_pytest(sample, '-k', 'not other', expected='skips.yaml')
    assert done.returncode == 0, done.stdout
    assert 'frobnicator: 1 skip(s) expected: an external tool the sample needs' in done.stdout
    assert '1 skip(s), all expected' in done.stdout


def test_the_reason_must_match_not_only_the_test(sample):
    # The same test skipped for another reason is not what the entry expects.
    (sample / 'skips.yaml').write_text(ENTRY.replace('test_tool_absent', 'test_other_reason'))
    done = run_pytest(sample, '-k', 'other', expected='skips.yaml')
    assert done.returncode == 1, done.stdout
    assert 'UNEXPECTED: test_sample.py::test_other_reason' in done.stdout


def test_an_entry_that_expects_nothing_is_said_not_failed(sample):
    (sample / 'skips.yaml').write_text(ENTRY)
    done = run_pytest(sample, '-k', 'passes', expected='skips.yaml')
    assert done.returncode == 0, done.stdout
    assert 'frobnicator: expected skips, none seen' in done.stdout


def test_a_module_skipped_at_collection_is_checked_too(sample):
    (sample / 'test_module.py').write_text(
        "import pytest\npytest.importorskip('no_such_module_anywhere')\n\n"
        'def test_never():\n    pass\n')
    (sample / 'skips.yaml').write_text(ENTRY)
    done = run_pytest(sample, 'test_module.py', expected='skips.yaml')
    assert done.returncode == 1, done.stdout
    assert 'UNEXPECTED: test_module.py' in done.stdout and 'no_such_module_anywhere' in \
        done.stdout


def test_a_failure_stays_a_failure_and_no_tests_stays_status_5(sample):
    (sample / 'test_fails.py').write_text('def test_fails():\n    assert False\n')
    (sample / 'skips.yaml').write_text(ENTRY)
    done = run_pytest(sample, 'test_fails.py', expected='skips.yaml')
    assert done.returncode == 1, done.stdout
    # Nothing selected: pytest's own status 5, which .ci/run turns into a failure.
    done = run_pytest(sample, '-k', 'nothing_is_called_so', expected='skips.yaml')
    assert done.returncode == 5, done.stdout


def test_loaded_by_a_conftest_of_the_testpaths_it_checks_a_run_that_names_no_path(tmp_path):
    # As ./scripts/test runs the whole suite: no path given, the ini's testpaths, the plugin
    # loaded by the conftest there (after pytest has parsed its arguments).
    (tmp_path / 'pytest.ini').write_text('[pytest]\ntestpaths = tests\n')
    (tmp_path / 'tests').mkdir()
    (tmp_path / 'tests' / 'conftest.py').write_text("pytest_plugins = ('support.skips',)\n")
    (tmp_path / 'tests' / 'test_sample.py').write_text(TESTS)
    (tmp_path / 'skips.yaml').write_text(ENTRY.replace('test_sample.py', 'tests/test_sample.py'))
    done = run_pytest(tmp_path, expected=str(tmp_path / 'skips.yaml'), plugin=False)
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'expected (frobnicator): tests/test_sample.py::test_tool_absent' in done.stdout
    assert 'UNEXPECTED: tests/test_sample.py::test_other_reason' in done.stdout


@pytest.mark.parametrize('text, words', [
    ('name: not a list\n', 'a list of entries is expected'),
    ('- name: x\n  tests: a\n  reason: b\n', "lacks ['why']"),
    ('- [unclosed\n', 'skips.yaml'),
])
def test_a_broken_list_is_a_usage_error_naming_it(sample, text, words):
    (sample / 'skips.yaml').write_text(text)
    done = run_pytest(sample, expected='skips.yaml')
    assert done.returncode == 4, done.stdout + done.stderr
    assert words in done.stderr


def test_the_ci_list_parses_and_names_test_files_that_exist():
    # It may expect nothing (it does today: every test of CI runs); each entry it has
    # says why, with the text of the reason, and names test files that exist.
    entries = load_expected(str(ROOT / '.ci' / 'expected-skips.yaml'))
    assert isinstance(entries, (list, tuple))
    files = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / 'test').glob('test_*.py'))
    for entry in entries:
        assert entry.why and entry.reason
        for pattern in entry.tests:
            module = pattern.split('::')[0]
            assert fnmatch.filter(files, module), f'{entry.name}: {pattern} names no test file'
