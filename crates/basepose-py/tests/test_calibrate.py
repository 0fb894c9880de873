"""bp.calibrate_intrinsics and bp.calibrate_hand_eye against numpy-built scenes and
OpenCV's calibrateHandEye."""

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, paper_pose, pose, project_numpy, rot_x, rot_z


def rodrigues(v):
    v = np.asarray(v, dtype=float)
    t = np.linalg.norm(v)
    if t < 1e-15:
        return np.eye(3)
    k = v / t
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def views_numpy(count, f=17.5, s=1.0):
    """The paper's 150° view rolled about the optical axis through the bolt, by numpy."""
    base = paper_pose(150.0, (0.0, -18.0, 33.6))
    out = []
    for k in range(count):
        roll = 0.35 * k - 0.5
        turn = rot_z(0.2 * k)  # the camera circles the bolt's normal
        H = pose(turn @ base[:3, :3] @ rot_z(roll), turn @ base[:3, 3])
        px = project_numpy(BOLT_CM, H, f, s, 0.0085, 0.0098, 384.0, 247.0)
        out.append((BOLT_CM.copy(), px, H))
    return out


def test_exact_views_recover_f_s_and_poses():
    views = views_numpy(5, f=16.8, s=1.02)
    cal = bp.calibrate_intrinsics([(p, px) for p, px, _ in views], bp.Sensor.paper())
    assert cal.focal_mm == pytest.approx(16.8, rel=1e-9)
    assert cal.scale == pytest.approx(1.02, rel=1e-9)
    for got, (_, _, H) in zip(cal.poses, views):
        np.testing.assert_allclose(got, H, atol=1e-8)
    assert cal.rms_px.shape == (5,) and np.all(cal.rms_px < 1e-7)
    np.testing.assert_allclose(cal.K, bp.Sensor.paper().K(16.8, 1.02), rtol=1e-9)
    assert cal.parameter_names[:2] == ["focal_mm", "scale"]
    assert cal.report["stop"]


def test_noisy_views_covariance_and_sigma():
    rng = np.random.default_rng(3)
    views = [(p, px + rng.normal(0, 0.25, px.shape)) for p, px, _ in views_numpy(6)]
    cal = bp.calibrate_intrinsics(views, bp.Sensor.paper(), sigma_px=0.25, fix_principal_point=True)
    assert cal.sigma_px == 0.25
    assert cal.covariance.shape == (9, 9)
    std = cal.std
    assert std[0] > 0 and std[1] > 0 and np.all(std[2:] == 0)
    np.testing.assert_array_equal(cal.principal_point, [384.0, 247.0])
    # Free (the default), the principal point gets a std of its own.
    free = bp.calibrate_intrinsics(views, bp.Sensor.paper(), sigma_px=0.25)
    assert np.all(free.std[7:] > 0) and np.all(free.K_std > 0)
    # The estimate sits within 4 sigma of the truth.
    assert abs(cal.focal_mm - 17.5) < 4 * std[0]
    assert abs(cal.scale - 1.0) < 4 * std[1]
    # Residual RMS recomputed by numpy from the returned poses.
    for (p, px), H, r in zip(views, cal.poses, cal.rms_px):
        proj = project_numpy(p, H, cal.focal_mm, cal.scale, 0.0085, 0.0098, 384.0, 247.0)
        assert np.sqrt(np.mean(np.sum((proj - px) ** 2, axis=1))) == pytest.approx(r, rel=1e-9)


def test_distortion_modes():
    views = [(p, px) for p, px, _ in views_numpy(5)]
    cal = bp.calibrate_intrinsics(views, bp.Sensor.paper(), distortion=[0, 0, 0, 0, 0])
    assert cal.focal_mm == pytest.approx(17.5, rel=1e-9)
    cal = bp.calibrate_intrinsics(views, bp.Sensor.paper(), distortion="radial")
    np.testing.assert_allclose(cal.distortion, 0.0, atol=1e-7)
    with pytest.raises(bp.BaseposeError, match="distortion"):
        bp.calibrate_intrinsics(views, bp.Sensor.paper(), distortion="fisheye")


