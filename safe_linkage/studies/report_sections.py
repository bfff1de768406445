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
The texts, tables and figures of the paper-studies report's theoretical studies.

Each ``*_section`` function turns a study's rows into a :class:`Section` of ``report.md``:
what it shows, how it compares with what the paper reports, its figure and its data; the
text helpers (:func:`value_span`, :func:`percent_change`, :func:`run_flags`,
:func:`md_table`) are shared with :mod:`.report_testbed`.
"""

from dataclasses import dataclass
import math
import os
from typing import Dict, List, Mapping, Sequence, Tuple

from safe_linkage.studies import paper_figures as figs
from safe_linkage.studies.paper_studies import StudyData
from safe_linkage.studies.reproduce import PAPER_LOCKED

__all__ = ['Section', 'NO_PAPER', 'md_table', 'percent_change', 'value_span', 'run_flags',
           'law_section', 'table4_section', 'history_sections', 'cover_section',
           'payload_section', 'threshold_section', 'permissible_section']


# -- text formatting ----------------------------------------------------------------

def percent_change(a: float, b: float) -> str:
    return f'{100.0 * (a / b - 1.0):+.1f} %'


def value_span(values: Sequence[float], fmt: str = '.1f', unit: str = '') -> str:
    lo, hi = min(values), max(values)
    if f'{lo:{fmt}}' == f'{hi:{fmt}}':
        return f'{lo:{fmt}}{unit}'
    return f'{lo:{fmt}}–{hi:{fmt}}{unit}'


def _rising(values: Sequence[float]) -> bool:
    return all(b >= a for a, b in zip(values, values[1:]))


def run_flags(rows: Sequence[Mapping[str, object]]) -> str:
    """Say which runs' figures need care: a truncated contact or the mechanical stop."""
    cut = sum(1 for r in rows if r.get('truncated [-]'))
    open_ = sum(1 for r in rows if not r.get('figures_final [-]', True))
    stop = sum(1 for r in rows if r.get('stop_reached [-]'))
    parts = []
    if cut:
        one = cut == 1
        parts.append(f'{cut} of the {len(rows)} runs {"ends" if one else "end"} while the tip '
                     f'still presses on the head; '
                     + (f'in {open_} of them the peaks or HIC36 window fall in that cut-off '
                        f'contact, so their figures are lower bounds' if open_ else
                        f'in {"it" if one else "all of them"} the peaks and the HIC36 window '
                        f'come from earlier, completed contacts, so the figures stand'))
    if stop:
        parts.append(f'{stop} of the {len(rows)} runs {"reaches" if stop == 1 else "reach"} '
                     f'the mechanical stop of the linkage (from there it is as stiff as a '
                     f'locked one)')
    if not parts:
        return (f'None of the {len(rows)} runs reaches the mechanical stop or ends with the '
                f'contact still on.')
    text = '; '.join(parts)
    return text[0].upper() + text[1:] + '.'


NO_PAPER = ('The specification quotes no published figure for this study, so there is '
            "nothing of the paper's to set beside ours; these are the model's own results.")


@dataclass
class Section:
    title: str
    shows: str
    compare: str
    body: List[str]
    figures: List[str]
    data: List[Tuple[str, Sequence[str]]]


def md_table(header: Sequence[str], lines: Sequence[Sequence[str]]) -> List[str]:
    out = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    out += ['| ' + ' | '.join(line) + ' |' for line in lines]
    return out


# -- the studies' texts and figures --------------------------------------------------------

