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
    state = encoder.state(snap, 10**18)
    assert [packed.stamps.tolist() for packed in state.values()] == [[10**18 + 300_000]] * 2
    (poses,), (joints,) = state["vertebra_poses"].messages(), state["joint_states"].messages()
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


def test_kinematics_of_a_chunk_carry_its_samples_on_the_three_topics(encoder, simulator):
    from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
    from headneck_ros.impact import scenario_load
    chunk = simulator.start(scenario_load("frontal"), kinematics_period=1e-4).advance(1e-3)
    packed = {topic: batch.messages() for topic, batch in encoder.kinematics(chunk, 5 * 10**18).items()}
    stamps = encoder.kinematics(chunk, 5 * 10**18)["head_twist"].stamps
    assert stamps.tolist() == (5 * 10**18 + np.round(chunk.t * 1e9).astype(np.int64)).tolist()
    for k in range(len(stamps)):
        a = deserialize_message(packed["head_accel"][k], AccelStamped)
        v = deserialize_message(packed["head_twist"][k], TwistStamped)
        w = deserialize_message(packed["applied_wrench"][k], WrenchStamped)
        assert [a.accel.linear.x, a.accel.angular.y] == [chunk.head_accel[k, 0], chunk.head_alpha[k, 1]]
        assert [v.twist.linear.z, v.twist.angular.x] == [chunk.head_velocity[k, 2], chunk.head_omega[k, 0]]
        assert [w.wrench.force.x, w.wrench.torque.z] == [chunk.force[k, 0], chunk.torque[k, 2]]
    # the pulse is on the wire: 16 kN at t = 0.2 ms
    w = deserialize_message(packed["applied_wrench"][2], WrenchStamped)
    assert np.linalg.norm([w.wrench.force.x, w.wrench.force.y, w.wrench.force.z]) == pytest.approx(16000.0)


def test_packed_markers_are_the_marker_array_of_the_snapshot(full_model, simulator):
    from visualization_msgs.msg import Marker, MarkerArray
    from headneck_ros.impact import scenario_load
    from headneck_ros.ros.markers import LIGAMENT_COLOUR_FORCE, MarkerBuilder, force_colours
    builder = MarkerBuilder(full_model)
    run = simulator.start(scenario_load("frontal"))
    for t_end, arrow_action in ((3e-4, Marker.ADD), (1e-3, Marker.DELETE)):
        snap = run.advance(t_end).snapshot
        (data,) = builder.serialize(snap, 10**18).messages()
        msg = deserialize_message(data, MarkerArray)
        assert msg == builder.build(snap, 10**18)
        by_ns = {}
        for m in msg.markers:
            by_ns.setdefault(m.ns, []).append(m)
            assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == 10**18 + round(t_end * 1e9)
        head = [m for m in by_ns["bones"] if m.id == 8][0]      # C0 = body 7
        assert [head.pose.position.x, head.pose.orientation.w] == \
            [snap.body_position[7, 0], snap.body_quaternion[7, 3]]
        (ligaments,) = by_ns["ligaments"]
        first = snap.ligament_world[0]
        assert [ligaments.points[0].x, ligaments.points[1].z] == [first[0, 0], first[1, 2]]
        expected = force_colours([snap.ligament_force[0] / LIGAMENT_COLOUR_FORCE])[0]
        assert [ligaments.colors[0].r, ligaments.colors[1].b] == [float(expected[0]), float(expected[2])]
        (muscles,) = by_ns["muscles"]
        path = snap.muscle_path_world[0]
        assert [muscles.points[0].y, muscles.points[1].y] == [path[0, 1], path[1, 1]]
        (arrow,) = by_ns["impact"]
        assert arrow.action == arrow_action
    # the point clouds of the bones travel unchanged (body frame)
    assert len(by_ns["bones"]) == 9 and all(len(m.points) > 50 for m in by_ns["bones"])


def test_the_three_kinematic_types_share_one_layout(encoder):
    # header + two Vector3 each: one batch serves the three topics (see StreamEncoder.kinematics)
    assert encoder.head_twist.same_layout(encoder.head_accel)
    assert encoder.applied_wrench.same_layout(encoder.head_accel)
    assert encoder._kinematics_share_a_layout
    assert not encoder.vertebra_poses.same_layout(encoder.head_accel)
