"""calibrate_intrinsics_from_images on OpenCV's real sample photos: the same K as
cv2.calibrateCamera on OpenCV's corners, images without the board reported, bad input named."""

import json
import pathlib

import numpy as np
import pytest

import basepose as bp

REAL = pathlib.Path(__file__).resolve().parents[3] / "tests" / "data" / "real"


def test_left_photos_match_opencv_and_report_the_image_without_a_board():
    photos = sorted((REAL / "opencv").glob("left*.jpg"))
    no_board = REAL / "apriltag" / "33369213973_9d9bb4cc96_c.jpg"
    board = bp.Target.chessboard(9, 6, 0.025)
    cal, used, rejected = bp.calibrate_intrinsics_from_images(photos + [no_board], board, distortion="full")
    assert used == list(range(len(photos)))
    assert list(rejected) == [len(photos)]
    cv = json.loads((REAL / "opencv" / "calibration_opencv.json").read_text())["cameras"]["left"]
    k = cal.K
    # basepose's own corners (within 0.01 px RMS of OpenCV's), so a little apart from OpenCV's K.
    np.testing.assert_allclose([k[0, 0], k[1, 1], k[0, 2], k[1, 2]], [cv["fx"], cv["fy"], cv["cx"], cv["cy"]], atol=0.05)
    assert len(cal.rms_px) == len(photos)


def test_no_image_with_the_target_names_every_image():
    images = [np.zeros((60, 80), np.uint8), np.full((60, 80), 200, np.uint8)]
    with pytest.raises(bp.NotFoundError, match=r"images\[0\].*images\[1\]"):
        bp.calibrate_intrinsics_from_images(images, bp.Target.chessboard(9, 6, 0.025))
    with pytest.raises(bp.InvalidInputError, match="images"):
        bp.calibrate_intrinsics_from_images([], bp.Target.chessboard(9, 6, 0.025))
