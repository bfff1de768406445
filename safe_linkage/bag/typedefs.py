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
Message definitions and type hashes of installed ROS 2 interfaces, without ROS.

An interface package installs ``share/<pkg>/msg/<Type>.msg`` (the definition text) and
``share/<pkg>/msg/<Type>.json`` (its type description, with the ``RIHS01_...`` hashes).
rosbag2 stores in each MCAP schema the root ``.msg`` text followed by every nested type,
each after a line of 80 ``=`` and a ``MSG: pkg/Type`` line; this module builds the same text.
"""

from dataclasses import dataclass
import json
import os
from pathlib import Path
import re
import sys
from typing import List, Optional, Sequence, Set, Tuple

from safe_linkage.bag.errors import BagError

__all__ = [
    'DEFINITION_SEPARATOR',
    'MessageDefinition',
    'message_definition',
    'parse_type_name',
    'share_search_path',
    'type_description_hash',
]

#: The line that opens each nested definition in a concatenated ``ros2msg`` schema.
DEFINITION_SEPARATOR = '=' * 80 + '\n'

_TYPE_NAME = re.compile(r'^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$')
# A field line's type: the first word of a line, an optional array suffix, then a space.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_MAX_DEPTH = 50


@dataclass(frozen=True)
class MessageDefinition:
    """
    The schema of one message type as stored in a bag.

    Parameters
    ----------
    type_name
        The full type name, e.g. ``geometry_msgs/msg/WrenchStamped``.
    encoding
        The schema encoding: ``ros2msg``, or ``''`` when no definition is known.
    text
        The concatenated definition (root first, then each dependency once).
    type_hash
        The type description hash ``RIHS01_<64 hex digits>``, or ``''`` when unknown.

    """

    type_name: str
    encoding: str
    text: str
    type_hash: str


def parse_type_name(msg_type: str) -> Tuple[str, str]:
    """
    Split ``pkg/msg/Type`` (or ``pkg/Type``) into ``(pkg, Type)``.

    Parameters
    ----------
    msg_type
        The message type name.

    Returns
    -------
    tuple
        ``(package, type)``.

    """
    match = _TYPE_NAME.match(msg_type)
    if not match:
        raise BagError(f'message type {msg_type!r} is not of the form pkg/msg/Type')
    return match.group(1), match.group(2)


def share_search_path(extra: Optional[Sequence[os.PathLike]] = None) -> List[Path]:
    """
    Return the ``share`` folders searched for interface files, in order.

    Parameters
    ----------
    extra
        Folders searched first (each is a ``share`` folder itself).

    Returns
    -------
    list
        ``extra``, then ``<prefix>/share`` of every ``AMENT_PREFIX_PATH`` prefix, then the
        running Python's ``sys.prefix/share`` (where the ros-jazzy wheels install them).

    """
    folders = [Path(p) for p in (extra or ())]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            folders.append(Path(prefix) / 'share')
    folders.append(Path(sys.prefix) / 'share')
    unique: List[Path] = []
    for folder in folders:
        if folder not in unique:
            unique.append(folder)
    return unique


def _find(package: str, name: str, suffix: str, search: Sequence[Path]) -> Path:
    for share in search:
        candidate = share / package / 'msg' / f'{name}{suffix}'
        if candidate.is_file():
            return candidate
    searched = ', '.join(str(s) for s in search)
    raise BagError(f'no definition of {package}/msg/{name} ({package}/msg/{name}{suffix}) '
                   f'in any of: {searched}')


def _dependencies(text: str, package: str) -> List[str]:
    found: Set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    # rosbag2 keeps them in a std::set, so in byte order.
    return sorted(found)


def message_definition(msg_type: str,
                       search_path: Optional[Sequence[os.PathLike]] = None) -> MessageDefinition:
    """
    Build the concatenated ``ros2msg`` definition and find the type hash of ``msg_type``.

    Parameters
    ----------
    msg_type
        The type, e.g. ``sensor_msgs/msg/JointState``.
    search_path
        Extra ``share`` folders searched first (see :func:`share_search_path`).

    Returns
    -------
    MessageDefinition
        The schema as rosbag2 would store it.

    """
    package, name = parse_type_name(msg_type)
    search = share_search_path(search_path)
    seen: Set[str] = set()

    def append(pkg: str, type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'definition of {msg_type} nests deeper than {_MAX_DEPTH} levels')
        text = _find(pkg, type_name, '.msg', search).read_text(encoding='utf-8')
        out = text
        for dep in _dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dep_pkg, dep_name = parse_type_name(dep)
            out += '\n' + DEFINITION_SEPARATOR + f'MSG: {dep}\n'
            out += append(dep_pkg, dep_name, depth - 1)
        return out

    text = append(package, name, _MAX_DEPTH)
    return MessageDefinition(type_name=f'{package}/msg/{name}', encoding='ros2msg', text=text,
                             type_hash=type_description_hash(msg_type, search_path))


def type_description_hash(msg_type: str,
                          search_path: Optional[Sequence[os.PathLike]] = None) -> str:
    """
    Return the ``RIHS01_...`` type description hash of an installed message type.

    Parameters
    ----------
    msg_type
        The type, e.g. ``std_msgs/msg/Float64``.
    search_path
        Extra ``share`` folders searched first.

    Returns
    -------
    str
        The hash string from ``share/<pkg>/msg/<Type>.json``.

    """
    package, name = parse_type_name(msg_type)
    path = _find(package, name, '.json', share_search_path(search_path))
    full_name = f'{package}/msg/{name}'
    try:
        hashes = json.loads(path.read_text(encoding='utf-8'))['type_hashes']
        for entry in hashes:
            if entry['type_name'] == full_name:
                return str(entry['hash_string'])
    except (ValueError, KeyError, TypeError):
        raise BagError(f'{path}: not a type description file (no type_hashes list)') from None
    raise BagError(f'{path}: type_hashes has no entry for {full_name}')
