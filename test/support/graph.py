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
under test (:class:`~support.process.NodeProcess`), and the loss checks of what a
subscriber received (holes in a sampled stream, samples of two streams without a partner).
The domain id and localhost-only discovery come from conftest.py.
"""

import time

from rcl_interfaces.srv import GetParameters, SetParameters
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter, parameter_value_to_python

from .process import TIMEOUT

__all__ = ['describe_gaps', 'Graph', 'grid_gaps', 'pair_by_stamp', 'RESEND', 'stream_holes',
           'TIMEOUT']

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


def grid_gaps(stamps, period_ns):
    """
    Return ``(after, before, missing)`` for every hole in a stream sampled every ``period_ns``.

    ``stamps`` [ns] are what a subscriber received of a stream that is published on a grid
    (arm_sim's coarse samples); a hole is a run of grid points with no sample, ``missing``
    of them, between the received stamps ``after`` and ``before``.
    """
    ordered = sorted(set(stamps))
    out = []
    for a, b in zip(ordered, ordered[1:]):
        steps = round((b - a) / period_ns)
        if steps > 1:
            out.append((a, b, steps - 1))
    return out


def stream_holes(stamps, fine_ns=50_000, coarse_ns=2_000_000):
    """
    Return the holes, as :func:`grid_gaps` does, of a stream on arm_sim's two grids.

    Near contact arm_sim samples every ``fine_ns``, elsewhere every ``coarse_ns`` (a
    multiple of it). A step between two received stamps is whole when it is one fine step,
    or at most one coarse step from or to a coarse grid point (where the fine stretch
    begins or ends); anything else lost samples: the count is the fine steps it spans where
    either end is off the coarse grid, else the coarse ones. Fine samples lost right next
    to a coarse point are not seen.
    """
    ordered = sorted(set(stamps))
    out = []
    for a, b in zip(ordered, ordered[1:]):
        step = b - a
        on_grid = a % coarse_ns == 0 or b % coarse_ns == 0
        if step == fine_ns or (step <= coarse_ns and on_grid):
            continue
        if a % coarse_ns == 0 and b % coarse_ns == 0:
            out.append((a, b, round(step / coarse_ns) - 1))
        else:
            out.append((a, b, round(step / fine_ns) - 1))
    return out


def describe_gaps(topic, gaps, limit=5):
    """Return a line that names a topic's holes: how many samples, between which stamps."""
    lost = sum(n for _, _, n in gaps)
    shown = ', '.join(f'{n} after t = {a * 1e-9:.4f} s' for a, _, n in gaps[:limit])
    return f'{topic}: {lost} samples missing in {len(gaps)} holes ({shown})'


def pair_by_stamp(first, second, names):
    """
    Pair two stamped streams, ``[(stamp_ns, ...)]``, on their common stamps.

    Returns the pairs in stamp order; raises AssertionError naming the topic, the count
    and the first stamps of the samples of either stream that have no partner.
    """
    a = {x[0]: x for x in first}
    b = {x[0]: x for x in second}
    for mine, other, name, other_name in ((a, b, names[0], names[1]),
                                          (b, a, names[1], names[0])):
        lonely = sorted(t for t in mine if t not in other)
        assert not lonely, (
            f'{len(lonely)} of {len(mine)} {name} samples have no {other_name} sample of '
            f'the same stamp (first at t = {[round(t * 1e-9, 4) for t in lonely[:5]]} s)')
    return [(a[t], b[t]) for t in sorted(a)]
