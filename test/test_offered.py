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
``topics.OFFERED``, what the recorder subscribes with before publishers exist, is the truth.

Every topic the recorder records by default is in it, and for every publisher the suite's
nodes make (built here on a context of the test's own) the type and the QoS the recorder
would match to it (reliability, durability) are the ones ``OFFERED`` states: a recorder
that subscribed early with another QoS would miss, or fail to match, the suite's topics.
"""

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.parameter import Parameter  # noqa: E402, I100
from safe_linkage.names import RECORDED_TOPICS  # noqa: E402
from safe_linkage.nodes import topics  # noqa: E402

pytestmark = pytest.mark.e2e


def type_name(msg_type):
    module = msg_type.__module__.split('.')
    return f'{module[0]}/{module[1]}/{msg_type.__name__}'


def test_every_recorded_topic_is_stated():
    assert set(topics.OFFERED) == set(RECORDED_TOPICS)


def test_the_suites_publishers_offer_what_is_stated():
    pytest.importorskip('tf2_msgs.msg', reason='without tf2_msgs arm_sim has no /tf')
    from safe_linkage.nodes.arm_sim import ArmSim
    from safe_linkage.nodes.impact_monitor import ImpactMonitor
    from safe_linkage.nodes.preload_controller import PreloadController

    context = rclpy.context.Context()
    rclpy.init(context=context)
    nodes = []
    try:
        nodes = [ArmSim(context=context), ImpactMonitor(context=context),
                 PreloadController(context=context,
                                   parameter_overrides=[Parameter('use_sim_time', value=True)])]
        stated = {nodes[0].resolve_topic_name(name): offer
                  for name, offer in topics.OFFERED.items()}
        checked = set()
        for node in nodes:
            for pub in node.publishers:
                name = pub.topic_name
                if name == '/rosout':
                    continue   # rcl's own; its QoS is rcl's, stated as rcl documents it
                assert name in stated, f'{node.get_name()} publishes {name}, not in OFFERED'
                msg_type, qos = stated[name]
                assert type_name(pub.msg_type) == msg_type, name
                assert (pub.qos_profile.reliability, pub.qos_profile.durability) == \
                    (qos.reliability, qos.durability), name
                checked.add(name)
        # Every suite topic has its publisher among these nodes (the rest are ROS's own).
        assert set(stated) - checked == {'/rosout'}
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
