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
Graph change events for a node: a callback in the node's executor whenever the graph changes.

rcl triggers a node's graph guard condition whenever the middleware's view of the graph
changes (a node, publisher, subscription or service appears or goes), right after the view
is updated. rclcpp waits on it; rclpy (Jazzy) does not expose it, and its events executor
takes no guard conditions. So a thread of this module waits on it through rcl's own C API
(``rcl_node_get_graph_guard_condition``, a wait set of one guard condition, ``rcl_wait``),
and hands each change to the node's executor as a task (``Executor.create_task``, which
any thread may call): the callback runs where the node's other callbacks run. Changes that
come while a callback is pending are merged into it.

Where rcl's library cannot be reached this way, :class:`GraphEvents` says so in the log and
falls back to looking at the graph every ``fallback_period`` seconds.
"""

import ctypes
import threading
from typing import Callable, Optional

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

__all__ = ['GraphEvents']

_RCL_RET_OK = 0
_RCL_RET_TIMEOUT = 2
_WAIT_NS = 100_000_000   # the thread looks at its stop flag this often [ns]


class _Allocator(ctypes.Structure):
    """``rcutils_allocator_t``."""

    _fields_ = [('allocate', ctypes.c_void_p), ('deallocate', ctypes.c_void_p),
                ('reallocate', ctypes.c_void_p), ('zero_allocate', ctypes.c_void_p),
                ('state', ctypes.c_void_p)]


class _WaitSet(ctypes.Structure):
    """``rcl_wait_set_t`` (rcl 9, ROS 2 Jazzy): entity arrays and their sizes, then impl."""

    _fields_ = [('subscriptions', ctypes.c_void_p), ('size_of_subscriptions', ctypes.c_size_t),
                ('guard_conditions', ctypes.POINTER(ctypes.c_void_p)),
                ('size_of_guard_conditions', ctypes.c_size_t),
                ('timers', ctypes.c_void_p), ('size_of_timers', ctypes.c_size_t),
                ('clients', ctypes.c_void_p), ('size_of_clients', ctypes.c_size_t),
                ('services', ctypes.c_void_p), ('size_of_services', ctypes.c_size_t),
                ('events', ctypes.c_void_p), ('size_of_events', ctypes.c_size_t),
                ('impl', ctypes.c_void_p)]


def _rcl():
    """Return rcl's library with the prototypes used here (rclpy has loaded it already)."""
    rcl = ctypes.CDLL('librcl.so')
    rcutils = ctypes.CDLL('librcutils.so')
    rcutils.rcutils_get_default_allocator.restype = _Allocator
    rcutils.rcutils_get_default_allocator.argtypes = []
    rcl.rcl_get_zero_initialized_wait_set.restype = _WaitSet
    rcl.rcl_get_zero_initialized_wait_set.argtypes = []
    rcl.rcl_node_get_graph_guard_condition.restype = ctypes.c_void_p
    rcl.rcl_node_get_graph_guard_condition.argtypes = [ctypes.c_void_p]
    ws = ctypes.POINTER(_WaitSet)
    rcl.rcl_wait_set_init.restype = ctypes.c_int
    rcl.rcl_wait_set_init.argtypes = [ws] + [ctypes.c_size_t] * 6 + [ctypes.c_void_p,
                                                                     _Allocator]
    rcl.rcl_wait_set_clear.restype = ctypes.c_int
    rcl.rcl_wait_set_clear.argtypes = [ws]
    rcl.rcl_wait_set_add_guard_condition.restype = ctypes.c_int
    rcl.rcl_wait_set_add_guard_condition.argtypes = [ws, ctypes.c_void_p, ctypes.c_void_p]
    rcl.rcl_wait.restype = ctypes.c_int
    rcl.rcl_wait.argtypes = [ws, ctypes.c_int64]
    rcl.rcl_wait_set_fini.restype = ctypes.c_int
    rcl.rcl_wait_set_fini.argtypes = [ws]
    return rcl, rcutils


class GraphEvents:
    """
    Call ``callback`` in ``node``'s executor after every change of the graph.

    Parameters
    ----------
    node
        The node whose graph guard condition is waited on; it must outlive :meth:`close`.
    callback
        Called without arguments, in the node's executor (as a task), once per burst of
        changes. Changes seen before the node is in an executor are called for once it is
        (the wait loop looks every 0.1 s).
    fallback_period
        Where graph events cannot be had: the period [s, steady clock] of a timer calling
        ``callback`` instead.

    """

    def __init__(self, node: Node, callback: Callable[[], None],
                 fallback_period: float = 0.5) -> None:
        self._node = node
        self._callback = callback
        self._stop = threading.Event()
        self._pending = threading.Lock()   # held while a task is queued and not yet run
        # A change seen before the node was in an executor (or while the executor took no
        # task): made up as soon as it is, so that no change goes without a callback after.
        self._missed = False
        self._thread: Optional[threading.Thread] = None
        self._timer = None
        self._wait_set = None
        try:
            self._rcl, rcutils = _rcl()
            guard = self._rcl.rcl_node_get_graph_guard_condition(node.handle.pointer)
            if not guard:
                raise OSError('rcl_node_get_graph_guard_condition returned NULL')
            wait_set = self._rcl.rcl_get_zero_initialized_wait_set()
            ret = self._rcl.rcl_wait_set_init(ctypes.byref(wait_set), 0, 1, 0, 0, 0, 0,
                                              node.context.handle.pointer,
                                              rcutils.rcutils_get_default_allocator())
            if ret != _RCL_RET_OK:
                raise OSError(f'rcl_wait_set_init returned {ret}')
        except (OSError, AttributeError) as exc:
            self.available = False
            node.get_logger().warn(f'graph change events are not available ({exc}): looking '
                                   f'at the graph every {fallback_period:g} s instead')
            self._timer = node.create_timer(fallback_period, callback,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
            return
        self.available = True
        self._guard = guard
        self._wait_set = wait_set
        self._thread = threading.Thread(target=self._wait_loop, name='graph_events',
                                        daemon=True)
        self._thread.start()

    def _wait_loop(self) -> None:
        rcl, ws = self._rcl, ctypes.byref(self._wait_set)
        while not self._stop.is_set() and self._node.context.ok():
            if rcl.rcl_wait_set_clear(ws) != _RCL_RET_OK or \
                    rcl.rcl_wait_set_add_guard_condition(ws, self._guard, None) != _RCL_RET_OK:
                return
            ret = rcl.rcl_wait(ws, _WAIT_NS)   # ctypes lets go of the GIL meanwhile
            if ret == _RCL_RET_TIMEOUT:
                if self._missed and not self._stop.is_set():
                    self._queue()
                continue
            if ret != _RCL_RET_OK:
                return   # the context was shut down: the node is on its way out
            if self._wait_set.guard_conditions[0] and not self._stop.is_set():
                self._queue()

    def _queue(self) -> None:
        executor = self._node.executor
        if executor is None:
            self._missed = True   # not spun yet: called once it is (the wait loop looks)
            return
        if not self._pending.acquire(blocking=False):
            return   # one is queued and not yet run: it sees this change too
        try:
            executor.create_task(self._run)
        except Exception:  # noqa: B902 - an executor shutting down takes no task
            self._pending.release()
            self._missed = True
            return
        self._missed = False

    def _run(self) -> None:
        self._pending.release()
        if not self._stop.is_set():
            self._callback()

    def close(self) -> None:
        """Stop waiting (before the node is destroyed); idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
            self._rcl.rcl_wait_set_fini(ctypes.byref(self._wait_set))
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