def law_section(data: StudyData, folder: str) -> Section:
    rows = data.rows
    figs.curves_figure(os.path.join(folder, 'linkage_law.png'),
                       'Linkage torque and stiffness against rotation past the threshold', [
                           {'rows': _series(rows, 'x_so [m]', 'x_so = {:g} mm', 1e3),
                            'x': 'opening [deg]', 'y': 'torque [N*m]',
                            'xlabel': 'rotation past the threshold β [°]',
                            'ylabel': 'holding torque T(β) [N·m]', 'title': 'Torque, eq. (5)',
                            'legend': 'upper left'},
                           {'rows': _series(rows, 'x_so [m]', 'x_so = {:g} mm', 1e3),
                            'x': 'opening [deg]', 'y': 'stiffness [N*m/rad]',
                            'xlabel': 'rotation past the threshold β [°]',
                            'ylabel': 'stiffness dT/dβ [N·m/rad]',
                            'title': 'Stiffness, eq. (6)', 'legend': 'lower left'}])
    at0 = [r['stiffness [N*m/rad]'] for r in rows if r['opening [deg]'] == 0.0]
    last = max(r['opening [deg]'] for r in rows)
    end = {r['x_so [m]']: r for r in rows if r['opening [deg]'] == last}
    ends = ', '.join(f'{v["stiffness [N*m/rad]"]:.1f} N·m/rad at {1e3 * k:g} mm'
                     for k, v in end.items())
    return Section(
        'Linkage torque and stiffness against rotation',
        f'Past its threshold the linkage gives way with a stiffness of {value_span(at0)} N·m/rad '
        f'at every preload, and the stiffness falls with rotation, the more for a higher '
        f'preload (at {last:g}°: {ends}).',
        'The specification states that right after the threshold the stiffness is '
        f'K_s r², independent of the preload: ours is {value_span(at0, ".2f")} N·m/rad for every '
        f'preload shown, as the paper says.',
        [], ['linkage_law.png'], [('linkage_law.csv', data.columns)])


def _series(rows, column, fmt, scale):
    return [dict(r, series=fmt.format(scale * r[column])) for r in rows]


def table4_section(data: StudyData, folder: str) -> Section:
    rows = data.rows
    figs.table4_figure(os.path.join(folder, 'table4.png'), rows)
    lines = [[f'{1e3 * r["x_so [m]"]:g}', f'{r["threshold_ours [N*m]"]:.3f}',
              f'{r["threshold_paper_theory [N*m]"]:g}',
              f'{r["threshold_paper_measured [N*m]"]:g}',
              percent_change(r['threshold_ours [N*m]'], r['threshold_paper_measured [N*m]']),
              f'{r["stiffness_ours [N*m/rad]"]:.2f}', f'{r["stiffness_paper_theory [N*m/rad]"]:g}',
              f'{r["stiffness_measured_low [N*m/rad]"]:g}–'
              f'{r["stiffness_measured_high [N*m/rad]"]:g}'] for r in rows]
    theory_gap = max(abs(r['threshold_ours [N*m]'] - r['threshold_paper_theory [N*m]'])
                     for r in rows)
    measured = [100.0 * (r['threshold_ours [N*m]'] / r['threshold_paper_measured [N*m]'] - 1)
                for r in rows]
    k = rows[0]['stiffness_ours [N*m/rad]']
    k_gap = max(abs(r['stiffness_ours [N*m/rad]'] - r['stiffness_paper_theory [N*m/rad]'])
                for r in rows)
    lo, hi = rows[0]['stiffness_measured_low [N*m/rad]'], rows[0][
        'stiffness_measured_high [N*m/rad]']
    body = md_table(['x_so [mm]', 'T_i ours [N·m]', 'T_i paper theory', 'T_i measured',
                     'ours vs measured', 'K ours [N·m/rad]', 'K paper theory',
                     'K measured'], lines)
    return Section(
        "Table 4: theory beside the prototype's measurements",
        'Equations (1), (2) and (6) with the prototype spring give the threshold and the '
        'stiffness after it, here beside the values measured on the prototype.',
        f"Our theoretical values match the paper's theoretical columns to within "
        f'{theory_gap:.3f} N·m (its rounding) and {k_gap:.2f} '
        f'N·m/rad; against the measurements the threshold differs by '
        f'{min(measured):+.1f} % to {max(measured):+.1f} %, and the theoretical stiffness '
        f'{k:.1f} N·m/rad lies {100 * (1 - k / lo):.0f}–{100 * (1 - k / hi):.0f} % below the '
        f"measured {lo:g}–{hi:g} N·m/rad, as the paper's own theory does.",
        body, ['table4.png'], [('table4.csv', data.columns)])


