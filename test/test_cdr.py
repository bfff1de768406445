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


"""The block CDR encoder against two independent decoders: rosbags' and rclpy's."""

from hypothesis import given, strategies as st
from hypothesis.extra import numpy as hnp
import numpy as np
import pytest
from rosbags.typesys import get_typestore, Stores
from safe_linkage.nodes import cdr

STORE = get_typestore(Stores.ROS2_JAZZY)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
times = hnp.arrays(np.float64, st.integers(1, 20),
                   elements=st.floats(0.0, 1e6, allow_nan=False, allow_infinity=False))


def rclpy_decode(raw, msg_type):
    from rclpy import serialization
    return serialization.deserialize_message(bytes(raw), msg_type)


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def expected_ns(t):
    # The nearest nanosecond of each time, computed with integers where the float allows
    # (what convert.stamp does one message at a time).
    return [int(round(float(x) * 1e9)) for x in t]


@given(t=times, frame=st.sampled_from(['world', 'head', 'tip', '']), data=st.data())
def test_stamped_doubles_decode_as_accel_wrench_and_twist(t, frame, data):
    values = data.draw(hnp.arrays(np.float64, (len(t), 6), elements=finite))
    rows = cdr.StampedDoubles(frame).encode(t, values)
    for msgtype, field in (('geometry_msgs/msg/AccelStamped', 'accel'),
                           ('geometry_msgs/msg/WrenchStamped', 'wrench'),
                           ('geometry_msgs/msg/TwistStamped', 'twist')):
        for row, ti, v, ns in zip(rows, t, values, expected_ns(t)):
            msg = STORE.deserialize_cdr(row.tobytes(), msgtype)
            assert msg.header.frame_id == frame
            # A stamp is within a nanosecond of the time: floor and rounding of a double.
            assert abs(stamp_ns(msg.header.stamp) - ns) <= 1
            assert 0 <= msg.header.stamp.nanosec < 1_000_000_000
            body = getattr(msg, field)
            a, b = (body.linear, body.angular) if field != 'wrench' else (body.force,
                                                                          body.torque)
            assert [a.x, a.y, a.z, b.x, b.y, b.z] == list(v)


@given(t=times, data=st.data())
def test_joint_states_decode_with_names_and_arrays(t, data):
    names = ['base_joint', 'linkage_joint', 'head_joint']
    arrays = [data.draw(hnp.arrays(np.float64, (len(t), 3), elements=finite))
              for _ in range(3)]
    rows = cdr.JointStates(names).encode(t, *arrays)
    for i, row in enumerate(rows):
        msg = STORE.deserialize_cdr(row.tobytes(), 'sensor_msgs/msg/JointState')
        assert list(msg.name) == names and msg.header.frame_id == ''
        assert [list(msg.position), list(msg.velocity), list(msg.effort)] == [
            list(a[i]) for a in arrays]


def test_joint_states_with_only_some_fields_and_one_joint():
    t = np.array([0.5, 1.25])
    rows = cdr.JointStates(['tensor_motor'], fields=('position', 'effort')).encode(
        t, position=np.array([[0.01], [0.02]]), effort=np.array([[440.0], [880.0]]))
    msg = STORE.deserialize_cdr(rows[1].tobytes(), 'sensor_msgs/msg/JointState')
    assert list(msg.name) == ['tensor_motor'] and len(msg.velocity) == 0
    assert list(msg.position) == [0.02] and list(msg.effort) == [880.0]
    assert stamp_ns(msg.header.stamp) == 1_250_000_000
    with pytest.raises(ValueError, match='effort'):
        cdr.JointStates(['a']).encode(t, np.zeros((2, 1)), np.zeros((2, 1)), None)


def test_float64_and_the_stamp_carry():
    rows = cdr.float64(np.array([0.0, -1.5, np.inf]))
    assert [STORE.deserialize_cdr(r.tobytes(), 'std_msgs/msg/Float64').data
            for r in rows] == [0.0, -1.5, np.inf]
    # 1.9999999999 s rounds to 2 s 0 ns, not 1 s 1e9 ns.
    assert cdr.stamps(np.array([1.9999999999, 3.0])).tolist() == [[2, 0], [3, 0]]


def test_rclpy_reads_the_same_bytes():
    from geometry_msgs.msg import AccelStamped
    from sensor_msgs.msg import JointState
    t = np.array([12.00005, 3.5])
    rows = cdr.StampedDoubles('head').encode(t, np.arange(12.0).reshape(2, 6))
    msg = rclpy_decode(rows[0], AccelStamped)
    assert msg.header.frame_id == 'head' and (msg.header.stamp.sec,
                                              msg.header.stamp.nanosec) == (12, 50000)
    assert (msg.accel.linear.x, msg.accel.angular.z) == (0.0, 5.0)
    rows = cdr.JointStates(['a', 'bb']).encode(t, *(np.ones((2, 2)) * k for k in (1, 2, 3)))
    msg = rclpy_decode(rows[1], JointState)
    assert list(msg.name) == ['a', 'bb'] and list(msg.effort) == [3.0, 3.0]
