//! The bodies of the fuzz targets (issue #10), shared by the cargo-fuzz crate in `fuzz/`
//! (nightly, libFuzzer) and the stable regression test `tests/fuzz_seeds.rs` of this crate, which runs
//! them over the committed seed corpora and every fixed crash file.
//!
//! Each body takes arbitrary bytes, decodes them into the arguments of one entry point
//! and calls it. The contract checked: no panic, no hang, no huge allocation, and every
//! `Ok` result is finite (a NaN or an infinity in a returned pose, intrinsic or RMS is a
//! bug, reported by a panic here so that the fuzzer keeps the input). Errors are fine.
//!
//! Numbers are decoded by [`ByteReader`]: a tag byte chooses between a small value, a
//! perturbation of a valid scene and the raw IEEE bits, so that the fuzzer reaches the
//! solvers' insides and not only their input checks.
// These functions exist to panic on a broken contract: that is how libFuzzer learns of it.
#![allow(clippy::panic)]

use std::path::Path;
use std::sync::OnceLock;

use nalgebra::{Vector2, Vector3};

use basepose_config::Config;
use basepose_core::camera::{Distortion, Intrinsics, Sensor};
use basepose_core::geometry::pose::Pose;
use basepose_core::image::gray::decode_image;
use basepose_core::image::hexagon::{
    detect_hexagon, lines_estimator, match_vertices, DetectOptions, MatchOptions, Subpixel,
};
use basepose_core::image::render::Polarity;
use basepose_core::multiview::calibrate::{calibrate_intrinsics, CalibrateOptions, CalibrationView, NormalSolver};
use basepose_core::multiview::fuse::{locate_base_multi, FuseOptions};
use basepose_core::multiview::handeye::{
    calibrate_hand_eye, calibrate_hand_eye_refined, calibrate_hand_eye_with, HandEyeCalibration, HandEyeMethod,
    HandEyeOptions, HandEyeView,
};
use basepose_core::multiview::plan::{plan_views, PlanOptions};
use basepose_core::robot::kinematics::{FkOptions, SerialChain};
use basepose_core::solve::lines::{solve_lines, CameraEstimate, LineMethod, LineOptions};
use basepose_core::solve::refine::{estimate_camera, DistortionMode, EstimateOptions, LmOptions, RobustLoss};
use basepose_core::synth::scene::{paper_bolt, ArmScene, Scene, SceneRng};

/// A fuzz target: its name and its body.
pub type Target = (&'static str, fn(&[u8]));

/// The fuzz targets, by the name of their `fuzz/fuzz_targets/<name>.rs` and of their seed
/// directory `fuzz/seeds/<name>/`.
pub const TARGETS: [Target; 5] = [
    ("solvers", solvers),
    ("urdf", urdf),
    ("config", config),
    ("image", image),
    ("multiview", multiview),
];

/// Reads numbers from fuzz bytes; past the end every read gives zero.
#[derive(Debug, Clone)]
pub struct ByteReader<'a> {
    data: &'a [u8],
}

impl<'a> ByteReader<'a> {
    /// A reader over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// Whether the bytes are used up.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The bytes not read yet (and nothing more will be read).
    pub fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.data)
    }

    /// One byte.
    pub fn u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((&b, rest)) => {
                self.data = rest;
                b
            }
            None => 0,
        }
    }

    /// Two bytes, little-endian.
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }

    /// Eight bytes as the raw bits of an f64 (any NaN, infinity, subnormal).
    pub fn f64_bits(&mut self) -> f64 {
        let mut b = [0u8; 8];
        for v in &mut b {
            *v = self.u8();
        }
        f64::from_bits(u64::from_le_bytes(b))
    }

    /// A number near `base`: the tag byte chooses the base itself, a small relative or
    /// absolute offset, a special value or the raw bits.
    pub fn f64_near(&mut self, base: f64) -> f64 {
        match self.u8() % 8 {
            0 | 1 => base,
            2 => base * (1.0 + f64::from(self.u16() as i16) * 1e-5),
            3 => base + f64::from(self.u16() as i16) / 256.0,
            4 => f64::from(self.u16() as i16) / 64.0,
            5 => [
                0.0,
                -0.0,
                1e-300,
                -1e-300,
                1e300,
                -1e300,
                f64::MIN_POSITIVE,
                f64::EPSILON,
            ][usize::from(self.u8() % 8)],
            6 => [
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::MAX,
                f64::MIN,
                1e-12,
                1e12,
                1e154,
            ][usize::from(self.u8() % 8)],
            _ => self.f64_bits(),
        }
    }
}

