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
The tests' own support code: helpers the test modules import, never collected as tests.

- :mod:`support.paths`: ``BIN`` (the console scripts of the Python running the tests),
  ``ROOT`` (the source tree) and ``PACKAGE``.
- :mod:`support.cli`: ``SAFE_LINKAGE`` (the package's command), :func:`safe_linkage`,
  which runs it as a real process, and :func:`strict_json`, the strict parser every test
  reads the package's JSON with.
- :mod:`support.process`: the one wrapper of a started process, :class:`Process` (output
  to files, ended by signal, bounded in time), and :class:`NodeProcess`, a node's console
  script as ``ros2 run`` starts it.
- :mod:`support.graph`: a real, isolated rclpy graph of the test's own (:class:`Graph`:
  subscriptions, service calls, parameters; imports rclpy).
- :mod:`support.streams`: the loss checks of what a subscriber received (holes in a
  sampled stream, samples of two streams without a partner), named by topic and stamps.
- :mod:`support.ros2_cli`: the real ``ros2`` command line on a colcon install of the
  package, as a ROS 2 user has it (:class:`RosUser`).
- :mod:`support.cdr`: messages and their CDR bytes made with the ``rosbags`` Jazzy type
  store, so bag tests need no ROS.
- :mod:`support.monitor_feeder`: a sensor feeder process for the monitor tests and the
  samples it publishes (run as ``python monitor_feeder.py PLAN.json``).
- :mod:`support.newton`: the tests' own Newton's law for the loads on a closed linkage, and
  an approach plan.
- :mod:`support.tolerances`: the tolerances several modules share, each with what it
  stands for.
- :mod:`support.skips`: the pytest plugin behind ``SAFE_LINKAGE_EXPECTED_SKIPS`` (loaded by
  ``conftest.py``).

The ``graph`` and ``procs`` fixtures that use them are in ``test/conftest.py``. Importing
this package imports only :mod:`support.paths`, :mod:`support.cli` and
:mod:`support.process` (no ROS).
"""

from .cli import SAFE_LINKAGE, safe_linkage, strict_json
from .paths import BIN, PACKAGE, ROOT
from .process import NodeProcess, Process, TIMEOUT

__all__ = ['BIN', 'NodeProcess', 'PACKAGE', 'Process', 'ROOT', 'SAFE_LINKAGE', 'TIMEOUT',
           'safe_linkage', 'strict_json']
