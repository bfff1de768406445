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
The one way a figure is written out: as a JSON value or as a CSV cell.

The bag analysis (JSON and ``impacts.csv``) and the sweep's CSV file write every result
through :func:`export_value`, so a float keeps its full precision (``repr``, which reads
back exactly) and a missing value looks the same everywhere. Every JSON the package writes
goes through :func:`json_text` or :func:`write_json`: strict RFC 8259 JSON, in which a
figure that does not exist (NaN) or has no finite value (a locked linkage's infinite
threshold) is ``null``, never ``NaN`` or ``Infinity``, which ``JSON.parse`` refuses.
"""

import json
import math
from pathlib import Path
from typing import Any, Optional

__all__ = ['export_value', 'json_text', 'write_json']


def export_value(value: Any, *, text: bool = False) -> Any:
    """
    Return ``value`` as JSON takes it, or as the text of a CSV cell.

    Parameters
    ----------
    value
        A figure: a number, a bool, a string, None, a path, or (for JSON) a dict of them.
    text
        False: a JSON-ready value; a NaN or infinite float becomes None (JSON has no
        such number), a path its string, a dict, list or tuple the same with its values
        converted (a tuple as a list).
        True: the cell's text; None is empty, a bool ``true``/``false``, a float its
        ``repr`` (full precision; ``nan`` and ``inf`` as such), anything else ``str``.

    Returns
    -------
    object
        The converted value (a str when ``text``).

    """
    if text:
        if value is None:
            return ''
        if isinstance(value, bool):
            return 'true' if value else 'false'
        if isinstance(value, float):
            return repr(value)
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: export_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [export_value(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def json_text(payload: Any, indent: Optional[int] = None) -> str:
    """Return ``payload`` as strict JSON text (:func:`export_value` first: NaN and ±inf null)."""
    return json.dumps(export_value(payload), indent=indent, allow_nan=False)


def write_json(payload: Any, path: str) -> None:
    """Write ``payload`` to ``path`` as indented strict JSON, newline-ended."""
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(json_text(payload, indent=2))
        stream.write('\n')
