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

"""The simulated arm's interlock and watchdog policy, ROS-free: each rule and its report."""

import math

import pytest
from safe_linkage.core.errors import ParameterError
from safe_linkage.core.hold import HoldPolicy, HoldSettings, Readiness, RUNNING, WAIT_WARN
from safe_linkage.core.levels import ERROR, OK, WARN

PLAN = 12.5   # the present plan's stamp [s]


def policy(**settings) -> HoldPolicy:
    hold = HoldPolicy(HoldSettings(**settings))
    hold.on_plan(PLAN)
    return hold


def test_nothing_holds_without_a_controller_or_setpoints():
    hold = policy()
    decision = hold.decide(now=100.0, controller_present=False, at_rest=True)
    assert decision == RUNNING
    assert not decision.hold_at_rest and not decision.apply_lock
    assert hold.refusal(controller_present=False) == ''
    assert math.isnan(hold.values(100.0, False)['setpoint_age_s'])


def test_interlock_waits_for_a_first_readiness_then_for_the_present_plan():
    hold = policy()
    first = hold.decide(0.0, controller_present=True, at_rest=True)
    assert (first.level, first.holding, first.hold_at_rest) == (WARN, True, True)
    assert first.message == ('holding at rest before the approach: waiting for '
                             'preload_controller/ready')
    hold.on_readiness(Readiness(WARN, 'moving the motor', PLAN - 3.0))
    stale = hold.decide(0.0, True, True)
    assert stale.message.endswith('on the present plan (on the last: moving the motor)')
    hold.on_readiness(Readiness(OK, 'preload in place', PLAN - 3.0))
    # An OK on an older plan says nothing of the present one, and is not quoted.
    assert hold.interlock(True) == 'waiting for preload_controller/ready on the present plan'
    hold.on_readiness(Readiness(OK, 'preload in place', PLAN))
    assert hold.decide(0.0, True, True) == RUNNING


def test_a_hold_outside_the_rest_holds_without_reporting_it():
    hold = policy()
    decision = hold.decide(0.0, controller_present=True, at_rest=False)
    # The simulator holds at its next rest; until then the cycle runs and says so.
    assert decision.hold_at_rest and (decision.level, decision.holding) == (OK, False)


def test_a_refused_motion_is_error_and_refuses_a_start():
    hold = policy()
    hold.on_readiness(Readiness(ERROR, 'payload beyond the preload range', PLAN))
    decision = hold.decide(0.0, True, True)
    assert decision.level == ERROR
    assert decision.message == ('holding at rest before the approach: preload_controller: '
                                'payload beyond the preload range')
    assert hold.refusal(True) == 'refused: preload_controller: payload beyond the preload range'
    assert hold.values(0.0, True)['ready'] == 'ERROR'


def test_interlock_off_ignores_the_controller():
    hold = policy(interlock=False)
    hold.on_readiness(Readiness(ERROR, 'refused', PLAN))
    assert hold.decide(0.0, True, True) == RUNNING
    assert hold.refusal(True) == ''


def test_watchdog_after_the_timeout_only_and_before_the_interlock():
    hold = policy(setpoint_timeout=0.5)
    hold.on_setpoint(10.0)
    assert hold.watchdog(10.5) == ''   # the timeout itself still passes
    decision = hold.decide(10.75, controller_present=True, at_rest=False)
    assert (decision.level, decision.holding, decision.hold_at_rest) == (ERROR, True, True)
    assert decision.message == ('no tensor_motor/setpoint for 0.75 s (setpoint_timeout 0.5 s): '
                                'the arm is held at rest at the end of the cycle')
    assert hold.hold_reason(10.75, True) == decision.message
    assert hold.values(10.75, True)['setpoint_age_s'] == pytest.approx(0.75, abs=1e-12)
    hold.on_setpoint(10.8)
    assert hold.watchdog(10.9) == ''


def test_deferred_lock_is_reported_then_applied_once_locked():
    hold = policy()
    waiting = hold.decide(0.0, False, True, lock_deferred=True, locked=False)
    assert waiting.level == OK and waiting.message == 'lock deferred until the linkage closes'
    assert not waiting.apply_lock
    applied = hold.decide(0.0, False, True, lock_deferred=True, locked=True)
    assert applied.apply_lock and applied.message == 'running'
    # A hold outranks the deferred lock's note.
    held = hold.decide(0.0, True, True, lock_deferred=True, locked=False)
    assert held.level == WARN and held.message.startswith('holding at rest')


def test_start_wait_warns_after_wait_warn():
    early = HoldPolicy.waiting('waiting for impact_monitor', WAIT_WARN)
    assert (early.level, early.message, early.holding) == (
        OK, 'starting: waiting for impact_monitor', True)
    late = HoldPolicy.waiting('waiting for impact_monitor', WAIT_WARN + 1.0)
    assert (late.level, late.message) == (WARN, 'not started after 6 s: waiting for '
                                                'impact_monitor')


@pytest.mark.parametrize('timeout', [0.0, 0.049, 61.0, math.nan])
def test_settings_refuse_a_timeout_out_of_range(timeout):
    with pytest.raises(ParameterError, match=r'setpoint_timeout = .* s is invalid; valid '
                                             r'range: \[0.05, 60\] s'):
        HoldSettings(setpoint_timeout=timeout)


def test_decision_is_frozen():
    with pytest.raises(AttributeError):
        RUNNING.level = ERROR
