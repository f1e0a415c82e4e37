"""The shipped views (rviz/detector.rviz, foxglove/detector_layout.json) name what the node publishes.

Every topic the two files name must be a topic of the live node (started here with the tiny test model),
with the message type the display reads and, for RViz, a QoS the node's publisher satisfies; both look
from the camera's optical frame and both are installed by setup.py. The vision_msgs topics
(``~/detections``, ``~/detections_2d``, ``~/label_info``) may be missing only while the node publishes
no vision_msgs at all: then their check is an expected failure, not a pass.
"""
from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import pytest
import yaml

from perspectivenet_core.data.markers import NS_BOXES, NS_EDGES, NS_LABELS, NS_POINTS
from perspectivenet_ros.testing import wait_for

REPO = Path(__file__).resolve().parents[2]
RVIZ = REPO / "rviz" / "detector.rviz"
LAYOUT = REPO / "foxglove" / "detector_layout.json"
PACKAGE = "perspectivenet_ros"
#: The frame_id cameras publish in, and so the frame of the node's markers (docs/ros.md#viewing).
OPTICAL_FRAME = "camera_optical_frame"
NODE = "/perspectivenet"
#: The node's vision_msgs outputs: absent from the live node only while it publishes no vision_msgs at all.
VISION_TOPICS = {f"{NODE}/detections": "vision_msgs/msg/Detection3DArray",
                 f"{NODE}/detections_2d": "vision_msgs/msg/Detection2DArray",
                 f"{NODE}/label_info": "vision_msgs/msg/LabelInfo"}
#: The message type each RViz display and each Foxglove panel reads (None: any).
RVIZ_TYPES = {"rviz_default_plugins/MarkerArray": "visualization_msgs/msg/MarkerArray",
              "rviz_default_plugins/Image": "sensor_msgs/msg/Image"}
IMAGE = "sensor_msgs/msg/Image"


def _rviz() -> dict:
    return yaml.safe_load(RVIZ.read_text())


def _layout() -> dict:
    return json.loads(LAYOUT.read_text())


def _rviz_displays(displays: list[dict] | None) -> list[dict]:
    """Every display, those inside ``rviz_common/Group`` displays too."""
    found = []
    for display in displays or []:
        found.append(display)
        found += _rviz_displays(display.get("Displays"))
    return found


def _rviz_topics(config: dict) -> dict[str, dict]:
    """``{topic: {"type": ..., "qos": {...}}}`` for every ``Topic`` anywhere in the config (displays and tools)."""
    topics: dict[str, dict] = {}

    def walk(node, owner: dict | None) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                if key == "Topic":
                    topic = value.get("Value") if isinstance(value, dict) else value
                    qos = {k: v for k, v in value.items() if k != "Value"} if isinstance(value, dict) else {}
                    topics[topic] = {"type": RVIZ_TYPES.get((owner or {}).get("Class")), "qos": qos}
                else:
                    walk(value, node if "Class" in node else owner)
        elif isinstance(node, list):
            for item in node:
                walk(item, owner)

    walk(config, None)
    return topics


def _panel_ids(tree) -> list[str]:
    """The panel ids of a react-mosaic layout tree (a string, or a split with ``first`` and ``second``)."""
    if isinstance(tree, str):
        return [tree]
    return _panel_ids(tree["first"]) + _panel_ids(tree["second"])


def _layout_topics(layout: dict) -> dict[str, str | None]:
    """``{topic: message type the panel reads}`` for each panel of the layout (3D, Image, RawMessages)."""
    topics: dict[str, str | None] = {}
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        assert kind in {"3D", "Image", "RawMessages"}, f"{panel_id}: a panel this test does not read"
        for topic in config.get("topics", {}):
            topics[topic] = None  # a 3D panel shows many types
        image = config.get("imageMode", {})
        if image.get("imageTopic"):
            topics[image["imageTopic"]] = IMAGE
        if image.get("calibrationTopic"):
            topics[image["calibrationTopic"]] = None
        for annotation in image.get("annotations", []):
            topics[annotation["topic"]] = None
        if kind == "RawMessages":
            path = config["topicPath"]  # a message path: the topic, then .field / [index] / {filter}
            topic = path.split(".")[0].split("[")[0].split("{")[0]
            topics[topic] = VISION_TOPICS.get(topic)
    return topics


