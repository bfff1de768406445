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
The ISO/TS 15066 limits as data: body regions, their areas, loaded and checked from YAML.

The limits of every body region (Table A.2: the force limit of the region and the pressure
limit of each of its areas; Table A.3: its spring constant ``k`` and effective mass
``m_H``; the transient rule) are data, ``config/iso_ts_15066.yaml``, loaded and checked like
a scenario by :func:`load_limits`; :func:`region_for` picks the region to assess.
"""

from dataclasses import dataclass, replace
from functools import lru_cache
import os
from pathlib import Path
import re
from typing import Any, Dict, Mapping, Optional, Tuple, Union

from safe_linkage.core.errors import check_range, LimitsError, ParameterError
from safe_linkage.core.scenario import find_config_file, read_yaml_file, scenario_search_path

__all__ = ['BodyArea', 'BodyRegion', 'Limits', 'DEFAULT_LIMITS', 'DEFAULT_REGION', 'load_limits',
           'limits_from_dict', 'resolve_limits', 'region_for']

DEFAULT_LIMITS = 'iso_ts_15066'
"""Name of the shipped limits file, looked up on the scenario search path."""

DEFAULT_REGION = 'skull_forehead'
"""The body region assessed when none is chosen (and the file names none)."""

_NAME = re.compile(r'[a-z][a-z0-9_]*\Z')
_TOP_KEYS = ('standard', 'default_region', 'transient_factor', 'regions')
_REGION_KEYS = ('name', 'force_limit_n', 'spring_constant_n_per_mm', 'effective_mass_kg',
                'transient', 'transient_factor', 'source', 'areas')
_AREA_KEYS = ('name', 'pressure_limit_n_per_cm2')
_TRANSIENT = ('permitted', 'not permissible')
# Ranges wide enough for any body region a site may list, narrow enough to catch a value
# typed in the wrong unit (N/m for N/mm, Pa for N/cm²).
_FORCE_RANGE = (0.0, 1.0e4)
_PRESSURE_RANGE = (0.0, 1.0e4)
_SPRING_RANGE = (0.0, 1.0e4)
_MASS_RANGE = (0.0, 1.0e3)
_FACTOR_RANGE = (1.0, 10.0)


@dataclass(frozen=True)
class BodyArea:
    """
    A specific body area of a region (a row of Table A.2).

    Attributes
    ----------
    key, name
        Its key in the limits file and its name.
    pressure_limit_pa
        Quasi-static pressure limit [Pa] (the file gives N/cm²: 1 N/cm² = 1e4 Pa).

    """

    key: str
    name: str
    pressure_limit_pa: float


@dataclass(frozen=True)
class BodyRegion:
    """
    A body region: its limits, its body model and its transient rule.

    Attributes
    ----------
    key, name
        Its key in the limits file (``skull_forehead``) and its name.
    force_limit_n
        Quasi-static force limit [N] (Table A.2).
    spring_constant_npm
        Effective spring constant ``k`` [N/m] (Table A.3; the file gives N/mm).
    effective_mass_kg
        Effective mass ``m_H`` [kg] (Table A.3).
    transient_permissible
        Whether the standard permits transient contact with the region.
    transient_factor
        Transient limits over quasi-static ones [-]; None where transient contact is not
        permissible (the standard gives no transient values).
    areas
        The region's specific areas, in the file's order; an assessment uses
        :meth:`area`.
    source
        Where the values come from.
    limits_file
        The limits file the region was read from.

    """

    key: str
    name: str
    force_limit_n: float
    spring_constant_npm: float
    effective_mass_kg: float
    transient_permissible: bool
    transient_factor: Optional[float]
    areas: Tuple[BodyArea, ...]
    source: str = ''
    limits_file: str = ''

    def area(self, key: Optional[str] = None) -> BodyArea:
        """
        Return the area ``key``, or by default the one with the lowest pressure limit.

        Parameters
        ----------
        key
            An area of the region; None for the most restrictive one.

        Returns
        -------
        BodyArea
            The area.

        """
        if key is None:
            return min(self.areas, key=lambda a: a.pressure_limit_pa)
        for area in self.areas:
            if area.key == key:
                return area
        raise ParameterError('area', '', key, ', '.join(repr(a.key) for a in self.areas),
                             f'the areas of {self.key} in {self.limits_file}')

    def only(self, area: Optional[str]) -> 'BodyRegion':
        """Return the region restricted to one area (None: the region unchanged)."""
        if area is None:
            return self
        return replace(self, areas=(self.area(area),))

    @property
    def transient_force_limit_n(self) -> Optional[float]:
        """Transient force limit [N]; None where transient contact is not permissible."""
        return None if self.transient_factor is None else (
            self.transient_factor * self.force_limit_n)

    def transient_rule(self) -> str:
        """Return the transient rule of the region as a sentence."""
        if self.transient_permissible:
            return (f'transient contact is permitted at {self.transient_factor:g} × the '
                    f'quasi-static values')
        return (f'no transient values: transient contact with the {self.name.lower()} is '
                f'not permissible')

    def limits(self, contact: str, area: Optional[str] = None) -> Tuple[str, float, float]:
        """
        Return the limits that apply to a contact: ``(basis, force [N], pressure [Pa])``.

        A transient contact with a region that permits it is held to the transient values;
        any other contact to the quasi-static ones (for a transient contact with the head,
        the only values the standard gives: never twice them).
        """
        pressure = self.area(area).pressure_limit_pa
        if contact == 'transient' and self.transient_permissible:
            return 'transient', self.transient_factor * self.force_limit_n, (
                self.transient_factor * pressure)
        return 'quasi-static', self.force_limit_n, pressure


@dataclass(frozen=True)
class Limits:
    """
    A limits file: the body regions and where they come from.

    Attributes
    ----------
    path
        The file.
    standard
        The standard and clauses the values are from.
    default_region
        The region assessed when none is chosen.
    transient_factor
        The file's transient factor [-] (a region may give its own).
    regions
        Every region, in the file's order.

    """

    path: str
    standard: str
    default_region: str
    transient_factor: float
    regions: Tuple[BodyRegion, ...]

    def region(self, key: Optional[str] = None) -> BodyRegion:
        """Return the region ``key`` (None: the default region)."""
        key = self.default_region if key is None else key
        for region in self.regions:
            if region.key == key:
                return region
        raise ParameterError('region', '', key, ', '.join(repr(r.key) for r in self.regions),
                             f'the regions of {self.path}')

    def to_dict(self) -> Dict[str, Any]:
        """Return the limits in the file's layout and units (a round trip of the file)."""
        regions = {}
        for r in self.regions:
            entry: Dict[str, Any] = {
                'name': r.name, 'force_limit_n': r.force_limit_n,
                'spring_constant_n_per_mm': r.spring_constant_npm / 1e3,
                'effective_mass_kg': r.effective_mass_kg,
                'transient': 'permitted' if r.transient_permissible else 'not permissible'}
            if r.transient_permissible and r.transient_factor != self.transient_factor:
                entry['transient_factor'] = r.transient_factor
            entry['source'] = r.source
            entry['areas'] = {a.key: {'name': a.name,
                                      'pressure_limit_n_per_cm2': a.pressure_limit_pa / 1e4}
                              for a in r.areas}
            regions[r.key] = entry
        return {'standard': self.standard, 'default_region': self.default_region,
                'transient_factor': self.transient_factor, 'regions': regions}


