"""Shared fixtures: the paper's scene (SPEC §5) built with numpy only, so the tests compare
basepose against an independent computation."""

import numpy as np
import pytest

BOLT_CM = np.array(
    [[0, 4, 0.42], [-4, 3, 0.42], [-5, -2, 0.32], [-1, -4, 0.4], [3, -3, 0.4], [4, 2, 0.25]],
    dtype=float,
)
# Table 3: (rotation about x in degrees, true camera centre in cm).
PAPER_VIEWS = [
    (155.0, (0.0, -17.4, 40.5)),
    (150.0, (0.0, -18.0, 33.6)),
    (145.0, (0.0, -17.0, 33.0)),
    (144.0, (0.0, -20.6, 30.4)),
    (140.0, (0.0, -19.3, 24.2)),
]


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pose(R, T):
    H = np.eye(4)
    H[:3, :3] = R
    H[:3, 3] = T
    return H


def paper_pose(angle_deg, centre):
    return pose(rot_x(-np.radians(angle_deg)), centre)


def project_numpy(points, ref_from_camera, focal_mm, scale, dx, dy, cx, cy):
    """SPEC §2 by hand: P_c = R^T (P_r - T), X = S f x/z, Y = f y/z, pixel = X/dx + cx."""
    R, T = ref_from_camera[:3, :3], ref_from_camera[:3, 3]
    pc = (points - T) @ R
    xbar = scale * focal_mm * pc[:, 0] / pc[:, 2]
    ybar = focal_mm * pc[:, 1] / pc[:, 2]
    return np.stack([xbar / dx + cx, ybar / dy + cy], axis=1)


@pytest.fixture
def paper_scene():
    H = paper_pose(150.0, (0.0, -18.0, 33.6))
    px = project_numpy(BOLT_CM, H, 17.5, 1.0, 0.0085, 0.0098, 384.0, 247.0)
    return BOLT_CM.copy(), px, H
