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

"""A real rclpy node on the test session's own isolated domain publishes and receives."""

import os
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from std_msgs.msg import String  # noqa: E402

pytestmark = pytest.mark.e2e


def test_isolation_is_set_before_rclpy_starts():
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 1 <= int(os.environ['ROS_DOMAIN_ID']) <= 100
    assert os.environ['ROS_PYTHON_CHECK_FIELDS'] == '1'


def test_node_publishes_and_receives_a_message():
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('smoke', context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        received = []
        node.create_subscription(String, 'smoke_chatter', lambda m: received.append(m.data), 10)
        publisher = node.create_publisher(String, 'smoke_chatter', 10)
        deadline = time.monotonic() + 20.0
        while not received and time.monotonic() < deadline:
            publisher.publish(String(data='hello from the isolated domain'))
            executor.spin_once(timeout_sec=0.05)
        assert received and received[0] == 'hello from the isolated domain'
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_check_fields_rejects_a_wrong_field_type():
    with pytest.raises((AssertionError, TypeError)):
        String(data=42)