def resolve_limits(name_or_path: Union[str, os.PathLike, None] = None) -> Path:
    """
    Return the limits file a name or path stands for.

    Parameters
    ----------
    name_or_path
        A path to a YAML file, or a name looked up on the scenario search path
        (``$SAFE_LINKAGE_CONFIG`` first); None for :data:`DEFAULT_LIMITS`.

    Returns
    -------
    Path
        The file.

    """
    name = DEFAULT_LIMITS if name_or_path is None else name_or_path
    found = find_config_file(name, 'limits', LimitsError)
    if found is not None:
        return found
    raise LimitsError(f'no limits file {str(name)!r} in the configuration folders '
                      f'({", ".join(str(f) for f in scenario_search_path())}); give a path '
                      f'to a YAML file')


def load_limits(name_or_path: Union[str, os.PathLike, None] = None) -> Limits:
    """
    Load and check a limits file (by default the shipped ISO/TS 15066 table).

    Parameters
    ----------
    name_or_path
        A path to a YAML file or a name on the scenario search path; None for the default.

    Returns
    -------
    Limits
        The checked limits. A bad value raises
        :class:`~safe_linkage.core.errors.ParameterError` naming the field, its unit, the
        value and the valid range; a file that cannot be understood
        :class:`~safe_linkage.core.errors.LimitsError`.

    """
    path = resolve_limits(name_or_path)
    try:
        stat = path.stat()
    except OSError as exc:
        raise LimitsError(f'cannot read {str(path)!r}: {exc.strerror}') from None
    return _load_cached(str(path), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=16)
