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
Contact phases of a whole simulated series.

A phase is a run of samples during which the tip presses on the head.
"""

from dataclasses import dataclass
from typing import List

import numpy as np

__all__ = ['ContactPhase', 'contact_phases']


@dataclass(frozen=True)
class ContactPhase:
    """
    One uninterrupted contact.

    Attributes
    ----------
    start_s, end_s
        First and last sample time with a positive contact force [s].
    peak_force_n
        Largest contact force in the phase [N].
    peak_force_time_s
        When it occurred [s].
    peak_accel_mps2
        Largest head acceleration magnitude in the phase [m/s²].
    truncated
        Whether the record cuts the phase off: the force is still above the threshold at
        its first or last sample. The phase's figures are then only what the record holds
        (its true peak may lie outside), never final ones.

    """

    start_s: float
    end_s: float
    peak_force_n: float
    peak_force_time_s: float
    peak_accel_mps2: float
    truncated: bool = False


def contact_phases(time: np.ndarray, force: np.ndarray, accel: np.ndarray,
                   threshold: float = 0.0) -> List[ContactPhase]:
    """
    Split a recording into contact phases: runs of samples with force above ``threshold``.

    Parameters
    ----------
    time
        Sample times [s].
    force
        Contact force [N].
    accel
        Head acceleration [m/s²] (1-D, or 2-D samples x axes for the resultant).
    threshold
        Force above which the tip counts as touching [N].

    Returns
    -------
    list of ContactPhase
        The phases in time order; one still on at the first or last sample is marked
        ``truncated``.

    """
    t = np.asarray(time, dtype=float)
    f = np.asarray(force, dtype=float)
    a = np.asarray(accel, dtype=float)
    mag = np.abs(a) if a.ndim == 1 else np.sqrt(np.sum(a * a, axis=1))
    touching = np.concatenate(([False], f > threshold, [False]))
    edges = np.flatnonzero(np.diff(touching.astype(np.int8)))
    phases = []
    for start, stop in zip(edges[::2], edges[1::2]):
        k = start + int(np.argmax(f[start:stop]))
        cut = bool(start == 0 or stop == f.shape[0])
        phases.append(ContactPhase(float(t[start]), float(t[stop - 1]), float(f[k]),
                                   float(t[k]), float(np.max(mag[start:stop])), cut))
    return phases
