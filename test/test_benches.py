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
Every benchmark under bench/ runs to its end in its quick mode, as a process of its own.

No timing is asserted (timings depend on the machine): a bench that cannot import, parse its
arguments or finish fails the suite, so a broken one is noticed. A bench that starts ROS
processes runs on the test's own domain and is ``e2e``.
"""

import os
import sys

import pytest
from support.paths import ROOT
from support.process import Process

BENCHES = sorted(ROOT.glob('bench/bench_*.py'))

#: [s] how long a quick run may take before it counts as hung: turns a hang into a
#: failure, never a timing assertion.
HUNG_S = 600.0


def uses_ros(path):
    """Whether a bench starts ROS processes or a graph (its source names a ROS domain)."""
    text = path.read_text(encoding='utf-8')
    return 'rclpy' in text or 'ROS_DOMAIN_ID' in text


def test_every_bench_is_found():
    # The seven there are; the glob is what the parametrisation below runs.
    names = {p.stem for p in BENCHES}
    assert {'bench_core', 'bench_launch', 'bench_player', 'bench_prediction',
            'bench_recorder', 'bench_suite', 'bench_sweep'} <= names


def marks(path):
    """Return the bench's marks: every one is slow; those that start ROS are ``e2e``."""
    return [pytest.mark.slow, pytest.mark.e2e] if uses_ros(path) else [pytest.mark.slow]


@pytest.mark.parametrize('bench', [pytest.param(p, id=p.stem, marks=marks(p))
                                   for p in BENCHES])
def test_bench_runs_to_its_end_in_quick_mode(bench, tmp_path):
    args = [sys.executable, str(bench), '--quick']
    if "'--out'" in bench.read_text(encoding='utf-8'):
        args += ['--out', str(tmp_path / 'out')]   # nothing written into the source tree
    # The test's own domain, for the benches that choose theirs by either variable.
    env = dict(os.environ, SAFE_LINKAGE_BENCH_DOMAIN=os.environ['ROS_DOMAIN_ID'])
    proc = Process(args, name=bench.stem, logs=tmp_path, cwd=ROOT, env=env)
    status = proc.wait(timeout=HUNG_S)
    if status is None:
        proc.stop()
    output = proc.output()
    assert status == 0, f'{bench.name} --quick ended with {status}:\n{output}'
    assert 'Traceback' not in output, output
    assert any(ch.isdigit() for ch in output), f'{bench.name} printed no figure:\n{output}'
