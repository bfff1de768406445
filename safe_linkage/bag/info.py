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
A text summary of a bag in the form of ``ros2 bag info`` (Jazzy).

The field names, their 19-column alignment, the size units (B, KiB, MiB, ...), the local
date and time with nanoseconds and the per-topic line follow rosbag2's
``format_bag_metadata.cpp``.
"""

import time

from safe_linkage.bag.reader import BagReader

__all__ = ['format_file_size', 'format_info', 'format_time_point']

_INDENT = 19
_NS = 1_000_000_000


def format_file_size(size: int) -> str:
    """Return a size [bytes] as ``ros2 bag info`` prints it, e.g. ``12.3 KiB``."""
    value = float(size)
    units = ('B', 'KiB', 'MiB', 'GiB', 'TiB')
    index = 0
    while value >= 1024 and index < len(units) - 1:
        value /= 1024
        index += 1
    return f'{value:.0f} {units[index]}' if index == 0 else f'{value:.1f} {units[index]}'


def _seconds(ns: int) -> str:
    return f'{ns // _NS}.{ns % _NS:09d}'


def format_time_point(ns: int) -> str:
    """Return a time [ns since the epoch] as ``Mon dd YYYY HH:MM:SS.nnnnnnnnn (s.n)``."""
    local = time.localtime(ns // _NS)
    day = f'{local.tm_mday:2d}'
    return (f'{time.strftime("%b", local)} {day} {local.tm_year} '
            f'{time.strftime("%H:%M:%S", local)}.{ns % _NS:09d} ({_seconds(ns)})')


def format_info(reader: BagReader) -> str:
    """
    Return the ``ros2 bag info`` text of an opened bag.

    Parameters
    ----------
    reader
        The bag.

    Returns
    -------
    str
        The summary, one field a line (warnings are not included: see
        :attr:`BagReader.warnings`).

    """
    meta = reader.metadata
    pad = ' ' * _INDENT
    service = [t for t in meta.topics_with_message_count
               if t.topic_metadata.name.endswith('/_service_event')
               and '/srv/' in t.topic_metadata.type
               and t.topic_metadata.type.endswith('_Event')]
    topics = [t for t in meta.topics_with_message_count if t not in service]
    files = list(meta.relative_file_paths) or ['']
    lines = ['', 'Files:             ' + files[0]]
    lines += [pad + f for f in files[1:]]
    lines += [
        'Bag size:          ' + format_file_size(reader.size_bytes),
        'Storage id:        ' + meta.storage_identifier,
        'ROS Distro:        ' + (meta.ros_distro or 'unknown'),
        'Duration:          ' + _seconds(meta.duration_ns) + 's',
        'Start:             ' + format_time_point(meta.starting_time_ns),
        'End:               ' + format_time_point(meta.starting_time_ns + meta.duration_ns),
        'Messages:          ' + str(meta.message_count
                                    - sum(t.message_count for t in service)),
    ]
    topic_lines = [f'Topic: {t.topic_metadata.name} | Type: {t.topic_metadata.type} | '
                   f'Count: {t.message_count} | Serialization Format: '
                   f'{t.topic_metadata.serialization_format}' for t in topics]
    lines.append('Topic information: ' + (topic_lines[0] if topic_lines else ''))
    lines += [pad + line for line in topic_lines[1:]]
    lines.append('Service:           ' + str(len(service)))
    service_lines = [
        f'Service: {t.topic_metadata.name[:-len("/_service_event")]} | Type: '
        f'{t.topic_metadata.type[:-len("_Event")]} | Event Count: {t.message_count} | '
        f'Serialization Format: {t.topic_metadata.serialization_format}' for t in service]
    lines.append('Service information: ' + (service_lines[0] if service_lines else ''))
    lines += [' ' * (_INDENT + 2) + line for line in service_lines[1:]]
    return '\n'.join(lines) + '\n'
