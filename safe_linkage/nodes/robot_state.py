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
The robot model and its frames for viewers, published by ``arm_sim`` (no robot_state_publisher).

``robot_description`` (std_msgs/String, latched, as robot_state_publisher publishes it) and
``/tf_static`` (latched) at start and whenever the scenario changes; ``/tf`` for the moving
joints at ``tf_rate`` of simulated time, at sample times of the block (so a ``/tf`` stamp is
also a ``joint_states`` stamp). ``tf2_msgs`` is a standard ROS package that the PyPI wheels
lack: ``scripts/bootstrap`` builds it into ``.venv`` (a ROS install has its own). Where it is
still missing (a machine without a compiler) ``/tf`` and ``/tf_static`` cannot be published:
the node says so once at start, and how to turn them on, and the robot model is still
published.
"""

from typing import Iterable, List

from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from safe_linkage import names
from safe_linkage.core.live import SAMPLE_FIELDS, SampleBlock
from safe_linkage.description import frames
from safe_linkage.description.robot_model import urdf_text
from safe_linkage.nodes import convert, topics
from safe_linkage.nodes.params import declare_float
from std_msgs.msg import String

try:
    from tf2_msgs.msg import TFMessage
except ImportError:  # only the ros-jazzy-* wheels, and no compiler to build tf2_msgs with
    TFMessage = None

__all__ = ['RobotStatePublisher', 'transform_messages', 'TF_AVAILABLE']

TF_AVAILABLE = TFMessage is not None
"""Whether ``tf2_msgs`` is installed, so that ``/tf`` and ``/tf_static`` are published."""

_THETA, _BETA, _X_H = (SAMPLE_FIELDS.index(n) for n in ('theta', 'beta', 'x_h'))


def transform_messages(t: float, transforms: Iterable[frames.Transform]) -> List:
    """Return ``geometry_msgs/TransformStamped`` messages stamped ``t`` [s]."""
    out = []
    for tf in transforms:
        msg = TransformStamped()
        msg.header.stamp = convert.stamp(t)
        msg.header.frame_id = tf.parent
        msg.child_frame_id = tf.child
        msg.transform.translation.x, msg.transform.translation.y, \
            msg.transform.translation.z = (float(v) for v in tf.translation)
        r = msg.transform.rotation
        r.x, r.y, r.z, r.w = (float(v) for v in tf.rotation)
        out.append(msg)
    return out


class RobotStatePublisher:
    """
    Publish ``robot_description``, ``/tf_static`` and ``/tf`` for the node ``node``.

    Parameters
    ----------
    node
        The simulator node; its ``scenario`` attribute is the model (a new scenario object,
        after a parameter change, republishes the description and the static frames).

    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.rate = declare_float(node, 'tf_rate', 200.0,
                                  '/tf rate in simulated time (sample times of joint_states)',
                                  'Hz', 1.0, 1000.0, read_only=True)
        self.pub_description = node.create_publisher(String, names.ROBOT_DESCRIPTION,
                                                     topics.STATE_QOS)
        self.pub_tf = self.pub_static = None
        if TF_AVAILABLE:
            self.pub_tf = node.create_publisher(TFMessage, names.TF, topics.TF_QOS)
            self.pub_static = node.create_publisher(TFMessage, names.TF_STATIC,
                                                    topics.STATE_QOS)
        else:
            node.get_logger().warn(
                'tf2_msgs is not installed: /tf and /tf_static are not published '
                '(scripts/bootstrap builds it once cc, c++ and cmake are there: apt-get install '
                'build-essential cmake; a ROS install has it); robot_description is')
        self._scenario = None
        self._next = -float('inf')
        self.published = 0

    def publish_model(self, t: float) -> None:
        """Publish the robot model and the static transforms, stamped ``t`` [s]."""
        self._scenario = self.node.scenario
        self._send(self.pub_description, String(data=urdf_text(self._scenario)))
        if self.pub_static is not None:
            self._send(self.pub_static, TFMessage(transforms=transform_messages(
                t, frames.static_transforms(self._scenario))))

    def publish(self, block: SampleBlock) -> None:
        """Publish ``/tf`` at coarse samples ``1 / tf_rate`` apart (and a changed model)."""
        if not len(block):
            return
        if self.node.scenario is not self._scenario:
            self.publish_model(float(block.t[0]))
        if self.pub_tf is None:
            return
        values = block.values
        coarse = block.coarse.tolist()
        for i, t in enumerate(block.t.tolist()):
            # Only where joint_states is published too (the coarse grid; in contact the
            # block also holds the fine samples in between).
            if t < self._next or not coarse[i]:
                continue
            self._next = t + 1.0 / self.rate
            moving = frames.moving_transforms(self._scenario, values[i, _THETA],
                                              values[i, _BETA], values[i, _X_H])
            self._send(self.pub_tf, TFMessage(transforms=transform_messages(t, moving)))
            self.published += 1

    def _send(self, pub, msg) -> None:
        pub.publish(msg)
        counts = getattr(self.node, 'counts', None)
        if counts is not None:   # the simulator counts what it publishes, per topic
            counts[pub.topic_name] += 1

    def reset(self, t: float) -> None:
        """Publish ``/tf`` again from time ``t`` [s] (after the simulator's reset)."""
        self._next = t
