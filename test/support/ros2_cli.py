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
The package as a ROS 2 user meets it: the real ``ros2`` command line on a colcon install.

Where ``ros2`` comes from: ``ros2`` on ``PATH`` (a sourced ROS install), else the real Jazzy
command line that the shared tools' ``setup.sh`` builds (its ``env.sh`` is sourced, as a user
would; the tools are found by :func:`ros2cli_tools`). Neither: the tests that need it skip
and say why (an external tool is absent). A module the installed nodes cannot import is a
failure that names it, never a skip. The package is built once
per session with that environment's colcon into a temporary workspace and its
``install/local_setup.bash`` is sourced on top, so ``ros2 run`` and ``ros2 launch`` find the
installed executables, never the source tree.

The package's PyPI-only dependencies (``mcap``, ``mcap-ros2-support``, ``tqdm``: no rosdep
keys, see package.xml) are what a user installs with pip into the ROS environment; when
that environment lacks them, the copies ``scripts/bootstrap`` installed in ``.venv`` are put
on ``PYTHONPATH`` after the workspace, those distributions only.

Every process started here gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the test
session's own ``ROS_DOMAIN_ID`` (``conftest.py``), runs in a process group of its own with
SIGINT at its default (a terminal's Ctrl-C reaches the whole group), and is ended by its
process group when a test is done with it.
"""

import ast
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import importlib.metadata
import os
from pathlib import Path
import re
import shutil
import subprocess
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import pytest

from .paths import PACKAGE, ROOT
from .process import Process

#: Where the shared ros2 command-line tools are on this project's machines, when they are
#: neither named by ``SAFE_LINKAGE_ROS2CLI_TOOLS`` nor beside a folder above the repository.
MACHINE_ROS2CLI_TOOLS = Path('/work/shared/tools/ros2cli')
#: Bound on any one ``ros2`` command-line call [s] (wall clock): only turns a hang into a
#: failure, never a timing assertion.
CALL_TIMEOUT = 60.0


def console_scripts() -> List[str]:
    """Return the executable names setup.py declares, read from its source (not imported)."""
    tree = ast.parse((ROOT / 'setup.py').read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'CONSOLE_SCRIPTS' for t in node.targets):
            return [ast.literal_eval(e).split('=')[0].strip() for e in node.value.elts]
    raise AssertionError('setup.py declares no CONSOLE_SCRIPTS')


def install_requires() -> List[str]:
    """Return the distribution names in setup.py's ``install_requires``."""
    tree = ast.parse((ROOT / 'setup.py').read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'install_requires':
            return [_dist_name(s) for s in ast.literal_eval(node.value)]
    return []


def _dist_name(requirement: str) -> str:
    return re.match(r'[A-Za-z0-9._-]+', requirement.strip()).group(0)


def sourced(script: Path, env: Dict[str, str]) -> Dict[str, str]:
    """Return the environment after ``. script`` in bash, starting from ``env``."""
    done = subprocess.run(['bash', '-c', '. "$1" >/dev/null && env -0', 'sourced', str(script)],
                          env=env, capture_output=True, timeout=60)
    if done.returncode != 0:
        raise RuntimeError(done.stderr.decode(errors='replace').strip() or
                           f'. {script} failed with status {done.returncode}')
    pairs = (item.split('=', 1) for item in done.stdout.decode().split('\0') if '=' in item)
    return dict(pairs)


def ros2cli_tools() -> Tuple[Optional[Path], List[Path]]:
    """
    Return the shared ros2 command-line tools' folder (or None) and where it was looked for.

    ``SAFE_LINKAGE_ROS2CLI_TOOLS`` if set (``.ci/run`` sets it to what it used), else
    ``shared/tools/ros2cli`` beside the repository or beside any folder above it (a git
    worktree sits a level deeper than the main checkout), else :data:`MACHINE_ROS2CLI_TOOLS`.
    The folder holds ``setup.sh`` (builds the venv) and ``env.sh`` (activates it).
    """
    named = os.environ.get('SAFE_LINKAGE_ROS2CLI_TOOLS')
    if named:
        return (Path(named) if (Path(named) / 'env.sh').is_file() else None), [Path(named)]
    looked = [parent / 'shared' / 'tools' / 'ros2cli' for parent in ROOT.parents]
    looked.append(MACHINE_ROS2CLI_TOOLS)
    return next((p for p in looked if (p / 'env.sh').is_file()), None), looked


def find_ros2() -> Tuple[Optional[Dict[str, str]], str]:
    """
    Return ``(environment, origin)`` with a usable ``ros2``, or ``(None, reason)``.

    ``ros2`` on ``PATH`` is used as it is; else the shared tools' ``env.sh`` is sourced if
    their venv has been built (``setup.sh`` builds it; ``.ci/run`` runs that first).
    """
    if shutil.which('ros2'):
        return dict(os.environ), f'ros2 on PATH ({shutil.which("ros2")})'
    tools, looked = ros2cli_tools()
    if tools is None:
        return None, ('no ros2 command: none on PATH, and no shared ros2 command-line tools '
                      f'(env.sh, setup.sh) in {", ".join(map(str, looked))}; set '
                      'SAFE_LINKAGE_ROS2CLI_TOOLS to their folder')
    env_sh = tools / 'env.sh'
    try:
        env = sourced(env_sh, dict(os.environ))
    except (RuntimeError, subprocess.TimeoutExpired) as exc:
        return None, (f'no ros2 command: none on PATH, and {tools / "setup.sh"} has '
                      f'not built its venv ({exc}); run it (.ci/run does)')
    found = shutil.which('ros2', path=env.get('PATH', ''))
    if not found:
        return None, f'no ros2 command: {env_sh} gives a PATH without ros2'
    return env, f'{found} from {tools}'


def copy_source(dest: Path) -> None:
    """Copy the tracked package sources (no .venv, no build output) to ``dest``."""
    listed = subprocess.run(['git', 'ls-files', '--cached', '--others', '--exclude-standard'],
                            cwd=ROOT, capture_output=True, text=True, check=True, timeout=60)
    for rel in listed.stdout.splitlines():
        src = ROOT / rel
        if src.is_file():
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


def colcon_build(work: Path, env: Dict[str, str], colcon: str) -> Path:
    """Build the package with ``colcon`` into ``work``; return the install base."""
    copy_source(work / 'src' / PACKAGE)
    done = subprocess.run(
        [colcon, '--log-base', str(work / 'log'), 'build', '--base-paths', str(work / 'src'),
         '--build-base', str(work / 'build'), '--install-base', str(work / 'install'),
         '--event-handlers', 'console_direct-'],
        cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f'colcon build failed:\n{done.stdout}\n{done.stderr}'
    return work / 'install'


def interpreter_of(script: Path) -> str:
    """Return the interpreter a script's ``#!`` line names."""
    first = script.read_text(encoding='utf-8').splitlines()[0]
    assert first.startswith('#!'), f'{script} has no #! line'
    return first[2:].strip().split()[0]


def _distribution_closure(names: Sequence[str]) -> List[importlib.metadata.Distribution]:
    """Return the installed distributions ``names`` need, transitively, in this Python."""
    seen: Dict[str, importlib.metadata.Distribution] = {}
    todo = list(names)
    while todo:
        name = todo.pop()
        key = re.sub(r'[-_.]+', '-', name).lower()
        if key in seen:
            continue
        try:
            dist = importlib.metadata.distribution(name)
        except importlib.metadata.PackageNotFoundError:
            continue
        seen[key] = dist
        for req in dist.requires or ():
            if 'extra ==' not in req:
                todo.append(_dist_name(req))
    return list(seen.values())


def _top_level(dist: importlib.metadata.Distribution) -> Tuple[List[str], List[Path]]:
    """Return a distribution's importable top-level names and its top-level paths."""
    names, paths = set(), {}
    for f in dist.files or ():
        parts = Path(f).parts
        if not parts or parts[0] in ('..', '__pycache__') or parts[0].endswith('.pth'):
            continue
        top = parts[0]
        paths[top] = Path(dist.locate_file(top))
        if top.endswith(('.dist-info', '.egg-info', '.data')):
            continue
        names.add(top.split('.')[0])
    return sorted(names), sorted(paths.values())


def dependency_overlay(python: str, env: Dict[str, str], dest: Path) -> List[str]:
    """
    Expose to ``python`` the package's runtime dependencies it lacks, from this Python.

    Only whole distributions that ``python`` cannot import are linked into ``dest``, so
    nothing it has is shadowed. Returns the distributions linked.
    """
    linked = []
    dists = _distribution_closure(install_requires())
    probe = 'import importlib.util, sys; print(*[n for n in sys.argv[1:] ' \
            'if importlib.util.find_spec(n) is None])'
    for dist in dists:
        names, paths = _top_level(dist)
        if not names:
            continue
        done = subprocess.run([python, '-c', probe, *names], env=env, capture_output=True,
                              text=True, timeout=60)
        if done.returncode != 0 or not done.stdout.split():
            continue
        dest.mkdir(parents=True, exist_ok=True)
        for path in paths:
            target = dest / path.name
            if not target.exists():
                target.symlink_to(path)
        linked.append(dist.metadata['Name'])
    return sorted(linked)


@dataclass(frozen=True)
class RosUser:
    """A shell with ROS and the colcon workspace sourced, as a user has it."""

    env: Dict[str, str]
    origin: str
    install: Path
    work: Path
    overlay: Tuple[str, ...]

    def ros2(self, *args: str, timeout: float = CALL_TIMEOUT,
             cwd: Optional[Path] = None) -> subprocess.CompletedProcess:
        """Run ``ros2 ARGS`` to its end; return the completed process (text)."""
        return subprocess.run(['ros2', *args], env=self.env, cwd=cwd or self.work,
                              capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL)

    def query(self, *args: str, timeout: float = 30.0,
              attempts: int = 3) -> subprocess.CompletedProcess:
        """
        Run a ``ros2`` command that may be run twice with the same effect; retry if it hangs.

        A service server drops its answer when the caller's reply reader is not matched on
        its side within 100 ms of the request (rmw_fastrtps), which a busy machine can take:
        ``ros2 param get`` then waits forever. Each attempt is bounded by ``timeout`` [s].
        """
        for attempt in range(attempts):
            try:
                return self.ros2(*args, timeout=timeout)
            except subprocess.TimeoutExpired:
                if attempt == attempts - 1:
                    raise

    def start(self, name: str, *args: str, cwd: Optional[Path] = None,
              logs: Optional[Path] = None, interrupt_leader: bool = False) -> 'Process':
        """
        Start ``ros2 ARGS`` in a process group of its own, output to files.

        ``interrupt_leader``: :meth:`Process.stop` sends SIGINT to the started process only
        (``ros2 launch`` forwards it; the whole group would see it twice), else to the group.
        """
        return Process(['ros2', *args], name=name, logs=logs or self.work,
                       cwd=cwd or self.work, env=self.env, merge=False, group=True,
                       interrupt_leader=interrupt_leader)

    def wait_for(self, check: Callable[[], Optional[str]], timeout: float = 60.0,
                 period: float = 0.3) -> None:
        """
        Call ``check`` until it returns None (done); fail with its last message on timeout.

        The timeout only bounds a wait for discovery or start-up on a busy machine.
        """
        deadline = time.monotonic() + timeout
        while True:
            problem = check()
            if problem is None:
                return
            if time.monotonic() > deadline:
                raise AssertionError(f'still not so after {timeout:g} s: {problem}')
            time.sleep(period)

    def node_names(self) -> List[str]:
        """Return ``ros2 node list``."""
        done = self.ros2('node', 'list')
        return done.stdout.split() if done.returncode == 0 else []

    def wait_for_nodes(self, names: Sequence[str], timeout: float = 60.0) -> None:
        """Wait until every node is in ``ros2 node list`` and answers ``ros2 param get``."""
        def listed():
            missing = sorted(set(names) - set(self.node_names()))
            return f'ros2 node list lacks {missing}' if missing else None

        self.wait_for(listed, timeout)

        # Listed means constructed; answering a parameter request means spinning.
        def answers(name):
            def check():
                try:
                    done = self.ros2('param', 'get', name, 'use_sim_time', timeout=30)
                except subprocess.TimeoutExpired:
                    return f'{name}: ros2 param get use_sim_time did not answer in 30 s'
                return None if done.returncode == 0 else f'{name}: {done.stderr.strip()}'

            self.wait_for(check, timeout)

        with ThreadPoolExecutor(max_workers=max(1, len(names))) as pool:
            list(pool.map(answers, names))

    def param_get(self, node: str, name: str) -> str:
        """Return the value ``ros2 param get`` prints (after ``... value is:``)."""
        done = self.query('param', 'get', node, name)
        assert done.returncode == 0, done.stderr
        match = re.search(r'value is: (.*)$', done.stdout.strip())
        assert match, f'unexpected ros2 param get output: {done.stdout!r}'
        return match.group(1)

    def param_set(self, node: str, name: str, value: str) -> subprocess.CompletedProcess:
        """Run ``ros2 param set``; return the completed process."""
        return self.query('param', 'set', node, name, value)

    def echo_once(self, topic: str, msg_type: str, *extra: str, timeout: float = 30.0) -> str:
        """Return one message of ``topic`` as ``ros2 topic echo --once`` prints it."""
        done = self.ros2('topic', 'echo', '--once', *extra, topic, msg_type,
                         timeout=timeout + 30)
        assert done.returncode == 0, f'ros2 topic echo {topic}: {done.stderr}'
        return done.stdout

    def service_call(self, service: str, srv_type: str, request: str = '{}') -> str:
        """Return the response part of ``ros2 service call`` output."""
        done = self.ros2('service', 'call', service, srv_type, request)
        assert done.returncode == 0, f'ros2 service call {service}: {done.stderr}'
        assert 'response:' in done.stdout, done.stdout
        return done.stdout.split('response:', 1)[1].strip()


def ros_user_session(tmp_path_factory) -> RosUser:
    """Build the package with the ROS environment's colcon and source the workspace."""
    env, origin = find_ros2()
    if env is None:
        pytest.skip(origin)
    work = tmp_path_factory.mktemp('ros2cli')
    # The test session's isolation, whatever the sourced scripts set.
    for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_PYTHON_CHECK_FIELDS'):
        env[key] = os.environ[key]
    env['ROS_LOG_DIR'] = str(work / 'ros_log')
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    env.pop('SAFE_LINKAGE_CONFIG', None)
    colcon = shutil.which('colcon', path=env.get('PATH', ''))
    if colcon is None:
        pytest.skip(f'no colcon beside {origin}')
    install = colcon_build(work, env, colcon)
    env = sourced(install / 'local_setup.bash', env)
    python = interpreter_of(install / PACKAGE / 'lib' / PACKAGE / 'arm_sim')
    overlay = dependency_overlay(python, env, work / 'pydeps')
    if overlay:
        env['PYTHONPATH'] = os.pathsep.join(
            p for p in (env.get('PYTHONPATH', ''), str(work / 'pydeps')) if p)
    check = subprocess.run([python, '-c', 'import safe_linkage.nodes.bag_recorder, '
                            'safe_linkage.nodes.bringup, safe_linkage.cli'],
                           env=env, capture_output=True, text=True, timeout=120)
    # The ROS environment lends the package its Python and ROS; whatever else the package
    # imports it must declare (install_requires, whose distributions the overlay supplies,
    # or package.xml). A module missing here is the package's fault: a failure naming it.
    missing = re.search(r"No module named '([^']+)'", check.stderr)
    assert not missing, (
        f'{python}, the interpreter of the installed nodes, cannot import '
        f'{missing.group(1)!r} (install_requires: {install_requires()}; lent from .venv: '
        f'{overlay}):\n{check.stderr}' if missing else '')
    assert check.returncode == 0, check.stderr
    return RosUser(env=env, origin=origin, install=install, work=work,
                   overlay=tuple(overlay))


def stop_daemon(user: RosUser) -> None:
    """Stop the ros2 daemon of the session's domain, if a command started one."""
    subprocess.run(['ros2', 'daemon', 'stop'], env=user.env, capture_output=True,
                   timeout=60, cwd=user.work)


def has_traceback(text: str) -> bool:
    """Return whether Python printed a traceback, or rclpy a callback's failure."""
    return 'Traceback (most recent call last)' in text or '[FATAL]' in text


def float_after(text: str, key: str) -> float:
    """Return the number after ``key:`` in ``ros2 topic echo`` output."""
    match = re.search(rf'^\s*{re.escape(key)}:\s*(\S+)\s*$', text, re.MULTILINE)
    assert match, f'no {key!r} in {text!r}'
    return float(match.group(1))


def last_rate(text: str) -> Tuple[float, int]:
    """Return the last ``average rate`` and its ``window`` that ``ros2 topic hz`` printed."""
    rates = re.findall(r'average rate: ([0-9.]+)\s+min: \S+ max: \S+ std dev: \S+ window: (\d+)',
                       text)
    assert rates, f'ros2 topic hz printed no rate:\n{text}'
    rate, window = rates[-1]
    return float(rate), int(window)
