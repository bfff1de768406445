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

"""Accelerometer CSV recordings read by the core, on real files written here."""

import csv

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from safe_linkage.core.errors import DataError
from safe_linkage.core.recording import read_accel_csv

FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)


def write_rows(path, rows):
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        csv.writer(stream).writerows(rows)


@settings(max_examples=50, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(columns=st.integers(1, 4), data=st.data(), header=st.booleans())
def test_every_value_written_is_read_back_exactly(tmp_path, columns, data, header):
    rows = data.draw(st.lists(st.lists(FINITE, min_size=columns + 1, max_size=columns + 1),
                              min_size=2, max_size=20))
    path = tmp_path / 'rec.csv'
    # repr is the shortest text that parses back to the same double: exact round trip.
    text = [[repr(v) for v in row] for row in rows]
    write_rows(path, ([['t'] + [f'a{i}' for i in range(columns)]] if header else []) + text)
    t, accel = read_accel_csv(str(path))
    expected = np.array(rows, dtype=float)
    np.testing.assert_array_equal(t, expected[:, 0])
    if columns == 1:
        assert accel.shape == (len(rows),)
        np.testing.assert_array_equal(accel, expected[:, 1])
    else:
        assert accel.shape == (len(rows), columns)
        np.testing.assert_array_equal(accel, expected[:, 1:])


def test_blank_lines_are_skipped_and_a_header_is_recognised(tmp_path):
    path = tmp_path / 'rec.csv'
    path.write_text('time_s,accel_g\n\n0,1.5\n , \n0.001,2.5\n', encoding='utf-8')
    t, accel = read_accel_csv(str(path))
    assert t.tolist() == [0.0, 0.001] and accel.tolist() == [1.5, 2.5]


@pytest.mark.parametrize('content, message', [
    ('t,a\n0,1\n0.001,x\n', "line 3 is not numeric: '0.001,x'"),
    ('t,a\n0,1\n0.001\n', 'line 3 has 1 columns, expected 2'),
    ('0,1\n', 'at least 2 data rows (time, acceleration) are needed'),
    ('t,a\n0,1\n', 'at least 2 data rows (time, acceleration) are needed'),
    ('', 'at least 2 data rows (time, acceleration) are needed'),
    ('0\n1\n', 'line 1 has 1 column; time and at least one acceleration column are needed'),
    ('t\n0\n1\n', 'line 2 has 1 column; time and at least one acceleration column are needed'),
])
def test_a_malformed_file_names_itself_and_the_line(tmp_path, content, message):
    path = tmp_path / 'bad.csv'
    path.write_text(content, encoding='utf-8')
    with pytest.raises(DataError) as caught:
        read_accel_csv(str(path))
    assert str(caught.value) == f'{str(path)!r}: {message}'


def test_a_missing_or_binary_file_is_a_data_error(tmp_path):
    with pytest.raises(DataError, match="cannot read '.*nowhere.csv': No such file"):
        read_accel_csv(str(tmp_path / 'nowhere.csv'))
    binary = tmp_path / 'binary.csv'
    binary.write_bytes(b'\xff\xfe\x00\x01' * 10)
    with pytest.raises(DataError, match='is not a text CSV file'):
        read_accel_csv(str(binary))
    with pytest.raises(DataError, match='cannot read'):
        read_accel_csv(str(tmp_path))  # a folder