def history_sections(data: StudyData, folder: str) -> List[Section]:
    rows = data.rows
    table: StudyData = data.facts['table']
    covers = sorted({r['cover.thickness [m]'] for r in rows}, reverse=True)
    names = [(c, f'{1e3 * c:g} mm foam cover' if c > 0 else 'no cover') for c in covers]
    quantities = [('head_accel [m/s^2]', 'head acceleration [m/s²]'),
                  ('contact_force [N]', 'contact force [N]')]
    figs.histories_figure(os.path.join(folder, 'time_histories.png'), rows, 0.025, names,
                          'Reference arm at 2 m/s: the first impact (first 25 ms)',
                          quantities)
    duration = max(r['t [s]'] for r in rows)
    figs.histories_figure(os.path.join(folder, 'time_histories_full.png'), rows, duration,
                          names, f'Reference arm at 2 m/s: the whole {1e3 * duration:.0f} ms '
                          'run (the second impact as the distal link swings back)',
                          quantities[1:])
    t = table.rows
    foam = [r for r in t if r['cover.thickness [m]'] == covers[0]]
    bare = [r for r in t if r['cover.thickness [m]'] == 0.0]

    def describe(part):
        free = [r for r in part if not r['linkage.locked [-]']]
        lock = [r for r in part if r['linkage.locked [-]']][0]
        force = [r['first_peak_force [N]'] / lock['first_peak_force [N]'] for r in free]
        hic = [r['hic36 [-]'] / lock['hic36 [-]'] for r in free]
        second = [f'{1e3 * r["linkage.preload [m]"]:g}' for r in free
                  if r['contact_phases [-]'] >= 2]
        return free, lock, force, hic, second
    free, lock, force, hic, second = describe(foam)
    rise_f = _rising([r['first_peak_force [N]'] for r in free])
    rise_h = _rising([r['hic36 [-]'] for r in free])
    bfree, block, bforce, bhic, bsecond = describe(bare) if bare else (None,) * 5
    compare = (
        f'The paper reports the free linkage well below the locked case, rising with the '
        f'preload, and a second impact as the distal link swings back. Ours, with the '
        f'{1e3 * covers[0]:g} mm foam: the first-impact peak force is '
        f'{value_span([100 * f for f in force], ".0f")} % of the locked one and HIC36 '
        f'{value_span([100 * h for h in hic], ".0f")} %, '
        + ('both rising with the preload' if rise_f and rise_h else
           'not rising steadily with the preload') +
        ('; a second contact follows for x_so = ' + ', '.join(second) + ' mm'
         if second else '; no second contact within the run') + '.')
    if bare:
        compare += (f' With no cover the free linkage gives a first-impact peak force of '
                    f'{value_span([100 * f for f in bforce], ".0f")} % and HIC36 '
                    f'{value_span([100 * h for h in bhic], ".0f")} % of the locked arm.')
    hist = Section(
        'Head acceleration and contact force against time',
        'Freeing the linkage lowers the first pulse of head acceleration and contact force'
        + ('; the higher the preload, the closer it stays to the locked arm.'
           if rise_f and rise_h else ', though not steadily more with a lower preload.'),
        compare, [run_flags(t)],
        ['time_histories.png', 'time_histories_full.png'],
        [('time_histories.csv', data.columns)])
    lines = [['locked (paper, Table 3 rigid)', f'{1e3 * covers[0]:g} mm',
              f'{PAPER_LOCKED["peak_force_n"]:g}', f'{PAPER_LOCKED["peak_accel_mps2"]:g}',
              f'{PAPER_LOCKED["hic36"]:g}', '', '']]
    for r in t:
        lines.append([f'{r["series"]} (ours)', f'{1e3 * r["cover.thickness [m]"]:g} mm'
                      if r['cover.thickness [m]'] > 0 else 'none',
                      f'{r["peak_force [N]"]:.1f}', f'{r["peak_accel [m/s^2]"]:.1f}',
                      f'{r["hic36 [-]"]:.2f}', f'{r["first_peak_force [N]"]:.1f}',
                      f'{r["contact_phases [-]"]}'])
    body = md_table(['linkage', 'cover', 'peak force [N]', 'peak accel [m/s²]', 'HIC36',
                     'first-impact peak force [N]', 'contacts'], lines)
    ours = lock
    peak = Section(
        'Peak force, peak acceleration and HIC36, with the published locked row',
        'The injury figures of the runs above in one table, the published locked (rigid) '
        'row on top.',
        f'Our locked arm with the {1e3 * covers[0]:g} mm foam gives '
        f'{ours["peak_force [N]"]:.1f} N '
        f'({percent_change(ours["peak_force [N]"], PAPER_LOCKED["peak_force_n"])} '
        f'against the paper\'s {PAPER_LOCKED["peak_force_n"]:g} N), '
        f'{ours["peak_accel [m/s^2]"]:.1f} m/s² '
        f'({percent_change(ours["peak_accel [m/s^2]"], PAPER_LOCKED["peak_accel_mps2"])} against '
        f'{PAPER_LOCKED["peak_accel_mps2"]:g}) and HIC36 {ours["hic36 [-]"]:.2f} '
        f'({percent_change(ours["hic36 [-]"], PAPER_LOCKED["hic36"])} against '
        f'{PAPER_LOCKED["hic36"]:g}); the free rows are the model\'s own figures.',
        body, [], [('peak_table.csv', table.columns)])
    return [hist, peak]


