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
The readers of a node's publishers: subscribed, matched, and at the end acknowledged.

A subscription seen in the graph is not yet one the publisher sends to: discovery is
asymmetric, and samples published before the match are lost to that reader. ``arm_sim``
starts only once both hold for the nodes it is told to wait for (``start_after_subscribers``),
and before it is destroyed waits until its reliable readers have what it published.
"""

import time
from typing import Sequence

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import qos_check_compatible, QoSCompatibility
from safe_linkage import names

__all__ = ['waiting_for', 'matched', 'wait_acked']


def waiting_for(node: Node, nodes: Sequence[str], topics: Sequence[str]) -> str:
    """
    Return whom ``node`` still waits for, in words, or '' when nobody.

    Parameters
    ----------
    node
        The node whose publishers are waited on.
    nodes
        Node names that must subscribe to every one of ``topics``.
    topics
        Topic names (absolute) of ``node``'s publishers.

    Returns
    -------
    str
        Which nodes have not subscribed to which topics; else which topics have a
        subscription seen in the graph but not yet matched to the node's publisher; else ''.

    """
    absent = {}
    for topic in topics:
        present = {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}
        for name in nodes:
            if name not in present:
                absent.setdefault(name, []).append(topic)
    if absent:
        return 'waiting for ' + '; '.join(
            f'{name} to subscribe to {", ".join(t)}' for name, t in absent.items())
    unmatched = [pub.topic_name for pub in node.publishers
                 if pub.topic_name != names.ROSOUT and not matched(node, pub)]
    if unmatched:
        return f'waiting for the subscriptions of {", ".join(unmatched)} to match'
    return ''


def matched(node: Node, pub) -> bool:
    """Return whether every subscription of ``pub``'s topic that can match it has."""
    can = [info for info in node.get_subscriptions_info_by_topic(pub.topic_name)
           if qos_check_compatible(pub.qos_profile, info.qos_profile)[0]
           != QoSCompatibility.ERROR]
    return pub.get_subscription_count() >= len(can)


def wait_acked(node: Node, first: Sequence, timeout: float) -> None:
    """
    Wait (up to ``timeout`` [s] in all) until every reliable reader has what was published.

    ``first`` (the measurement streams) are waited on before the node's other publishers;
    the topics every node publishes on (/diagnostics, /parameter_events, /rosout) are not,
    since their readers may be slow to acknowledge and would use up the time.
    """
    deadline = time.monotonic() + timeout
    shared = (names.DIAGNOSTICS, names.PARAMETER_EVENTS, names.ROSOUT)
    for pub in list(first) + [p for p in node.publishers if p not in first]:
        if pub.topic_name in shared:
            continue
        try:
            pub.wait_for_all_acked(Duration(seconds=max(deadline - time.monotonic(), 0.0)))
        except RuntimeError:  # the middleware is gone already (rclpy's RCLError is one)
            break
