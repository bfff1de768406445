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
Loss checks of what a test subscriber received, named by topic, count and stamps (no ROS).

Holes in a stream sampled on a grid (:func:`grid_gaps`, :func:`stream_holes` on arm_sim's
two grids), a line naming them (:func:`describe_gaps`), and the pairing of two streams on
their common stamps that names the samples without a partner (:func:`pair_by_stamp`).
"""


def grid_gaps(stamps, period_ns):
    """
    Return ``(after, before, missing)`` for every hole in a stream sampled every ``period_ns``.

    ``stamps`` [ns] are what a subscriber received of a stream that is published on a grid
    (arm_sim's coarse samples); a hole is a run of grid points with no sample, ``missing``
    of them, between the received stamps ``after`` and ``before``.
    """
    ordered = sorted(set(stamps))
    out = []
    for a, b in zip(ordered, ordered[1:]):
        steps = round((b - a) / period_ns)
        if steps > 1:
            out.append((a, b, steps - 1))
    return out


def stream_holes(stamps, fine_ns=50_000, coarse_ns=2_000_000):
    """
    Return the holes, as :func:`grid_gaps` does, of a stream on arm_sim's two grids.

    Near contact arm_sim samples every ``fine_ns``, elsewhere every ``coarse_ns`` (a
    multiple of it). A step between two received stamps is whole when it is one fine step,
    or at most one coarse step from or to a coarse grid point (where the fine stretch
    begins or ends); anything else lost samples: the count is the fine steps it spans where
    either end is off the coarse grid, else the coarse ones. Fine samples lost right next
    to a coarse point are not seen.
    """
    ordered = sorted(set(stamps))
    out = []
    for a, b in zip(ordered, ordered[1:]):
        step = b - a
        on_grid = a % coarse_ns == 0 or b % coarse_ns == 0
        if step == fine_ns or (step <= coarse_ns and on_grid):
            continue
        if a % coarse_ns == 0 and b % coarse_ns == 0:
            out.append((a, b, round(step / coarse_ns) - 1))
        else:
            out.append((a, b, round(step / fine_ns) - 1))
    return out


def describe_gaps(topic, gaps, limit=5):
    """Return a line that names a topic's holes: how many samples, between which stamps."""
    lost = sum(n for _, _, n in gaps)
    shown = ', '.join(f'{n} after t = {a * 1e-9:.4f} s' for a, _, n in gaps[:limit])
    return f'{topic}: {lost} samples missing in {len(gaps)} holes ({shown})'


def pair_by_stamp(first, second, names):
    """
    Pair two stamped streams, ``[(stamp_ns, ...)]``, on their common stamps.

    Returns the pairs in stamp order; raises AssertionError naming the topic, the count
    and the first stamps of the samples of either stream that have no partner.
    """
    a = {x[0]: x for x in first}
    b = {x[0]: x for x in second}
    for mine, other, name, other_name in ((a, b, names[0], names[1]),
                                          (b, a, names[1], names[0])):
        lonely = sorted(t for t in mine if t not in other)
        assert not lonely, (
            f'{len(lonely)} of {len(mine)} {name} samples have no {other_name} sample of '
            f'the same stamp (first at t = {[round(t * 1e-9, 4) for t in lonely[:5]]} s)')
    return [(a[t], b[t]) for t in sorted(a)]