def _best_cover_text(rows, metric='force_reduction [%]') -> str:
    parts = []
    for name, part in _free_groups(rows).items():
        values = [r[metric] for r in part]
        best = max(part, key=lambda r: r[metric])
        parts.append(f'{name}: {value_span(values, ".0f")} %, largest at '
                     f'{1e3 * best["cover.thickness [m]"]:g} mm')
    return '; '.join(parts)


def _free_groups(rows):
    out: Dict[str, List[Mapping[str, object]]] = {}
    for r in rows:
        if not r['linkage.locked [-]']:
            out.setdefault(str(r['series']), []).append(r)
    return out


def cover_section(data: StudyData, folder: str, title: str, what: str, fixed: str) -> Section:
    rows = data.rows
    free = [r for r in rows if not r['linkage.locked [-]']]
    figs.curves_figure(os.path.join(folder, f'{data.key}.png'),
                       f'Peak-force reduction against cover thickness, for several {what} '
                       f'({fixed})', [
                           {'rows': free, 'x': 'cover.thickness [m]', 'xscale': 1e3,
                            'y': 'force_reduction [%]', 'xlabel': 'cover thickness [mm]',
                            'ylabel': 'peak-force reduction vs locked [%]',
                            'title': 'Reduction by the free linkage'},
                           {'rows': rows, 'x': 'cover.thickness [m]', 'xscale': 1e3,
                            'y': 'peak_force [N]', 'xlabel': 'cover thickness [mm]',
                            'ylabel': 'peak contact force [N]', 'logy': True,
                            'title': 'Peak force (dashed: locked)'}])
    return Section(
        f'Peak-force reduction against cover thickness, for several {what}',
        f'How much freeing the linkage cuts the peak contact force (against the same arm '
        f'locked) as the cover thickens from '
        f'{value_span([1e3 * r["cover.thickness [m]"] for r in rows], "g")} '
        f'mm ({fixed}); reduction per curve: {_best_cover_text(rows)}.',
        NO_PAPER, [run_flags(rows)], [f'{data.key}.png'], [(f'{data.key}.csv', data.columns)])


def payload_section(data: StudyData, folder: str, title: str, fixed: str,
                    logy: bool) -> Section:
    rows = data.rows
    figs.curves_figure(os.path.join(folder, f'{data.key}.png'), f'{title} ({fixed})', [
        {'rows': rows, 'x': 'arm.payload [kg]', 'y': 'hic36 [-]', 'xlabel': 'payload [kg]',
         'ylabel': 'HIC36 [-]', 'hic': True, 'logy': logy, 'title': 'HIC36 (dashed: locked)'},
        {'rows': rows, 'x': 'arm.payload [kg]', 'y': 'peak_force [N]',
         'xlabel': 'payload [kg]', 'ylabel': 'peak contact force [N]', 'logy': logy,
         'title': 'Peak contact force (dashed: locked)'}])
    parts = []
    for name, part in _free_groups(rows).items():
        hic = [r['hic36 [-]'] for r in part]
        red = [r['hic36_reduction [%]'] for r in part]
        parts.append(f'{name}: HIC36 {value_span(hic, ".1f")}, '
                     f'{value_span(red, ".0f")} % below locked')
    locked = [r for r in rows if r['series'] == 'locked']
    lock_txt = (f'; locked: HIC36 {value_span([r["hic36 [-]"] for r in locked], ".1f")}'
                if locked else '')
    top = max(r['arm.payload [kg]'] for r in rows)
    heavy = [r for r in rows if r['arm.payload [kg]'] == top
             and r['hic36 [-]'] <= figs.HIC_LIMITS[0]]
    free_under = [str(r['series']) for r in heavy if not r['linkage.locked [-]']]
    lock_under = [str(r['series']).replace(', locked', '') for r in heavy
                  if r['linkage.locked [-]']]
    under = (f'At {top:g} kg HIC36 stays at or below 10 for '
             + (', '.join(free_under) + ' free' if free_under else 'no free curve')
             + ('; locked, for ' + ', '.join(lock_under) if lock_under else '') + '.')
    return Section(
        title, f'HIC36 and peak force as the payload grows from '
               f'{value_span([r["arm.payload [kg]"] for r in rows], "g")} kg ({fixed}): '
               + '; '.join(parts) + lock_txt + '. ' + under,
        NO_PAPER, [run_flags(rows)], [f'{data.key}.png'], [(f'{data.key}.csv', data.columns)])


