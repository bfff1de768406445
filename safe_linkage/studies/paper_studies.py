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
The paper's theoretical studies, defined as cases of the model and the rows they give.

Each study builds its cases (a scenario plus the scenario keys it varies, so every CSV row
says exactly which scenario produced it), and turns the simulated results into rows. The
published figures quoted here are those the specification lists (model.md); every other
figure is this model's own. No parameter is fitted to a published number.
"""

from dataclasses import dataclass, field, replace
import math
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from safe_linkage.core.impact import ImpactResult
from safe_linkage.core.linkage import (LinkageLaw, post_threshold_stiffness,
                                       preload_for_threshold, preload_force, threshold_torque)
from safe_linkage.core.scenario import field_catalogue, Scenario

__all__ = [
    'Case', 'Grid', 'Plan', 'StudyData', 'FULL', 'QUICK',
    'PAPER_TABLE4', 'PAPER_MEASURED_STIFFNESS', 'PAPER_TESTBED_SPEED',
    'SUMMARY_COLUMNS',
    'key_column', 'uniform_arm',
    'linkage_law_rows', 'table4_rows', 'plans', 'permissible_speed_rows',
    'PERMISSIBLE_COLUMNS',
]

PAPER_TABLE4 = {0.001: (1.23, 34.5, 1.32), 0.003: (3.70, 34.5, 3.53),
                0.005: (6.16, 34.5, 6.30), 0.007: (8.62, 34.5, 8.26)}
"""The paper's Table 4 by x_so [m]: theoretical T_i [N·m], theoretical stiffness
[N·m/rad], measured T_i [N·m] (model.md, section 1)."""

PAPER_MEASURED_STIFFNESS = (37.1, 39.6)
"""Range of the stiffness measured on the prototype after the threshold [N·m/rad]."""

PAPER_TESTBED_SPEED = 1.4
"""Impact speed of the pendulum testbed the specification quotes ("about") [m/s]."""

SUMMARY_COLUMNS = ('peak_force [N]', 'peak_accel [m/s^2]', 'hic36 [-]', 'hic36_t1 [s]',
                   'hic36_t2 [s]', 'first_peak_force [N]', 'first_peak_accel [m/s^2]',
                   'threshold [N*m]', 'max_linkage_angle [rad]', 'contact_phases [-]',
                   'truncated [-]', 'figures_final [-]', 'stop_reached [-]')
"""Output columns of every simulated row, from the run's summary.

