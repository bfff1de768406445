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
Tip-head contact: a cover (an Avalle foam or a solid elastomer layer) in series with the skull.

The cover and the skull carry the same force, so a penetration ``delta`` splits into cover
compression ``d`` and skull deflection ``F / K_h`` with ``F = area * sigma(d / thickness)``.
Parametrised by the cover strain both are explicit, so the law is tabulated once, exactly,
on a strain grid that crowds towards full compression, and evaluated by cubic Hermite
interpolation with the exact slopes. The compression curve also serves for unloading
(elastic contact).

An elastomer layer is nearly incompressible, so where its faces cannot slip it can only
compress by bulging at its free edge, and it is far stiffer than its Young's modulus says.
Gent and Lindley's law for bonded rubber blocks (Proc. Inst. Mech. Eng. 173, 1959; the form
of Lindley, *Engineering design with natural rubber*, MRPRA 1978) gives its compression
modulus ``E_a = E (1 + 2 k S^2)`` with ``S`` the loaded area over the free (bulging) area,
and the bulk modulus ``K`` in series: ``1 / E_a = 1 / (E (1 + 2 k S^2)) + 1 / K``. A face
free to slip is a plane of symmetry: a layer bonded on one face only compresses like one of
twice its thickness bonded on both, shape factor ``S / 2``.
"""

from bisect import bisect_right
from dataclasses import dataclass, field
from functools import lru_cache
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from safe_linkage.core.scenario import Cover

__all__ = ['foam_stress_derivative', 'shape_factor', 'bonded_layer_modulus',
           'compression_modulus', 'ContactLaw', 'BatchContact', 'contact_force',
           'table_force', 'bisect_right_of']


def foam_stress_derivative(strain: float, cover: Cover) -> float:
    """Return ``d sigma / d strain`` [Pa] of the Avalle law."""
    a, b, e_mod = cover.plateau_stress, cover.densification_stress, cover.modulus
    m, n = cover.exponent_m, cover.exponent_n
    rest = 1.0 - strain
    g = strain * rest ** m
    dg = rest ** m - m * strain * rest ** (m - 1.0)
    first = e_mod * math.exp(-(e_mod / a) * g) * dg
    if strain == 0.0:
        second = b / rest ** 2 if n == 1.0 else (0.0 if n > 1.0 else math.inf)
    else:
        second = b * n * (strain / rest) ** (n - 1.0) / rest ** 2
    return first + second


def shape_factor(area: float, thickness: float, bonded_faces: str = 'both') -> float:
    """
    Return the effective shape factor of a disc-shaped layer [-].

    ``S = area / (perimeter * thickness) = sqrt(area / pi) / (2 thickness)``, halved with
    one face free to slip (the symmetry plane of a layer twice as thick), zero with both.

    Parameters
    ----------
    area
        Loaded area [m²].
    thickness
        Layer thickness [m].
    bonded_faces
        ``'both'``, ``'one'`` or ``'none'``.

    Returns
    -------
    float
        The shape factor of the confinement [-].

    """
    full = math.sqrt(area / math.pi) / (2.0 * thickness)
    return {'both': full, 'one': 0.5 * full, 'none': 0.0}[bonded_faces]


def bonded_layer_modulus(young: float, k: float, shape: float, bulk: float) -> float:
    """
    Return the compression modulus of a confined elastomer layer [Pa] (Gent and Lindley).

    ``1 / E_a = 1 / (E (1 + 2 k S^2)) + 1 / K``.

    Parameters
    ----------
    young
        Young's modulus ``E`` [Pa].
    k
        Lindley's numerical factor ``k`` [-].
    shape
        Shape factor ``S`` [-] (zero: an unconfined layer, ``E_a = E`` but for ``K``).
    bulk
        Bulk modulus ``K`` [Pa].

    Returns
    -------
    float
        ``E_a`` [Pa].

    """
    return 1.0 / (1.0 / (young * (1.0 + 2.0 * k * shape * shape)) + 1.0 / bulk)


def compression_modulus(cover: Cover) -> float:
    """Return the small-strain compression modulus ``E_a`` of an elastomer cover [Pa]."""
    return bonded_layer_modulus(cover.elastomer_modulus, cover.elastomer_k,
                                shape_factor(cover.area, cover.thickness, cover.bonded_faces),
                                cover.bulk_modulus)


def _stress_array(strain: np.ndarray, cover: Cover) -> np.ndarray:
    if cover.material == 'elastomer':
        # Linear at small strain, stiffening without limit as the layer is squeezed thin.
        return compression_modulus(cover) * strain / (1.0 - strain)
    a, b, e_mod = cover.plateau_stress, cover.densification_stress, cover.modulus
    rest = 1.0 - strain
    return (a * (1.0 - np.exp(-(e_mod / a) * strain * rest ** cover.exponent_m))
            + b * (strain / rest) ** cover.exponent_n)


def _stress_derivative_array(strain: np.ndarray, cover: Cover) -> np.ndarray:
    if cover.material == 'elastomer':
        return compression_modulus(cover) / (1.0 - strain) ** 2
    a, b, e_mod = cover.plateau_stress, cover.densification_stress, cover.modulus
    m, n = cover.exponent_m, cover.exponent_n
    rest = 1.0 - strain
    g = strain * rest ** m
    dg = rest ** m - m * strain * rest ** (m - 1.0)
    with np.errstate(divide='ignore'):
        return (e_mod * np.exp(-(e_mod / a) * g) * dg
                + b * n * (strain / rest) ** (n - 1.0) / rest ** 2)


@lru_cache(maxsize=64)
def _table(k_h: float, cover: Cover, knots: int, max_strain: float):
    """Knots and per-interval cubic coefficients of the series cover-skull law."""
    s_max = -math.log(1.0 - max_strain)
    # Knots crowd towards densification (uniform in -log(1 - strain)) and, geometrically,
    # towards zero strain, where the (strain)^n term is least smooth.
    strain = np.unique(np.concatenate((
        [0.0], np.geomspace(1e-10, 1e-2, knots // 10),
        1.0 - np.exp(-s_max * np.arange(1, knots) / (knots - 1)))))
    raw = cover.area * _stress_array(strain, cover)
    # A foam never gets softer as it is compressed further. Where a parameter set makes the
    # Avalle curve fall (a large A and m with a small B), it holds its highest stress so far.
    force = np.maximum.accumulate(raw)
    k_foam = cover.area * _stress_derivative_array(strain, cover) / cover.thickness
    k_foam = np.where(raw < force, 0.0, np.maximum(k_foam, 0.0))
    delta = cover.thickness * strain + force / k_h
    slope = k_foam * k_h / (k_foam + k_h)
    h = np.diff(delta)
    secant = np.diff(force) / h
    slope = _monotone_slopes(slope, secant)
    c2 = (3.0 * secant - 2.0 * slope[:-1] - slope[1:]) / h
    c3 = (slope[:-1] + slope[1:] - 2.0 * secant) / (h * h)
    coeffs = list(zip(force[:-1].tolist(), slope[:-1].tolist(), c2.tolist(), c3.tolist()))
    # Beyond the table the foam is solid: only the skull deflects further.
    coeffs.append((float(force[-1]), float(k_h), 0.0, 0.0))
    return delta.tolist(), coeffs


def _monotone_slopes(slope: np.ndarray, secant: np.ndarray) -> np.ndarray:
    """
    Limit knot slopes so that every cubic Hermite interval is non-decreasing.

    Fritsch and Carlson's condition: on an interval of secant ``s > 0`` the end slopes
    ``s alpha``, ``s beta`` keep the cubic monotone when ``alpha² + beta² <= 9``; on a flat
    interval both must be zero. Slopes are only ever lowered, and each knot takes the
    lower of the limits of its two intervals, which keeps both conditions. The exact
    slopes of a smooth increasing law pass untouched wherever the knots resolve it.
    """
    alpha = np.divide(slope[:-1], secant, out=np.zeros_like(secant), where=secant > 0.0)
    beta = np.divide(slope[1:], secant, out=np.zeros_like(secant), where=secant > 0.0)
    radius = np.hypot(alpha, beta)
    scale = np.where(secant > 0.0, np.minimum(1.0, 3.0 / np.maximum(radius, 3.0)), 0.0)
    out = slope.copy()
    out[:-1] = np.minimum(out[:-1], scale * slope[:-1])
    out[1:] = np.minimum(out[1:], scale * slope[1:])
    return out


@dataclass(frozen=True)
class ContactLaw:
    """
    Contact force as a function of penetration, the cover in series with the skull.

    Parameters
    ----------
    skull_stiffness
        ``K_h`` [N/m].
    cover
        The cover; ``None`` or a zero thickness means bare contact (skull spring only).
    knots
        Number of strain knots of the table.
    max_strain
        Largest tabulated cover strain; beyond it the cover counts as solid and the force
        grows with the skull stiffness alone.

    """

    skull_stiffness: float
    cover: Optional[Cover] = None
    knots: int = 3000
    max_strain: float = 1.0 - 1e-4
    _deltas: List[float] = field(init=False, repr=False, compare=False)
    _coeffs: List[tuple] = field(init=False, repr=False, compare=False)
    _batch: Optional['BatchContact'] = field(init=False, repr=False, compare=False)
    _arrays: Tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.has_cover:
            deltas, coeffs = _table(self.skull_stiffness, self.cover, self.knots,
                                    self.max_strain)
            arrays = _table_arrays(self.skull_stiffness, self.cover, self.knots,
                                   self.max_strain)
        else:
            deltas, coeffs = [0.0], [(0.0, self.skull_stiffness, 0.0, 0.0)]
            arrays = _read_only(np.array(deltas), np.array(coeffs))
        object.__setattr__(self, '_deltas', deltas)
        object.__setattr__(self, '_coeffs', coeffs)
        object.__setattr__(self, '_batch', None)
        object.__setattr__(self, '_arrays', arrays)

    @property
    def has_cover(self) -> bool:
        """Whether a cover acts."""
        return self.cover is not None and self.cover.thickness > 0.0

    def table(self) -> Tuple[List[float], List[tuple]]:
        """
        Return the knots [m] and per-interval cubic coefficients of the law.

        On ``knots[i] <= delta < knots[i + 1]`` (the last interval extends to infinity),
        ``F = c0 + u (c1 + u (c2 + u c3))`` with ``u = delta - knots[i]`` and
        ``(c0, c1, c2, c3) = coeffs[i]``, in [N], [N/m], [N/m²], [N/m³].
        """
        return self._deltas, self._coeffs

    def arrays(self) -> Tuple[np.ndarray, np.ndarray]:
        """
        Return :meth:`table` as arrays, the input of :func:`table_force`.

        Returns
        -------
        tuple of numpy.ndarray
            The knots [m], shape ``(k,)``, and the coefficients, shape ``(k, 4)``, the
            same numbers as :meth:`table` (read only: shared by every equal law).

        """
        return self._arrays

    def force(self, penetration: float) -> float:
        """Return the contact force [N] at a penetration [m]; zero when not touching."""
        if penetration <= 0.0:
            return 0.0
        i = bisect_right(self._deltas, penetration) - 1
        c0, c1, c2, c3 = self._coeffs[i]
        u = penetration - self._deltas[i]
        return c0 + u * (c1 + u * (c2 + u * c3))

    def force_array(self, penetration: np.ndarray) -> np.ndarray:
        """Return the contact force [N] for an array of penetrations [m]."""
        if self._batch is None:
            object.__setattr__(self, '_batch', BatchContact([self]))
        d = np.asarray(penetration, dtype=float)
        return self._batch.force(d, np.zeros(d.shape, dtype=np.intp))

    def stiffness(self, penetration: float) -> float:
        """Return the contact stiffness ``dF/d delta`` [N/m] at a penetration [m]."""
        if penetration <= 0.0:
            return 0.0
        i = bisect_right(self._deltas, penetration) - 1
        _, c1, c2, c3 = self._coeffs[i]
        u = penetration - self._deltas[i]
        return c1 + u * (2.0 * c2 + 3.0 * u * c3)


@lru_cache(maxsize=64)
def _table_arrays(k_h: float, cover: Cover, knots: int, max_strain: float):
    deltas, coeffs = _table(k_h, cover, knots, max_strain)
    return _read_only(np.array(deltas), np.array(coeffs))


def _read_only(*arrays: np.ndarray) -> Tuple[np.ndarray, ...]:
    for a in arrays:
        a.flags.writeable = False
    return arrays


def contact_force(law, penetration):
    """
    Return the contact force [N] of a law at a penetration [m]: ``law.force(penetration)``.

    The equations of motion call this: a :class:`ContactLaw` on floats, the members of a
    :class:`BatchContact` on arrays, and in the compiled kernel a table of
    :meth:`ContactLaw.arrays` (:func:`table_force`).
    """
    return law.force(penetration)


def bisect_right_of(values, x: float) -> int:
    """
    Return the index after the last element of the sorted ``values`` not above ``x``.

    :func:`bisect.bisect_right`, written out so that it compiles (numba), step for step the
    same search.
    """
    lo, hi = 0, len(values)
    while lo < hi:
        mid = (lo + hi) // 2
        if x < values[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


def table_force(table: Tuple[np.ndarray, np.ndarray], penetration: float) -> float:
    """
    Return the contact force [N] of a tabulated law at a penetration [m] (zero if apart).

    The evaluation :meth:`ContactLaw.force` makes, on the arrays of
    :meth:`ContactLaw.arrays`: the form the compiled kernel runs.
    """
    if penetration <= 0.0:
        return 0.0
    knots, coeffs = table
    i = bisect_right_of(knots, penetration) - 1
    u = penetration - knots[i]
    return coeffs[i, 0] + u * (coeffs[i, 1] + u * (coeffs[i, 2] + u * coeffs[i, 3]))


class BatchContact:
    """
    Several contact laws evaluated elementwise: member ``i`` uses ``laws[i]``.

    The knot tables are laid end to end, each shifted by its own offset, so one sorted
    search finds every member's interval at once.
    """

    def __init__(self, laws: Sequence[ContactLaw]) -> None:
        shifted, local, coeffs, firsts, offsets = [], [], [], [], []
        span = 1.0 + max(law.table()[0][-1] for law in laws)
        slots = {}
        total = 0
        for law in laws:
            knots, table = law.table()
            key = id(knots)  # equal laws share one cached table
            if key not in slots:
                slots[key] = (total, len(shifted) * span)
                local.append(np.asarray(knots))
                shifted.append(local[-1] + len(shifted) * span)
                coeffs.append(np.asarray(table))
                total += len(knots)
            first, offset = slots[key]
            firsts.append(first)
            offsets.append(offset)
        self.knots = np.concatenate(shifted)
        self.local_knots = np.concatenate(local)
        self.coeffs = np.concatenate(coeffs).T.copy()
        self.first = np.array(firsts, dtype=np.intp)
        self.offset = np.array(offsets)

    def of(self, members: np.ndarray) -> '_Members':
        """Return the laws of the given members, with ``force(penetration)`` on arrays."""
        return _Members(self, members)

    def force(self, pen: np.ndarray, members: np.ndarray) -> np.ndarray:
        """Return the contact force [N] of each member at its penetration [m]."""
        touching = pen > 0.0
        out = np.zeros(pen.shape)
        if not touching.any():
            return out
        # Only members in contact need the table search, the costly part.
        pen = pen[touching]
        members = members[touching]
        k = np.searchsorted(self.knots, pen + self.offset[members], side='right') - 1
        k = np.maximum(k, self.first[members])
        u = np.maximum(pen - self.local_knots[k], 0.0)
        c0, c1, c2, c3 = self.coeffs[0][k], self.coeffs[1][k], self.coeffs[2][k], self.coeffs[3][k]
        out[touching] = c0 + u * (c1 + u * (c2 + u * c3))
        return out


@dataclass(frozen=True)
class _Members:
    """Some members of a :class:`BatchContact`: their forces on arrays of penetrations."""

    batch: BatchContact
    members: np.ndarray

    def force(self, penetration: np.ndarray) -> np.ndarray:
        """Return each member's contact force [N] at its penetration [m]."""
        return self.batch.force(penetration, self.members)
