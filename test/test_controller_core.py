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

"""The ROS-free preload controller: its payload latch, the payload it plans for, the watch."""

import pytest
from safe_linkage import load_scenario
from safe_linkage.core.levels import ERROR, OK, WARN
from safe_linkage.core.preload.controller import Controller
from safe_linkage.core.preload.settings import ControllerSettings
from safe_linkage.core.preload.watch import JointSample
from support.newton import approach_points, distal_loads, G

TRUTH_KG = 1.234
"""The payload the measured torques are made with [kg]; planned for as 1.24 kg (10 g up)."""

CONTROL_EVERY = 10
"""Samples per control step: 500 Hz joint_states, 50 Hz control."""


def controller(declared=0.0, replans=None):
    """Return a controller for the reference arm, its threshold high enough to stay closed."""
    scenario = load_scenario('reference_arm', {'arm.payload': declared})
    ctl = Controller(scenario, ControllerSettings(payload_mass=declared),
                     on_replan=None if replans is None else replans.append)
    ctl.take_threshold(40.0)
    return ctl


def measured(ctl, points, payload_kg):
    """Yield the samples of an arm carrying ``payload_kg``: torques from Newton's law."""
    arm = ctl.scenario.with_overrides({'arm.payload': payload_kg}).arm
    g = G if arm.plane == 'vertical' else 0.0
    for t, theta, rate, accel in points:
        torque, _ = distal_loads(arm, theta, rate, accel, 0.0, g, elements=400)
        yield JointSample(t, theta, rate, 0.0, -torque)


def run(ctl, samples, every=CONTROL_EVERY):
    """Forward every sample, with a control step every ``every`` and after the last."""
    for i, sample in enumerate(samples):
        assert ctl.take_sample(sample) is None   # closed and within the margin throughout
        if i % every == 0:
            ctl.step(sample)
    ctl.step(sample)


def accelerating(plan, points):
    """Return the points of the plan's acceleration (informative for the estimate)."""
    seg = plan.segments[1]
    return [p for p in points if seg.t0 < p[0] <= seg.t1]


def test_a_settled_estimate_is_planned_for_and_latched_when_the_window_unsettles():
    replans = []
    ctl = controller(replans=replans)
    assert ctl.fusion.planned_kg == 0.0 and len(replans) == 1   # built once at the start
    plan, points = approach_points(dt=0.002)
    ctl.take_plan(points, 0.0)
    assert ctl.schedule.approach
    run(ctl, measured(ctl, accelerating(plan, points), TRUTH_KG))
    assert ctl.estimate.settled
    assert ctl.estimate.mass_kg == pytest.approx(TRUTH_KG, abs=1e-3)
    # Planned for, 10 g up; the declared 0 kg disagrees by more than 0.2 kg: WARN.
    assert ctl.fusion.planned_kg == 1.24 and ctl.settled_kg == ctl.estimate.mass_kg
    assert ctl.fusion.level == WARN and 'declared 0.000 kg' in ctl.fusion.message
    assert ctl.planning.arm.payload == 1.24 and replans[-1].arm.payload == 1.24
    assert ctl.last_step.level == WARN and ctl.fusion.message in ctl.last_step.message
    # Samples of another payload spread the window (as near a contact; between two control
    # steps): it no longer settles, and the plan keeps the estimate that did, not the
    # declared 0 kg.
    settled_kg, count = ctl.settled_kg, len(replans)
    run(ctl, measured(ctl, accelerating(plan, points)[:150], 3.0), every=1000)
    assert not ctl.estimate.settled and abs(ctl.estimate.mass_kg - settled_kg) > 0.1
    assert ctl.settled_kg == settled_kg and ctl.fusion.planned_kg == 1.24
    assert len(replans) == count   # nothing to replan


def test_a_new_arm_forgets_the_latched_estimate():
    ctl = controller()
    plan, points = approach_points(dt=0.002)
    ctl.take_plan(points, 0.0)
    accel = accelerating(plan, points)
    run(ctl, measured(ctl, accel, TRUTH_KG))
    run(ctl, measured(ctl, accel[:150], 3.0), every=1000)
    assert not ctl.estimate.settled and ctl.fusion.planned_kg == 1.24
    # A scenario change (a parameter of the arm) starts the estimate again: the declared
    # payload is planned for until a new estimate settles.
    ctl.configure(ctl.settings, ctl.scenario.with_overrides({'arm.l2': ctl.scenario.arm.l2}))
    assert ctl.settled_kg is None and ctl.estimator.estimate().samples == 0
    assert ctl.fusion.planned_kg == 0.0 and ctl.planning.arm.payload == 0.0


def test_the_latched_arm_payload_raises_the_plan_and_replans():
    replans = []
    ctl = controller(declared=0.5, replans=replans)
    ctl.take_payload(0.6)   # within the 0.2 kg tolerance: planned for, as the largest
    assert ctl.fusion.planned_kg == 0.6 and ctl.fusion.level == OK
    assert [s.arm.payload for s in replans] == [0.5, 0.6]
    ctl.take_payload(2.0)   # beyond it: planned for, and both named
    assert ctl.fusion.planned_kg == 2.0 and ctl.fusion.level == WARN
    assert 'declared 0.500 kg' in ctl.fusion.message and 'arm/payload 2.000 kg' in \
        ctl.fusion.message
    ctl.take_payload(2.0)   # the same again: no replan
    assert len(replans) == 3 and ctl.planning.arm.payload == 2.0


def test_a_sample_finding_is_reported_at_once_with_the_steps_and_a_locked_arm_is_not_watched():
    ctl = controller()
    plan, points = approach_points(dt=0.002)
    ctl.take_plan(points, 0.0)
    t, theta, rate, _ = accelerating(plan, points)[10]
    k = ctl.scenario.linkage.structural_stiffness
    # A step 0.5 s behind the simulator (past lead_time 0.3 s): its WARN is a finding.
    first = ctl.step(JointSample(t, theta, rate), lag_s=0.5)
    assert [m for _, m in first.findings if m.startswith('control lags 0.500 s')]
    # Opened out of contact (|beta| far past the structural flex of 40 N·m): ERROR now,
    # with what the step found beside it, the worst first.
    found = ctl.take_sample(JointSample(t, theta, rate, 10 * 40.0 / k, 39.0))
    assert found.level == ERROR and found.message.startswith('linkage open out of contact')
    assert 'control lags 0.500 s' in found.message
    assert ctl.watch.overload.threshold_nm == pytest.approx(1.2 * 39.0)
    # Locked: no watch, no estimate.
    ctl.take_locked(True)
    samples = ctl.estimator.estimate().samples
    assert ctl.take_sample(JointSample(t, theta, rate, 10 * 40.0 / k, 39.0)) is None
    assert ctl.estimator.estimate().samples == samples
