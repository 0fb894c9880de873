"""bp.Locator from a config file or a dict: the whole job from an image to the base pose."""

import pathlib

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM

ROOT = pathlib.Path(__file__).resolve().parents[3]
CONFIG = ROOT / "examples" / "youbot_paper.toml"


def demo_frame(loc_cfg):
    """Render the example's scene: the camera of the commanded base, joints and hand-eye."""
    robot = bp.example_robot("youbot")
    x, y, yaw = loc_cfg["base"]["commanded"]
    base = np.eye(4)
    base[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    base[:2, 3] = [x, y]
    q = np.array(loc_cfg["arm"]["joints"])
    ref_from_camera = base @ robot["chain"].fk(q) @ robot["hand_from_camera"]
    img = bp.render_target(BOLT_CM / 100, bp.Sensor.paper(), 17.5, 1.0, ref_from_camera, supersample=0, noise_sigma=2.0)
    return img, q, base


def config_dict():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    return tomllib.loads(CONFIG.read_text())


def test_locator_from_file_and_dict_agree():
    cfg = config_dict()
    img, q, base = demo_frame(cfg)
    for source in (str(CONFIG), CONFIG, cfg):
        loc = bp.Locator(source)
        assert loc.dof == 5
        res = loc.locate(img, q)
        np.testing.assert_allclose(res.base_pose[:3, 3], base[:3, 3], atol=5e-4)
        assert res.base_covariance.shape == (6, 6)
        assert res.vertices.shape == (6, 2)
        x, y, yaw = res.planar
        assert (x, y) == pytest.approx((base[0, 3], base[1, 3]), abs=5e-4)
        dx, dy, dyaw = res.correction
        assert abs(dx) < 5e-4 and abs(dy) < 5e-4
        assert res.camera.focal_mm == 17.5  # known intrinsics in this config
        assert set(res.out_of_plane) == {"dz", "roll", "pitch", "tilt"}
        assert all(s >= 0 for s in res.planar_std)


def test_locator_errors_name_the_field():
    cfg = config_dict()
    with pytest.raises(bp.ConfigError, match="bogus"):
        bp.Locator({**cfg, "bogus": 1})
    bad = {**cfg, "arm": {**cfg["arm"], "builtin": "pr2"}}
    with pytest.raises(bp.ConfigError, match="arm.builtin"):
        bp.Locator(bad)
    with pytest.raises(bp.ConfigError, match="nope.toml"):
        bp.Locator("nope.toml")
    with pytest.raises(TypeError):
        bp.Locator(3.5)
    loc = bp.Locator(cfg)
    img, q, _ = demo_frame(cfg)
    with pytest.raises(bp.InvalidInputError, match="5 moving joints"):
        loc.locate(img, q[:4])
    with pytest.raises(bp.NotFoundError):
        loc.locate(np.full((494, 768), 30, np.uint8), q)