fn finite(values: impl IntoIterator<Item = f64>) -> bool {
    values.into_iter().all(f64::is_finite)
}

fn pose_values(p: &Pose) -> impl Iterator<Item = f64> + '_ {
    p.rotation.iter().chain(p.translation.iter()).copied()
}

/// Panics unless every number of an `Ok` camera estimate is finite (covariances may hold
/// huge variances for unobservable directions, but never NaN).
pub fn check_estimate(what: &str, e: &CameraEstimate) {
    let i = &e.intrinsics;
    let scalars = [i.focal_mm, i.scale, e.rms_px];
    assert!(
        finite(
            scalars
                .into_iter()
                .chain(i.distortion.to_opencv())
                .chain(pose_values(&e.ref_from_camera))
        ),
        "{what}: non-finite estimate {e:?}"
    );
    assert!(
        e.singular_values.iter().all(|v| !v.is_nan()),
        "{what}: NaN singular value {e:?}"
    );
    if let Some(c) = &e.covariance {
        assert!(c.iter().all(|v| !v.is_nan()), "{what}: NaN in the covariance {c:?}");
    }
    if let Some(c) = &e.full_covariance {
        assert!(c.iter().all(|v| !v.is_nan()), "{what}: NaN in the full covariance");
    }
    assert!(
        !e.observability.focal_rel_std_per_px.is_nan(),
        "{what}: NaN observability"
    );
    assert!(!e.observability.scale_std_per_px.is_nan(), "{what}: NaN observability");
}

/// A sensor: the paper's, or one with decoded size, pitch and centre.
fn sensor(r: &mut ByteReader) -> Sensor {
    let paper = Sensor::paper();
    if !r.u8().is_multiple_of(4) {
        return paper;
    }
    let (w, h) = (u32::from(r.u16()), u32::from(r.u16()));
    let (dx, dy) = (r.f64_near(paper.dx), r.f64_near(paper.dy));
    let (cx, cy) = (r.f64_near(paper.cx), r.f64_near(paper.cy));
    Sensor::with_centre(w, h, dx, dy, cx, cy).unwrap_or(paper)
}

fn pose_near(r: &mut ByteReader, base: &Pose) -> Pose {
    if r.u8().is_multiple_of(2) {
        return *base;
    }
    let rv = base.rotation_vector();
    let rv = Vector3::new(r.f64_near(rv.x), r.f64_near(rv.y), r.f64_near(rv.z));
    let t = &base.translation;
    let t = Vector3::new(r.f64_near(t.x), r.f64_near(t.y), r.f64_near(t.z));
    if !finite(rv.iter().chain(t.iter()).copied()) {
        return *base;
    }
    Pose::from_rotation_vector(rv, t)
}

