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
CDR (ROS 2's wire format) of the simulator's fixed-layout messages, a block at a time.

The simulator publishes thousands of samples a second, tens of thousands in contact.
Filling a Python message and letting rclpy convert and serialize it costs several times
what publishing the serialized bytes does, so each block of samples is encoded here with
numpy into one array, a row a message, and the rows are published as they are. Only
layouts whose size does not change from sample to sample are covered: a header with a
fixed ``frame_id``, then doubles (``AccelStamped``, ``WrenchStamped``, ``TwistStamped``:
six each), ``JointState`` with fixed names and full arrays, and ``Float64``; and, a message
at a time, a ``DiagnosticArray`` of one status whose texts vary. Little-endian
plain CDR with its 4-byte encapsulation header, as rmw_fastrtps writes it; padding bytes
are zero. No ROS import: the bytes are checked against rclpy's and rosbags' own
deserializers in the tests.
"""

from typing import Optional, Sequence

import numpy as np

from safe_linkage.core.errors import ParameterError

__all__ = ['stamps', 'StampedDoubles', 'JointStates', 'float64', 'diagnostic_arrays']

_ENCAPSULATION = b'\x00\x01\x00\x00'   # CDR_LE, options 0


def stamps(t: np.ndarray) -> np.ndarray:
    """
    Return ``builtin_interfaces/Time`` fields for times ``t`` [s]: an (n, 2) int64 array.

    ``sec`` is the floor of ``t``, ``nanosec`` the rest rounded to the nanosecond, carried
    into ``sec`` at 1e9 (as :func:`safe_linkage.nodes.convert.stamp` does one at a time).
    """
    t = np.asarray(t, dtype=float)
    sec = np.floor(t)
    nanosec = np.rint((t - sec) * 1e9)
    carry = nanosec >= 1e9
    sec = sec + carry
    nanosec = np.where(carry, nanosec - 1e9, nanosec)
    return np.stack((sec, nanosec), axis=1).astype(np.int64)


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def _string(offset: int, text: str) -> tuple:
    """Return the bytes of a CDR string at payload ``offset`` (aligned) and the new offset."""
    data = text.encode('utf-8') + b'\x00'
    start = _align(offset, 4)
    chunk = b'\x00' * (start - offset) + len(data).to_bytes(4, 'little') + data
    return chunk, start + 4 + len(data)


class _Layout:
    """A fixed message layout: a template payload and the offsets of its variable fields."""

    def __init__(self) -> None:
        self._template = bytearray()

    @property
    def offset(self) -> int:
        return len(self._template)

    def raw(self, data: bytes) -> None:
        self._template += data

    def align(self, size: int) -> None:
        self._template += b'\x00' * (_align(self.offset, size) - self.offset)

    def header(self, frame_id: str) -> int:
        """Append a std_msgs/Header; return the offset of its stamp."""
        self.align(4)
        at = self.offset
        self.raw(b'\x00' * 8)
        chunk, _ = _string(self.offset, frame_id)
        self.raw(chunk)
        return at

    def doubles(self, count: int, sequence: bool = False) -> int:
        """Append ``count`` float64 (a sequence with its length if asked); return their offset."""
        if sequence:
            self.align(4)
            self.raw(count.to_bytes(4, 'little'))
        if count:   # an empty sequence has no elements to align
            self.align(8)
        at = self.offset
        self.raw(b'\x00' * (8 * count))
        return at

    def strings(self, texts: Sequence[str]) -> None:
        self.align(4)
        self.raw(len(texts).to_bytes(4, 'little'))
        for text in texts:
            chunk, _ = _string(self.offset, text)
            self.raw(chunk)

    def block(self, n: int) -> np.ndarray:
        """Return ``n`` copies of the message (encapsulation header first), a row each."""
        row = np.frombuffer(_ENCAPSULATION + bytes(self._template), dtype=np.uint8)
        return np.tile(row, (n, 1))


def _put_stamps(out: np.ndarray, at: int, t: np.ndarray) -> None:
    fields = stamps(t)
    out[:, 4 + at:4 + at + 4] = fields[:, :1].astype('<i4').view(np.uint8)
    out[:, 4 + at + 4:4 + at + 8] = fields[:, 1:].astype('<u4').view(np.uint8)


def _put_doubles(out: np.ndarray, at: int, values: np.ndarray) -> None:
    values = np.ascontiguousarray(values, dtype='<f8')
    width = values.shape[1] * 8
    out[:, 4 + at:4 + at + width] = values.view(np.uint8).reshape(len(values), width)


class StampedDoubles:
    """
    A header with a fixed ``frame_id`` followed by ``count`` doubles.

    ``geometry_msgs`` ``AccelStamped`` (linear, angular), ``WrenchStamped`` (force, torque)
    and ``TwistStamped`` (linear, angular) are all this with ``count`` 6.

    Parameters
    ----------
    frame_id
        The header's frame.
    count
        Number of doubles after the header.

    """

    def __init__(self, frame_id: str, count: int = 6) -> None:
        layout = _Layout()
        self._stamp = layout.header(frame_id)
        self._values = layout.doubles(count)
        self._layout = layout
        self.count = count

    def encode(self, t: np.ndarray, values: np.ndarray) -> np.ndarray:
        """
        Return the messages of stamps ``t`` [s] and ``values`` (n, count), a row each.

        Parameters
        ----------
        t
            Stamps [s].
        values
            The doubles of each message, in the message's field order.

        Returns
        -------
        numpy.ndarray
            uint8 array (n, message size).

        """
        out = self._layout.block(len(t))
        _put_stamps(out, self._stamp, t)
        _put_doubles(out, self._values, values)
        return out


class JointStates:
    """
    ``sensor_msgs/JointState`` with fixed names and the given arrays filled.

    Parameters
    ----------
    names
        Joint names, in order.
    frame_id
        The header's frame (empty, as robot_state_publisher expects).
    fields
        Which of ``position``, ``velocity``, ``effort`` carry one value per joint; the
        others are empty.

    """

    _FIELDS = ('position', 'velocity', 'effort')

    def __init__(self, names: Sequence[str], frame_id: str = '',
                 fields: Sequence[str] = _FIELDS) -> None:
        unknown = set(fields) - set(self._FIELDS)
        if unknown:
            raise ParameterError('JointState field', '', sorted(unknown)[0],
                                 f'one of {", ".join(self._FIELDS)}',
                                 'JointState has no such field')
        layout = _Layout()
        self._stamp = layout.header(frame_id)
        layout.strings(list(names))
        self._at = {}
        for name in self._FIELDS:
            self._at[name] = layout.doubles(len(names) if name in fields else 0,
                                            sequence=True)
        self._fields = tuple(fields)
        self._layout = layout
        self.joints = len(names)

    def encode(self, t: np.ndarray, position: Optional[np.ndarray] = None,
               velocity: Optional[np.ndarray] = None,
               effort: Optional[np.ndarray] = None) -> np.ndarray:
        """
        Return the messages of stamps ``t`` [s], a row each.

        Parameters
        ----------
        t
            Stamps [s].
        position, velocity, effort
            (n, joints) arrays for the fields given at construction.

        Returns
        -------
        numpy.ndarray
            uint8 array (n, message size).

        """
        out = self._layout.block(len(t))
        _put_stamps(out, self._stamp, t)
        given = {'position': position, 'velocity': velocity, 'effort': effort}
        for name in self._fields:
            values = given[name]
            if values is None or np.shape(values) != (len(t), self.joints):
                raise ParameterError(f'JointState {name}', '',
                                     None if values is None else np.shape(values),
                                     f'an array of shape ({len(t)}, {self.joints})',
                                     'one row a sample, one column a joint')
            _put_doubles(out, self._at[name], values)
        return out


def float64(values: np.ndarray) -> np.ndarray:
    """Return ``std_msgs/Float64`` messages of ``values``, a row each: (n, 12) uint8."""
    values = np.ascontiguousarray(values, dtype='<f8').reshape(-1, 1)
    out = np.empty((len(values), 12), dtype=np.uint8)
    out[:, :4] = np.frombuffer(_ENCAPSULATION, dtype=np.uint8)
    out[:, 4:] = values.view(np.uint8).reshape(len(values), 8)
    return out


class _Writer:
    """A little-endian CDR payload of variable layout, one message at a time."""

    def __init__(self) -> None:
        self.body = bytearray()

    def align(self, size: int) -> None:
        self.body += b'\x00' * (-len(self.body) % size)

    def u32(self, value: int) -> None:
        self.align(4)
        self.body += int(value).to_bytes(4, 'little')

    def i32(self, value: int) -> None:
        self.align(4)
        self.body += int(value).to_bytes(4, 'little', signed=True)

    def u8(self, value: int) -> None:
        self.body.append(int(value))

    def string(self, text: str) -> None:
        data = text.encode('utf-8') + b'\x00'
        self.u32(len(data))
        self.body += data


def diagnostic_arrays(t: np.ndarray, level: int, name: str, hardware_id: str,
                      keys: Sequence[str], values: Sequence[Sequence[str]],
                      message: str = '', frame_id: str = '') -> list:
    """
    Return ``diagnostic_msgs/DiagnosticArray`` messages of one status each, as bytes.

    Parameters
    ----------
    t
        Stamps [s], one message each.
    level
        The status level (0 OK, 1 WARN, 2 ERROR, 3 STALE).
    name, hardware_id, message
        The status's texts.
    keys
        The key of each key-value, in order.
    values
        For each message, the value texts of ``keys``.
    frame_id
        The header's frame.

    Returns
    -------
    list of bytes
        The messages (encapsulation header first).

    """
    out = []
    for (sec, nanosec), texts in zip(stamps(t).tolist(), values):
        w = _Writer()
        w.i32(sec)
        w.u32(nanosec)
        w.string(frame_id)
        w.u32(1)            # one status
        w.u8(level)
        w.string(name)
        w.string(message)
        w.string(hardware_id)
        w.u32(len(keys))
        for key, text in zip(keys, texts):
            w.string(key)
            w.string(text)
        out.append(_ENCAPSULATION + bytes(w.body))
    return out
