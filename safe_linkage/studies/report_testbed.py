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
The pendulum testbed's section of the paper-studies report: the model against the prototype.

:func:`testbed_section` sets the testbed's simulated impacts beside the measured ones, with
every candidate cause of a difference as a named variant, and says which way each moves the
figures.
"""

import math
import os
from typing import Dict, List

from safe_linkage.core.sensor import pulses
from safe_linkage.studies import paper_figures as figs
from safe_linkage.studies import testbed as tb
from safe_linkage.studies.paper_studies import StudyData
from safe_linkage.studies.report_sections import (md_table, percent_change, run_flags,
                                                  Section, value_span)

__all__ = ['testbed_section', 'TESTBED_SOURCES']


def _range(span, fmt='.0f') -> str:
    lo, hi = span
    return f'{lo:{fmt}}' if f'{lo:{fmt}}' == f'{hi:{fmt}}' else f'{lo:{fmt}}–{hi:{fmt}}'


def _points(span, measured: float) -> str:
    """Return a span's difference from a measured figure, and whether it meets the aim."""
    lo, hi = tb.points(span, measured)
    text = f'{lo:+.0f}' if f'{lo:+.0f}' == f'{hi:+.0f}' else f'{lo:+.0f} to {hi:+.0f}'
    near = min(abs(lo), abs(hi)) if lo * hi > 0 else 0.0
    if max(abs(lo), abs(hi)) <= tb.AIM:
        return f'{text} (within ±{tb.AIM:g})'
    if near <= tb.AIM:
        return f'{text} (within ±{tb.AIM:g} at some preloads)'
    return f'{text} (outside ±{tb.AIM:g} by {near - tb.AIM:.0f})'


def _trend_text(trend) -> str:
    rise, t_lo, t_hi, x_lo, x_hi, n = trend
    if n < 2:
        return 'one preload only'

    def at(t, x):
        return f'{1e3 * t:.1f} ms at {1e3 * x:g} mm' if t is not None else \
            f'none within the run at {1e3 * x:g} mm'
    if t_lo is not None and t_hi is not None:
        second = (f'second peak {1e3 * (t_lo - t_hi):.1f} ms earlier ({at(t_lo, x_lo)}, '
                  f'{at(t_hi, x_hi)})' if t_hi < t_lo else
                  f'second peak {1e3 * (t_hi - t_lo):.1f} ms later')
    else:
        second = f'second peak {at(t_lo, x_lo)}, {at(t_hi, x_hi)}'
    return f'first peak {rise:+.0f} %; {second}'


def _rebound_text(rebounds) -> str:
    count, ratio = rebounds
    return 'none' if count == 0 else f'{count}, the largest {100 * ratio:.0f} % of the first'