/// The solvers on arbitrary numbers: points and pixels perturbed from one of the paper's
/// views (or raw), then `solve_lines` (every method), `estimate_camera` (f and S free,
/// fixed, distortion estimated), `crlb` and the linear PnP.
pub fn solvers(data: &[u8]) {
    let mut r = ByteReader::new(data);
    let Ok(scene) = Scene::paper(usize::from(r.u8() % 5)) else {
        return;
    };
    let n = usize::from(r.u8() % 13);
    let points: Vec<Vector3<f64>> = (0..n)
        .map(|k| {
            let p = scene.points[k % scene.points.len()] * (1.0 + (k / scene.points.len()) as f64);
            Vector3::new(r.f64_near(p.x), r.f64_near(p.y), r.f64_near(p.z))
        })
        .collect();
    let pixels: Vec<Vector2<f64>> = (0..n)
        .map(|k| {
            let q = scene.pixels[k % scene.pixels.len()];
            Vector2::new(r.f64_near(q.x), r.f64_near(q.y))
        })
        .collect();
    let sensor = sensor(&mut r);
    let method = [LineMethod::Homogeneous, LineMethod::Paper, LineMethod::Planar][usize::from(r.u8() % 3)];
    let line = LineOptions::default().with_method(method);
    if let Ok(e) = solve_lines(&points, &pixels, &sensor, &line) {
        check_estimate("solve_lines", &e);
    }

    let f = r.f64_near(scene.intrinsics.focal_mm);
    let s = r.f64_near(scene.intrinsics.scale);
    let mode = r.u8();
    let mut options = EstimateOptions::default().with_line(line);
    if mode & 1 != 0 {
        options.focal_mm = Some(f);
    }
    if mode & 2 != 0 {
        options.scale = Some(s);
    }
    if mode & 4 != 0 {
        options.sigma_px = Some(r.f64_near(0.25));
    }
    if mode & 8 != 0 {
        options.distortion = DistortionMode::Estimate {
            k1k2: true,
            tangential: mode & 16 != 0,
            k3: mode & 32 != 0,
        };
    } else if mode & 16 != 0 {
        let coeffs = [
            r.f64_near(-0.1),
            r.f64_near(0.01),
            r.f64_near(0.0),
            r.f64_near(0.0),
            r.f64_near(0.0),
        ];
        if let Ok(d) = Distortion::from_opencv(&coeffs) {
            options.distortion = DistortionMode::Given(d);
        }
    }
    if let Ok(e) = estimate_camera(&points, &pixels, &sensor, &options) {
        check_estimate("estimate_camera", &e);
    }

    let pose = pose_near(&mut r, &scene.ref_from_camera);
    if let Ok(intr) = Intrinsics::new(f, s) {
        let sigma = r.f64_near(0.25);
        let fix = r.u8().is_multiple_of(2);
        if let Ok(c) = basepose_core::solve::crlb::crlb(&points, &sensor, &intr, &pose, sigma, fix) {
            assert!(c.iter().all(|v| !v.is_nan()), "crlb: NaN in {c:?}");
        }
        if let Ok(p) = basepose_core::solve::pnp::solve_pose_linear(&points, &pixels, &sensor, &intr) {
            assert!(finite(pose_values(&p)), "solve_pose_linear: non-finite pose {p:?}");
        }
    }
}

/// The `name="..."` values of `<link ...>` elements, found by plain text search (so that
/// the fuzzer's edits of a URDF keep hitting real links).
fn link_names(xml: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find("<link") {
        rest = &rest[i + 5..];
        let Some(j) = rest.find("name=\"") else { break };
        let after = &rest[j + 6..];
        let Some(k) = after.find('"') else { break };
        out.push(&after[..k]);
        rest = &after[k..];
    }
    out
}

/// URDF text → `SerialChain::from_urdf_str` between two of its links → FK (tip and every
/// link frame), the Jacobian and the batch FK, with decoded joint values, limits checked
/// and unchecked. The first byte picks the base link, the second the tip link; the next
/// 16 bytes are joint values (two each, small or near a limit); the rest is the URDF.
pub fn urdf(data: &[u8]) {
    let mut r = ByteReader::new(data);
    let (bi, ti) = (usize::from(r.u8()), usize::from(r.u8()));
    let mut qr = ByteReader::new(r.rest());
    let text_bytes = if qr.data.len() > 16 { &qr.data[16..] } else { &[][..] };
    let Ok(xml) = std::str::from_utf8(text_bytes) else {
        return;
    };
    let links = link_names(xml);
    let pick = |i: usize| links.get(i % links.len().max(1)).copied().unwrap_or("base_link");
    let Ok(chain) = SerialChain::from_urdf_str(xml, pick(bi), pick(ti)) else {
        return;
    };
    let q: Vec<f64> = (0..chain.dof())
        .map(|j| {
            let (lo, hi) = (chain.lower()[j], chain.upper()[j]);
            match qr.u8() % 4 {
                0 => 0.0,
                1 if lo.is_finite() => lo,
                2 if hi.is_finite() => hi,
                _ => f64::from(qr.u8() as i8) / 16.0,
            }
        })
        .collect();
    for options in [FkOptions::default(), FkOptions::unchecked()] {
        if let Ok(p) = chain.base_from_tip_with(&q, &options) {
            assert!(finite(pose_values(&p)), "base_from_tip: non-finite {p:?}");
        }
        if let Ok(frames) = chain.link_frames_with(&q, &options) {
            assert!(frames.iter().all(|p| finite(pose_values(p))), "link_frames: non-finite");
        }
        if let Ok(j) = chain.jacobian_with(&q, &options) {
            assert!(finite(j.iter().copied()), "jacobian: non-finite {j:?}");
        }
        let rows: Vec<f64> = q.iter().chain(q.iter()).copied().collect();
        if let Ok(poses) = chain.fk_batch_with(&rows, &options) {
            assert!(poses.iter().all(|p| finite(pose_values(p))), "fk_batch: non-finite");
        }
    }
}

