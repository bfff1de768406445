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

A context of the test's own and the node processes under test, started as ``ros2 run``
starts them (the console scripts) and ended by signal. The domain id and localhost-only
discovery come from conftest.py.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from rcl_interfaces.srv import GetParameters, SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python

BIN = Path(sys.executable).parent
TIMEOUT = 60.0


class Graph:
    """A context, a node and an executor of the test's own."""

    def __init__(self, name):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout=TIMEOUT, step=0.02):
        """Spin until ``predicate()`` is true or ``timeout`` [s] passes; return it."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=step)
        return predicate()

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

    def call(self, srv_type, service, request, timeout=TIMEOUT):
        """Call a service and return its response."""
        client = self.node.create_client(srv_type, service)
        try:
            assert self.spin_until(client.service_is_ready, timeout), f'{service} not ready'
            future = client.call_async(request)
            assert self.spin_until(future.done, timeout), f'{service} did not answer'
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node, **values):
        """Set parameters through ``/<node>/set_parameters``; return the results."""
        request = SetParameters.Request(parameters=[
            Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.call(SetParameters, f'/{node}/set_parameters', request).results

    def get_parameters(self, node, *names):
        """Return ``{name: value}`` through ``/<node>/get_parameters``."""
        response = self.call(GetParameters, f'/{node}/get_parameters',
                             GetParameters.Request(names=list(names)))
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}

    def close(self):
        """Shut the executor, the node and the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class NodeProcess:
    """One node's console script as its own process, as ``ros2 run`` starts it."""

    def __init__(self, tmp_path, executable, *params, name=None):
        self.name = name or executable
        self.log_path = tmp_path / f'{self.name}.log'
        self.log = open(self.log_path, 'w')
        args = [str(BIN / executable), '--ros-args']
        if name:
            args += ['-r', f'__node:={name}']
        for p in params:
            args += ['-p', p]
        self.proc = subprocess.Popen(args, cwd=tmp_path, stdout=self.log,
                                     stderr=subprocess.STDOUT)

    def send(self, sig):
        """Send ``sig`` to the process."""
        os.kill(self.proc.pid, sig)

    def stop(self, sig=signal.SIGINT):
        """End the process with ``sig``; return its exit status."""
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGCONT)
            os.kill(self.proc.pid, sig)
        try:
            return self.proc.wait(timeout=TIMEOUT)
        finally:
            if self.proc.poll() is None:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=TIMEOUT)
            self.log.close()

    def output(self):
        """Return what the process printed."""
        return self.log_path.read_text()
