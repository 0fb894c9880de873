"""Health checks of bp.Locator: an image of another size than the config's camera raises,
naming both sizes; a target in the wrong unit gives a suspect Location (status, warnings),
and Locator(strict=True) raises SuspectError; joints default to the config's."""

import numpy as np
import pytest

import basepose as bp
from test_locator import config_dict, demo_frame


def test_good_frame_is_ok_and_joints_default_to_the_config():
    cfg = config_dict()
    img, q, base = demo_frame(cfg)
    loc = bp.Locator(cfg)
    res = loc.locate(img)  # joints from arm.joints
    assert res.status == "ok"
    assert res.warnings == [] and res.failed_checks == []
    np.testing.assert_allclose(res.base_pose, loc.locate(img, q).base_pose)
    np.testing.assert_allclose(res.base_pose[:3, 3], base[:3, 3], atol=5e-4)
    assert bp.Locator(cfg, strict=True).locate(img).status == "ok"
    no_joints = {**cfg, "arm": {k: v for k, v in cfg["arm"].items() if k != "joints"}}
    with pytest.raises(bp.InvalidInputError, match="arm.joints"):
        bp.Locator(no_joints).locate(img)


def test_image_twice_the_configured_size_raises_naming_both_sizes():
    cfg = config_dict()
    _, q, base = demo_frame(cfg)
    robot = bp.example_robot("youbot")
    big = bp.Sensor(1536, 988, 0.00425, 0.0049, 768.0, 494.0)
    ref_from_camera = base @ robot["chain"].fk(q) @ robot["hand_from_camera"]
    bolt_m = np.array(cfg["target"]["points"]) / 100
    img = bp.render_target(bolt_m, big, 17.5, 1.0, ref_from_camera, supersample=0, noise_sigma=2.0)
    assert img.shape == (988, 1536)
    with pytest.raises(bp.InvalidInputError, match="1536×988.*768×494"):
        bp.Locator(cfg).locate(img, q)


def test_target_in_the_wrong_unit_is_suspect_or_raises_when_strict():
    cfg = config_dict()
    img, q, _ = demo_frame(cfg)
    mm = {**cfg, "target": {**cfg["target"], "units": "mm"}}
    res = bp.Locator(mm).locate(img, q)
    assert res.status == "suspect"
    assert "offset" in res.failed_checks
    assert len(res.warnings) == len(res.failed_checks)
    assert any("base height" in w for w in res.warnings)
    assert abs(res.out_of_plane["dz"]) > 0.02
    with pytest.raises(bp.SuspectError, match="base height"):
        bp.Locator(mm, strict=True).locate(img, q)
    assert issubclass(bp.SuspectError, bp.BaseposeError)
    # Thresholds from [checks]: the offset and tilt checks off.
    off = {**mm, "checks": {"max_offset_m": 1e9, "max_tilt_deg": 1e9}}
    res = bp.Locator(off).locate(img, q)
    assert "offset" not in res.failed_checks and "tilt" not in res.failed_checks
    with pytest.raises(bp.ConfigError, match="checks.max_rms_px"):
        bp.Locator({**cfg, "checks": {"max_rms_px": 0.0}})
