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
Graph change events (``safe_linkage.nodes.graph_events``) on a real, isolated graph.

The fallback poll is set to an hour, so a callback that comes is an event, not a poll. A
publisher made by another participant (a context of its own, as another process would be)
must bring a callback, in the executor of the watching node, at which the graph already
lists the new topic.
"""

import threading

import pytest

rclpy = pytest.importorskip('rclpy')
from safe_linkage.nodes.graph_events import GraphEvents  # noqa: E402, I100
from std_msgs.msg import Float64  # noqa: E402

pytestmark = pytest.mark.e2e
TOPIC = '/graph_events_check'


@pytest.mark.parametrize('executor_kind', ['events', 'single_threaded'])
def test_a_new_publisher_elsewhere_is_an_event(graph, executor_kind):
    node = graph.node
    executor = graph.executor
    if executor_kind == 'single_threaded':
        executor = rclpy.executors.SingleThreadedExecutor(context=graph.context)
        graph.executor.remove_node(node)
        executor.add_node(node)
    seen = []
    spinner = threading.get_ident()

    def changed():
        seen.append((threading.get_ident() == spinner,
                     TOPIC in dict(node.get_topic_names_and_types())))

    events = GraphEvents(node, changed, fallback_period=3600.0)
    other_context = rclpy.context.Context()
    rclpy.init(context=other_context)
    other = rclpy.create_node('graph_events_other', context=other_context)
    try:
        assert events.available
        # Quiet first: the events of this node's own start (its entities) pass.
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
        seen.clear()
        other.create_publisher(Float64, TOPIC, 10)

        def spin_until(predicate, timeout=30.0):
            import time
            deadline = time.monotonic() + timeout
            while not predicate() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            return predicate()

        assert spin_until(lambda: any(listed for _, listed in seen)), seen
        # Every call came in the spinning thread, none from the waiting one.
        assert all(in_executor for in_executor, _ in seen), seen
    finally:
        events.close()
        other.destroy_node()
        rclpy.try_shutdown(context=other_context)
        if executor_kind == 'single_threaded':
            executor.shutdown()
    # Closed: no more calls, whatever changes.
    count = len(seen)
    third = rclpy.create_node('graph_events_third', context=graph.context)
    third.create_publisher(Float64, TOPIC + '_after', 10)
    for _ in range(10):
        graph.executor.spin_once(timeout_sec=0.05)
    third.destroy_node()
    assert len(seen) == count