def _testbed_measured_table(summary, preloads: str) -> List[str]:
    before, after = summary['model'], summary['combined']
    lines = []
    for m_p, measured in tb.MEASURED_FOAM_REDUCTION.items():
        if m_p not in before['foam']:
            continue
        lines.append(['polyurethane: first-peak reduction, free against locked',
                      f'm_p = {m_p:g} kg', f'{measured:g} %',
                      f'{_range(before["foam"][m_p])} %', _points(before['foam'][m_p], measured),
                      f'{_range(after["foam"][m_p])} %', _points(after['foam'][m_p], measured)])
    for m_p in before['rubber']:
        lines.append(['rubber: first-peak reduction, free against locked', f'm_p = {m_p:g} kg',
                      'almost none (0 %)', f'{_range(before["rubber"][m_p])} %',
                      _points(before['rubber'][m_p], 0.0), f'{_range(after["rubber"][m_p])} %',
                      _points(after['rubber'][m_p], 0.0)])
    for m_p in before['foam_trend']:
        lines.append([f'polyurethane: larger preload ({preloads})', f'm_p = {m_p:g} kg',
                      'small increments of the first peak, an earlier second peak',
                      _trend_text(before['foam_trend'][m_p]), '',
                      _trend_text(after['foam_trend'][m_p]), ''])
    for m_p in before['rubber_locked_rebounds']:
        lines.append(['rubber, locked: rebounds after the first peak', f'm_p = {m_p:g} kg',
                      'several, of relatively high values',
                      _rebound_text(before['rubber_locked_rebounds'][m_p]), '',
                      _rebound_text(after['rubber_locked_rebounds'][m_p]), ''])
        lines.append(['rubber, free: later impacts', f'm_p = {m_p:g} kg',
                      'lower second impacts',
                      f'largest {100 * before["rubber_free_rebound"][m_p]:.0f} % of the first',
                      '', f'largest {100 * after["rubber_free_rebound"][m_p]:.0f} % of the '
                      'first', ''])
    for m_p, speed in before['speed'].items():
        lossy = after['speed'][m_p]
        lines.append(['impact speed', f'm_p = {m_p:g} kg', f'about {tb.MEASURED_SPEED:g} m/s',
                      f'{speed:.3f} m/s', percent_change(speed, tb.MEASURED_SPEED),
                      f'{lossy:.3f} m/s', percent_change(lossy, tb.MEASURED_SPEED)])
    return md_table(['measured figure', 'case', 'measured', 'model before',
                     'difference [points]', 'combined model', 'difference [points]'], lines)


