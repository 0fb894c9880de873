"""The maximum-likelihood estimate, its batch form and the Cramér-Rao bound, against
independent numpy computations (finite-difference Jacobians of the numpy projection)."""

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, paper_pose, project_numpy


def so3_exp(w):
    th = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * K @ K


def numpy_fisher(points, H, f, S, s, fix_intrinsics=False):
    """J^T J of the pixel residuals over (f, S, dtheta (left), T) by central differences."""
    def proj(x):
        Hx = np.eye(4)
        Hx[:3, :3] = so3_exp(x[2:5]) @ H[:3, :3]
        Hx[:3, 3] = x[5:8]
        return project_numpy(points, Hx, x[0], x[1], s.dx, s.dy, s.cx, s.cy).ravel()

    x0 = np.concatenate([[f, S], np.zeros(3), H[:3, 3]])
    J = np.zeros((2 * len(points), 8))
    for k in range(8):
        h = 1e-6 * max(1.0, abs(x0[k]))
        a, b = x0.copy(), x0.copy()
        a[k] += h
        b[k] -= h
        J[:, k] = (proj(a) - proj(b)) / (2 * h)
    if fix_intrinsics:
        J = J[:, 2:]
    return J.T @ J


def test_crlb_matches_numpy_and_spec():
    s = bp.Sensor.paper()
    H = paper_pose(150.0, (0.0, -18.0, 33.6))
    C = bp.crlb(BOLT_CM, s, 17.5, 1.0, H, 0.25)
    C_np = 0.25**2 * np.linalg.inv(numpy_fisher(BOLT_CM, H, 17.5, 1.0, s))
    np.testing.assert_allclose(C, C_np, rtol=1e-4)
    # SPEC §3.2: f ±7.3 %, T ±6.4 % of |T|, rotation ±1.9° (sqrt of the trace).
    assert np.sqrt(C[0, 0]) / 17.5 == pytest.approx(0.073, abs=0.002)
    assert np.sqrt(np.trace(C[5:, 5:])) / np.linalg.norm(H[:3, 3]) == pytest.approx(0.064, abs=0.002)
    assert np.degrees(np.sqrt(np.trace(C[2:5, 2:5]))) == pytest.approx(1.9, abs=0.05)
    C6 = bp.crlb(BOLT_CM, s, 17.5, 1.0, H, 0.25, fix_intrinsics=True)
    assert C6.shape == (6, 6)
    np.testing.assert_allclose(C6, 0.25**2 * np.linalg.inv(numpy_fisher(BOLT_CM, H, 17.5, 1.0, s, True)), rtol=1e-4)
    assert np.sqrt(np.trace(C6[3:, 3:])) / np.linalg.norm(H[:3, 3]) == pytest.approx(0.0025, abs=0.0002)


def test_estimate_camera_exact_and_noisy(paper_scene):
    pts, px, H = paper_scene
    s = bp.Sensor.paper()
    est = bp.estimate_camera(pts, px, s)
    assert est.focal_mm == pytest.approx(17.5, rel=1e-9)
    np.testing.assert_allclose(est.pose, H, atol=1e-8)
    rng = np.random.default_rng(7)
    noisy = px + rng.uniform(-0.25 * np.sqrt(3), 0.25 * np.sqrt(3), px.shape)
    est = bp.estimate_camera(pts, noisy, s, sigma_px=0.25)
    assert est.covariance.shape == (8, 8)
    assert est.std.shape == (8,)
    assert est.sigma_px == 0.25
    np.testing.assert_allclose(est.covariance, bp.crlb(pts, s, est.focal_mm, est.scale, est.pose, 0.25), rtol=1e-6)
    lin = bp.solve_lines(pts, noisy, s)
    assert est.rms_px <= lin.rms_px + 1e-12
    rep = est.report
    assert rep["final_cost"] <= rep["initial_cost"] and rep["iterations"] >= 1


def test_known_intrinsics_pose_only(paper_scene):
    pts, px, H = paper_scene
    s = bp.Sensor.paper()
    rng = np.random.default_rng(3)
    noisy = px + rng.normal(0, 0.25, px.shape)
    est = bp.estimate_camera(pts, noisy, s, focal_mm=17.5, scale=1.0, sigma_px=0.25)
    assert est.focal_mm == 17.5 and est.scale == 1.0
    assert np.all(est.covariance[:2, :] == 0)
    # Within a few bounds of the truth: T ±0.25 % of |T| at 0.25 px.
    assert np.linalg.norm(est.translation - H[:3, 3]) / np.linalg.norm(H[:3, 3]) < 0.01


def test_batch_matches_loop_and_reports_bad_frames(paper_scene):
    pts, px, _ = paper_scene
    s = bp.Sensor.paper()
    rng = np.random.default_rng(11)
    frames = px[None] + rng.normal(0, 0.1, (40, 6, 2))
    frames[5, 2] = np.nan
    out = bp.estimate_camera_batch(pts, frames, s)
    assert len(out) == 40
    assert isinstance(out[5], bp.BaseposeError) and "pixels" in str(out[5])
    for i in (0, 17, 39):
        single = bp.estimate_camera(pts, frames[i], s)
        assert out[i].focal_mm == single.focal_mm
        np.testing.assert_array_equal(out[i].pose, single.pose)
    with pytest.raises(bp.BaseposeError, match="pixels.*expected"):
        bp.estimate_camera_batch(pts, frames[:, :5], s)


def test_estimate_bad_inputs(paper_scene):
    pts, px, _ = paper_scene
    s = bp.Sensor.paper()
    with pytest.raises(bp.BaseposeError, match="sigma_px"):
        bp.estimate_camera(pts, px, s, sigma_px=0.0)
    with pytest.raises(bp.BaseposeError, match="sigma_px"):
        bp.estimate_camera(pts, px, s, sigma_px=float("nan"))
    with pytest.raises(bp.BaseposeError, match="focal_mm"):
        bp.estimate_camera(pts, px, s, focal_mm=-3.0)
    with pytest.raises(bp.BaseposeError, match="estimate_distortion"):
        bp.estimate_camera(pts, px, s, estimate_distortion="fisheye")
    with pytest.raises(bp.TooFewPointsError):
        bp.estimate_camera(pts, px, s, estimate_distortion="full")
    with pytest.raises(bp.BaseposeError, match="loss"):
        bp.estimate_camera(pts, px, s, loss="l1")
    with pytest.raises(bp.ConvergenceError, match="did not converge"):
        rng = np.random.default_rng(0)
        bp.estimate_camera(pts, px + rng.normal(0, 0.5, px.shape), s, max_iterations=1)
    with pytest.raises(TypeError):
        bp.estimate_camera(pts, px, s, focal=17.5)
    with pytest.raises(bp.BaseposeError, match="sigma_px"):
        bp.crlb(pts, s, 17.5, 1.0, np.eye(4), -1.0)