/// Config text (TOML, or JSON when the first byte is odd) → `Config::parse` →
/// `locator()`, then `locate_pixels` with the target's pixels from the decoded bytes
/// that follow a NUL. A `urdf` path in the config is replaced by the repository's youBot
/// URDF: the fuzzer must not read arbitrary files (`/dev/zero` never ends).
pub fn config(data: &[u8]) {
    let Some((&flag, rest)) = data.split_first() else {
        return;
    };
    let (text, tail) = match rest.iter().position(|&b| b == 0) {
        Some(i) => (&rest[..i], &rest[i + 1..]),
        None => (rest, &[][..]),
    };
    let Ok(text) = std::str::from_utf8(text) else {
        return;
    };
    let source = Path::new("<fuzz>");
    let Ok(mut cfg) = Config::parse(text, flag % 2 == 1, source) else {
        return;
    };
    if let Some(arm) = cfg.arm.as_mut() {
        if arm.urdf.is_some() {
            arm.urdf = None;
            arm.builtin = Some("youbot".into());
        }
    }
    let Ok(locator) = cfg.locator(source) else {
        return;
    };
    let mut r = ByteReader::new(tail);
    let joints: Vec<f64> = match &cfg.arm.as_ref().and_then(|a| a.joints.clone()) {
        Some(q) => q.iter().map(|&v| r.f64_near(v)).collect(),
        None => (0..locator.chain().dof()).map(|_| r.f64_near(0.0)).collect(),
    };
    let pixels: Vec<Vector2<f64>> = (0..locator.target_points().len())
        .map(|_| Vector2::new(r.f64_near(384.0), r.f64_near(247.0)))
        .collect();
    if let Ok(loc) = locator.locate_pixels(&pixels, &joints) {
        assert!(
            finite(pose_values(&loc.ref_from_base)),
            "locate_pixels: non-finite base pose {loc:?}"
        );
        check_estimate("locate_pixels", &loc.camera);
    }
}

/// Image bytes → `decode_image` → `detect_hexagon` (options from the first byte) →
/// `match_vertices` with the linear estimator on the paper's bolt → `estimate_camera` on
/// the matched pixels.
pub fn image(data: &[u8]) {
    let Some((&flags, bytes)) = data.split_first() else {
        return;
    };
    let Ok(img) = decode_image(bytes) else {
        return;
    };
    let options = DetectOptions::default()
        .with_polarity([Polarity::Auto, Polarity::Bright, Polarity::Dark][usize::from(flags % 3)])
        .with_subpixel([Subpixel::EdgeModel, Subpixel::GradientLines, Subpixel::None][usize::from((flags / 3) % 3)])
        .with_min_area_px(if flags & 0x80 != 0 { 4.0 } else { 64.0 });
    let Ok(det) = detect_hexagon(&img, &options) else {
        return;
    };
    assert!(
        det.vertices.len() == 6,
        "detect_hexagon: {} vertices",
        det.vertices.len()
    );
    assert!(
        finite(det.vertices.iter().flat_map(|v| [v.x, v.y])),
        "detect_hexagon: non-finite vertex {:?}",
        det.vertices
    );
    let sensor = Sensor::with_centre(
        img.width,
        img.height,
        0.0085,
        0.0098,
        f64::from(img.width) / 2.0,
        f64::from(img.height) / 2.0,
    )
    .unwrap_or(Sensor::paper());
    let bolt = paper_bolt();
    let Ok(m) = match_vertices(&bolt, &det.vertices, lines_estimator(sensor), &MatchOptions::default()) else {
        return;
    };
    assert!(
        finite(pose_values(&m.ref_from_camera)),
        "match_vertices: non-finite pose"
    );
    if let Ok(e) = estimate_camera(&bolt, &m.pixels, &sensor, &EstimateOptions::default()) {
        check_estimate("estimate_camera (image)", &e);
    }
}

/// An arm scene and its views: (joints, view) pairs, the scene's own first.
type ArmViews = (ArmScene, Vec<(Vec<f64>, Scene)>);

