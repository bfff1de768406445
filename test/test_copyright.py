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
License headers: every Python file we own opens with the Apache-2.0 notice.

ament_copyright is not on PyPI, so this is our own check of the same rule.
"""

from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTICE = [
    'Licensed under the Apache License, Version 2.0 (the "License");',
    'you may not use this file except in compliance with the License.',
    'http://www.apache.org/licenses/LICENSE-2.0',
]
COPYRIGHT = re.compile(r'^# Copyright (19|20)\d\d(-(19|20)\d\d)? \S.*$')


def owned_python_files():
    files = [ROOT / 'setup.py']
    for folder in ('safe_linkage', 'test', 'bench', 'launch', 'scripts'):
        files += sorted((ROOT / folder).rglob('*.py')) if (ROOT / folder).is_dir() else []
    return files


def header_problem(path: Path):
    lines = path.read_text(encoding='utf-8').splitlines()[:15]
    if lines and lines[0].startswith('#!'):
        lines = lines[1:]
    if not lines or not COPYRIGHT.match(lines[0]):
        return 'first line is not "# Copyright <year> <holder>"'
    text = '\n'.join(lines)
    for phrase in NOTICE:
        if phrase not in text:
            return f'license notice lacks {phrase!r}'
    return None


@pytest.mark.linter
@pytest.mark.copyright
def test_every_file_has_the_license_header():
    problems = {str(p.relative_to(ROOT)): header_problem(p) for p in owned_python_files()}
    problems = {k: v for k, v in problems.items() if v}
    assert not problems, 'files without the license header:\n' + '\n'.join(
        f'{k}: {v}' for k, v in problems.items())


@pytest.mark.linter
def test_the_header_check_rejects_a_file_without_it(tmp_path):
    bad = tmp_path / 'bad.py'
    bad.write_text('"""No header here."""\n', encoding='utf-8')
    assert header_problem(bad) is not None
    good = tmp_path / 'good.py'
    good.write_text((ROOT / 'setup.py').read_text(encoding='utf-8'), encoding='utf-8')
    assert header_problem(good) is None


def test_license_file_is_apache_2():
    text = (ROOT / 'LICENSE').read_text(encoding='utf-8')
    assert 'Apache License' in text and 'Version 2.0' in text
