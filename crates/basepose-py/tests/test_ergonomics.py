"""Everyday use of the classes: readable reprs, pickling (also through a multiprocessing
pool), JSON-ready to_dict(), paths as os.PathLike, frame-named argument and property
aliases beside the older names, and dict config errors that name the field."""

import copy
import json
import math
import multiprocessing
import pathlib
import pickle

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, PAPER_VIEWS, paper_pose, project_numpy
from test_locator import CONFIG, config_dict, demo_frame

ROOT = pathlib.Path(__file__).resolve().parents[3]
OPENCV = ROOT / "tests" / "data" / "real" / "opencv"


def arrays_equal(a, b):
    """Bit-equal values of two property values (arrays, tuples, dicts, lists, scalars)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(arrays_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(arrays_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def properties(obj):
    """Every public property of a basepose object, by name."""
    cls = type(obj)
    return {n: getattr(obj, n) for n in dir(cls) if isinstance(getattr(cls, n, None), property) or _is_getset(cls, n)}


def _is_getset(cls, name):
    return type(cls.__dict__.get(name)).__name__ == "getset_descriptor"


def assert_round_trip(obj):
    """pickle.loads(pickle.dumps(obj)) has the same type and every property equal."""
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is type(obj)
    props = properties(obj)
    assert props, f"{type(obj).__name__} has no properties to compare"
    for name, value in props.items():
        other = getattr(back, name)
        if isinstance(value, (bp.CameraEstimate, bp.SerialChain, bp.Sensor)):
            assert value == other, name
        elif isinstance(value, list) and value and isinstance(value[0], bp.CameraEstimate):
            assert value == other, name
        else:
            assert arrays_equal(value, other), name
    return back


def json_round_trip(obj):
    """to_dict() goes through json.dumps unchanged (no numpy values left in it)."""
    d = obj.to_dict()
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    return d


# The scenes: one per result class.


@pytest.fixture(scope="module")
def location():
    cfg = config_dict()
    img, q, _ = demo_frame(cfg)
    loc = bp.Locator(cfg)
    return loc, loc.locate(img, q), img, q


def paper_pixels():
    H = paper_pose(*PAPER_VIEWS[1])
    px = project_numpy(BOLT_CM, H, 17.5, 1.0, 0.0085, 0.0098, 384.0, 247.0)
    return px + np.random.default_rng(3).normal(0, 0.2, px.shape)


def paper_estimate():
    return bp.estimate_camera(BOLT_CM, paper_pixels(), bp.Sensor.paper())


def fused(location):
    loc, _, _, q = location
    robot = bp.example_robot("youbot")
    base = np.eye(4)
    base[:2, 3] = [0.3, -0.2]
    observations = []
    for dq in (0.0, 0.08, -0.08):
        qq = q + np.array([dq, 0, 0, 0, 0])
        ref_from_camera = base @ robot["chain"].fk(qq) @ robot["hand_from_camera"]
        px = bp.project_points(BOLT_CM / 100, bp.Sensor.paper(), 17.5, 1.0, ref_from_camera)
        observations.append((px, qq))
    return bp.locate_base_multi(
        BOLT_CM / 100, observations, bp.Sensor.paper(), robot["chain"], hand_from_camera=robot["hand_from_camera"]
    ), observations, robot


def chessboard_calibration():
    ref = json.loads((OPENCV / "chessboard_corners_opencv.json").read_text())
    cols, rows = ref["pattern"]
    grid = np.array([[c * ref["square_mm"], r * ref["square_mm"], 0.0] for r in range(rows) for c in range(cols)])
    views = [(grid, np.array(px)) for px in list(ref["images"].values())[:6]]
    w, h = ref["image_size_wh"]["left01.jpg"]
    # A nominal 6 µm pitch: f comes out in mm of that pitch; the pickle does not care.
    return bp.calibrate_intrinsics(views, bp.Sensor(w, h, 0.006, 0.006), distortion="radial")


def plan(location):
    loc, res, _, q = location
    robot = bp.example_robot("youbot")
    return bp.plan_views(
        BOLT_CM / 100, bp.Sensor.paper(), robot["chain"], robot["hand_from_camera"], res.ref_from_base, q,
        focal_mm=17.5, scale=1.0, sigma_px=0.25, samples=300,
    )


# __repr__


def test_reprs_show_key_numbers_with_units(location):
    loc, res, _, _ = location
    r = repr(res)
    assert r.startswith("Location(") and " m ± " in r and "°" in r and "rms_px=" in r and "px" in r
    x, y, _ = res.planar
    assert f"x={x:.4f} m" in r and f"y={y:.4f} m" in r
    r = repr(loc)
    assert r.startswith("Locator(dof=5") and "768x494 px" in r and "hexagon (6 points)" in r
    assert "known f=17.5000 mm" in r
    r = repr(res.camera)
    assert r.startswith("CameraEstimate(focal_mm=17.5000 mm") and "rms_px=" in r
    est, _, _ = fused(location)
    assert repr(est).startswith("BaseEstimate(x=") and "views=3" in repr(est)
    assert "views=6" in repr(chessboard_calibration())
    assert repr(plan(location)).startswith("ViewPlan(k=1")
    assert repr(bp.Sensor.paper()).startswith("Sensor(width=768, height=494")
    assert repr(bp.LineMethod.PAPER) == "LineMethod.PAPER"
    assert repr(loc.chain).startswith("SerialChain(base=") and "dof=5" in repr(loc.chain)
    for obj in (res, loc, res.camera, est, loc.chain, bp.Sensor.paper()):
        assert " object at 0x" not in repr(obj)


# Pickling


def test_pickle_round_trips_every_class(location):
    loc, res, img, q = location
    sensor = bp.Sensor(640, 480, 0.006, 0.007, 320.5, 240.25)
    back = assert_round_trip(sensor)
    assert back == sensor
    est = paper_estimate()
    assert assert_round_trip(est) == est
    linear = bp.solve_lines(BOLT_CM, paper_pixels(), bp.Sensor.paper())
    assert linear.covariance is None and assert_round_trip(linear) == linear
    chain = loc.chain
    assert assert_round_trip(chain) == chain
    # Open joint limits are infinities: they survive the pickle.
    dh = bp.SerialChain.from_dh([{"a": 0.1, "alpha": 0.0, "d": 0.0, "theta": 0.0}])
    assert math.isinf(dh.upper[0]) and assert_round_trip(dh) == dh
    assert assert_round_trip(res) == res
    assert copy.deepcopy(res) == res and copy.copy(est) == est
    fused_est, _, _ = fused(location)
    assert assert_round_trip(fused_est) == fused_est
    cal = chessboard_calibration()
    assert assert_round_trip(cal) == cal
    p = plan(location)
    assert assert_round_trip(p) == p
    for member in (bp.LineMethod.PAPER, bp.Loss.HUBER, bp.DistortionModel.FULL, bp.Polarity.DARK,
                   bp.Subpixel.NONE, bp.DhConvention.MODIFIED, bp.JointKind.PRISMATIC, bp.HandEyeMethod.REFINED):
        assert pickle.loads(pickle.dumps(member)) is member
    for exc in (bp.ConfigError("config x: bad"), bp.NotFoundError("no hexagon")):
        back = pickle.loads(pickle.dumps(exc))
        assert type(back) is type(exc) and str(back) == str(exc)


def test_pickled_locator_locates_the_same(location):
    loc, res, img, q = location
    back = assert_round_trip(loc)
    assert back.locate(img, q) == res
    # The dict's floats are the file's to the bit (json.dumps -> serde_json round trip).
    assert bp.Locator(CONFIG).locate(img, q) == res
    # Built from a file (its URDF read then): the unpickled copy locates the same.
    from_file = bp.Locator(CONFIG)
    assert pickle.loads(pickle.dumps(from_file)).locate(img, q) == from_file.locate(img, q)


def test_pickle_of_a_foreign_state_names_the_class():
    from basepose._basepose import _unpickle

    with pytest.raises(bp.InvalidInputError, match="Location"):
        _unpickle("Location", b"\x01\x02")
    with pytest.raises(bp.InvalidInputError, match="Nope"):
        _unpickle("Nope", b"")


def test_corrupted_states_raise_and_never_panic(location):
    """Bytes flipped in a pickled state: a BaseposeError or a working object, never a Rust
    panic (the chain's hot-path caches are rebuilt from its checked description)."""
    from basepose._basepose import _unpickle

    loc, res, img, q = location
    rng = np.random.default_rng(7)
    outcomes = {"refused": 0, "usable": 0}
    for obj in (loc.chain, plan(location), res, loc):
        _, (name, state) = obj.__reduce__()
        for _ in range(400):
            b = bytearray(state)
            for i in rng.integers(0, len(b), rng.integers(1, 4)):
                b[i] = rng.integers(0, 256)
            try:
                back = _unpickle(name, bytes(b))
            except bp.BaseposeError:
                outcomes["refused"] += 1
                continue
            try:
                if isinstance(back, bp.SerialChain):
                    z = np.zeros(back.dof)
                    back.fk(z, allow_outside_limits=True)
                    back.link_frames(z, allow_outside_limits=True)
                    back.jacobian(z, allow_outside_limits=True)
                elif isinstance(back, bp.Locator):
                    back.locate_pixels(res.vertices, q)
                else:
                    properties(back)
                    back.to_dict()
            except bp.BaseposeError:
                pass
            outcomes["usable"] += 1
    assert outcomes["refused"] > 0 and outcomes["usable"] > 0, outcomes


def _locate_in_worker(args):
    locator, image, joints = args
    return locator.locate(image, joints)


def test_multiprocessing_pool_uses_locator_and_returns_locations(location):
    loc, res, img, q = location
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        out = pool.map(_locate_in_worker, [(loc, img, q), (loc, img, q)])
    assert out == [res, res]


# to_dict


def test_to_dict_is_json_ready(location):
    loc, res, _, _ = location
    d = json_round_trip(res)
    np.testing.assert_array_equal(np.array(d["ref_from_base"]), res.ref_from_base)
    np.testing.assert_array_equal(np.array(d["base_covariance"]), res.base_covariance)
    assert d["planar"] == list(res.planar) and d["out_of_plane"] == res.out_of_plane
    assert d["camera"]["focal_mm"] == res.camera.focal_mm
    np.testing.assert_array_equal(np.array(d["vertices"]), res.vertices)
    est = paper_estimate()
    d = json_round_trip(est)
    np.testing.assert_array_equal(np.array(d["ref_from_camera"]), est.ref_from_camera)
    np.testing.assert_array_equal(np.array(d["covariance"]), est.covariance)
    assert d["report"] == est.report and d["method"] == est.method and d["sensor"] == bp.Sensor.paper().to_dict()
    fused_est, _, _ = fused(location)
    d = json_round_trip(fused_est)
    assert len(d["camera_estimates"]) == 3 and d["rms_px"] == fused_est.rms_px
    d = json_round_trip(chessboard_calibration())
    assert len(d["ref_from_cameras"]) == 6 and len(d["std"]) == 9
    d = json_round_trip(plan(location))
    assert len(d["joints"]) == 1 and len(d["joints"][0]) == 5


# PathLike


def test_paths_may_be_pathlib(location, tmp_path):
    robot = bp.example_robot("youbot")
    urdf = tmp_path / "youbot.urdf"
    urdf.write_text(robot["urdf"])
    from_path = bp.SerialChain.from_urdf(urdf, robot["base_link"], robot["hand_link"])
    assert from_path == robot["chain"]
    assert bp.SerialChain.from_urdf(str(urdf), robot["base_link"], robot["hand_link"]) == from_path
    assert bp.SerialChain.from_urdf(robot["urdf"], robot["base_link"], robot["hand_link"]) == from_path
    with pytest.raises(TypeError, match="path_or_xml"):
        bp.SerialChain.from_urdf(3, robot["base_link"], robot["hand_link"])
    # Images as files: the OpenCV sample photo, as an array and by its path.
    photo = OPENCV / "left01.jpg"
    image = bp.decode_image_bytes(photo.read_bytes())
    loc, res, img, q = location
    png = tmp_path / "frame.png"
    cv2 = pytest.importorskip("cv2")
    cv2.imwrite(str(png), img)
    assert loc.locate(png, q) == loc.locate(img, q) == loc.locate(str(png), q)
    np.testing.assert_array_equal(bp.detect_hexagon(png), bp.detect_hexagon(img))
    assert image.shape == (480, 640)
    with pytest.raises(bp.InvalidInputError, match="missing.png"):
        bp.detect_hexagon(tmp_path / "missing.png")
    assert bp.Locator(pathlib.Path(CONFIG)).dof == 5


# Frame-named aliases


def test_frame_named_aliases_beside_the_old_names(location):
    loc, res, _, q = location
    robot = bp.example_robot("youbot")
    base_from_hand = robot["chain"].fk(q)
    ref_from_camera = res.camera.ref_from_camera
    np.testing.assert_array_equal(ref_from_camera, res.camera.pose)
    np.testing.assert_array_equal(res.ref_from_base, res.base_pose)
    new = bp.locate_base(ref_from_camera=ref_from_camera, base_from_hand=base_from_hand,
                         hand_from_camera=robot["hand_from_camera"])
    old = bp.locate_base(camera_pose=ref_from_camera, base_to_hand=base_from_hand,
                         hand_to_camera=robot["hand_from_camera"])
    positional = bp.locate_base(ref_from_camera, base_from_hand, robot["hand_from_camera"])
    np.testing.assert_array_equal(new, old)
    np.testing.assert_array_equal(new, positional)
    np.testing.assert_allclose(new, res.ref_from_base, atol=1e-12)
    with pytest.raises(TypeError, match="hand_from_camera and hand_to_camera"):
        bp.locate_base(ref_from_camera, base_from_hand, robot["hand_from_camera"], hand_from_camera=np.eye(4))
    with pytest.raises(TypeError, match="missing the argument base_from_hand"):
        bp.locate_base(ref_from_camera=ref_from_camera, hand_from_camera=robot["hand_from_camera"])
    with pytest.raises(bp.InvalidInputError, match="base_from_hand"):
        bp.locate_base(ref_from_camera=ref_from_camera, base_from_hand=np.ones((4, 4)),
                       hand_from_camera=robot["hand_from_camera"])

    fused_est, observations, robot = fused(location)
    old_multi = bp.locate_base_multi(BOLT_CM / 100, observations, bp.Sensor.paper(), robot["chain"],
                                     robot["hand_from_camera"])
    assert old_multi == fused_est
    for a, b in zip(fused_est.ref_from_cameras, fused_est.camera_poses):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(fused_est.ref_from_base, fused_est.base_pose)

    p = plan(location)
    p_new = bp.plan_views(BOLT_CM / 100, bp.Sensor.paper(), robot["chain"], ref_from_base=res.ref_from_base,
                          joints_now=q, hand_from_camera=robot["hand_from_camera"], focal_mm=17.5, scale=1.0,
                          sigma_px=0.25, samples=300)
    assert p_new == p

    cal = chessboard_calibration()
    for a, b in zip(cal.ref_from_cameras, cal.poses):
        np.testing.assert_array_equal(a, b)
    # Hand-eye: base_from_hand / ref_from_camera beside base_to_hand / camera_poses.
    A = [robot["chain"].fk(q + d) for d in ([0.3, 0, 0, 0, 0], [0, 0.4, 0.2, 0, 0], [0, 0, 0, 0.5, 0.3], [0.2, 0.1, 0, 0, -0.4])]
    C = [res.ref_from_base @ a @ robot["hand_from_camera"] for a in A]
    x_new = bp.calibrate_hand_eye(base_from_hand=A, ref_from_camera=C)
    x_old = bp.calibrate_hand_eye(base_to_hand=A, camera_poses=C)
    np.testing.assert_array_equal(x_new, x_old)
    np.testing.assert_array_equal(x_new, bp.calibrate_hand_eye(A, C))
    np.testing.assert_allclose(x_new, robot["hand_from_camera"], atol=1e-9)
    full = bp.calibrate_hand_eye(base_from_hand=A, ref_from_camera=C, full_output=True)
    np.testing.assert_array_equal(full["hand_from_camera"], x_new)


# Dict config errors


def test_dict_config_errors_name_the_field_not_a_line():
    cfg = config_dict()
    cases = [
        ({**cfg, "camera": {**cfg["camera"], "width": "wide"}}, "camera.width"),
        ({**cfg, "camera": {**cfg["camera"], "wdth": 768}}, "camera.wdth"),
        ({**cfg, "bogus": 1}, "bogus"),
        ({**cfg, "target": {**cfg["target"], "points": [[0, 4, "x"]] + cfg["target"]["points"][1:]}},
         r"target.points\[0\]\[2\]"),
        ({**cfg, "target": {**cfg["target"], "points": [[0, 4]] + cfg["target"]["points"][1:]}},
         r"target.points\[0\]"),
    ]
    for bad, field in cases:
        with pytest.raises(bp.ConfigError, match=field) as info:
            bp.Locator(bad)
        assert "line" not in str(info.value) and "column" not in str(info.value), str(info.value)
    missing = {k: v for k, v in cfg.items() if k != "camera"}
    with pytest.raises(bp.ConfigError, match="camera") as info:
        bp.Locator(missing)
    assert "line" not in str(info.value)
    # numpy values in the dict are their lists and numbers.
    as_numpy = {**cfg, "target": {**cfg["target"], "points": np.array(cfg["target"]["points"])}}
    assert bp.Locator(as_numpy).dof == 5
    with pytest.raises(TypeError, match="not a number, string, list or dict"):
        bp.Locator({**cfg, "bogus": object()})


# Joints from the config


def test_locate_takes_the_config_joints_by_default(location):
    loc, res, img, q = location
    np.testing.assert_array_equal(loc.joints, q)
    assert loc.locate(img) == res == loc.locate(img, None)
    assert loc.locate_pixels(res.vertices) == loc.locate_pixels(res.vertices, q)
    assert pickle.loads(pickle.dumps(loc)).locate(img) == res
    cfg = config_dict()
    no_joints = bp.Locator({**cfg, "arm": {k: v for k, v in cfg["arm"].items() if k != "joints"}})
    assert no_joints.joints is None
    with pytest.raises(bp.InvalidInputError, match="joints: not given"):
        no_joints.locate(img)
    assert no_joints.locate(img, q) == res
