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
The pendulum testbed against the prototype's measured impacts (the paper's section 4.3).

The prototype's only measured impacts are single experiments on a pendulum released from
26°: the first peak of the head dummy's acceleration, locked against free, with a 12 mm
polyurethane and a 2 mm rubber cover (model.md, section 5). This module sets the model
beside them and runs every candidate cause of a difference as a named *variant* of the
testbed: a model option (a scenario key the variant switches), an analysis step (the
accelerometer) or a band of plausible values of a quantity the specification leaves open.

Every variant's value rests on a source or a derivation named with it, never on the
measured figures; ``role`` says whether it goes into the combined model (``'option'``: the
value has a source specific to the testbed) or only shows a sensitivity (``'band'``).
"""

from dataclasses import dataclass, field
import math
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.contact import bonded_layer_modulus, shape_factor
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.impact import ImpactResult
from safe_linkage.core.linkage import preload_force, threshold_torque
from safe_linkage.core.scenario import GRAVITY, Scenario
from safe_linkage.core.sensor import Accelerometer, first_distinct_peak, ICP_356A15, pulses
from safe_linkage.studies.paper_studies import (_case, _columns, _lock_keys, _rows, Case,
                                                FULL, Grid, Plan, StudyData)
from safe_linkage.studies.pendulum import (pendulum_impact_speed, swing_linkage_load_ratio,
                                           SwingLosses)

__all__ = ['MEASURED_FOAM_REDUCTION', 'MEASURED_SPEED', 'MEASURED_THRESHOLD_7MM', 'AIM',
           'LINDLEY', 'RUBBER_MODEL', 'SOLID_FACE', 'BALL_BEARING_LOSSES', 'Variant',
           'VARIANTS', 'TESTBED_KEYS', 'METRIC_COLUMNS', 'structural_quarter_period',
           'rubber_cover', 'plans', 'summarise', 'points', 'distance', 'preloads_within']

MEASURED_FOAM_REDUCTION = {0.0: 39.0, 0.9: 45.0, 2.7: 55.0}
"""First-peak reduction measured with the polyurethane, free against locked, by m_p [%]."""

MEASURED_SPEED = 1.4
"""Impact speed of the testbed, 'approximately 1.4 m/s (varies with m_p)' [m/s]."""

MEASURED_THRESHOLD_7MM = 8.3
"""The paper's threshold for x_so = 7 mm [N·m] (Table 4 measured 8.26)."""

AIM = 10.0
"""The agreement aimed at with each measured reduction [percentage points]."""

LINDLEY = {50: (2.20e6, 0.73), 60: (4.45e6, 0.57), 75: (9.40e6, 0.52)}
"""Natural rubber by hardness [IRHD]: Young's modulus [Pa] and the factor k of
E_a = E (1 + 2 k S^2) (Lindley, *Engineering design with natural rubber*, MRPRA, its table
of hardness, moduli and k; the 65 and 75 IRHD rows of another printing read 5.72 and
9.24 MPa, k 0.54 and 0.52)."""

RUBBER_MODEL = {'cover.thickness': 0.002, 'cover.material': 'elastomer',
                'cover.elastomer_modulus': 3.0e6, 'cover.elastomer_k': 0.57,
                'cover.bonded_faces': 'none'}
"""The rubber cover as the model had it: sigma = E e / (1 - e), E = 3 MPa, unconfined."""

SOLID_FACE = 1.0e8
"""Contact stiffness of a solid dummy's face [N/m]: a 22.6 mm flat face on aluminium is
2 a E / (1 - nu²) = 1.8e9 N/m (Sneddon's flat punch); 1e8, the field's upper bound, leaves the
bonded rubber layer's 8.8e6 N/m in series 8 % below a rigid face's."""

BALL_BEARING_LOSSES = SwingLosses(bearing_friction=0.0015, bearing_bore=0.020,
                                  drag_coefficient=1.98, drag_width=0.040)
"""A 20 mm deep-groove ball bearing at the pivot (SKF's mu = 0.0015) and a 40 mm wide arm
broadside on (a long flat plate, C_d = 1.98, Aeronautical Engineer Data Book)."""

