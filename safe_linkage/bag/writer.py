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
Write a rosbag2 bag folder (``<bag>/<bag>_0.mcap`` + ``metadata.yaml``) from raw CDR bytes.

The layout is Jazzy rosbag2's MCAP storage: profile ``ros2``, one schema per type
(``ros2msg``, the concatenated definition), one channel per topic (``cdr``, with
``offered_qos_profiles`` and ``topic_type_hash`` metadata), a ``rosbag2`` metadata record
holding the serialized bag metadata, and a summary with chunk and message indexes.

Crash safety: messages go into small chunks, and the open chunk is closed and flushed to the
operating system at least every ``flush_period_s`` (by a background thread when writes
pause), so a process killed at any moment loses at most that much data. A provisional
``metadata.yaml`` (marked in ``custom_data``) is written when the bag is opened and whenever
a topic is added, so a folder left by a crash is recognisable and readable
(:mod:`safe_linkage.bag.reader`) and can be finalised (:mod:`safe_linkage.bag.reindex`).
"""

import os
from pathlib import Path
import threading
import time
from typing import Callable, Dict, Mapping, Optional, Sequence

from mcap import __version__ as _mcap_version
from mcap.writer import CompressionType, Writer
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.metadata import (
    BagMetadata,
    FileInformation,
    PROVISIONAL_KEY,
    qos_profiles_to_yaml,
    QosProfile,
    TopicInformation,
    TopicMetadata,
    write_metadata,
)
from safe_linkage.bag.typedefs import message_definition, MessageDefinition
from safe_linkage.core.errors import check_range
import yaml

__all__ = ['BagWriter', 'LIBRARY', 'ros_distro']

#: The MCAP header's library string.
LIBRARY = f'safe_linkage bag writer; mcap-python {_mcap_version}'
_COMPRESSION = {'none': CompressionType.NONE, '': CompressionType.NONE,
                'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4}


def ros_distro() -> str:
    """Return ``$ROS_DISTRO``, or ``jazzy`` (the distribution this package is built for)."""
    return os.environ.get('ROS_DISTRO') or 'jazzy'


def _finalize_chunk(writer: Writer) -> None:
    # mcap 1.6 closes a chunk only when it is full or at finish(); this private method (the
    # version is pinned, and test_bag_writer checks a kill loses at most the flush period)
    # closes it early so the data reaches the file.
    writer._Writer__finalize_chunk()  # noqa: SLF001


class _Topic:
    __slots__ = ('metadata', 'channel_id', 'count', 'sequence')

    def __init__(self, metadata: TopicMetadata, channel_id: int) -> None:
        self.metadata = metadata
        self.channel_id = channel_id
        self.count = 0
        self.sequence = 0


class BagWriter:
    """
    Write one rosbag2 bag folder; never overwrites.

    Parameters
    ----------
    path
        The bag folder to create; it must not exist (its parent is created if needed).
    chunk_size
        Chunk size [bytes] at which a chunk is closed; small, so little is held in memory.
    flush_period_s
        Longest time [s] data stays in memory before it is written to the file.
    compression
        Chunk compression: ``none`` (rosbag2's default), ``zstd`` or ``lz4``. As with
        rosbag2's MCAP presets, this is inside the file, so ``compression_format`` in the
        metadata stays empty.
    custom_data
        ``custom_data`` of the metadata (string to string).
    distro
        ``ros_distro`` of the metadata (default: :func:`ros_distro`).
    monotonic
        Clock used for the flush period (replaceable for tests).

    """

    def __init__(self, path: os.PathLike, *, chunk_size: int = 256 * 1024,
                 flush_period_s: float = 1.0, compression: str = 'none',
                 custom_data: Optional[Mapping[str, str]] = None,
                 distro: Optional[str] = None,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        check_range('chunk_size', 'bytes', chunk_size, 1, 2**31)
        check_range('flush_period_s', 's', flush_period_s, 0.0, 3600.0, low_open=True)
        if compression not in _COMPRESSION:
            raise BagError(f'compression {compression!r} is not one of none, zstd, lz4')
        self._path = Path(path)
        self._file_name = f'{self._path.name}_0.mcap'
        self._flush_period = float(flush_period_s)
        self._monotonic = monotonic
        self._custom = dict(custom_data or {})
        self._distro = distro if distro is not None else ros_distro()
        self._lock = threading.RLock()
        self._topics: Dict[str, _Topic] = {}
        self._schemas: Dict[str, int] = {}
        self._count = 0
        self._start_ns: Optional[int] = None
        self._end_ns: Optional[int] = None
        self._closed = False
        self._final: Optional[BagMetadata] = None
        if self._path.exists() or self._path.is_symlink():
            raise BagError(f'{self._path}: already exists; a bag is never overwritten')
        try:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            self._path.mkdir()
            self._stream = open(self._path / self._file_name, 'xb')
        except FileExistsError:
            raise BagError(f'{self._path}: already exists; a bag is never overwritten') \
                from None
        except OSError as exc:
            raise BagError(f'{self._path}: cannot create the bag ({exc.strerror})') from None
        self._mcap = Writer(self._stream, chunk_size=int(chunk_size),
                            compression=_COMPRESSION[compression], enable_crcs=True)
        self._mcap.start(profile='ros2', library=LIBRARY)
        self._chunk_opened: Optional[float] = None
        # rosbag2 writes its metadata into the MCAP when it opens the file and again when
        # it closes it.
        self._write_mcap_metadata(self._metadata(provisional=True))
        self._write_provisional()
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_loop, name='bag-flush',
                                         daemon=True)
        self._flusher.start()

    @property
    def path(self) -> Path:
        """Return the bag folder."""
        return self._path

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    @property
    def message_count(self) -> int:
        """Return the number of messages written so far."""
        return self._count

    def topic_counts(self) -> Dict[str, int]:
        """Return messages written so far per topic."""
        with self._lock:
            return {name: t.count for name, t in self._topics.items()}

    def add_topic(self, name: str, msg_type: str, *,
                  offered_qos_profiles: Sequence[QosProfile] = (),
                  serialization_format: str = 'cdr',
                  definition: Optional[MessageDefinition] = None,
                  type_description_hash: Optional[str] = None) -> None:
        """
        Add a topic (an MCAP channel, with its type's schema).

        Parameters
        ----------
        name
            The absolute topic name.
        msg_type
            The type, e.g. ``sensor_msgs/msg/JointState``.
        offered_qos_profiles
            The publishers' QoS profiles, stored as rosbag2 does.
        serialization_format
            ``cdr``.
        definition
            The schema; by default found among the installed interfaces
            (:func:`~safe_linkage.bag.typedefs.message_definition`), which raises
            :class:`~safe_linkage.core.errors.BagError` when it is not installed.
        type_description_hash
            ``RIHS01_...``; by default the definition's.

        """
        with self._lock:
            self._check_open()
            existing = self._topics.get(name)
            if existing is not None:
                if existing.metadata.type != msg_type:
                    raise BagError(f'{self._path}: topic {name} was added as '
                                   f'{existing.metadata.type}, not {msg_type}')
                return
            if not name.startswith('/'):
                raise BagError(f'{self._path}: topic name {name!r} must be absolute')
            if definition is None:
                definition = message_definition(msg_type)
            schema_id = self._schemas.get(msg_type)
            if schema_id is None:
                schema_id = self._mcap.register_schema(
                    name=msg_type, encoding=definition.encoding,
                    data=definition.text.encode('utf-8'))
                self._schemas[msg_type] = schema_id
            type_hash = (definition.type_hash if type_description_hash is None
                         else type_description_hash)
            metadata = TopicMetadata(name=name, type=msg_type,
                                     serialization_format=serialization_format,
                                     offered_qos_profiles=tuple(offered_qos_profiles),
                                     type_description_hash=type_hash)
            channel_id = self._mcap.register_channel(
                topic=name, message_encoding=serialization_format, schema_id=schema_id,
                metadata={'offered_qos_profiles': qos_profiles_to_yaml(offered_qos_profiles),
                          'topic_type_hash': type_hash})
            self._topics[name] = _Topic(metadata, channel_id)
            self._note_chunk()
            self._write_provisional()

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        """
        Write one serialized message.

        Parameters
        ----------
        topic
            A topic added with :meth:`add_topic`.
        data
            The CDR bytes exactly as received.
        log_time_ns
            Receive time [ns] (since the epoch, or sim time).
        publish_time_ns
            Send time [ns]; defaults to ``log_time_ns``.

        """
        with self._lock:
            self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise BagError(f'{self._path}: topic {topic} was not added before writing')
            log_time = int(log_time_ns)
            if log_time < 0:
                raise BagError(f'{self._path}: log time {log_time} ns on {topic} is negative; '
                               f'valid range: [0, 2^63) ns')
            entry.sequence += 1
            self._mcap.add_message(
                channel_id=entry.channel_id, log_time=log_time, data=bytes(data),
                publish_time=log_time if publish_time_ns is None else int(publish_time_ns),
                sequence=entry.sequence & 0xFFFFFFFF)
            entry.count += 1
            self._count += 1
            if self._start_ns is None or log_time < self._start_ns:
                self._start_ns = log_time
            if self._end_ns is None or log_time > self._end_ns:
                self._end_ns = log_time
            self._note_chunk()

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the operating system."""
        with self._lock:
            if self._closed:
                return
            _finalize_chunk(self._mcap)
            self._stream.flush()
            self._chunk_opened = None

    def close(self) -> BagMetadata:
        """
        Finish the MCAP (summary, indexes, footer) and write the final ``metadata.yaml``.

        Returns
        -------
        BagMetadata
            The final metadata. Calling again returns the same.

        """
        with self._lock:
            if self._closed:
                return self._final  # type: ignore[return-value]
            self._closed = True
            self._stop.set()
        if self._flusher is not threading.current_thread():
            self._flusher.join(timeout=10.0)
        with self._lock:
            final = self._metadata(provisional=False)
            self._write_mcap_metadata(final)
            self._mcap.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
            self._stream.close()
            write_metadata(self._path, final)
            self._final = final
            return final

    def __enter__(self) -> 'BagWriter':
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag."""
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'{self._path}: the bag is closed')

    def _note_chunk(self) -> None:
        now = self._monotonic()
        if self._chunk_opened is None:
            self._chunk_opened = now
        elif now - self._chunk_opened >= self._flush_period:
            self.flush()

    def _flush_loop(self) -> None:
        period = self._flush_period
        while not self._stop.wait(period / 4):
            with self._lock:
                if self._closed:
                    return
                opened = self._chunk_opened
                if opened is not None and self._monotonic() - opened >= period * 0.75:
                    self.flush()

    def _metadata(self, provisional: bool) -> BagMetadata:
        start = self._start_ns if self._start_ns is not None else 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        custom = dict(self._custom)
        if provisional:
            custom[PROVISIONAL_KEY] = 'true'
        topics = tuple(TopicInformation(t.metadata, t.count) for t in self._topics.values())
        return BagMetadata(
            starting_time_ns=start, duration_ns=duration, message_count=self._count,
            topics_with_message_count=topics, relative_file_paths=(self._file_name,),
            files=(FileInformation(self._file_name, start, duration, self._count),),
            custom_data=custom, ros_distro=self._distro)

    def _write_mcap_metadata(self, metadata: BagMetadata) -> None:
        text = yaml.safe_dump(metadata.to_dict(), sort_keys=False)
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': text})

    def _write_provisional(self) -> None:
        self._stream.flush()
        write_metadata(self._path, self._metadata(provisional=True))
