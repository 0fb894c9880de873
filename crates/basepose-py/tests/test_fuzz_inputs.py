"""Hypothesis: random shapes, dtypes, NaN, inf, huge values and empty arrays into every
public function raise BaseposeError (or TypeError for wrong types) and never crash the
interpreter or return non-finite numbers."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import basepose as bp
from conftest import BOLT_CM, paper_pose

SENSOR = bp.Sensor.paper()
H150 = paper_pose(150.0, (0.0, -18.0, 33.6))
CHAIN = bp.example_robot("youbot")["chain"]

floats = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from([0.0, 1e300, -1e300, 1e-300])
shapes = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=8)
arrays = (
    hnp.arrays(dtype=st.sampled_from([np.float64, np.float32]), shape=shapes,
               elements=st.floats(allow_nan=True, allow_infinity=True, width=32))
    | hnp.arrays(dtype=st.sampled_from([np.int64, np.uint8]), shape=shapes)
)
CFG = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def finite_result(out):
    """Every float that comes back is finite."""
    if isinstance(out, np.ndarray):
        assert np.all(np.isfinite(out)), out
    elif isinstance(out, (tuple, list)):
        for o in out:
            finite_result(o)
    elif isinstance(out, float):
        assert np.isfinite(out)


def call(fn, *args, **kw):
    try:
        out = fn(*args, **kw)
    except (bp.BaseposeError, TypeError):
        return None
    return out


@CFG
@given(pts=arrays, px=arrays)
def test_solvers_on_random_arrays(pts, px):
    for fn in (bp.solve_lines, bp.estimate_camera):
        est = call(fn, pts, px, SENSOR)
        if est is not None:
            finite_result((est.focal_mm, est.scale, est.pose, est.rms_px))
    call(bp.estimate_camera_batch, pts, px, SENSOR)


@CFG
@given(px=hnp.arrays(np.float64, (6, 2), elements=floats))
def test_estimate_on_random_pixels(px):
    est = call(bp.estimate_camera, BOLT_CM, px, SENSOR)
    if est is not None:
        finite_result((est.focal_mm, est.scale, est.pose))
        if est.covariance is not None:
            finite_result(est.covariance)


@CFG
@given(f=floats, s=floats, sigma=floats, H=hnp.arrays(np.float64, (4, 4), elements=floats))
def test_projection_crlb_render_on_random_scalars(f, s, sigma, H):
    call(bp.project_points, BOLT_CM, SENSOR, f, s, H)
    out = call(bp.crlb, BOLT_CM, SENSOR, f, s, H150, sigma)
    if out is not None:
        finite_result(out)
    call(bp.locate_base, H, H150, H150)
    call(bp.planar_pose, H)
    call(bp.euler_zyz, H[:3, :3])
    call(bp.rpy, H[:3, :3])


@CFG
@given(q=arrays)
def test_fk_on_random_joints(q):
    out = call(CHAIN.fk, q)
    if out is not None:
        finite_result(out)
    out = call(CHAIN.fk_batch, q)
    if out is not None:
        finite_result(out)
    call(CHAIN.jacobian, q)


@settings(max_examples=40, deadline=None)
@given(img=hnp.arrays(np.uint8, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=64)))
def test_detect_on_random_images(img):
    out = call(bp.detect_hexagon, img)
    if out is not None:
        finite_result(out)


@settings(max_examples=60, deadline=None)
@given(data=st.binary(max_size=512))
def test_decode_random_bytes(data):
    call(bp.decode_image_bytes, data)


@pytest.mark.parametrize("bad", ["x", None, object(), [[1, 2], [3]]])
def test_wrong_types_raise_type_or_basepose_error(bad):
    with pytest.raises((TypeError, bp.BaseposeError)):
        bp.solve_lines(bad, bad, SENSOR)
    with pytest.raises((TypeError, bp.BaseposeError)):
        CHAIN.fk(bad)