PLAIN_BEARING_LOSSES = SwingLosses(bearing_friction=0.02, bearing_bore=0.020,
                                   drag_coefficient=1.98, drag_width=0.060)
"""The lossy end: a plain bearing (Koyo: 0.01–0.02) and a 60 mm wide arm."""

TESTBED_KEYS = ('arm.proximal_mass', 'cover.thickness', 'cover.area', 'cover.material',
                'cover.elastomer_modulus', 'cover.elastomer_k', 'cover.bonded_faces',
                'head.skull_stiffness', 'head.slide_friction', 'linkage.structural_stiffness',
                'impact.speed', 'linkage.locked', 'linkage.preload')
"""The scenario keys every testbed row states (so each row rebuilds its scenario)."""

METRIC_COLUMNS = ('variant', 'cover', 'm_p [kg]', 'first_peak [m/s^2]',
                  'first_peak_time [s]', 'first_pulse_end [s]', 'first_peak_reduction [%]',
                  'rebounds [-]', 'largest_rebound [m/s^2]', 'second_peak_time [s]',
                  'opening_time [s]', 'threshold_at_impact [N*m]', 'record_clipped [-]')
"""The testbed's own columns after the scenario keys and the summary figures.

``first_peak``: the first contact's largest head acceleration, or, for a variant with a
sensor, the largest value of the first positive lobe of the record; ``first_peak_time``:
when the first contact's force peaks (the record's peak, with a sensor); ``rebounds``:
later contacts (or lobes) whose peak reaches 5 % of the first; ``opening_time``: when the
linkage's faces first part (free runs with a time series); ``threshold_at_impact``: the
threshold at first contact, after the centrifugal pull and the axial weight."""


def rubber_cover(irhd: int = 60, faces: str = 'both') -> Dict[str, object]:
    """Return the cover keys of the 2 mm rubber as an elastomer of ``irhd`` (Lindley)."""
    young, k = LINDLEY[irhd]
    return {'cover.thickness': 0.002, 'cover.material': 'elastomer',
            'cover.elastomer_modulus': young, 'cover.elastomer_k': k,
            'cover.bonded_faces': faces}


@dataclass(frozen=True)
class Variant:
    """
    One candidate effect, or one value in its band, applied to every testbed case.

    Attributes
    ----------
    key
        Short name (the ``variant`` column).
    effect
        The candidate effect it belongs to (a row group of the report).
    title
        What it changes, in words.
    source
        The source or derivation of its value.
    role
        ``'model'`` (the model as it was), ``'option'`` (taken into the combined model),
        ``'band'`` (a sensitivity only) or ``'combined'``.
    overrides
        Scenario keys it sets on every case.
    rubber
        Cover keys it sets on the rubber cases (``None``: the model's rubber).
    covers
        The covers it changes (``'foam'``, ``'rubber'``); elsewhere its cases are the
        model's.
    speed
        ``None`` (the frictionless swing), swing losses, or a fixed speed [m/s].
    sensor
        The accelerometer it records with (``None``: the simulated acceleration).
    decoupled_mass
        Whether the extra mass is left out of the impact (kept in the swing's speed).
    distinct_peak
        Whether the record's first peak is its first maximum that stands out by 10 %
        (:func:`~safe_linkage.core.sensor.first_distinct_peak`) rather than its first
        lobe's largest value.

    """

    key: str
    effect: str
    title: str
    source: str
    role: str
    overrides: Mapping[str, object] = field(default_factory=dict)
    rubber: Optional[Mapping[str, object]] = None
    covers: Tuple[str, ...] = ('foam', 'rubber')
    speed: object = None
    sensor: Optional[Accelerometer] = None
    decoupled_mass: bool = False
    distinct_peak: bool = False

    @property
    def needs_series(self) -> bool:
        """Whether its figures need the time series (a sensor, or the model's analysis)."""
        return self.sensor is not None or self.role in ('model', 'combined')