def _testbed_variant_table(summary, variants, masses) -> List[str]:
    mid = masses[len(masses) // 2]
    lines = []
    for v in variants:
        entry = summary.get(v.key)
        if entry is None:
            continue
        cells = [v.effect, f'`{v.key}`: {v.title}', v.role]
        for cover in ('foam', 'rubber'):
            for m_p in masses:
                span = entry[cover].get(m_p)
                own = cover in entry['own'] or v.key == 'model'
                # A variant that does not run a case leaves it as the model has it.
                cells.append(_range(span) if own and span is not None else '=')
        trend = entry['foam_trend'].get(mid)
        cells.append('=' if trend is None or ('foam' not in entry['own'] and v.key != 'model')
                     else f'{trend[0]:+.0f} %' if trend[-1] > 1 else '')
        rebounds = entry['rubber_locked_rebounds'].get(mid)
        cells.append('=' if rebounds is None else _rebound_text(rebounds))
        cells.append(_range(_span_of(entry['speed'].values()), '.3f'))
        lines.append(cells)
    masses_txt = [f'{m:g}' for m in masses]
    header = (['effect', 'variant', 'role']
              + [f'foam, m_p = {m} kg [%]' for m in masses_txt]
              + [f'rubber, m_p = {m} kg [%]' for m in masses_txt]
              + [f'foam first peak, lowest to highest preload, m_p = {mid:g} kg',
                 f'locked rubber rebounds, m_p = {mid:g} kg', 'speed [m/s]'])
    return md_table(header, lines)


def _span_of(values):
    values = list(values)
    return (min(values), max(values))


def _reference_bare(hist: StudyData) -> Dict[str, object]:
    """Return each bare-contact run of the reference arm's first pulse (peak, time, end)."""
    series: Dict[str, List] = {}
    for r in hist.rows:
        if r['cover.thickness [m]'] == 0.0:
            series.setdefault(str(r['series']), []).append((r['t [s]'],
                                                            r['head_accel [m/s^2]']))
    return {name: pulses(*zip(*samples))[0] for name, samples in series.items()}


def _testbed_timing_table(records: StudyData, hist: StudyData, ref) -> List[str]:
    lines = []
    quarter = records.facts['structural_quarter_period_s']
    rows = records.rows
    for key, cover in (('model', 'foam'), ('model', 'rubber'), ('bare', 'none'),
                       ('combined', 'foam'), ('combined', 'rubber')):
        for m_p in sorted(quarter):
            case = [r for r in rows if r['variant'] == key and r['cover'] == cover
                    and r['m_p [kg]'] == m_p]
            if not case:
                continue
            lock = [r for r in case if r['linkage.locked [-]']][0]
            free = min((r for r in case if not r['linkage.locked [-]']),
                       key=lambda r: r['linkage.preload [m]'])
            opening = free['opening_time [s]']
            lines.append([f'testbed, {"model" if key == "bare" else key}', cover, f'{m_p:g}',
                          f'{1e3 * quarter[m_p]:.2f}',
                          f'{1e3 * lock["first_peak_time [s]"]:.2f}',
                          f'{1e3 * lock["first_pulse_end [s]"]:.2f}',
                          '' if opening is None else f'{1e3 * opening:.3f}',
                          f'{1e3 * free["first_peak_time [s]"]:.2f}',
                          f'{1e3 * free["first_pulse_end [s]"]:.2f}',
                          f'{free["first_peak_reduction [%]"]:.0f}'])
    bare = _reference_bare(hist)
    if 'locked' in bare:
        free_name = next(n for n in bare if n != 'locked')
        lock, free = bare['locked'], bare[free_name]
        lock_ref = ref.with_overrides({'linkage.locked': True})
        lines.append(['reference arm, 2 m/s', 'none', '–',
                      f'{1e3 * tb.structural_quarter_period(lock_ref):.2f}',
                      f'{1e3 * lock.time_s:.2f}', f'{1e3 * lock.lobe_end_s:.2f}', '',
                      f'{1e3 * free.time_s:.2f} ({free_name})', f'{1e3 * free.lobe_end_s:.2f}',
                      f'{100 * (1 - free.value / lock.value):.0f}'])
    return md_table(['run', 'cover', 'm_p [kg]',
                     'locked structure passes the load on in [ms] (quarter period)',
                     'locked: first peak at [ms]', 'locked: first pulse ends [ms]',
                     'free (lowest preload): faces part at [ms]', 'free: first peak at [ms]',
                     'free: first pulse ends [ms]', 'first-peak reduction [%]'], lines)


def _bare_text(records: StudyData, hist: StudyData, ref) -> str:
    """Say why a bare contact is changed by the lock on the testbed and not on the arm."""
    quarter = records.facts['structural_quarter_period_s']
    bare = [r for r in records.rows if r['variant'] == 'bare']
    ref_runs = _reference_bare(hist)
    if not bare or 'locked' not in ref_runs:
        return ''
    locked = [r for r in bare if r['linkage.locked [-]']]
    ratios = [r['first_peak_time [s]'] / quarter[r['m_p [kg]']] for r in locked]
    reductions = [r['first_peak_reduction [%]'] for r in bare if not r['linkage.locked [-]']]
    free_name = next(n for n in ref_runs if n != 'locked')
    lock, free = ref_runs['locked'], ref_runs[free_name]
    q_ref = tb.structural_quarter_period(ref.with_overrides({'linkage.locked': True}))
    return (f"With no cover the skull spring alone sets the contact: the reference arm's "
            f'locked first peak comes at {1e3 * lock.time_s:.2f} ms, '
            f'{lock.time_s / q_ref:.1f} quarter periods of its heavy distal side '
            f'({1e3 * q_ref:.2f} ms), and the lock changes it by '
            f"{100 * (1 - free.value / lock.value):.0f} % ({free_name}); the testbed's "
            f'light distal side answers in '
            f'{value_span([1e3 * q for q in quarter.values()], ".2f")}'
            f' ms, its locked first peak comes {value_span(ratios, ".1f")} quarter periods in, '
            f'and the lock changes it by {value_span(reductions, ".0f")} %, more the heavier the '
            f'extra mass that arrives within the pulse.')


def _mm(preloads) -> str:
    return value_span([1e3 * x for x in preloads], 'g') + ' mm' if preloads else 'no preload'


def _testbed_remaining(summary, variants, facts) -> List[str]:
    """Say what the combined model still misses, and which bands would close it."""
    before, after = summary['model'], summary['combined']
    bands = [v for v in variants if v.role == 'band' and v.key in summary]
    masses = list(after['rubber'])
    out = []
    for m_p, measured in tb.MEASURED_FOAM_REDUCTION.items():
        if m_p not in after['foam']:
            continue
        span = after['foam'][m_p]
        near = tb.preloads_within(after['foam_by_preload'][m_p], measured)
        if _within(span, measured):
            continue
        closer = [f'`{v.key}` {_range(summary[v.key]["foam"][m_p])} %' for v in bands
                  if m_p in summary[v.key]['foam'] and 'foam' in summary[v.key]['own']
                  and tb.distance(summary[v.key]['foam'][m_p], measured) <= tb.AIM
                  < tb.distance(span, measured) + tb.AIM]
        where = (f'within ±{tb.AIM:g} points at x_so = {_mm(near)}' if near else
                 f'{tb.distance(span, measured) - tb.AIM:.0f} points beyond ±{tb.AIM:g} even '
                 f'at its nearest preload')
        out.append(f'- The polyurethane at m_p = {m_p:g} kg: {_range(span)} % against '
                   f'{measured:g} %, {where}. '
                   + (f'Bands that reach ±{tb.AIM:g} at some preload (each alone on the model '
                      f'as it was): ' + '; '.join(closer) + '.' if closer and not near else
                      ''))
    trend = after['foam_trend']
    rises = [trend[m][0] for m in trend]
    flat = [f'`{v.key}` {summary[v.key]["foam_trend"][m][0]:+.0f} %' for v in bands
            for m in [sorted(trend)[len(trend) // 2]]
            if 'foam' in summary[v.key]['own'] and m in summary[v.key]['foam_trend']
            and summary[v.key]['foam_trend'][m][0] < 0.5 * trend[m][0]]
    out.append(f'- The polyurethane\'s first peak rises by {value_span(rises, ".0f")} % from the '
               f'lowest preload to the highest where the prototype showed "small increments": '
               f'the threshold force at the tip (T_i / L2, '
               f'{value_span(facts["tip_threshold_force_n"], ".0f")} N) is of the order of the '
               f"foam's plateau force (A × area, {facts['plateau_force_n']:.0f} N), so the "
               f'preload sets much of the free first peak. '
               + ('Bands that halve the rise: ' + '; '.join(flat) + '.' if flat else
                  'No band halves the rise.'))
    rebounds = after['rubber_locked_rebounds']
    few = [m for m, (n, _) in rebounds.items() if n < 2]
    if few:
        times = {0: 'not at all', 1: 'once'}
        out.append('- The locked rubber rebounds '
                   + ', '.join(f'{times.get(rebounds[m][0], rebounds[m][0])} at m_p = {m:g} kg'
                               for m in few)
                   + ' in the combined model, where the prototype showed several ('
                   + ', '.join(f'{rebounds[m][0]} at {m:g} kg' for m in rebounds
                               if m not in few) + ').')
    speeds = after['speed']
    needed = [2.0 * math.degrees(math.asin(math.sin(math.radians(13.0)) * tb.MEASURED_SPEED
                                           / v)) for v in speeds.values()]
    out.append(f'- The impact speed: {value_span(list(speeds.values()), ".3f")} m/s against '
               f'about {tb.MEASURED_SPEED:g}. Friction and drag cannot account for it (they '
               'take '
               + value_span([100 * (1 - speeds[m] / before['speed'][m]) for m in speeds], '.1f')
               + f' %); a release from {value_span(needed, ".1f")}° instead of 26° would '
               '(v ∝ sin(a/2)), '
               f'or an impact before the bottom of the swing, or links that are not uniform '
               f'rods; the specification gives none of these, and "approximately 1.4 m/s" may be '
               f'a rounded figure. Lowering the speed to 1.4 m/s moves the reductions by '
               + _speed_effect(summary) + '.')
    others = []
    for k in ('combined-skull', 'combined-one-face'):
        if k in summary:
            spans = [_range(summary[k]['rubber'][m]) + ' %' for m in masses]
            others.append(f'`{k}` ' + ', '.join(spans))
    if others:
        masses_txt = ', '.join(f'{m:g}' for m in after['rubber'])
        out.append('- The rubber agrees with both the confined layer and the solid face; '
                   'without one of them it does not: ' + '; '.join(others) + f' at m_p = '
                   f"{masses_txt} kg. The dummy's material and the rubber's hardness are "
                   'not in the specification; the bonded faces rest on the friction estimate '
                   'above.')
    return out


def _speed_effect(summary) -> str:
    if 'speed-1.4' not in summary:
        return 'an amount the quick grid does not run'
    moves = [summary['speed-1.4'][c][m][k] - summary['model'][c][m][k]
             for c in ('foam', 'rubber') for m in summary['model'][c] for k in (0, 1)]
    return f'{min(moves):+.0f} to {max(moves):+.0f} points'


TESTBED_SOURCES = (
    '**The sensor** (`sensor`). The accelerometer the paper names, ICP 356A15, ±5 % from '
    '2 Hz to 5 kHz and ±500 g: the low end is the discharge of the sensing charge, a '
    'first-order high-pass (The Modal Shop, *Accelerometer frequency range: a tale of two '
    "specs*), corner 0.66 Hz; the high end is the sensing element's almost undamped "
    'resonance (typically above 20 kHz), here 22.9 kHz, where its gain is up 5 % at 5 kHz. '
    'The record is the head acceleration through both, then clipped at the range; its '
    '*first peak* is the largest value of its first positive lobe, as a plotted record shows '
    'the first contact pulse. `safe_linkage.core.sensor`.',
    '**The thin rubber layer** (`rubber-bonded`, `cover.material: elastomer`). Rubber is '
    'nearly incompressible: a 2 mm layer on a 4 cm² face (shape factor S = 2.82) that '
    'cannot slip at its faces compresses only by bulging at its edge, with the modulus '
    'E_a = E (1 + 2 k S²) (Gent and Lindley, Proc. Inst. Mech. Eng. 173, 1959), the bulk '
    'modulus 2 GPa in series. A 60 IRHD rubber (E = 4.45 MPa, k = 0.57, Lindley, '
    '*Engineering design with natural rubber*) gives 43.8 MPa, about 15 times the 3 MPa '
    'the model had. The cover is bonded to the tip; on the dummy its face is held by friction: '
    'in a bonded disc the pressure is parabolic, so holding the face at radius r takes a '
    'friction coefficient (t r / a²) / (1 − r² / a²), 0.39 at 0.8 a and 0.84 at 0.9 a, which '
    "a dry rubber face provides over most of its area (rubber's dry friction is of order 1: "
    '0.8 sliding, 1.0 static on concrete in a textbook table); `rubber-one-face` (a '
    'face free to slip, S / 2) is the lower bound, 50 and 75 IRHD the hardness band.',
    "**The contact** (`face-solid`). The skull spring K_h = 2e6 N/m is the reference arm's "
    "human head (the paper's Table 2); the testbed's dummy is a sliding mass, whose face "
    'is far stiffer (a 22.6 mm flat face on aluminium: 2 a E / (1 − ν²) = 1.8e9 N/m, '
    "Sneddon's flat punch). With a soft cover the cover sets the contact and the face does "
    'not matter; with the bonded rubber the face decides how short the first pulse is. '
    "`config/testbed.yaml` keeps 2e6 N/m: the specification does not give the dummy's "
    'material, so the solid face is an option here, shown against `face-1e7` and, in '
    '`combined-skull`, against the skull spring.',
    "**The testbed's structure** (`structure-37k`, `structure-10k`). The locked linkage is "
    "the 7.4e4 N·m/rad structural spring; the workbench's own flexibility (Figure 20's "
    'steep first segment) is in series with it, but the specification quotes no figure for '
    'it, so no value is adopted: the band shows what a structure half as stiff, and seven '
    'times softer, would do.',
    '**The extra mass** (`mass-decoupled`). m_p is lumped at 0.41 m on the proximal link, '
    "rigidly; a 2.7 kg steel block's own inertia about its centre is under 1 % of m_p L_p² "
    '(a 40 mm radius, 70 mm long cylinder), so only a compliant mounting could matter. Its '
    'bound, the mass not taking part in the impact at all (but still speeding the swing), '
    'is shown; the paper does not say how it is mounted.',
    "**Losses** (`losses`, `losses-plain`, `speed-1.4`). The pivot bearing, SKF's constant "
    'coefficient model, moment μ P d / 2 with μ = 0.0015 for a deep-groove ball bearing '
    '(Koyo: 0.01–0.02 for a plain bearing), 20 mm bore, under at most the weight plus the '
    'centripetal and tangential loads; air drag on a 40 mm (60 mm) wide arm broadside on, '
    'C_d = 1.98 (a long flat plate, Aeronautical Engineer Data Book). Both are closed-form '
    "integrals over the swing (`pendulum_impact_speed`). The release and the dummy's slide "
    'are not losses of the swing: a release angle read 1° off moves the speed by 3.8 % '
    "(v ∝ sin(a/2)); the slide's Coulomb friction (`head.slide_friction`, bands "
    '`slide-rolling` and `slide-plain`: μ = 0.0015 and 0.1, lubricated steel on steel) takes '
    "μ g off the dummy's acceleration while it slides.",
    "**The contact area** (`area-2`, `area-12`). The testbed's contact area is not given; "
    "the model takes the reference arm's 4 cm². It sets the foam's plateau force, hence "
    'how deep the locked impact drives the foam into densification.',
)
"""Each candidate effect of the testbed study: its source and what is decided."""


def _within(span, measured: float) -> bool:
    lo, hi = tb.points(span, measured)
    return max(abs(lo), abs(hi)) <= tb.AIM


def _open_runs(rows, duration: float) -> str:
    """Name the variants whose first contact the run cuts off (their first peak is a bound)."""
    cut = sorted({f'`{r["variant"]}` ({r["cover"]}, m_p = {r["m_p [kg]"]:g} kg, x_so = '
                  f'{1e3 * r["linkage.preload [m]"]:g} mm)' for r in rows
                  if not r['linkage.locked [-]'] and r['first_pulse_end [s]'] is not None
                  and r['first_pulse_end [s]'] >= 0.999 * duration})
    if not cut:
        return ''
    return (' The first contact lasts the whole run in ' + ', '.join(cut) + ': the free '
            'distal side stays pressed on the head, so the first peak there is a lower bound.')


def _testbed_verdict(summary) -> str:
    """Return a sentence on every measured figure: where the combined model agrees, where not."""
    before, after = summary['model'], summary['combined']
    foam = [m for m in tb.MEASURED_FOAM_REDUCTION if m in after['foam']]
    parts = []
    for m in foam:
        measured = tb.MEASURED_FOAM_REDUCTION[m]
        near = tb.preloads_within(after['foam_by_preload'][m], measured)
        lo, hi = tb.points(after['foam'][m], measured)
        parts.append(f'polyurethane at m_p = {m:g} kg: {_range(after["foam"][m])} % against '
                     f'{measured:g} % ({lo:+.0f} to {hi:+.0f} points; '
                     + (f'within ±{tb.AIM:g} at x_so = {_mm(near)})' if near else
                        f'outside ±{tb.AIM:g} at every preload)'))
    rubber = list(after['rubber'])
    fixed = [m for m in rubber if _within(after['rubber'][m], 0.0)]
    was = [m for m in rubber if _within(before['rubber'][m], 0.0)]
    parts.append(f'with the rubber the first peak is almost unchanged by the lock (within '
                 f'±{tb.AIM:g} points) for {len(fixed)} of {len(rubber)} extra masses, '
                 f'against {len(was)} in the model as it was'
                 + (f'; it takes both the confined layer and the solid dummy face (each alone '
                    f'leaves {_range(summary["rubber-bonded"]["rubber"][rubber[-1]])} % and '
                    f'{_range(summary["face-solid"]["rubber"][rubber[-1]])} % at '
                    f'{rubber[-1]:g} kg)' if 'rubber-bonded' in summary
                    and 'face-solid' in summary else ''))
    rebounds = [after['rubber_locked_rebounds'][m][0] for m in rubber]
    parts.append(f'the locked rubber rebounds {value_span(rebounds, "g")} times after the first '
                 f'peak (the model as it was: '
                 f'{value_span([before["rubber_locked_rebounds"][m][0] for m in rubber], "g")})')
    speeds = list(after['speed'].values())
    loss = [100.0 * (1.0 - after['speed'][m] / before['speed'][m]) for m in before['speed']]
    parts.append(f'the impact speed stays {value_span(speeds, ".2f")} m/s against about '
                 f'{tb.MEASURED_SPEED:g} (the pivot and the air take {value_span(loss, ".1f")} % '
                 f'off it)')
    return 'In the combined model: ' + '; '.join(parts) + '.'


def _testbed_figures(records: StudyData, rows, summary, chosen, masses, folder: str) -> None:
    """Draw the testbed's four figures into ``folder``."""
    covers = ['polyurethane 12 mm', 'rubber 2 mm']
    named = [dict(r, series=('polyurethane 12 mm' if r['cover'] == 'foam' else 'rubber 2 mm')
                  + f', m_p = {r["m_p [kg]"]:g} kg',
                  **{'arm.proximal_mass [kg]': r['m_p [kg]']})
             for r in rows if r['variant'] in ('model', 'combined')]
    figs.pendulum_figure(os.path.join(folder, 'pendulum.png'),
                         [r for r in named if r['variant'] == 'model'], covers,
                         records.facts['speeds'], column='first_peak [m/s^2]',
                         note='the model as it was')
    figs.pendulum_figure(os.path.join(folder, 'pendulum_combined.png'),
                         [r for r in named if r['variant'] == 'combined'], covers,
                         records.facts['lossy_speeds'], ylabel='recorded first peak [m/s²]',
                         column='first_peak [m/s^2]', note='the combined model, recorded')
    figs.testbed_figure(os.path.join(folder, 'testbed_options.png'), summary, chosen,
                        masses, tb.MEASURED_FOAM_REDUCTION)
    mid = masses[len(masses) // 2]
    figs.testbed_histories_figure(os.path.join(folder, 'testbed_histories.png'),
                                  records.facts['histories'], mid)


def testbed_section(records: StudyData, options: StudyData, hist: StudyData, ref,
                    folder: str) -> Section:
    rows = records.rows + options.rows
    summary = tb.summarise(rows)
    chosen = [v for v in tb.VARIANTS if v.key in summary and v.key != 'bare']
    analyses = {v.key for v in tb.VARIANTS if v.effect == 'sensor'}
    combined = next(v for v in tb.VARIANTS if v.key == 'combined')
    masses = sorted({r['m_p [kg]'] for r in rows})
    model_rows = [r for r in rows if r['variant'] == 'model']
    preloads = sorted({1e3 * r['linkage.preload [m]'] for r in model_rows
                       if not r['linkage.locked [-]']})
    preload_txt = f'x_so = {value_span(preloads, "g")} mm'
    _testbed_figures(records, rows, summary, chosen, masses, folder)
    before, after = summary['model'], summary['combined']
    threshold = [r['threshold_at_impact [N*m]'] for r in model_rows
                 if r['cover'] == 'foam' and r['linkage.preload [m]'] == 0.007]
    static = records.facts['threshold_7mm_static']
    at_impact = (f', {value_span(threshold, ".2f")} N·m at impact (the centrifugal pull and the '
                 f'axial weight take {value_span([static - t for t in threshold], ".2f")} N·m off)'
                 if threshold else '')
    body = [f'**Measured against the model** (the model as it was, and the combined model: '
            f'{combined.title}; free linkage at {preload_txt}):', '']
    body += _testbed_measured_table(summary, preload_txt)
    body += ['', f'The threshold at x_so = 7 mm: the paper uses {tb.MEASURED_THRESHOLD_7MM:g} '
             f'N·m (Table 4 measured 8.26); equations (1)–(2) give {static:.2f} N·m static'
             f'{at_impact}.', '',
             '**Each candidate effect on every case** (first-peak reduction, free against '
             'locked, over the preloads; `=` where the variant leaves that case as the model '
             'has it; `option` values have a source specific to the testbed and go into the '
             'combined model, `band` values show a sensitivity only; each on the model as it '
             'was, but the `combined` rows):', '']
    body += _testbed_variant_table(summary, chosen, masses)
    body += ['', '**The contact against the linkage** (why the first peak does or does not '
             'depend on the lock; times from first contact; the first pulse is the first '
             "contact, or for the combined model the record's first positive lobe):", '']
    body += _testbed_timing_table(records, hist, ref)
    body += ['', 'A lock changes the first peak only as far as the locked structure passes '
             'the load on to the rest of the arm before that peak: it needs about a quarter '
             "period of the distal side on the structural spring. The polyurethane's peak "
             'comes several milliseconds in, long after, so the whole pendulum pushes through '
             'the locked linkage and freeing it cuts the peak; a stiff contact peaks sooner '
             "than the structure can answer, so the first peak is the distal side's alone, "
             'locked or not, and the rest of the arm arrives afterwards as rebounds. '
             + _bare_text(records, hist, ref), '',
             '**The candidate effects, their sources and what is decided:**', '']
    body += [f'- {text}' for text in TESTBED_SOURCES]
    body += ['', '**What remains:**', '']
    body += _testbed_remaining(summary, chosen, records.facts)
    ratio = records.facts['swing_ratio']
    body += ['', f'The linkage stays closed on the way down: the largest bending moment it '
             f'carries during the swing is {100 * ratio:.0f} % of its threshold at the '
             f'smallest preload.', '',
             # Each run once: the sensor variants are records of the model's runs.
             run_flags([r for r in rows if r['variant'] not in analyses])
             + _open_runs(rows, records.facts['duration_s'])]

    def per_mass(entry, cover):
        return ', '.join(f'{_range(entry[cover][m])} %' for m in entry[cover])
    masses_txt = ', '.join(f'{m:g}' for m in masses)
    measured = ', '.join(f'{tb.MEASURED_FOAM_REDUCTION[m]:g} %' for m in masses
                         if m in tb.MEASURED_FOAM_REDUCTION)
    return Section(
        "Pendulum testbed: the model against the prototype's measured impacts",
        f'Released from 26°, the testbed hits at a speed set by its extra mass (m_p = '
        f'{masses_txt} kg). Freeing the linkage ({preload_txt}) lowers the first peak of head '
        f'acceleration, per extra mass, by {per_mass(before, "foam")} with the polyurethane '
        f'and {per_mass(before, "rubber")} with the rubber in the model as it was, and by '
        f'{per_mass(after, "foam")} and {per_mass(after, "rubber")} in the combined model '
        f'({combined.title}), each candidate effect beside them on its own.',
        f'The prototype measured {measured} with the polyurethane and an almost unchanged '
        f'first peak with the rubber, then high rebounds when locked (single experiments). '
        + _testbed_verdict(summary) + ' Nothing is fitted to the measured figures: each '
        "variant's value comes from the source named with it.",
        body, ['pendulum.png', 'pendulum_combined.png', 'testbed_options.png',
               'testbed_histories.png'],
        [('testbed_records.csv', records.columns), ('testbed_options.csv', options.columns)])
