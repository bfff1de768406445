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
How a node process ends on Ctrl-C: like SIGTERM, by rclpy's shutdown, never mid-call.

rclpy's signal handler (installed by ``rclpy.init``) shuts the context down on SIGINT and
SIGTERM, waking ``spin``, which then raises ``ExternalShutdownException``; on SIGINT it also
calls Python's handler, whose ``KeyboardInterrupt`` can land inside an rclpy call (taking a
message, publishing, destroying a node), where it surfaces as a ``RuntimeError`` ("Unable
to convert call argument") with a traceback instead. With a no-op Python handler in its
place, Ctrl-C ends the process as SIGTERM does.
"""

import signal

__all__ = ['interrupted', 'sigint_as_shutdown', 'stop_signals_noted']

_received = []


def _note(signum, frame) -> None:
    _received.append(signum)


def sigint_as_shutdown() -> None:
    """
    Make SIGINT end the node by rclpy's shutdown alone; call before ``rclpy.init``.

    A SIGINT that comes before ``rclpy.init`` has installed its handler is remembered:
    :func:`interrupted` tells, so the caller can shut down at once instead of losing it.
    """
    _received.clear()
    signal.signal(signal.SIGINT, _note)


def interrupted() -> bool:
    """Return whether SIGINT came since :func:`sigint_as_shutdown`."""
    return bool(_received)


def stop_signals_noted() -> None:
    """
    Make SIGINT and SIGTERM only be noted (see :func:`interrupted`); call before ``rclpy.init``.

    For a node that must still publish after a stop was asked for (rclpy's own handler
    would shut the context down first): it is then initialised without rclpy's handlers
    and its spin loop ends when :func:`interrupted` turns true.
    """
    _received.clear()
    signal.signal(signal.SIGINT, _note)
    signal.signal(signal.SIGTERM, _note)