def threshold_section(data: StudyData, folder: str) -> Section:
    rows = data.rows
    free = [r for r in rows if not r['linkage.locked [-]']]
    locked = [r for r in rows if r['linkage.locked [-]']][0]
    figs.curves_figure(
        os.path.join(folder, 'threshold_stiffness.png'),
        'HIC36 against the torque threshold for several spring stiffnesses (reference arm, '
        '10 mm foam, 2 m/s)', [
            {'rows': free, 'x': 'threshold [N*m]', 'y': 'hic36 [-]',
             'xlabel': 'torque threshold T_i [N·m]', 'ylabel': 'HIC36 [-]', 'hic': True,
             'title': f'HIC36 (locked arm: {locked["hic36 [-]"]:.2f})'},
            {'rows': [r for r in free if r['hic36_vs_prototype_spring [%]'] is not None],
             'x': 'threshold [N*m]', 'y': 'hic36_vs_prototype_spring [%]',
             'xlabel': 'torque threshold T_i [N·m]',
             'ylabel': 'HIC36 against the 44 kN/m spring [%]',
             'title': 'The same, relative to the prototype spring'},
            {'rows': free, 'x': 'threshold [N*m]', 'y': 'max_linkage_angle [rad]',
             'yscale': 180.0 / math.pi, 'xlabel': 'torque threshold T_i [N·m]',
             'ylabel': 'largest linkage rotation [°]', 'title': 'How far the linkage opens'}])
    rel = [abs(r['hic36_vs_prototype_spring [%]']) for r in free
           if r['hic36_vs_prototype_spring [%]'] is not None]
    worst = max(free, key=lambda r: abs(r['hic36_vs_prototype_spring [%]'] or 0.0))
    thresholds = sorted({round(r['threshold [N*m]'], 9) for r in free})
    low = [r for r in free if round(r['threshold [N*m]'], 9) == thresholds[0]]
    angles = [math.degrees(r['max_linkage_angle [rad]']) for r in low]
    return Section(
        'HIC36 against threshold for several spring stiffnesses',
        f'At an equal threshold the spring stiffness changes HIC36 by at most '
        f'{max(rel):.1f} % against the 44 kN/m spring over '
        f'{value_span([r["linkage.spring_stiffness [N/m]"] / 1e3 for r in free], "g")} kN/m '
        f'(largest for {worst["series"]} at T_i = {worst["threshold [N*m]"]:.3g} N·m): the '
        f'threshold sets HIC36 ({value_span([r["hic36 [-]"] for r in free], ".2f")} over T_i = '
        f'{thresholds[0]:g}–{thresholds[-1]:g} N·m, against {locked["hic36 [-]"]:.2f} locked), '
        f'while the stiffness sets how far the linkage then opens '
        f'({value_span(angles, ".0f")}° at '
        f'{thresholds[0]:g} N·m). Each spring is given 60 mm of compression past its preload '
        f'before it is solid, so the comparison is of stiffness, not of travel.',
        NO_PAPER, [run_flags(rows)], ['threshold_stiffness.png'],
        [('threshold_stiffness.csv', data.columns)])


# -- the pendulum testbed against the prototype ----------------------------------------------

