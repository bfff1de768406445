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

"""The linkage equations against the specification's closed forms and Table 4."""

import math

from hypothesis import given, strategies as st
import pytest
from safe_linkage.core.errors import ParameterError
from safe_linkage.core.linkage import (
    axial_separating_force, effective_preload_force, holding_torque, linkage_potential_energy,
    LinkageLaw, post_threshold_stiffness, preload_force, restoring_torque, spring_compression,
    stop_cause, stop_opening, TensorMotor, threshold_torque)
from safe_linkage.core.scenario import Linkage, Motor
from scipy.integrate import quad

K_S = 44.0e3      # N/m, prototype spring
R = 0.028         # m
K_STRUCT = 7.4e4  # N·m/rad

# Table 4, theoretical columns: x_so [mm] -> threshold [N·m]; stiffness 34.5 N·m/rad.
TABLE_4 = [(1, 1.23), (3, 3.70), (5, 6.16), (7, 8.62)]


@pytest.mark.parametrize('x_mm, threshold', TABLE_4)
def test_table_4_threshold(x_mm, threshold):
    # Published to two decimals: half a unit in the last place.
    t_i = threshold_torque(R, preload_force(K_S, x_mm * 1e-3))
    assert t_i == pytest.approx(threshold, abs=0.005)


@pytest.mark.parametrize('x_mm, threshold', TABLE_4)
def test_table_4_stiffness_after_threshold(x_mm, threshold):
    f_si = preload_force(K_S, x_mm * 1e-3)
    assert post_threshold_stiffness(f_si, K_S, R, 0.0) == pytest.approx(34.5, abs=0.05)
    law = LinkageLaw(Linkage(preload=x_mm * 1e-3))
    assert law.initial_stiffness == pytest.approx(34.5, abs=0.05)
    assert law.threshold == pytest.approx(threshold, abs=0.005)


def test_holding_torque_is_equation_5_and_its_slope_equation_6():
    f_si = preload_force(K_S, 0.02)
    for beta in (0.0, 0.1, 0.4, 1.0):
        expected = f_si * R * math.cos(beta / 2) + K_S * R * R * math.sin(beta)
        assert holding_torque(f_si, K_S, R, beta) == pytest.approx(expected, rel=1e-14)
        step = 1e-6
        slope = (holding_torque(f_si, K_S, R, beta + step)
                 - holding_torque(f_si, K_S, R, beta - step)) / (2 * step)
        assert post_threshold_stiffness(f_si, K_S, R, beta) == pytest.approx(slope, rel=1e-6)


@pytest.mark.parametrize('preload', [0.0, 0.01, 0.06])
def test_restoring_torque_is_continuous_odd_and_follows_the_law(preload):
    f_si = K_S * preload
    beta_0 = R * f_si / K_STRUCT
    # Below the threshold: the structural spring.
    for beta in (0.0, 0.3 * beta_0, beta_0):
        assert restoring_torque(beta, f_si, K_S, R, K_STRUCT, False) == pytest.approx(
            K_STRUCT * beta, rel=1e-12, abs=1e-15)
    # Continuity at beta_0 (both sides within the local slope times the gap).
    eps = 1e-12
    below = restoring_torque(beta_0 - eps, f_si, K_S, R, K_STRUCT, False)
    above = restoring_torque(beta_0 + eps, f_si, K_S, R, K_STRUCT, False)
    assert abs(above - below) < 1e-6
    # Beyond: equation (5) shifted by beta_0, odd in beta.
    for b in (0.01, 0.2, 0.8):
        expected = f_si * R * math.cos(b / 2) + K_S * R * R * math.sin(b)
        got = restoring_torque(beta_0 + b, f_si, K_S, R, K_STRUCT, False)
        assert got == pytest.approx(expected, rel=1e-12)
        assert restoring_torque(-(beta_0 + b), f_si, K_S, R, K_STRUCT, False) == -got


def test_locked_linkage_is_the_structural_spring_alone():
    for beta in (-0.5, -1e-3, 0.0, 2e-3, 0.7):
        assert restoring_torque(beta, 500.0, K_S, R, K_STRUCT, True) == K_STRUCT * beta