``truncated``: the run ends while the tip still presses on the head. ``figures_final``:
peak force, peak acceleration and HIC36 all come from contacts that ended within the run
(a later, cut-off contact cannot change them unless it grows past them)."""

_UNITS = {key: unit for key, (unit, _) in field_catalogue().items()}


def key_column(key: str) -> str:
    """Return the CSV column name of a scenario key: ``'cover.thickness [m]'``."""
    unit = _UNITS[key]
    return f'{key} [{unit.replace("²", "^2").replace("·", "*") or "-"}]'


@dataclass(frozen=True)
class Grid:
    """
    The sampling of every study: the full run, or a reduced one for tests.

    All lengths [m], masses [kg], speeds [m/s], torques [N·m], stiffnesses [N/m].
    """

    covers: Tuple[float, ...] = tuple(0.005 * i for i in range(1, 11))
    preloads: Tuple[float, ...] = (0.010, 0.020, 0.030, 0.060)
    positions: Tuple[float, ...] = (0.2, 0.4, 0.5, 0.6, 0.8)
    arm_masses: Tuple[float, ...] = (3.0, 6.0, 9.0, 12.0)
    payloads: Tuple[float, ...] = tuple(0.5 * i for i in range(9))
    payload_preloads: Tuple[float, ...] = (0.010, 0.020, 0.030, 0.060)
    speeds: Tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0)
    payload_covers: Tuple[float, ...] = (0.005, 0.010, 0.020, 0.040)
    spring_stiffnesses: Tuple[float, ...] = (5e3, 10e3, 20e3, 44e3, 80e3, 160e3)
    thresholds: Tuple[float, ...] = (1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 15.0, 20.0, 25.0)
    testbed_masses: Tuple[float, ...] = (0.0, 0.9, 2.7)
    testbed_preloads: Tuple[float, ...] = tuple(0.001 * i for i in range(1, 8))
    testbed_bands: bool = True
    history_preloads: Tuple[float, ...] = (0.010, 0.020, 0.030, 0.060)
    law_preloads: Tuple[float, ...] = (0.001, 0.003, 0.005, 0.007)
    law_angles_deg: Tuple[float, ...] = tuple(float(a) for a in range(0, 91))
    study_preload: float = 0.020
    payload_arm_mass: float = 6.0
    payload_position: float = 0.6
    payload_cover: float = 0.020
    pfl_payloads: Tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 4.0)
    pfl_regions: Tuple[str, ...] = ('skull_forehead', 'face')
    pfl_tolerance: float = 0.002


FULL = Grid()
"""Every study at the resolution of the report."""

QUICK = Grid(covers=(0.005, 0.030), preloads=(0.010, 0.060), positions=(0.4, 0.6),
             arm_masses=(6.0,), payloads=(0.0, 2.0), payload_preloads=(0.020,),
             speeds=(1.0, 2.0), payload_covers=(0.020,), spring_stiffnesses=(10e3, 44e3),
             thresholds=(2.0, 10.0), testbed_masses=(0.0, 2.7), testbed_preloads=(0.001, 0.007),
             testbed_bands=False,
             history_preloads=(0.010,), law_preloads=(0.001, 0.007),
             law_angles_deg=(0.0, 30.0, 60.0, 90.0), pfl_payloads=(0.0, 2.0),
             pfl_regions=('skull_forehead',), pfl_tolerance=0.05)
"""Two or so points per axis: the same code paths in a few seconds, for tests."""


@dataclass(frozen=True)
class Case:
    """
    One simulated case of a study.

    Parameters
    ----------
    series
        The curve the case belongs to (the figure's legend label).
    base
        Name of the scenario file it starts from.
    overrides
        The scenario keys the study sets, with their values (the CSV's input columns).
    scenario
        The validated scenario.

    """

    series: str
    base: str
    overrides: Dict[str, object]
    scenario: Scenario


@dataclass(frozen=True)
class StudyData:
    """The rows of one study, ready for its CSV, figure and text."""

    key: str
    columns: Tuple[str, ...]
    rows: List[Dict[str, object]]
    facts: Dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Plan:
    """
    A study's cases and how to turn their results into :class:`StudyData`.

    ``keep_series``: the few cases run one by one with ``simulate`` (time histories);
    ``batch_series``: run in the batch, but with their time series kept for ``finish``.
    """

    key: str
    cases: List[Case]
    finish: Callable[[Sequence[ImpactResult]], StudyData]
    keep_series: bool = False
    batch_series: bool = False


def uniform_arm(total_mass: float, length: float, position: float) -> Dict[str, float]:
    """
    Return the arm keys of a uniform arm split at ``position = L1 / L``.

    Parameters
    ----------
    total_mass
        Mass of both links together [kg], shared in proportion to length.
    length
        ``L = L1 + L2`` [m].
    position
        ``L1 / L`` [-].

    Returns
    -------
    dict
        ``arm.m1``, ``arm.m2``, ``arm.l1``, ``arm.l2``.

    """
    l1 = length * position
    return {'arm.m1': total_mass * position, 'arm.m2': total_mass * (1.0 - position),
            'arm.l1': l1, 'arm.l2': length - l1}


def _figures_final(result: ImpactResult) -> bool:
    """Whether peaks and HIC36 come from contacts that ended before the run did."""
    s = result.summary
    cut = [p.start_s for p in result.phases if p.truncated]
    if not cut:
        return True
    done = [p for p in result.phases if not p.truncated]
    return bool(done) and (s.hic36_t2_s <= min(cut)
                           and max(p.peak_force_n for p in done) >= s.peak_force_n
                           and max(p.peak_accel_mps2 for p in done) >= s.peak_accel_mps2)


def _summary_row(result: ImpactResult) -> Dict[str, object]:
    s = result.summary
    values = (s.peak_force_n, s.peak_accel_mps2, s.hic36, s.hic36_t1_s, s.hic36_t2_s,
              s.first_impact_peak_force_n, s.first_impact_peak_accel_mps2, s.threshold_nm,
              s.max_linkage_angle_rad, s.contact_phases, s.contact_truncated,
              _figures_final(result), s.stop_reached)
    return dict(zip(SUMMARY_COLUMNS, values))


def _case(series: str, base: Scenario, overrides: Mapping[str, object]) -> Case:
    return Case(series, base.name, dict(overrides), base.with_overrides(overrides))


def _rows(cases: Sequence[Case], results: Sequence[ImpactResult]) -> List[Dict[str, object]]:
    rows = []
    for case, result in zip(cases, results):
        row: Dict[str, object] = {'series': case.series, 'scenario': case.base}
        row.update({key_column(k): v for k, v in case.overrides.items()})
        row.update(_summary_row(result))
        rows.append(row)
    return rows


def _columns(keys: Sequence[str], extra: Sequence[str] = ()) -> Tuple[str, ...]:
    return ('series', 'scenario', *(key_column(k) for k in keys), *SUMMARY_COLUMNS, *extra)


def _pair_reduction(rows: List[Dict[str, object]], metrics: Mapping[str, str]) -> None:
    """
    Add reduction columns [%]: each row against the locked row with the same other inputs.

    "The same other inputs" are every input column but the linkage's lock and preload.
    ``metrics`` maps an output column to the name of its reduction column.
    """
    free_keys = ('linkage.locked [-]', 'linkage.preload [m]', 'series')

    def inputs(row):
        return tuple((k, v) for k, v in row.items()
                     if k not in free_keys and k not in SUMMARY_COLUMNS)
    locked = {inputs(r): r for r in rows if r['linkage.locked [-]']}
    for r in rows:
        ref = locked[inputs(r)]
        for column, name in metrics.items():
            r[name] = 100.0 * (1.0 - r[column] / ref[column])


def _lock_keys(preload: Optional[float]) -> Dict[str, object]:
    """Scenario keys of a locked linkage (``None``) or a free one at ``preload`` [m]."""
    if preload is None:
        return {'linkage.locked': True, 'linkage.preload': 0.0}
    return {'linkage.locked': False, 'linkage.preload': preload}


def _label(preload: Optional[float]) -> str:
    return 'locked' if preload is None else f'x_so = {1e3 * preload:g} mm'


# -- linkage law (no simulation) ---------------------------------------------------------

LAW_COLUMNS = ('x_so [m]', 'opening [deg]', 'torque [N*m]', 'stiffness [N*m/rad]')


def linkage_law_rows(base: Scenario, grid: Grid = FULL) -> StudyData:
    """
    Return torque and stiffness against the opening past the threshold, per preload.

    The torque is the model's restoring torque (``LinkageLaw.torque``) at the rotation
    ``beta_0 + b`` (``b`` the opening, ``beta_0`` the structural flex at the threshold),
    which is equation (5) at ``b``; the stiffness is equation (6).
    """
    rows = []
    link = base.linkage
    for x_so in grid.law_preloads:
        params = base.with_overrides({'linkage.preload': x_so, 'linkage.locked': False})
        law = LinkageLaw(params.linkage)
        beta_0 = law.threshold / link.structural_stiffness
        for deg in grid.law_angles_deg:
            b = math.radians(deg)
            rows.append({'x_so [m]': x_so, 'opening [deg]': deg,
                         'torque [N*m]': law.torque(beta_0 + b),
                         'stiffness [N*m/rad]': post_threshold_stiffness(
                             law.preload_force, link.spring_stiffness, link.radius, b)})
    return StudyData('linkage_law', LAW_COLUMNS, rows)


TABLE4_COLUMNS = ('x_so [m]', 'threshold_ours [N*m]', 'threshold_paper_theory [N*m]',
                  'threshold_paper_measured [N*m]', 'stiffness_ours [N*m/rad]',
                  'stiffness_paper_theory [N*m/rad]', 'stiffness_measured_low [N*m/rad]',
                  'stiffness_measured_high [N*m/rad]')


def table4_rows(base: Scenario) -> StudyData:
    """Return Table 4: our theoretical threshold and stiffness beside the paper's."""
    rows = []
    link = base.linkage
    for x_so, (t_paper, k_paper, t_measured) in PAPER_TABLE4.items():
        f_si = preload_force(link.spring_stiffness, x_so)
        rows.append({'x_so [m]': x_so,
                     'threshold_ours [N*m]': threshold_torque(link.radius, f_si),
                     'threshold_paper_theory [N*m]': t_paper,
                     'threshold_paper_measured [N*m]': t_measured,
                     'stiffness_ours [N*m/rad]': post_threshold_stiffness(
                         f_si, link.spring_stiffness, link.radius, 0.0),
                     'stiffness_paper_theory [N*m/rad]': k_paper,
                     'stiffness_measured_low [N*m/rad]': PAPER_MEASURED_STIFFNESS[0],
                     'stiffness_measured_high [N*m/rad]': PAPER_MEASURED_STIFFNESS[1]})
    return StudyData('table4', TABLE4_COLUMNS, rows)


# -- simulated studies -------------------------------------------------------------------

HISTORY_COLUMNS = ('series', 'scenario', 'cover.thickness [m]', 'linkage.locked [-]',
                   'linkage.preload [m]', 't [s]', 'head_accel [m/s^2]', 'contact_force [N]')


def _history_plan(ref: Scenario, grid: Grid) -> Plan:
    keys = ('cover.thickness', 'linkage.locked', 'linkage.preload')
    cases = [_case(_label(x), ref, {'cover.thickness': cover, **_lock_keys(x)})
             for cover in (ref.cover.thickness, 0.0)
             for x in (None, *grid.history_preloads)]

    def finish(results):
        rows = []
        for case, result in zip(cases, results):
            head = {'series': case.series, 'scenario': case.base}
            head.update({key_column(k): case.overrides[k] for k in keys})
            s = result.series
            for t, a, f in zip(s.t.tolist(), s.head_accel.tolist(), s.contact_force.tolist()):
                rows.append(dict(head, **{'t [s]': t, 'head_accel [m/s^2]': a,
                                          'contact_force [N]': f}))
        table = _rows(cases, results)
        _pair_reduction(table, REDUCTIONS)
        return StudyData('time_histories', HISTORY_COLUMNS, rows,
                         facts={'table': StudyData(
                             'peak_table', _columns(keys, tuple(REDUCTIONS.values())), table)})
    return Plan('time_histories', cases, finish, keep_series=True)


def _variant_cases(base: Scenario, variants: Sequence[Tuple[str, dict, float]],
                   axis: str, values: Sequence[float]) -> List[Case]:
    """Each variant free at its preload, and locked once per distinct set of overrides."""
    cases = []
    seen = set()
    shared = all(v[1] == variants[0][1] for v in variants)
    for label, overrides, preload in variants:
        for value in values:
            cases.append(_case(label, base, {**overrides, axis: value, **_lock_keys(preload)}))
            key = (tuple(sorted(overrides.items())), value)
            if key not in seen:
                seen.add(key)
                name = 'locked' if shared else f'{label}, locked'
                cases.append(_case(name, base, {**overrides, axis: value, **_lock_keys(None)}))
    return cases


REDUCTIONS = {'peak_force [N]': 'force_reduction [%]', 'hic36 [-]': 'hic36_reduction [%]'}


def _sweep_plan(key: str, base: Scenario, variants: Sequence[Tuple[str, dict, float]],
                keys: Sequence[str], axis: str, values: Sequence[float]) -> Plan:
    """One curve per variant along ``axis``, free and locked, with the reductions."""
    cases = _variant_cases(base, variants, axis, values)
    all_keys = (*keys, axis, 'linkage.locked', 'linkage.preload')

    def finish(results):
        rows = _rows(cases, results)
        _pair_reduction(rows, REDUCTIONS)
        return StudyData(key, _columns(all_keys, tuple(REDUCTIONS.values())), rows)
    return Plan(key, cases, finish)


def _threshold_plan(ref: Scenario, grid: Grid) -> Plan:
    # Each spring gets the same room past its preload (60 mm to solid, 70 mm free length),
    # so a soft spring's long preload compression does not put it on the mechanical stop:
    # the study compares stiffnesses, not travel.
    keys = ('linkage.spring_stiffness', 'linkage.preload', 'linkage.max_preload',
            'linkage.solid_compression', 'linkage.spring_free_length', 'linkage.locked')
    cases = []
    for k_s in grid.spring_stiffnesses:
        for t_i in grid.thresholds:
            x_so = preload_for_threshold(replace(ref.linkage, spring_stiffness=k_s), t_i)
            cases.append(_case(f'K_s = {k_s / 1e3:g} kN/m', ref, {
                'linkage.spring_stiffness': k_s, 'linkage.preload': x_so,
                'linkage.max_preload': x_so, 'linkage.solid_compression': x_so + 0.060,
                'linkage.spring_free_length': x_so + 0.070, 'linkage.locked': False}))
    locked = _case('locked', ref, {**{k: getattr(ref.linkage, k.split('.')[1]) for k in keys},
                                   'linkage.locked': True})
    cases.append(locked)

    def finish(results):
        rows = _rows(cases, results)
        ref_row = rows[-1]
        # Thresholds equal to rounding: T_i = r K_s (T / (r K_s)).
        proto = {round(r['threshold [N*m]'], 9): r for r in rows
                 if r['linkage.spring_stiffness [N/m]'] == ref.linkage.spring_stiffness
                 and not r['linkage.locked [-]']}
        for r in rows:
            r['hic36_reduction [%]'] = 100.0 * (1.0 - r['hic36 [-]'] / ref_row['hic36 [-]'])
            twin = proto.get(round(r['threshold [N*m]'] or math.nan, 9))
            r['hic36_vs_prototype_spring [%]'] = (
                None if twin is None else 100.0 * (r['hic36 [-]'] / twin['hic36 [-]'] - 1.0))
        return StudyData('threshold_stiffness', _columns(
            keys, ('hic36_reduction [%]', 'hic36_vs_prototype_spring [%]')), rows)
    return Plan('threshold_stiffness', cases, finish)


def plans(ref: Scenario, testbed: Scenario, grid: Grid = FULL) -> List[Plan]:
    """
    Return every simulated study of the report but the testbed's, in report order.

    Parameters
    ----------
    ref
        The reference arm scenario.
    testbed
        The pendulum testbed scenario.
    grid
        The sampling of the studies.

    Returns
    -------
    list of Plan
        Time histories (with the peak table), cover thickness for preloads, positions and
        masses, payload for preloads, speeds and covers, threshold for stiffnesses (the
        pendulum testbed's are :func:`safe_linkage.studies.testbed.plans`).

    """
    length = ref.arm.l1 + ref.arm.l2
    arm6 = uniform_arm(grid.payload_arm_mass, length, grid.payload_position)
    arm_keys = ('arm.m1', 'arm.m2', 'arm.l1', 'arm.l2')
    x = grid.study_preload
    return [
        _history_plan(ref, grid),
        _sweep_plan('cover_preload', ref, [(_label(p), {}, p) for p in grid.preloads], (),
                    'cover.thickness', grid.covers),
        _sweep_plan('cover_position', ref,
                    [(f'L1/L = {p:g}', uniform_arm(ref.arm.m1 + ref.arm.m2, length, p), x)
                     for p in grid.positions], arm_keys, 'cover.thickness', grid.covers),
        _sweep_plan('cover_mass', ref,
                    [(f'arm {m:g} kg', uniform_arm(m, length, ref.arm.l1 / length), x)
                     for m in grid.arm_masses], arm_keys, 'cover.thickness', grid.covers),
        _sweep_plan('payload_preload', ref,
                    [(_label(p), {**arm6, 'cover.thickness': grid.payload_cover}, p)
                     for p in grid.payload_preloads],
                    (*arm_keys, 'cover.thickness'), 'arm.payload', grid.payloads),
        _sweep_plan('payload_speed', ref,
                    [(f'{v:g} m/s', {**arm6, 'cover.thickness': grid.payload_cover,
                                     'impact.speed': v}, x) for v in grid.speeds],
                    (*arm_keys, 'cover.thickness', 'impact.speed'), 'arm.payload',
                    grid.payloads),
        _sweep_plan('payload_cover', ref,
                    [(f'cover {1e3 * c:g} mm', {**arm6, 'cover.thickness': c}, x)
                     for c in grid.payload_covers],
                    (*arm_keys, 'cover.thickness'), 'arm.payload', grid.payloads),
        _threshold_plan(ref, grid),
    ]


# -- ISO/TS 15066: permissible speed against payload -------------------------------------

PERMISSIBLE_COLUMNS = ('series', 'scenario', 'arm.payload [kg]', 'linkage.locked [-]',
                       'linkage.preload [m]', 'preload_source [-]', 'pfl.region [-]',
                       'pfl.area [-]', 'force_limit [N]', 'permissible_speed [m/s]',
                       'upper_speed [m/s]', 'peak_force [N]', 'upper_peak_force [N]',
                       'energy_model_speed [m/s]', 'energy_model_governing [-]',
                       'robot_mass_m_R [kg]', 'reduced_mass_mu [kg]', 'truncated [-]',
                       'force_final [-]', 'simulations [-]')
"""Columns of ``permissible_speed.csv``: one row per region, payload and linkage."""

PLANNED = 'free, planned preload'
NO_PRELOAD = 'free, no preload'


def permissible_speed_rows(ref: Scenario, grid: Grid = FULL,
                           workers: Optional[int] = None) -> StudyData:
    """
    Return the ISO/TS 15066 permissible speed against payload, locked and free.

    For every payload and region of ``grid``: the largest speed at which the simulated
    contact stays within the region's force and pressure limits
    (:func:`~safe_linkage.studies.safe_speed.pfl_safe_speeds`), with the linkage locked,
    free at the preload the controller's rule plans for that payload (``min-preload``'s
    answer for the default motion), and free with no preload (the most the linkage can
    give); beside it the energy model's ``v_rel,max`` (Annex A.3), one for all three.

    Parameters
    ----------
    ref
        The reference arm.
    grid
        ``pfl_payloads``, ``pfl_regions`` and ``pfl_tolerance`` are used.
    workers
        Processes for each round of the searches.

    Returns
    -------
    StudyData
        Rows of :data:`PERMISSIBLE_COLUMNS`; ``facts`` holds the planned preloads by
        payload.

    """
    from safe_linkage.core.pfl import arm_masses, energy_model, region_for
    from safe_linkage.studies.min_preload import planned_preload
    from safe_linkage.studies.safe_speed import pfl_safe_speeds

    members, meta = [], []
    planned: Dict[float, float] = {}
    for payload in grid.pfl_payloads:
        arm = ref.with_overrides({'arm.payload': payload})
        planned[payload] = planned_preload(arm).preload_m
        linkages = (('locked', {'linkage.locked': True}, 'locked'),
                    (PLANNED, {'linkage.locked': False,
                               'linkage.preload': planned[payload]}, 'planned'),
                    (NO_PRELOAD, {'linkage.locked': False, 'linkage.preload': 0.0}, 'none'))
        for key in grid.pfl_regions:
            region = region_for(key)
            for series, overrides, source in linkages:
                case = arm.with_overrides(overrides)
                members.append((case, region))
                meta.append((series, source))
    found = pfl_safe_speeds(members, grid.pfl_tolerance, workers=workers)
    rows = []
    for (case, region), (series, source), f in zip(members, meta, found):
        mass, payload = arm_masses(case)
        model = energy_model(region, mass, payload, case.cover.area)
        rows.append({
            'series': series, 'scenario': ref.name, 'arm.payload [kg]': payload,
            'linkage.locked [-]': case.linkage.locked,
            'linkage.preload [m]': case.linkage.preload, 'preload_source [-]': source,
            'pfl.region [-]': region.key, 'pfl.area [-]': region.area().key,
            'force_limit [N]': f.summary.pfl.force_limit_n,
            'permissible_speed [m/s]': f.speed_mps, 'upper_speed [m/s]': f.upper_speed_mps,
            'peak_force [N]': f.summary.peak_force_n,
            'upper_peak_force [N]': f.upper_summary.peak_force_n,
            'energy_model_speed [m/s]': model.max_speed_mps,
            'energy_model_governing [-]': model.governing,
            'robot_mass_m_R [kg]': model.robot_mass_kg,
            'reduced_mass_mu [kg]': model.reduced_mass_kg,
            'truncated [-]': f.summary.contact_truncated or f.upper_summary.contact_truncated,
            'force_final [-]': f.force_final, 'simulations [-]': f.simulations})
    return StudyData('permissible_speed', PERMISSIBLE_COLUMNS, rows,
                     facts={'planned': planned, 'simulations': sum(f.simulations
                                                                   for f in found)})
