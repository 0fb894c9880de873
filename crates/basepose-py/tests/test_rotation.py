import numpy as np
import pytest

import basepose as bp
from conftest import rot_x, rot_z


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_euler_zyz_is_the_papers_eq1():
    rng = np.random.default_rng(0)
    for _ in range(50):
        R = bp.from_rotation_vector(rng.normal(size=3))
        a, b, g = bp.euler_zyz(R)
        # eq. 1 by hand
        assert a == pytest.approx(np.arctan2(R[1, 2], R[0, 2]))
        assert b == pytest.approx(np.arctan2(np.hypot(R[2, 0], R[2, 1]), R[2, 2]))
        assert g == pytest.approx(np.arctan2(R[2, 1], -R[2, 0]))
        np.testing.assert_allclose(rot_z(a) @ rot_y(b) @ rot_z(g), R, atol=1e-12)
        np.testing.assert_allclose(bp.from_euler_zyz(a, b, g), R, atol=1e-12)


def test_rpy_is_urdf_fixed_axis_xyz():
    r, p, y = 0.3, -0.4, 2.0
    R = rot_z(y) @ rot_y(p) @ rot_x(r)
    assert bp.rpy(R) == pytest.approx((r, p, y))
    np.testing.assert_allclose(bp.from_rpy(r, p, y), R, atol=1e-15)


def test_quaternion_and_rotvec_round_trip():
    R = rot_z(np.pi / 2)
    q = bp.quat_xyzw(R)
    np.testing.assert_allclose(q, [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(bp.from_quat_xyzw(q), R, atol=1e-12)
    np.testing.assert_allclose(bp.rotation_vector(R), [0, 0, np.pi / 2], atol=1e-12)
    np.testing.assert_allclose(bp.from_rotation_vector([0, 0, np.pi / 2]), R, atol=1e-12)
    np.testing.assert_allclose(bp.nearest_rotation(R * 1.1), R, atol=1e-12)


def test_rotation_arguments_are_checked():
    with pytest.raises(bp.BaseposeError, match="rotation"):
        bp.euler_zyz(np.eye(3) * 2)
    with pytest.raises(bp.BaseposeError, match="rotation.*shape"):
        bp.rpy(np.eye(4))
    with pytest.raises(bp.BaseposeError, match="quat_xyzw"):
        bp.from_quat_xyzw([0, 0, 0, 0])
    with pytest.raises(bp.BaseposeError, match="roll"):
        bp.from_rpy(np.nan, 0, 0)