def test_centrifugal_force_lowers_the_threshold():
    law = LinkageLaw(Linkage(preload=0.01))
    f_si = law.preload_force
    # Just beyond the lowered beta_0, the torque is the lowered threshold.
    f_c = 100.0
    beta_0 = R * (f_si - f_c) / K_STRUCT
    assert law.torque(beta_0, f_c) == pytest.approx(R * (f_si - f_c), rel=1e-12)
    assert effective_preload_force(f_si, 2 * f_si) == 0.0


@pytest.mark.parametrize('preload, locked, stop', [
    (0.0, False, math.inf), (0.02, False, math.inf), (0.02, True, math.inf),
    (0.02, False, 0.5), (0.05, False, 0.2)])
def test_potential_energy_is_the_integral_of_the_torque(preload, locked, stop):
    f_si = K_S * preload
    beta_0 = R * f_si / K_STRUCT
    for beta in (-0.6, -0.01, 1e-5, 0.3, 0.9):
        work, _ = quad(lambda b: restoring_torque(b, f_si, K_S, R, K_STRUCT, locked, stop=stop),
                       0.0, beta, points=[beta_0, -beta_0, beta_0 + stop, -beta_0 - stop],
                       limit=200, epsabs=1e-13, epsrel=1e-12)
        assert linkage_potential_energy(beta, f_si, K_S, R, K_STRUCT, locked,
                                        stop) == pytest.approx(work, rel=1e-9, abs=1e-12)


def test_preload_for_threshold_inverts_equation_2_and_checks_the_range():
    law = LinkageLaw(Linkage(preload=0.0, max_preload=0.06))
    assert law.preload_for_threshold(12.32) == pytest.approx(0.010, rel=1e-12)
    with pytest.raises(ParameterError, match=r'threshold torque .* N·m'):
        law.preload_for_threshold(80.0)


def test_screw_transmission_maps_one_turn_to_one_lead():
    motor = TensorMotor(Motor(transmission='screw', screw_lead=0.0015), max_preload=0.06)
    assert motor.preload_at(2 * math.pi) == pytest.approx(0.0015, rel=1e-12)
    assert motor.position_for(0.03) == pytest.approx(20 * 2 * math.pi, rel=1e-12)
    assert motor.travel == pytest.approx(40 * 2 * math.pi, rel=1e-12)


def test_worm_transmission_winds_drum_radius_per_worm_ratio():
    motor = TensorMotor(Motor(transmission='worm', drum_radius=0.012, worm_ratio=40.0),
                        max_preload=0.06)
    # 40 motor radians turn the drum one radian: 12 mm of cable.
    assert motor.preload_at(40.0) == pytest.approx(0.012, rel=1e-12)


def test_motor_speed_limit_and_travel():
    motor = TensorMotor(Motor(max_speed=10.0), max_preload=0.06)
    target = motor.position_for(0.05)
    assert motor.step_towards(0.0, target, 0.1) == pytest.approx(1.0)
    assert motor.step_towards(target - 0.5, target, 0.1) == target
    assert motor.step_towards(target, 0.0, 0.1) == pytest.approx(target - 1.0)
    assert motor.time_to_reach(0.0, target) == pytest.approx(target / 10.0)
    with pytest.raises(ParameterError, match='motor target position'):
        motor.step_towards(0.0, motor.travel + 1.0, 0.1)
    with pytest.raises(ParameterError, match=r'linkage.preload = 0.07 m'):
        motor.position_for(0.07)


SOLID = 0.066  # m, the default solid compression


@pytest.mark.parametrize('x_mm, opening, cause', [
    # 2 asin((66 - x) / 56): asin(6/56) = 0.1073489, asin(26/56) = 0.4828280.
    (60, 0.2146978, 'spring solid'),
    (40, 0.9656559, 'spring solid'),
    # (66 - 20) / 56 = 0.821: solid only at 110.5°, past the 90° rotation limit.
    (20, math.pi / 2, 'rotation limit'),
    # 56 mm of room: the spring never goes solid (2 r sin(b/2) <= 56 mm).
    (10, math.pi / 2, 'rotation limit'),
])
def test_stop_is_where_the_spring_goes_solid_or_the_rotation_limit(x_mm, opening, cause):
    x = x_mm * 1e-3
    # Hand values to 7 digits.
    assert stop_opening(x, SOLID, R, math.pi / 2) == pytest.approx(opening, abs=1e-7)
    assert stop_cause(x, SOLID, R, math.pi / 2) == cause
    if cause == 'spring solid':
        # At the stop the total compression is the solid one (rounding only).
        assert spring_compression(x, R, opening) == pytest.approx(SOLID, abs=1e-9)
    law = LinkageLaw(Linkage(preload=x))
    assert law.stop_opening == pytest.approx(opening, abs=1e-7) and law.stop_cause == cause


