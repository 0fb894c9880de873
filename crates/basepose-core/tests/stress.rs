//! Numeric stress tests (issue #10, item 3): extreme but legal inputs to `solve_lines`,
//! `estimate_camera` (f and S free, and known), `crlb` and the `Locator`.
//!
//! The property: every result is either a typed error, or flagged unobservable, or
//! reported wide (a relative uncertainty of at least [`WIDE`], as the user reads it off
//! the estimate), or its actual error is consistent with its reported covariance: every
//! estimated parameter within z standard deviations of the truth, z the two-sided normal
//! quantile of [`TAIL`] shared by the parameters (the covariance rescaled to the true σ
//! when σ was estimated). A finite pose with a small reported uncertainty and a large
//! actual error (a "lie") fails the test. The joint Mahalanobis distance is printed too:
//! the f–distance valley of the near-planar bolt is curved in (f, T), so a 1σ error along
//! it has a large d² under the linearised covariance while every marginal is honest.
//! The scenes: the paper's bolt in µm, mm, cm, m and km and far from the origin; cameras
//! from a 6 px target to one filling the image; f from 1 to 500 mm; points on the image
//! border; near-duplicate pixels; nearly collinear, nearly planar and near-critical
//! (SPEC §3.1) configurations; a vertex 30 px off with σ = 0.25 px claimed.
//! Fixed seeds: every run sees the same numbers.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;

use basepose_core::camera::{Intrinsics, Sensor};
use basepose_core::crlb::crlb;
use basepose_core::lines::{solve_lines, CameraEstimate, LineOptions};
use basepose_core::locate::Locator;
use basepose_core::pose::Pose;
use basepose_core::refine::{estimate_camera, EstimateOptions};
use basepose_core::rotation::{exp_so3, log_so3, rot_x, rot_z};
use basepose_core::scene::{paper_bolt, paper_pose, ArmScene, Scene, SceneRng, PAPER_VIEWS};
use basepose_core::{Error, Result};
use nalgebra::{DMatrix, DVector, Vector2, Vector3};

/// Tail probability of the consistency test: with ~10⁴ draws over the whole file a
/// correct covariance fails it with probability ~10⁻².
const TAIL: f64 = 1e-6;
/// Pixel noise of the trials (the paper's 1/4 px).
const SIGMA: f64 = 0.25;
/// Noise draws per scene and mode.
const TRIALS: usize = 12;

