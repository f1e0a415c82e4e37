"""vision_msgs, as the node will publish it: the released Jazzy interface (4.1.1), over a real rclpy graph.

On the venv route `make venv` builds it from interfaces/vision_msgs (tools/build_vision_msgs.py); a ROS 2 Jazzy
install has ros-jazzy-vision-msgs. Either way a subscriber built against the released package must see the same
types: the RIHS01 type hashes that rclpy announces (and that rosidl wrote beside the interface) are the released
ones, and a Detection3DArray with every field set survives DDS, rclpy's CDR serialisation and rosbags' reading.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from geometry_msgs.msg import Point, Pose, PoseWithCovariance, Quaternion, Vector3
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

from perspectivenet_ros.testing import wait_for

try:
    import vision_msgs
    from vision_msgs import msg as vm
except ImportError as error:
    if (Path(sys.prefix) / "vision_msgs" / ".build-stamp").is_file():
        raise  # tools/build_vision_msgs.py installed it into this venv: a broken install fails, never skips
    pytest.skip(f"vision_msgs is not importable ({error}): `make venv` builds it into the venv "
                "(tools/build_vision_msgs.py); on ROS 2 Jazzy install ros-jazzy-vision-msgs", allow_module_level=True)

#: RIHS01 hashes of vision_msgs 4.1.1 (the Jazzy release): rosidl_generator_type_description 4.6.6 (Jazzy's) on
#: upstream's own 4.1.1 .msg files, which is what ros-jazzy-vision-msgs 4.1.1 announces.
RELEASED_HASHES = {
    "BoundingBox2D": "RIHS01_008eacbb0cf8f26e83795547bed013eec3675485ef386ec056d80eaaf1c1ce2f",
    "BoundingBox2DArray": "RIHS01_2464e82838009386d371b523211c21c91d74d313fcdd6788223c531d621cf691",
    "BoundingBox3D": "RIHS01_bbb73a65c163d7f9bb29009c7bde9f7faa576bd2d23299c4511d19230dab4698",
    "BoundingBox3DArray": "RIHS01_a81938db9576b10c2eecd7c5a5da3eac496efd00221b25ed051dfbc81fb56da6",
    "Classification": "RIHS01_f74db28d0eaef3afb78f48bf2161cd709a1383a0309d3454383b25be11345143",
    "Detection2D": "RIHS01_0d12b69df5c593b3455b7346fac8205437a7d4bcb09b9e0e0b2dde787ded38ea",
    "Detection2DArray": "RIHS01_214274120007f4a683866481336b70310268cfa107aebe9d594a6acf75bda968",
    "Detection3D": "RIHS01_ddd703be132ab0b69d33121f1bb034132bfbb3b0ac5f9fb1516005ba1c8a265b",
    "Detection3DArray": "RIHS01_793f5eab9595ac1c0da07873cc859db42eae51f0ee76056db8562515d830e018",
    "LabelInfo": "RIHS01_3d37df4015cdf660cc851c51897f2acd957e1ca6205ba0a99aebffb9406b0783",
    "ObjectHypothesis": "RIHS01_51da43cec11c01957a64d1e05a24acd18aae7745ec30b74348ad5f6d634f7f90",
    "ObjectHypothesisWithPose": "RIHS01_41c12344c0396c48b81df12467c192d99b2a0eb1463c5c37194e4223251c80bc",
    "Point2D": "RIHS01_eab0e83f44ab4de92ceaf76dd7d0e7638f2bdd1d16ffbe16c7a136c48e407247",
    "Pose2D": "RIHS01_b0b5d1d7b4c20dd4fcde3ed1d4b289a919290572007d67a97043814db25d3648",
    "VisionClass": "RIHS01_1e4a11f0fed50b5623cb8ff26ca0e37952a48a9c074d16f804b44e9164c2037a",
    "VisionInfo": "RIHS01_95d3116a17484ad91c9a2686e1d54890bbfc3ff6c6a2de137738c4950d45d284",
}


def _share_msg_dir() -> Path | None:
    """``PREFIX/share/vision_msgs/msg`` of the imported package (PREFIX/lib/pythonX.Y/site-packages/vision_msgs)."""
    folder = Path(vision_msgs.__file__).resolve().parents[4] / "share" / "vision_msgs" / "msg"
    return folder if folder.is_dir() else None


def _header(sec: int, nanosec: int, frame_id: str) -> Header:
    hdr = Header(frame_id=frame_id)
    hdr.stamp.sec, hdr.stamp.nanosec = sec, nanosec
    return hdr


def _pose(k: float) -> Pose:
    return Pose(position=Point(x=0.5 + k, y=-1.25 - k, z=3.0 + 2 * k),
                orientation=Quaternion(x=0.125 * k, y=-0.25, z=0.5, w=0.8125))


def _hypothesis(class_id: str, score: float, k: float) -> vm.ObjectHypothesisWithPose:
    covariance = [0.01 * (i + 1) + k for i in range(36)]
    return vm.ObjectHypothesisWithPose(hypothesis=vm.ObjectHypothesis(class_id=class_id, score=score),
                                       pose=PoseWithCovariance(pose=_pose(k + 0.5), covariance=covariance))


def detection3d_array() -> vm.Detection3DArray:
    """Every field of Detection3DArray set, to values that differ from their defaults and from each other."""
    detections = []
    for k, (names, id_) in enumerate([(("chair", "sofa"), "track-7"), (("table",), "ünïcode-id")]):
        results = [_hypothesis(name, 0.9 - 0.25 * j - 0.125 * k, float(k + j)) for j, name in enumerate(names)]
        bbox = vm.BoundingBox3D(center=_pose(float(k)), size=Vector3(x=0.75 + k, y=1.5, z=0.4 + 0.1 * k))
        detections.append(vm.Detection3D(header=_header(1_700_000_000 + k, 123_456_789, f"cam_{k}"),
                                         results=results, bbox=bbox, id=id_))
    return vm.Detection3DArray(header=_header(1_700_000_000, 123_456_789, "camera_optical_frame"),
                               detections=detections)


def detection2d_array() -> vm.Detection2DArray:
    bbox = vm.BoundingBox2D(center=vm.Pose2D(position=vm.Point2D(x=320.5, y=240.25), theta=0.125),
                            size_x=64.0, size_y=32.5)
    detection = vm.Detection2D(header=_header(5, 6, "cam"), results=[_hypothesis("tv", 0.5, 1.0)], bbox=bbox,
                               id="2d-1")
    return vm.Detection2DArray(header=_header(5, 6, "cam"), detections=[detection])


def label_info() -> vm.LabelInfo:
    classes = [vm.VisionClass(class_id=k, class_name=name) for k, name in enumerate(["bed", "chair", "table"])]
    unlabeled = vm.VisionClass(class_id=65535, class_name="unlabeled")
    return vm.LabelInfo(header=_header(7, 8, "cam"), class_map=[*classes, unlabeled], threshold=0.25)


def test_rclpy_announces_the_released_type_hashes(graph):
    """The hash each publisher announces on the graph: what a subscriber of the released package compares."""
    types = {name: getattr(vm, name) for name in RELEASED_HASHES}
    for name, msg_type in types.items():
        graph.publisher(msg_type, f"vision_msgs_hash/{name}")

    def announced() -> dict[str, str] | None:
        hashes = {}
        for name in types:
            infos = graph.io.get_publishers_info_by_topic(f"/vision_msgs_hash/{name}")
            if not infos:
                return None
            hashes[name] = str(infos[0].topic_type_hash)
        return hashes

    assert wait_for(announced, what="the publishers on the graph") == RELEASED_HASHES


def test_the_type_description_files_carry_the_released_hashes():
    """In rosidl's PREFIX/share/vision_msgs/msg/<Type>.json: the type's hash, and those of the types it nests."""
    folder = _share_msg_dir()
    if folder is None:
        pytest.skip(f"no share/vision_msgs/msg beside {vision_msgs.__file__}")
    for name, expected in RELEASED_HASHES.items():
        hashes = {h["type_name"]: h["hash_string"]
                  for h in json.loads((folder / f"{name}.json").read_text())["type_hashes"]}
        assert hashes[f"vision_msgs/msg/{name}"] == expected, name
        nested = {n.rsplit("/", 1)[1]: h for n, h in hashes.items() if n.startswith("vision_msgs/msg/")}
        assert nested == {n: RELEASED_HASHES[n] for n in nested}, name


def test_a_full_detection3d_array_crosses_dds_unchanged(graph):
    sent = detection3d_array()
    received = graph.subscribe(vm.Detection3DArray, "vision_msgs_roundtrip/detections_3d")
    publisher = graph.publisher(vm.Detection3DArray, "vision_msgs_roundtrip/detections_3d")
    wait_for(lambda: publisher.get_subscription_count() > 0, what="the subscription")
    publisher.publish(sent)
    (msg,) = wait_for(lambda: received.messages, what="the Detection3DArray")
    assert msg == sent
    assert msg.detections[1].id == "ünïcode-id"
    assert list(msg.detections[0].results[1].pose.covariance) == list(sent.detections[0].results[1].pose.covariance)


@pytest.mark.parametrize("make", [detection3d_array, detection2d_array, label_info])
def test_rclpy_serialisation_round_trip(make):
    msg = make()
    data = serialize_message(msg)
    assert data[:4] == b"\x00\x01\x00\x00"  # CDR, little endian
    assert deserialize_message(data, type(msg)) == msg


def test_rosbags_reads_and_writes_the_same_cdr():
    """With the installed .msg definitions, rosbags (how bags are read here) decodes rclpy's bytes, and back."""
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores

    folder = _share_msg_dir()
    if folder is None:
        pytest.skip(f"no share/vision_msgs/msg beside {vision_msgs.__file__}")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in RELEASED_HASHES:
        types.update(get_types_from_msg((folder / f"{name}.msg").read_text(), f"vision_msgs/msg/{name}"))
    typestore.register(types)

    sent = detection3d_array()
    read = typestore.deserialize_cdr(serialize_message(sent), "vision_msgs/msg/Detection3DArray")
    assert read.header.frame_id == "camera_optical_frame" and len(read.detections) == 2
    first = read.detections[0]
    assert (first.id, first.results[1].hypothesis.class_id, first.bbox.size.x) == ("track-7", "sofa", 0.75)
    assert list(first.results[1].pose.covariance) == list(sent.detections[0].results[1].pose.covariance)
    assert deserialize_message(bytes(typestore.serialize_cdr(read, "vision_msgs/msg/Detection3DArray")),
                               vm.Detection3DArray) == sent
