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
``tf2_msgs`` as ``scripts/bootstrap`` builds it from ``interfaces/tf2_msgs``: ROS 2 Jazzy's type.

RViz, ``tf2_echo`` and foxglove_bridge on another machine take ``/tf`` only when the type
hash of ``tf2_msgs/msg/TFMessage`` is Jazzy's own, :data:`JAZZY_TF_MESSAGE`, the figure a
Jazzy install gives (``ros2 interface show`` / the type description of its tf2_msgs). It is
checked three ways: in the type description the build generated
(``share/tf2_msgs/msg/TFMessage.json`` beside the imported module), in the hash rclpy
announces for a publisher on the graph, and, with no build at all, computed by the
``rosbags`` library from the definitions the repository keeps.
"""

import importlib
import json
from pathlib import Path

import pytest
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from support import ROOT

JAZZY_TF_MESSAGE = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
"""The type hash of tf2_msgs/msg/TFMessage in ROS 2 Jazzy."""

DEPENDENCIES = ('builtin_interfaces/msg/Time', 'std_msgs/msg/Header', 'geometry_msgs/msg/Vector3',
                'geometry_msgs/msg/Quaternion', 'geometry_msgs/msg/Transform',
                'geometry_msgs/msg/TransformStamped')
SOURCE = ROOT / 'interfaces' / 'tf2_msgs'
NOT_BUILT = ('tf2_msgs is not installed: scripts/bootstrap builds it where cc, c++ and cmake '
             'are present (apt-get install build-essential cmake)')


def installed_description(type_name: str) -> Path:
    """Return the generated type description of ``pkg/msg/Type`` beside its Python module."""
    package, _, name = type_name.partition('/msg/')
    module = importlib.import_module(f'{package}.msg')
    # <prefix>/lib/python3.X/site-packages/<package>/msg/__init__.py
    prefix = Path(module.__file__).resolve().parents[5]
    return prefix / 'share' / package / 'msg' / f'{name}.json'


def test_the_generated_type_description_has_jazzys_hash():
    pytest.importorskip('tf2_msgs.msg', reason=NOT_BUILT)
    path = installed_description('tf2_msgs/msg/TFMessage')
    description = json.loads(path.read_text(encoding='utf-8'))
    hashes = {h['type_name']: h['hash_string'] for h in description['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == JAZZY_TF_MESSAGE, path
    # The description is of the standard type: one field, a sequence of TransformStamped.
    root = description['type_description_msg']['type_description']
    assert [(f['name'], f['type']['nested_type_name']) for f in root['fields']] == \
        [('transforms', 'geometry_msgs/msg/TransformStamped')]


@pytest.mark.e2e
def test_a_publisher_announces_jazzys_hash(graph):
    tf2 = pytest.importorskip('tf2_msgs.msg', reason=NOT_BUILT)
    graph.node.create_publisher(tf2.TFMessage, '/tf2_msgs_hash_check', 1)
    (info,) = graph.node.get_publishers_info_by_topic('/tf2_msgs_hash_check')
    assert info.topic_type == 'tf2_msgs/msg/TFMessage'
    assert str(info.topic_type_hash) == JAZZY_TF_MESSAGE


def test_the_kept_definitions_hash_to_jazzys_without_a_build():
    # The repository's own TFMessage.msg in a store of its own, with only its dependencies
    # taken from rosbags' Jazzy store.
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    store = get_typestore(Stores.EMPTY)
    store.register({name: jazzy.fielddefs[name] for name in DEPENDENCIES})
    store.register(get_types_from_msg(
        (SOURCE / 'msg' / 'TFMessage.msg').read_text(encoding='utf-8'), 'tf2_msgs/msg/TFMessage'))
    assert store.hash_rihs01('tf2_msgs/msg/TFMessage') == JAZZY_TF_MESSAGE


def test_the_package_says_where_it_comes_from():
    text = (SOURCE / 'SOURCE.md').read_text(encoding='utf-8')
    assert 'ros2/geometry2' in text and '646342c6164e837d69460e3d28e7a025396544f6' in text
    assert (SOURCE / 'LICENSE').read_text(encoding='utf-8').startswith('BSD 3-Clause License')
