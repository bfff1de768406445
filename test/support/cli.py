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


"""The ``safe-linkage`` command of the Python running the tests, run as a real process."""

import json
import os
import subprocess
from typing import Mapping, Optional

from .paths import BIN

SAFE_LINKAGE = str(BIN / 'safe-linkage')
"""The console script ``pip install`` made for the package (on the environment's PATH)."""

CLI_TIMEOUT = 600.0
"""A bound on one command [s], for a process that hangs: never a timing assertion (the
longest, a pfl criterion's three searches, takes about a minute on a busy machine)."""


def safe_linkage(*args, cwd=None, env: Optional[Mapping[str, str]] = None,
                 timeout: float = CLI_TIMEOUT, utc: bool = False) -> subprocess.CompletedProcess:
    """
    Run ``safe-linkage ARGS...`` and return what it did (output as text, never raising).

    ``env`` replaces the environment (default: the tests'); ``utc`` sets ``TZ=UTC`` in it,
    for outputs that print local times.
    """
    environment = dict(os.environ if env is None else env)
    if utc:
        environment['TZ'] = 'UTC'
    return subprocess.run([SAFE_LINKAGE, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, env=environment)


def strict_json(text: str):
    """
    Parse ``text`` as strict RFC 8259 JSON.

    ``NaN``, ``Infinity`` and ``-Infinity`` (which Python's own parser accepts and
    ``JSON.parse`` refuses) raise ``ValueError``.
    """
    def refuse(token):
        raise ValueError(f'{token} is not JSON (RFC 8259): {text[:200]!r}')

    return json.loads(text, parse_constant=refuse)
