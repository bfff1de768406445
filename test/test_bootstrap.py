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
``scripts/bootstrap``'s tf2_msgs step, run for real on a copy of the repository's files.

The copy's ``.venv`` is installed already (its install stamp matches), and its ``python`` is
a wrapper of this session's, which logs every call and, where a case wants it, hides
``tf2_msgs``. The tools on ``PATH`` are chosen per case: without ``cc``, ``c++`` and
``cmake`` the install goes on and one line says that /tf is off and how to turn it on; a
Python with its own ``tf2_msgs`` (a ROS install's) keeps it and nothing is built; a build
that is up to date runs nothing at all. The build itself runs in every fresh ``.venv``
(``./scripts/test`` and ``./scripts/demo`` start with it); ``test_tf2_msgs.py`` checks what
it made.
"""

import hashlib
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from support import ROOT

#: What the bootstrap script runs besides the Python (never a compiler or cmake).
TOOLS = ('bash', 'env', 'dirname', 'cat', 'sha256sum', 'cut', 'find', 'sort', 'xargs', 'grep',
         'rm', 'mkdir', 'tail', 'nproc')
#: The files the install stamp is made of, in the script's order.
STAMPED = ('requirements.txt', 'constraints.txt', 'pyproject.toml', 'setup.py', 'setup.cfg',
           'package.xml')


def fake_checkout(tmp: Path, hide_tf2: bool) -> Path:
    """Return a copy of the script and what it reads, with a ``.venv`` installed already."""
    root = tmp / 'repo'
    shutil.copytree(ROOT / 'scripts', root / 'scripts')
    shutil.copytree(ROOT / 'interfaces', root / 'interfaces')
    for name in STAMPED:
        shutil.copy2(ROOT / name, root / name)
    venv = root / '.venv'
    (venv / 'bin').mkdir(parents=True)
    (venv / 'pyvenv.cfg').write_text(f'version = {sys.version.split()[0]}\n', encoding='utf-8')
    digest = hashlib.sha256(b''.join((root / n).read_bytes() for n in STAMPED)).hexdigest()
    (venv / '.safe_linkage-install-stamp').write_text(digest + '\n', encoding='utf-8')
    hide = tmp / 'hide'
    if hide_tf2:
        # A package of that name first on the path, refusing to import: no tf2_msgs here.
        (hide / 'tf2_msgs').mkdir(parents=True)
        (hide / 'tf2_msgs' / '__init__.py').write_text(
            "raise ImportError('tf2_msgs hidden by the test')\n", encoding='utf-8')
    wrapper = venv / 'bin' / 'python'
    wrapper.write_text(
        '#!/bin/sh\n'
        f'echo "$*" >> "{tmp / "python_calls.log"}"\n'
        f'PYTHONPATH="{hide}" exec "{sys.executable}" "$@"\n', encoding='utf-8')
    wrapper.chmod(0o755)
    return root


def tools_only(tmp: Path, names) -> str:
    """Return a PATH of one folder holding only the named tools."""
    folder = tmp / 'tools'
    folder.mkdir(exist_ok=True)
    for name in names:
        found = shutil.which(name)
        assert found, f'{name} is not installed'
        (folder / name).symlink_to(found)
    return str(folder)


def bootstrap(root: Path, path: str) -> subprocess.CompletedProcess:
    env = {'PATH': path, 'HOME': os.environ.get('HOME', '/'), 'LANG': 'C.UTF-8'}
    return subprocess.run([str(root / 'scripts' / 'bootstrap')], env=env, capture_output=True,
                          text=True, timeout=120)


def calls(tmp: Path):
    log = tmp / 'python_calls.log'
    return log.read_text(encoding='utf-8').splitlines() if log.exists() else []


def test_without_a_compiler_the_install_goes_on_and_one_line_says_tf_is_off(tmp_path):
    root = fake_checkout(tmp_path, hide_tf2=True)
    done = bootstrap(root, tools_only(tmp_path, TOOLS))
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    line = lines[0]
    assert '/tf and /tf_static are OFF' in line and 'cc c++ cmake' in line, line
    assert 'apt-get install build-essential cmake' in line, line
    assert done.stdout == ''
    # Nothing was installed for a build that cannot run, and nothing says it was built.
    assert not any('pip' in c for c in calls(tmp_path)), calls(tmp_path)
    assert not (root / '.venv' / '.safe_linkage-tf2_msgs-stamp').exists()
    # It says so again at every run until tf2_msgs is there (it is never silent).
    again = bootstrap(root, tools_only(tmp_path, ()))
    assert again.returncode == 0 and again.stderr.splitlines() == lines


def test_a_python_with_its_own_tf2_msgs_keeps_it(tmp_path):
    pytest.importorskip('tf2_msgs.msg', reason='this Python has no tf2_msgs to keep')
    root = fake_checkout(tmp_path, hide_tf2=False)
    done = bootstrap(root, tools_only(tmp_path, TOOLS))
    assert done.returncode == 0 and done.stdout == '' and done.stderr == '', \
        done.stdout + done.stderr
    # One look (it imports), no build: no pip, no stamp of a build made here.
    assert calls(tmp_path) == ['-c import tf2_msgs.msg']
    assert not (root / '.venv' / '.safe_linkage-tf2_msgs-stamp').exists()


def test_a_build_that_is_up_to_date_runs_nothing(tmp_path):
    root = fake_checkout(tmp_path, hide_tf2=True)
    # The stamp a successful build leaves, made here by the script's own rule: run it once
    # with a stamp of another content, which it must treat as out of date.
    stamp = root / '.venv' / '.safe_linkage-tf2_msgs-stamp'
    stamp.write_text('an older build\n', encoding='utf-8')
    stale = bootstrap(root, tools_only(tmp_path, TOOLS))
    assert 'OFF' in stale.stderr, stale.stderr  # out of date: a build is wanted (and cannot run)
    fingerprint = subprocess.run(
        ['bash', '-c', f'cd "{root}" && (find interfaces -type f -print0 | sort -z | '
         'xargs -0 sha256sum; grep "^ros-" constraints.txt; cat .venv/pyvenv.cfg) | '
         "sha256sum | cut -d' ' -f1"], capture_output=True, text=True, check=True)
    stamp.write_text(fingerprint.stdout, encoding='utf-8')
    (tmp_path / 'python_calls.log').unlink(missing_ok=True)
    done = bootstrap(root, tools_only(tmp_path, ()))
    assert done.returncode == 0 and done.stdout == '' and done.stderr == '', \
        done.stdout + done.stderr
    assert calls(tmp_path) == []   # not even a Python started
    # A changed definition is a new build.
    msg = root / 'interfaces' / 'tf2_msgs' / 'msg' / 'TFMessage.msg'
    msg.write_text(msg.read_text(encoding='utf-8') + '\n', encoding='utf-8')
    changed = bootstrap(root, tools_only(tmp_path, ()))
    assert 'OFF' in changed.stderr, changed.stderr
