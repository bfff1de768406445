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
rosbag2 bags (MCAP storage, ``metadata.yaml`` version 9) without ROS.

Modules:

- ``writer``: :class:`BagWriter`, raw CDR bytes into a bag folder as Jazzy's rosbag2 lays
  it out, crash-safe.
- ``reader``: :func:`open_bag` / :class:`BagReader`, topics, counts, QoS, messages and
  their decoding, also from a bag a crash left.
- ``reindex``: :func:`reindex`, finalise such a bag.
- ``scan``: MCAP files walked record by record, and what a scan of each finds.
- ``info``: :func:`format_info`, the ``ros2 bag info`` text.
- ``metadata``: the ``metadata.yaml`` dataclasses.
- ``errors``: :class:`BagError`, a bag that cannot be written or read.
- ``typedefs``: message definitions and type hashes of installed interfaces.
- ``play``: the schedule of a bag played back (``nodes/bag_player`` publishes it).

rosbag2 I/O only: what is done with a bag's contents (its impacts, their figures, plots, the
view) is :mod:`safe_linkage.analysis`.

Nothing here imports rclpy.
"""

from safe_linkage.bag.errors import BagError
from safe_linkage.bag.info import format_info
from safe_linkage.bag.metadata import (
    BagMetadata,
    FileInformation,
    QosProfile,
    read_metadata,
    TopicInformation,
    TopicMetadata,
    write_metadata,
)
from safe_linkage.bag.reader import BagMessage, BagReader, open_bag
from safe_linkage.bag.reindex import reindex, ReindexResult
from safe_linkage.bag.typedefs import message_definition, MessageDefinition, type_description_hash
from safe_linkage.bag.writer import BagWriter

__all__ = [
    'BagError',
    'BagMessage',
    'BagMetadata',
    'BagReader',
    'BagWriter',
    'FileInformation',
    'MessageDefinition',
    'QosProfile',
    'ReindexResult',
    'TopicInformation',
    'TopicMetadata',
    'format_info',
    'message_definition',
    'open_bag',
    'read_metadata',
    'reindex',
    'type_description_hash',
    'write_metadata',
]
