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
Where the tests find the package's executables and the source tree.

``BIN`` is the folder of the console scripts of the interpreter running the tests (the
``.venv`` that ``scripts/bootstrap`` installs the package into editable), so a test starts
``BIN / 'arm_sim'`` as ``ros2 run`` would start the installed one.
"""

from pathlib import Path
import sys

#: The source tree's root (the folder of setup.py).
ROOT = Path(__file__).resolve().parents[2]
#: The package's name, as colcon and the ament index know it.
PACKAGE = 'safe_linkage'
#: The folder of the console scripts of the Python running the tests.
BIN = Path(sys.executable).parent