def _modulus(irhd: int, faces: str) -> str:
    """Return the compression modulus of the testbed's rubber layer, in words [MPa]."""
    young, k = LINDLEY[irhd]
    shape = shape_factor(4.0e-4, 0.002, faces)
    return f'E_a = {bonded_layer_modulus(young, k, shape, 2.0e9) / 1e6:.1f} MPa'


_BONDED = rubber_cover(60, 'both')
_SLIDE = 3.25 * GRAVITY  # the dummy's weight on its slide [N]

VARIANTS = (
    Variant('model', 'model', 'the model as it was',
            'frictionless swing, skull spring 2e6 N/m, rubber E = 3 MPa unconfined, the '
            'simulated acceleration', 'model'),
    Variant('bare', 'contact', 'no cover: the skull spring alone (the model)',
            "to set beside the reference arm's bare contact", 'model', covers=('none',)),
    Variant('sensor', 'sensor', 'recorded by the ICP 356A15 (2 Hz–5 kHz ±5 %, ±500 g)',
            "the paper's instrument; its band as a first-order high-pass and the sensing "
            "element's resonance (sensor.py)", 'option', sensor=ICP_356A15),
    Variant('sensor-10k', 'sensor', 'the same, sampled at 10 kHz without an anti-alias filter',
            'the paper gives no sampling rate', 'band',
            sensor=Accelerometer(sample_rate_hz=1.0e4)),
    Variant('sensor-damped', 'sensor', 'the same, resonance damping 0.05 (0.02 above)',
            'piezoelectric elements are almost undamped', 'band',
            sensor=Accelerometer(damping=0.05)),
    Variant('sensor-distinct', 'sensor', 'the same, first peak read as the first maximum '
            'that stands out by 10 %', 'a pulse can hold two maxima (the rest of the arm '
            'arriving); the paper counts "peaks"', 'band', sensor=ICP_356A15,
            distinct_peak=True),
    Variant('rubber-bonded', 'rubber', f'60 IRHD rubber, held on both faces '
            f'({_modulus(60, "both")})',
            "Gent and Lindley's bonded block, E (1 + 2 k S^2) with S = 2.82; the face on "
            'the dummy is held by dry friction, see the text', 'option', rubber=_BONDED,
            covers=('rubber',)),
    Variant('rubber-one-face', 'rubber', f'60 IRHD, bonded to the tip only '
            f'({_modulus(60, "one")})',
            'a face free to slip: shape factor S / 2', 'band',
            rubber=rubber_cover(60, 'one'), covers=('rubber',)),
    Variant('rubber-50', 'rubber', f'50 IRHD, both faces (E = 2.20 MPa, k = 0.73, '
            f'{_modulus(50, "both")})',
            "Lindley's table", 'band', rubber=rubber_cover(50), covers=('rubber',)),
    Variant('rubber-75', 'rubber', f'75 IRHD, both faces (E = 9.40 MPa, k = 0.52, '
            f'{_modulus(75, "both")})',
            "Lindley's table", 'band', rubber=rubber_cover(75), covers=('rubber',)),
    Variant('face-solid', 'contact', f"a solid dummy's face, K_h = {SOLID_FACE:.0e} N/m",
            "the testbed's dummy is a sliding mass, not a skull; Sneddon's flat punch",
            'option', overrides={'head.skull_stiffness': SOLID_FACE}),
    Variant('face-1e7', 'contact', 'a dummy face of 1e7 N/m', 'between skull and solid',
            'band', overrides={'head.skull_stiffness': 1.0e7}),
    Variant('structure-37k', 'structure', 'structural stiffness 3.7e4 N·m/rad (half)',
            "the testbed's own is not quoted (Figure 20's steep segment)", 'band',
            overrides={'linkage.structural_stiffness': 3.7e4}),
    Variant('structure-10k', 'structure', 'structural stiffness 1e4 N·m/rad',
            "the testbed's own is not quoted", 'band',
            overrides={'linkage.structural_stiffness': 1.0e4}),
    Variant('mass-decoupled', 'mass', 'extra mass not taking part in the impact',
            'the bound of a compliant mounting (its mass still speeds the swing)', 'band',
            decoupled_mass=True),
    Variant('losses', 'losses', 'swing with a ball-bearing pivot and air drag',
            'SKF mu = 0.0015, 20 mm bore; C_d = 1.98, 40 mm arm', 'option',
            speed=BALL_BEARING_LOSSES),
    Variant('losses-plain', 'losses', 'swing with a plain-bearing pivot, 60 mm arm',
            'Koyo mu = 0.02', 'band', speed=PLAIN_BEARING_LOSSES),
    Variant('speed-1.4', 'losses', 'every impact at the measured 1.4 m/s',
            'the measured speed as an input (what a lower speed does)', 'band', speed=1.4),
    Variant('slide-rolling', 'slide', "the dummy's slide on a rolling guide (mu = 0.0015)",
            'rolling contact, as the ball bearing', 'band',
            overrides={'head.slide_friction': 0.0015 * _SLIDE}),
    Variant('slide-plain', 'slide', 'a lubricated plain slide (mu = 0.1)',
            'lubricated steel on steel, kinetic 0.10', 'band',
            overrides={'head.slide_friction': 0.1 * _SLIDE}),
    Variant('area-2', 'area', 'contact area 2 cm² (4 cm² above)',
            "the testbed's contact area is not given (the reference arm's 4 cm²)", 'band',
            overrides={'cover.area': 2.0e-4}),
    Variant('area-12', 'area', 'contact area 12 cm²', 'not given', 'band',
            overrides={'cover.area': 12.0e-4}),
    Variant('combined', 'combined', 'sensor + bonded rubber + solid face + swing losses',
            'every option above', 'combined', overrides={'head.skull_stiffness': SOLID_FACE},
            rubber=_BONDED, speed=BALL_BEARING_LOSSES, sensor=ICP_356A15),
    Variant('combined-skull', 'combined', 'the same with the skull spring (2e6 N/m)',
            'how much rests on the solid face', 'band', rubber=_BONDED,
            speed=BALL_BEARING_LOSSES, sensor=ICP_356A15),
    Variant('combined-one-face', 'combined', 'the same with the rubber bonded on one face',
            'how much rests on the held face', 'band',
            overrides={'head.skull_stiffness': SOLID_FACE}, rubber=rubber_cover(60, 'one'),
            speed=BALL_BEARING_LOSSES, sensor=ICP_356A15, covers=('rubber',)),
)
"""Every variant of the testbed study, in report order."""


