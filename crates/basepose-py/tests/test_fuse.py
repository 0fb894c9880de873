"""bp.locate_base_multi (several views, one still base) and bp.plan_views (where to look).

The scene is the paper's 150° view reached by the youBot example arm (examples/
youbot_paper.toml); pixels are projected here with numpy (pinhole K, no distortion), an
independent computation of the camera model."""

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM

Q_PAPER = np.array([1.9072086848903205, 0.9930129324664889, -3.3183892711532783, 0.11618513816548845, 3.254840359012415])
BASE_XY_YAW = (0.09014468484287141, -0.38048536086517165, -2.9983641795714817)
POINTS = BOLT_CM / 100.0
F, S = 17.5, 1.0


def base_pose():
    x, y, yaw = BASE_XY_YAW
    H = np.eye(4)
    H[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    H[:2, 3] = [x, y]
    return H


def project(sensor, ref_from_camera):
    K = sensor.K(F, S)
    pc = (np.linalg.inv(ref_from_camera) @ np.c_[POINTS, np.ones(len(POINTS))].T)[:3]
    uv = K @ (pc / pc[2])
    return uv[:2].T


@pytest.fixture(scope="module")
def scene():
    robot = bp.example_robot("youbot")
    chain, hand = robot["chain"], robot["hand_from_camera"]
    sensor = bp.Sensor.paper()
    base = base_pose()
    rng = np.random.default_rng(4)
    # The paper's view, then four arm configurations nearby that keep the bolt 20 px inside.
    views = [(project(sensor, base @ chain.fk(Q_PAPER) @ hand), Q_PAPER)]
    for _ in range(5000):
        if len(views) == 5:
            break
        q = np.clip(Q_PAPER + rng.uniform(-0.25, 0.25, 5), chain.lower, chain.upper)
        px = project(sensor, base @ chain.fk(q) @ hand)
        if np.all((px > 20) & (px < np.array([767, 493]) - 20)):
            views.append((px, q))
    assert len(views) == 5
    return chain, hand, sensor, base, views


def test_exact_views_recover_the_base(scene):
    chain, hand, sensor, base, views = scene
    for kwargs in ({}, {"focal_mm": F, "scale": S}):
        est = bp.locate_base_multi(POINTS, views, sensor, chain, hand, sigma_px=0.25, commanded=base, **kwargs)
        np.testing.assert_allclose(est.base_pose, base, atol=1e-9)
        assert est.covariance.shape == (6, 6)
        np.testing.assert_allclose(est.covariance, est.covariance.T, atol=1e-18)
        assert est.planar == pytest.approx(BASE_XY_YAW, abs=1e-9)
        assert all(s > 0 for s in est.planar_std)
        assert len(est.camera_estimates) == 5 and len(est.camera_poses) == 5
        assert est.focal_mm == pytest.approx(F, abs=1e-9)
        assert est.correction == pytest.approx((0, 0, 0), abs=1e-9)


def test_one_view_equals_the_single_view_estimate(scene):
    chain, hand, sensor, base, views = scene
    px = views[0][0] + np.random.default_rng(1).uniform(-0.4, 0.4, (6, 2))
    est = bp.locate_base_multi(POINTS, [(px, Q_PAPER)], sensor, chain, hand)
    cam = bp.estimate_camera(POINTS, px, sensor)
    single = bp.locate_base(cam.pose, chain.fk(Q_PAPER), hand)
    np.testing.assert_allclose(est.base_pose, single, atol=1e-9)
    assert est.camera_estimates[0].focal_mm == pytest.approx(cam.focal_mm, rel=1e-12)


def test_noise_sources_add_up(scene):
    chain, hand, sensor, base, views = scene
    plain = bp.locate_base_multi(POINTS, views, sensor, chain, hand, focal_mm=F, scale=S, sigma_px=0.25)
    noisy = bp.locate_base_multi(
        POINTS,
        views,
        sensor,
        chain,
        hand,
        focal_mm=F,
        scale=S,
        sigma_px=0.25,
        joint_sigma=1e-3,
        hand_eye_covariance=np.diag([1e-6] * 3 + [1e-6] * 3),
    )
    parts = noisy.covariance_parts
    np.testing.assert_allclose(parts["pixels"], plain.covariance, rtol=1e-9, atol=1e-20)
    np.testing.assert_allclose(noisy.covariance, parts["pixels"] + parts["joints"] + parts["hand_eye"], rtol=1e-12)
    assert np.trace(parts["joints"]) > 0 and np.trace(parts["hand_eye"]) > 0
    per_joint = bp.locate_base_multi(
        POINTS, views, sensor, chain, hand, focal_mm=F, scale=S, sigma_px=0.25, joint_sigma=[1e-3] * 5
    )
    np.testing.assert_allclose(per_joint.covariance_parts["joints"], parts["joints"], rtol=1e-12)


def test_bad_observations_name_the_view(scene):
    chain, hand, sensor, base, views = scene
    with pytest.raises(bp.TooFewPointsError, match="at least one"):
        bp.locate_base_multi(POINTS, [], sensor, chain, hand)
    bad = list(views)
    bad[2] = (views[2][0], views[2][1][:4])
    with pytest.raises(bp.InvalidInputError, match=r"observations row 2: joint vector has 4 values.*5 moving joints"):
        bp.locate_base_multi(POINTS, bad, sensor, chain, hand)
    bad[2] = (views[2][0][:5], views[2][1])
    with pytest.raises(bp.InvalidInputError, match="observations row 2.*pixels has 5"):
        bp.locate_base_multi(POINTS, bad, sensor, chain, hand)
    with pytest.raises(bp.InvalidInputError, match="joint_sigma"):
        bp.locate_base_multi(POINTS, views, sensor, chain, hand, joint_sigma=[1e-3] * 3)
    with pytest.raises(bp.InvalidInputError, match="observations"):
        bp.locate_base_multi(POINTS, [views[0][0]], sensor, chain, hand)


def test_plan_improves_on_the_current_view(scene):
    chain, hand, sensor, base, _ = scene
    plan = bp.plan_views(POINTS, sensor, chain, hand, base, Q_PAPER, focal_mm=F, scale=S, sigma_px=0.25)
    assert plan.joints.shape == (1, 5)
    q = plan.joints[0]
    assert np.all(q >= chain.lower) and np.all(q <= chain.upper)
    px = project(sensor, base @ chain.fk(q) @ hand)
    assert np.all((px >= 10 - 1e-9) & (px <= np.array([767, 493]) - 10 + 1e-9))
    assert plan.current_std is not None
    assert plan.objective < plan.current_objective
    assert np.hypot(*plan.predicted_std[:2]) < np.hypot(*plan.current_std[:2])
    # The prediction is the fused estimator's own covariance at the planned views.
    est = bp.locate_base_multi(
        POINTS, [(px, q)], sensor, chain, hand, focal_mm=F, scale=S, sigma_px=0.25
    )
    np.testing.assert_allclose(est.planar_covariance, plan.predicted_covariance, rtol=1e-6)
    again = bp.plan_views(POINTS, sensor, chain, hand, base, Q_PAPER, focal_mm=F, scale=S, sigma_px=0.25)
    np.testing.assert_array_equal(again.joints, plan.joints)
    two = bp.plan_views(
        POINTS, sensor, chain, hand, base, Q_PAPER, focal_mm=F, scale=S, sigma_px=0.25, k=2, samples=2000
    )
    assert two.joints.shape == (2, 5)


def test_plan_with_estimated_intrinsics_avoids_the_critical_view(scene):
    chain, hand, sensor, base, _ = scene
    plan = bp.plan_views(
        POINTS, sensor, chain, hand, base, Q_PAPER, focal_mm=F, scale=S, sigma_px=0.25, estimate_intrinsics=True
    )
    # The paper's view has no roll (SPEC §3.1): f and S poorly determined, the base too.
    assert np.hypot(*plan.predicted_std[:2]) < 0.5 * np.hypot(*plan.current_std[:2])


def test_no_feasible_plan_says_why(scene):
    chain, hand, sensor, base, _ = scene
    with pytest.raises(bp.NotFoundError, match="outside the image margin"):
        bp.plan_views(
            POINTS, sensor, chain, hand, base, Q_PAPER, focal_mm=F, scale=S, sigma_px=0.25, margin_px=300, samples=200
        )
    with pytest.raises(bp.InvalidInputError, match="joint vector has 4 values"):
        bp.plan_views(POINTS, sensor, chain, hand, base, Q_PAPER[:4], focal_mm=F, scale=S, sigma_px=0.25)
