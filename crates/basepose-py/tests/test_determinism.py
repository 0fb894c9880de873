"""Determinism from Python (issue #10, item 5): the batch calls, which split their frames
over the machine's cores (``basepose._basepose`` releases the GIL; there is no ``threads=``
argument), give bit-identical results to one call per frame and to a repeated call."""

import numpy as np

import basepose as bp
from conftest import BOLT_CM, paper_pose, project_numpy

SENSOR = bp.Sensor.paper()


def frames(m, seed):
    rng = np.random.default_rng(seed)
    H = paper_pose(150.0, (0.0, -18.0, 33.6))
    px = project_numpy(BOLT_CM, H, 17.5, 1.0, 0.0085, 0.0098, 384.0, 247.0)
    return px[None] + rng.normal(0.0, 0.25, size=(m, 6, 2))


def fields(est):
    return (est.focal_mm, est.scale, est.pose.tobytes(), est.covariance.tobytes(), est.rms_px)


def test_estimate_camera_batch_matches_single_calls_bit_for_bit():
    px = frames(33, 1)
    for kw in ({}, {"focal_mm": 17.5, "scale": 1.0, "sigma_px": 0.25}):
        batch = bp.estimate_camera_batch(BOLT_CM, px, SENSOR, **kw)
        again = bp.estimate_camera_batch(BOLT_CM, px, SENSOR, **kw)
        single = [bp.estimate_camera(BOLT_CM, p, SENSOR, **kw) for p in px]
        assert [fields(e) for e in batch] == [fields(e) for e in single] == [fields(e) for e in again]


def test_fk_batch_matches_fk_bit_for_bit_above_the_parallel_threshold():
    chain = bp.example_robot("youbot")["chain"]
    rng = np.random.default_rng(2)
    lo, hi = np.asarray(chain.lower), np.asarray(chain.upper)
    Q = lo + (hi - lo) * rng.random((5000, chain.dof))
    batch = chain.fk_batch(Q)
    assert batch.tobytes() == chain.fk_batch(Q).tobytes()
    assert batch.tobytes() == np.stack([chain.fk(q) for q in Q]).tobytes()


def test_detect_hexagon_batch_matches_single_calls_bit_for_bit():
    H = paper_pose(150.0, (0.0, -18.0, 33.6))
    images = [bp.render_target(BOLT_CM, SENSOR, 17.5, 1.0, H, noise_sigma=2.0, seed=s) for s in range(5)]
    batch = bp.detect_hexagon_batch(images)
    single = [bp.detect_hexagon(im) for im in images]
    assert [b.tobytes() for b in batch] == [s.tobytes() for s in single]
    assert [b.tobytes() for b in bp.detect_hexagon_batch(images)] == [s.tobytes() for s in single]
