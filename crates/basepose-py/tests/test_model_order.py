"""detect_hexagon in model order: with object_points and sensor the vertices come back in
the order of the model (the Locator's match), so detect -> estimate works on any view,
here one rolled by 180° about the optical axis. Known intrinsics are respected: an
estimate with f and S fixed is never flagged poorly determined."""

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, paper_pose, rot_z


def rolled_view(roll_deg):
    H = paper_pose(150.0, (0, -18, 33.6))
    H[:3, :3] = H[:3, :3] @ rot_z(np.radians(roll_deg))  # roll about the camera's optical axis
    return H


@pytest.mark.parametrize("roll_deg", [0.0, 180.0])
def test_detect_in_model_order_then_estimate(roll_deg):
    s = bp.Sensor.paper()
    H = rolled_view(roll_deg)
    img = bp.render_target(BOLT_CM, s, 17.5, 1.0, H, supersample=0, noise_sigma=2.0, seed=2)
    truth = bp.project_points(BOLT_CM, s, 17.5, 1.0, H)
    v = bp.detect_hexagon(img, object_points=BOLT_CM, sensor=s)
    assert v.shape == (6, 2)
    # Each row is the pixel of the same row of the model.
    assert np.max(np.linalg.norm(v - truth, axis=1)) < 0.1
    est = bp.estimate_camera(BOLT_CM, v, s, focal_mm=17.5, scale=1.0)
    assert np.linalg.norm(est.translation - H[:3, 3]) < 0.05  # cm
    # With known intrinsics in the match too, the same order; the report still comes.
    v2, rep = bp.detect_hexagon(img, object_points=BOLT_CM, sensor=s, focal_mm=17.5, scale=1.0, return_report=True)
    np.testing.assert_allclose(v2, v)
    assert rep["hexagons"] == 1


def test_the_detector_order_alone_is_not_the_model_order_on_the_rolled_view():
    s = bp.Sensor.paper()
    H = rolled_view(180.0)
    img = bp.render_target(BOLT_CM, s, 17.5, 1.0, H, supersample=0, noise_sigma=2.0, seed=2)
    truth = bp.project_points(BOLT_CM, s, 17.5, 1.0, H)
    raw = bp.detect_hexagon(img)  # topmost corner first
    assert np.max(np.linalg.norm(raw - truth, axis=1)) > 10.0


def test_model_order_arguments_go_together():
    s = bp.Sensor.paper()
    img = bp.render_target(BOLT_CM, s, 17.5, 1.0, rolled_view(0.0), supersample=0)
    with pytest.raises(bp.InvalidInputError, match="sensor"):
        bp.detect_hexagon(img, object_points=BOLT_CM)
    with pytest.raises(bp.InvalidInputError, match="object_points"):
        bp.detect_hexagon(img, sensor=s)
    with pytest.raises(bp.InvalidInputError, match="object_points"):
        bp.detect_hexagon(img, object_points=BOLT_CM[:5], sensor=s)


def test_known_intrinsics_are_not_poorly_determined(paper_scene):
    pts, px, _ = paper_scene
    s = bp.Sensor.paper()
    noisy = px + np.random.default_rng(0).uniform(-0.43, 0.43, px.shape)
    fixed = bp.estimate_camera(pts, noisy, s, focal_mm=17.5, scale=1.0)
    assert fixed.poorly_determined is False
    free = bp.estimate_camera(pts, noisy, s)
    assert free.poorly_determined is True  # the paper's view does not determine f and S
