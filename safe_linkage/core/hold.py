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
When the simulated arm is held at rest: the interlock and the watchdog, as one policy.

- The **interlock**: while a preload controller is on the graph, the arm waits at rest
  before each approach until the controller's readiness says the preload is in place for
  the present plan; a readiness of level ERROR (the controller refused the motion) also
  refuses a triggered start.
- The **watchdog**: once setpoints have come, none for ``setpoint_timeout`` (wall clock)
  holds the arm at rest at the end of the cycle, reported as ERROR.
- Before the start, the wait for the awaited subscribers is reported too (WARN after
  :data:`WAIT_WARN`).

:class:`HoldPolicy` holds what it has been told (the last setpoint's time, the last
readiness, the present plan's stamp) and returns a frozen :class:`HoldDecision` for each
step; it reads no clock of its own (every time is an argument) and imports no ROS, so each
rule is tested alone. The levels are those of ``diagnostic_msgs/DiagnosticStatus``, as
:mod:`safe_linkage.core.preload.findings` defines them.
"""

from dataclasses import dataclass, field, fields
import math
from typing import Dict, Optional

from safe_linkage.core.errors import check_range
from safe_linkage.core.levels import ERROR, Level, OK, WARN

__all__ = ['WAIT_WARN', 'HoldSettings', 'Readiness', 'HoldDecision', 'RUNNING', 'HoldPolicy']

WAIT_WARN = 5.0
"""Waiting this long for the awaited subscribers before the start is WARN [s, wall clock]."""

_SAME_PLAN = 1e-9   # a readiness is for the present plan when its stamp is this close [s]


@dataclass(frozen=True)
class HoldSettings:
    """
    The settings of the policy.

    Parameters
    ----------
    interlock
        Whether to wait at rest before each approach until a controller on the graph says
        the preload is in place; false for experiments.
    setpoint_timeout
        After setpoints have come, none for this long (wall clock) holds the arm at rest at
        the end of the cycle [s].

    """

    interlock: bool = field(default=True, metadata={
        'doc': 'while a preload controller is on the graph, wait at rest before each approach '
               'until it says the preload is in place; false for experiments'})
    setpoint_timeout: float = field(default=1.0, metadata={
        'unit': 's', 'range': (0.05, 60.0, False, False),
        'doc': 'after setpoints have come, none for this long (wall clock) holds the arm at '
               'rest at the end of the cycle and reports ERROR'})

    def __post_init__(self) -> None:
        low, high = {f.name: f for f in fields(self)}['setpoint_timeout'].metadata['range'][:2]
        object.__setattr__(self, 'setpoint_timeout', check_range(
            'setpoint_timeout', 's', self.setpoint_timeout, low, high))
        object.__setattr__(self, 'interlock', bool(self.interlock))


@dataclass(frozen=True)
class Readiness:
    """
    The preload controller's last readiness.

    Parameters
    ----------
    level
        Its diagnostic level: OK (the preload is in place), WARN (not yet), ERROR (refused).
    message
        Its text.
    plan_stamp
        The stamp of the motion plan it is for [s]; NaN when it names none.

    """

    level: int
    message: str
    plan_stamp: float = math.nan


@dataclass(frozen=True)
class HoldDecision:
    """
    What to do before a simulation step, and what to report.

    Parameters
    ----------
    level
        Diagnostic level of the report.
    message
        Its text.
    holding
        Whether the arm is held (at rest, or not started).
    hold_at_rest
        Whether the simulator holds the arm at rest before its next approach.
    apply_lock
        Whether a deferred lock is now to be applied (the linkage has closed and locked).

    """

    level: int
    message: str
    holding: bool
    hold_at_rest: bool = False
    apply_lock: bool = False


RUNNING = HoldDecision(OK, 'running', False)
"""The decision when nothing holds the arm."""


class HoldPolicy:
    """
    The interlock and the watchdog of the simulated arm.

    Parameters
    ----------
    settings
        The policy's settings; :attr:`settings` may be replaced at run time.

    """

    def __init__(self, settings: HoldSettings = HoldSettings()) -> None:
        self.settings = settings
        self.setpoint_time: Optional[float] = None   # the last setpoint's arrival [s]
        self.readiness: Optional[Readiness] = None
        self.plan_stamp = math.nan

    def on_setpoint(self, now: float) -> None:
        """Note a setpoint's arrival at wall-clock time ``now`` [s]."""
        self.setpoint_time = now

    def on_readiness(self, readiness: Readiness) -> None:
        """Note the controller's readiness."""
        self.readiness = readiness

    def on_plan(self, stamp: float) -> None:
        """Note the stamp [s] of the plan now published."""
        self.plan_stamp = stamp

    def setpoint_age(self, now: float) -> float:
        """Return the wall-clock time since the last setpoint [s]; NaN before the first."""
        return math.nan if self.setpoint_time is None else now - self.setpoint_time

    def watchdog(self, now: float) -> str:
        """Return why the watchdog holds the arm (setpoints stopped), or ''."""
        age = self.setpoint_age(now)
        timeout = self.settings.setpoint_timeout
        if not age > timeout:   # also before the first setpoint (NaN)
            return ''
        return (f'no tensor_motor/setpoint for {age:.2f} s (setpoint_timeout {timeout:g} s): '
                'the arm is held at rest at the end of the cycle')

    def interlock(self, controller_present: bool) -> str:
        """Return why the interlock holds the approach (preload not ready), or ''."""
        if not self.settings.interlock or not controller_present:
            return ''
        ready = self.readiness
        if ready is None:
            return 'waiting for preload_controller/ready'
        if abs(ready.plan_stamp - self.plan_stamp) > _SAME_PLAN:
            return ('waiting for preload_controller/ready on the present plan' + (
                f' (on the last: {ready.message})' if ready.level != OK else ''))
        if ready.level != OK:
            return f'preload_controller: {ready.message}'
        return ''

    def hold_reason(self, now: float, controller_present: bool) -> str:
        """Return why the arm is held, the watchdog's reason first, or ''."""
        return self.watchdog(now) or self.interlock(controller_present)

    def refusal(self, controller_present: bool) -> str:
        """Return why a triggered start is refused (the controller refused the motion), or ''."""
        if not self.settings.interlock or not controller_present:
            return ''
        if self.readiness is not None and self.readiness.level == ERROR:
            return f'refused: preload_controller: {self.readiness.message}'
        return ''

    def decide(self, now: float, controller_present: bool, at_rest: bool,
               lock_deferred: bool = False, locked: bool = False) -> HoldDecision:
        """
        Return the decision before a simulation step.

        Parameters
        ----------
        now
            Wall-clock time [s], on the clock of :meth:`on_setpoint`.
        controller_present
            Whether a preload controller publishes its readiness.
        at_rest
            Whether the arm is in the rest before an approach.
        lock_deferred
            Whether a lock waits for the linkage to close.
        locked
            Whether the linkage is locked now.

        Returns
        -------
        HoldDecision
            The level and text to report, and whether to hold at rest or apply the lock.

        """
        dog = self.watchdog(now)
        lock = self.interlock(controller_present)
        hold = bool(dog or lock)
        if dog:
            decision = HoldDecision(ERROR, dog, True, hold)
        elif lock and at_rest:
            refused = self.readiness is not None and self.readiness.level == ERROR
            decision = HoldDecision(ERROR if refused else WARN,
                                    f'holding at rest before the approach: {lock}', True, hold)
        else:
            decision = HoldDecision(OK, 'running', False, hold)
        if lock_deferred:
            if locked:
                decision = HoldDecision(decision.level, decision.message, decision.holding,
                                        hold, apply_lock=True)
            elif decision.level == OK:
                decision = HoldDecision(OK, 'lock deferred until the linkage closes', False,
                                        hold)
        return decision

    @staticmethod
    def waiting(reason: str, waited: float) -> HoldDecision:
        """
        Return the decision while the start waits for subscribers.

        Parameters
        ----------
        reason
            Whom it waits for, in words.
        waited
            How long it has waited [s, wall clock].

        Returns
        -------
        HoldDecision
            WARN after :data:`WAIT_WARN`, else OK; holding in both.

        """
        if waited > WAIT_WARN:
            return HoldDecision(WARN, f'not started after {waited:.0f} s: {reason}', True)
        return HoldDecision(OK, f'starting: {reason}', True)

    def values(self, now: float, controller_present: bool) -> Dict[str, object]:
        """Return the policy's part of the report: the interlock, the readiness, the age."""
        ready = self.readiness
        return {'interlock': self.settings.interlock,
                'controller_on_graph': controller_present,
                'ready': 'unknown' if ready is None else
                Level(ready.level).name if ready.level in set(Level) else 'unknown',
                'setpoint_age_s': float(self.setpoint_age(now))}
