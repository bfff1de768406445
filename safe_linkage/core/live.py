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
The live simulation: the impact model stepped on, with a motion cycle and run-time inputs.

It drives the same integrator and equations of motion as :func:`~.impact.simulate`. The
base joint follows a :class:`~.motion.MotionPlan` (inverse dynamics) until the tip meets the
head; at that instant, located inside the step, the base is released (no actuator torque, as
in the impact model) and the integration restarts from the contact state, so a live impact
from a straight, closed arm at the scenario's speed is the offline impact. Inputs that may
change between steps: the tensor motor's target (the preload follows at the motor's speed
limit), the lock, and the scenario itself (e.g. a new payload).

Samples come out on uniform time grids from the integrator's interpolant: a fine grid
(``fine_rate``) while the tip is in contact or within ``contact_margin`` of it, a coarse
one (``coarse_rate``) always.
"""

from dataclasses import dataclass, field, fields, replace
import math
from typing import List, Optional

import numpy as np

from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.errors import check_range, ParameterError
from safe_linkage.core.integrate import Integrator, SolverOptions
from safe_linkage.core.kernel import choose, INTERPRETED_BUDGET
from safe_linkage.core.linkage import TensorMotor
from safe_linkage.core.motion import (after_release_plan, approach_plan, MotionPlan,
                                      MotionSettings, Segment)
from safe_linkage.core.scenario import Scenario

__all__ = ['SamplingSettings', 'SampleBlock', 'LiveSimulator', 'SAMPLE_FIELDS', 'HOLD_REST']

SAMPLE_FIELDS = ('theta', 'beta', 'x_h', 'theta_dot', 'beta_dot', 'x_h_dot', 'head_accel',
                 'contact_force', 'linkage_torque', 'threshold', 'penetration', 'base_torque',
                 'preload', 'neck_force')
"""Columns of a :class:`SampleBlock` [rad, rad, m, rad/s, rad/s, m/s, m/s², N, N·m, N·m, m,
N·m, m, N]."""

HOLD_REST = 0.25
"""Shortest rest [s] a held approach waits before it asks again."""

# The base follows its plan through inverse dynamics; this feedback only removes the drift
# that integration error would leave (natural frequency 50 rad/s, critically damped).
_KP = 2500.0
_KD = 100.0


@dataclass(frozen=True)
class SamplingSettings:
    """
    Sample grids and step limits of the live simulation.

    Parameters
    ----------
    fine_rate
        Sample rate in and near contact [Hz] (SAE J211 asks at least 10 kHz for CFC 1000).
    coarse_rate
        Sample rate elsewhere [Hz].
    contact_margin
        Gap below which the tip counts as near contact [m].
    contact_max_step
        Step limit near contact [s] (the offline default, so both agree).
    free_max_step
        Step limit elsewhere [s].

    """

    fine_rate: float = field(default=20000.0, metadata={
        'unit': 'Hz', 'range': (10000.0, 1e6, False, False),
        'doc': 'sample rate in and near contact'})
    coarse_rate: float = field(default=500.0, metadata={
        'unit': 'Hz', 'range': (1.0, 20000.0, False, False),
        'doc': 'sample rate away from contact'})
    contact_margin: float = field(default=0.01, metadata={
        'unit': 'm', 'range': (0.0, 1.0, False, False),
        'doc': 'gap below which the fine sample rate applies'})
    contact_max_step: float = 2e-4
    free_max_step: float = 1e-3

    def __post_init__(self) -> None:
        ranges = {f.name: f.metadata['range'][:2] for f in fields(self) if f.metadata}
        check_range('fine_rate', 'Hz', self.fine_rate, *ranges['fine_rate'])
        # At most the fine rate: the coarse grid is every n-th sample of the fine one.
        check_range('coarse_rate', 'Hz', self.coarse_rate, ranges['coarse_rate'][0],
                    self.fine_rate)
        check_range('contact_margin', 'm', self.contact_margin, *ranges['contact_margin'])
        check_range('contact_max_step', 's', self.contact_max_step, 1e-6, 1e-2)
        check_range('free_max_step', 's', self.free_max_step, self.contact_max_step, 1e-2)
        ratio = self.fine_rate / self.coarse_rate
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ParameterError('coarse_rate', 'Hz', self.coarse_rate,
                                 f'a divisor of fine_rate = {self.fine_rate:g} Hz',
                                 'the coarse grid is every n-th sample of the fine one')


@dataclass(frozen=True)
class SampleBlock:
    """
    Samples produced by one :meth:`LiveSimulator.advance`, one row per sample time.

    Attributes
    ----------
    t
        Sample times [s].
    near
        True for samples taken in or near contact, on the fine grid.
    coarse
        True for samples on the coarse grid (away from contact these are all there are).
    values
        One column per name in :data:`SAMPLE_FIELDS`.

    """

    t: np.ndarray
    near: np.ndarray
    coarse: np.ndarray
    values: np.ndarray

    def column(self, name: str) -> np.ndarray:
        """Return the column of one of :data:`SAMPLE_FIELDS`."""
        return self.values[:, SAMPLE_FIELDS.index(name)]

    def __len__(self) -> int:
        return len(self.t)


class LiveSimulator:
    """
    Step the impact model through repeated motion cycles, with inputs between steps.

    Parameters
    ----------
    scenario
        Arm, head, cover, linkage (initial preload and lock) and motor.
    motion
        Cycle timing; its ``tip_speed`` is the cruise speed into the head.
    sampling
        Sample grids and step limits.
    options
        Error control (the offline default unless given).
    auto_cycle
        Start a new approach after every return; otherwise wait for :meth:`start_cycle`.
    kernel
        ``'auto'``, ``'compiled'`` or ``'numpy'`` (:mod:`~safe_linkage.core.kernel`): a live
        simulation runs on, so ``'auto'`` loads the compiled kernel where it can.

    """

    def __init__(self, scenario: Scenario, motion: MotionSettings,
                 sampling: SamplingSettings = SamplingSettings(),
                 options: Optional[SolverOptions] = None, auto_cycle: bool = True,
                 kernel: str = 'auto') -> None:
        # Open-ended work: as much as the budget after which 'auto' loads the kernel.
        self._kernel = choose(kernel, INTERPRETED_BUDGET)
        self.scenario = scenario
        self._dynamics = ArmDynamics(scenario)
        self.motion = motion
        self.sampling = sampling
        base = options or SolverOptions()
        self.options = replace(base, max_step=max(base.max_step, sampling.free_max_step))
        self.auto_cycle = auto_cycle
        self.motor = TensorMotor(scenario.motor, scenario.linkage.max_preload)
        self.preload = scenario.linkage.preload
        self.target = scenario.linkage.preload
        self.locked = scenario.linkage.locked
        self.lock_pending: Optional[bool] = None
        self.hold_at_rest = False
        self.holds = 0
        self.cycle = 0
        self.contacts = 0
        self.plan_version = 0
        self.t = 0.0
        self.reset()

    # -- inputs ------------------------------------------------------------------------

    @property
    def kernel(self) -> str:
        """Return what integrates: ``'compiled'`` or ``'numpy'`` (interpreted)."""
        return 'numpy' if self._kernel is None else 'compiled'

    @property
    def reach(self) -> float:
        """Return the straight arm's length, base to tip [m]."""
        return self.scenario.arm.l1 + self.scenario.arm.l2

    @property
    def phase(self) -> str:
        """Return the current segment kind: rest, accelerate, cruise, release, stop, return."""
        return self._segment.kind

    @property
    def released(self) -> bool:
        """Whether the base is free now, with no actuator torque."""
        return self._segment.coefficients is None

    @property
    def state(self) -> tuple:
        """Return the current state ``(theta, beta, x_h, theta', beta', x_h')``."""
        return self._stepper.y

    def set_target(self, preload: float) -> None:
        """Set the tensor motor's target compression [m], within its travel."""
        check_range('preload setpoint', 'm', preload, 0.0, self.scenario.linkage.max_preload)
        self.target = float(preload)

    def set_locked(self, locked: bool) -> None:
        """Lock or free the linkage from now on."""
        self.locked = bool(locked)
        self._stepper.set_rhs(self._rhs())

    @property
    def closed(self) -> bool:
        """
        Whether the linkage is within its structural flex now: ``|beta| <= T_i / k``.

        A locked linkage counts as closed (the bolts hold it); a free one with the faces
        apart does not.
        """
        if self.locked:
            return True
        row = self.current()
        threshold = row[SAMPLE_FIELDS.index('threshold')]
        flex = threshold / self.scenario.linkage.structural_stiffness
        return abs(row[SAMPLE_FIELDS.index('beta')]) <= flex * (1.0 + 1e-9)

    def request_lock(self, locked: bool) -> bool:
        """
        Lock or free the linkage; a lock while it is open waits until it has closed.

        A bolt cannot go in while the faces are apart: locking an open linkage would snap
        it onto the structural spring from its rotation. The lock is deferred to the first
        integration step that ends with the linkage within its structural flex (checked
        after every step of :meth:`advance`). Freeing it is immediate.

        Returns
        -------
        bool
            Whether the request took effect now (False: deferred).

        """
        if not locked or self.closed:
            self.lock_pending = None
            self.set_locked(locked)
            return True
        self.lock_pending = True
        return False

    def set_scenario(self, scenario: Scenario) -> None:
        """
        Replace the physical parameters from now on, keeping the state (e.g. a new payload).

        The preload and lock stay as they are; a new arm geometry shapes the next cycle.
        """
        self.motion.start_angle(scenario.arm.l1 + scenario.arm.l2)
        if scenario.linkage.max_preload < self.preload:
            raise ParameterError('linkage.max_preload', 'm', scenario.linkage.max_preload,
                                 f'[{self.preload:g}, {scenario.linkage.spring_free_length:g})',
                                 'below the preload the spring holds now')
        self.scenario = scenario
        self._dynamics = ArmDynamics(scenario)
        self.motor = TensorMotor(scenario.motor, scenario.linkage.max_preload)
        self.target = min(self.target, scenario.linkage.max_preload)
        self._stepper.set_rhs(self._rhs())

    def set_motion(self, motion: MotionSettings) -> None:
        """Replace the cycle timing; it applies from the next cycle."""
        motion.start_angle(self.reach)
        self.motion = motion

    def start_cycle(self, rest: bool = False) -> bool:
        """
        Start a cycle if the arm waits at rest; return whether it did.

        With ``rest`` the cycle begins with its rest (``motion.rest_time``), so whoever
        reads the plan (the preload controller) knows the approach that long ahead;
        without, the approach starts now.
        """
        if self._segment.kind != 'wait':
            return False
        self._begin_cycle(skip_rest=not rest)
        return True

    def reset(self) -> None:
        """
        Put the arm at rest in the start pose, head at rest, linkage closed, from now on.

        The closed linkage starts at its static flex under the distal weight (zero in a
        horizontal plane).

        Time goes on (a simulated clock never runs backwards). With ``auto_cycle`` a new
        cycle starts with its rest; otherwise the arm waits for :meth:`start_cycle`.
        """
        theta0 = self.motion.start_angle(self.reach)
        self._stepper = None
        self._y_reset = (theta0, self._rest_flex(theta0), 0.0, 0.0, 0.0, 0.0)
        if self.auto_cycle:
            self._begin_cycle(skip_rest=False)
        else:
            self._wait()
        self._ratio = int(round(self.sampling.fine_rate / self.sampling.coarse_rate))
        self._next_index = math.floor(self.t * self.sampling.fine_rate) + 1

    def _rest_flex(self, theta: float) -> float:
        """
        Return the closed linkage's static flex [rad] under the distal side's weight at rest.

        Starting straight instead would let the weight's moment come on as a step, and the
        linkage ring to twice its static flex: past a threshold set with a margin below 2.
        """
        p = self._dynamics.rhs_parameters(preload=self.preload, locked=self.locked)
        beta = 0.0
        for _ in range(20):  # a contraction by g a / k (~1e-4): converged after a few
            beta = -p['ga'] * math.sin(theta + beta) / p['k_struct']
        return beta

    # -- stepping ----------------------------------------------------------------------

    def advance(self, t_end: float) -> SampleBlock:
        """
        Integrate up to ``t_end`` [s] and return the samples of both grids on the way.

        Parameters
        ----------
        t_end
            Time to reach [s], not before the current time.

        Returns
        -------
        SampleBlock
            Samples with times in ``(t_before, t_end]``, in time order.

        """
        times: List[float] = []
        near_flags: List[bool] = []
        coarse_flags: List[bool] = []
        rows: List[np.ndarray] = []
        margin = self.sampling.contact_margin
        while self.t < t_end:
            stepper = self._stepper
            near = stepper.k1[9] > -margin
            seg = self._segment
            limit = t_end if seg.kind in ('cruise', 'wait') else min(t_end, seg.t1)
            stepper.step(limit, self.sampling.contact_max_step if near else None)
            t_stop = stepper.t
            contact = seg.coefficients is not None and stepper.k1[9] > 0.0
            if contact:
                t_stop = self._contact_time(stepper)
            near = near or stepper.k1[9] > -margin
            self._emit(times, near_flags, coarse_flags, rows, stepper, t_stop, near)
            self.t = t_stop
            if contact:
                self._release(stepper.interpolate(t_stop))
            else:
                self._move_motor(stepper.previous[0], self.t)
                self._after_step()
            if self.lock_pending and self.closed:
                self.lock_pending = None
                self.set_locked(True)
        values = np.array(rows, dtype=float).reshape(len(rows), len(SAMPLE_FIELDS))
        return SampleBlock(np.array(times, dtype=float), np.array(near_flags, dtype=bool),
                           np.array(coarse_flags, dtype=bool), values)

    def current(self) -> np.ndarray:
        """Return the :data:`SAMPLE_FIELDS` row at the current time."""
        return self._row(self._stepper.y, self._stepper.k1)

    # -- internals -----------------------------------------------------------------------

    def _rhs(self):
        drive = None if self.released else self._segment.tracking_plan(_KP, _KD)
        if self._kernel is not None:
            return self._kernel.derivative_function(self._dynamics, preload=self.preload,
                                                    locked=self.locked, drive=drive)
        return self._dynamics.derivative_function(preload=self.preload, locked=self.locked,
                                                  drive=drive)

    def _start(self, y: tuple) -> None:
        """(Re)start the integration at the current time from state ``y``."""
        self._stepper = Integrator(self._rhs(), self.t, y, self.options)

    def _begin_cycle(self, skip_rest: bool, count: bool = True) -> None:
        settings = replace(self.motion, rest_time=0.0) if skip_rest else self.motion
        if not count:
            # A held rest: at least HOLD_REST long, so a short (or zero) rest_time does not
            # start over at every step.
            settings = replace(settings, rest_time=max(settings.rest_time, HOLD_REST))
        self.plan = approach_plan(settings, self.reach, self.t)
        self.plan_version += 1
        self.cycle += 1 if count else 0
        self._segment = self.plan.segments[0] if not skip_rest else self.plan.segments[1]
        self._start(self._y_reset if self._stepper is None else self._stepper.y)

    def _wait(self) -> None:
        theta0 = self.motion.start_angle(self.reach)
        self._segment = Segment('wait', self.t, math.inf, (theta0, 0.0, 0.0, 0.0, 0.0, 0.0))
        self.plan = MotionPlan((self._segment,))
        self.plan_version += 1
        self._start(self._y_reset if self._stepper is None else self._stepper.y)

    def _contact_time(self, stepper: Integrator) -> float:
        """Locate the first contact inside the last step by bisection on the interpolant."""
        tip = self._dynamics.tip_position

        def gap(t: float) -> float:
            y = stepper.interpolate(t)
            return tip(y[0], y[1])[1] - y[2]

        lo, hi = stepper.previous[0], stepper.t
        if gap(lo) > 0.0:
            return lo
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            if gap(mid) > 0.0:
                hi = mid
            else:
                lo = mid
        return lo

    def _release(self, y_contact: tuple) -> None:
        """Release the base at first contact and restart the integration there, as offline."""
        self.contacts += 1
        end = self.t + self.motion.release_time
        self._segment = Segment('release', self.t, end, None)
        # Until the release ends the plan after it is the nominal one (sized for an arm
        # leaving at cruise rate); the real one follows from the state at the end.
        nominal = after_release_plan(self.motion, self.reach, end, 0.0,
                                     self.motion.cruise_rate(self.reach))
        self.plan = MotionPlan((self._segment,) + nominal.segments)
        self.plan_version += 1
        self._start(y_contact)

    def _after_step(self) -> None:
        seg = self._segment
        if seg.kind in ('cruise', 'wait') or self.t < seg.t1:
            return
        if seg.kind == 'rest' and self.hold_at_rest:
            # Held (the preload is not in place, or no controller answers): the rest starts
            # over from now, with a new plan, instead of the approach.
            self.holds += 1
            self._begin_cycle(skip_rest=False, count=False)
            return
        if seg.kind == 'release':
            y = self._stepper.y
            self.plan = after_release_plan(self.motion, self.reach, self.t, y[0], y[3])
            self.plan_version += 1
            self._segment = self.plan.segments[0]
            self._stepper.set_rhs(self._rhs())
            return
        index = self.plan.segments.index(seg)
        if index + 1 < len(self.plan.segments):
            # Driven to driven (the release is left above): the drive follows the next one.
            self._segment = self.plan.segments[index + 1]
            self._stepper.set_rhs(self._rhs())
        elif self.auto_cycle:
            self._begin_cycle(skip_rest=False)
        else:
            self._wait()

    def _move_motor(self, t0: float, t1: float) -> None:
        if self.preload == self.target:
            return
        motor = self.motor
        position = motor.step_towards(motor.position_for(self.preload),
                                      motor.position_for(self.target), t1 - t0)
        self.preload = min(max(position * motor.metres_per_radian, 0.0),
                           self.scenario.linkage.max_preload)
        if abs(self.preload - self.target) < 1e-12:
            self.preload = self.target
        self._stepper.set_rhs(self._rhs())

    def _row(self, y, k) -> np.ndarray:
        head = self.scenario.head
        neck = head.neck_stiffness * y[2] + head.neck_damping * y[5]
        return np.array((y[0], y[1], y[2], y[3], y[4], y[5], k[5], k[6], k[7], k[8], k[9],
                         k[10], self.preload, neck))

    def _emit(self, times: list, near_flags: list, coarse_flags: list, rows: list,
              stepper: Integrator, t_stop: float, near: bool) -> None:
        """
        Append the grid samples in ``(last sample, t_stop]`` from the step's interpolant.

        Both grids are one: the coarse rate divides the fine rate, so a coarse sample is
        every ``ratio``-th fine one. In a step with either end within the margin every fine
        time is looked at and kept if the tip is within the margin there (or it is a coarse
        time): which samples are fine then depends on where the tip is, not on where the
        steps (and with them the chunks of :meth:`advance`) happen to end.
        """
        s = self.sampling
        ratio = self._ratio
        margin = s.contact_margin
        k = self._next_index
        if not near:
            k = -(-k // ratio) * ratio
        step = 1 if near else ratio
        while k / s.fine_rate <= t_stop:
            t = k / s.fine_rate
            if t >= stepper.t:
                y, kk = stepper.y, stepper.k1
            else:
                y = stepper.interpolate(t)
                kk = stepper.rhs(t, y)
            fine = near and kk[9] > -margin
            coarse = k % ratio == 0
            if fine or coarse:
                times.append(t)
                near_flags.append(fine)
                coarse_flags.append(coarse)
                rows.append(self._row(y, kk))
            k += step
        # Past every sample taken and every fine index up to t_stop, by the loop's own test
        # (k / rate <= t_stop): t_stop * rate rounds either way, and a floor of it that
        # lands on an index the loop found beyond t_stop would skip that sample for good
        # (seen: 5 coarse samples missing at 0.226-0.234 s, t_stop just below each).
        done = math.floor(t_stop * s.fine_rate)
        while done / s.fine_rate > t_stop:
            done -= 1
        while (done + 1) / s.fine_rate <= t_stop:
            done += 1
        self._next_index = max(self._next_index, k - step + 1, done + 1)