def permissible_section(data: StudyData, folder: str) -> Section:
    from safe_linkage.core.pfl import region_for

    rows = data.rows
    regions = list(dict.fromkeys(str(r['pfl.region [-]']) for r in rows))
    model = 'energy model (Annex A.3)'
    panels, parts, lines = [], [], []
    for key in regions:
        region = region_for(key)
        part = [r for r in rows if r['pfl.region [-]'] == key]
        locked = [r for r in part if r['linkage.locked [-]']]
        curves = part + [dict(r, series=model, **{'permissible_speed [m/s]':
                                                  r['energy_model_speed [m/s]']})
                         for r in locked]
        panels.append({'rows': curves, 'x': 'arm.payload [kg]', 'y': 'permissible_speed [m/s]',
                       'xlabel': 'payload [kg]', 'ylabel': 'permissible impact speed [m/s]',
                       'title': f'{region.name} ({region.area().name.lower()}, '
                                f'{part[0]["force_limit [N]"]:g} N)'})
        spans = {series: value_span([r['permissible_speed [m/s]'] for r in part
                                     if r['series'] == series], '.3f')
                 for series in dict.fromkeys(str(r['series']) for r in part)}
        parts.append(f'{region.name.lower()}: ' + ', '.join(
            f'{series} {span} m/s' for series, span in spans.items())
            + '; the energy model '
            f'{value_span([r["energy_model_speed [m/s]"] for r in locked], ".3f")} m/s')
        for r in locked:
            same = [q for q in part if q['arm.payload [kg]'] == r['arm.payload [kg]']]
            by = {q['series']: q for q in same}
            planned = by.get('free, planned preload')
            none = by.get('free, no preload')
            lines.append([region.name, f'{r["arm.payload [kg]"]:g}',
                          f'{r["permissible_speed [m/s]"]:.3f}',
                          f'{planned["permissible_speed [m/s]"]:.3f} '
                          f'(x_so {1e3 * planned["linkage.preload [m]"]:.3g} mm)',
                          f'{none["permissible_speed [m/s]"]:.3f}',
                          f'{r["energy_model_speed [m/s]"]:.3f}'])
    figs.curves_figure(os.path.join(folder, 'permissible_speed.png'),
                       'ISO/TS 15066: the largest impact speed within the limits of the head '
                       'regions against payload (reference arm, 10 mm foam, 4 cm²)', panels)
    tolerance = max(r['upper_speed [m/s]'] - r['permissible_speed [m/s]'] for r in rows)
    body = md_table(['region', 'payload [kg]', 'locked [m/s]', 'free, planned preload [m/s]',
                     'free, no preload [m/s]', 'energy model [m/s]'], lines)
    head = [region_for(k).name.lower() for k in regions
            if not region_for(k).transient_permissible]
    rule = (f'Transient contact with the {" and with the ".join(head)} is not permissible '
            'under ISO/TS 15066 (Table A.2 gives no transient values): every impact of this '
            'model is transient, so its verdict there is "not permissible" at any speed. The '
            'speeds above hold the simulated contact to the quasi-static limits of these '
            'regions, applied unchanged (never twice them)' if head else
            'The speeds above hold the simulated (transient) contact to the transient limits')
    body += ['', f'{rule}, with the pressure '
             f"over the cover's 4 cm²; each is a speed simulated within the limits, with one "
             f'at most {tolerance:.3g} m/s higher simulated over them. The planned preload is '
             "the preload controller's rule for the payload and the default motion "
             '(`safe-linkage min-preload`). The energy model is the same locked and free: '
             'its robot mass m_R = M/2 + m_L does not see the linkage.', '', _flags_pfl(rows)]
    return Section(
        'ISO/TS 15066: permissible speed against payload, locked and free',
        'The largest impact speed at which the simulated contact stays within the limits '
        'of the head regions, as the payload grows: ' + '; '.join(parts) + '.',
        "The paper predates ISO/TS 15066 and reports no permissible speed; the standard's "
        'own estimate, the energy model of its Annex A.3, is drawn beside the simulated '
        "one. It is lower because its body is a linear spring of the region's stiffness "
        'between two free masses, where the model has the foam cover (soft, then '
        "densifying) in series with the skull, the head on its neck and the arm's own "
        'inertia and linkage (docs/pfl.md).',
        body, ['permissible_speed.png'], [('permissible_speed.csv', data.columns)])


def _flags_pfl(rows) -> str:
    cut = sum(1 for r in rows if r['truncated [-]'])
    open_ = sum(1 for r in rows if not r['force_final [-]'])
    if not cut:
        return (f'None of the {len(rows)} searches ends a run with the contact still on at '
                f'its bracketing speeds.')
    one = cut == 1
    return (f'{cut} of the {len(rows)} searches {"has" if one else "have"} a run at its '
            f'bracketing speeds that ends while the tip still presses on the head (a later '
            f'contact, as the distal link swings back); '
            + (f'in {open_} of them that contact holds the peak force, a lower bound.'
               if open_ else 'in every one the peak force comes from an earlier, completed '
               'contact, so the speeds stand.'))


# -- the run -------------------------------------------------------------------------------