def _load_cached(path: str, mtime_ns: int, size: int) -> Limits:
    # Keyed on the file's time and size: an edited file is read again, an unchanged one
    # once per process (every simulated impact is assessed).
    return limits_from_dict(read_yaml_file(path, LimitsError), path)


def _mapping(value: Any, where: str, source: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise LimitsError(f'{source}: {where} must be a mapping, got '
                          f'{type(value).__name__}')
    for key in value:
        if not isinstance(key, str):
            raise LimitsError(f'{source}: {where} has a key {key!r} that is not a name')
    return value


def _keys(mapping: Mapping[str, Any], allowed: Tuple[str, ...], required: Tuple[str, ...],
          where: str, source: str) -> None:
    unknown = sorted(set(mapping) - set(allowed))
    if unknown:
        raise LimitsError(f'{source}: unknown key {where}{unknown[0]!r}; valid keys: '
                          f'{", ".join(allowed)}')
    missing = [k for k in required if k not in mapping]
    if missing:
        raise LimitsError(f'{source}: {where.rstrip(".") or "the file"} lacks '
                          f'{", ".join(missing)}')


def _number(quantity: str, unit: str, value: Any, bounds: Tuple[float, float], source: str,
            low_open: bool = True) -> float:
    try:
        return check_range(quantity, unit, value, bounds[0], bounds[1], low_open=low_open)
    except ParameterError as exc:
        raise ParameterError(exc.quantity, exc.unit, exc.value, exc.valid_range,
                             '; '.join(filter(None, (exc.reason, f'in {source}')))) from None


def _text(value: Any, quantity: str, source: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ParameterError(quantity, '', value, 'a non-empty text', f'in {source}')
    return value.strip()


def _key_name(key: str, what: str, source: str) -> str:
    if not _NAME.match(key):
        raise LimitsError(f'{source}: {what} {key!r} is not a name (lower-case letters, '
                          f'digits and _, starting with a letter)')
    return key


def limits_from_dict(data: Any, source: str = '<dict>') -> Limits:
    """
    Build and check limits from a mapping in the file's layout.

    Parameters
    ----------
    data
        ``standard``, ``default_region``, ``transient_factor`` and ``regions`` (each with
        ``name``, ``force_limit_n`` [N], ``spring_constant_n_per_mm`` [N/mm],
        ``effective_mass_kg`` [kg], ``transient`` (``permitted`` or ``not permissible``),
        optionally its own ``transient_factor``, ``source``, and ``areas``, each with
        ``name`` and ``pressure_limit_n_per_cm2`` [N/cm²]).
    source
        Where the data came from, for error messages.

    Returns
    -------
    Limits
        The checked limits.

    """
    top = _mapping(data, 'the file', source)
    _keys(top, _TOP_KEYS, ('regions',), '', source)
    factor = _number('transient_factor', '', top.get('transient_factor', 2.0), _FACTOR_RANGE,
                     source, low_open=False)
    raw_regions = _mapping(top['regions'], 'regions', source)
    if not raw_regions:
        raise LimitsError(f'{source}: regions is empty; a limits file lists one region or more')
    regions = tuple(_region(_key_name(key, 'region', source), raw, factor, source)
                    for key, raw in raw_regions.items())
    default = top.get('default_region', DEFAULT_REGION)
    keys = [r.key for r in regions]
    if default not in keys:
        raise ParameterError('default_region', '', default, ', '.join(repr(k) for k in keys),
                             f'the regions of {source}')
    standard = _text(top.get('standard', 'unnamed limits'), 'standard', source)
    return Limits(source, standard, default, factor, regions)


def _region(key: str, raw: Any, factor: float, source: str) -> BodyRegion:
    where = f'regions.{key}'
    entry = _mapping(raw, where, source)
    _keys(entry, _REGION_KEYS, ('force_limit_n', 'spring_constant_n_per_mm',
                                'effective_mass_kg', 'transient', 'areas'),
          f'{where}.', source)
    transient = entry['transient']
    if transient not in _TRANSIENT:
        raise ParameterError(f'{where}.transient', '', transient,
                             ' or '.join(repr(t) for t in _TRANSIENT), f'in {source}')
    permitted = transient == 'permitted'
    own = entry.get('transient_factor')
    if own is not None and not permitted:
        raise ParameterError(f'{where}.transient_factor', '', own,
                             'none: the region is not permissible for transient contact',
                             f'in {source}')
    if own is not None:
        own = _number(f'{where}.transient_factor', '', own, _FACTOR_RANGE, source,
                      low_open=False)
    areas_raw = _mapping(entry['areas'], f'{where}.areas', source)
    if not areas_raw:
        raise LimitsError(f'{source}: {where}.areas is empty; a region has one area or more '
                          f'(its pressure limit)')
    areas = []
    for area_key, area_raw in areas_raw.items():
        _key_name(area_key, f'area of {key}', source)
        a_where = f'{where}.areas.{area_key}'
        area = _mapping(area_raw, a_where, source)
        _keys(area, _AREA_KEYS, ('pressure_limit_n_per_cm2',), f'{a_where}.', source)
        pressure = _number(f'{a_where}.pressure_limit_n_per_cm2', 'N/cm²',
                           area['pressure_limit_n_per_cm2'], _PRESSURE_RANGE, source)
        areas.append(BodyArea(area_key, _text(area.get('name', area_key), f'{a_where}.name',
                                              source), 1e4 * pressure))
    return BodyRegion(
        key=key, name=_text(entry.get('name', key), f'{where}.name', source),
        force_limit_n=_number(f'{where}.force_limit_n', 'N', entry['force_limit_n'],
                              _FORCE_RANGE, source),
        spring_constant_npm=1e3 * _number(f'{where}.spring_constant_n_per_mm', 'N/mm',
                                          entry['spring_constant_n_per_mm'], _SPRING_RANGE,
                                          source),
        effective_mass_kg=_number(f'{where}.effective_mass_kg', 'kg',
                                  entry['effective_mass_kg'], _MASS_RANGE, source),
        transient_permissible=permitted,
        transient_factor=(own if own is not None else factor) if permitted else None,
        areas=tuple(areas),
        source=str(entry.get('source', '')),
        limits_file=source)


def region_for(region: Union['BodyRegion', str, None] = None,
               limits: Union[str, os.PathLike, None] = None,
               area: Optional[str] = None) -> BodyRegion:
    """
    Return the region to assess: a region itself, or its key in a limits file.

    Parameters
    ----------
    region
        A :class:`BodyRegion`, a region key, or None for the file's default region.
    limits
        The limits file (name or path; None for the shipped one) a key is looked up in.
    area
        Restrict the region to one of its areas (None: all, the most restrictive is used).

    Returns
    -------
    BodyRegion
        The region (restricted to ``area`` if given).

    """
    if isinstance(region, BodyRegion):
        if limits is not None:
            raise LimitsError('give a region object or a limits file to look it up in, '
                              'not both')
        return region.only(area)
    return load_limits(limits).region(region).only(area)
