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
An impact's context, held by stamp (``safe_linkage.core.context``), against a brute force.

The streams are fed out of order (across streams, and within one) and late; the value of a
key at a stamp must be its stream's last sample at or before it, as a plain search over
everything fed says, and which streams are still behind a stamp must be what the fed
stamps say. No ROS.
"""

import math
import random

from hypothesis import given, strategies as st
import pytest
from safe_linkage.core.context import ImpactContext, joint_values, speed_values, state_values

STREAMS = {'/tip/twist': ('impact_speed_mps',), '/tensor_motor/joint_states': ('preload_m',),
           '/linkage/state': ('threshold_nm', 'payload_kg', 'locked')}

stamps = st.lists(st.integers(0, 5000).map(lambda k: k * 0.002), min_size=0, max_size=60,
                  unique=True)


def brute(fed, stream, t):
    """Return the values of ``stream``'s last sample at or before ``t``, the last fed wins."""
    best = None
    for name, stamp, values in fed:
        if name == stream and stamp <= t and (best is None or stamp >= best[0]):
            best = (stamp, values)
    return None if best is None else best[1]


@given(twist=stamps, motor=stamps, state=stamps, seed=st.integers(0, 2**31),
       queries=st.lists(st.floats(-1.0, 11.0), min_size=1, max_size=20))
def test_held_values_in_any_arrival_order(twist, motor, state, seed, queries):
    rng = random.Random(seed)
    fed = []
    for name, times in zip(STREAMS, (twist, motor, state)):
        for t in times:
            values = {key: rng.uniform(0.0, 10.0) for key in STREAMS[name]}
            if 'locked' in values:
                values['locked'] = rng.random() < 0.5
            fed.append((name, t, values))
    rng.shuffle(fed)   # across streams and within each
    context = ImpactContext(STREAMS)
    for name, t, values in fed:
        context.add(name, t, values)
    for t in queries:
        got = context.at(t)
        for name, keys in STREAMS.items():
            want = brute(fed, name, t)
            for key in keys:
                assert got[key] == (None if want is None else want[key]), (name, key, t)
        # Behind: the streams fed at all whose newest stamp is before t.
        behind = {name for name, times in zip(STREAMS, (twist, motor, state))
                  if times and max(times) < t}
        assert set(context.behind(t)) == behind


def test_a_late_stream_is_waited_for_once_expected():
    context = ImpactContext(STREAMS)
    assert context.behind(1.6) == []            # nothing expected yet: nothing to wait for
    context.expect('/linkage/state')             # a publisher is there
    assert context.behind(1.6) == ['/linkage/state']
    context.add('/tip/twist', 1.598, {'impact_speed_mps': 2.0})
    assert context.behind(1.6) == ['/tip/twist', '/linkage/state']
    context.add('/tip/twist', 1.602, {'impact_speed_mps': 2.1})
    context.add('/linkage/state', 1.600, {'threshold_nm': math.inf, 'payload_kg': 1.0,
                                          'locked': True})
    assert context.behind(1.6) == []
    assert context.at(1.60005) == {'impact_speed_mps': 2.0, 'preload_m': None,
                                   'threshold_nm': math.inf, 'payload_kg': 1.0,
                                   'locked': True}
    assert context.held_from('/tip/twist', 1.60005) == 1.598
    assert context.held_from('/tensor_motor/joint_states', 1.60005) is None


def test_the_horizon_keeps_what_can_still_be_asked():
    context = ImpactContext({'/s': ('x',)}, horizon=1.0)
    for k in range(5000):   # 10 s at 500 Hz
        context.add('/s', k * 0.002, {'x': float(k)})
    # Within the horizon of the newest sample, and the one held at its edge, are kept.
    newest = 4999 * 0.002
    for t in (newest, newest - 0.5, newest - 1.0):
        assert context.at(t)['x'] == float(math.floor(round(t / 0.002, 6)))
    with pytest.raises(ValueError):
        ImpactContext({'/s': ('x',)}, horizon=0.0)


def test_the_samples_context_as_the_monitor_and_the_analysis_read_it():
    assert speed_values(3.0, 4.0, 0.0) == {'impact_speed_mps': 5.0}
    assert joint_values(['tensor_motor'], [0.012], 'tensor_motor') == {'preload_m': 0.012}
    assert joint_values(['other'], [0.012], 'tensor_motor') == {}
    assert state_values([('threshold_nm', 'inf'), ('payload_kg', '1.5'),
                         ('locked', 'true')]) == {'threshold_nm': math.inf,
                                                  'payload_kg': 1.5, 'locked': True}
    # repr of a float reads back to the same float: the report's text is exact.
    x = 1.2345678901234567
    assert state_values([('threshold_nm', repr(x))])['threshold_nm'] == x
    assert state_values([('locked', 'maybe'), ('payload_kg', 'heavy')]) == {}
