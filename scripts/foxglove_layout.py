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
The Foxglove layout shipped as ``config/foxglove_layout.json``, built with foxglove-sdk's classes.

A 3D panel with the robot model from ``/robot_description`` moved by ``/joint_states``
(so it works from any bag of the suite, with or without ``/tf``) and the markers; plots of
the contact force (its two components in the tip frame), the head acceleration (along the
head axis), the linkage threshold beside the controller's required threshold; the impact
reports as a table; the diagnostics. Regenerate the file with ``./scripts/foxglove-layout``
(``python scripts/foxglove_layout.py [FILE]`` writes FILE, or prints the layout). It lives
beside the scripts, not in the package: nothing installed uses it.
"""

import json
import sys
from typing import List, Optional, Sequence

from safe_linkage import names

__all__ = ['LAYOUT_PATHS', 'layout_json', 'main']

_WRENCH = '/' + names.CONTACT_WRENCH
_ACCEL = '/' + names.HEAD_ACCEL
_THRESHOLD = '/' + names.LINKAGE_THRESHOLD
_REQUIRED = '/' + names.private(names.PRELOAD_CONTROLLER, names.REQUIRED_THRESHOLD)

LAYOUT_PATHS = {
    'force': (f'{_WRENCH}.wrench.force.y', f'{_WRENCH}.wrench.force.x'),
    'accel': (f'{_ACCEL}.accel.linear.y',),
    'threshold': (f'{_THRESHOLD}.data', f'{_REQUIRED}.data'),
    'reports': (f'/{names.IMPACT_REPORT}.status',),
}
"""Every message path the layout plots or tabulates, by panel."""

_LABELS = {
    f'{_WRENCH}.wrench.force.y': 'contact force, tip y [N]',
    f'{_WRENCH}.wrench.force.x': 'contact force, tip x [N]',
    f'{_ACCEL}.accel.linear.y': 'head acceleration along the head axis [m/s²]',
    f'{_THRESHOLD}.data': 'linkage threshold [N·m]',
    f'{_REQUIRED}.data': 'required threshold [N·m]',
}


def _plot(title: str, paths: Sequence[str], stamped: bool):
    import foxglove.layouts as fl

    return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=[
        fl.PlotSeries(value=p, label=_LABELS[p], enabled=True,
                      timestamp_method='headerStamp' if stamped else 'receiveTime')
        for p in paths]))


def layout_json() -> str:
    """Return the layout as JSON text (indented, ending in a newline)."""
    import foxglove.layouts as fl

    three_d = fl.ThreeDeePanel(title='arm and head', config=fl.ThreeDeeConfig(
        follow_tf=names.WORLD,
        layers={'robot': fl.BaseRendererUrdfLayerSettings(
            instance_id='robot', layer_id='foxglove.Urdf', label='safe_linkage',
            source_type='topic', topic='/' + names.ROBOT_DESCRIPTION, control_mode='jointStates',
            joint_states_topic='/' + names.JOINT_STATES, display_mode='visual')},
    ))
    table = fl.TablePanel(title='impact reports',
                          config=fl.TableConfig(topic_path=LAYOUT_PATHS['reports'][0]))
    diagnostics = fl.DiagnosticsSummaryPanel(
        title='diagnostics', config=fl.DiagnosticsSummaryConfig(
            topic_to_render=names.DIAGNOSTICS, sort_by_level=True))
    left = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(proportion=3, content=three_d),
        fl.SplitItem(proportion=2, content=table)])
    right = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=_plot('contact force', LAYOUT_PATHS['force'], True)),
        fl.SplitItem(content=_plot('head acceleration', LAYOUT_PATHS['accel'], True)),
        fl.SplitItem(content=_plot('threshold', LAYOUT_PATHS['threshold'], False)),
        fl.SplitItem(content=diagnostics)])
    layout = fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=2, content=left), fl.SplitItem(proportion=3, content=right)]))
    return json.dumps(json.loads(layout.to_json()), indent=2, ensure_ascii=False) + '\n'


def main(argv: Optional[List[str]] = None) -> int:
    """Write the layout to the file named in ``argv`` (default: print it)."""
    argv = sys.argv[1:] if argv is None else argv
    text = layout_json()
    if argv:
        with open(argv[0], 'w', encoding='utf-8') as stream:
            stream.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
