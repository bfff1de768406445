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
Elementary functions on floats or on numpy arrays, behind one interface.

Physics written against an ``ops`` namespace runs unchanged for one scenario (plain floats,
:data:`SCALAR_OPS`) and for a batch of scenarios in lockstep (arrays, :data:`ARRAY_OPS`).
"""

import math

import numpy as np

__all__ = ['SCALAR_OPS', 'ARRAY_OPS']


class _ScalarOps:
    """Elementary functions on floats."""

    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)
    sqrt = staticmethod(math.sqrt)
    copysign = staticmethod(math.copysign)
    maximum = staticmethod(max)
    minimum = staticmethod(min)
    absolute = staticmethod(abs)

    @staticmethod
    def where(condition: bool, if_true: float, if_false: float) -> float:
        return if_true if condition else if_false


class _ArrayOps:
    """The same functions on numpy arrays, elementwise."""

    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    sqrt = staticmethod(np.sqrt)
    copysign = staticmethod(np.copysign)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)
    absolute = staticmethod(np.abs)
    where = staticmethod(np.where)


SCALAR_OPS = _ScalarOps()
"""Operations on plain floats."""

ARRAY_OPS = _ArrayOps()
"""Operations on numpy arrays, elementwise."""