def structural_quarter_period(scenario: Scenario) -> float:
    """
    Return a quarter period of the distal side on the locked linkage's structural spring [s].

    The distal inertia as seen with the rest of the arm free, ``m22 - m12² / m11``, on
    the structural stiffness: the time the locked linkage takes to pass the load on.
    """
    (m11, m12), (_, m22) = ArmDynamics(scenario).mass_matrix(0.0)
    inertia = m22 - m12 * m12 / m11
    return 0.5 * math.pi * math.sqrt(inertia / scenario.linkage.structural_stiffness)


def _cover_keys(testbed: Scenario, name: str, variant: Variant) -> Dict[str, object]:
    c = testbed.cover
    keys: Dict[str, object] = {'cover.thickness': c.thickness, 'cover.area': c.area,
                               'cover.material': 'foam',
                               'cover.elastomer_modulus': c.elastomer_modulus,
                               'cover.elastomer_k': c.elastomer_k,
                               'cover.bonded_faces': c.bonded_faces}
    if name == 'rubber':
        keys.update(variant.rubber if variant.rubber is not None else RUBBER_MODEL)
    elif name == 'none':
        keys['cover.thickness'] = 0.0
    return keys


def _speed(rig: Scenario, variant: Variant) -> float:
    if isinstance(variant.speed, SwingLosses):
        return pendulum_impact_speed(rig, losses=variant.speed)
    if variant.speed is not None:
        return float(variant.speed)
    return pendulum_impact_speed(rig)


