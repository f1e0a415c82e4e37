"""The marker helpers the node, the replay and the bag reader share."""
import numpy as np

from perspectivenet_core.data.markers import (NS_BOXES, box_from_cube, count_detections, cube_arrays,
                                              detection_markers)
from perspectivenet_core.data.bag_messages import header, marker_array_msg


def test_cube_arrays_and_count_detections_on_a_real_marker_array():
    boxes = np.array([[0.2, 0.1, 3.0, 0.8, 0.9, 0.5, 0.3], [-0.5, 0.2, 4.0, 1.2, 0.7, 0.6, -1.0]])
    specs = detection_markers(boxes, 0.2, 0.05, ["chair", "table"], np.array([0.9, 0.8]))
    msg = marker_array_msg(specs, header(1_000, "camera_optical_frame"))  # a rosbags message
    assert count_detections(msg) == 2 and len(msg.markers) > 2  # edges, points, labels are not counted
    cubes = [m for m in msg.markers if m.ns == NS_BOXES]
    for box, cube in zip(boxes, cubes):
        position, orientation, scale = cube_arrays(cube)
        assert position.dtype == orientation.dtype == scale.dtype == np.float64 and orientation.shape == (4,)
        back, pitch, roll = box_from_cube(position, orientation, scale)
        np.testing.assert_allclose(back, box, atol=1e-6)
        np.testing.assert_allclose((pitch, roll), (0.2, 0.05), atol=1e-6)
