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
The rosbag2 ``metadata.yaml`` (version 9) and the QoS profiles it holds, as frozen dataclasses.

Key names and nesting follow rosbag2's Jazzy ``rosbag2_storage/yaml.hpp``: times are
``{nanoseconds: N}`` and ``{nanoseconds_since_epoch: N}``; version 9 writes each topic's
``offered_qos_profiles`` as a YAML list of maps with policy names (``keep_last``,
``reliable``, ...) and ``{sec, nsec}`` durations. The MCAP channel metadata holds the same
list dumped to a YAML string.
"""

from dataclasses import dataclass, field, replace
import os
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

from safe_linkage.bag.errors import BagError
import yaml

__all__ = [
    'BagMetadata',
    'FileInformation',
    'METADATA_FILENAME',
    'METADATA_VERSION',
    'PROVISIONAL_KEY',
    'QosProfile',
    'TopicInformation',
    'TopicMetadata',
    'metadata_from_yaml',
    'metadata_to_yaml',
    'qos_profiles_from_yaml',
    'qos_profiles_to_yaml',
    'read_metadata',
    'write_metadata',
]

METADATA_FILENAME = 'metadata.yaml'
METADATA_VERSION = 9
#: ``custom_data`` key set while a bag is being written; absent once it is closed.
PROVISIONAL_KEY = 'safe_linkage.provisional'

_HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
_RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
_DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
_LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
               'best_available')
# Version <= 8 bags stored the policies as the rmw enum values.
_BY_NUMBER = {'history': _HISTORY, 'reliability': _RELIABILITY, 'durability': _DURABILITY,
              'liveliness': _LIVELINESS}
_NS = 1_000_000_000


@dataclass(frozen=True)
class QosProfile:
    """
    One offered QoS profile, as rosbag2 records it; durations in [ns].

    ``0`` means unspecified and ``9223372036854775807`` (``sec 9223372036, nsec 854775807``)
    is RMW's infinite duration.
    """

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = 'system_default'
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        """Check every policy name against the rmw names."""
        for key, names in _BY_NUMBER.items():
            if getattr(self, key) not in names:
                raise BagError(f'QoS {key} {getattr(self, key)!r} is not one of {names}')

    def to_dict(self) -> Dict[str, Any]:
        """Return the profile as rosbag2 writes it (version 9)."""
        return {
            'history': self.history,
            'depth': int(self.depth),
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _duration(self.deadline_ns),
            'lifespan': _duration(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _duration(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> 'QosProfile':
        """Read a profile written by rosbag2 (names, or the enum numbers of version <= 8)."""
        try:
            policies = {}
            for key, names in _BY_NUMBER.items():
                value = data[key]
                if isinstance(value, int) and not isinstance(value, bool):
                    value = names[value] if 0 <= value < len(names) else 'unknown'
                policies[key] = str(value)
            return cls(depth=int(data['depth']),
                       deadline_ns=_from_duration(data['deadline']),
                       lifespan_ns=_from_duration(data['lifespan']),
                       liveliness_lease_duration_ns=_from_duration(
                           data['liveliness_lease_duration']),
                       avoid_ros_namespace_conventions=bool(
                           data['avoid_ros_namespace_conventions']),
                       **policies)
        except (KeyError, TypeError, ValueError) as exc:
            raise BagError(f'QoS profile {dict(data) if isinstance(data, Mapping) else data!r}'
                           f' is incomplete or malformed ({exc})') from None


def _duration(ns: int) -> Dict[str, int]:
    return {'sec': int(ns) // _NS, 'nsec': int(ns) % _NS}


def _from_duration(data: Mapping[str, Any]) -> int:
    return int(data['sec']) * _NS + int(data['nsec'])


@dataclass(frozen=True)
class TopicMetadata:
    """
    A topic of a bag.

    Parameters
    ----------
    name
        The absolute topic name.
    type
        The message type, e.g. ``std_msgs/msg/Float64``.
    serialization_format
        ``cdr`` for ROS 2 messages.
    offered_qos_profiles
        The QoS profiles of the publishers seen when recording.
    type_description_hash
        ``RIHS01_...`` or ``''``.

    """

    name: str
    type: str  # noqa: A003 - rosbag2's key
    serialization_format: str = 'cdr'
    offered_qos_profiles: Tuple[QosProfile, ...] = ()
    type_description_hash: str = ''


@dataclass(frozen=True)
class TopicInformation:
    """A topic and how many messages it has in the bag."""

    topic_metadata: TopicMetadata
    message_count: int


@dataclass(frozen=True)
class FileInformation:
    """One storage file of a bag: relative path, first log time [ns], duration [ns], count."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass(frozen=True)
