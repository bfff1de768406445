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
The impact monitor's ISO/TS 15066 verdict, on a real graph: the monitor and a feeder process.

The feeder (``monitor_feeder.py``) publishes half-sine impacts of known peak force. The
expectations are worked here by hand from the standard's values as the issue gives them
(skull and forehead: 130 N, temple 110 N/cm², k = 150 N/mm, no transient values; chest:
140 N, sternum 120 N/cm², transient 2 ×), never with the assessment's own code.
"""

import math

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
from support import monitor_feeder
from test_monitor_feeds import feeder_process, flat, listen, report_of, start_pair

pytestmark = [pytest.mark.slow, pytest.mark.e2e]

AREA = 4.0e-4  # m², the monitor's default pfl_contact_area (the reference arm's cover)
OK, WARN = DiagnosticStatus.OK[0], DiagnosticStatus.WARN[0]
# HIC of these 10 g pulses is about 1: far below these limits, so only the PFL verdict can
# raise an impact's level.
HIC_LIMITS = ('hic36_warn:=1000.0', 'hic36_error:=2000.0')


def peak_of(run):
    """Return the largest force sample the feeder sends in the run [N]."""
    return float(np.max(monitor_feeder.samples(run)[1]))


def prasad_mertz(hic):
    """p(AIS >= 3) = 1 / (1 + exp(3.39 + 200 / HIC - 0.00372 HIC)), as the issue writes it."""
    return 1.0 / (1.0 + math.exp(3.39 + 200.0 / hic - 0.00372 * hic))


def rejected(graph, **values):
    """Set parameters that must be refused; return the reason."""
    (result,) = graph.set_parameters('impact_monitor', **values)
    assert not result.successful, values
    return result.reason


def test_every_report_carries_the_verdict_and_an_impact_over_the_limits_is_warn(
        tmp_path, graph, procs):
    runs = [{'t0': 1.0, 'peak_force': 100.0, 'peak_g': 10.0},
            {'t0': 2.0, 'peak_force': 200.0, 'peak_g': 10.0}]
    reports, status = listen(graph)
    _, feeder = start_pair(tmp_path, graph, procs, {'runs': runs}, *HIC_LIMITS)
    assert graph.spin_until(lambda: len(flat(reports)) >= 2, timeout=120), \
        [x['message'] for x in flat(reports)]
    under, over = (report_of(reports, r) for r in runs)
    for rep, run in ((under, runs[0]), (over, runs[1])):
        force = peak_of(run)
        print(rep['message'])
        assert rep['peak_force_n'] == pytest.approx(force, rel=1e-12)
        assert rep['pfl.region'] == 'skull_forehead' and rep['pfl.area'] == 'temple'
        assert rep['pfl.contact'] == 'transient'
        # The head's rule, said every time: not permissible, against the quasi-static
        # values unchanged (no 2x), and no transient limit at all.
        assert rep['pfl.verdict'] == 'not permissible'
        assert rep['pfl.transient_permissible'] is False
        assert 'not permissible' in rep['pfl.transient_rule']
        assert rep['pfl.limits_basis'] == 'quasi-static'
        assert rep['pfl.transient_force_limit_n'] == ''
        assert rep['pfl.force_limit_n'] == 130.0
        assert rep['pfl.pressure_limit_pa'] == pytest.approx(110e4, rel=1e-15)
        assert rep['pfl.contact_area_m2'] == AREA
        assert 'configured' in rep['pfl.contact_area_source']
        # By hand: F / 130 N; F / A against 110 N/cm²; F² / (2k) against 130² / (2k), 130 N
        # being below 110 N/cm² x 4 cm² = 440 N.
        assert rep['pfl.force_ratio'] == pytest.approx(force / 130.0, rel=1e-12)
        assert rep['pfl.peak_pressure_pa'] == pytest.approx(force / AREA, rel=1e-12)
        assert rep['pfl.pressure_ratio'] == pytest.approx(force / AREA / 110e4, rel=1e-12)
        assert rep['pfl.energy_j'] == pytest.approx(force ** 2 / 3e5, rel=1e-12)
        assert rep['pfl.energy_limit_j'] == pytest.approx(130.0 ** 2 / 3e5, rel=1e-12)
        assert 0.0 < rep['hic36'] < 10.0
        assert rep['ais3_risk'] == pytest.approx(prasad_mertz(rep['hic36']), rel=1e-9)
        assert 'ISO/TS 15066 skull_forehead: not permissible' in rep['message']
    assert under['pfl.within_limits'] is True and under['level'] == OK, under['message']
    assert 'within its quasi-static limits' in under['message']
    assert over['pfl.within_limits'] is False and over['level'] == WARN, over['message']
    assert 'over its quasi-static limits' in over['message']
    assert 'over them (force 1.54 × its limit)' in over['pfl.reason']
    # /diagnostics says the same of the last impact, WARN, with the verdict.
    assert graph.spin_until(lambda: any(
        s.get('impact_monitor: last impact', {}).get('pfl.within_limits') is False
        for s in status), timeout=30)
    last = [s['impact_monitor: last impact'] for s in status
            if 'impact_monitor: last impact' in s][-1]
    assert last['level'] == WARN and last['pfl.verdict'] == 'not permissible'
    assert 'over its quasi-static limits' in last['message']

    # Refusals name the parameter, the value and what is valid; nothing changes.
    reason = rejected(graph, pfl_region='elbow')
    assert "pfl_region = 'elbow' is invalid" in reason and "'skull_forehead'" in reason
    assert "'face'" in reason and 'iso_ts_15066.yaml' in reason
    reason = rejected(graph, pfl_area='knee')
    assert "pfl_area = 'knee' is invalid" in reason and "'temple'" in reason
    reason = rejected(graph, pfl_limits=str(tmp_path / 'missing.yaml'))
    assert 'pfl_limits' in reason and 'missing.yaml' in reason
    site = tmp_path / 'site.yaml'
    from safe_linkage.core.pfl import resolve_limits
    site.write_text(resolve_limits().read_text().replace(
        'force_limit_n: 65', 'force_limit_n: -65'))
    reason = rejected(graph, pfl_limits=str(site))
    assert 'pfl_limits' in reason
    assert 'regions.face.force_limit_n = -65 N is invalid; valid range: (0, 10000] N' in reason
    reason = rejected(graph, pfl_contact_area=1.0)
    assert 'pfl_contact_area' in reason
    assert graph.get_parameters('impact_monitor', 'pfl_region', 'pfl_area', 'pfl_limits',
                                'pfl_contact_area') == {
        'pfl_region': '', 'pfl_area': '', 'pfl_limits': '', 'pfl_contact_area': AREA}

    # A region that permits transient contact: held to twice its quasi-static values.
    (result,) = graph.set_parameters('impact_monitor', pfl_region='chest')
    assert result.successful, result.reason
    feeder.stop()
    run = {'t0': 3.0, 'peak_force': 200.0, 'peak_g': 10.0}
    procs.append(feeder_process(tmp_path, {'runs': [run]}, name='feeder2'))
    assert graph.spin_until(lambda: len(flat(reports)) >= 3, timeout=120), \
        [x['message'] for x in flat(reports)]
    chest = report_of(reports, run)
    force = peak_of(run)
    print(chest['message'])
    assert chest['pfl.region'] == 'chest' and chest['pfl.area'] == 'sternum'
    assert chest['pfl.limits_basis'] == 'transient'
    assert chest['pfl.force_limit_n'] == 280.0 and chest['pfl.transient_force_limit_n'] == 280.0
    assert chest['pfl.pressure_limit_pa'] == pytest.approx(240e4, rel=1e-15)
    assert chest['pfl.force_ratio'] == pytest.approx(force / 280.0, rel=1e-12)
    assert chest['pfl.verdict'] == 'within limits' and chest['pfl.within_limits'] is True
    assert chest['level'] == OK, chest['message']