def _variant_cases(testbed: Scenario, variant: Variant,
                   grid: Grid) -> Tuple[List[Case], List[Tuple[str, str, float]]]:
    """Return the variant's cases and, for each, (variant, cover, nominal m_p)."""
    cases, meta = [], []
    lin = testbed.linkage
    for name in variant.covers:
        for m_p in grid.testbed_masses:
            if variant.decoupled_mass and m_p == 0.0:
                continue
            rig = testbed.with_overrides({'arm.proximal_mass': m_p})
            base = {'arm.proximal_mass': 0.0 if variant.decoupled_mass else m_p,
                    **_cover_keys(testbed, name, variant),
                    'head.skull_stiffness': testbed.head.skull_stiffness,
                    'head.slide_friction': testbed.head.slide_friction,
                    'linkage.structural_stiffness': lin.structural_stiffness}
            base.update(variant.overrides)
            base['impact.speed'] = _speed(rig.with_overrides(variant.overrides), variant)
            for x in (None, *grid.testbed_preloads):
                label = f'{variant.key}: {name}, m_p = {m_p:g} kg'
                cases.append(_case(label, testbed, {**base, **_lock_keys(x)}))
                meta.append((variant.key, name, m_p))
    return cases, meta


def _opening_time(result: ImpactResult) -> Optional[float]:
    s = result.series
    if s is None or result.scenario.linkage.locked:
        return None
    opened = np.flatnonzero(np.abs(s.beta)
                            > s.threshold / result.scenario.linkage.structural_stiffness)
    return float(s.t[opened[0]]) if opened.shape[0] else None


def _metrics(result: ImpactResult, variant: Variant) -> Dict[str, object]:
    """Return the testbed figures of one run: first peak, rebounds, timing."""
    clipped = None
    if variant.sensor is not None:
        rec = variant.sensor.record(result.series.t, result.series.head_accel)
        found = [(p.value, p.time_s, p.lobe_end_s) for p in pulses(rec.t, rec.accel)]
        if variant.distinct_peak and found:
            peak = first_distinct_peak(rec.t, rec.accel)
            found[0] = (peak.value, peak.time_s, found[0][2])
        clipped = rec.clipped
    else:
        found = [(p.peak_accel_mps2, p.peak_force_time_s, p.end_s) for p in result.phases]
    first = found[0] if found else (0.0, 0.0, 0.0)
    later = [f for f in found[1:] if f[0] >= 0.05 * first[0]]
    threshold = None
    if result.series is not None and not result.scenario.linkage.locked:
        threshold = float(result.series.threshold[0])
    return {'first_peak [m/s^2]': first[0], 'first_peak_time [s]': first[1],
            'first_pulse_end [s]': first[2], 'rebounds [-]': len(later),
            'largest_rebound [m/s^2]': max((f[0] for f in later), default=0.0),
            'second_peak_time [s]': later[0][1] if later else None,
            'opening_time [s]': _opening_time(result),
            'threshold_at_impact [N*m]': threshold, 'record_clipped [-]': clipped}


def _finish_rows(cases, meta, results, variants: Mapping[str, Variant],
                 analyses: Mapping[str, Sequence[Variant]]) -> List[Dict[str, object]]:
    """Return the rows of every variant: its own runs, and analyses of another's series."""
    base_rows = _rows(cases, results)
    out = []
    for row, (key, name, m_p), result in zip(base_rows, meta, results):
        for variant in (variants[key], *analyses.get(key, ())):
            r = dict(row)
            r.update({'variant': variant.key, 'cover': name, 'm_p [kg]': m_p})
            r.update(_metrics(result, variant))
            out.append(r)
    locked = {(r['variant'], r['cover'], r['m_p [kg]']): r['first_peak [m/s^2]']
              for r in out if r['linkage.locked [-]']}
    for r in out:
        ref = locked[(r['variant'], r['cover'], r['m_p [kg]'])]
        r['first_peak_reduction [%]'] = 100.0 * (1.0 - r['first_peak [m/s^2]'] / ref)
    return out