def test_bad_views_are_named():
    views = [(p, px) for p, px, _ in views_numpy(4)]
    with pytest.raises(bp.TooFewPointsError):
        bp.calibrate_intrinsics([], bp.Sensor.paper())
    bad = list(views)
    bad[2] = (views[2][0], views[2][1][:5])
    with pytest.raises(bp.BaseposeError, match=r"views row 2: length mismatch"):
        bp.calibrate_intrinsics(bad, bp.Sensor.paper())
    bad = list(views)
    px = views[1][1].copy()
    px[0, 0] = np.nan
    bad[1] = (views[1][0], px)
    with pytest.raises(bp.BaseposeError, match=r"views\[1\].pixels"):
        bp.calibrate_intrinsics(bad, bp.Sensor.paper())
    bad = list(views)
    bad[3] = (views[3][0][:, :2], views[3][1])
    with pytest.raises(bp.BaseposeError, match=r"views\[3\].object_points"):
        bp.calibrate_intrinsics(bad, bp.Sensor.paper())
    with pytest.raises(bp.BaseposeError, match=r"views\[0\]"):
        bp.calibrate_intrinsics([views[0][0]], bp.Sensor.paper())
    with pytest.raises(bp.BaseposeError, match="sigma_px"):
        bp.calibrate_intrinsics(views, bp.Sensor.paper(), sigma_px=float("nan"))


def hand_eye_data(n, rng, noise_rot=0.0, noise_t=0.0):
    """base_from_hand_i random, X and Z fixed; camera_i = Z A_i X (+ noise)."""
    X = pose(rodrigues([0.1, -0.2, 0.3]), [0.02, -0.01, 0.05])
    Z = pose(rodrigues([0.0, 0.0, 0.7]), [0.5, -0.3, 0.0])
    A, C = [], []
    for _ in range(n):
        a = pose(rodrigues(rng.normal(0, 0.6, 3)), rng.normal(0, 0.2, 3) + [0.3, 0, 0.4])
        c = Z @ a @ X
        c[:3, :3] = rodrigues(rng.normal(0, noise_rot, 3)) @ c[:3, :3]
        c[:3, 3] += rng.normal(0, noise_t, 3)
        A.append(a)
        C.append(c)
    return A, C, X


@pytest.mark.parametrize("method", ["tsai", "park", "refined"])
def test_hand_eye_exact(method):
    A, C, X = hand_eye_data(6, np.random.default_rng(1))
    np.testing.assert_allclose(bp.calibrate_hand_eye(A, C, method=method), X, atol=1e-9)
    full = bp.calibrate_hand_eye(A, C, method, full_output=True)
    np.testing.assert_allclose(full["hand_from_camera"], X, atol=1e-9)
    assert full["pairs_used"] == 15 and full["rotation_residual_deg"] < 1e-6


def rot_err_deg(R1, R2):
    c = (np.trace(R1.T @ R2) - 1) / 2
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def opencv_hand_eye(cv2, A, C, method):
    # OpenCV: gripper2base = base_from_hand, target2cam = camera_from_ref.
    inv = [np.linalg.inv(c) for c in C]
    R, t = cv2.calibrateHandEye(
        [a[:3, :3] for a in A], [a[:3, 3] for a in A], [h[:3, :3] for h in inv], [h[:3, 3] for h in inv], method=method
    )
    return pose(R, t.ravel())


