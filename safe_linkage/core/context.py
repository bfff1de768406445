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
The context of an impact (speed, preload, threshold, payload, lock), read by stamp.

An impact's figures are its own; what it says about the setting (the tip speed, the spring
preload ``x_so``, the linkage threshold, the payload and whether the linkage was locked) is
the value each of these had at the impact's start stamp, taken from stamped streams and
held: the last sample whose stamp is at or before the start, never what arrived last. The
live monitor and the bag analysis both read it here, so a report and the analysis of the
same bag give the same figures to the last digit, in whatever order or however late the
streams arrive.

:class:`ImpactContext` keeps the samples of each stream by stamp (a sample that arrives out
of order takes its place), says which streams have not yet reached a stamp (the live
monitor waits for them, bounded), and returns the held values. Nothing here imports ROS.
"""

import bisect
import math
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

__all__ = ['CONTEXT_KEYS', 'ImpactContext', 'speed_values', 'joint_values',
           'state_values']

CONTEXT_KEYS = ('impact_speed_mps', 'preload_m', 'threshold_nm', 'payload_kg', 'locked')
"""The context figures of an impact report, in order: tip speed [m/s], spring preload x_so
[m], linkage threshold [N·m] (inf when locked), payload [kg], locked (bool)."""


class _Stream:
    """One stream's samples, in stamp order."""

    __slots__ = ('keys', 'stamps', 'values', 'expected')

    def __init__(self, keys: Sequence[str]) -> None:
        self.keys = tuple(keys)
        self.stamps: List[float] = []
        self.values: List[Tuple[Any, ...]] = []
        self.expected = False

    @property
    def newest(self) -> float:
        return self.stamps[-1] if self.stamps else -math.inf


class ImpactContext:
    """
    The context streams of impacts: samples kept by stamp, values held at a stamp.

    Parameters
    ----------
    streams
        Each stream's name (the topic, as a report names it) and the context keys it
        carries, e.g. ``{'/tip/twist': ('impact_speed_mps',)}``.
    horizon
        Samples older than this before a stream's newest one are let go [s] (the last one
        before the cut is kept, to hold from); ``inf`` keeps everything (a whole bag).

    """

    def __init__(self, streams: Mapping[str, Sequence[str]], horizon: float = math.inf) -> None:
        if not horizon > 0.0:
            raise ValueError(f'horizon = {horizon!r} s; valid range: (0, inf]')
        self._streams = {name: _Stream(keys) for name, keys in streams.items()}
        self.horizon = float(horizon)
        self.keys = tuple(k for s in self._streams.values() for k in s.keys)

    @property
    def streams(self) -> Tuple[str, ...]:
        """Return the stream names."""
        return tuple(self._streams)

    def add(self, stream: str, stamp: float, values: Mapping[str, Any]) -> None:
        """
        Add one sample of ``stream`` stamped ``stamp`` [s] with its keys' values.

        A sample with a stamp already held replaces it; one older than the newest takes its
        place by stamp. A sample without a finite stamp is ignored.
        """
        s = self._streams[stream]
        stamp = float(stamp)
        if not math.isfinite(stamp):
            return
        row = tuple(values.get(k) for k in s.keys)
        s.expected = True
        if not s.stamps or stamp > s.stamps[-1]:
            s.stamps.append(stamp)
            s.values.append(row)
            self._forget(s)
            return
        k = bisect.bisect_left(s.stamps, stamp)
        if k < len(s.stamps) and s.stamps[k] == stamp:
            s.values[k] = row
        else:
            s.stamps.insert(k, stamp)
            s.values.insert(k, row)

    def _forget(self, s: _Stream) -> None:
        if math.isinf(self.horizon) or len(s.stamps) < 1024:
            return
        k = bisect.bisect_right(s.stamps, s.stamps[-1] - self.horizon) - 1
        if k > len(s.stamps) // 2:   # in halves, so the cost per sample stays constant
            del s.stamps[:k]
            del s.values[:k]

    def expect(self, stream: str) -> None:
        """Wait for ``stream`` from now on (a publisher of it is there) even before a sample."""
        self._streams[stream].expected = True

    def newest(self, stream: str) -> float:
        """Return the newest stamp of ``stream`` [s], ``-inf`` before its first sample."""
        return self._streams[stream].newest

    def behind(self, t: float) -> List[str]:
        """Return the expected streams without a sample at or after ``t`` [s] yet."""
        return [name for name, s in self._streams.items() if s.expected and s.newest < t]

    def at(self, t: float) -> Dict[str, Optional[Any]]:
        """
        Return every key's value held at ``t`` [s]: its stream's last sample at or before it.

        Returns
        -------
        dict
            Key to value; None where the stream has no sample at or before ``t``.

        """
        out: Dict[str, Optional[Any]] = {}
        for s in self._streams.values():
            k = bisect.bisect_right(s.stamps, t) - 1
            row = s.values[k] if k >= 0 else (None,) * len(s.keys)
            out.update(zip(s.keys, row))
        return out

    def held_from(self, stream: str, t: float) -> Optional[float]:
        """Return the stamp [s] of the sample of ``stream`` held at ``t``, or None."""
        s = self._streams[stream]
        k = bisect.bisect_right(s.stamps, t) - 1
        return s.stamps[k] if k >= 0 else None


def speed_values(vx: float, vy: float, vz: float) -> Dict[str, float]:
    """Return the context of a tip velocity sample [m/s]: its magnitude, the speed."""
    return {'impact_speed_mps': math.sqrt(vx * vx + vy * vy + vz * vz)}


def joint_values(names: Sequence[str], positions: Sequence[float], joint: str,
                 key: str = 'preload_m') -> Dict[str, float]:
    """Return ``{key: position}`` of ``joint`` in a joint-state sample, or {} without it."""
    names = list(names)
    if joint not in names or len(positions) <= names.index(joint):
        return {}
    return {key: float(positions[names.index(joint)])}


def state_values(pairs: Sequence[Tuple[str, str]]) -> Dict[str, Any]:
    """
    Return the context in a ``linkage/state`` sample's key-values (as texts).

    ``threshold_nm`` and ``payload_kg`` are numbers (``inf`` a locked threshold), ``locked``
    ``true`` or ``false``; a key missing, or a text that is neither, is left out.
    """
    out: Dict[str, Any] = {}
    for key, text in pairs:
        if key in ('threshold_nm', 'payload_kg'):
            try:
                out[key] = float(text)
            except ValueError:
                continue
        elif key == 'locked' and text in ('true', 'false'):
            out[key] = text == 'true'
    return out
