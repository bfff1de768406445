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
Plots of impacts: force and head acceleration against time (matplotlib, loaded lazily).

``plot_analyses`` draws the impacts found in bags (``safe-linkage analyze --plot``),
``plot_simulation`` one simulated impact (``safe-linkage simulate --plot``).
"""

import os
from pathlib import Path
from typing import List, Sequence

from safe_linkage.analysis.outputs import ensure_folder, output_names
from safe_linkage.analysis.records import BagAnalysis, ImpactAnalysis
from safe_linkage.core.impact import ImpactResult

__all__ = ['plot_analyses', 'plot_simulation']


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    return plt


def _title(name: str, impact: ImpactAnalysis) -> str:
    if impact.locked is None:
        state = ''
    elif impact.locked:
        state = ', locked'
    elif impact.preload_m is not None:
        state = f', free, x_so = {1e3 * impact.preload_m:.3g} mm'
    else:
        state = ', free'
    return f'{name}: impact {impact.index}{state}, HIC36 = {impact.hic36:.2f}'


def _plot_impact(plt, name: str, impact: ImpactAnalysis, path: Path) -> None:
    s = impact.series
    fig, (ax_f, ax_a) = plt.subplots(2, 1, sharex=True, figsize=(7, 5), dpi=110)
    if len(s.force_t):
        ax_f.plot(1e3 * s.force_t, s.force_n, color='tab:red')
    else:
        ax_f.text(0.5, 0.5, 'no force topic', ha='center', va='center',
                  transform=ax_f.transAxes)
    ax_f.set_ylabel('contact force [N]')
    ax_a.plot(1e3 * s.accel_t, s.accel_mps2, color='tab:blue')
    ax_a.axvspan(1e3 * impact.hic36_t1_s, 1e3 * impact.hic36_t2_s, color='tab:blue',
                 alpha=0.15, label=f'HIC36 window ({impact.hic36:.2f})')
    ax_a.set_ylabel('head acceleration [m/s²]')
    ax_a.set_xlabel('time [ms]')
    ax_a.legend(loc='upper right')
    ax_f.set_title(_title(name, impact))
    for ax in (ax_f, ax_a):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _plot_overlay(plt, names: Sequence[str], analyses: Sequence[BagAnalysis],
                  path: Path) -> None:
    fig, (ax_f, ax_a) = plt.subplots(2, 1, sharex=True, figsize=(7, 5), dpi=110)
    for name, a in zip(names, analyses):
        for impact in a.impacts:
            s = impact.series
            label = f'{name} #{impact.index}'
            if len(s.force_t):
                ax_f.plot(1e3 * (s.force_t - impact.start_s), s.force_n, label=label)
            ax_a.plot(1e3 * (s.accel_t - impact.start_s), s.accel_mps2, label=label)
    ax_f.set_ylabel('contact force [N]')
    ax_a.set_ylabel('head acceleration [m/s²]')
    ax_a.set_xlabel('time from impact start [ms]')
    ax_f.set_title('impacts overlaid')
    for ax in (ax_f, ax_a):
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc='upper right', fontsize='small')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_analyses(analyses: Sequence[BagAnalysis], folder: os.PathLike) -> List[Path]:
    """
    Plot each impact (``<bag>_impact<N>.png``) and all of them overlaid (``overlay.png``).

    Parameters
    ----------
    analyses
        The analysed bags (with their series kept).
    folder
        Created if missing.

    Returns
    -------
    list of Path
        The images written.

    """
    out = ensure_folder(folder, '--plot')
    plt = _pyplot()
    names = output_names(analyses)
    written = []
    for name, a in zip(names, analyses):
        for impact in a.impacts:
            if impact.series is None:
                continue
            path = out / f'{name}_impact{impact.index}.png'
            _plot_impact(plt, name, impact, path)
            written.append(path)
    overlay = out / 'overlay.png'
    _plot_overlay(plt, names, [a for a in analyses
                               if all(i.series is not None for i in a.impacts)], overlay)
    written.append(overlay)
    return written


def plot_simulation(result: ImpactResult, path: os.PathLike) -> None:
    """
    Plot contact force and head acceleration of a simulated impact against time.

    Parameters
    ----------
    result
        The run (with its time series).
    path
        The image file; its suffix picks the format (``.png``, ``.svg``, ...).

    """
    plt = _pyplot()
    series = result.series
    fig, (ax_f, ax_a) = plt.subplots(2, 1, sharex=True, figsize=(7, 5), dpi=120)
    t_ms = 1e3 * series.t
    ax_f.plot(t_ms, series.contact_force, color='tab:red')
    ax_f.set_ylabel('contact force [N]')
    ax_a.plot(t_ms, series.head_accel, color='tab:blue')
    ax_a.set_ylabel('head acceleration [m/s²]')
    ax_a.set_xlabel('time [ms]')
    s = result.summary
    ax_a.axvspan(1e3 * s.hic36_t1_s, 1e3 * s.hic36_t2_s, color='tab:blue', alpha=0.15,
                 label=f'HIC36 = {s.hic36:.2f}')
    ax_a.legend(loc='upper right')
    state = 'locked' if s.locked else f'x_so = {1e3 * s.preload_m:.3g} mm'
    ax_f.set_title(f'{result.scenario.name}: {state}, {result.scenario.impact.speed:g} m/s')
    for ax in (ax_f, ax_a):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
