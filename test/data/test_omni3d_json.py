"""Omni3D-style JSON: round trip of our files, Omni3D's own files, malformed input."""
from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from perspectivenet_core.data.omni3d_json import DatasetFormatError, DatasetWarning, read_dataset, write_dataset
from perspectivenet_core.geometry import box3d_to_omni3d, perspective_points, rot_x

TOL = 1e-6


def assert_records_equal(a, b, *, maps=False, root=None):
    assert (a.image_id, a.width, a.height, a.stamp_ns) == (b.image_id, b.width, b.height, b.stamp_ns)
    np.testing.assert_allclose(b.K, a.K, atol=TOL)
    assert b.pitch == pytest.approx(a.pitch, abs=TOL) and b.roll == pytest.approx(a.roll, abs=TOL)
    assert len(a.objects) == len(b.objects)
    for oa, ob in zip(a.objects, b.objects):
        assert (oa.category, oa.ignore, oa.object_id) == (ob.category, ob.ignore, ob.object_id)
        for field in ("box2d", "box3d", "points"):
            np.testing.assert_allclose(getattr(ob, field), getattr(oa, field), atol=TOL, err_msg=field)
        assert ob.visibility == pytest.approx(oa.visibility, abs=TOL)
        assert ob.truncation == pytest.approx(oa.truncation, abs=TOL)
    if maps:
        np.testing.assert_array_equal(b.depth, a.depth)
        np.testing.assert_array_equal(b.instance_mask, a.instance_mask)


def test_round_trip_preserves_every_field(tmp_path, make_record):
    records = [make_record(1, 3, maps=True), make_record(2, 0, maps=True), make_record(3, 6)]
    json_path = write_dataset(tmp_path, records, name="rt")
    assert json_path == tmp_path / "rt.json"
    back = read_dataset(json_path, load_maps=True)
    assert [r.image_id for r in back] == [1, 2, 3]
    for a, b in zip(records, back):
        assert_records_equal(a, b, maps=a.depth is not None)
        assert b.image is None  # pixels stay on disk until asked for
        np.testing.assert_array_equal(b.load_image(tmp_path), a.image)  # PNG: byte-equal pixels
    assert back[2].depth is None and back[2].instance_mask is None


def test_written_fields_follow_omni3d(tmp_path, make_record):
    rec = make_record(4, 2)
    data = json.loads(write_dataset(tmp_path, [rec]).read_text())
    assert set(data) == {"info", "images", "categories", "annotations"}
    assert data["categories"][0]["id"] == 0 and len(data["categories"]) == 30
    ann = data["annotations"][0]
    for key in ("id", "image_id", "category_id", "category_name", "valid3D", "bbox2D_tight", "bbox2D_proj",
                "bbox2D_trunc", "bbox3D_cam", "center_cam", "dimensions", "R_cam", "behind_camera",
                "visibility", "truncation", "segmentation_pts", "lidar_pts", "depth"):
        assert key in ann, key
    box = rec.objects[0].box3d
    assert ann["dimensions"] == pytest.approx([box[5], box[4], box[3]])
    # bbox2D_proj is the extent of the projected bbox3D_cam corners
    K = np.array(data["images"][0]["K"])
    uv = np.array(ann["bbox3D_cam"]) @ K.T
    uv = uv[:, :2] / uv[:, 2:]
    assert ann["bbox2D_proj"] == pytest.approx([*uv.min(0), *uv.max(0)])
    trunc = np.array(ann["bbox2D_trunc"])
    assert trunc.min() >= -0.5 and trunc[2] <= rec.width - 0.5 and trunc[3] <= rec.height - 0.5


