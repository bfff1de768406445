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
Read a rosbag2 MCAP bag folder (or a bare ``.mcap`` file), including one left by a crash.

Every file is read record by record from the start (:mod:`~safe_linkage.bag.scan`: the
MCAP library parses each record and checks chunk CRCs), so a file without summary or
footer, or cut inside its last chunk, yields every complete chunk; what could not be read
is named in :attr:`BagReader.warnings`.
A file that is damaged rather than merely cut short (bad magic, a chunk failing its CRC,
a record that does not parse, a finalised file that ends early), an empty folder, a folder
that is not a bag, or a final ``metadata.yaml`` that disagrees with the files raise
:class:`~safe_linkage.core.errors.BagError` with one line naming the path and the fault.

Messages are decoded with ``mcap-ros2-support`` from the schemas stored in the file, so no
ROS installation is needed.
"""

import os
from pathlib import Path
import struct
from typing import (Any, Callable, Dict, Iterable, Iterator, List, NamedTuple, Optional, Set,
                    Tuple)

from mcap.exceptions import McapError
from mcap.records import Message, Schema
from mcap_ros2.decoder import DecoderFactory
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.metadata import (BagMetadata, METADATA_FILENAME, read_metadata,
                                       TopicInformation)
from safe_linkage.bag.scan import (FileScan, metadata_disagreement, metadata_from_scans,
                                   scan_mcap, walk_mcap)

__all__ = ['BagMessage', 'BagReader', 'open_bag']


class BagMessage(NamedTuple):
    """One recorded message: raw CDR bytes with its topic, type and times [ns]."""

    topic: str
    msg_type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class BagReader:
    """
    A rosbag2 MCAP bag, read through once on opening.

    Parameters
    ----------
    path
        The bag folder, or a single ``.mcap`` file.

    """

    def __init__(self, path: os.PathLike) -> None:
        self._path = Path(path)
        self._warnings: List[str] = []
        self._stated: Optional[BagMetadata] = None
        files = self._storage_files()
        self._scans = [scan_mcap(f) for f in files]
        for scan in self._scans:
            self._warnings.extend(scan.warnings)
        found = metadata_from_scans(self._scans, self._stated, self._warnings)
        stated = self._stated
        if stated is not None and not stated.provisional:
            problem = metadata_disagreement(stated, found)
            if problem:
                raise BagError(f'{self._path}: {METADATA_FILENAME} disagrees with the files: '
                               f'{problem} (`safe-linkage bag reindex` rebuilds it)')
            if any(not s.finalised for s in self._scans):
                # A finalised metadata.yaml beside a file cut short: not from a crash.
                raise BagError(f'{self._path}: {METADATA_FILENAME} is final but the '
                               f'storage file was not finalised: damaged bag')
            self._metadata = stated
        else:
            if stated is not None:
                self._warnings.insert(0, f'{self._path.name}: the bag was not finalised (the '
                                         f'recorder did not close it); counts come from the '
                                         f'files')
            self._metadata = found
        self._schemas_by_type: Dict[str, Schema] = {}
        for scan in self._scans:
            for schema in scan.schemas.values():
                self._schemas_by_type.setdefault(schema.name, schema)
        self._decoders: Dict[str, Callable[[bytes], Any]] = {}
        self._factory = DecoderFactory()

    def _storage_files(self) -> List[Path]:
        path = self._path
        if path.is_file():
            if path.name == METADATA_FILENAME:
                self._path = path = path.parent
            else:
                return [path]
        if not path.is_dir():
            raise BagError(f'{path}: no such bag folder or file')
        entries = sorted(p for p in path.iterdir() if not p.name.startswith('.'))
        if not entries:
            raise BagError(f'{path}: empty folder, not a bag')
        if (path / METADATA_FILENAME).is_file():
            stated = read_metadata(path)
            if stated.storage_identifier != 'mcap':
                raise BagError(f'{path}: storage {stated.storage_identifier!r} is not '
                               f'supported (only mcap)')
            if stated.compression_format:
                raise BagError(f'{path}: file compression {stated.compression_format!r} is '
                               f'not supported')
            self._stated = stated
            files = [path / rel for rel in stated.relative_file_paths]
            for file in files:
                if not file.is_file():
                    raise BagError(f'{path}: {METADATA_FILENAME} lists {file.name}, which '
                                   f'is missing')
            if not files:
                raise BagError(f'{path}: {METADATA_FILENAME} lists no storage file')
            return files
        files = [p for p in entries if p.suffix == '.mcap' and p.is_file()]
        if not files:
            raise BagError(f'{path}: no {METADATA_FILENAME} and no .mcap file: not a bag')
        self._warnings.append(f'{path.name}: no {METADATA_FILENAME} (the recorder was '
                              f'stopped before writing it); counts come from the files')
        return files

    @property
    def path(self) -> Path:
        """Return the bag folder (or the file, for a bare ``.mcap``)."""
        return self._path

    @property
    def metadata(self) -> BagMetadata:
        """Return the metadata: ``metadata.yaml`` when final and consistent, else rebuilt."""
        return self._metadata

    @property
    def warnings(self) -> Tuple[str, ...]:
        """Return what was unusual or skipped: not finalised, no metadata, bytes cut off."""
        return tuple(self._warnings)

    @property
    def finalised(self) -> bool:
        """Whether every file was closed properly and ``metadata.yaml`` is final."""
        if not all(s.finalised for s in self._scans):
            return False
        if self._path.is_file():
            return True
        return self._stated is not None and not self._stated.provisional

    @property
    def files(self) -> Tuple[Path, ...]:
        """Return the storage files."""
        return tuple(s.path for s in self._scans)

    @property
    def scans(self) -> Tuple[FileScan, ...]:
        """Return what each storage file holds."""
        return tuple(self._scans)

    @property
    def topics(self) -> Dict[str, TopicInformation]:
        """Return the topics by name, with type, QoS and count."""
        return {t.topic_metadata.name: t for t in self._metadata.topics_with_message_count}

    @property
    def message_count(self) -> int:
        """Return the number of messages in the bag."""
        return self._metadata.message_count

    @property
    def start_time_ns(self) -> int:
        """Return the first log time [ns]."""
        return self._metadata.starting_time_ns

    @property
    def end_time_ns(self) -> int:
        """Return the last log time [ns]."""
        return self._metadata.starting_time_ns + self._metadata.duration_ns

    @property
    def size_bytes(self) -> int:
        """Return the size [bytes] of the files in the bag folder, as ``ros2 bag info`` does."""
        if self._path.is_file():
            return self._path.stat().st_size
        return sum(p.stat().st_size for p in self._path.rglob('*') if p.is_file())

    def messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
        """
        Yield the messages in file order (the order they were written).

        Parameters
        ----------
        topics
            Only these topics (default: all).

        Returns
        -------
        Iterator
            :class:`BagMessage` tuples.

        """
        wanted: Optional[Set[str]] = set(topics) if topics is not None else None
        if wanted is not None:
            unknown = wanted - set(self.topics)
            if unknown:
                raise BagError(f'{self._path}: no topic {", ".join(sorted(unknown))} in the '
                               f'bag (topics: {", ".join(sorted(self.topics)) or "none"})')
        for scan in self._scans:
            channels: Dict[int, Tuple[str, str]] = {}
            for _, record in walk_mcap(scan.path):
                if isinstance(record, Message):
                    info = channels.get(record.channel_id)
                    if info is None:
                        channel = scan.channels[record.channel_id]
                        schema = scan.schemas.get(channel.schema_id)
                        info = (channel.topic, schema.name if schema else '')
                        channels[record.channel_id] = info
                    if wanted is None or info[0] in wanted:
                        yield BagMessage(info[0], info[1], record.log_time,
                                         record.publish_time, record.data)

    def decode(self, message: BagMessage) -> Any:
        """
        Decode a message with the schema stored in the bag.

        Parameters
        ----------
        message
            A message from :meth:`messages`.

        Returns
        -------
        object
            An object with the message's fields as attributes.

        """
        decoder = self._decoders.get(message.msg_type)
        if decoder is None:
            schema = self._schemas_by_type.get(message.msg_type)
            try:
                decoder = self._factory.decoder_for('cdr', schema)
            except (McapError, ValueError, KeyError, IndexError) as exc:
                raise BagError(f'{self._path}: cannot build a decoder for '
                               f'{message.msg_type} from its schema ({exc})') from None
            if decoder is None:
                raise BagError(f'{self._path}: {message.msg_type} has no ros2msg schema in '
                               f'the bag; it cannot be decoded')
            self._decoders[message.msg_type] = decoder
        try:
            return decoder(message.data)
        except (ValueError, IndexError, struct.error, UnicodeDecodeError) as exc:
            raise BagError(f'{self._path}: message on {message.topic} at '
                           f'{message.log_time_ns} ns does not decode as {message.msg_type} '
                           f'({exc})') from None

    def decoded(self, topics: Optional[Iterable[str]] = None
                ) -> Iterator[Tuple[BagMessage, Any]]:
        """Yield ``(message, decoded)`` pairs; see :meth:`messages` and :meth:`decode`."""
        for message in self.messages(topics):
            yield message, self.decode(message)


def open_bag(path: os.PathLike) -> BagReader:
    """
    Open a bag folder or ``.mcap`` file for reading.

    Parameters
    ----------
    path
        The bag.

    Returns
    -------
    BagReader
        The opened bag; check :attr:`BagReader.warnings`.

    """
    return BagReader(path)