/// Upper quantile of χ² with an even number `k` of degrees of freedom:
/// `P(X > x) = e^{−x/2} Σ_{i<k/2} (x/2)^i / i!`, solved by bisection.
fn chi2_quantile_even(k: usize, tail: f64) -> f64 {
    assert!(k.is_multiple_of(2) && k > 0);
    let sf = |x: f64| {
        let h = x / 2.0;
        let (mut term, mut sum) = (1.0, 1.0);
        for i in 1..k / 2 {
            term *= h / i as f64;
            sum += term;
        }
        (-h).exp() * sum
    };
    let (mut lo, mut hi) = (0.0, 1e4);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if sf(mid) > tail {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A scene with a name.
struct Case {
    name: String,
    scene: Scene,
}

fn case(name: impl Into<String>, scene: Result<Scene>) -> Case {
    let name = name.into();
    let scene = scene.unwrap_or_else(|e| panic!("scene {name}: {e}"));
    Case { name, scene }
}

/// A view from a random direction (tilt up to 60°, any roll) of `points` through the given
/// intrinsics with a projected diameter of about `span_px`.
fn view_of(rng: &mut SceneRng, points: &[Vector3<f64>], span_px: f64, intr: Intrinsics) -> Result<Scene> {
    Scene::random_view_with(rng, points, &Vector3::z(), (span_px, span_px * 1.02), 60.0, intr)
}

/// A general camera pose looking at the origin from `distance` along a random direction.
fn general_pose(rng: &mut SceneRng, distance: f64) -> Pose {
    let r = exp_so3(&rng.rotation_vector(std::f64::consts::PI));
    Pose::new(r, -(r * Vector3::z()) * distance)
}

/// Every stress scene, on the paper's sensor.
fn cases() -> Vec<Case> {
    let mut rng = SceneRng::new(2026);
    let mut out = Vec::new();
    let paper_f = Intrinsics::new(17.5, 1.0).unwrap();
    let sensor = Sensor::paper();

    // Length units and offsets: the same images in µm, mm, cm, m and km, and 1000 km
    // away from the origin of {R}.
    for view in [1, 3] {
        let base = Scene::paper(view).unwrap();
        for (unit, factor) in [("um", 1e4), ("mm", 10.0), ("cm", 1.0), ("m", 1e-2), ("km", 1e-5)] {
            out.push(case(
                format!("paper view {view} in {unit}"),
                base.moved(factor, Vector3::zeros()),
            ));
        }
        out.push(case(
            format!("paper view {view} in km, 1000 km from the origin"),
            base.moved(1e-5, Vector3::new(1000.0, -700.0, 3.0)),
        ));
        out.push(case(
            format!("paper view {view} in mm, 1e9 mm from the origin"),
            base.moved(10.0, Vector3::new(1e9, 1e9, 0.0)),
        ));
    }
    // A km-sized target (the bolt scaled by 1e5, in cm) seen from 300 km.
    out.push(case(
        "bolt 10 km across",
        Scene::paper_150().unwrap().moved(1e5, Vector3::zeros()),
    ));

    // Camera distance: the bolt from a few pixels across to filling the image.
    for span in [6.0, 12.0, 30.0, 80.0, 200.0, 470.0] {
        out.push(case(
            format!("bolt {span} px across"),
            view_of(&mut rng, &paper_bolt(), span, paper_f),
        ));
    }
    // Focal length 1 to 500 mm at one image size, and at the nearest and farthest
    // distances a 1 mm and a 500 mm lens see it.
    for f in [1.0, 3.0, 17.5, 100.0, 500.0] {
        let intr = Intrinsics::new(f, 1.0).unwrap();
        out.push(case(
            format!("bolt, f = {f} mm, 300 px"),
            view_of(&mut rng, &paper_bolt(), 300.0, intr),
        ));
    }
    out.push(case(
        "bolt, f = 1 mm, 20 px",
        view_of(&mut rng, &paper_bolt(), 20.0, Intrinsics::new(1.0, 1.0).unwrap()),
    ));
    out.push(case(
        "bolt, f = 500 mm, 470 px",
        view_of(&mut rng, &paper_bolt(), 470.0, Intrinsics::new(500.0, 1.0).unwrap()),
    ));

    // Points on the image border (corners, edge midpoints) at random depths, with a 1, a
    // 17.5 and a 500 mm lens.
    let (w, h) = (f64::from(sensor.width) - 1.0, f64::from(sensor.height) - 1.0);
    let border = [
        Vector2::new(0.0, 0.0),
        Vector2::new(w, 0.0),
        Vector2::new(w, h),
        Vector2::new(0.0, h),
        Vector2::new(w / 2.0, 0.0),
        Vector2::new(0.0, h / 2.0),
        Vector2::new(w, h / 3.0),
        Vector2::new(w / 3.0, h),
    ];
    for f in [1.0, 17.5, 500.0] {
        let intr = Intrinsics::new(f, 1.0).unwrap();
        let depths: Vec<f64> = border.iter().map(|_| rng.range(40.0, 60.0)).collect();
        let pose = general_pose(&mut rng, 50.0);
        out.push(case(
            format!("points on the image border, f = {f} mm"),
            Scene::from_pixels(sensor, intr, pose, &border, &depths),
        ));
    }

    // Near-duplicate pixels: two points on nearly one ray (different depths).
    for gap in [0.1, 1e-2, 1e-4] {
        let mut px: Vec<Vector2<f64>> = (0..7)
            .map(|_| Vector2::new(rng.range(100.0, 660.0), rng.range(80.0, 410.0)))
            .collect();
        px.push(px[0] + Vector2::new(gap, 0.0));
        let depths: Vec<f64> = px.iter().map(|_| rng.range(30.0, 45.0)).collect();
        let pose = general_pose(&mut rng, 40.0);
        out.push(case(
            format!("two pixels {gap} px apart"),
            Scene::from_pixels(sensor, paper_f, pose, &px, &depths),
        ));
    }

    // Almost collinear: 8 points on a 10-unit line, displaced by eps · 10 off it.
    for eps in [1e-2, 1e-3, 2e-4, 5e-5] {
        let dir = Vector3::new(1.0, 0.3, -0.2).normalize();
        let off1 = dir.cross(&Vector3::z()).normalize();
        let off2 = dir.cross(&off1);
        let pts: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                dir * (f64::from(k) - 3.5) * 10.0 / 7.0
                    + (off1 * rng.range(-1.0, 1.0) + off2 * rng.range(-1.0, 1.0)) * eps * 10.0
            })
            .collect();
        let pose = Pose::new(
            exp_so3(&Vector3::new(0.3, -0.2, 0.1)) * rot_x(std::f64::consts::PI),
            Vector3::new(1.0, -2.0, 40.0),
        );
        out.push(case(
            format!("almost collinear, eps {eps:e}"),
            Scene::new(sensor, paper_f, pose, pts),
        ));
    }

    // Almost planar: relief from 1 % of the size down to below the planar switch (1e-7)
    // and exactly planar.
    for relief in [1e-2, 1e-4, 1e-6, 2e-7, 5e-8, 0.0] {
        let pts: Vec<Vector3<f64>> = (0..8)
            .map(|_| {
                Vector3::new(
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0) * relief,
                )
            })
            .collect();
        let tilt = exp_so3(&Vector3::new(0.5, 0.3, 0.0)) * rot_x(std::f64::consts::PI);
        let pose = Pose::new(rot_z(0.7) * tilt, rot_z(0.7) * tilt * Vector3::new(0.0, 0.0, -35.0));
        out.push(case(
            format!("almost planar, relief {relief:e}"),
            Scene::new(sensor, paper_f, pose, pts),
        ));
    }

    // Near the critical configuration: a planar (and the near-planar bolt) target tilted
    // about the image x axis, rolled by a small angle.
    for roll in [0.0, 1e-6, 1e-3, 3e-2, 0.3] {
        let pts: Vec<Vector3<f64>> = [
            [-5.0, -4.0],
            [4.0, -5.0],
            [5.0, 3.0],
            [-3.0, 5.0],
            [0.5, 0.5],
            [-4.5, 1.0],
            [2.0, -1.5],
        ]
        .iter()
        .map(|p| Vector3::new(p[0], p[1], 0.0))
        .collect();
        let r = rot_x(-2.6) * rot_z(roll);
        let pose = Pose::new(r, Vector3::new(0.0, -15.0, 30.0));
        out.push(case(
            format!("planar target at the critical tilt, roll {roll:e}"),
            Scene::new(sensor, paper_f, pose, pts),
        ));
        let (angle, c) = PAPER_VIEWS[1];
        let p = paper_pose(angle, c);
        out.push(case(
            format!("bolt at the critical tilt, roll {roll:e}"),
            Scene::new(
                sensor,
                paper_f,
                Pose::new(p.rotation * rot_z(roll), p.translation),
                paper_bolt(),
            ),
        ));
    }
    out
}

