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
``safe-linkage view BAG OUT.png``: the robot model and one impact's plots, from a bag.

The arm is drawn from the bag's own ``robot_description`` at its recorded ``joint_states``
(world axes, REP 103: z up), before the approach, at first contact and at the peak
force; beside it the contact force (magnitude), the head acceleration and the linkage
threshold around that impact. A still of what the shipped Foxglove layout shows.
"""

import math
import os
from typing import Dict, List, Tuple

import numpy as np

from safe_linkage import names
from safe_linkage.bag.errors import BagError
from safe_linkage.bag.reader import open_bag
from safe_linkage.core.errors import DataError
from safe_linkage.description import frames
from safe_linkage.description.robot_model import link_poses

__all__ = ['render_view', 'FORCE_ON']

FORCE_ON = 5.0
"""Contact force above which a contact starts [N] (the monitor's default force_on)."""
_FORCE_OFF = 2.0  # N, the monitor's force_off


def _series(reader, topic: str, value) -> Tuple[np.ndarray, List]:
    times, values = [], []
    for _, msg in reader.decoded([topic]):
        times.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        values.append(value(msg))
    return np.array(times), values


def _log_series(reader, topic: str) -> Tuple[np.ndarray, np.ndarray]:
    times, values = [], []
    for raw, msg in reader.decoded([topic]):
        times.append(raw.log_time_ns * 1e-9)  # the recorder logs in simulated time
        values.append(msg.data)
    return np.array(times), np.array(values, float)


def render_view(bag: os.PathLike, out: os.PathLike, impact: int = 1) -> Dict[str, float]:
    """
    Render the arm and the ``impact``-th contact of a bag to a PNG.

    Parameters
    ----------
    bag
        A bag of ``safe-linkage run --bag`` (robot_description, joint_states,
        contact/wrench, head/accel).
    out
        The PNG file to write.
    impact
        Which contact (1 = the first force above :data:`FORCE_ON`).

    Returns
    -------
    dict
        ``t_contact_s`` and ``peak_force_n`` of the contact drawn.

    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    reader = open_bag(bag)
    c = _contact(bag, reader, impact)
    fig = plt.figure(figsize=(11, 5.2), dpi=90)
    grid = fig.add_gridspec(3, 2, width_ratios=(1, 1.35))
    _draw_arm(plt, fig.add_subplot(grid[:, 0]), c)
    _draw_signals(fig, grid, reader, c, impact)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return {'t_contact_s': float(c['t0']), 'peak_force_n': float(c['force'][c['peak']])}


def _contact(bag: os.PathLike, reader, impact: int) -> Dict[str, object]:
    """Return the bag's model, joints, force and acceleration, and the contact's indices."""
    descriptions = [m.data for _, m in reader.decoded(['/' + names.ROBOT_DESCRIPTION])]
    if not descriptions:
        raise BagError(f'{bag}: no /robot_description (record with safe-linkage run --bag)')
    t_j, joints = _series(reader, '/' + names.JOINT_STATES,
                          lambda m: dict(zip(m.name, m.position)))
    t_f, force = _series(reader, '/' + names.CONTACT_WRENCH, lambda m: math.sqrt(
        m.wrench.force.x ** 2 + m.wrench.force.y ** 2 + m.wrench.force.z ** 2))
    t_a, accel = _series(reader, '/' + names.HEAD_ACCEL, lambda m: m.accel.linear.y)
    if not len(t_j) or not len(t_f):
        raise BagError(f'{bag}: no /joint_states or /contact/wrench messages')
    force = np.array(force)
    order = np.argsort(t_f)
    t_f, force = t_f[order], force[order]
    on = force > FORCE_ON
    starts = np.flatnonzero(on & ~np.r_[False, on[:-1]])
    if len(starts) < impact or impact < 1:
        raise DataError(f'impact = {impact} is invalid; valid range: [1, {len(starts)}] '
                        f'(contacts above {FORCE_ON:g} N in {bag})')
    i0 = starts[impact - 1]
    i1 = i0 + int(np.argmax(force[i0:] < _FORCE_OFF)) if (force[i0:] < _FORCE_OFF).any() \
        else len(force) - 1
    t0, t_end = t_f[i0], t_f[i1]
    return {'urdf': descriptions[-1], 't_j': t_j, 'joints': joints, 't_f': t_f,
            'force': force, 't_a': t_a, 'accel': accel, 't0': t0,
            'peak': i0 + int(np.argmax(force[i0:i1 + 1])),
            'window': (t0 - 0.005, t_end + 0.01)}


def _draw_arm(plt, ax_arm, c: Dict[str, object]) -> None:
    """Draw the arm at the start, at first contact and at the peak force, with the head."""
    urdf, t_j, joints, t_f = c['urdf'], c['t_j'], c['joints'], c['t_f']
    t0, peak = c['t0'], c['peak']
    poses0 = link_poses(urdf, joints[0])
    axis = poses0[names.PROXIMAL][:3, 2]
    vertical = abs(axis[2]) < 0.5  # joint axis horizontal: the arm swings in x-z
    h = 2 if vertical else 1

    def draw(q: Dict[str, float], style: str, label: str) -> None:
        p = link_poses(urdf, q)
        pts = np.array([p[f][:3, 3] for f in (names.BASE, names.DISTAL, names.TIP)])
        ax_arm.plot(pts[:, 0], pts[:, h], style, lw=3, label=label)
        ax_arm.plot(pts[1, 0], pts[1, h], 'o', color='tab:orange', ms=6)
        centre = p[names.HEAD][:3, 3] + frames.HEAD_RADIUS * p[names.HEAD][:3, 1]
        ax_arm.add_patch(plt.Circle((centre[0], centre[h]), frames.HEAD_RADIUS,
                                    fill=False, ls=style[1:] or '-', color='peru'))

    def nearest(t: float) -> Dict[str, float]:
        return joints[int(np.argmin(np.abs(t_j - t)))]

    draw(joints[0], 'k:', f'start, t = {t_j[0]:.2f} s')
    draw(nearest(t0), 'b--', f'first contact, t = {t0:.3f} s')
    draw(nearest(t_f[peak]), 'r-', f'peak force, t = {t_f[peak]:.3f} s')
    ax_arm.plot(0, 0, 'ks', ms=8)
    ax_arm.set_aspect('equal')
    ax_arm.set_xlabel('world x [m]')
    ax_arm.set_ylabel('world z [m] (up)' if vertical else 'world y [m]')
    if vertical:
        ax_arm.annotate('', xy=(-0.15, -0.25), xytext=(-0.15, -0.05),
                        arrowprops={'arrowstyle': '->'})
        ax_arm.text(-0.14, -0.15, ' g', va='center')
    ax_arm.set_title('robot_description at joint_states')
    ax_arm.legend(loc='upper left', fontsize=8)
    ax_arm.grid(alpha=0.3)


def _draw_signals(fig, grid, reader, c: Dict[str, object], impact: int) -> None:
    """Plot the contact force, the head acceleration and the thresholds around the contact."""
    t_f, force, t0, peak, window = c['t_f'], c['force'], c['t0'], c['peak'], c['window']
    sel = (t_f >= window[0]) & (t_f <= window[1])
    ax_f = fig.add_subplot(grid[0, 1])
    ax_f.plot(1e3 * (t_f[sel] - t0), force[sel], 'r')
    ax_f.set_ylabel('contact force [N]')
    ax_f.set_title(f'impact {impact}: peak {force[peak]:.1f} N at {1e3 * (t_f[peak] - t0):.1f}'
                   ' ms')
    accel_t = np.array(c['t_a'])
    sel_a = (accel_t >= window[0]) & (accel_t <= window[1])
    ax_a = fig.add_subplot(grid[1, 1], sharex=ax_f)
    ax_a.plot(1e3 * (accel_t[sel_a] - t0), np.array(c['accel'])[sel_a], 'b')
    ax_a.set_ylabel('head accel [m/s²]')
    ax_t = fig.add_subplot(grid[2, 1], sharex=ax_f)
    required = names.private(names.PRELOAD_CONTROLLER, names.REQUIRED_THRESHOLD)
    for topic, label in (('/' + names.LINKAGE_THRESHOLD, 'threshold'),
                         ('/' + required, 'required')):
        if topic in reader.topics:
            t, v = _log_series(reader, topic)
            keep = (t >= window[0] - 0.05) & (t <= window[1]) & np.isfinite(v)
            if keep.any():
                ax_t.step(1e3 * (t[keep] - t0), v[keep], where='post', label=label)
    ax_t.set_ylabel('[N·m]')
    ax_t.set_xlabel('time from first contact [ms]')
    ax_t.legend(fontsize=8)
    ax_t.set_xlim(1e3 * (window[0] - t0), 1e3 * (window[1] - t0))
    for ax in (ax_f, ax_a, ax_t):
        ax.grid(alpha=0.3)
