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
Break the package's key rules on purpose, one at a time, and say which tests catch each.

Run as ``scripts/mutation-check`` (it sets up ``.venv`` first). The source tree (its
tracked files and the untracked ones git does not ignore, as they are now; or the tree
``--source DIR`` names) is copied to a scratch folder; each break replaces one exact piece
of code there, the tests that should notice run on that copy (``PYTHONPATH`` puts the
copy's package ahead of the editable install, for the test process and every process it
starts), and the file is put back. This tree is never written to.

First the union of the tests runs on the unbroken copy: it must pass, or a failure would
say nothing about a break. A break is CAUGHT when pytest ends with status 1 (tests
failed) and SURVIVED when it ends with 0; any other status (2 interrupted, 3 internal
error, 4 usage error, 5 no tests collected) is an ERROR of the check, never a catch. A
break whose code is not found exactly once is an ERROR too (the code moved: update the
break). Exit status 0 only when every break was caught.
"""

import argparse
from dataclasses import dataclass
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Sequence, Tuple

ROOT = Path(__file__).resolve().parents[1]
#: Bound on one pytest run [s]: only turns a hang into an ERROR.
RUN_TIMEOUT = 3600


@dataclass(frozen=True)
class Break:
    """One deliberate defect: where, the exact code it replaces, and the tests to run."""

    name: str
    what: str
    path: str
    old: str
    new: str
    tests: Tuple[str, ...]


BREAKS = (
    Break('controller margin', 'the rule ignores its margin (threshold = load, not '
          'margin x load)',
          'safe_linkage/core/preload/rule.py',
          'return max(self.margin * abs(load_nm), self.min_threshold)',
          'return max(abs(load_nm), self.min_threshold)',
          ('test/test_preload.py',)),
    Break('preload conversion', 'threshold to x_so adds the axial pull with the wrong sign '
          '(equations (1)-(2) with F_si - F_c)',
          'safe_linkage/core/linkage.py',
          'return max(threshold_nm / linkage.radius + axial_n, 0.0) / linkage.spring_stiffness',
          'return max(threshold_nm / linkage.radius - axial_n, 0.0) / linkage.spring_stiffness',
          ('test/test_preload.py',)),
    Break('HIC window', 'HIC takes windows up to 1.5 W long instead of W',
          'safe_linkage/core/injury.py',
          'ok = (span > 0.0) & (span <= w)',
          'ok = (span > 0.0) & (span <= 1.5 * w)',
          ('test/test_injury.py',)),
    Break('HIC36 window length', 'HIC36 of an impact is computed over 40 ms, not 36 ms',
          'safe_linkage/core/injury.py',
          'h36 = _hic_result(t, magnitude, 0.036)',
          'h36 = _hic_result(t, magnitude, 0.040)',
          ('test/test_events.py', 'test/test_impact.py')),
    Break('CFC filter order', 'the CFC filter is a 4-pole Butterworth, not 2-pole',
          'safe_linkage/core/injury.py',
          'b, a = butter(2, corner, fs=fs)',
          'b, a = butter(4, corner, fs=fs)',
          ('test/test_injury.py', 'test/test_events.py')),
    Break('foam law exponent', "the Avalle law's densification term uses the exponent m, "
          'not n',
          'safe_linkage/core/contact.py',
          '+ b * (strain / rest) ** cover.exponent_n)',
          '+ b * (strain / rest) ** cover.exponent_m)',
          ('test/test_contact.py',)),
    Break('event force threshold', 'a contact starts above force_off (2 N), not force_on '
          '(5 N)',
          'safe_linkage/core/events/detector.py',
          'elif force > s.on_threshold:',
          'elif force > s.off_threshold:',
          ('test/test_events.py',)),
    Break('recorder QoS: durability', 'the recorder subscribes volatile even to latched '
          '(transient local) publishers',
          'safe_linkage/nodes/bag_recorder.py',
          'durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)',
          'durability=DurabilityPolicy.VOLATILE)',
          ('test/test_bag_recorder.py', '-k', 'latched')),
    Break('recorder QoS: reliability', 'the recorder subscribes best effort even to reliable '
          'publishers',
          'safe_linkage/nodes/bag_recorder.py',
          'reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,',
          'reliability=ReliabilityPolicy.BEST_EFFORT,',
          ('test/test_bag_recorder.py', '-k', 'latched or lost')),
    Break("report's units", "the monitor's report gives the peak head acceleration in g "
          'under its m/s² key',
          'safe_linkage/nodes/impact_monitor.py',
          "'peak_accel_mps2': event.peak_accel_mps2,",
          "'peak_accel_mps2': event.peak_accel_mps2 / 9.80665,",
          ('test/test_analyze.py', '-k', 'monitor or compare')),
    # Two small ones, that a percentage tolerance or a reference read back from the output
    # lets through.
    Break('monitor force scale', 'the monitor reads the contact force 0.5 % high (a '
          'calibration slip in one path only)',
          'safe_linkage/nodes/impact_monitor.py',
          'self._hold(self.detector.add_force(t, math.sqrt(',
          'self._hold(self.detector.add_force(t, 1.005 * math.sqrt(',
          ('test/test_analyze.py', '-k', 'monitor or compare')),
    Break('controller floor', "the controller's min_threshold defaults to 0.6 N·m, "
          'not the documented 0.5 N·m',
          'safe_linkage/core/preload/rule.py',
          'min_threshold: float = 0.5',
          'min_threshold: float = 0.6',
          ('test/test_suite_bag.py',)),
)


def copy_tree(source: Path, dest: Path) -> None:
    """
    Copy a source tree as it is now to ``dest``.

    In a git checkout, its tracked files and the untracked ones git does not ignore; else
    every file but ``.venv``, ``.git`` and caches.
    """
    if (source / '.git').exists():
        listed = subprocess.run(['git', 'ls-files', '--cached', '--others',
                                 '--exclude-standard'], cwd=source, capture_output=True,
                                text=True, check=True, timeout=60).stdout.splitlines()
    else:
        skip = {'.venv', '.git', '__pycache__', '.pytest_cache', '.hypothesis'}
        listed = [str(p.relative_to(source)) for p in source.rglob('*')
                  if p.is_file() and not skip & set(p.relative_to(source).parts)]
    for rel in listed:
        src = source / rel
        if src.is_file():
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


Outcome = Tuple[int, List[str], str, float]


def run_pytest(tree: Path, args: Sequence[str], env: Dict[str, str]) -> Outcome:
    """Run pytest on ``tree``; return its status, the failed test ids, its last line, time."""
    start = time.monotonic()
    try:
        done = subprocess.run(
            [sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider', '-q', '--tb=no', '-rfE',
             *args], cwd=tree, env=env, capture_output=True, text=True, timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:
        return -1, [], f'no end within {RUN_TIMEOUT} s', time.monotonic() - start
    failed = re.findall(r'^(?:FAILED|ERROR) (\S+)', done.stdout, re.MULTILINE)
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    return done.returncode, failed, (lines[-1] if lines else done.stderr.strip()[-300:]), \
        time.monotonic() - start


def verdict(status: int) -> str:
    """Return what a pytest status says about a break."""
    return {0: 'SURVIVED', 1: 'CAUGHT'}.get(status, f'ERROR (pytest status {status})')


def main(argv: Sequence[str] = None) -> int:
    """Apply each break to a scratch copy, run its tests, and report; 0 if all were caught."""
    parser = argparse.ArgumentParser(
        prog='scripts/mutation-check',
        description='Break key rules of the package in a scratch copy, one at a time, and '
                    'report which tests catch each break.')
    parser.add_argument('--only', nargs='+', metavar='NAME',
                        help='run only the breaks whose name contains one of these words')
    parser.add_argument('--list', action='store_true', help='list the breaks and exit')
    parser.add_argument('--keep', action='store_true', help='keep the scratch copy')
    parser.add_argument('--source', type=Path, default=ROOT, metavar='DIR',
                        help='the source tree to copy and break (default: this one), e.g. '
                             'an export of another revision to compare its tests')
    args = parser.parse_args(argv)
    breaks = [b for b in BREAKS if not args.only
              or any(word.lower() in b.name.lower() for word in args.only)]
    if args.list or not breaks:
        for b in BREAKS:
            print(f'{b.name}: {b.what} ({b.path}; tests: {" ".join(b.tests)})')
        return 0 if args.list else 2

    scratch = Path(tempfile.mkdtemp(prefix='safe_linkage_mutation_'))
    tree = scratch / 'src'
    copy_tree(args.source.resolve(), tree)
    env = dict(os.environ, PYTHONPATH=str(tree), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('PYTHONDONTWRITEBYTECODE', None)
    print(f'mutation-check: scratch copy {tree} of {args.source.resolve()}', flush=True)
    try:
        found = subprocess.run([sys.executable, '-c', 'import safe_linkage; '
                                'print(safe_linkage.__file__)'], cwd=tree, env=env,
                               capture_output=True, text=True, timeout=120)
        imported = Path(found.stdout.strip() or '.').resolve()
        if found.returncode != 0 or tree.resolve() not in imported.parents:
            print(f'mutation-check: the copy is not what imports ({found.stdout.strip()}'
                  f'{found.stderr.strip()})', file=sys.stderr)
            return 2
        union: List[str] = []
        for b in breaks:
            files = [t for t in b.tests if t.startswith('test/')]
            union += [f for f in files if f not in union]
        status, failed, last, took = run_pytest(tree, union, env)
        print(f'baseline, unbroken: {" ".join(union)}: {last} ({took:.0f} s)', flush=True)
        if status != 0:
            print(f'mutation-check: the unbroken copy fails {failed}: fix that first',
                  file=sys.stderr)
            return 2
        rows = []
        for b in breaks:
            path = tree / b.path
            original = path.read_text(encoding='utf-8')
            count = original.count(b.old)
            if count != 1:
                rows.append((b, f'ERROR (the code to break is found {count} times in '
                                f'{b.path})', [], 0.0, ''))
                continue
            path.write_text(original.replace(b.old, b.new), encoding='utf-8')
            try:
                status, failed, last, took = run_pytest(tree, b.tests, env)
            finally:
                path.write_text(original, encoding='utf-8')
            rows.append((b, verdict(status), failed, took, last))
            print(f'{b.name}: {verdict(status)} in {took:.0f} s ({last}); caught by '
                  f'{len(failed)}: {", ".join(failed[:6])}{" ..." if len(failed) > 6 else ""}',
                  flush=True)
        print()
        print('| break | code | tests run | verdict | caught by |')
        print('|---|---|---|---|---|')
        for b, said, failed, took, _ in rows:
            caught = (f'{len(failed)}: ' + ', '.join(f'`{f}`' for f in failed[:4])
                      + (', ...' if len(failed) > 4 else '')) if failed else '-'
            print(f'| {b.name}: {b.what} | `{b.path}` | `{" ".join(b.tests)}` ({took:.0f} s) '
                  f'| {said} | {caught} |')
        survived = [b.name for b, said, *_ in rows if said != 'CAUGHT']
        print()
        print(f'mutation-check: {len(rows) - len(survived)} of {len(rows)} breaks caught'
              + (f'; not caught: {", ".join(survived)}' if survived else ''))
        return 1 if survived else 0
    finally:
        if args.keep:
            print(f'mutation-check: kept {scratch}')
        else:
            shutil.rmtree(scratch, ignore_errors=True)


if __name__ == '__main__':
    sys.exit(main())