/// The signed error (Δf, ΔS, δθ, ΔT) with `R̂ = exp([δθ]×) R`, as the covariance orders it.
fn error_vector(intr: &Intrinsics, truth: &Pose, est_intr: &Intrinsics, est: &Pose) -> [f64; 8] {
    let dth = log_so3(&(est.rotation * truth.rotation.transpose()));
    let dt = est.translation - truth.translation;
    [
        est_intr.focal_mm - intr.focal_mm,
        est_intr.scale - intr.scale,
        dth.x,
        dth.y,
        dth.z,
        dt.x,
        dt.y,
        dt.z,
    ]
}

/// `eᵀ C⁻¹ e` over the indices `free` (Jacobi-scaled Cholesky, eigen pseudo-inverse when
/// the block is singular).
fn mahalanobis(cov: &DMatrix<f64>, e: &[f64], free: &[usize]) -> f64 {
    let n = free.len();
    let d: Vec<f64> = free
        .iter()
        .map(|&k| cov[(k, k)].max(f64::MIN_POSITIVE).sqrt())
        .collect();
    let c = DMatrix::from_fn(n, n, |i, j| cov[(free[i], free[j])] / (d[i] * d[j]));
    let v = DVector::from_iterator(n, (0..n).map(|i| e[free[i]] / d[i]));
    match c.clone().cholesky() {
        Some(ch) => v.dot(&ch.solve(&v)),
        None => {
            let eig = c.symmetric_eigen();
            let top = eig.eigenvalues.max();
            let u = eig.eigenvectors.transpose() * &v;
            (0..n)
                .map(|k| {
                    let l = eig.eigenvalues[k];
                    if l > 1e-12 * top {
                        u[k] * u[k] / l
                    } else {
                        0.0
                    }
                })
                .sum()
        }
    }
}

