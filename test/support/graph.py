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
Support for tests on a real, isolated rclpy graph.

A context, node and executor of the test's own (:class:`Graph`) beside the node processes
under test (:class:`~support.process.NodeProcess`); :mod:`support.streams` checks what its
subscribers received. The domain id and localhost-only discovery come from conftest.py.
"""

import time

from rcl_interfaces.srv import GetParameters, SetParameters
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter, parameter_value_to_python

from .process import TIMEOUT

__all__ = ['Graph', 'RESEND', 'TIMEOUT']

# [s] without an answer before a request that may be applied twice is sent again
RESEND = 5.0


class Graph:
    """
    A context, a node and an executor of the test's own.

    The executor is rclpy's C++ events executor: the suite's measurement topics carry
    thousands of samples a second (tens of thousands in contact), more than rclpy's Python
    executors take on a slow machine, and a test subscriber that falls behind by more than
    its queue depth loses samples. Predicates are checked every ``step`` seconds of
    spinning, not after every message, so a predicate over a long list costs nothing per
    sample.
    """

    def __init__(self, name):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients = {}

    def spin_until(self, predicate, timeout=TIMEOUT, step=0.02):
        """Spin until ``predicate()`` is true or ``timeout`` [s] passes; return it."""
        deadline = time.monotonic() + timeout
        while True:
            if predicate():
                return True
            now = time.monotonic()
            if now >= deadline:
                return False
            slice_end = min(now + step, deadline)
            while now < slice_end:
                self.executor.spin_once(timeout_sec=slice_end - now)
                now = time.monotonic()

    def spin_for(self, seconds):
        """Spin for ``seconds`` of wall time."""
        self.spin_until(lambda: False, timeout=seconds)

    def collect(self, msg_type, topic, qos, convert=lambda m: m):
        """Subscribe and return the list the messages (converted) are appended to."""
        out = []
        self.node.create_subscription(msg_type, topic, lambda m: out.append(convert(m)), qos)
        return out

    def subscribed(self, topic, count=1):
        """Return whether ``topic`` has at least ``count`` subscriptions in the graph."""
        return len(self.node.get_subscriptions_info_by_topic(topic)) >= count

    def has_nodes(self, *names):
        """Return whether every named node is in the graph."""
        present = set(self.node.get_node_names())
        return all(n in present for n in names)

    def call(self, srv_type, service, request, timeout=TIMEOUT, resend=None):
        """
        Call a service and return its response.

        One client per service is kept for the graph's life. A server drops its answer when
        the client's reply reader is not matched on its side within 100 ms of the request
        (rmw_fastrtps), which a busy machine can take on a client's first call. ``resend``
        [s], for requests that may be applied twice with the same effect (a query, setting
        parameters to given values), sends the request again after that long without an
        answer; a request that must be applied once is sent once.
        """
        client = self._clients.get(service)
        if client is None:
            client = self._clients[service] = self.node.create_client(srv_type, service)
        assert self.spin_until(client.service_is_ready, timeout), f'{service} not ready'
        deadline = time.monotonic() + timeout
        futures = [client.call_async(request)]
        while True:
            left = deadline - time.monotonic()
            wait = left if resend is None else min(resend, left)
            self.spin_until(lambda: any(f.done() for f in futures), max(wait, 0.0))
            done = [f for f in futures if f.done()]
            if done:
                return done[0].result()
            assert time.monotonic() < deadline, (
                f'{service} did not answer in {timeout:g} s ({len(futures)} requests sent)')
            futures.append(client.call_async(request))

    def set_parameters(self, node, **values):
        """Set parameters through ``/<node>/set_parameters``; return the results."""
        request = SetParameters.Request(parameters=[
            Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.call(SetParameters, f'/{node}/set_parameters', request,
                         resend=RESEND).results

    def get_parameters(self, node, *names):
        """Return ``{name: value}`` through ``/<node>/get_parameters``."""
        response = self.call(GetParameters, f'/{node}/get_parameters',
                             GetParameters.Request(names=list(names)), resend=RESEND)
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}

    def close(self):
        """Shut the executor, the node and the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
