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
The one wrapper of a process a test starts: output to files, ended by signal and by pid.

:class:`Process` runs any command; :class:`NodeProcess` runs one node's console script as
``ros2 run`` starts it. Every process is bounded in time: :meth:`Process.stop` signals it,
waits at most ``timeout`` seconds and then kills it (its whole process group, when it has
one of its own).
"""

import os
from pathlib import Path
import signal
import subprocess
import time
from typing import Dict, List, Optional, Sequence, Tuple

from .paths import BIN

#: [s] how long a process may take to end after a signal: only turns a hang into a failure,
#: never a timing assertion.
TIMEOUT = 60.0


class Process:
    """
    A command as a process of its own, its output in files, ended by signal.

    Parameters
    ----------
    argv
        The command and its arguments.
    name
        Names the output files: ``<name>.log`` (``merge``), else ``<name>.stdout`` and
        ``<name>.stderr``.
    logs
        The folder of the output files (created if missing).
    cwd
        The working directory (default: ``logs``).
    env
        The environment (default: this process's, which conftest.py isolates).
    merge
        Write stdout and stderr to one file, in the order they come (default); else to two.
    group
        Start it in a process group of its own with SIGINT at its default, as a terminal
        starts a command (a shell's background job would inherit SIGINT ignored);
        :meth:`stop` then signals the whole group, as Ctrl-C does.
    interrupt_leader
        With ``group``: :meth:`stop` signals the started process only (``ros2 launch``
        forwards SIGINT to its children, which would otherwise see it twice); whatever of
        the group is left after ``timeout`` is killed all the same.

    """

    def __init__(self, argv: Sequence[str], *, name: str, logs: Path,
                 cwd: Optional[Path] = None, env: Optional[Dict[str, str]] = None,
                 merge: bool = True, group: bool = False,
                 interrupt_leader: bool = False) -> None:
        self.name = name
        self.group = group
        self.interrupt_leader = interrupt_leader
        logs = Path(logs)
        logs.mkdir(parents=True, exist_ok=True)
        if merge:
            self.stdout_path = self.log_path = logs / f'{name}.log'
            self.stderr_path = None
        else:
            self.log_path = None
            self.stdout_path = logs / f'{name}.stdout'
            self.stderr_path = logs / f'{name}.stderr'
        with open(self.stdout_path, 'wb') as out:
            err = open(self.stderr_path, 'wb') if self.stderr_path else None
            try:
                self.popen = subprocess.Popen(
                    [str(a) for a in argv], cwd=cwd or logs, env=env,
                    stdin=subprocess.DEVNULL, stdout=out,
                    stderr=err if err else subprocess.STDOUT,
                    preexec_fn=_own_group if group else None)
            finally:
                if err:
                    err.close()

    @property
    def pid(self) -> int:
        """Return the process id of the started process (its group's id too, with ``group``)."""
        return self.popen.pid

    def send(self, sig: int) -> None:
        """Send ``sig`` to the started process."""
        os.kill(self.popen.pid, sig)

    def signal_leader(self, sig: int) -> None:
        """Send ``sig`` to the started process alone, if it still runs."""
        if self.running():
            self.popen.send_signal(sig)

    def signal_group(self, sig: int) -> None:
        """Send ``sig`` to the whole process group (``group`` only), as Ctrl-C does."""
        assert self.group, f'{self.name} has no process group of its own'
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass

    def running(self) -> bool:
        """Return whether the started process still runs."""
        return self.popen.poll() is None

    def wait(self, timeout: float = TIMEOUT) -> Optional[int]:
        """Return the exit status, or None if it still runs after ``timeout`` [s]."""
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def group_alive(self) -> bool:
        """
        Return whether any process of its group is left (``group`` only).

        A zombie is not left: it has ended, and its parent (init, for an orphan) has only
        not collected its status yet, which some inits never do.
        """
        assert self.group, f'{self.name} has no process group of its own'
        return any(pgrp == self.popen.pid and state != 'Z' for _, state, _, pgrp in _processes())

    def children(self) -> List[int]:
        """Return the pids whose parent is the started process."""
        return [pid for pid, _, ppid, _ in _processes() if ppid == self.popen.pid]

    def stdout(self) -> str:
        """Return what it wrote to stdout so far (with ``merge``, to stderr too)."""
        return self.stdout_path.read_text(encoding='utf-8', errors='replace')

    def stderr(self) -> str:
        """Return what it wrote to stderr so far (empty with ``merge``)."""
        if self.stderr_path is None:
            return ''
        return self.stderr_path.read_text(encoding='utf-8', errors='replace')

    def output(self) -> str:
        """Return what it printed: the one log, or stdout and stderr labelled."""
        if self.stderr_path is None:
            return self.stdout()
        return (f'--- {self.name} stdout ---\n{self.stdout()}\n'
                f'--- {self.name} stderr ---\n{self.stderr()}')

    def stop(self, sig: Optional[int] = signal.SIGINT,
             timeout: float = TIMEOUT) -> Optional[int]:
        """
        End the process: ``sig`` (after SIGCONT), then SIGKILL after ``timeout`` [s].

        ``sig`` None only waits for it to end by itself. With ``group``, ``sig`` goes to the
        whole group (unless ``interrupt_leader``) and whatever of the group is left after
        ``timeout`` is killed. Returns the exit status, or None when it had to be killed
        (it did not end in time); a process already ended gives its status again.
        """
        if sig is not None and self.running():
            if self.group and not self.interrupt_leader:
                self.signal_group(signal.SIGCONT)
                self.signal_group(sig)
            else:
                self.send(signal.SIGCONT)
                self.send(sig)
        status = self.wait(timeout)
        if status is None:
            self.popen.kill()
            self.popen.wait(timeout=timeout)
        if self.group and self.group_alive():
            self._await_group_end(timeout)
            self.signal_group(signal.SIGKILL)
            # Killed, a process is still in the group until its new parent reaps it.
            self._await_group_end(timeout)
        return status

    def _await_group_end(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while self.group_alive() and time.monotonic() < deadline:
            time.sleep(0.05)


def _processes() -> List[Tuple[int, str, int, int]]:
    """Return ``(pid, state, ppid, pgrp)`` of every process, read from /proc."""
    out = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
        except OSError:  # it ended while being read
            continue
        # pid (comm) state ppid pgrp ...; comm may hold spaces and parentheses.
        fields = stat[stat.rfind(')') + 2:].split()
        out.append((int(entry.name), fields[0], int(fields[1]), int(fields[2])))
    return out


def _own_group() -> None:
    os.setsid()
    # A shell's background job inherits SIGINT ignored; a terminal's process does not.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class NodeProcess(Process):
    """
    One node's console script as its own process, as ``ros2 run`` starts it.

    ``params`` are ``name:=value`` (``-p``), ``remaps`` ``from:=to`` (``-r``); ``name``
    renames the node (``__node:=``) and names its log ``<name>.log`` in ``tmp_path``, the
    working directory.
    """

    def __init__(self, tmp_path: Path, executable: str, *params: str,
                 name: Optional[str] = None, remaps: Sequence[str] = ()) -> None:
        args = [str(BIN / executable), '--ros-args']
        if name:
            args += ['-r', f'__node:={name}']
        for r in remaps:
            args += ['-r', r]
        for p in params:
            args += ['-p', p]
        super().__init__(args, name=name or executable, logs=tmp_path, cwd=tmp_path)
