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
Test isolation, the fixtures of the graph tests and the check of the ``e2e`` marker.

DDS traffic stays on this machine, on a domain of this session's own: set before anything
imports rclpy, so every node and every child process a test starts inherits it. pytest puts
this folder on ``sys.path`` (rootdir conftest, "prepend" import mode), so every test module
imports the helpers as ``support`` (``test/support/``, a package; its modules are not
named ``test_*`` and are never collected).

Fixtures: ``graph``, a :class:`support.graph.Graph` of the test's own, closed after it;
``procs``, the list the processes a test starts go to, each stopped with SIGINT after the
test (the last started first); ``colcon_install``, the package built once per session with
the venv's colcon into a temporary workspace (its install prefix).

``e2e`` (registered in pytest.ini) marks every test that starts rclpy (a graph in the test
process, or node processes), the ros2 command line or a colcon build: ``-m "not e2e"`` runs
the rest, which needs no ROS. A test that asks for ``graph``, ``procs``, ``user`` or
``colcon_install`` and is not marked stops the collection, so a new end-to-end test cannot
fall into the fast selection.

``SAFE_LINKAGE_EXPECTED_SKIPS=FILE`` (``support.skips``, a plugin loaded here) says every skip
with its reason and fails the run on one the file does not expect; ``.ci/run`` sets it to
``.ci/expected-skips.yaml``.
"""

import os
import signal

from hypothesis import settings
import pytest

pytest_plugins = ('support.skips',)

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# Domain ids 1..100 are safe for any number of participants; derive one from the process
# id so parallel sessions on one machine do not see each other.
os.environ.setdefault('SAFE_LINKAGE_TEST_DOMAIN', str(1 + os.getpid() % 100))
os.environ['ROS_DOMAIN_ID'] = os.environ['SAFE_LINKAGE_TEST_DOMAIN']
os.environ['ROS_PYTHON_CHECK_FIELDS'] = '1'
# Plots render off screen.
os.environ.setdefault('MPLBACKEND', 'Agg')

# Property tests: the same 50 fixed examples on every machine, with or without CI (and no
# example database, whose saved examples would change the sequence), so a
# result never depends on where the suite runs; SAFE_LINKAGE_HYPOTHESIS=thorough draws 1000
# fresh random examples each for a deeper search.
settings.register_profile('default', max_examples=50, derandomize=True, database=None)
settings.register_profile('thorough', max_examples=1000)
settings.load_profile(os.environ.get('SAFE_LINKAGE_HYPOTHESIS', 'default'))

#: Fixtures only an end-to-end test asks for.
E2E_FIXTURES = {'colcon_install', 'graph', 'procs', 'user'}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items):
    """Refuse a test that starts a graph, processes or the ros2 CLI but is not ``e2e``."""
    unmarked = [item.nodeid for item in items
                if E2E_FIXTURES & set(getattr(item, 'fixturenames', ()))
                and item.get_closest_marker('e2e') is None]
    if unmarked:
        raise pytest.UsageError(
            f'not marked e2e but asking for {sorted(E2E_FIXTURES)}: {unmarked}')


@pytest.fixture
def graph(request):
    """Give the test a context, node and executor of its own on the isolated graph."""
    from support.graph import Graph  # imports rclpy: only where a test asks for a graph
    g = Graph(request.module.__name__.rpartition('.')[2])
    yield g
    g.close()


@pytest.fixture
def procs():
    """
    Collect the processes a test starts; stop each with SIGINT after the test.

    A process that does not end within its timeout is killed, the others stopped all the
    same, and the test fails naming it.
    """
    started = []
    yield started
    hung = [p.name for p in reversed(started) if p.stop(signal.SIGINT) is None]
    assert not hung, f'killed, as they did not end after SIGINT: {hung}'


@pytest.fixture(scope='session')
def colcon_install(tmp_path_factory):
    """Build the package with the venv's colcon, once; return its install prefix."""
    from support import BIN, PACKAGE
    from support.ros2_cli import colcon_build
    env = dict(os.environ, PATH=f'{BIN}{os.pathsep}{os.environ.get("PATH", "")}')
    env.pop('AMENT_PREFIX_PATH', None)
    return colcon_build(tmp_path_factory.mktemp('colcon'), env, str(BIN / 'colcon')) / PACKAGE


@pytest.fixture(scope='session')
def suite_run(tmp_path_factory):
    """
    Record the real suite once for the session; return its bag, report and output.

    ``safe-linkage run --bag --report``: a locked and a free impact of the reference arm.
    The report is parsed strictly (a NaN or an infinity in it fails).

    In real time (``--real-time-factor 1``), as a user runs it: as fast as possible, on a
    busy machine, the simulator could outrun the controller's process, which then raises
    the preload on the torque it sees (and says so); the tests compare with its rule.
    """
    import subprocess
    from support import SAFE_LINKAGE, strict_json

    out = tmp_path_factory.mktemp('suite')
    bag, report = out / 'bag', out / 'report.json'
    done = subprocess.run(
        [SAFE_LINKAGE, 'run', '--scenario', 'reference_arm', '--cycles', 'locked,free',
         '--duration', '6.5', '--real-time-factor', '1', '--bag', str(bag), '--report',
         str(report)],
        capture_output=True, text=True, timeout=300, cwd=out)
    assert done.returncode == 0, done.stdout + done.stderr
    parsed = strict_json(report.read_text(encoding='utf-8'))
    return bag, parsed, done.stdout + done.stderr