/// Outcomes of one scene and mode.
#[derive(Default)]
struct Tally {
    errors: BTreeMap<String, usize>,
    unobservable: usize,
    consistent: usize,
    wide: usize,
    max_d2: f64,
    max_z: f64,
    lies: Vec<String>,
}

impl Tally {
    fn error(&mut self, e: &Error) {
        assert!(!e.to_string().is_empty());
        let key = format!("{:?}", e.kind());
        *self.errors.entry(key).or_default() += 1;
    }

    fn summary(&self) -> String {
        format!(
            "ok {} wide {} unobservable {} errors {:?} max z {:.1} max d² {:.1}",
            self.consistent, self.wide, self.unobservable, self.errors, self.max_z, self.max_d2
        )
    }
}

fn assert_finite_estimate(name: &str, est: &CameraEstimate) {
    let p = &est.ref_from_camera;
    let mut all: Vec<f64> = vec![est.focal_mm(), est.scale(), est.rms_px];
    all.extend(p.rotation.iter().chain(p.translation.iter()));
    if let Some(c) = est.full_covariance {
        all.extend(c.iter());
    }
    assert!(all.iter().all(|v| v.is_finite()), "{name}: non-finite output {est:?}");
}

/// Classifies one camera estimate against the truth (σ = [`SIGMA`] true pixel noise).
/// With `sigma_estimated` the covariance is rescaled from the σ the estimate used to the
/// true [`SIGMA`] (the test is then of the shape of the covariance, not of σ̂).
fn audit_camera(
    tally: &mut Tally,
    name: &str,
    scene: &Scene,
    result: Result<CameraEstimate>,
    q: (f64, f64),
    sigma_estimated: bool,
) {
    let est = match result {
        Ok(e) => e,
        Err(e) => return tally.error(&e),
    };
    assert_finite_estimate(name, &est);
    if est.unobservable {
        tally.unobservable += 1;
        return;
    }
    let Some(full) = est.full_covariance else {
        panic!("{name}: an estimate without covariance although σ was given");
    };
    let sigma_used = if sigma_estimated {
        est.sigma_px_used.unwrap_or(SIGMA)
    } else {
        SIGMA
    };
    let cov = DMatrix::from_fn(8, 8, |i, j| full[(i, j)] * (SIGMA / sigma_used).powi(2));
    let free: Vec<usize> = (0..8).filter(|&k| est.estimated[k]).collect();
    let e = error_vector(
        &scene.intrinsics,
        &scene.ref_from_camera,
        &est.intrinsics,
        &est.ref_from_camera,
    );
    let d2 = mahalanobis(&cov, &e, &free);
    tally.max_d2 = tally.max_d2.max(d2);
    let z = free
        .iter()
        .map(|&k| e[k].abs() / cov[(k, k)].sqrt())
        .fold(0.0, f64::max);
    tally.max_z = tally.max_z.max(z);
    let limit = if free.len() == 8 { q.0 } else { q.1 };
    if z <= limit {
        tally.consistent += 1;
    } else if reported_wide(&cov, &free, &scene.points, &est) {
        tally.wide += 1;
    } else {
        let std: Vec<String> = free.iter().map(|&k| format!("{:.2e}", cov[(k, k)].sqrt())).collect();
        let err: Vec<String> = free.iter().map(|&k| format!("{:.2e}", e[k])).collect();
        tally.lies.push(format!(
            "{name}: z = {z:.1} > {limit:.1} (d² = {d2:.1}); error {err:?}, std {std:?}, rms {:.3} px, start {:?}",
            est.rms_px,
            est.report.map(|r| r.start)
        ));
    }
}