def _named_topics() -> dict[str, str | None]:
    named = {topic: info["type"] for topic, info in _rviz_topics(_rviz()).items()}
    for topic, kind in _layout_topics(_layout()).items():
        named[topic] = named.get(topic) or kind
    return named


@pytest.fixture
def detector(graph, predictor):
    """A live DetectorNode with no namespace (its outputs: /perspectivenet/...), its publishers announced."""
    node = graph.detector(predictor)
    assert node.get_fully_qualified_name() == NODE
    wait_for(lambda: f"{NODE}/markers" in _published(node), what=f"{NODE}/markers among the node's publishers")
    return node


def _published(node) -> dict[str, list[str]]:
    """``{topic: [types]}`` of the node's publishers, as the ROS graph lists them."""
    return dict(node.get_publisher_names_and_types_by_node(node.get_name(), node.get_namespace()))


def test_the_rviz_config_opens_on_the_optical_frame_with_the_four_displays():
    config = _rviz()
    assert {"Panels", "Visualization Manager"} <= set(config)
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == OPTICAL_FRAME
    displays = {d["Class"]: d for d in _rviz_displays(manager["Displays"])}
    assert {"rviz_default_plugins/MarkerArray", "rviz_default_plugins/Image", "rviz_default_plugins/TF",
            "rviz_default_plugins/Grid"} <= set(displays)
    assert all(d["Enabled"] for d in displays.values())
    markers = displays["rviz_default_plugins/MarkerArray"]
    assert markers["Topic"] == {"Value": f"{NODE}/markers", "Reliability Policy": "Reliable",
                                "Durability Policy": "Volatile", "History Policy": "Keep Last", "Depth": 5}
    assert set(markers["Namespaces"]) == {NS_BOXES, NS_EDGES, NS_LABELS, NS_POINTS}  # the node's marker namespaces
    assert all(markers["Namespaces"].values())
    assert displays["rviz_default_plugins/Image"]["Topic"]["Value"] == f"{NODE}/overlay"
    assert {"Reliability Policy", "Durability Policy", "History Policy", "Depth"} <= \
        set(displays["rviz_default_plugins/Image"]["Topic"])

    # The Orbit view sits on the optical axis looking along +z, the image's up (-y) up and its right (+x) right:
    # rviz_default_plugins' OrbitViewController puts the eye at focal + distance * (cos yaw cos pitch,
    # sin yaw cos pitch, sin pitch) and keeps the fixed frame's z as the yaw axis.
    view = manager["Views"]["Current"]
    assert view["Class"] == "rviz_default_plugins/Orbit" and view["Target Frame"] == "<Fixed Frame>"
    assert abs(view["Pitch"]) <= math.pi / 2 - 0.001 + 1e-6  # inside the controller's limit, not clamped
    yaw, pitch, distance = view["Yaw"], view["Pitch"], view["Distance"]
    focal = [view["Focal Point"][axis] for axis in "XYZ"]
    eye = [focal[0] + distance * math.cos(yaw) * math.cos(pitch),
           focal[1] + distance * math.sin(yaw) * math.cos(pitch), focal[2] + distance * math.sin(pitch)]
    look = [(f - e) / distance for f, e in zip(focal, eye)]
    assert look[2] > 0.999 and eye[2] < 0 < focal[2], (eye, look)  # behind the camera, looking forward
    # screen up: the yaw axis (z) less its part along the view direction, normalised
    up = [(a - look[2] * b) for a, b in zip([0.0, 0.0, 1.0], look)]
    norm = math.sqrt(sum(u * u for u in up))
    assert up[1] / norm < -0.999, up  # -y: the image's up


