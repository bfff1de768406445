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
ROS parameters of the nodes: descriptors with units and ranges, and the scenario as parameters.

Every scenario field (``arm.m1``, ``linkage.spring_stiffness``, ...) is a parameter of the
nodes that need the physics, with the unit in its description and its valid interval as a
``FloatingPointRange``; ``config/*.yaml`` are ROS parameter files for them. A candidate
change is validated by building the scenario it would give (so an inconsistent value, e.g.
a preload beyond the spring's travel, is refused with the core's reason) before anything is
applied.
"""

import dataclasses
import math
from typing import Any, Dict, Iterable, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from safe_linkage.core.errors import ParameterError
from safe_linkage.core.scenario import load_scenario, Scenario, SECTIONS

__all__ = ['describe', 'declare', 'declare_float', 'declare_pfl', 'declare_scenario',
           'declare_setting', 'PFL_PARAMETERS', 'pfl_values', 'scenario_overrides',
           'scenario_keys', 'start_up_override', 'values_of']

PFL_PARAMETERS = {'limits': 'pfl_limits', 'region': 'pfl_region', 'area': 'pfl_area'}
"""The ISO/TS 15066 parameters of a node, by the quantity each gives
(:func:`~safe_linkage.core.pfl_measured.measured_region` names them in its refusals)."""

_TYPES = {float: ParameterType.PARAMETER_DOUBLE, bool: ParameterType.PARAMETER_BOOL,
          str: ParameterType.PARAMETER_STRING, int: ParameterType.PARAMETER_INTEGER}


def describe(description: str, unit: str = '', low: Optional[float] = None,
             high: Optional[float] = None, read_only: bool = False,
             kind: type = float, constraints: str = '') -> ParameterDescriptor:
    """
    Return a parameter descriptor with the unit in the description and a range.

    Parameters
    ----------
    description
        What the parameter is.
    unit
        SI unit, written into the description as ``[unit]``.
    low, high
        Closed physical bounds (a ``FloatingPointRange``), for floats.
    read_only
        Whether it can only be set at start-up.
    kind
        Python type of the value: float, bool, str or int.
    constraints
        Extra constraints in words (open bounds, choices, consistency with others).

    Returns
    -------
    ParameterDescriptor
        The descriptor.

    """
    text = f'{description} [{unit}]' if unit else description
    desc = ParameterDescriptor(description=text, type=_TYPES[kind], read_only=read_only,
                               additional_constraints=constraints)
    if kind is float and (low is not None or high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if low is None else float(low),
            to_value=math.inf if high is None else float(high), step=0.0)]
    return desc


def declare(node: Node, name: str, default: Any, descriptor: ParameterDescriptor,
            unit: str = '') -> Any:
    """
    Declare a parameter; return its value.

    A start-up value (``-p name:=value`` or a parameter file) outside the descriptor's range
    or of the wrong type raises :class:`ParameterError` naming the parameter, its unit, the
    value and the valid range, instead of rclpy's terser exceptions.
    """
    try:
        return node.declare_parameter(name, default, descriptor).value
    except InvalidParameterValueException as exc:
        ranges = descriptor.floating_point_range or descriptor.integer_range
        valid = (f'[{ranges[0].from_value:g}, {ranges[0].to_value:g}]' if ranges
                 else 'see the parameter description')
        raise ParameterError(name, unit, _value_of(start_up_override(node, name)), valid,
                             descriptor.additional_constraints or None) from exc
    except InvalidParameterTypeException as exc:
        kind = {v: k.__name__ for k, v in _TYPES.items()}.get(descriptor.type, 'other')
        raise ParameterError(name, unit, _value_of(start_up_override(node, name)),
                             f'a value of type {kind}') from exc


def start_up_override(node: Node, name: str) -> Optional[Parameter]:
    """
    Return the parameter given at start-up (``-p``, a file, the constructor), or None.

    For a parameter the node does not declare, or whose declaration refused that value.
    """
    # The one private rclpy name in the package: Jazzy has no public read of a node's
    # start-up overrides. Declaring the parameter only to read it would announce it on
    # /parameter_events and run the on-set callbacks, and after a refused declaration the
    # value is only in the exception's text.
    return node._parameter_overrides.get(name)


def _value_of(parameter: Optional[Parameter]) -> Any:
    return None if parameter is None else parameter.value


def declare_float(node: Node, name: str, default: float, description: str, unit: str,
                  low: Optional[float] = None, high: Optional[float] = None,
                  read_only: bool = False, constraints: str = '') -> float:
    """Declare a float parameter with its unit and range; return its value."""
    return declare(node, name, float(default), describe(
        description, unit, low, high, read_only, float, constraints), unit)


def declare_pfl(node: Node, region: str, constraints: str) -> None:
    """
    Declare ``pfl_limits``, ``pfl_region`` and ``pfl_area``: what an ISO/TS 15066 verdict is for.

    Parameters
    ----------
    node
        The node.
    region, constraints
        The description of ``pfl_region`` for this node, and what values it takes.

    """
    node.declare_parameter('pfl_limits', '', describe(
        'ISO/TS 15066 limits file: a YAML file or a name on the configuration path; empty: '
        'the shipped iso_ts_15066', kind=str, constraints='a limits file that loads '
        '(docs/pfl.md)'))
    node.declare_parameter('pfl_region', '', describe(region, kind=str,
                                                      constraints=constraints))
    node.declare_parameter('pfl_area', '', describe(
        "the region's area whose ISO/TS 15066 pressure limit applies; empty: its lowest "
        '(temple for skull_forehead)', kind=str, constraints='an area of pfl_region'))


def pfl_values(node: Node, changes: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """Return ``{'limits': ..., 'region': ..., 'area': ...}`` of the node, with ``changes``."""
    changes = changes or {}
    return {key: changes.get(name, node.get_parameter(name).value)
            for key, name in PFL_PARAMETERS.items()}


def scenario_keys() -> Dict[str, Any]:
    """Return ``{'section.field': dataclass field}`` for every scenario field."""
    out = {}
    for section, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            out[f'{section}.{f.name}'] = f
    return out


def _field_descriptor(key: str, f: Any, value: Any, description: str = '',
                      read_only: bool = False, constraints: str = '') -> ParameterDescriptor:
    meta = f.metadata
    unit = meta.get('unit', '')
    doc = description or meta.get('doc', key)
    if isinstance(value, bool):
        return describe(doc, read_only=read_only, kind=bool, constraints=constraints)
    if isinstance(value, str):
        choices = ' or '.join(repr(c) for c in meta.get('choices', ()))
        return describe(doc, read_only=read_only, kind=str,
                        constraints=f'one of {choices}' if choices else constraints)
    low, high, low_open, high_open = meta.get('range', (-math.inf, math.inf, False, False))
    notes = []
    if low_open:
        notes.append(f'greater than {low:g}')
    if high_open:
        notes.append(f'less than {high:g}')
    if constraints:
        notes.append(constraints)
    return describe(doc, unit, low, high, read_only, float, ', '.join(notes))


def declare_setting(node: Node, name: str, settings: type, field_name: str,
                    description: str = '', read_only: bool = False,
                    constraints: str = '') -> Any:
    """
    Declare a parameter from a field of a settings dataclass; return its value.

    The default, the unit and the range are the field's own (its ``metadata``: ``unit``,
    ``range``, ``doc``), so they are written once, in the dataclass.

    Parameters
    ----------
    node
        The node to declare on.
    name
        The parameter's name.
    settings
        The settings dataclass.
    field_name
        The field of ``settings`` the parameter sets.
    description
        The description, where the node says more than the field's ``doc``.
    read_only
        Whether it can only be set at start-up.
    constraints
        Extra constraints in words.

    Returns
    -------
    Any
        The parameter's value.

    """
    f = {f.name: f for f in dataclasses.fields(settings)}[field_name]
    default = float(f.default) if type(f.default) is int else f.default
    return declare(node, name, default,
                   _field_descriptor(name, f, default, description, read_only, constraints),
                   f.metadata.get('unit', ''))


def declare_scenario(node: Node, skip: Iterable[str] = ()) -> Scenario:
    """
    Declare ``scenario`` and every scenario field as parameters; return the scenario.

    ``scenario`` (read-only) names the base scenario or a YAML file; each field defaults to
    the base's value and may be overridden at start-up (``-p arm.payload:=1.0`` or a
    parameter file such as ``config/reference_arm.yaml``) and, unless read-only, at run time.

    Parameters
    ----------
    node
        The node to declare on.
    skip
        Field keys not to declare (the node exposes them otherwise).

    Returns
    -------
    Scenario
        The validated scenario from the parameters' values.

    """
    name = node.declare_parameter('scenario', 'reference_arm', describe(
        'base scenario: a name (reference_arm, testbed) or a YAML file; every field below '
        'defaults to its value', kind=str, read_only=True)).value
    base = load_scenario(name)
    skipped = set(skip)
    values = {}
    for key, f in scenario_keys().items():
        section, field_name = key.split('.')
        value = getattr(getattr(base, section), field_name)
        if key in skipped:
            continue
        if isinstance(value, float) or isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        values[key] = declare(node, key, value, _field_descriptor(key, f, value),
                              f.metadata.get('unit', ''))
    return base.with_overrides(values)


def scenario_overrides(parameters: Sequence[Parameter]) -> Dict[str, Any]:
    """Return the scenario fields among changed parameters as ``{'section.field': value}``."""
    keys = scenario_keys()
    return {p.name: p.value for p in parameters if p.name in keys}


def values_of(parameters: Sequence[Parameter]) -> Dict[str, Any]:
    """Return changed parameters as ``{name: value}``."""
    return {p.name: p.value for p in parameters}