/// Relative uncertainty at or above which a report is "wide" rather than confident: beyond
/// it the linearised covariance is not expected to be Gaussian, and a user is warned.
const WIDE: f64 = 0.1;

/// Whether the report says the estimate is poor, as its user reads it (relative to the
/// estimate, not the unknown truth): a rotation standard deviation `√tr Σ_δθ` of at least
/// [`WIDE`] rad, a camera-centre one `√tr Σ_T` of at least [`WIDE`] of the estimated
/// distance to the target, or (f free) f known to no better than [`WIDE`] of its value.
fn reported_wide(cov: &DMatrix<f64>, free: &[usize], points: &[Vector3<f64>], est: &CameraEstimate) -> bool {
    let tr = |a: usize| (a..a + 3).map(|k| cov[(k, k)]).sum::<f64>().sqrt();
    let distance = (est.camera_centre() - centroid(points)).norm();
    tr(2) >= WIDE || tr(5) >= WIDE * distance || (free.contains(&0) && cov[(0, 0)].sqrt() >= WIDE * est.focal_mm())
}

fn centroid(points: &[Vector3<f64>]) -> Vector3<f64> {
    points.iter().sum::<Vector3<f64>>() / points.len() as f64
}

/// The two-sided normal quantile z with `P(|Z| > z) = tail`, by bisection on erfc.
fn normal_quantile_two_sided(tail: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 40.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if libm::erfc(mid / std::f64::consts::SQRT_2) > tail {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The z-score limits with f free (8 parameters) and known (6): [`TAIL`] shared by the
/// parameters (Bonferroni).
fn quantiles() -> (f64, f64) {
    (
        normal_quantile_two_sided(TAIL / 8.0),
        normal_quantile_two_sided(TAIL / 6.0),
    )
}

/// Runs `estimate_camera` with the given options on noisy pixels of every case.
fn stress_estimate(options: impl Fn(&Scene) -> EstimateOptions, seed: u64) -> Vec<String> {
    let q = quantiles();
    let mut rng = SceneRng::new(seed);
    let mut lies = Vec::new();
    for c in cases() {
        let mut tally = Tally::default();
        let opts = options(&c.scene);
        for _ in 0..TRIALS {
            let px = c.scene.noisy_pixels_gaussian(&mut rng, SIGMA);
            let r = estimate_camera(&c.scene.points, &px, &c.scene.sensor, &opts);
            audit_camera(&mut tally, &c.name, &c.scene, r, q, opts.sigma_px.is_none());
        }
        println!("{:<55} {}", c.name, tally.summary());
        lies.extend(tally.lies);
    }
    lies
}

#[test]
fn chi2_quantiles_match_tables() {
    // Abramowitz & Stegun 26.2: χ²₂ at 0.05 is 5.991, χ²₈ at 0.001 is 26.125.
    assert!((chi2_quantile_even(2, 0.05) - 5.991).abs() < 1e-3);
    assert!((chi2_quantile_even(8, 0.001) - 26.125).abs() < 1e-3);
}

#[test]
fn estimate_free_intrinsics_never_lies() {
    let lies = stress_estimate(|_| EstimateOptions::default().with_sigma_px(Some(SIGMA)), 11);
    assert!(lies.is_empty(), "{} lies:\n{}", lies.len(), lies.join("\n"));
}

#[test]
fn estimate_free_intrinsics_with_estimated_sigma_never_lies() {
    let lies = stress_estimate(|_| EstimateOptions::default(), 12);
    assert!(lies.is_empty(), "{} lies:\n{}", lies.len(), lies.join("\n"));
}

#[test]
fn estimate_known_intrinsics_never_lies() {
    let lies = stress_estimate(
        |s| {
            EstimateOptions::default()
                .with_focal_mm(Some(s.intrinsics.focal_mm))
                .with_scale(Some(s.intrinsics.scale))
                .with_sigma_px(Some(SIGMA))
        },
        13,
    );
    assert!(lies.is_empty(), "{} lies:\n{}", lies.len(), lies.join("\n"));
}

/// Relative accuracy the linear solver must reach on exact pixels unless it errs or flags
/// f and S as poorly determined.
const LINEAR_EXACT: f64 = 1e-6;

#[test]
fn solve_lines_is_exact_flagged_or_an_error() {
    let mut bad = Vec::new();
    for c in cases() {
        let s = &c.scene;
        let est = match solve_lines(&s.points, &s.pixels, &s.sensor, &LineOptions::default()) {
            Ok(e) => e,
            Err(e) => {
                println!("{:<55} error {:?}", c.name, e.kind());
                continue;
            }
        };
        assert_finite_estimate(&c.name, &est);
        let rms = basepose_core::lines::rms_reprojection(
            &s.sensor,
            &est.intrinsics,
            &est.ref_from_camera,
            &s.points,
            &s.pixels,
        )
        .unwrap();
        assert_eq!(rms.to_bits(), est.rms_px.to_bits(), "{}: reported rms", c.name);
        let distance = (s.ref_from_camera.translation - centroid(&s.points)).norm();
        let ef = (est.focal_mm() - s.intrinsics.focal_mm).abs() / s.intrinsics.focal_mm;
        let er = log_so3(&(est.ref_from_camera.rotation * s.ref_from_camera.rotation.transpose())).norm();
        let et = (est.camera_centre() - s.ref_from_camera.translation).norm() / distance;
        let worst = ef.max(er).max(et);
        println!(
            "{:<55} worst relative error {worst:.1e}, poorly determined {}",
            c.name, est.observability.poorly_determined
        );
        if worst > LINEAR_EXACT && !est.observability.poorly_determined {
            bad.push(format!("{}: f {ef:.1e} R {er:.1e} T {et:.1e}", c.name));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn crlb_is_finite_positive_and_below_the_estimate_covariance() {
    for c in cases() {
        let s = &c.scene;
        for fix in [false, true] {
            let bound = match crlb(&s.points, &s.sensor, &s.intrinsics, &s.ref_from_camera, SIGMA, fix) {
                Ok(b) => b,
                Err(e) => {
                    println!("{}: crlb error {e}", c.name);
                    continue;
                }
            };
            assert!(bound.iter().all(|v| v.is_finite()), "{}: {bound}", c.name);
            assert!((&bound - bound.transpose()).norm() <= 1e-9 * bound.norm(), "{}", c.name);
            let eig = bound.clone().symmetric_eigen().eigenvalues;
            assert!(eig.min() >= -1e-9 * eig.max(), "{}: eigenvalues {eig}", c.name);
            // The estimate from exact pixels sits at the truth: its covariance (σ given)
            // is the bound plus any ambiguity term, never below it.
            let opts = EstimateOptions::default()
                .with_focal_mm(fix.then_some(s.intrinsics.focal_mm))
                .with_scale(fix.then_some(s.intrinsics.scale))
                .with_sigma_px(Some(SIGMA));
            let Ok(est) = estimate_camera(&s.points, &s.pixels, &s.sensor, &opts) else {
                continue;
            };
            let cov = est.covariance.unwrap();
            let off = if fix { 2 } else { 0 };
            for k in 0..bound.nrows() {
                let (b, e) = (bound[(k, k)], cov[(k + off, k + off)]);
                assert!(
                    e >= b * (1.0 - 1e-6) || est.unobservable,
                    "{} (fix {fix}): parameter {}: estimate variance {e:e} below the bound {b:e}",
                    c.name,
                    k + off
                );
            }
        }
    }
}

/// Arm scenes for the locator: the paper's 150° view reached by the youBot-class arm, the
/// same with the camera rolled, nearer and farther, and the bolt 0.2× and 3× its size.
fn arm_cases() -> Vec<(String, ArmScene)> {
    use basepose_core::kinematics::examples;
    let mut out = Vec::new();
    let (angle, c) = PAPER_VIEWS[1];
    let wanted = paper_pose(angle, [c[0] / 100.0, c[1] / 100.0, c[2] / 100.0]);
    for (name, roll, distance, size) in [
        ("paper 150° view", 0.0, 1.0, 1.0),
        ("rolled 0.5 rad", 0.5, 1.0, 1.0),
        ("nearer (0.7×)", 0.2, 0.7, 1.0),
        ("farther (1.6×)", 0.2, 1.6, 1.0),
        ("bolt 0.2×", 0.2, 1.0, 0.2),
        ("bolt 3×", 0.2, 1.0, 3.0),
    ] {
        let pose = Pose::new(wanted.rotation * rot_z(roll), wanted.translation * distance);
        let points: Vec<Vector3<f64>> = paper_bolt().iter().map(|p| p * size / 100.0).collect();
        let scene = ArmScene::reach(
            examples::youbot().unwrap(),
            examples::youbot_hand_from_camera().unwrap(),
            0.0,
            &pose,
            Sensor::paper(),
            Intrinsics::new(17.5, 1.0).unwrap(),
            points,
        )
        .unwrap();
        out.push((name.to_string(), scene));
    }
    out
}

#[test]
fn locator_never_lies() {
    let z_limit = normal_quantile_two_sided(TAIL / 6.0);
    let mut rng = SceneRng::new(21);
    let mut lies = Vec::new();
    for (name, arm) in arm_cases() {
        for known in [true, false] {
            let loc = Locator::for_arm_scene(&arm, known, Some(SIGMA));
            let mut tally = Tally::default();
            for _ in 0..TRIALS {
                let px = arm.view.noisy_pixels_gaussian(&mut rng, SIGMA);
                let l = match loc.locate_pixels(&px, &arm.joints) {
                    Ok(l) => l,
                    Err(e) => {
                        tally.error(&e);
                        continue;
                    }
                };
                assert!(l.base_covariance.iter().all(|v| v.is_finite()));
                if l.camera.unobservable {
                    tally.unobservable += 1;
                    continue;
                }
                let dth = log_so3(&(l.ref_from_base.rotation * arm.ref_from_base.rotation.transpose()));
                let dt = l.ref_from_base.translation - arm.ref_from_base.translation;
                let e = [dth.x, dth.y, dth.z, dt.x, dt.y, dt.z];
                let sd: Vec<f64> = (0..6).map(|k| l.base_covariance[(k, k)].sqrt()).collect();
                let z = (0..6).map(|k| e[k].abs() / sd[k]).fold(0.0, f64::max);
                tally.max_z = tally.max_z.max(z);
                let distance = (l.camera.camera_centre() - centroid(&arm.view.points)).norm();
                let wide = (sd[0] * sd[0] + sd[1] * sd[1] + sd[2] * sd[2]).sqrt() >= WIDE
                    || (sd[3] * sd[3] + sd[4] * sd[4] + sd[5] * sd[5]).sqrt() >= WIDE * distance;
                if z <= z_limit {
                    tally.consistent += 1;
                } else if wide {
                    tally.wide += 1;
                } else {
                    tally.lies.push(format!(
                        "{name} (known {known}): z = {z:.1}; error {e:.2?}, std {sd:.2?}"
                    ));
                }
            }
            println!("{:<40} known {known:<5} {}", name, tally.summary());
            lies.extend(tally.lies);
        }
    }
    assert!(lies.is_empty(), "{} lies:\n{}", lies.len(), lies.join("\n"));
}

#[test]
fn a_given_sigma_contradicted_by_the_residual_is_not_trusted() {
    // One vertex 30 px off with σ = 0.25 px claimed: before the misfit rule the covariance
    // used 0.25 px and reported a confident pose far from the truth.
    let q = quantiles();
    let mut tally = Tally::default();
    for view in 0..5 {
        for bad in 0..6 {
            let scene = Scene::paper(view).unwrap();
            let mut px = scene.pixels.clone();
            px[bad] += Vector2::new(30.0, -20.0);
            for known in [false, true] {
                let opts = EstimateOptions::default()
                    .with_focal_mm(known.then_some(17.5))
                    .with_scale(known.then_some(1.0))
                    .with_sigma_px(Some(SIGMA));
                let r = estimate_camera(&scene.points, &px, &scene.sensor, &opts);
                if let Ok(e) = &r {
                    assert!(e.sigma_px_used.unwrap() > 4.0 * SIGMA, "view {view}: {e:?}");
                }
                audit_camera(
                    &mut tally,
                    &format!("view {view}, vertex {bad} off"),
                    &scene,
                    r,
                    q,
                    false,
                );
            }
        }
    }
    println!("{}", tally.summary());
    assert!(tally.lies.is_empty(), "{}", tally.lies.join("\n"));
}