/// The views of the `multiview` target: the youBot example arm reaching the paper's 150°
/// view, and three more arm configurations around it (base still), built once per process
/// (the reach is an iterative solve; the fuzzer must spend its time in the entry points).
fn youbot_views() -> Option<&'static ArmViews> {
    static VIEWS: OnceLock<Option<ArmViews>> = OnceLock::new();
    VIEWS
        .get_or_init(|| {
            let s = ArmScene::paper_150_youbot().ok()?;
            let views = s.views_around(&mut SceneRng::new(31), 4, 0.25, 30.0).ok()?;
            Some((s, views))
        })
        .as_ref()
}

/// Levenberg-Marquardt settings: the default, or a few decoded ones (iterations capped at
/// 30 so that one input runs in milliseconds).
fn lm_options(r: &mut ByteReader) -> LmOptions {
    let tag = r.u8();
    let mut lm = LmOptions::default();
    if tag & 1 == 0 {
        return lm;
    }
    lm.max_iterations = usize::from(r.u8() % 31);
    lm.cost_tolerance = r.f64_near(lm.cost_tolerance);
    lm.step_tolerance = r.f64_near(lm.step_tolerance);
    lm.initial_damping = r.f64_near(lm.initial_damping);
    lm.loss = match (tag >> 1) % 3 {
        0 => RobustLoss::None,
        1 => RobustLoss::Huber {
            scale_px: r.f64_near(1.0),
        },
        _ => RobustLoss::Cauchy {
            scale_px: r.f64_near(1.0),
        },
    };
    lm
}

/// Panics unless every number of an `Ok` hand-eye calibration is finite.
fn check_hand_eye(what: &str, c: &HandEyeCalibration) {
    let scalars = [c.rotation_residual_deg, c.translation_residual, c.axis_spread_deg];
    assert!(
        finite(
            pose_values(&c.hand_from_camera)
                .chain(pose_values(&c.ref_from_base))
                .chain(scalars)
                .chain(c.rms_px)
        ),
        "{what}: non-finite calibration {c:?}"
    );
    assert!(
        c.translation_singular_values.iter().all(|v| !v.is_nan()),
        "{what}: NaN singular value {c:?}"
    );
}

