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

"""The tolerances several test modules share, each with what it stands for."""

__all__ = ['LIVE_GRID', 'SHARED_CODE']

#: The live simulation (what arm_sim publishes, what the monitor measures) against the
#: offline run of the same impact: the 20 kHz grid reads a peak low by at most |f''| (h/2)²
#: / 2, 7.7e-4 of it for the sharpest first pulse of the reference arm (no sharper than a
#: 2 ms half sine), and HIC, which integrates the linear interpolant, carries the same
#: second-order grid error; the integrator (rtol 1e-7) and a gentle approach's leftovers at
#: contact add below 1e-5 (test_live derives and checks it).
LIVE_GRID = 1e-3

#: Two paths that share code on the same samples (the monitor and ``analyze``: both run
#: core/events/ and core/injury.py; reports and JSON carry every digit, repr): equal to
#: round-off, a few ulp (a magnitude summed in another order is 1 ulp apart).
SHARED_CODE = 1e-12
