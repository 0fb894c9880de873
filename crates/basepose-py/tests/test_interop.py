"""Interop with OpenCV (rvec/tvec are camera_from_ref) and ROS-style poses, checked with
OpenCV itself: its projectPoints must give our pixels, distortion included."""

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, paper_pose

cv2 = pytest.importorskip("cv2")


def test_rvec_tvec_round_trip_and_direction():
    H = paper_pose(150.0, (0.0, -18.0, 33.6))
    rvec, tvec = bp.rvec_tvec_from_ref_from_camera(H)
    R_cv, _ = cv2.Rodrigues(rvec)
    np.testing.assert_allclose(R_cv, H[:3, :3].T, atol=1e-12)
    np.testing.assert_allclose(tvec, -H[:3, :3].T @ H[:3, 3], atol=1e-12)
    np.testing.assert_allclose(bp.ref_from_camera_from_rvec_tvec(rvec, tvec), H, atol=1e-12)


@pytest.mark.parametrize("dist", [None, [-0.25, 0.08, 1e-3, -2e-3, 0.01]])
def test_projection_agrees_with_opencv(dist):
    s = bp.Sensor.paper()
    H = paper_pose(144.0, (0.0, -20.6, 30.4))
    px = bp.project_points(BOLT_CM, s, 17.5, 0.97, H, distortion=dist)
    rvec, tvec = bp.rvec_tvec_from_ref_from_camera(H)
    d = np.zeros(5) if dist is None else np.array(dist)
    cv_px, _ = cv2.projectPoints(BOLT_CM, rvec, tvec, s.K(17.5, 0.97), d)
    np.testing.assert_allclose(px, cv_px.reshape(-1, 2), atol=1e-9)


def test_ros_pose_round_trip():
    H = paper_pose(150.0, (0.0, -18.0, 33.6))
    p, q = bp.position_quat_xyzw_from_pose(H)
    assert q[3] >= 0
    np.testing.assert_allclose(bp.pose_from_position_quat_xyzw(p, q), H, atol=1e-12)
    with pytest.raises(bp.BaseposeError, match="quat_xyzw"):
        bp.pose_from_position_quat_xyzw(p, [0, 0, 0, 0])
    with pytest.raises(bp.BaseposeError, match="rvec"):
        bp.ref_from_camera_from_rvec_tvec([np.nan, 0, 0], [0, 0, 0])
