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
The robot's description for viewers, without ROS.

Modules:

- ``frames``: the frames (REP 103/105) and the one turn of the core's plane into ``world``;
  the static and moving transforms.
- ``robot_model``: the URDF generated from a scenario, and the link poses it gives.

The frame and joint names are :mod:`safe_linkage.names`.
"""

__all__ = []
