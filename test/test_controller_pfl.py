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
The preload controller's ISO/TS 15066 permissible speed on a real graph, each node a process.

``arm_sim`` holds the reference arm (1 kg) at rest; ``preload_controller`` with
``pfl_region`` publishes the permissible speed by both methods and goes WARN while the
planned impact speed (``impact.speed``, 2 m/s) exceeds it. The energy model's speed is
worked here by hand from the standard's formula and the issue's values; the simulated one
is checked by two independent runs of the offline model, just under it and one search
tolerance over it.
"""

import math

import pytest
from safe_linkage.core.impact import simulate
from safe_linkage.core.scenario import load_scenario
from safe_linkage.nodes import topics
from std_msgs.msg import Float64
from test_controller_graph import Listener, OK, start, WARN

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

#: The search's final bracket [m/s] (studies/permissible.py, SEARCH_TOLERANCE).
TOLERANCE = 0.005


def energy_model_by_hand():
    """
    Return v_rel,max of Annex A.3 for the reference arm with 1 kg, skull and forehead [m/s].

    M = m1 + m2 = 6 kg (no extra proximal mass), m_L = 1 kg: m_R = M/2 + m_L = 4 kg;
    m_H = 4.4 kg, k = 150 N/mm, F_max = 130 N; p_max A = 110 N/cm² x 4 cm² = 440 N is
    larger, so the force governs.
    """
    m_r = 6.0 / 2.0 + 1.0
    mu = 1.0 / (1.0 / 4.4 + 1.0 / m_r)
    return 130.0 / math.sqrt(mu * 150e3)


def values_of(status):
    return status[2]


def test_the_permissible_speed_is_published_and_a_faster_plan_is_warn(tmp_path, graph,
                                                                      procs):
    listen = Listener(graph)
    simulated = graph.collect(Float64, '/preload_controller/permissible_speed',
                              topics.STATE_QOS, lambda m: m.data)
    energy = graph.collect(Float64, '/preload_controller/permissible_speed_energy_model',
                           topics.STATE_QOS, lambda m: m.data)
    scenario = ['arm.payload:=1.0']
    start(procs, tmp_path, 'preload_controller', 'use_sim_time:=true', 'payload_mass:=1.0',
          'pfl_region:=skull_forehead', *scenario)
    start(procs, tmp_path, 'arm_sim', 'auto_cycle:=false', *scenario)
    assert graph.spin_until(lambda: energy and simulated, timeout=180), (energy, simulated)
    assert energy[-1] == pytest.approx(energy_model_by_hand(), rel=1e-12)
    # The simulated speed is for the linkage the controller's status names: free at the
    # present preload (at rest, the floor).
    assert graph.spin_until(lambda: any(
        values_of(s).get('permissible_speed_mps') not in (None, 'nan')
        and float(values_of(s)['permissible_speed_mps']) == simulated[-1]
        for s in listen.statuses('preload_controller')), timeout=60)
    status = next(s for s in reversed(listen.statuses('preload_controller'))
                  if values_of(s).get('permissible_speed_mps') not in (None, 'nan')
                  and float(values_of(s)['permissible_speed_mps']) == simulated[-1])
    level, message, values = status
    assert values['pfl_region'] == 'skull_forehead'
    assert values['permissible_speed_locked'] == 'false'
    preload = float(values['permissible_speed_preload_m'])
    speed = simulated[-1]
    print(f'permissible: {speed:.4f} m/s simulated (free at {1e3 * preload:.3f} mm), '
          f'{energy[-1]:.4f} m/s by the energy model; {message}')
    base = load_scenario('reference_arm', {'arm.payload': 1.0, 'linkage.locked': False,
                                           'linkage.preload': preload})
    under = simulate(base.with_overrides({'impact.speed': speed})).summary
    over = simulate(base.with_overrides({'impact.speed': speed + TOLERANCE})).summary
    assert under.peak_force_n <= 130.0 < over.peak_force_n, (under.peak_force_n,
                                                             over.peak_force_n)
    # The plan (2 m/s) exceeds both: WARN, naming both speeds.
    assert float(values['planned_speed_mps']) == 2.0
    assert level == WARN, message
    assert 'planned impact speed 2 m/s exceeds the permissible speed of the energy model ' \
           'and the simulation' in message
    assert f'{energy[-1]:.3f} m/s by the ISO/TS 15066 energy model' in message
    assert f'{speed:.3f} m/s by simulation' in message

    # A slower plan within both: the WARN is gone (the speeds stay in the values).
    (result,) = graph.set_parameters('preload_controller', **{'impact.speed': 0.2})
    assert result.successful, result.reason
    assert graph.spin_until(lambda: listen.last('preload_controller')[0] == OK
                            and listen.last('preload_controller')[2].get(
                                'planned_speed_mps') == '0.2', timeout=60), \
        listen.last('preload_controller')
    # Between the two: over the energy model alone, named alone.
    (result,) = graph.set_parameters('preload_controller', **{'impact.speed': 0.5})
    assert result.successful, result.reason
    assert graph.spin_until(lambda: listen.last('preload_controller')[0] == WARN and (
        'planned impact speed 0.5 m/s exceeds the permissible speed of the energy model ('
        in listen.last('preload_controller')[1]), timeout=60), listen.last('preload_controller')

    # A region not in the file is refused, naming the parameter; the region stays.
    (result,) = graph.set_parameters('preload_controller', pfl_region='elbow')
    assert not result.successful
    assert "pfl_region = 'elbow' is invalid" in result.reason and "'face'" in result.reason
    assert graph.get_parameters('preload_controller', 'pfl_region') == \
        {'pfl_region': 'skull_forehead'}
    # No region: nothing is judged, the status is OK again.
    (result,) = graph.set_parameters('preload_controller', pfl_region='')
    assert result.successful, result.reason
    assert graph.spin_until(lambda: listen.last('preload_controller')[0] == OK
                            and listen.last('preload_controller')[2].get('pfl_region') == '',
                            timeout=60), listen.last('preload_controller')