def test_the_foxglove_layout_has_the_three_panels_following_the_optical_frame():
    layout = _layout()
    assert {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"} <= set(layout)
    assert sorted(_panel_ids(layout["layout"])) == sorted(layout["configById"])  # every panel placed, once
    by_kind = {panel_id.split("!")[0]: config for panel_id, config in layout["configById"].items()}
    assert set(by_kind) == {"3D", "Image", "RawMessages"}
    three_d = by_kind["3D"]
    assert three_d["followTf"] == OPTICAL_FRAME and three_d["followMode"] == "follow-pose"
    assert three_d["topics"][f"{NODE}/markers"]["visible"] is True
    assert 90 < three_d["cameraState"]["phi"] <= 180  # below the frame's z=0 plane: behind the camera
    assert by_kind["Image"]["imageMode"]["imageTopic"] == f"{NODE}/overlay"
    assert by_kind["RawMessages"]["topicPath"] == f"{NODE}/detections"


def test_setup_py_installs_both_views():
    """setup.py's data_files install the two views (read from its syntax tree; its globs run from the checkout)."""
    tree = ast.parse((REPO / "setup.py").read_text())
    entries = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Tuple) and len(node.elts) == 2 and isinstance(node.elts[0], ast.JoinedStr):
            target = "".join(v.value if isinstance(v, ast.Constant) else "{}" for v in node.elts[0].values)
            entries[target] = [c.value for c in ast.walk(node.elts[1]) if isinstance(c, ast.Constant)]
    patterns = {target: globs for target, globs in entries.items() if target.endswith(("/rviz", "/foxglove"))}
    assert patterns == {"share/{}/rviz": ["rviz/*.rviz"], "share/{}/foxglove": ["foxglove/*.json"]}
    assert sorted(p.name for p in (REPO / "rviz").glob("*.rviz")) == ["detector.rviz"]
    assert sorted(p.name for p in (REPO / "foxglove").glob("*.json")) == ["detector_layout.json"]


def test_every_topic_the_views_name_is_one_the_node_publishes(detector):
    published = _published(detector)
    named = {topic: kind for topic, kind in _named_topics().items() if topic not in VISION_TOPICS}
    assert {f"{NODE}/markers", f"{NODE}/overlay"} <= set(named)
    missing = sorted(set(named) - set(published))
    assert not missing, f"the views name {missing}; the node publishes {sorted(published)}"
    wrong = {t: (kind, published[t]) for t, kind in named.items() if kind and kind not in published[t]}
    assert not wrong, f"topic: (type the view reads, types the node publishes): {wrong}"

    # RViz's subscriptions get the node's messages: a Reliable one needs a reliable publisher, a Transient Local
    # one a transient-local publisher.
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    for topic, info in _rviz_topics(_rviz()).items():
        if topic in VISION_TOPICS:
            continue
        for publisher in detector.get_publishers_info_by_topic(topic):
            qos = publisher.qos_profile
            if info["qos"].get("Reliability Policy") == "Reliable":
                assert qos.reliability == ReliabilityPolicy.RELIABLE, topic
            if info["qos"].get("Durability Policy") == "Transient Local":
                assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL, topic


def test_the_vision_msgs_topics_the_views_name_are_published(detector):
    published = _published(detector)
    named = {topic: kind for topic, kind in _named_topics().items() if topic in VISION_TOPICS}
    assert f"{NODE}/detections" in named  # the Raw Messages panel
    pytest.importorskip("vision_msgs", reason="without vision_msgs the node cannot publish its topics")
    types = {kind for kinds in published.values() for kind in kinds}
    if not any(kind.startswith("vision_msgs/") for kind in types):
        pytest.xfail("the node does not publish vision_msgs yet")
    missing = sorted(set(named) - set(published))
    assert not missing, f"the views name {missing}; the node publishes {sorted(published)}"
    wrong = {t: (kind, published[t]) for t, kind in named.items() if kind not in published[t]}
    assert not wrong, f"topic: (type the view reads, types the node publishes): {wrong}"
