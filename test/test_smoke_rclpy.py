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

import json
import os
import subprocess
import sys
import time

import pytest
import rclpy
from std_msgs.msg import String

pytestmark = pytest.mark.e2e


CHILD = """
import json, os, rclpy
context = rclpy.context.Context()
rclpy.init(context=context)
print(json.dumps({'domain': context.get_domain_id(),
                  'range': os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'),
                  'check_fields': os.environ.get('ROS_PYTHON_CHECK_FIELDS')}))
rclpy.try_shutdown(context=context)
"""


def test_rclpy_here_and_in_a_child_process_is_on_the_sessions_own_domain():
    # What rclpy itself took (rcl reads ROS_DOMAIN_ID at init), in this process and in a
    # process started the way the tests start nodes (inheriting the environment): the
    # session's domain, not the default 0 that every other ROS program on the machine uses.
    want = int(os.environ['SAFE_LINKAGE_TEST_DOMAIN'])
    assert 1 <= want <= 232 and want != 0
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        assert context.get_domain_id() == want
    finally:
        rclpy.try_shutdown(context=context)
    done = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    child = json.loads(done.stdout.strip().splitlines()[-1])
    # rclpy has no call that reads the discovery range back; rcl takes it from the
    # environment at init, which the child has as the tests' node processes do.
    assert child == {'domain': want, 'range': 'LOCALHOST', 'check_fields': '1'}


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
