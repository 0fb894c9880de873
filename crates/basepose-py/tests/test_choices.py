"""Closed choices are enum classes whose members equal their string names: every function
takes either form with the same result, a wrong name raises InvalidInputError naming the
argument, a wrong type raises TypeError."""

import numpy as np
import pytest

import basepose as bp
from conftest import BOLT_CM, paper_pose

ENUMS = {
    bp.LineMethod: ["homogeneous", "paper", "planar"],
    bp.Loss: ["none", "huber", "cauchy"],
    bp.DistortionModel: ["radial", "radial+tangential", "full"],
    bp.Polarity: ["auto", "bright", "dark"],
    bp.Subpixel: ["edge-model", "gradient-lines", "none"],
    bp.DhConvention: ["classic", "modified"],
    bp.JointKind: ["revolute", "prismatic"],
    bp.HandEyeMethod: ["tsai", "park", "refined"],
}


@pytest.mark.parametrize("enum", list(ENUMS))
def test_members_equal_hash_and_print_as_their_names(enum):
    members = enum.members()
    assert [str(m) for m in members] == ENUMS[enum]
    for m in members:
        name = str(m)
        assert m == name and name == m and m.value == name
        assert hash(m) == hash(name)
        assert {name: 1}[m] == 1
        assert enum.from_name(name) is not None and enum.from_name(name) == m
        assert enum.from_name(name.upper()) == m  # names are case-insensitive
        assert repr(m).startswith(enum.__name__ + ".")
        assert getattr(enum, repr(m).split(".")[1]) == m
        assert all((m == o) == (o is m or str(o) == name) for o in members)
        assert m != "no-such-name" and m != 3
    with pytest.raises(bp.InvalidInputError, match="name: \"no-such-name\" is not one of"):
        enum.from_name("no-such-name")


def test_solve_and_estimate_take_either_form(paper_scene):
    pts, px, _ = paper_scene
    s = bp.Sensor.paper()
    for method in ["homogeneous", "paper"]:
        by_name = bp.solve_lines(pts, px, s, method=method)
        by_enum = bp.solve_lines(pts, px, s, method=bp.LineMethod.from_name(method))
        assert by_name.method == method and by_enum.method == bp.LineMethod.from_name(method)
        np.testing.assert_array_equal(by_name.pose, by_enum.pose)
    a = bp.estimate_camera(pts, px, s, loss="huber", loss_scale_px=2.0)
    b = bp.estimate_camera(pts, px, s, loss=bp.Loss.HUBER, loss_scale_px=2.0)
    np.testing.assert_array_equal(a.pose, b.pose)
    with pytest.raises(bp.InvalidInputError, match="loss: \"hubber\" is not one of"):
        bp.estimate_camera(pts, px, s, loss="hubber")
    with pytest.raises(bp.InvalidInputError, match="estimate_distortion"):
        bp.estimate_camera(pts, px, s, estimate_distortion="barrel")
    with pytest.raises(TypeError, match="method: expected LineMethod or str"):
        bp.solve_lines(pts, px, s, method=1)
    with pytest.raises(TypeError, match="loss: expected Loss or str"):
        bp.estimate_camera(pts, px, s, loss=bp.Polarity.DARK)


def test_render_and_detect_take_either_form():
    s = bp.Sensor.paper()
    H = paper_pose(150.0, (0.0, -18.0, 33.6))
    a = bp.render_target(BOLT_CM, s, 17.5, 1.0, H, supersample=0, polarity="dark")
    b = bp.render_target(BOLT_CM, s, 17.5, 1.0, H, supersample=0, polarity=bp.Polarity.DARK)
    np.testing.assert_array_equal(a, b)
    v1, report = bp.detect_hexagon(a, polarity="dark", subpixel="gradient-lines", return_report=True)
    v2 = bp.detect_hexagon(a, polarity=bp.Polarity.DARK, subpixel=bp.Subpixel.GRADIENT_LINES)
    np.testing.assert_array_equal(v1, v2)
    assert report["polarity"] == bp.Polarity.DARK and report["polarity"] == "dark"
    with pytest.raises(bp.InvalidInputError, match="rendering needs"):
        bp.render_target(BOLT_CM, s, 17.5, 1.0, H, polarity=bp.Polarity.AUTO)
    with pytest.raises(bp.InvalidInputError, match="subpixel: \"edge\" is not one of"):
        bp.detect_hexagon(a, subpixel="edge")


def test_dh_table_takes_either_form():
    rows = [
        {"a": 0.1, "alpha": 0.5, "d": 0.2, "theta": 0.0},
        {"a": 0.3, "alpha": 0.0, "d": 0.0, "theta": 0.1, "kind": bp.JointKind.PRISMATIC},
    ]
    named = [dict(r, kind=str(r.get("kind", "revolute"))) for r in rows]
    q = [0.3, 0.05]
    for conv in ["classic", "modified"]:
        a = bp.SerialChain.from_dh(rows, convention=conv).fk(q)
        b = bp.SerialChain.from_dh(named, convention=bp.DhConvention.from_name(conv)).fk(q)
        np.testing.assert_array_equal(a, b)
    with pytest.raises(bp.InvalidInputError, match=r"rows\[1\].kind: \"slider\" is not one of"):
        bp.SerialChain.from_dh([rows[0], dict(rows[1], kind="slider")])
