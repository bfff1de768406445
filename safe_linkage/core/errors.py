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

"""The exception hierarchy of safe_linkage: every user-facing error names what was wrong."""

import math
from typing import Any, Optional

__all__ = [
    'SafeLinkageError',
    'ParameterError',
    'ScenarioError',
    'LimitsError',
    'DataError',
    'SolverError',
    'check_range',
]


class SafeLinkageError(Exception):
    """Base class of every error the package raises on purpose."""


class ParameterError(SafeLinkageError, ValueError):
    """
    A physical quantity outside its valid range.

    Parameters
    ----------
    quantity
        Name of the quantity, e.g. ``linkage.preload``.
    unit
        Its SI unit, e.g. ``m``; empty for dimensionless values.
    value
        The rejected value.
    valid_range
        Human-readable description of the valid range, e.g. ``[0, 0.06]``.
    reason
        Optional extra explanation.

    """

    def __init__(self, quantity: str, unit: str, value: Any, valid_range: str,
                 reason: Optional[str] = None) -> None:
        self.quantity = quantity
        self.unit = unit
        self.value = value
        self.valid_range = valid_range
        self.reason = reason
        unit_text = f' {unit}' if unit else ''
        message = (f'{quantity} = {value!r}{unit_text} is invalid; '
                   f'valid range: {valid_range}{unit_text}')
        if reason:
            message += f' ({reason})'
        super().__init__(message)


class ScenarioError(SafeLinkageError, ValueError):
    """A scenario file or override that cannot be understood (unknown key, bad type)."""


class LimitsError(SafeLinkageError, ValueError):
    """A limits file (the ISO/TS 15066 table) that cannot be understood, or a region not in it."""


class DataError(SafeLinkageError, ValueError):
    """Input data (a CSV recording, a time series) that is malformed."""


class SolverError(SafeLinkageError, FloatingPointError):
    """
    The integrator could not finish: its step budget ran out, or its step size underflowed.

    The message says where it stopped and, when known, the likely cause (the fastest time
    scale of the scenario).

    Parameters
    ----------
    message
        What happened.
    member
        Index of the batch member that failed, if any.

    """

    def __init__(self, message: str, member: Optional[int] = None) -> None:
        self.member = member
        super().__init__(message)


def check_range(quantity: str, unit: str, value: Any, low: float = -math.inf,
                high: float = math.inf, low_open: bool = False,
                high_open: bool = False) -> float:
    """
    Return ``value`` as a float after checking it lies in the given interval.

    Parameters
    ----------
    quantity
        Name of the quantity, for the error message.
    unit
        Its unit, for the error message.
    value
        The value to check.
    low, high
        The interval bounds.
    low_open, high_open
        Whether the bound itself is excluded.

    Returns
    -------
    float
        The value converted to float.

    """
    if isinstance(value, bool):
        raise ParameterError(quantity, unit, value, _interval(low, high, low_open, high_open),
                             'a boolean is not a number')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(quantity, unit, value, _interval(low, high, low_open, high_open),
                             'not a number') from None
    if not math.isfinite(number):
        raise ParameterError(quantity, unit, value, _interval(low, high, low_open, high_open),
                             'not a finite number')
    too_low = number <= low if low_open else number < low
    too_high = number >= high if high_open else number > high
    if too_low or too_high:
        raise ParameterError(quantity, unit, value, _interval(low, high, low_open, high_open))
    return number


def _interval(low: float, high: float, low_open: bool, high_open: bool) -> str:
    # Written only for a message: a sweep checks every field of every case.
    left = '(' if low_open or low == -math.inf else '['
    right = ')' if high_open or high == math.inf else ']'
    return f'{left}{_fmt(low)}, {_fmt(high)}{right}'


def _fmt(bound: float) -> str:
    if bound == math.inf:
        return 'inf'
    if bound == -math.inf:
        return '-inf'
    return f'{bound:g}'