def plans(testbed: Scenario, grid: Grid = FULL) -> List[Plan]:
    """
    Return the testbed study's plans: the runs that keep their time series, and the rest.

    Parameters
    ----------
    testbed
        The pendulum testbed scenario.
    grid
        The sampling (``testbed_masses``, ``testbed_preloads``; ``testbed_bands`` false
        leaves out the band variants).

    Returns
    -------
    list of Plan
        ``testbed_records`` (the model, the combined variants and the sensors recorded on
        them, time series kept) and ``testbed_options`` (every other variant).

    """
    chosen = [v for v in VARIANTS if grid.testbed_bands or v.role != 'band']
    by_key = {v.key: v for v in chosen}
    # A sensor alone needs no run of its own: it records the model's.
    analyses = {'model': [v for v in chosen if v.effect == 'sensor']}
    out = []
    for key, series in (('testbed_records', True), ('testbed_options', False)):
        mine = [v for v in chosen if v.effect != 'sensor' and v.needs_series == series]
        cases, meta = [], []
        for v in mine:
            c, m = _variant_cases(testbed, v, grid)
            cases += c
            meta += m
        facts: Dict[str, object] = {}
        if series:
            facts = _facts(testbed, grid, cases)

        def finish(results, cases=cases, meta=meta, key=key, facts=facts):
            rows = _finish_rows(cases, meta, results, by_key, analyses)
            if key == 'testbed_records':
                facts = dict(facts, histories=_histories(meta, results, by_key, grid))
            return StudyData(key, _columns(TESTBED_KEYS, METRIC_COLUMNS), rows, facts=facts)
        out.append(Plan(key, cases, finish, batch_series=series))
    return out


HISTORY_WINDOW = {'foam': 0.060, 'rubber': 0.012}
"""How much of each cover's head acceleration the study's history figure shows [s]."""