class BagMetadata:
    """
    The content of ``metadata.yaml`` (``rosbag2_bagfile_information``).

    Times are log (receive) times in [ns] since the epoch, durations in [ns].
    """

    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0
    topics_with_message_count: Tuple[TopicInformation, ...] = ()
    relative_file_paths: Tuple[str, ...] = ()
    files: Tuple[FileInformation, ...] = ()
    custom_data: Mapping[str, str] = field(default_factory=dict)
    ros_distro: str = ''
    compression_format: str = ''
    compression_mode: str = ''
    storage_identifier: str = 'mcap'
    version: int = METADATA_VERSION

    @property
    def provisional(self) -> bool:
        """Whether this was written while the bag was still open (not final)."""
        return PROVISIONAL_KEY in self.custom_data

    def finalised(self) -> 'BagMetadata':
        """Return a copy without the provisional marker."""
        custom = {k: v for k, v in self.custom_data.items() if k != PROVISIONAL_KEY}
        return replace(self, custom_data=custom)

    def topic(self, name: str) -> Optional[TopicInformation]:
        """Return the topic called ``name``, or None."""
        for info in self.topics_with_message_count:
            if info.topic_metadata.name == name:
                return info
        return None

    def to_dict(self) -> Dict[str, Any]:
        """Return the ``rosbag2_bagfile_information`` mapping as rosbag2 writes it."""
        return {
            'version': int(self.version),
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': int(self.duration_ns)},
            'starting_time': {'nanoseconds_since_epoch': int(self.starting_time_ns)},
            'message_count': int(self.message_count),
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': t.topic_metadata.name,
                    'type': t.topic_metadata.type,
                    'serialization_format': t.topic_metadata.serialization_format,
                    'offered_qos_profiles': [q.to_dict()
                                             for q in t.topic_metadata.offered_qos_profiles],
                    'type_description_hash': t.topic_metadata.type_description_hash,
                 },
                 'message_count': int(t.message_count)}
                for t in self.topics_with_message_count],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': list(self.relative_file_paths),
            'files': [{'path': f.path,
                       'starting_time': {'nanoseconds_since_epoch': int(f.starting_time_ns)},
                       'duration': {'nanoseconds': int(f.duration_ns)},
                       'message_count': int(f.message_count)} for f in self.files],
            # yaml-cpp writes an empty map as a null node.
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': self.ros_distro,
        }


