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
Accelerometer recordings from files: a CSV of time and acceleration columns.

``read_accel_csv(path)`` returns the time [s] and the acceleration (one column, or several
for the resultant) of a CSV recording, in the file's unit; ``injury.hic`` takes them as they
are. Malformed files raise ``DataError`` naming the file and the line.
"""

import csv
from typing import Tuple

import numpy as np

from safe_linkage.core.errors import DataError

__all__ = ['read_accel_csv']


def read_accel_csv(path: str) -> Tuple[np.ndarray, np.ndarray]:
    """
    Read an accelerometer CSV: time [s] in the first column, one or more acceleration columns.

    A first row that is not numeric is taken as a header. Several acceleration columns give
    the resultant.

    Parameters
    ----------
    path
        The CSV file.

    Returns
    -------
    tuple
        ``(time, accel)`` arrays; ``accel`` is 1-D or 2-D.

    Raises
    ------
    DataError
        The file cannot be read, is not text, has fewer than two data rows or two columns,
        rows of unequal width or a cell that is not a number.

    """
    try:
        with open(path, newline='', encoding='utf-8') as stream:
            rows = [row for row in csv.reader(stream) if row and any(c.strip() for c in row)]
    except OSError as exc:
        raise DataError(f'cannot read {path!r}: {exc.strerror}') from None
    except UnicodeDecodeError:
        raise DataError(f'{path!r} is not a text CSV file') from None
    if rows and not _numeric(rows[0][0]):
        rows = rows[1:]
        first_line = 2
    else:
        first_line = 1
    if len(rows) < 2:
        raise DataError(f'{path!r}: at least 2 data rows (time, acceleration) are needed')
    width = len(rows[0])
    if width < 2:
        raise DataError(f'{path!r}: line {first_line} has {width} column; time and at least '
                        f'one acceleration column are needed')
    values = []
    for number, row in enumerate(rows, start=first_line):
        if len(row) != width:
            raise DataError(f'{path!r}: line {number} has {len(row)} columns, expected {width}')
        try:
            values.append([float(cell) for cell in row])
        except ValueError:
            raise DataError(f'{path!r}: line {number} is not numeric: {",".join(row)!r}') \
                from None
    data = np.array(values)
    accel = data[:, 1] if width == 2 else data[:, 1:]
    return data[:, 0], accel


def _numeric(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False
