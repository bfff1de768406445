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
Contact events: the phases during which the tip presses on the head, and impact events.

``contact_phases`` splits a whole simulated series into runs of contact. ``EventDetector``
finds impact events in live streams (force with hysteresis; rebounds within the HIC window
belong to the same event) with bounded memory, for the monitor node. It pairs the force and
the acceleration by their stamps whatever order they arrive in (up to a stated delay bound),
reports the data quality of every event and says what is missing instead of reporting a
HIC it could not measure. ``detect_events`` runs the same detector over whole recordings,
for the bag analysis, so both report alike.

Modules: ``phases`` (contact phases of a simulated series), ``records`` (the message fields
read, the detector's settings, an impact event and its data quality), ``detector`` (the
detector, live and over recordings). Their public names are this package's.
"""

from safe_linkage.core.events.detector import detect_events, EventDetector
from safe_linkage.core.events.phases import contact_phases, ContactPhase
from safe_linkage.core.events.records import (ACCEL_FIELDS, DetectorSettings, FORCE_FIELDS,
                                              GAP_FACTOR, ImpactEvent, SampleCounts,
                                              StreamQuality)

__all__ = ['ContactPhase', 'contact_phases', 'ImpactEvent', 'DetectorSettings', 'SampleCounts',
           'StreamQuality', 'EventDetector', 'detect_events', 'ACCEL_FIELDS', 'FORCE_FIELDS',
           'GAP_FACTOR']
