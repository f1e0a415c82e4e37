"""MCAP bags: round trip, third-party readers, metadata.yaml, broken files."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from perspectivenet_core.data.bag import (
    DEFAULT_START_NS, TOPIC_COMPRESSED, TOPIC_IMAGE, TOPIC_IMU, TOPIC_INFO, TOPIC_MARKERS, BagError, iter_messages,
    read_bag, write_bag,
)
from perspectivenet_core.data.bag_messages import gravity_from_imu, image_from_msg, open_typestore
from perspectivenet_core.geometry import gravity_from_pitch_roll

TOL = 1e-9
FRAME = "camera_optical_frame"


@pytest.fixture
def records(make_record):
    return [make_record(1, 3), make_record(2, 0), make_record(3, 4)]


def _stamp(i, rate=5.0):
    return DEFAULT_START_NS + round(i * 1e9 / rate)


def _expected_box2d(o, width, height):
    lo = np.clip(o.points.min(0), -0.5, [width - 0.5, height - 0.5])
    hi = np.clip(o.points.max(0), -0.5, [width - 0.5, height - 0.5])
    return np.concatenate([lo, hi])


def assert_frames_match(records, back, *, image_atol=0):
    assert len(back) == len(records)
    for i, (a, b) in enumerate(zip(records, back)):
        assert (b.image_id, b.width, b.height, b.stamp_ns) == (i, a.width, a.height, _stamp(i))
        np.testing.assert_allclose(b.K, a.K, atol=TOL)
        assert b.pitch == pytest.approx(a.pitch, abs=TOL) and b.roll == pytest.approx(a.roll, abs=TOL)
        if image_atol == 0:
            np.testing.assert_array_equal(b.image, a.image)
        else:
            assert np.abs(b.image.astype(int) - a.image).mean() < image_atol
        assert [o.category for o in b.objects] == [o.category for o in a.objects]
        for j, (oa, ob) in enumerate(zip(a.objects, b.objects)):
            np.testing.assert_allclose(ob.box3d, oa.box3d, atol=TOL)
            np.testing.assert_allclose(ob.points, oa.points, atol=1e-6)
            np.testing.assert_allclose(ob.box2d, _expected_box2d(oa, a.width, a.height), atol=1e-6)
            assert (ob.object_id, ob.ignore, ob.visibility) == (j, False, 1.0)  # not carried by a bag
            assert 0.0 <= ob.truncation <= 1.0


def test_round_trip_rgb8(tmp_path, records):
    bag = write_bag(tmp_path / "bag", records)
    assert_frames_match(records, list(read_bag(bag)))


def test_round_trip_jpeg_and_bare_mcap(tmp_path, records):
    v, u = np.mgrid[0:48, 0:64]
    for k, r in enumerate(records):  # smooth pixels: JPEG's intended input (noise is its worst case)
        r.image = np.stack([u * 4, v * 5, (u + v + 40 * k) % 256], -1).astype(np.uint8)
    bag = write_bag(tmp_path / "bag", records, image_format="jpeg", rate_hz=10.0, start_ns=DEFAULT_START_NS)
    topics = {t for t, *_ in iter_messages(bag)}
    assert TOPIC_COMPRESSED in topics and TOPIC_IMAGE not in topics
    back = list(read_bag(bag))
    for i, b in enumerate(back):
        b.stamp_ns = _stamp(i)  # 10 Hz here, checked next
    assert [r.stamp_ns for r in read_bag(bag)] == [_stamp(i, 10.0) for i in range(3)]
    assert_frames_match(records, back, image_atol=2.0)
    (mcap,) = bag.glob("*.mcap")
    bare = list(read_bag(mcap))
    assert [r.stamp_ns for r in bare] == [_stamp(i, 10.0) for i in range(3)]


def test_without_imu_gravity_comes_from_the_boxes(tmp_path, records):
    bag = write_bag(tmp_path / "bag", records[:1] + records[2:], with_imu=False)
    back = list(read_bag(bag))
    for a, b in zip(records[:1] + records[2:], back):
        assert b.pitch == pytest.approx(a.pitch, abs=1e-9) and b.roll == pytest.approx(a.roll, abs=1e-9)
        np.testing.assert_allclose(np.stack([o.box3d for o in b.objects]),
                                   np.stack([o.box3d for o in a.objects]), atol=1e-9)


def test_third_party_readers_decode_every_message(tmp_path, records):
    bag = write_bag(tmp_path / "bag", records)
    ours = list(read_bag(bag))
    counts = {}
    with AnyReader([bag], default_typestore=open_typestore()) as reader:
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            headers = [m.header for m in msg.markers] if conn.topic == TOPIC_MARKERS else [msg.header]
            i = round((t - DEFAULT_START_NS) / 2e8)
            for h in headers:
                assert h.frame_id == FRAME
                assert h.stamp.sec * 10**9 + h.stamp.nanosec == t == _stamp(i)
    assert counts == {TOPIC_INFO: 3, TOPIC_IMU: 3, TOPIC_IMAGE: 3, TOPIC_MARKERS: 3}

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap,) = bag.glob("*.mcap")
    seen = {}
    with open(mcap, "rb") as f:
        decoded = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    for _, channel, message, msg in decoded:
        i = round((message.log_time - DEFAULT_START_NS) / 2e8)
        seen[channel.topic] = seen.get(channel.topic, 0) + 1
        rec = ours[i]
        if channel.topic == TOPIC_INFO:
            np.testing.assert_allclose(np.reshape(msg.k, (3, 3)), rec.K, atol=TOL)
            assert (msg.width, msg.height, msg.distortion_model) == (rec.width, rec.height, "plumb_bob")
            assert list(msg.d) == [0.0] * 5 and list(msg.r) == list(np.eye(3).ravel())
        elif channel.topic == TOPIC_IMU:
            np.testing.assert_allclose(gravity_from_imu(msg), gravity_from_pitch_roll(
                np.array([rec.pitch]), np.array([rec.roll]))[0], atol=TOL)
            assert msg.orientation_covariance[0] == -1.0
        elif channel.topic == TOPIC_IMAGE:
            assert msg.encoding == "rgb8"
            np.testing.assert_array_equal(image_from_msg(msg), rec.image)
        else:
            cubes = [c for c in msg.markers if c.ns == "boxes"]
            assert msg.markers[0].action == 3 and len(cubes) == len(rec.objects)
            for c, o in zip(cubes, rec.objects):
                assert c.text == f"{o.category} 1.0000"
                assert (c.scale.x, c.scale.y, c.scale.z) == pytest.approx(tuple(o.box3d[3:6]))
    assert seen == counts


def test_metadata_yaml_is_complete(tmp_path, records):
    bag = write_bag(tmp_path / "bag", records)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap" and info["version"] == 9 and info["message_count"] == 12
    assert info["starting_time"]["nanoseconds_since_epoch"] == DEFAULT_START_NS
    assert info["duration"]["nanoseconds"] == _stamp(2) - _stamp(0)
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(topics) == {TOPIC_INFO, TOPIC_IMU, TOPIC_IMAGE, TOPIC_MARKERS}
    for t in topics.values():
        meta = t["topic_metadata"]
        assert t["message_count"] == 3 and meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"].startswith("RIHS01_")
        assert meta["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert topics[TOPIC_IMU]["topic_metadata"]["type"] == "sensor_msgs/msg/Imu"


def test_topic_filter_reads_only_those_topics_and_nothing_when_none_matches(tmp_path, records):
    bag = write_bag(tmp_path / "bag", records)
    assert [t for t, *_ in iter_messages(bag, [TOPIC_INFO])] == [TOPIC_INFO] * 3
    # rosbags reads an empty connection list as "every topic": a filter matching nothing must not
    assert list(iter_messages(bag, ["/no/such/topic"])) == []
    assert list(iter_messages(bag, [])) == []
    assert {t for t, *_ in iter_messages(bag, [TOPIC_IMU, "/no/such/topic"])} == {TOPIC_IMU}
    assert len(list(iter_messages(bag, [TOPIC_IMU], required=True))) == 3


def test_required_topic_missing_names_the_topics_the_bag_has(tmp_path, records):
    bag = write_bag(tmp_path / "bag", records, with_ground_truth=False)
    with pytest.raises(BagError) as info:
        list(iter_messages(bag, [TOPIC_MARKERS], required=True))
    msg = str(info.value)
    assert str(bag) in msg and TOPIC_MARKERS in msg
    for topic in (TOPIC_IMAGE, TOPIC_INFO, TOPIC_IMU):
        assert topic in msg, msg


def test_broken_bags_raise_bag_error_naming_the_file(tmp_path, records):
    bag = write_bag(tmp_path / "bag", records)
    (mcap,) = bag.glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    for target in (bag, mcap):
        with pytest.raises(BagError, match="truncated") as info:
            list(read_bag(target))
        assert str(target) in str(info.value)
    with pytest.raises(BagError, match="no such bag"):
        list(read_bag(tmp_path / "missing"))
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(BagError, match="not a bag"):
        list(read_bag(tmp_path / "x.txt"))
    with pytest.raises(BagError, match="exists already"):
        write_bag(bag, records)


def test_bag_without_camera_info_is_an_error(tmp_path, make_record):
    from rosbags.rosbag2 import StoragePlugin, Writer

    from perspectivenet_core.data.bag_messages import header, image_msg

    ts, rec = open_typestore(), make_record(4, 0)
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(TOPIC_IMAGE, "sensor_msgs/msg/Image", typestore=ts)
        w.write(conn, 5, ts.serialize_cdr(image_msg(rec.image, header(5, FRAME)), "sensor_msgs/msg/Image"))
    with pytest.raises(BagError, match=r"bag: frame 0 \(stamp 5 ns\): no /camera/camera_info"):
        list(read_bag(tmp_path / "bag"))


def test_recorded_bag_with_late_log_times_and_sparse_camera_info(tmp_path, records):
    """Live recordings log messages after their stamps, in any order; CameraInfo may be sent once."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from perspectivenet_core.data.bag import _frame_messages
    from perspectivenet_core.data.bag_messages import header

    from perspectivenet_core.geometry import perspective_points

    for rec in records:  # one camera: CameraInfo is only sent with the first frame
        rec.K = records[0].K
        for o in rec.objects:
            o.points = perspective_points(o.box3d, rec.K, rec.pitch, rec.roll)
    ts = open_typestore()
    with Writer(tmp_path / "rec", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for i, rec in enumerate(records):
            stamp = _stamp(i)
            msgs = _frame_messages(rec, header(stamp, FRAME), "rgb8", None)
            delays = {TOPIC_IMAGE: 30, TOPIC_IMU: 5, TOPIC_MARKERS: 80, TOPIC_INFO: 90}  # ms after the stamp
            for topic, msgtype, msg in sorted(msgs, key=lambda m: delays[m[0]]):
                if topic == TOPIC_INFO and i > 0:
                    continue
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
                w.write(conns[topic], stamp + delays[topic] * 1_000_000, ts.serialize_cdr(msg, msgtype))
    assert_frames_match(records, list(read_bag(tmp_path / "rec")))
