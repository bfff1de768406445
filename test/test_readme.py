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

"""The README's parameter tables say what the nodes' own descriptors say."""

from pathlib import Path
import re

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.parameter import Parameter  # noqa: E402, I100
from safe_linkage.nodes.arm_sim import ArmSim  # noqa: E402
from safe_linkage.nodes.bag_recorder import BagRecorder  # noqa: E402
from safe_linkage.nodes.impact_monitor import ImpactMonitor  # noqa: E402
from safe_linkage.nodes.params import scenario_keys  # noqa: E402
from safe_linkage.nodes.preload_controller import PreloadController  # noqa: E402

README = Path(__file__).resolve().parents[1] / 'README.md'
ROW = re.compile(r'^\| `([\w.]+)` \| ([^|]*) \| ([^|]*) \| ([^|]*) \| ([^|]*) \|$')


def tables():
    """Return ``{node: {parameter: (default, unit, range)}}`` from the README."""
    out, node = {}, None
    for line in README.read_text(encoding='utf-8').splitlines():
        heading = re.match(r'^`(\w+)`:$', line)
        if heading:
            node = heading.group(1)
            out[node] = {}
            continue
        row = ROW.match(line)
        if row and node is not None:
            out[node][row.group(1)] = tuple(x.strip() for x in row.group(2, 3, 4))
    return out


@pytest.fixture
def context():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('cls', [ArmSim, PreloadController, ImpactMonitor, BagRecorder])
def test_parameter_tables_match_the_descriptors(cls, context):
    node = cls(context=context, parameter_overrides=[Parameter('autostart', value=False)]
               if cls is BagRecorder else [])
    try:
        table = tables()[node.get_name()]
        own = set(node._parameters) - set(scenario_keys()) - {
            'scenario', 'use_sim_time', 'start_type_description_service'}
        assert set(table) == own
        for name, (default, unit, valid) in table.items():
            d = node.describe_parameter(name)
            value = True if name == 'autostart' else node.get_parameter(name).value
            if isinstance(value, float):
                assert float(default) == value, name
            elif isinstance(value, (bool, int)):
                assert default == str(value), name
            elif isinstance(value, str):
                assert default == repr(value), name
            if unit:
                assert f'[{unit}]' in d.description, name
            for r in list(d.floating_point_range) + list(d.integer_range):
                assert f'[{r.from_value:g}, {r.to_value:g}]' in valid, name
            assert ('read-only' in valid) == d.read_only, name
    finally:
        node.destroy_node()