def _histories(meta, results, variants: Mapping[str, Variant],
               grid: Grid) -> Dict[Tuple[str, str, str], Tuple[np.ndarray, np.ndarray]]:
    """
    Return the head acceleration of the middle extra mass, locked and at the lowest preload.

    As the model has it, and as the combined model's sensor records it; keyed by
    ``(variant, cover, 'locked' or 'x_so = ...')``.
    """
    m_p = grid.testbed_masses[len(grid.testbed_masses) // 2]
    lowest = min(grid.testbed_preloads)
    out = {}
    for (key, name, mass), result in zip(meta, results):
        link = result.scenario.linkage
        if key not in ('model', 'combined') or mass != m_p or (
                not link.locked and link.preload != lowest):
            continue
        s = result.series
        sensor = variants[key].sensor
        t, a = s.t, s.head_accel
        if sensor is not None:
            rec = sensor.record(s.t, s.head_accel)
            t, a = rec.t, rec.accel
        keep = t <= HISTORY_WINDOW[name]
        label = 'locked' if link.locked else f'x_so = {1e3 * link.preload:g} mm'
        out[(key, name, label)] = (t[keep], a[keep])
    return out


def _facts(testbed: Scenario, grid: Grid, cases: Sequence[Case]) -> Dict[str, object]:
    """Return the figures of the testbed that need no impact run."""
    swing = max(swing_linkage_load_ratio(c.scenario) for c in cases
                if not c.scenario.linkage.locked)
    quarter = {}
    for m_p in grid.testbed_masses:
        rig = testbed.with_overrides({'arm.proximal_mass': m_p, 'linkage.locked': True})
        quarter[m_p] = structural_quarter_period(rig)
    link = testbed.linkage
    tip = [threshold_torque(link.radius, preload_force(link.spring_stiffness, x))
           / testbed.arm.l2 for x in grid.testbed_preloads]
    return {'swing_ratio': swing, 'structural_quarter_period_s': quarter,
            'duration_s': testbed.impact.duration,
            'tip_threshold_force_n': (min(tip), max(tip)),
            'plateau_force_n': testbed.cover.plateau_stress * testbed.cover.area,
            'threshold_7mm_static': threshold_torque(
                link.radius, preload_force(link.spring_stiffness, 0.007)),
            'speeds': {m_p: pendulum_impact_speed(testbed.with_overrides(
                {'arm.proximal_mass': m_p})) for m_p in grid.testbed_masses},
            'lossy_speeds': {m_p: pendulum_impact_speed(testbed.with_overrides(
                {'arm.proximal_mass': m_p}), losses=BALL_BEARING_LOSSES)
                for m_p in grid.testbed_masses}}


# -- the comparison ------------------------------------------------------------------------

def _span(values: Sequence[float]) -> Tuple[float, float]:
    return (min(values), max(values))


def summarise(rows: Sequence[Mapping[str, object]]) -> Dict[str, Dict[str, object]]:
    """
    Return each variant's figures set beside the measured ones.

    Parameters
    ----------
    rows
        The rows of both testbed plans.

    Returns
    -------
    dict
        ``{variant: {'foam': {m_p: (lo, hi)}, 'rubber': ..., 'foam_trend': {m_p: (first-peak
        rise from the lowest to the highest preload [%], second-peak time at the lowest and
        at the highest [s] or None, the two preloads [m], number of preloads)},
        'foam_locked_rebounds': {m_p: (count, largest / first)}, 'foam_free_rebound': {m_p:
        largest later / first}, the same for 'rubber', 'speed': {m_p: m/s}, 'own': the
        covers it runs itself}}`` over the free preloads; a cover the variant leaves alone
        has the model's figures.

    """
    out: Dict[str, Dict[str, object]] = {}
    variants = []
    for r in rows:
        if r['variant'] not in variants:
            variants.append(r['variant'])
    for key in variants:
        mine = [r for r in rows if r['variant'] == key]
        own = {r['cover'] for r in mine}
        fill = [r for r in rows if r['variant'] == 'model' and r['cover'] not in own]
        part = mine + fill
        entry: Dict[str, object] = {'own': sorted(own)}
        for name in sorted({r['cover'] for r in part}):
            entry[name] = {}
            entry[f'{name}_trend'] = {}
            entry[f'{name}_locked_rebounds'] = {}
            entry[f'{name}_free_rebound'] = {}
            for m_p in sorted({r['m_p [kg]'] for r in part if r['cover'] == name}):
                case = [r for r in part if r['cover'] == name and r['m_p [kg]'] == m_p]
                free = sorted((r for r in case if not r['linkage.locked [-]']),
                              key=lambda r: r['linkage.preload [m]'])
                lock = [r for r in case if r['linkage.locked [-]']][0]
                entry[name][m_p] = _span([r['first_peak_reduction [%]'] for r in free])
                entry.setdefault(f'{name}_by_preload', {})[m_p] = [
                    (r['linkage.preload [m]'], r['first_peak_reduction [%]']) for r in free]
                rise = 100.0 * (free[-1]['first_peak [m/s^2]'] / free[0]['first_peak [m/s^2]']
                                - 1.0)
                entry[f'{name}_trend'][m_p] = (
                    rise, free[0]['second_peak_time [s]'], free[-1]['second_peak_time [s]'],
                    free[0]['linkage.preload [m]'], free[-1]['linkage.preload [m]'],
                    len(free))
                first = lock['first_peak [m/s^2]']
                entry[f'{name}_locked_rebounds'][m_p] = (
                    lock['rebounds [-]'], lock['largest_rebound [m/s^2]'] / first)
                entry[f'{name}_free_rebound'][m_p] = max(
                    r['largest_rebound [m/s^2]'] / r['first_peak [m/s^2]'] for r in free)
                entry.setdefault('speed', {})[m_p] = lock['impact.speed [m/s]']
        out[key] = entry
    return out


def points(span: Tuple[float, float], measured: float) -> Tuple[float, float]:
    """Return the difference of a span from a measured figure [percentage points]."""
    return (span[0] - measured, span[1] - measured)


def distance(span: Tuple[float, float], measured: float) -> float:
    """Return how far a span lies from a measured figure: 0 when it holds it [points]."""
    lo, hi = points(span, measured)
    return 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))


def preloads_within(pairs: Sequence[Tuple[float, float]], measured: float,
                    aim: float = AIM) -> List[float]:
    """Return the preloads [m] whose reduction lies within ``aim`` of the measured one."""
    return [x for x, value in pairs if abs(value - measured) <= aim]
