import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, PAPER_VIEWS, paper_pose, pose, project_numpy, rot_x, rot_z


def test_error_hierarchy():
    assert issubclass(bp.BaseposeError, ValueError)
    for cls in (bp.InvalidInputError, bp.TooFewPointsError, bp.DegenerateError, bp.NotFoundError,
                bp.ConvergenceError, bp.ConfigError):
        assert issubclass(cls, bp.BaseposeError)


@pytest.mark.parametrize("method", ["homogeneous", "paper"])
@pytest.mark.parametrize("angle, centre", PAPER_VIEWS)
def test_table3_exact_recovery(angle, centre, method):
    s = bp.Sensor.paper()
    H = paper_pose(angle, centre)
    px = project_numpy(BOLT_CM, H, 17.5, 1.0, s.dx, s.dy, s.cx, s.cy)
    est = bp.solve_lines(BOLT_CM, px, s, method=method)
    assert est.focal_mm == pytest.approx(17.5, rel=1e-9)
    assert est.scale == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose(est.rotation, H[:3, :3], atol=1e-9)
    np.testing.assert_allclose(est.translation, H[:3, 3], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(est.pose, H, atol=1e-9)
    assert est.rms_px < 1e-8
    assert est.covariance is None and est.std is None
    assert est.method == method
    assert est.singular_values.shape == (9,)
    np.testing.assert_allclose(est.K, s.K(est.focal_mm, est.scale))


def test_paper_view_is_flagged_poorly_determined(paper_scene):
    pts, px, _ = paper_scene
    est = bp.solve_lines(pts, px, bp.Sensor.paper())
    assert est.poorly_determined
    # SPEC §3.2: f ±7.3 % at 0.25 px.
    assert est.focal_rel_std_per_px * 0.25 == pytest.approx(0.073, abs=0.01)


def test_planar_target_uses_planar_variant():
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(-5, 5, 8), rng.uniform(-5, 5, 8), np.zeros(8)])
    # Rolled about the optical axis (post-multiplied): not the critical configuration.
    H = pose(rot_x(-2.6) @ rot_z(0.6), (3.0, -15.0, 30.0))
    s = bp.Sensor.paper()
    px = project_numpy(pts, H, 12.0, 1.04, s.dx, s.dy, s.cx, s.cy)
    est = bp.solve_lines(pts, px, s)
    assert est.method == "planar"
    assert est.focal_mm == pytest.approx(12.0, rel=1e-8)
    assert est.scale == pytest.approx(1.04, rel=1e-8)
    np.testing.assert_allclose(est.pose, H, atol=1e-8)
    assert est.planar_condition is not None


def test_planar_critical_configuration_is_an_error():
    # Tilted about the image x axis only (a turn about the plane normal does not help):
    # f and S cannot both be recovered from a planar target (SPEC §3.1).
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(-5, 5, 8), rng.uniform(-5, 5, 8), np.zeros(8)])
    H = pose(rot_z(0.6) @ rot_x(-2.6), (3.0, -15.0, 30.0))
    s = bp.Sensor.paper()
    px = project_numpy(pts, H, 12.0, 1.04, s.dx, s.dy, s.cx, s.cy)
    with pytest.raises(bp.DegenerateError, match="critical configuration"):
        bp.solve_lines(pts, px, s)


def test_too_few_points(paper_scene):
    pts, px, _ = paper_scene
    with pytest.raises(bp.TooFewPointsError, match="need at least 6, got 5.*rank 7"):
        bp.solve_lines(pts[:5], px[:5], bp.Sensor.paper())


def test_bad_inputs(paper_scene):
    pts, px, _ = paper_scene
    s = bp.Sensor.paper()
    with pytest.raises(bp.InvalidInputError, match="object_points has 6 entries but pixels has 5"):
        bp.solve_lines(pts, px[:5], s)
    bad = px.copy()
    bad[2, 0] = np.nan
    with pytest.raises(bp.InvalidInputError, match="pixels.*non-finite"):
        bp.solve_lines(pts, bad, s)
    bad = pts.copy()
    bad[1, 2] = np.inf
    with pytest.raises(bp.InvalidInputError, match="object_points.*non-finite"):
        bp.solve_lines(bad, px, s)
    dup = pts.copy()
    dup[3] = dup[0]
    with pytest.raises(bp.DegenerateError, match="points 0 and 3 coincide"):
        bp.solve_lines(dup, px, s)
    line = np.column_stack([np.arange(6.0), 2 * np.arange(6.0), np.full(6, 0.5)])
    with pytest.raises(bp.DegenerateError, match="collinear"):
        bp.solve_lines(line, px, s)
    with pytest.raises(bp.InvalidInputError, match="method"):
        bp.solve_lines(pts, px, s, method="nope")
    with pytest.raises(bp.InvalidInputError, match=r"pixels.*shape \(6, 3\)"):
        bp.solve_lines(pts, pts, s)


def test_rank_deficient_and_paper_singular():
    s = bp.Sensor.paper()
    # Camera y axis orthogonal to {R}'s y axis: r5 = 0.
    H = pose(rot_z(np.pi / 2) @ rot_x(np.pi), (0.5, 0.2, 40.0))
    rng = np.random.default_rng(1)
    pts = rng.uniform(-5, 5, (8, 3))
    px = project_numpy(pts, H, 17.5, 1.0, s.dx, s.dy, s.cx, s.cy)
    with pytest.raises(bp.DegenerateError, match="r5"):
        bp.solve_lines(pts, px, s, method="paper")
    est = bp.solve_lines(pts, px, s)
    np.testing.assert_allclose(est.pose, H, atol=1e-9)
    # The paper's bolt flattened to a plane is rank-deficient for the 9-unknown paper form.
    flat = BOLT_CM.copy()
    flat[:, 2] = 0.3
    Hp = paper_pose(150.0, (0, -18, 33.6))
    pxf = project_numpy(flat, Hp, 17.5, 1.0, s.dx, s.dy, s.cx, s.cy)
    with pytest.raises(bp.DegenerateError, match="rank-deficient"):
        bp.solve_lines(flat, pxf, s, method="paper")


def test_behind_camera(paper_scene):
    pts, px, H = paper_scene
    # Mirror the points through the camera centre along the optical axis: same pixels,
    # depths negative.
    R, T = H[:3, :3], H[:3, 3]
    pc = (pts - T) @ R
    pc[:, 2] *= -1
    pc[:, :2] *= -1
    behind = pc @ R.T + T
    with pytest.raises(bp.DegenerateError):
        bp.solve_lines(behind, px, bp.Sensor.paper())
