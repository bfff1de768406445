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

Every file is read record by record from the start (the MCAP library parses each record
and checks chunk CRCs), so a file without summary or footer, or cut inside its last chunk,
yields every complete chunk; what could not be read is named in :attr:`BagReader.warnings`.
A file that is damaged rather than merely cut short (bad magic, a chunk failing its CRC,
a record that does not parse, a finalised file that ends early), an empty folder, a folder
that is not a bag, or a final ``metadata.yaml`` that disagrees with the files raise
:class:`~safe_linkage.core.errors.BagError` with one line naming the path and the fault.

Messages are decoded with ``mcap-ros2-support`` from the schemas stored in the file, so no
ROS installation is needed.
"""

from dataclasses import dataclass, field
from io import BytesIO
import os
from pathlib import Path
import struct
from typing import (Any, Callable, Dict, Iterable, Iterator, List, NamedTuple, Optional,
                    Sequence, Set, Tuple)

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd,
                          Footer, Header, McapRecord, Message, MessageIndex, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.stream_reader import breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from safe_linkage.bag.metadata import (
    BagMetadata,
    FileInformation,
    METADATA_FILENAME,
    qos_profiles_from_yaml,
    read_metadata,
    TopicInformation,
    TopicMetadata,
)
from safe_linkage.core.errors import BagError
import yaml

__all__ = ['BagMessage', 'BagReader', 'FileScan', 'MAGIC', 'metadata_from_scans', 'open_bag',
           'scan_mcap', 'walk_mcap']

MAGIC = b'\x89MCAP0\r\n'
_PARSERS: Dict[int, Callable[[ReadDataStream, int], McapRecord]] = {
    Opcode.ATTACHMENT: lambda s, n: Attachment.read(s),
    Opcode.ATTACHMENT_INDEX: lambda s, n: AttachmentIndex.read(s),
    Opcode.CHANNEL: lambda s, n: Channel.read(s),
    Opcode.CHUNK: lambda s, n: Chunk.read(s),
    Opcode.CHUNK_INDEX: lambda s, n: ChunkIndex.read(s),
    Opcode.DATA_END: lambda s, n: DataEnd.read(s),
    Opcode.FOOTER: lambda s, n: Footer.read(s),
    Opcode.HEADER: lambda s, n: Header.read(s),
    Opcode.MESSAGE: lambda s, n: Message.read(s, n),
    Opcode.MESSAGE_INDEX: lambda s, n: MessageIndex.read(s),
    Opcode.METADATA: lambda s, n: Metadata.read(s),
    Opcode.METADATA_INDEX: lambda s, n: MetadataIndex.read(s),
    Opcode.SCHEMA: lambda s, n: Schema.read(s),
    Opcode.STATISTICS: lambda s, n: Statistics.read(s),
    Opcode.SUMMARY_OFFSET: lambda s, n: SummaryOffset.read(s),
}


class BagMessage(NamedTuple):
    """One recorded message: raw CDR bytes with its topic, type and times [ns]."""

    topic: str
    msg_type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class _WalkState:
    """Where a walk through a file stopped and why."""

    size: int = 0
    ends_with_magic: bool = False
    finalised: bool = False
    good_end: int = 0
    problem: Optional[str] = None
    kind: str = ''  # 'cut' (ends early) or 'damaged'


def walk_mcap(path: os.PathLike, state: Optional[_WalkState] = None
              ) -> Iterator[Tuple[int, McapRecord]]:
    """
    Yield ``(offset, record)`` for every readable record of an MCAP file, chunks opened.

    Stops, without raising, at the first record that cannot be read; ``state`` then says
    where and why. Raises :class:`BagError` only when the file is not MCAP at all.

    Parameters
    ----------
    path
        The ``.mcap`` file.
    state
        Filled in with the outcome.

    Returns
    -------
    Iterator
        ``(offset of the enclosing top-level record, record)`` pairs.

    """
    st = state if state is not None else _WalkState()
    path = Path(path)
    try:
        stream = open(path, 'rb')
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror})') from None
    with stream:
        st.size = os.fstat(stream.fileno()).st_size
        if st.size >= 2 * len(MAGIC):
            stream.seek(st.size - len(MAGIC))
            st.ends_with_magic = stream.read(len(MAGIC)) == MAGIC
            stream.seek(0)
        if stream.read(len(MAGIC)) != MAGIC:
            raise BagError(f'{path}: not an MCAP file (no MCAP magic at the start)')
        offset = len(MAGIC)
        st.good_end = offset
        while True:
            head = stream.read(9)
            if not head:
                st.problem, st.kind = 'the file ends without summary or footer', 'cut'
                return
            if len(head) < 9:
                st.problem, st.kind = (f'incomplete record header at byte {offset}', 'cut')
                return
            opcode, length = struct.unpack('<BQ', head)
            if length > st.size - offset - 9:
                st.problem, st.kind = (f'record at byte {offset} needs {length} bytes, only '
                                       f'{st.size - offset - 9} remain', 'cut')
                return
            body = stream.read(length)
            try:
                records = _parse(opcode, body)
            except (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError,
                    RuntimeError) as exc:
                name = _opcode_name(opcode)
                st.problem, st.kind = (f'{name} record at byte {offset} is damaged '
                                       f'({" ".join(str(exc).split()) or type(exc).__name__})',
                                       'damaged')
                return
            footer = False
            for record in records:
                yield offset, record
                footer = footer or isinstance(record, Footer)
            offset += 9 + length
            st.good_end = offset
            if footer:
                if stream.read(len(MAGIC)) == MAGIC and offset + len(MAGIC) == st.size:
                    st.finalised = True
                    st.good_end = st.size
                else:
                    st.problem, st.kind = ('the footer is not followed by the closing magic',
                                           'damaged')
                return


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f'opcode 0x{opcode:02x}'


def _parse(opcode: int, body: bytes) -> List[McapRecord]:
    parser = _PARSERS.get(opcode)
    if parser is None:
        return []  # MCAP allows unknown records; readers skip them
    record = parser(ReadDataStream(BytesIO(body)), len(body))
    if isinstance(record, Chunk):
        # The one private call: breakup_chunk is not in mcap.stream_reader's __all__
        # (mcap 1.6). The public readers (StreamReader, make_reader) open chunks only while
        # reading a whole stream from its magic on, and raise at the first cut or damaged
        # record without saying where each record starts; this walk needs those offsets to
        # keep every complete record of a crashed bag and to say where it stopped.
        # mcap's own readers open their chunks with this function.
        return list(breakup_chunk(record, validate_crc=True))
    return [record]


@dataclass(frozen=True)
class FileScan:
    """
    What one MCAP file holds, found by reading it through.

    ``counts`` maps channel ids to message counts; times are log times [ns].
    """

    path: Path
    size: int
    profile: str
    library: str
    schemas: Dict[int, Schema]
    channels: Dict[int, Channel]
    counts: Dict[int, int]
    message_count: int
    start_ns: Optional[int]
    end_ns: Optional[int]
    finalised: bool
    rosbag2_metadata: Optional[str]
    warnings: Tuple[str, ...] = field(default=())


def scan_mcap(path: os.PathLike) -> FileScan:
    """
    Read an MCAP file through and summarise it.

    Parameters
    ----------
    path
        The ``.mcap`` file.

    Returns
    -------
    FileScan
        Schemas, channels, counts and time range of every readable message; ``warnings``
        says what a crash left unreadable.

    """
    path = Path(path)
    state = _WalkState()
    schemas: Dict[int, Schema] = {}
    channels: Dict[int, Channel] = {}
    counts: Dict[int, int] = {}
    header: Optional[Header] = None
    start = end = None
    total = 0
    rosbag2_meta = None
    for _, record in walk_mcap(path, state):
        if header is None:
            if not isinstance(record, Header):
                raise BagError(f'{path}: damaged MCAP: the first record is not a header')
            header = record
            continue
        if isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            total += 1
            start = record.log_time if start is None else min(start, record.log_time)
            end = record.log_time if end is None else max(end, record.log_time)
        elif isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            channels.setdefault(record.id, record)
        elif isinstance(record, Metadata) and record.name == 'rosbag2':
            rosbag2_meta = record.metadata.get('serialized_metadata', rosbag2_meta)
    if header is None:
        raise BagError(f'{path}: truncated MCAP: {state.problem or "no header record"}')
    warnings: List[str] = []
    if state.problem:
        if state.kind == 'damaged' or state.ends_with_magic:
            raise BagError(f'{path}: damaged MCAP: {state.problem}')
        skipped = state.size - state.good_end
        warnings.append(f'{path.name}: not finalised ({state.problem}); read {total} messages'
                        + (f', skipped the last {skipped} bytes (an incomplete record)'
                           if skipped else ''))
    for channel_id in counts:
        if channel_id not in channels:
            raise BagError(f'{path}: damaged MCAP: messages on channel {channel_id}, which '
                           f'is never defined')
    return FileScan(path=path, size=state.size, profile=header.profile,
                    library=header.library, schemas=schemas, channels=channels, counts=counts,
                    message_count=total, start_ns=start, end_ns=end,
                    finalised=state.finalised, rosbag2_metadata=rosbag2_meta,
                    warnings=tuple(warnings))


def _distro_from(serialized: Optional[str]) -> str:
    if not serialized:
        return ''
    try:
        data = yaml.safe_load(serialized)
        return str(data.get('ros_distro') or '') if isinstance(data, dict) else ''
    except yaml.YAMLError:
        return ''


def _topics_of(scan: FileScan, warnings: List[str]) -> List[TopicInformation]:
    topics = []
    for channel_id, channel in scan.channels.items():
        schema = scan.schemas.get(channel.schema_id)
        try:
            qos = qos_profiles_from_yaml(channel.metadata.get('offered_qos_profiles', ''))
        except BagError as exc:
            warnings.append(f'{scan.path.name}: {channel.topic}: {exc}')
            qos = ()
        topics.append(TopicInformation(
            TopicMetadata(name=channel.topic, type=schema.name if schema else '',
                          serialization_format=channel.message_encoding,
                          offered_qos_profiles=qos,
                          type_description_hash=channel.metadata.get('topic_type_hash', '')),
            scan.counts.get(channel_id, 0)))
    return topics


def metadata_from_scans(scans: Sequence[FileScan], base: Optional[BagMetadata] = None,
                        warnings: Optional[List[str]] = None) -> BagMetadata:
    """
    Build the metadata of a bag from what its files hold, as ``ros2 bag reindex`` does.

    Parameters
    ----------
    scans
        One scan per storage file, in order.
    base
        Metadata to take ``custom_data``, ``ros_distro`` and topics without messages from.
    warnings
        Collects problems met on the way.

    Returns
    -------
    BagMetadata
        Final metadata (without the provisional marker).

    """
    sink: List[str] = warnings if warnings is not None else []
    topics: Dict[str, TopicInformation] = {}
    files = []
    starts = [s.start_ns for s in scans if s.start_ns is not None]
    ends = [s.end_ns for s in scans if s.end_ns is not None]
    for scan in scans:
        for info in _topics_of(scan, sink):
            name = info.topic_metadata.name
            if name in topics:
                info = TopicInformation(topics[name].topic_metadata,
                                        topics[name].message_count + info.message_count)
            topics[name] = info
        start = scan.start_ns or 0
        files.append(FileInformation(scan.path.name, start,
                                     (scan.end_ns - start) if scan.end_ns is not None else 0,
                                     scan.message_count))
    distro = ''
    custom: Dict[str, str] = {}
    if base is not None:
        # Topics created before a crash whose channel never reached the file.
        for info in base.topics_with_message_count:
            if info.topic_metadata.name not in topics:
                topics[info.topic_metadata.name] = TopicInformation(info.topic_metadata, 0)
        distro = base.ros_distro
        custom = dict(base.finalised().custom_data)
    for scan in scans:
        distro = distro or _distro_from(scan.rosbag2_metadata)
    start = min(starts) if starts else 0
    return BagMetadata(
        starting_time_ns=start, duration_ns=(max(ends) - start) if ends else 0,
        message_count=sum(s.message_count for s in scans),
        topics_with_message_count=tuple(topics.values()),
        relative_file_paths=tuple(s.path.name for s in scans), files=tuple(files),
        custom_data=custom, ros_distro=distro)


def _disagreement(stated: BagMetadata, found: BagMetadata) -> Optional[str]:
    if stated.message_count != found.message_count:
        return (f'it counts {stated.message_count} messages, the files hold '
                f'{found.message_count}')
    stated_topics = {t.topic_metadata.name: t for t in stated.topics_with_message_count}
    found_topics = {t.topic_metadata.name: t for t in found.topics_with_message_count}
    for name, info in stated_topics.items():
        other = found_topics.get(name)
        if other is None:
            if info.message_count:
                return f'it lists topic {name}, which the files do not hold'
            continue
        if info.topic_metadata.type != other.topic_metadata.type:
            return (f'it gives {name} the type {info.topic_metadata.type}, the files '
                    f'{other.topic_metadata.type}')
        if info.message_count != other.message_count:
            return (f'it counts {info.message_count} messages on {name}, the files hold '
                    f'{other.message_count}')
    for name, info in found_topics.items():
        if name not in stated_topics and info.message_count:
            return f'it does not list topic {name}, which the files hold'
    if stated.message_count and stated.starting_time_ns != found.starting_time_ns:
        return (f'its starting time {stated.starting_time_ns} ns differs from those of the files '
                f'{found.starting_time_ns} ns')
    return None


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
            problem = _disagreement(stated, found)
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
