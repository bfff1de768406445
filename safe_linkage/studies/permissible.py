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
The permissible speed of the motion ahead, as the preload controller reports it.

Two methods, as ``safe-linkage safe-speed --criterion pfl`` gives them: the ISO/TS 15066
energy model (:func:`~safe_linkage.core.pfl.energy_model`, at once: ``m_R`` from the arm's
masses, ``A`` the cover's area) and the simulated contact's search
(:func:`~safe_linkage.studies.safe_speed.pfl_safe_speeds`, a few seconds: the arm locked, or
free at the present preload). :class:`PermissibleSpeedWatch` runs the search whenever the
lock or the preload has moved by more than :data:`PRELOAD_STEP` since the last one, one
search at a time, in a worker process of its own (started with ``spawn``, so the search
never holds the caller's interpreter: a node's control loop goes on while it runs), and
says whether the planned impact speed exceeds either answer. It never changes the motion.
"""

from dataclasses import dataclass
import math
import multiprocessing
import threading
from typing import Optional, Tuple

from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.pfl import arm_masses, BodyRegion, energy_model
from safe_linkage.core.scenario import Scenario

__all__ = ['PRELOAD_STEP', 'SEARCH_TOLERANCE', 'PermissibleSpeed', 'PermissibleSpeedWatch']

PRELOAD_STEP = 1.0e-4
"""A preload change [m] beyond which the simulated search is run again (0.1 mm)."""

SEARCH_TOLERANCE = 0.005
"""Width of the simulated search's final bracket [m/s]: within the limits at the answer,
over them at most this much higher."""


@dataclass(frozen=True)
class PermissibleSpeed:
    """
    The permissible speed of the motion ahead by both methods.

    Attributes
    ----------
    region
        The body region's key.
    energy_model_mps
        The energy model's ``v_rel,max`` [m/s] (the same locked and free).
    simulated_mps
        The highest simulated speed within the region's limits [m/s]; NaN until the first
        search has ended, or when it failed (``error`` says why).
    locked, preload_m
        The linkage the simulated speed is for: locked, or free at ``preload_m`` [m].
    error
        Why the search gave no speed, or ``''``.

    """

    region: str
    energy_model_mps: float
    simulated_mps: float = math.nan
    locked: Optional[bool] = None
    preload_m: float = math.nan
    error: str = ''

    def exceeded_by(self, planned_mps: float) -> Tuple[bool, str]:
        """
        Return whether a planned impact speed exceeds either permissible speed, in words.

        Parameters
        ----------
        planned_mps
            The planned impact speed [m/s].

        Returns
        -------
        tuple of (bool, str)
            Whether it exceeds, and the sentence for /diagnostics.

        """
        linkage = ('locked' if self.locked else f'free at x_so {1e3 * self.preload_m:.2f} mm'
                   if self.locked is False else 'linkage not yet simulated')
        simulated = (f'{self.simulated_mps:.3f} m/s by simulation ({linkage})'
                     if math.isfinite(self.simulated_mps) else
                     f'no simulated speed yet ({self.error or "searching"})')
        over = [name for name, v in (('the energy model', self.energy_model_mps),
                                     ('the simulation', self.simulated_mps))
                if math.isfinite(v) and planned_mps > v]
        both = (f'permissible for {self.region}: {self.energy_model_mps:.3f} m/s by the '
                f'ISO/TS 15066 energy model, {simulated}')
        if over:
            return True, (f'planned impact speed {planned_mps:g} m/s exceeds the permissible '
                          f'speed of {" and ".join(over)} ({both})')
        return False, f'planned impact speed {planned_mps:g} m/s within the {both}'


class PermissibleSpeedWatch:
    """
    The permissible speed for a body region, kept up to date with the linkage's preload.

    Parameters
    ----------
    region
        The body region (:func:`~safe_linkage.core.pfl.region_for`).
    tolerance
        The simulated search's final bracket [m/s].

    """

    def __init__(self, region: BodyRegion, tolerance: float = SEARCH_TOLERANCE) -> None:
        self.region = region
        self.tolerance = tolerance
        self._worker = None   # (process, connection), started at the first search
        self._closed = False
        self._lock = threading.Lock()
        self._searched: Optional[Tuple[bool, float]] = None   # (locked, preload) asked last
        self._running = False
        self._energy: Optional[Tuple[Tuple[float, float, float], float]] = None
        self._found: Optional[Tuple[bool, float, float, str]] = None
        self.searches = 0

    def energy_speed(self, scenario: Scenario) -> float:
        """Return the energy model's ``v_rel,max`` for the scenario's arm [m/s]."""
        mass, payload = arm_masses(scenario)
        key = (mass, payload, scenario.cover.area)
        if self._energy is None or self._energy[0] != key:
            self._energy = (key, energy_model(self.region, mass, payload,
                                              scenario.cover.area).max_speed_mps)
        return self._energy[1]

    def update(self, scenario: Scenario, locked: bool, preload_m: float) -> PermissibleSpeed:
        """
        Return the permissible speeds now; start a search if the linkage has moved.

        Parameters
        ----------
        scenario
            The planning scenario (its payload and arm).
        locked
            Whether the linkage is locked.
        preload_m
            The present preload x_so [m] (unused when locked).

        Returns
        -------
        PermissibleSpeed
            The energy model's speed now; the last simulated one that ended (its linkage
            named in it).

        """
        with self._lock:
            asked = self._searched
            moved = asked is None or asked[0] != locked or (
                not locked and abs(asked[1] - preload_m) > PRELOAD_STEP)
            if moved and not self._running and not self._closed:
                self._running = True
                self._searched = (locked, preload_m)
                threading.Thread(target=self._search, args=(scenario, locked, preload_m),
                                 daemon=True).start()
            found = self._found
        energy = self.energy_speed(scenario)
        if found is None:
            return PermissibleSpeed(self.region.key, energy)
        was_locked, preload, speed, error = found
        return PermissibleSpeed(self.region.key, energy, speed, was_locked, preload, error)

    def close(self) -> None:
        """End the worker process (a search under way is abandoned)."""
        with self._lock:
            self._closed = True
            worker, self._worker = self._worker, None
        if worker is not None:
            process, conn = worker
            process.terminate()
            process.join(5.0)
            conn.close()

    def _search(self, scenario: Scenario, locked: bool, preload_m: float) -> None:
        result = (locked, preload_m, math.nan, 'the search ended without an answer')
        try:
            changes = {'linkage.locked': locked}
            if not locked:
                changes['linkage.preload'] = preload_m
            member = scenario.with_overrides(changes)
            with self._lock:
                if self._closed:
                    return
                if self._worker is None:
                    context = multiprocessing.get_context('spawn')
                    conn, child = context.Pipe()
                    process = context.Process(target=_serve, args=(child,), daemon=True,
                                              name='permissible_speed')
                    process.start()
                    child.close()
                    self._worker = (process, conn)
                conn = self._worker[1]
            conn.send((member, self.region, self.tolerance))
            speed, error = conn.recv()   # waits without holding the interpreter
            result = (locked, preload_m, speed, error)
        except SafeLinkageError as exc:
            result = (locked, preload_m, math.nan, str(exc))
        except (EOFError, OSError):
            result = (locked, preload_m, math.nan, 'the search process ended')
        finally:
            # Whatever ended the search, the next update may start another.
            with self._lock:
                self._found = result
                self._running = False
                self.searches += 1


def _serve(conn) -> None:
    """Answer searches in the worker process: ``(scenario, region, tolerance)`` in, a speed out."""
    from safe_linkage.studies.safe_speed import pfl_safe_speeds

    try:
        while True:
            try:
                member, region, tolerance = conn.recv()
            except EOFError:
                return   # the node has gone
            try:
                (found,) = pfl_safe_speeds([(member, region)], tolerance)
                conn.send((found.speed_mps, ''))
            except SafeLinkageError as exc:
                conn.send((math.nan, str(exc)))
    except KeyboardInterrupt:
        return   # a stop of the node's process group: the node ends its own way
