#!/usr/bin/env python3
"""Writes the committed seed corpora fuzz/seeds/<target>/ from the repository's own data
(the example URDFs and configs, the test images) in the byte layouts that
basepose_core::fuzzing decodes. Rerun after changing a layout: python3 fuzz/make_seeds.py"""
import json
import pathlib
import re
import struct

root = pathlib.Path(__file__).resolve().parent.parent
seeds = root / "fuzz" / "seeds"


def write(target, name, data):
    d = seeds / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(bytes(data))


# solvers: view, n, 3n point tags, 2n pixel tags, sensor, method, f, S, mode, ...
def solver_seed(view, n, method, mode, pixel_noise=False, sensor_tag=1):
    b = [view, n]
    b += [0] * (3 * n)
    for k in range(2 * n):
        if pixel_noise:  # tag 3: base + i16/256
            b += [3] + list(struct.pack("<h", ((k * 37) % 129) - 64))
        else:
            b += [0]
    b += [sensor_tag, method, 0, 0, mode]
    if mode & 4:
        b += [0]
    b += [1, 0, 0, 0, 0, 0, 0, 0]  # pose near the truth (tags 0), sigma, fix
    return b


write("solvers", "exact_homogeneous", solver_seed(1, 6, 0, 0))
write("solvers", "noisy_fixed_fs", solver_seed(1, 6, 0, 3 | 4, pixel_noise=True))
write("solvers", "paper_form", solver_seed(0, 6, 1, 0))
write("solvers", "planar_distortion", solver_seed(4, 12, 2, 8 | 16 | 32, pixel_noise=True))
write("solvers", "five_points", solver_seed(2, 5, 0, 1))

# urdf: base index, tip index, 16 joint bytes, URDF text.
for urdf in sorted((root / "crates/basepose-core/data/robots").glob("*.urdf")):
    text = urdf.read_text()
    links = re.findall(r'<link[^>]*?name="([^"]*)"', text)
    for base, tip in [("base_link", "camera_link"), (links[0], links[-1])]:
        if base in links and tip in links:
            q = [1, 2, 3, 0, 1, 2, 3, 0] * 2
            write("urdf", f"{urdf.stem}_{base}_{tip}", [links.index(base), links.index(tip)] + q + list(text.encode()))

# config: flag (odd = JSON), text, NUL, numbers for joints and pixels (all tags 0).
for cfg in sorted((root / "examples").glob("*.toml")):
    text = cfg.read_text()
    write("config", cfg.stem, [0] + list(text.encode()) + [0] + [0] * 32)
write("config", "builtin_json", [1] + list(json.dumps({
    "camera": {"width": 768, "height": 494, "dx": 0.0085, "dy": 0.0098, "focal_mm": 17.5, "scale": 1.0},
    "target": {"units": "cm", "points": [[0, 4, 0.42], [-4, 3, 0.42], [-5, -2, 0.32], [-1, -4, 0.4], [3, -3, 0.4], [4, 2, 0.25]]},
    "arm": {"builtin": "youbot"},
}).encode()))

# image: flag byte, then the image bytes.
for png in sorted((root / "tests/data").glob("*.png")):
    write("image", png.stem, [0] + list(png.read_bytes()))


def hexagon_pgm(w, h, cx, cy, r, fg, bg):
    import math
    verts = [(cx + r * math.cos(a), cy + 0.8 * r * math.sin(a)) for a in [k * math.pi / 3 + 0.2 for k in range(6)]]

    def inside(x, y):
        s = 0
        for i in range(6):
            (x0, y0), (x1, y1) = verts[i], verts[(i + 1) % 6]
            s += (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0) > 0
        return s in (0, 6)

    px = bytearray()
    for row in range(h):
        for col in range(w):
            cov = sum(inside(col - 0.375 + 0.25 * i, row - 0.375 + 0.25 * j) for i in range(4) for j in range(4)) / 16
            px.append(round(bg + (fg - bg) * cov))
    return f"P5\n{w} {h}\n255\n".encode() + bytes(px)


write("image", "small_bright_pgm", [0] + list(hexagon_pgm(64, 48, 31.0, 23.5, 16, 220, 30)))
write("image", "small_dark_pgm", [2] + list(hexagon_pgm(48, 40, 24.0, 19.0, 13, 20, 200)))


# multiview: views, flags, 18 point tags; per view 5 × (limit choice, tag), 12 pixel tags,
# pose; sensor, [σ], [5 distortion tags], LM, calibrate mode, hand-eye method, 2 hand-eye
# option tags, 2 intrinsics tags, start pose, hand_from_camera pose, fuse flags, covariance
# tag, [fuse options], plan flags, f, S, margin, [yaw], samples, seed, starts, min_step,
# ref_from_base pose. Layout of basepose_core::fuzzing::multiview.
DOF = 5


def multiview_seed(views, flags, mode, method, fuse_flags, plan_flags, samples=40, starts=2, noisy=False):
    b = [views - 1, flags] + [0] * 18
    for v in range(views):
        b += [0, 0] * DOF
        for k in range(12):
            if noisy:  # tag 3: base + i16/256 px
                b += [3] + list(struct.pack("<h", ((k * 37 + v * 11) % 129) - 64))
            else:
                b += [0]
        b += [0]
    b += [1]  # the paper's sensor
    b += [0] if flags & 1 else []
    b += [0] * 5 if flags & 2 else []
    b += [0, mode, method, 0, 0, 0, 0, 0, 0, fuse_flags, 0]
    b += [0] if fuse_flags & 1 else []
    b += [0] if fuse_flags & 2 else []
    b += [0] * DOF if fuse_flags & 4 else []
    b += [0] if fuse_flags & 16 else []
    b += [plan_flags, 0, 0, 0] + ([0] if plan_flags & 4 else []) + [samples, 1, starts, 0, 0]
    return b


write("multiview", "one_view_exact", multiview_seed(1, 0, 0, 0, 0, 1))
write("multiview", "four_views_exact", multiview_seed(4, 0, 0, 1, 1 | 2 | 16 | 32, 2))
write("multiview", "four_views_noisy_refined", multiview_seed(4, 1, 2, 2, 4 | 8 | 16, 3 | 8, noisy=True))
write("multiview", "three_views_noisy_given_distortion", multiview_seed(3, 1 | 2 | 4, 1 | 0x80, 2, 32, 2 | 4, noisy=True))
write("multiview", "two_views_noisy_paper_lines", multiview_seed(2, 1, 0x10, 0, 1 | 2, 1, noisy=True))
