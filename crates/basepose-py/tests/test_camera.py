import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, paper_pose, project_numpy


def test_sensor_defaults_and_paper():
    s = bp.Sensor(768, 494, 0.0085, 0.0098)
    assert (s.cx, s.cy) == (383.5, 246.5)
    p = bp.Sensor.paper()
    assert (p.width, p.height, p.dx, p.dy, p.cx, p.cy) == (768, 494, 0.0085, 0.0098, 384.0, 247.0)
    K = p.K(17.5, 0.99)
    assert K.shape == (3, 3)
    np.testing.assert_allclose(K, [[0.99 * 17.5 / 0.0085, 0, 384], [0, 17.5 / 0.0098, 247], [0, 0, 1]])


def test_k_round_trip():
    s = bp.Sensor.paper()
    f, S, s2 = bp.intrinsics_from_K(s.K(17.5, 1.03), s)
    assert f == pytest.approx(17.5, rel=1e-12)
    assert S == pytest.approx(1.03, rel=1e-12)
    assert (s2.cx, s2.cy) == (s.cx, s.cy)
    with pytest.raises(bp.BaseposeError, match="skew"):
        bp.intrinsics_from_K([[2000, 1, 384], [0, 1800, 247], [0, 0, 1]], s)


@pytest.mark.parametrize("args, name", [
    ((768, 494, 0.0, 0.0098), "dx"),
    ((768, 494, 0.0085, -1.0), "dy"),
    ((0, 494, 0.0085, 0.0098), "width"),
    ((768, -3, 0.0085, 0.0098), "height"),
    ((768, 494, float("nan"), 0.0098), "dx"),
])
def test_sensor_rejects_bad_pitch_and_size(args, name):
    with pytest.raises(bp.BaseposeError, match=name):
        bp.Sensor(*args)


def test_projection_matches_numpy():
    s = bp.Sensor.paper()
    for angle, centre in [(150.0, (0, -18, 33.6)), (140.0, (0, -19.3, 24.2))]:
        H = paper_pose(angle, centre)
        got = bp.project_points(BOLT_CM, s, 17.5, 0.98, H)
        want = project_numpy(BOLT_CM, H, 17.5, 0.98, s.dx, s.dy, s.cx, s.cy)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10)


def test_projection_accepts_float32_fortran_and_lists():
    s = bp.Sensor.paper()
    H = paper_pose(150.0, (0, -18, 33.6))
    want = bp.project_points(BOLT_CM, s, 17.5, 1.0, H)
    for pts in (BOLT_CM.astype(np.float32), np.asfortranarray(BOLT_CM), BOLT_CM.tolist(), np.repeat(BOLT_CM, 2, axis=1)[:, ::2]):
        got = bp.project_points(pts, s, 17.5, 1.0, H)
        np.testing.assert_allclose(got, want, atol=1e-4)


def test_projection_errors_name_the_argument():
    s = bp.Sensor.paper()
    H = paper_pose(150.0, (0, -18, 33.6))
    with pytest.raises(bp.BaseposeError, match="object_points.*shape"):
        bp.project_points(BOLT_CM[:, :2], s, 17.5, 1.0, H)
    with pytest.raises(bp.BaseposeError, match="pose"):
        bp.project_points(BOLT_CM, s, 17.5, 1.0, np.eye(3))
    bad = H.copy()
    bad[:3, :3] *= 2.0
    with pytest.raises(bp.BaseposeError, match="rigid"):
        bp.project_points(BOLT_CM, s, 17.5, 1.0, bad)
    with pytest.raises(bp.BaseposeError, match="focal_mm"):
        bp.project_points(BOLT_CM, s, -1.0, 1.0, H)
    with pytest.raises(bp.DegenerateError, match="behind the camera"):
        bp.project_points(BOLT_CM + [0, 0, 100], s, 17.5, 1.0, H)
    with pytest.raises(TypeError):
        bp.project_points("not an array", s, 17.5, 1.0, H)