/// The multi-view entry points of issue #9 on decoded views of the youBot example:
/// `calibrate_intrinsics`, `calibrate_hand_eye` / `_with` / `_refined`,
/// `locate_base_multi` and `plan_views` (samples ≤ 200, k ≤ 3, starts ≤ 4).
///
/// Layout: the number of views (1 to 4) and a flag byte; the target points (3 tags each,
/// near the bolt in metres); per view the joints (a byte choosing the view's value, the
/// lower or the upper limit, then a tag near it), the pixels (2 tags each), the
/// `ref_from_camera` seen (pose tags); then the sensor, σ, the distortion, the LM
/// settings and each entry point's own options.
pub fn multiview(data: &[u8]) {
    let Some((arm, views)) = youbot_views() else {
        return;
    };
    let mut r = ByteReader::new(data);
    let n_views = 1 + usize::from(r.u8() % 4);
    let flags = r.u8();
    let points: Vec<Vector3<f64>> = arm
        .view
        .points
        .iter()
        .map(|p| Vector3::new(r.f64_near(p.x), r.f64_near(p.y), r.f64_near(p.z)))
        .collect();
    let (lo, hi) = (arm.chain.lower(), arm.chain.upper());
    let mut joints: Vec<Vec<f64>> = Vec::new();
    let mut pixels: Vec<Vec<Vector2<f64>>> = Vec::new();
    let mut ref_from_camera: Vec<Pose> = Vec::new();
    for (q, view) in views.iter().take(n_views) {
        joints.push(
            q.iter()
                .enumerate()
                .map(|(j, &v)| {
                    let base = match r.u8() % 4 {
                        1 => lo[j],
                        2 => hi[j],
                        _ => v,
                    };
                    r.f64_near(base)
                })
                .collect(),
        );
        pixels.push(
            view.pixels
                .iter()
                .map(|p| Vector2::new(r.f64_near(p.x), r.f64_near(p.y)))
                .collect(),
        );
        ref_from_camera.push(pose_near(&mut r, &view.ref_from_camera));
    }
    let sensor = sensor(&mut r);
    let sigma_px = (flags & 1 != 0).then(|| r.f64_near(0.25));
    let distortion = if flags & 2 != 0 {
        Distortion::from_opencv(&[
            r.f64_near(-0.1),
            r.f64_near(0.01),
            r.f64_near(0.0),
            r.f64_near(0.0),
            r.f64_near(0.0),
        ])
        .unwrap_or_default()
    } else {
        Distortion::default()
    };
    let lm = lm_options(&mut r);

    // Intrinsics from every view.
    let mode = r.u8();
    let calib_views: Vec<CalibrationView> = pixels
        .iter()
        .map(|px| CalibrationView::new(points.clone(), px.clone()))
        .collect();
    let options = CalibrateOptions::default()
        .with_distortion(match mode % 3 {
            0 => DistortionMode::None,
            1 => DistortionMode::Given(distortion),
            _ => DistortionMode::Estimate {
                k1k2: true,
                tangential: mode & 4 != 0,
                k3: mode & 8 != 0,
            },
        })
        .with_sigma_px(sigma_px)
        .with_lm(lm)
        .with_line(LineOptions::default().with_method(
            [LineMethod::Homogeneous, LineMethod::Paper, LineMethod::Planar][usize::from((mode >> 4) % 3)],
        ))
        .with_solver(if mode & 0x80 != 0 {
            NormalSolver::Dense
        } else {
            NormalSolver::Schur
        })
        .with_fix_principal_point(flags & 4 != 0);
    if let Ok(c) = calibrate_intrinsics(&calib_views, &sensor, &options) {
        let i = &c.intrinsics;
        assert!(
            finite(
                [i.focal_mm, i.scale, c.rms_px_all]
                    .into_iter()
                    .chain(i.distortion.to_opencv())
                    .chain(c.rms_px.iter().copied())
                    .chain(c.ref_from_camera.iter().flat_map(pose_values))
                    .chain(c.sigma_px_used)
            ),
            "calibrate_intrinsics: non-finite calibration {c:?}"
        );
        if let Some(cov) = &c.covariance {
            assert!(
                cov.iter().all(|v| !v.is_nan()),
                "calibrate_intrinsics: NaN covariance {cov:?}"
            );
        }
        if let Some(std) = c.std() {
            assert!(std.iter().all(|v| !v.is_nan()), "calibrate_intrinsics: NaN std {std:?}");
        }
        let pp = c.principal_point();
        assert!(
            finite([pp.x, pp.y]),
            "calibrate_intrinsics: non-finite principal point {pp:?}"
        );
        if let Some(s) = c.k_std() {
            assert!(s.iter().all(|v| !v.is_nan()), "calibrate_intrinsics: NaN K std {s:?}");
        }
    }

    // Hand-eye: the hand poses by FK where the joints allow it, else the true ones.
    let base_from_hand: Vec<Pose> = joints
        .iter()
        .zip(views)
        .map(|(q, (q0, _))| {
            arm.chain
                .base_from_tip_with(q, &FkOptions::unchecked())
                .or_else(|_| arm.chain.base_from_tip(q0))
                .unwrap_or_default()
        })
        .collect();
    let method = [
        HandEyeMethod::TsaiLenz,
        HandEyeMethod::ParkMartin,
        HandEyeMethod::Refined,
    ][usize::from(r.u8() % 3)];
    if let Ok(c) = calibrate_hand_eye(&base_from_hand, &ref_from_camera, method) {
        check_hand_eye("calibrate_hand_eye", &c);
    }
    let he_options = HandEyeOptions::default()
        .with_min_rotation_deg(r.f64_near(1.0))
        .with_min_axis_spread_deg(r.f64_near(2.0))
        .with_lm(lm);
    if let Ok(c) = calibrate_hand_eye_with(&base_from_hand, &ref_from_camera, method, &he_options) {
        check_hand_eye("calibrate_hand_eye_with", &c);
    }
    let he_views: Vec<HandEyeView> = base_from_hand
        .iter()
        .zip(&pixels)
        .map(|(b, px)| HandEyeView {
            base_from_hand: *b,
            object_points: points.clone(),
            pixels: px.clone(),
        })
        .collect();
    let intrinsics = Intrinsics::new(r.f64_near(arm.view.intrinsics.focal_mm), r.f64_near(1.0))
        .map(|i| i.with_distortion(distortion))
        .unwrap_or(arm.view.intrinsics);
    let start = pose_near(&mut r, &arm.hand_from_camera);
    let start = (flags & 4 != 0).then_some(&start);
    if let Ok(c) = calibrate_hand_eye_refined(&he_views, &sensor, &intrinsics, start, &he_options) {
        check_hand_eye("calibrate_hand_eye_refined", &c);
    }

    // The fused base pose.
    let hand_from_camera = pose_near(&mut r, &arm.hand_from_camera);
    let observations: Vec<(Vec<Vector2<f64>>, Vec<f64>)> = pixels.iter().cloned().zip(joints.iter().cloned()).collect();
    let fuse_flags = r.u8();
    let mut covariance_6 = nalgebra::SMatrix::<f64, 6, 6>::identity();
    covariance_6 *= r.f64_near(1e-6);
    let options = FuseOptions::default()
        .with_focal_mm((fuse_flags & 1 != 0).then(|| r.f64_near(arm.view.intrinsics.focal_mm)))
        .with_scale((fuse_flags & 2 != 0).then(|| r.f64_near(1.0)))
        .with_distortion(distortion)
        .with_sigma_px(sigma_px)
        .with_joint_sigma((fuse_flags & 4 != 0).then(|| (0..arm.chain.dof()).map(|_| r.f64_near(1e-3)).collect()))
        .with_hand_eye_covariance((fuse_flags & 8 != 0).then_some(covariance_6))
        .with_commanded_ref_from_base((fuse_flags & 16 != 0).then(|| pose_near(&mut r, &arm.ref_from_base)))
        .with_all_starts(fuse_flags & 32 != 0)
        .with_lm(lm);
    if let Ok(b) = locate_base_multi(&points, &observations, &sensor, &arm.chain, &hand_from_camera, &options) {
        let i = &b.intrinsics;
        assert!(
            finite(
                pose_values(&b.ref_from_base)
                    .chain([
                        i.focal_mm,
                        i.scale,
                        b.rms_px,
                        b.sigma_px_used,
                        b.planar.0,
                        b.planar.1,
                        b.planar.2
                    ])
                    .chain(b.ref_from_cameras.iter().flat_map(pose_values))
                    .chain(b.view_rms_px.iter().copied())
                    .chain(b.correction.iter().flat_map(|c| [c.0, c.1, c.2]))
            ),
            "locate_base_multi: non-finite estimate {b:?}"
        );
        let planar_std = [b.planar_std.0, b.planar_std.1, b.planar_std.2];
        let covariances = b
            .covariance
            .iter()
            .chain(b.covariance_pixels.iter())
            .chain(b.covariance_joints.iter())
            .chain(b.covariance_hand_eye.iter())
            .chain(b.full_covariance.iter())
            .chain(b.planar_covariance.iter())
            .chain(b.correction_covariance.iter().flat_map(|c| c.iter()))
            .chain(planar_std.iter());
        assert!(
            covariances.copied().all(|v| !v.is_nan()),
            "locate_base_multi: NaN covariance {b:?}"
        );
        for e in &b.camera_estimates {
            check_estimate("locate_base_multi (views)", e);
        }
    }

    // The view plan, kept small: one input must run in milliseconds.
    let plan_flags = r.u8();
    let options = PlanOptions::default()
        .with_focal_mm(r.f64_near(arm.view.intrinsics.focal_mm))
        .with_scale(r.f64_near(1.0))
        .with_distortion(distortion)
        .with_sigma_px(sigma_px.unwrap_or(0.25))
        .with_k(usize::from(plan_flags % 4))
        .with_margin_px(r.f64_near(10.0))
        .with_yaw_length((plan_flags & 4 != 0).then(|| r.f64_near(0.5)))
        .with_samples(usize::from(r.u8()).min(200))
        .with_seed(u64::from(r.u8()))
        .with_starts(usize::from(r.u8() % 5))
        .with_min_step(r.f64_near(1e-3))
        .with_estimate_intrinsics(plan_flags & 8 != 0);
    let ref_from_base = pose_near(&mut r, &arm.ref_from_base);
    if let Ok(p) = plan_views(
        &points,
        &sensor,
        &arm.chain,
        &hand_from_camera,
        &ref_from_base,
        &joints[0],
        &options,
    ) {
        assert!(
            finite(p.joints.iter().flatten().copied().chain([
                p.yaw_length,
                p.predicted_std.0,
                p.predicted_std.1,
                p.predicted_std.2
            ])),
            "plan_views: non-finite plan {p:?}"
        );
        assert!(
            p.predicted_covariance
                .iter()
                .copied()
                .chain([p.objective])
                .chain(p.current_objective)
                .chain(p.current_std.iter().flat_map(|s| [s.0, s.1, s.2]))
                .all(|v| !v.is_nan()),
            "plan_views: NaN prediction {p:?}"
        );
    }
}
