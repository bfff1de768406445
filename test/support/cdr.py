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
Messages and their CDR bytes without ROS: the ``rosbags`` Jazzy type store.

Bag tests write real CDR, as a recorder stores it, made by an encoder independent of both
rclpy and the package's own (``safe_linkage/nodes/cdr.py``, which ``test_cdr.py`` checks against
this one). :func:`message` builds a message with every field zero or empty except those
given, as a ROS message class does.
"""

import math

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import get_typestore, Stores

#: The type store of ROS 2 Jazzy's message definitions.
STORE = get_typestore(Stores.ROS2_JAZZY)

_NUMPY = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'int8': np.int8,
          'uint8': np.uint8, 'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32,
          'uint32': np.uint32, 'int64': np.int64, 'uint64': np.uint64,
          'float32': np.float32, 'float64': np.float64}


def _value(node, given):
    """Return a field's value: ``given`` in the store's form, or the field's zero."""
    kind, detail = node
    if kind == Nodetype.BASE:
        name = detail[0]
        if given is not None:
            return given
        return '' if name in ('string', 'wstring') else (False if name == 'bool' else 0)
    if kind == Nodetype.NAME:
        if given is None or isinstance(given, dict):
            return message(detail, **(given or {}))
        return given
    element, length = detail
    if element[0] == Nodetype.BASE and element[1][0] in _NUMPY:
        dtype = _NUMPY[element[1][0]]
        if given is None:
            return np.zeros(length if kind == Nodetype.ARRAY else 0, dtype=dtype)
        return np.asarray(given, dtype=dtype)
    if given is None:
        return [_value(element, None) for _ in range(length if kind == Nodetype.ARRAY else 0)]
    return [_value(element, g) if isinstance(g, dict) or g is None else g for g in given]


def message(msgtype: str, **fields):
    """
    Return a message of ``msgtype`` (``pkg/msg/Name``) of the store.

    Every field not given is zero, empty or, for a nested message, built the same way; a
    nested message may be given as a dict of its fields, a numeric sequence as any
    sequence of numbers.
    """
    _, defs = STORE.fielddefs[msgtype]
    names = [name for name, _ in defs]
    unknown = sorted(set(fields) - set(names))
    assert not unknown, f'{msgtype} has no field {unknown} (its fields: {names})'
    cls = STORE.types[msgtype]
    return cls(**{name: _value(node, fields.get(name)) for name, node in defs})


def serialize(msg) -> bytes:
    """Return a message's CDR bytes (little endian, as rosbag2 stores them)."""
    return bytes(STORE.serialize_cdr(msg, msg.__msgtype__))


def deserialize(raw, msgtype: str):
    """Return the message of ``msgtype`` that CDR bytes hold."""
    return STORE.deserialize_cdr(bytes(raw), msgtype)


def stamp(t: float) -> dict:
    """Return the fields of a ``builtin_interfaces/msg/Time`` for ``t`` seconds."""
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return {'sec': int(sec), 'nanosec': nanosec}
