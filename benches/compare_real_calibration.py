"""Section 7 of ``benches/compare.py``: multi-image calibration on real photos.

OpenCV's sample chessboard photos (two 640x480 cameras, 13 views each,
``tests/data/real/opencv/``), OpenCV's own corners (``chessboard_corners_opencv.json``),
through ``bp.calibrate_intrinsics(distortion="full")`` (principal point free) and
``cv2.calibrateCameraExtended`` (default flags: five coefficients k1 k2 p1 p2 k3, principal
point free, zero skew), on the same corners. The models are the same (OpenCV's radial-
tangential distortion on the normalised point, then K), so the values must agree; the
standard deviations are each library's own (both from the residual σ). Times are medians
of interleaved repeats (``time_interleaved`` of compare.py), the load average is read
before and after.

Run alone: ``python benches/compare.py --only real-calibration [--out OUT.md]``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import cv2
import numpy as np

import basepose as bp

REAL = Path(__file__).resolve().parents[1] / "tests" / "data" / "real" / "opencv"
# The files carry no pixel pitch; pixel results (K, RMS) do not depend on it.
SENSOR = bp.Sensor(640, 480, 0.006, 0.006)


def load_views(camera: str):
    corners = json.loads((REAL / "chessboard_corners_opencv.json").read_text())
    ref = json.loads((REAL / "calibration_opencv.json").read_text())
    cols, rows = corners["pattern"]
    sq = corners["square_mm"]
    board = np.array([[c * sq, r * sq, 0.0] for r in range(rows) for c in range(cols)])
    names = ref["cameras"][camera]["images"]
    return board, [np.array(corners["images"][n], dtype=float) for n in names]


def loadavg() -> str:
    try:
        return " / ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "?"


def run(time_interleaved, repeat: int = 11):
    """Per camera: values, std, RMS and time of both; with the load before and after."""
    out = {"load_before": loadavg(), "cv_threads": cv2.getNumThreads(), "cameras": {}}
    for camera in ("left", "right"):
        board, pixels = load_views(camera)
        views = [(board, p) for p in pixels]
        obj32 = [board.astype(np.float32)] * len(pixels)
        img32 = [p.astype(np.float32).reshape(-1, 1, 2) for p in pixels]
        size = (640, 480)

        def bp_run():
            return bp.calibrate_intrinsics(views, SENSOR, distortion="full")

        def cv_run():
            return cv2.calibrateCameraExtended(obj32, img32, size, None, None)

        cal = bp_run()
        rms, K, dist, _, _, std_int, _, _ = cv_run()
        d = cal.distortion
        std = cal.std
        bp_vals = [cal.K[0, 0], cal.K[1, 1], cal.K[0, 2], cal.K[1, 2], *d]
        bp_std = [*cal.K_std, *std[2:7]]
        cv_vals = [K[0, 0], K[1, 1], K[0, 2], K[1, 2], *dist.ravel()[:5]]
        cv_std = list(std_int.ravel()[:9])
        times = time_interleaved({"basepose": lambda: bp_run(), "OpenCV": lambda: cv_run()}, 1, repeat=repeat,
                                 min_seconds=0.3)
        diff = max(abs(a - b) for a, b in zip(bp_vals[:4], cv_vals[:4]))
        out["cameras"][camera] = {
            "views": len(views),
            "bp": bp_vals,
            "bp_std": bp_std,
            "cv": cv_vals,
            "cv_std": cv_std,
            "bp_rms": cal.rms_px_all,
            "cv_rms": float(rms),
            "bp_time": times["basepose"],
            "cv_time": times["OpenCV"],
            "max_k_diff": diff,
        }
    out["load_after"] = loadavg()
    return out


NAMES = ["fx (px)", "fy (px)", "cx (px)", "cy (px)", "k1", "k2", "p1", "p2", "k3"]


def markdown(r, table, fmt_time) -> list[str]:
    md = ["\n## 7. Multi-image calibration on real photos (OpenCV's sample chessboards)\n"]
    md.append(
        "`bp.calibrate_intrinsics(views, sensor, distortion=\"full\")` (principal point free) against "
        "`cv2.calibrateCameraExtended` (default flags: k1 k2 p1 p2 k3, principal point free) on OpenCV's "
        "own corners of the 13 views per camera in `tests/data/real/opencv/` (9×6 inner corners, 25 mm). "
        "Same model, so the values agree; std are each library's own (σ from the residual). "
        f"OpenCV ran with {r['cv_threads']} threads, basepose with one. Times: medians of 11 interleaved "
        f"repeats; load average {r['load_before']} before, {r['load_after']} after (1 / 5 / 15 min; 2 cores "
        "shared with other work).\n"
    )
    for camera, c in r["cameras"].items():
        md.append(f"\n**{camera}** ({c['views']} views): RMS {c['bp_rms']:.5f} px (basepose) vs "
                  f"{c['cv_rms']:.5f} px (OpenCV); largest |Δ| of fx, fy, cx, cy {c['max_k_diff']:.2e} px; "
                  f"time {fmt_time(c['bp_time'])} vs {fmt_time(c['cv_time'])} "
                  f"({c['cv_time'] / c['bp_time']:.1f}× faster)\n")
        rows = []
        for k, name in enumerate(NAMES):
            rows.append([name, f"{c['bp'][k]:.6g}", f"{c['bp_std'][k]:.3g}", f"{c['cv'][k]:.6g}",
                         f"{c['cv_std'][k]:.3g}"])
        md.append(table(["parameter", "basepose", "std", "OpenCV", "std"], rows))
    return md


def target_row(r, fmt_time, verdict) -> list[str]:
    """The target row: ≥ 2× OpenCV's speed on both cameras, fx fy cx cy within 0.05 px."""
    cams = r["cameras"].values()
    speed = min(c["cv_time"] / c["bp_time"] for c in cams)
    diff = max(c["max_k_diff"] for c in cams)
    return ["real calibration: fx, fy, cx, cy within 0.05 px of calibrateCamera at ≥ 2× its speed (both cameras)",
            f"largest difference {diff:.2e} px; slowest speed-up {speed:.1f}×", verdict(diff < 0.05 and speed >= 2.0)]
