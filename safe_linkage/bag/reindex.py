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
Finalise a bag a crashed writer left behind, like ``ros2 bag reindex``.

Each storage file that was not finalised is copied, record by record, into a new file with
a summary, chunk and message indexes and a footer, which then replaces it; finally
``metadata.yaml`` is rebuilt from what the files hold. Files that are damaged rather than cut
short are not touched: :class:`~safe_linkage.core.errors.BagError` says which and why.
"""

from dataclasses import dataclass
import os
from pathlib import Path
import re
from typing import Dict, List, Optional, Tuple

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.metadata import (BagMetadata, METADATA_FILENAME, read_metadata,
                                       write_metadata)
from safe_linkage.bag.scan import FileScan, metadata_from_scans, scan_mcap, walk_mcap
import yaml

__all__ = ['ReindexResult', 'reindex']

_INDEX = re.compile(r'_(\d+)\.mcap$')


@dataclass(frozen=True)
class ReindexResult:
    """
    The outcome of :func:`reindex`.

    Parameters
    ----------
    path
        The bag folder.
    metadata
        The metadata written.
    rewritten
        Names of the storage files rewritten with an index.
    warnings
        What was found on the way (bytes cut off, a metadata.yaml that was replaced).

    """

    path: Path
    metadata: BagMetadata
    rewritten: Tuple[str, ...]
    warnings: Tuple[str, ...]


def _storage_files(folder: Path) -> List[Path]:
    files = [p for p in folder.iterdir() if p.suffix == '.mcap' and p.is_file()
             and not p.name.startswith('.')]

    def key(p: Path) -> Tuple[int, str]:
        match = _INDEX.search(p.name)
        return (int(match.group(1)) if match else -1, p.name)

    return sorted(files, key=key)


def _copy(scan: FileScan, target: Path, metadata: BagMetadata) -> None:
    with open(target, 'xb') as stream:
        writer = Writer(stream, compression=CompressionType.NONE, enable_crcs=True)
        schema_ids: Dict[int, int] = {}
        channel_ids: Dict[int, int] = {}
        started = False
        for _, record in walk_mcap(scan.path):
            if isinstance(record, Header):
                writer.start(profile=record.profile, library=record.library)
                started = True
            elif isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                               record.data)
            elif isinstance(record, Channel) and record.id not in channel_ids:
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding,
                    schema_ids.get(record.schema_id, 0), dict(record.metadata))
            elif isinstance(record, Message):
                writer.add_message(channel_ids[record.channel_id], record.log_time,
                                   record.data, record.publish_time, record.sequence)
            elif isinstance(record, Metadata) and record.name != 'rosbag2':
                writer.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name,
                                      record.media_type, record.data)
        if not started:
            raise BagError(f'{scan.path}: no header record; nothing to reindex')
        writer.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
            metadata.to_dict(), sort_keys=False)})
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())


def reindex(path: os.PathLike) -> ReindexResult:
    """
    Rebuild the index of every unfinalised storage file and ``metadata.yaml`` of a bag.

    Parameters
    ----------
    path
        The bag folder.

    Returns
    -------
    ReindexResult
        The metadata written and the files rewritten.

    """
    folder = Path(path)
    if not folder.is_dir():
        raise BagError(f'{folder}: not a bag folder' + (' (reindex takes the folder, not a '
                                                        'file)' if folder.is_file() else ''))
    if not any(folder.iterdir()):
        raise BagError(f'{folder}: empty folder, not a bag')
    files = _storage_files(folder)
    if not files:
        raise BagError(f'{folder}: no .mcap storage file to reindex: not a bag')
    warnings: List[str] = []
    base: Optional[BagMetadata] = None
    if (folder / METADATA_FILENAME).exists():
        try:
            base = read_metadata(folder)
        except BagError as exc:
            warnings.append(f'the old {METADATA_FILENAME} was unreadable and is replaced '
                            f'({exc})')
    scans = [scan_mcap(f) for f in files]
    for scan in scans:
        warnings.extend(scan.warnings)
    metadata = metadata_from_scans(scans, base, warnings)
    rewritten = []
    for scan in scans:
        if scan.finalised:
            continue
        tmp = scan.path.with_name(f'.{scan.path.name}.reindex')
        if tmp.exists():
            tmp.unlink()
        try:
            _copy(scan, tmp, metadata)
            check = scan_mcap(tmp)
            if not check.finalised or check.message_count != scan.message_count:
                raise BagError(f'{scan.path}: the rewritten copy holds {check.message_count} '
                               f'messages, not {scan.message_count}; the file is left as it '
                               f'was')
        except BaseException:
            if tmp.exists():
                tmp.unlink()
            raise
        os.replace(tmp, scan.path)
        rewritten.append(scan.path.name)
    write_metadata(folder, metadata)
    return ReindexResult(path=folder, metadata=metadata, rewritten=tuple(rewritten),
                         warnings=tuple(warnings))
