"""The recorder process: the node's bags written by a child process, failures reported, and a
bag left behind by a vanished parent still finalised (marked incomplete)."""
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("rclpy")          # the sample messages are serialised with rclpy
from rclpy.serialization import serialize_message  # noqa: E402

from headneck_ros.recording import BagError, BagReader, default_qos, latched_qos  # noqa: E402
from headneck_ros.recording.process import LOST_PARENT_REASON, RecorderProcess  # noqa: E402
from recording_helpers import plain, sample_messages  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def recorder():
    rec = RecorderProcess()
    yield rec
    rec.shutdown()


def _record(recorder, path, messages, batch=7):
    bag = recorder.open(path, {"who": "test"})
    for topic, type_name, _t, _m in dict(((m[0], m) for m in messages)).values():
        bag.add_topic(topic, type_name, latched_qos() if topic.endswith("robot_description") else default_qos())
    for k, (topic, _type, t, msg) in enumerate(messages):
        bag.write(topic, t, serialize_message(msg))
        if k % batch == 0:
            bag.flush()
    return bag


def test_a_bag_written_by_the_recorder_holds_every_message_in_order(recorder, tmp_path):
    messages = sample_messages()
    bag = _record(recorder, tmp_path / "run", messages)
    assert bag.close() and bag.complete is True and bag.reason is None
    reader = BagReader(tmp_path / "run")
    assert reader.is_complete and reader.custom_data["who"] == "test"
    got = [(topic, t, plain(reader.decode(ty, raw))) for topic, ty, t, raw in reader.messages()]
    assert got == [(topic, t, plain(msg)) for topic, _type, t, msg in messages]


def test_a_batch_of_messages_is_recorded_with_its_stamps(recorder, tmp_path):
    import numpy as np
    from geometry_msgs.msg import AccelStamped
    bag = recorder.open(tmp_path / "batch")
    bag.add_topic("/a", "geometry_msgs/msg/AccelStamped", default_qos())
    msgs = []
    for k in range(50):
        m = AccelStamped()
        m.accel.linear.x = float(k)
        msgs.append(serialize_message(m))
    bag.write_many("/a", np.arange(50, dtype=np.int64) * 1000 + 7, msgs)
    bag.close()
    reader = BagReader(tmp_path / "batch")
    got = [(t, reader.decode(ty, raw)) for _, ty, t, raw in reader.messages()]
    assert [t for t, _ in got] == [k * 1000 + 7 for k in range(50)]
    assert [m.accel.linear.x for _, m in got] == [float(k) for k in range(50)]


def test_a_failed_write_is_reported_by_close_and_the_bag_says_why(recorder, tmp_path):
    bag = recorder.open(tmp_path / "bad")
    bag.add_topic("/a", "std_msgs/msg/String", default_qos())
    bag.write("/not_added", 5, b"\x00\x01\x00\x00" + b"\x00" * 8)
    with pytest.raises(BagError, match="not_added"):
        bag.close()
    reader = BagReader(tmp_path / "bad")
    assert not reader.is_complete and "not_added" in reader.reason
    # the recorder still serves other bags
    good = recorder.open(tmp_path / "good")
    assert good.close() and BagReader(tmp_path / "good").is_complete


def test_bad_input_is_refused_at_once(recorder, tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(BagError, match="not empty"):
        recorder.open(tmp_path / "full")
    bag = recorder.open(tmp_path / "ok")
    with pytest.raises(BagError, match="integers"):
        bag.write_many("/a", [1.5], [b"\x00\x01\x00\x00"])
    with pytest.raises(BagError, match="2 stamps for 1"):
        bag.write_many("/a", [1, 2], [b"\x00\x01\x00\x00"])
    bag.close()


def test_a_bag_whose_parent_vanishes_is_closed_incomplete(tmp_path):
    script = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(ROOT / "test")!r})
        from rclpy.serialization import serialize_message
        from headneck_ros.recording.process import RecorderProcess
        from recording_helpers import sample_messages
        rec = RecorderProcess()
        bag = rec.open({str(tmp_path / "orphan")!r})
        messages = sample_messages(5)
        for topic, type_name, _t, _m in messages:
            bag.add_topic(topic, type_name)
        for topic, _type, t, msg in messages:
            bag.write(topic, t, serialize_message(msg))
        bag.flush()
        print(rec._process.pid, flush=True)
        os._exit(0)          # no close, no atexit: the parent is simply gone
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    child = int(out.stdout.split()[-1])
    import os
    import time
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    reader = BagReader(tmp_path / "orphan")
    assert not reader.is_complete and reader.reason == LOST_PARENT_REASON
    assert sum(info.message_count for info in reader.topic_info().values()) == len(sample_messages(5))


def test_shutdown_closes_open_bags_incomplete(tmp_path):
    rec = RecorderProcess()
    bag = rec.open(tmp_path / "left_open")
    bag.add_topic("/a", "std_msgs/msg/String")
    rec.shutdown()
    assert not rec.alive
    reader = BagReader(tmp_path / "left_open")
    assert not reader.is_complete and "shut down" in reader.reason
    with pytest.raises(BagError, match="gone"):
        rec.open(tmp_path / "after")