def _omni3d_file(tmp_path, rec, extra_anns=()):
    """An Omni3D-like JSON written by hand: only Omni3D's fields and category names."""
    names = {"bed": "bed", "bookshelf": "bookcase", "night_stand": "night stand", "garbage_bin": "bin"}
    categories = [{"id": i, "name": n, "supercategory": ""}
                  for i, n in enumerate(["bed", "bookcase", "night stand", "bin", "door"])]
    cat_id = {c["name"]: c["id"] for c in categories}
    boxes = np.stack([o.box3d for o in rec.objects])
    center, dims, R, corners = box3d_to_omni3d(boxes, rec.pitch, rec.roll)
    anns = []
    for i, o in enumerate(rec.objects):
        anns.append({
            "id": 10 + i, "image_id": 7, "category_id": cat_id[names[o.category]],
            "category_name": names[o.category], "valid3D": True, "bbox2D_tight": o.box2d.tolist(),
            "bbox2D_proj": [-1, -1, -1, -1], "bbox2D_trunc": [-1, -1, -1, -1],
            "bbox3D_cam": corners[i].tolist(), "center_cam": center[i].tolist(), "dimensions": dims[i].tolist(),
            "R_cam": R[i].tolist(), "behind_camera": False, "visibility": -1, "truncation": -1,
            "segmentation_pts": -1, "lidar_pts": -1, "depth_error": -1,
        })
    data = {
        "info": {"id": 1, "source": 0, "name": "SUNRGBD", "split": "test", "version": "0.1", "url": ""},
        "images": [{"id": 7, "dataset_id": 1, "width": rec.width, "height": rec.height,
                    "file_path": "SUNRGBD/kv1/x.jpg", "K": rec.K.tolist(), "src_90_rotate": 0, "src_flagged": False}],
        "categories": categories, "annotations": anns + list(extra_anns),
    }
    path = tmp_path / "Omni3D_SUNRGBD_test.json"
    path.write_text(json.dumps(data))
    return path, data


def _omni3d_record(make_record):
    rec = make_record(5, 4)
    for o, name in zip(rec.objects, ["bed", "bookshelf", "night_stand", "garbage_bin"]):
        o.category = name
    return rec


def test_reads_omni3d_file_without_our_extras(tmp_path, make_record):
    rec = _omni3d_record(make_record)
    door = {"id": 99, "image_id": 7, "category_id": 4, "category_name": "door", "valid3D": True,
            "bbox2D_tight": [1, 2, 3, 4], "center_cam": [0, 0, 4], "dimensions": [1, 2, 0.1],
            "R_cam": np.eye(3).tolist()}
    path, _ = _omni3d_file(tmp_path, rec, [door])
    with pytest.warns(DatasetWarning, match=r"unknown categories: 'door' ×1"):
        (back,) = read_dataset(path)
    assert back.file_name == "SUNRGBD/kv1/x.jpg"
    assert back.pitch == pytest.approx(rec.pitch, abs=TOL) and back.roll == pytest.approx(rec.roll, abs=TOL)
    assert [o.category for o in back.objects] == ["bed", "bookshelf", "night_stand", "garbage_bin"]
    for oa, ob in zip(rec.objects, back.objects):
        np.testing.assert_allclose(ob.box3d, oa.box3d, atol=TOL)
        np.testing.assert_allclose(ob.points, perspective_points(oa.box3d, rec.K, rec.pitch, rec.roll), atol=TOL)
        np.testing.assert_allclose(ob.box2d, oa.box2d, atol=TOL)
        assert (ob.visibility, ob.truncation, ob.ignore) == (1.0, 0.0, False)


def test_misaligned_invalid_and_behind_objects_are_ignored(tmp_path, make_record):
    rec = _omni3d_record(make_record)
    path, data = _omni3d_file(tmp_path, rec)
    anns = data["annotations"]
    tilt = rot_x(np.array(math.radians(10)))
    anns[1]["R_cam"] = (np.array(anns[1]["R_cam"]) @ tilt).tolist()  # 10° off gravity
    anns[2]["valid3D"] = False
    anns[2]["center_cam"] = -1  # junk allowed when valid3D is false
    anns[3]["behind_camera"] = True
    path.write_text(json.dumps(data))
    with pytest.warns(DatasetWarning, match=r"1 objects not gravity-aligned .*image 7 annotation 11"):
        (back,) = read_dataset(path)
    assert [o.ignore for o in back.objects] == [False, True, True, True]
    assert back.pitch == pytest.approx(rec.pitch, abs=TOL)  # gravity from the first object