def test_hand_eye_matches_opencv():
    cv2 = pytest.importorskip("cv2")
    methods = {"tsai": cv2.CALIB_HAND_EYE_TSAI, "park": cv2.CALIB_HAND_EYE_PARK, "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS}
    # Exact data: everyone agrees with the truth.
    A, C, X = hand_eye_data(6, np.random.default_rng(5))
    for m in methods.values():
        np.testing.assert_allclose(opencv_hand_eye(cv2, A, C, m), X, atol=1e-8)
    # Camera poses estimated from noisy pixels (known f, S) of views of the bolt. The closed
    # forms agree with OpenCV's to Monte-Carlo noise (ours differ from OpenCV's by a few
    # percent either way from seed to seed: 5 % slack); the refinement's translation error
    # is no worse than OpenCV's best and its rotation within 5 % of it (benches/compare.py
    # judges the larger run).
    rng = np.random.default_rng(2)
    base = paper_pose(150.0, (0.0, -18.0, 33.6))
    X = pose(rodrigues([0.05, -0.1, 1.5]), [2.0, -1.0, 6.0])
    Z = pose(rot_z(0.4), [-30.0, -45.0, 0.0])
    cams = []
    while len(cams) < 8:
        turn = rot_z(rng.uniform(-0.8, 0.8)) @ rodrigues([rng.uniform(-0.25, 0.25), rng.uniform(-0.25, 0.25), 0])
        H = pose(turn @ base[:3, :3] @ rot_z(rng.uniform(-0.6, 0.6)), turn @ base[:3, 3])
        px = project_numpy(BOLT_CM, H, 17.5, 1.0, 0.0085, 0.0098, 384.0, 247.0)
        if np.all((px > 5) & (px < [762, 488])):
            cams.append((H, px))
    A = [np.linalg.inv(Z) @ H @ np.linalg.inv(X) for H, _ in cams]
    err = {k: [0.0, 0.0] for k in ["tsai", "park", "refined", "cv_tsai", "cv_park", "cv_daniilidis"]}
    trials = 40
    half = 0.25 * np.sqrt(3)
    for _ in range(trials):
        C = [
            bp.estimate_camera(BOLT_CM, px + rng.uniform(-half, half, px.shape), bp.Sensor.paper(), focal_mm=17.5, scale=1.0).pose
            for _, px in cams
        ]
        hs = {k: bp.calibrate_hand_eye(A, C, k) for k in ["tsai", "park", "refined"]}
        hs.update({"cv_" + k: opencv_hand_eye(cv2, A, C, m) for k, m in methods.items()})
        for k, H in hs.items():
            err[k][0] += rot_err_deg(H[:3, :3], X[:3, :3]) ** 2
            err[k][1] += np.sum((H[:3, 3] - X[:3, 3]) ** 2)
    rms = {k: (np.sqrt(v[0] / trials), np.sqrt(v[1] / trials)) for k, v in err.items()}
    best_cv = (min(rms[k][0] for k in rms if k.startswith("cv_")), min(rms[k][1] for k in rms if k.startswith("cv_")))
    for ours, theirs in [("tsai", "cv_tsai"), ("park", "cv_park")]:
        assert rms[ours][0] <= 1.05 * rms[theirs][0] and rms[ours][1] <= 1.05 * rms[theirs][1], rms
    assert rms["refined"][0] <= 1.05 * best_cv[0] and rms["refined"][1] <= 1.01 * best_cv[1], rms


def test_hand_eye_degenerate_and_bad_input():
    rng = np.random.default_rng(4)
    A, C, X = hand_eye_data(5, rng)
    # One rotation axis only: every hand pose turns about z.
    A1 = [pose(rot_z(0.4 * k), [0.1 * k, 0, 0]) for k in range(4)]
    C1 = [np.eye(4) @ a @ X for a in A1]
    with pytest.raises(bp.DegenerateError, match="same axis.*views"):
        bp.calibrate_hand_eye(A1, C1)
    A2 = [pose(rot_z(0.001 * k), [0.1 * k, 0, 0]) for k in range(4)]
    C2 = [a @ X for a in A2]
    with pytest.raises(bp.DegenerateError, match="too small"):
        bp.calibrate_hand_eye(A2, C2, "park")
    with pytest.raises(bp.BaseposeError, match="length mismatch"):
        bp.calibrate_hand_eye(A, C[:4])
    with pytest.raises(bp.TooFewPointsError):
        bp.calibrate_hand_eye(A[:2], C[:2])
    with pytest.raises(bp.BaseposeError, match="daniilidis"):
        bp.calibrate_hand_eye(A, C, "daniilidis")
    bad = [c.copy() for c in C]
    bad[3][0, 0] = 2.0
    with pytest.raises(bp.BaseposeError, match=r"camera_poses\[3\]"):
        bp.calibrate_hand_eye(A, bad)
