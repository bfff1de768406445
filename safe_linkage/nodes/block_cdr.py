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
The simulator's sample blocks as the CDR rows of its measurement topics, a block at a time.

:class:`BlockEncoder` turns a :class:`~safe_linkage.core.live.SampleBlock` into the rows
``arm_sim`` publishes as bytes (:mod:`.cdr`): ``head/accel`` and ``contact/wrench`` for
every sample, and for the coarse samples ``joint_states``, ``linkage/threshold``,
``tensor_motor/position``, ``tensor_motor/joint_states``, ``tip/twist`` and
``linkage/state``. Which column goes in which field, in which frame, is written here once.
"""

import math
from typing import Dict

import numpy as np
from safe_linkage import names
from safe_linkage.core.dynamics import ArmDynamics
from safe_linkage.core.levels import OK
from safe_linkage.core.linkage import preload_force
from safe_linkage.core.live import SampleBlock
from safe_linkage.core.scenario import Scenario
from safe_linkage.description import frames
from safe_linkage.nodes import cdr

__all__ = ['BlockEncoder', 'LINKAGE_STATE_KEYS', 'LINKAGE_STATE_STATUS', 'FINE', 'COARSE']

LINKAGE_STATE_STATUS = 'arm_sim: linkage state'
"""The one status of each ``linkage/state`` message."""
LINKAGE_STATE_KEYS = ('threshold_nm', 'payload_kg', 'locked')
"""Its keys: the threshold [N·m] (``inf`` when locked), the payload [kg], the lock."""

FINE = ('accel', 'wrench')
"""The rows of every sample."""
COARSE = ('joints', 'threshold', 'motor', 'motor_state', 'twist', 'linkage_state')
"""The rows of the coarse samples, in the order a sample's messages go out."""

_STATE = ('theta', 'beta', 'x_h', 'theta_dot', 'beta_dot', 'x_h_dot')


class BlockEncoder:
    """
    The CDR rows of a scenario's sample blocks, per topic.

    Parameters
    ----------
    scenario
        The scenario simulated (its plane, spring and payload); :meth:`set_scenario` on a
        change.

    """

    def __init__(self, scenario: Scenario) -> None:
        self._layouts = {'accel': cdr.StampedDoubles(names.HEAD),
                         'wrench': cdr.StampedDoubles(names.TIP),
                         'twist': cdr.StampedDoubles(names.WORLD),
                         'joints': cdr.JointStates(list(names.JOINT_NAMES)),
                         'motor': cdr.JointStates([names.MOTOR_JOINT],
                                                  fields=('position', 'effort'))}
        self.set_scenario(scenario)

    def set_scenario(self, scenario: Scenario) -> None:
        """Encode the blocks of ``scenario`` from now on."""
        self.scenario = scenario
        self._dyn = ArmDynamics(scenario)

    def encode(self, block: SampleBlock) -> Dict[str, list]:
        """
        Return the block's messages as CDR rows, per topic key (:data:`FINE`, :data:`COARSE`).

        Parameters
        ----------
        block
            The samples.

        Returns
        -------
        dict
            Per key, one row (bytes) per sample, the coarse keys one per coarse sample.

        """
        col = block.column
        t = block.t
        zeros = np.zeros(len(t))
        accel = np.column_stack((zeros, col('head_accel'), zeros, zeros, zeros, zeros))
        # The contact force acts along the head axis (the core's y); in the tip frame's axes.
        fx, fy, fz = frames.tip_in_tip_frame(col('theta'), col('beta'),
                                             (zeros, col('contact_force')))
        wrench = np.column_stack((fx, fy, fz, zeros, zeros, zeros))
        c = block.coarse
        joints = [np.column_stack([col(name)[c] for name in group]) for group in (
            ('theta', 'beta', 'x_h'), ('theta_dot', 'beta_dot', 'x_h_dot'),
            ('base_torque', 'linkage_torque', 'neck_force'))]
        tc = t[c]
        threshold = col('threshold')[c]
        preload = col('preload')[c]
        state = [col(name)[c] for name in _STATE]
        vx, vy, vz = frames.to_world(self.scenario.arm.plane, self._dyn.tip_velocity(state))
        zc = np.zeros(len(tc))
        spring = self.scenario.linkage.spring_stiffness
        layouts = self._layouts
        rows = {
            'accel': layouts['accel'].encode(t, accel),
            'wrench': layouts['wrench'].encode(t, wrench),
            'joints': layouts['joints'].encode(tc, *joints),
            'threshold': cdr.float64(np.where(np.isfinite(threshold), threshold, np.inf)),
            'motor': cdr.float64(preload),
            'motor_state': layouts['motor'].encode(
                tc, position=preload[:, None], effort=preload_force(spring, preload[:, None])),
            'twist': layouts['twist'].encode(
                tc, np.column_stack((vx, vy, vz + zc, zc, zc, zc))),
            'linkage_state': self.linkage_state(tc, threshold),
        }
        return {key: value if isinstance(value, list) else [row.tobytes() for row in value]
                for key, value in rows.items()}

    def linkage_state(self, t: np.ndarray, threshold: np.ndarray) -> list:
        """Return ``linkage/state`` of the coarse samples: threshold, payload, lock as text."""
        # The dynamics give an infinite threshold exactly when the linkage is locked (its
        # bolts hold whatever the torque): the lock of each sample, from the sample itself.
        payload = repr(float(self.scenario.arm.payload))
        values = [(repr(x) if math.isfinite(x) else 'inf', payload,
                   'false' if math.isfinite(x) else 'true') for x in threshold.tolist()]
        return cdr.diagnostic_arrays(t, OK, LINKAGE_STATE_STATUS, 'linkage',
                                     LINKAGE_STATE_KEYS, values)