def test_image_without_objects_gets_zero_pitch_roll_and_a_warning(tmp_path, make_record):
    rec = _omni3d_record(make_record)
    path, data = _omni3d_file(tmp_path, rec)
    data["annotations"] = []
    path.write_text(json.dumps(data))
    with pytest.warns(DatasetWarning, match=r"1 images without pitch/roll"):
        (back,) = read_dataset(path)
    assert (back.pitch, back.roll, back.objects) == (0.0, 0.0, [])


@pytest.mark.parametrize("mutate, pattern", [
    (lambda d: d["annotations"][1].pop("R_cam"), r"annotation 11 \(image 7\): field 'R_cam' is missing"),
    (lambda d: d["annotations"][0]["center_cam"].__setitem__(1, float("nan")),
     r"annotation 10 \(image 7\): field 'center_cam' contains NaN"),
    (lambda d: d["annotations"][2].__setitem__("dimensions", [1, 2]),
     r"annotation 12 \(image 7\): field 'dimensions' must have shape \(3,\); got \(2,\)"),
    (lambda d: d["images"][0].__setitem__("K", [[1, 0], [0, 1]]), r"image 7: field 'K' must have shape"),
    (lambda d: d["images"][0].__setitem__("K", [[0, 0, 1], [0, 1, 1], [0, 0, 1]]),
     r"image 7: field 'K' is not a camera"),
    (lambda d: d["annotations"][3]["dimensions"].__setitem__(0, -0.2),
     r"annotation 13 \(image 7\): field 'dimensions' must be positive"),
    (lambda d: d["annotations"][0].__setitem__("valid3D", "yes"),
     r"annotation 10 \(image 7\): field 'valid3D' must be"),
    (lambda d: d["images"][0].pop("width"), r"image 7: field 'width' is missing"),
    (lambda d: d["annotations"][0].__setitem__("image_id", 8), r"annotation 10: field 'image_id' = 8 names no image"),
    (lambda d: d.pop("images"), r"top level: field 'images' is missing"),
])
def test_malformed_file_names_file_record_and_field(tmp_path, make_record, mutate, pattern):
    path, data = _omni3d_file(tmp_path, _omni3d_record(make_record))
    mutate(data)
    path.write_text(json.dumps(data))
    with pytest.raises(DatasetFormatError, match=pattern) as info:
        read_dataset(path)
    assert str(path) in str(info.value)


def test_unreadable_files(tmp_path):
    with pytest.raises(DatasetFormatError, match="no such file"):
        read_dataset(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(DatasetFormatError, match=r"bad.json: not valid JSON"):
        read_dataset(bad)


def test_writer_rejects_bad_records(tmp_path, make_record):
    rec = make_record(6, 2)
    rec.objects[1].box3d = np.full(7, np.nan)
    with pytest.raises(ValueError, match=r"image 6, object 1: box3d must be finite"):
        write_dataset(tmp_path, [rec])
    rec = make_record(6, 1)
    rec.image = rec.image[:, :10]
    with pytest.raises(ValueError, match=r"image 6: image must be uint8 \(48, 64, 3\)"):
        write_dataset(tmp_path, [rec])


def test_fresh_object_ids_and_jpeg_and_depth_png(tmp_path, make_record):
    recs = [make_record(8, 2, maps=True), make_record(9, 2)]
    for o in recs[0].objects:
        o.object_id = -1
    path = write_dataset(tmp_path, recs, image_ext=".jpg", depth_format="png")
    back = read_dataset(path, load_maps=True)
    ids = [o.object_id for r in back for o in r.objects]
    assert len(set(ids)) == 4 and min(ids) >= 0
    img = back[0].load_image(tmp_path)
    assert img.shape == (48, 64, 3) and cv2.imread(str(tmp_path / back[0].file_name)) is not None
    np.testing.assert_allclose(back[0].depth, recs[0].depth, atol=0.5e-3 + 1e-7)  # millimetre PNG