class _Dumper(yaml.SafeDumper):
    """Indent block sequences inside maps, as yaml-cpp does."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def _dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=4096)


def metadata_to_yaml(metadata: BagMetadata) -> str:
    """Return the text of ``metadata.yaml`` for ``metadata``."""
    return _dump({'rosbag2_bagfile_information': metadata.to_dict()})


def qos_profiles_to_yaml(profiles: Sequence[QosProfile]) -> str:
    """Return the profiles as the YAML string rosbag2 puts in MCAP channel metadata."""
    if not profiles:
        return ''
    return _dump([p.to_dict() for p in profiles])


def qos_profiles_from_yaml(text: str) -> Tuple[QosProfile, ...]:
    """Parse the ``offered_qos_profiles`` string of an MCAP channel (empty: no profile)."""
    if not text or not text.strip():
        return ()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f'offered_qos_profiles is not YAML ({_first_line(exc)})') from None
    if data is None:
        return ()
    if not isinstance(data, list):
        raise BagError(f'offered_qos_profiles is not a list: {text[:80]!r}')
    return tuple(QosProfile.from_dict(d) for d in data)


def _first_line(exc: Exception) -> str:
    return ' '.join(str(exc).split())


def _ns(node: Any, key: str, where: str) -> int:
    if not isinstance(node, Mapping) or key not in node:
        raise BagError(f'{where} must be a map with {key!r}, got {node!r}')
    try:
        return int(node[key])
    except (TypeError, ValueError):
        raise BagError(f'{where}.{key} is not an integer: {node[key]!r}') from None


def metadata_from_yaml(text: str, source: str = METADATA_FILENAME) -> BagMetadata:
    """
    Parse the text of a ``metadata.yaml``.

    Parameters
    ----------
    text
        The file's content.
    source
        The path or name used in error messages.

    Returns
    -------
    BagMetadata
        The parsed metadata (versions 4 to 9 are understood).

    """
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f'{source}: not valid YAML ({_first_line(exc)})') from None
    if not isinstance(doc, Mapping) or not isinstance(
            doc.get('rosbag2_bagfile_information'), Mapping):
        raise BagError(f'{source}: no rosbag2_bagfile_information map; not a rosbag2 '
                       f'metadata file')
    info = doc['rosbag2_bagfile_information']
    try:
        version = int(info['version'])
        if not 4 <= version <= METADATA_VERSION:
            raise BagError(f'{source}: metadata version {version} is not supported; valid '
                           f'range: [4, {METADATA_VERSION}]')
        topics = []
        for entry in info.get('topics_with_message_count') or ():
            meta = entry['topic_metadata']
            qos = meta.get('offered_qos_profiles') or []
            profiles = (qos_profiles_from_yaml(qos) if isinstance(qos, str)
                        else tuple(QosProfile.from_dict(q) for q in qos))
            topics.append(TopicInformation(
                topic_metadata=TopicMetadata(
                    name=str(meta['name']), type=str(meta['type']),
                    serialization_format=str(meta['serialization_format']),
                    offered_qos_profiles=profiles,
                    type_description_hash=str(meta.get('type_description_hash') or '')),
                message_count=int(entry['message_count'])))
        files = tuple(
            FileInformation(path=str(f['path']),
                            starting_time_ns=_ns(f['starting_time'], 'nanoseconds_since_epoch',
                                                 f'{source}: files.starting_time'),
                            duration_ns=_ns(f['duration'], 'nanoseconds',
                                            f'{source}: files.duration'),
                            message_count=int(f['message_count']))
            for f in info.get('files') or ())
        custom = info.get('custom_data') or {}
        if not isinstance(custom, Mapping):
            raise BagError(f'{source}: custom_data must be a map, got {custom!r}')
        return BagMetadata(
            version=version,
            storage_identifier=str(info['storage_identifier']),
            duration_ns=_ns(info['duration'], 'nanoseconds', f'{source}: duration'),
            starting_time_ns=_ns(info['starting_time'], 'nanoseconds_since_epoch',
                                 f'{source}: starting_time'),
            message_count=int(info['message_count']),
            topics_with_message_count=tuple(topics),
            compression_format=str(info.get('compression_format') or ''),
            compression_mode=str(info.get('compression_mode') or ''),
            relative_file_paths=tuple(str(p) for p in info.get('relative_file_paths') or ()),
            files=files,
            custom_data={str(k): str(v) for k, v in custom.items()},
            ros_distro=str(info.get('ros_distro') or ''))
    except KeyError as exc:
        raise BagError(f'{source}: missing key {exc.args[0]!r}') from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise BagError(f'{source}: malformed ({_first_line(exc)})') from None


def read_metadata(bag: os.PathLike) -> BagMetadata:
    """Read ``<bag>/metadata.yaml``."""
    path = Path(bag) / METADATA_FILENAME
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror})') from None
    except UnicodeDecodeError:
        raise BagError(f'{path}: not a text file') from None
    return metadata_from_yaml(text, str(path))


def write_metadata(bag: os.PathLike, metadata: BagMetadata) -> Path:
    """Write ``<bag>/metadata.yaml`` atomically (a reader never sees half a file)."""
    path = Path(bag) / METADATA_FILENAME
    tmp = path.with_name(f'.{METADATA_FILENAME}.tmp')
    with open(tmp, 'w', encoding='utf-8') as stream:
        stream.write(metadata_to_yaml(metadata))
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(tmp, path)
    return path
