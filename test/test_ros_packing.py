"""Batch serialisation (ros.packing / conversions.StreamEncoder) against rclpy's own."""
import numpy as np
import pytest

pytest.importorskip("rclpy")
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from geometry_msgs.msg import AccelStamped  # noqa: E402

from headneck_ros.ros.conversions import StreamEncoder, stamps_ns  # noqa: E402
from headneck_ros.ros.packing import FixedLayout  # noqa: E402


@pytest.fixture(scope="module")
def encoder(full_model):
    return StreamEncoder(full_model.coordinate_names, len(full_model.body_names))


LAYOUTS = ("head_accel", "head_twist", "applied_wrench", "vertebra_poses", "joint_states")


@pytest.mark.parametrize("name", LAYOUTS)
def test_packed_messages_are_what_rclpy_deserialises_to_the_same_message(encoder, name, rng):
    layout = getattr(encoder, name)
    stamps = rng.integers(0, 2**31 * 10**9, 40)
    values = rng.normal(scale=1e3, size=(40, layout.n_values))
    values[0] = 0.0
    values[1, 0] = np.inf        # numbers are copied bit for bit, whatever they are
    packed = layout.pack(stamps, values)
    cls = type(layout.make())
    for data, stamp, row in zip(packed, stamps, values):
        assert len(data) == len(serialize_message(layout.message(stamp, row))) == layout.size
        msg = deserialize_message(data, cls)
        assert msg == layout.message(stamp, row)
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
        assert msg.header.frame_id == "t1"


def test_packed_bytes_depend_on_the_values_only(encoder):
    # rclpy leaves alignment padding uninitialised; the packed template has it zeroed
    layout = encoder.head_accel
    a = layout.pack([5], [np.arange(6.0)])[0]
    b = layout.pack([5], [np.arange(6.0)])[0]
    assert a == b and a[19] == 0     # byte 19: the pad between frame_id "t1\0" and the first double


def test_stamps_round_like_the_single_message_stamp():
    from headneck_ros.ros.conversions import stamp, stamp_ns
    t = np.array([0.0, 1e-5, 0.2e-3, 0.123456789, 1.0 / 3.0])
    start = 1_765_000_000_123_456_789
    assert stamps_ns(start, t).tolist() == [stamp_ns(stamp(start, float(x))) for x in t]


def test_state_encoding_carries_the_snapshot(encoder, simulator, full_model):
    from headneck_ros.impact import scenario_load
    from geometry_msgs.msg import PoseArray
    from sensor_msgs.msg import JointState
    run = simulator.start(scenario_load("frontal"))
    snap = run.advance(3e-4).snapshot
    stamp, poses, joints = encoder.state(snap, 10**18)
    assert stamp == 10**18 + 300_000
    p = deserialize_message(poses, PoseArray)
    j = deserialize_message(joints, JointState)
    assert [q.position.x for q in p.poses] == snap.body_position[:, 0].tolist()
    assert [q.orientation.w for q in p.poses] == snap.body_quaternion[:, 3].tolist()
    assert list(j.name) == list(full_model.coordinate_names)
    assert list(j.position) == snap.q.tolist() and list(j.effort) == snap.generalized_force.tolist()


def test_a_fill_that_writes_no_float64_field_is_refused():
    def fill(msg, v):
        msg.accel.linear.x = float(v[0])   # only one of the two values lands in the message
    with pytest.raises(ValueError, match="not in the serialised message"):
        FixedLayout(AccelStamped, fill, 2)
