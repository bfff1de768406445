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
MCAP files read record by record from the start, and what a scan of each file finds.

:func:`walk_mcap` yields every complete record (the MCAP library parses each one and checks
chunk CRCs) and says where and why it stopped: a file without summary or footer, or cut
inside its last chunk, still yields every complete chunk. :func:`scan_mcap` gathers a
file's schemas, channels, counts and times into a :class:`FileScan`;
:func:`metadata_from_scans` makes a bag's metadata from the scans of its files, and
:func:`metadata_disagreement` says where a final ``metadata.yaml`` disagrees with them.
"""

from dataclasses import dataclass, field
from io import BytesIO
import os
from pathlib import Path
import struct
from typing import Callable, Dict, Iterator, List, Optional, Sequence, Tuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd,
                          Footer, Header, McapRecord, Message, MessageIndex, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.stream_reader import breakup_chunk
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.metadata import (
    BagMetadata,
    FileInformation,
    qos_profiles_from_yaml,
    TopicInformation,
    TopicMetadata,
)
import yaml

__all__ = ['FileScan', 'MAGIC', 'metadata_disagreement', 'metadata_from_scans', 'scan_mcap',
           'walk_mcap']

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


def metadata_disagreement(stated: BagMetadata, found: BagMetadata) -> Optional[str]:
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