def test_beyond_the_stop_the_linkage_is_as_stiff_as_the_structure():
    x = 0.06
    f_si = K_S * x
    beta_0 = R * f_si / K_STRUCT
    stop = stop_opening(x, SOLID, R, math.pi / 2)
    at_stop = f_si * R * math.cos(stop / 2) + K_S * R * R * math.sin(stop)  # eq. (5)
    for extra in (0.0, 1e-4, 0.01, 0.3):
        got = restoring_torque(beta_0 + stop + extra, f_si, K_S, R, K_STRUCT, False, stop=stop)
        assert got == pytest.approx(at_stop + K_STRUCT * extra, rel=1e-12)
    # Just below the stop, equation (5) itself.
    b = 0.999 * stop
    assert restoring_torque(beta_0 + b, f_si, K_S, R, K_STRUCT, False, stop=stop) == (
        pytest.approx(f_si * R * math.cos(b / 2) + K_S * R * R * math.sin(b), rel=1e-12))


@given(st.floats(0.0, 0.06), st.floats(1e-6, 2 * math.pi))
def test_with_the_stop_the_torque_never_turns_round(x, beta):
    # Without a stop equation (5) is periodic: at 10 mm T(180°) = 0 and T(200°) < 0. With
    # it the torque stays positive and grows past the stop. Up to 90° T is concave
    # (T'' = -F r cos(b/2) / 4 - K r² sin b < 0), so T >= min(T(0), T(90°)).
    f_si = K_S * x
    beta_0 = R * f_si / K_STRUCT
    stop = stop_opening(x, SOLID, R, math.pi / 2)
    lower = restoring_torque(beta, f_si, K_S, R, K_STRUCT, False, stop=stop)
    higher = restoring_torque(beta + 1e-3, f_si, K_S, R, K_STRUCT, False, stop=stop)
    floor = min(K_STRUCT * beta, f_si * R, f_si * R * math.cos(math.pi / 4) + K_S * R * R)
    assert lower > 0.0 and lower >= floor * (1 - 1e-12)
    if beta >= beta_0 + stop:
        assert higher > lower


def test_without_a_stop_the_law_would_turn_round():
    # The reason for the stop: equation (5) alone changes sign past 180°.
    f_si = K_S * 0.01
    assert holding_torque(f_si, K_S, R, math.radians(200)) == pytest.approx(-13.94, abs=0.01)


def test_axial_separating_force_by_hand():
    # 2 kg hanging straight down, still: its weight, 2 * 9.80665 N, pulls the faces apart.
    assert axial_separating_force(2.0, 0.0, 0.5, 2.0 * 9.80665, 1.0) == pytest.approx(19.6133)
    # Pointing straight up it presses them together; horizontal, no axial weight.
    assert axial_separating_force(2.0, 0.0, 0.5, 2.0 * 9.80665, -1.0) == pytest.approx(-19.6133)
    # Spinning at 3 rad/s with the centre of mass 0.5 m out: 2 * 9 * 0.5 = 9 N.
    assert axial_separating_force(2.0, 3.0, 0.5) == pytest.approx(9.0, rel=1e-15)
    assert axial_separating_force(2.0, 3.0, 0.5, 19.6133, 0.5) == pytest.approx(
        9.0 + 9.80665, rel=1e-15)
    # A push adds to the preload force; a pull larger than it leaves none.
    assert effective_preload_force(44.0, -19.6133) == pytest.approx(63.6133, rel=1e-15)
    assert effective_preload_force(44.0, 50.0) == 0.0


@pytest.mark.parametrize('values, message', [
    ({'solid_compression': 0.08}, r'linkage.solid_compression = 0.08 m is invalid'),
    ({'max_preload': 0.07}, r'linkage.max_preload = 0.07 m is invalid.*past solid'),
    ({'max_rotation': 3.5}, r'linkage.max_rotation = 3.5 rad is invalid'),
])
def test_mechanism_limits_are_checked(values, message):
    with pytest.raises(ParameterError, match=message):
        Linkage(**values)
