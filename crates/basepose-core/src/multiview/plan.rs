//! View planning (issue 9, part 4): the k arm configurations whose images would give the
//! most precise fused base pose, before the arm moves.
//!
//! # Prediction
//! With f and S known and i.i.d. pixel noise σ, the Fisher information of the base pose
//! `(δθ, δt)` from the views `q_1 … q_k` is the sum of the views' informations,
//!
//! ```text
//!     F = Σ_i Σ_j J_ijᵀ J_ij / σ²,      Σ_base ⪰ F⁻¹   (Cramér-Rao),
//! ```
//!
//! with `J_ij` the 2×6 pixel Jacobian of target point j in view i with respect to the base
//! increments, through `ref_from_camera_i = ref_from_base · base_from_hand(q_i) ·
//! hand_from_camera` (the same map as the fused estimator of [`crate::multiview::fuse`], which
//! reaches the bound to first order). The planar covariance is `P F⁻¹ Pᵀ` with P the 3×6
//! map to (x, y, yaw).
//!
//! # Objective
//! `σ_x² + σ_y² + L² σ_yaw²`: the yaw is weighted by a length L (`yaw_length`; default
//! the horizontal distance from the base origin to the target centroid), so that `L σ_yaw`
//! is the sideways displacement, at the target, that the yaw error causes; the objective
//! is then the mean squared planar displacement of the point the robot works at, in the
//! length unit squared.
//!
//! # Feasibility
//! Joints within their limits (unlimited joints: ±π); every target point in front of the
//! camera and projected at least `margin_px` inside the image; the camera on the same
//! side of the target's best-fit plane as the camera at `joints_now` (the visible face).
//!
//! # Search (deterministic)
//! `samples` configurations drawn uniformly within the limits from a fixed seed, plus
//! `joints_now`; the best few (feasible ones by objective, then infeasible ones by their
//! violation, so that a near miss can be repaired) are refined by a compass search (each
//! joint ± a step, the step halved when nothing improves, down to `min_step` ≥
//! [`MIN_STEP`], at most [`MAX_COMPASS_PASSES`] passes), which compares by violation
//! first and objective second. For k > 1 the views are chosen
//! greedily (view m minimises the objective of the information of views 1…m), then every
//! view is refined once more with the others held.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::camera::{Distortion, Intrinsics, Sensor};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::pose::Pose;
use crate::rng::SceneRng;
use crate::robot::base_jacobians::{base_point_jacobian, planar_jacobian};
use crate::robot::kinematics::{FkOptions, SerialChain};

/// Options of [`plan_views`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct PlanOptions {
    /// Focal length (mm), known.
    pub focal_mm: f64,
    /// Scale factor S, known.
    pub scale: f64,
    /// Lens distortion, known.
    pub distortion: Distortion,
    /// Pixel noise σ (px) of the prediction.
    pub sigma_px: f64,
    /// Number of views to plan (≥ 1).
    pub k: usize,
    /// Every target point at least this far inside the image (px).
    pub margin_px: f64,
    /// The length L weighting the yaw variance in the objective (module doc); `None`: the
    /// horizontal distance from the base origin to the target centroid.
    pub yaw_length: Option<f64>,
    /// Random configurations sampled within the limits.
    pub samples: usize,
    /// Seed of the sampling.
    pub seed: u64,
    /// Sampled configurations refined by the compass search (per view).
    pub starts: usize,
    /// Smallest joint step of the compass search (rad or length unit), at least
    /// [`MIN_STEP`].
    pub min_step: f64,
    /// Predict for f and S estimated from the images (one f, S shared by the k views, as
    /// [`crate::multiview::fuse::locate_base_multi`] without `focal_mm`/`scale`; `focal_mm` and
    /// `scale` are then the nominal values) instead of known. Single views near the
    /// critical configuration of SPEC §3.1 then score badly, as they should.
    pub estimate_intrinsics: bool,
}

crate::builder::with_methods!(PlanOptions {
    with_focal_mm => focal_mm: f64,
    with_scale => scale: f64,
    with_distortion => distortion: Distortion,
    with_sigma_px => sigma_px: f64,
    with_k => k: usize,
    with_margin_px => margin_px: f64,
    with_samples => samples: usize,
    with_seed => seed: u64,
    with_starts => starts: usize,
    with_min_step => min_step: f64,
    with_estimate_intrinsics => estimate_intrinsics: bool,
} optional {
    with_yaw_length => yaw_length: f64,
});

impl Default for PlanOptions {
    fn default() -> Self {
        Self {
            focal_mm: 16.0,
            scale: 1.0,
            distortion: Distortion::default(),
            sigma_px: 0.25,
            k: 1,
            margin_px: 10.0,
            yaw_length: None,
            samples: 20000,
            seed: 1,
            starts: 24,
            min_step: 1e-4,
            estimate_intrinsics: false,
        }
    }
}

/// The result of [`plan_views`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct ViewPlan {
    /// The k planned joint configurations.
    pub joints: Vec<Vec<f64>>,
    /// Predicted standard deviations of (x, y, yaw) from the k views fused.
    pub predicted_std: (f64, f64, f64),
    /// Predicted covariance of (x, y, yaw).
    pub predicted_covariance: Matrix3<f64>,
    /// The same for the single view at `joints_now`; `None` when that view is not
    /// feasible (target not fully in view).
    pub current_std: Option<(f64, f64, f64)>,
    /// The objective (module doc) of the plan.
    pub objective: f64,
    /// The objective of the current view, when feasible.
    pub current_objective: Option<f64>,
    /// The L used to weight the yaw.
    pub yaw_length: f64,
    /// Configurations evaluated by the search.
    pub evaluations: usize,
}

/// What is wrong with a configuration, if anything.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Why {
    Behind,
    OutOfImage,
    FarSide,
}

/// One evaluated configuration: its violation (0 when feasible) and Fisher information
/// (times σ², i.e. JᵀJ) over (f, S, δθ, δt) of the base.
#[derive(Debug, Clone)]
struct Eval {
    violation: f64,
    why: Option<Why>,
    info: Info,
}

type Info = SMatrix<f64, 8, 8>;

struct Planner<'a> {
    points: &'a [Vector3<f64>],
    sensor: Sensor,
    intr: Intrinsics,
    chain: &'a SerialChain,
    hand_from_camera: Pose,
    ref_from_base: Pose,
    centroid: Vector3<f64>,
    normal: Vector3<f64>,
    extent: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
    margin: f64,
    sigma2: f64,
    yaw_length: f64,
    min_step: f64,
    estimate_intrinsics: bool,
    evaluations: std::cell::Cell<usize>,
}

impl Planner<'_> {
    fn camera(&self, q: &[f64]) -> Result<Pose> {
        Ok(self.ref_from_base * self.chain.base_from_tip_with(q, &FkOptions::unchecked())? * self.hand_from_camera)
    }

    fn evaluate(&self, q: &[f64]) -> Result<Eval> {
        self.evaluations.set(self.evaluations.get() + 1);
        let cam = self.camera(q)?;
        let mut violation = 0.0;
        let mut why = None;
        let side = (cam.translation - self.centroid).dot(&self.normal);
        if side <= 0.0 {
            violation += 10.0 - side / self.extent;
            why = Some(Why::FarSide);
        }
        let (w, h) = (f64::from(self.sensor.width) - 1.0, f64::from(self.sensor.height) - 1.0);
        let diag = (w * w + h * h).sqrt();
        let mut info = Info::zeros();
        for p in self.points {
            let z = cam.inverse_transform_point(p).z;
            if !(z > 1e-6 * self.extent) {
                violation += 10.0 + (1e-6 * self.extent - z) / self.extent;
                why.get_or_insert(Why::Behind);
                continue;
            }
            let Some((px, j, _)) = base_point_jacobian(&self.sensor, &self.intr, &self.ref_from_base, &cam, p) else {
                violation += 10.0;
                why.get_or_insert(Why::Behind);
                continue;
            };
            let out = (self.margin - px.x).max(0.0)
                + (px.x - (w - self.margin)).max(0.0)
                + (self.margin - px.y).max(0.0)
                + (px.y - (h - self.margin)).max(0.0);
            if out > 0.0 || !out.is_finite() {
                violation += if out.is_finite() { out / diag } else { 10.0 };
                why.get_or_insert(Why::OutOfImage);
            }
            info += j.transpose() * j;
        }
        Ok(Eval { violation, why, info })
    }

    /// Planar covariance of the information `info` (JᵀJ), `None` when singular: the base
    /// block of the inverse over (f, S, δθ, δt) with f and S estimated, of the base block
    /// alone with them known; Jacobi-scaled, as the mm, unit-less and length columns differ
    /// by orders of magnitude.
    fn planar_cov(&self, info: &Info) -> Option<Matrix3<f64>> {
        let c = if self.estimate_intrinsics {
            scaled_inverse(info)?.fixed_view::<6, 6>(2, 2).into_owned()
        } else {
            scaled_inverse(&info.fixed_view::<6, 6>(2, 2).into_owned())?
        } * self.sigma2;
        let p = planar_jacobian(&self.ref_from_base);
        let pc = p * c * p.transpose();
        pc.iter().all(|v| v.is_finite()).then_some(pc)
    }

    fn objective(&self, info: &Info) -> f64 {
        match self.planar_cov(info) {
            Some(c) => c[(0, 0)] + c[(1, 1)] + self.yaw_length * self.yaw_length * c[(2, 2)],
            None => f64::INFINITY,
        }
    }

    /// (violation, objective) of `q` added to the information `prior`: compared
    /// lexicographically.
    fn score(&self, q: &[f64], prior: &Info) -> Result<(f64, f64)> {
        let e = self.evaluate(q)?;
        Ok(if e.violation > 0.0 {
            (e.violation, f64::INFINITY)
        } else {
            (0.0, self.objective(&(e.info + prior)))
        })
    }

    /// Compass search from `q` (module doc).
    fn refine(&self, mut q: Vec<f64>, prior: &Info) -> Result<(Vec<f64>, (f64, f64))> {
        let mut best = self.score(&q, prior)?;
        let dof = q.len();
        let mut steps: Vec<f64> = (0..dof).map(|k| (0.1 * (self.hi[k] - self.lo[k])).min(0.5)).collect();
        for _ in 0..MAX_COMPASS_PASSES {
            let mut improved = false;
            for k in 0..dof {
                for dir in [1.0, -1.0] {
                    let mut c = q.clone();
                    c[k] = (q[k] + dir * steps[k]).clamp(self.lo[k], self.hi[k]);
                    if c[k] == q[k] {
                        continue;
                    }
                    let s = self.score(&c, prior)?;
                    if better(s, best) {
                        q = c;
                        best = s;
                        improved = true;
                        break;
                    }
                }
            }
            if !improved {
                for s in &mut steps {
                    *s *= 0.5;
                }
                if steps.iter().all(|&s| s < self.min_step) {
                    break;
                }
            }
        }
        Ok((q, best))
    }
}

fn better(a: (f64, f64), b: (f64, f64)) -> bool {
    if a.0 < b.0 {
        return true;
    }
    a.0 == b.0 && a.1 < b.1
}

/// Second-to-first principal extent of the target below which it counts as collinear.
const COLLINEAR_RATIO: f64 = 1e-6;

/// The most views a plan may ask for.
pub const MAX_VIEWS: usize = 64;

/// The most random configurations a plan may sample.
pub const MAX_SAMPLES: usize = 1_000_000;

/// The smallest accepted `min_step`: below it the compass search only chases rounding
/// noise (a subnormal min_step took 1,058 halvings, 746,760 passes and 5.9 million
/// evaluations, 15 s, for one view; fuzz/regressions/multiview/).
pub const MIN_STEP: f64 = 1e-12;

/// The most passes (each joint ± its step) of one compass search: the repository's plans
/// take at most 55, so this stops only a search crawling on rounding noise.
pub const MAX_COMPASS_PASSES: usize = 1000;

/// The k arm configurations (within limits, the whole target in view) that minimise the
/// predicted planar base uncertainty of the fused estimate, by the Cramér-Rao bound
/// (module doc), and the prediction for the current view `joints_now`. Lengths: target
/// points, `hand_from_camera`, `ref_from_base` and the chain share one unit.
///
/// # Errors
/// [`Error::JointCount`] / [`Error::JointLimit`] / [`Error::NonFinite`] for a bad
/// `joints_now`; [`Error::NonFinite`], [`Error::InvalidValue`] (beyond ±`MAX_COORDINATE`)
/// or a rotation error for a bad `hand_from_camera` or `ref_from_base`; [`Error::InvalidValue`] for bad options (k = 0, σ, f, S, margin);
/// [`Error::TooFewPoints`] for fewer than 3 target points; [`Error::NotFound`] when no
/// configuration is feasible, with the counts of why (a point behind the camera, out of
/// the image, the far side of the target).
pub fn plan_views(
    target_points: &[Vector3<f64>],
    sensor: &Sensor,
    chain: &SerialChain,
    hand_from_camera: &Pose,
    ref_from_base: &Pose,
    joints_now: &[f64],
    options: &PlanOptions,
) -> Result<ViewPlan> {
    // Unchecked, a NaN pose makes every configuration infeasible or its score NaN.
    crate::geometry::pose::check_pose("hand_from_camera", hand_from_camera)?;
    crate::geometry::pose::check_pose("ref_from_base", ref_from_base)?;
    check_positive("focal_mm", options.focal_mm)?;
    check_positive("scale", options.scale)?;
    crate::error::check_sigma_px(options.sigma_px)?;
    check_positive("min_step", options.min_step)?;
    if options.min_step < MIN_STEP {
        return Err(Error::InvalidValue {
            argument: "min_step",
            value: options.min_step,
            reason: "must be at least MIN_STEP (1e-12)",
        });
    }
    check_finite("distortion", options.distortion.to_opencv().iter())?;
    if options.k == 0 || options.k > MAX_VIEWS {
        return Err(Error::InvalidValue {
            argument: "k",
            value: options.k as f64,
            reason: "must be between 1 and MAX_VIEWS (64)",
        });
    }
    if options.samples > MAX_SAMPLES {
        // Each sample is a Fisher-information evaluation held in memory.
        return Err(Error::InvalidValue {
            argument: "samples",
            value: options.samples as f64,
            reason: "must be at most MAX_SAMPLES (1,000,000)",
        });
    }
    if !(options.margin_px.is_finite() && options.margin_px >= 0.0) {
        return Err(Error::InvalidValue {
            argument: "margin_px",
            value: options.margin_px,
            reason: "must be finite and >= 0",
        });
    }
    if let Some(l) = options.yaw_length {
        if !(l.is_finite() && l >= 0.0) {
            return Err(Error::InvalidValue {
                argument: "yaw_length",
                value: l,
                reason: "must be finite and >= 0",
            });
        }
    }
    if target_points.len() < 3 {
        return Err(Error::TooFewPoints {
            what: "view planning",
            need: 3,
            got: target_points.len(),
            hint: "; the pose of the target needs at least 3 points",
        });
    }
    check_finite("target_points", target_points.iter().flat_map(|p| p.iter()))?;
    // Coincident or collinear points determine no pose: no view can be planned for them.
    let (_, extent, _) = crate::solve::lines::principal_axes(target_points);
    let ratio = if extent[0] > 0.0 { extent[1] / extent[0] } else { 0.0 };
    if !(ratio > COLLINEAR_RATIO) {
        return Err(Error::Collinear {
            argument: "target_points",
            ratio,
            threshold: COLLINEAR_RATIO,
        });
    }
    check_finite("target_points", target_points.iter().flat_map(|p| p.iter()))?;
    for (argument, pose) in [("hand_from_camera", hand_from_camera), ("ref_from_base", ref_from_base)] {
        check_finite(argument, pose.rotation.iter().chain(pose.translation.iter()))?;
        crate::geometry::rotation::check_rotation(argument, &pose.rotation, 1e-6)?;
    }
    chain.check_joints(joints_now, &FkOptions::default())?;
    let intr = Intrinsics::new(options.focal_mm, options.scale)?.with_distortion(options.distortion);
    let (centroid, ext, axes) = crate::solve::lines::principal_axes(target_points);
    let mut normal: Vector3<f64> = axes.column(2).into_owned();
    let now_camera = *ref_from_base * chain.base_from_tip(joints_now)? * *hand_from_camera;
    if (now_camera.translation - centroid).dot(&normal) < 0.0 {
        normal = -normal;
    }
    let yaw_length = options.yaw_length.unwrap_or_else(|| {
        let d = centroid - ref_from_base.translation;
        (d.x * d.x + d.y * d.y).sqrt()
    });
    let bound = |v: f64, fallback: f64| if v.is_finite() { v } else { fallback };
    let planner = Planner {
        points: target_points,
        sensor: *sensor,
        intr,
        chain,
        hand_from_camera: *hand_from_camera,
        ref_from_base: *ref_from_base,
        centroid,
        normal,
        extent: ext[0].max(f64::MIN_POSITIVE),
        lo: chain.lower().iter().map(|&v| bound(v, -std::f64::consts::PI)).collect(),
        hi: chain.upper().iter().map(|&v| bound(v, std::f64::consts::PI)).collect(),
        margin: options.margin_px,
        sigma2: options.sigma_px * options.sigma_px,
        yaw_length,
        min_step: options.min_step,
        estimate_intrinsics: options.estimate_intrinsics,
        evaluations: std::cell::Cell::new(0),
    };
    // The samples, evaluated once (their information is reused by every greedy step).
    let mut rng = SceneRng::new(options.seed);
    let mut pool: Vec<(Vec<f64>, Eval)> = Vec::with_capacity(options.samples + 1);
    pool.push((joints_now.to_vec(), planner.evaluate(joints_now)?));
    for _ in 0..options.samples {
        let q: Vec<f64> = (0..chain.dof())
            .map(|k| rng.range(planner.lo[k], planner.hi[k]))
            .collect();
        let e = planner.evaluate(&q)?;
        pool.push((q, e));
    }
    let current = &pool[0].1;
    let (current_std, current_objective) = if current.violation == 0.0 {
        let c = planner.planar_cov(&current.info);
        (c.map(|c| std3(&c)), Some(planner.objective(&current.info)))
    } else {
        (None, None)
    };
    // A current view whose information is singular has no finite prediction: reported as
    // none rather than as an infinite std.
    let finite3 = |s: &(f64, f64, f64)| s.0.is_finite() && s.1.is_finite() && s.2.is_finite();
    let current_std = current_std.filter(finite3);
    let current_objective = current_objective.filter(|o| o.is_finite());
    let mut chosen: Vec<Vec<f64>> = Vec::with_capacity(options.k);
    let mut prior = Info::zeros();
    for _ in 0..options.k {
        let (q, score) = best_view(&planner, &pool, &prior, options.starts)?;
        if score.0 > 0.0 {
            return Err(no_feasible_view(&pool, options));
        }
        prior += planner.evaluate(&q)?.info;
        chosen.push(q);
    }
    if options.k > 1 {
        // One more pass: every view refined with the others held.
        for view in &mut chosen {
            let own = planner.evaluate(view)?.info;
            let others = prior - own;
            let (q, s) = planner.refine(view.clone(), &others)?;
            if s.0 == 0.0 {
                prior = others + planner.evaluate(&q)?.info;
                *view = q;
            }
        }
    }
    let singular = || Error::Degenerate {
        what: "view planning",
        reason: "the information of the planned views is singular (do the target points determine a pose?)".into(),
    };
    let predicted_covariance = planner.planar_cov(&prior).ok_or_else(singular)?;
    if !(finite3(&std3(&predicted_covariance)) && planner.objective(&prior).is_finite()) {
        return Err(singular());
    }
    Ok(ViewPlan {
        joints: chosen,
        predicted_std: std3(&predicted_covariance),
        predicted_covariance,
        current_std,
        objective: planner.objective(&prior),
        current_objective,
        yaw_length,
        evaluations: planner.evaluations.get(),
    })
}

/// `A⁻¹` of a positive definite matrix by Cholesky on its Jacobi scaling; `None` when
/// not positive definite.
fn scaled_inverse<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let d = SMatrix::<f64, N, 1>::from_fn(|k, _| 1.0 / a[(k, k)].max(f64::MIN_POSITIVE).sqrt());
    let s = SMatrix::<f64, N, N>::from_fn(|i, j| a[(i, j)] * d[i] * d[j]);
    let inv = nalgebra::Cholesky::new(s)?.inverse();
    Some(SMatrix::<f64, N, N>::from_fn(|i, j| inv[(i, j)] * d[i] * d[j]))
}

fn std3(c: &Matrix3<f64>) -> (f64, f64, f64) {
    let s = |k: usize| c[(k, k)].max(0.0).sqrt();
    (s(0), s(1), s(2))
}

/// The best next view given the information `prior` of the views already chosen: the
/// `starts` best pool entries refined by the compass search.
fn best_view(
    planner: &Planner,
    pool: &[(Vec<f64>, Eval)],
    prior: &Info,
    starts: usize,
) -> Result<(Vec<f64>, (f64, f64))> {
    let mut ranked: Vec<(f64, f64, usize)> = pool
        .iter()
        .enumerate()
        .map(|(i, (_, e))| {
            if e.violation > 0.0 {
                (e.violation, f64::INFINITY, i)
            } else {
                (0.0, planner.objective(&(e.info + prior)), i)
            }
        })
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut best: Option<(Vec<f64>, (f64, f64))> = None;
    for &(_, _, i) in ranked.iter().take(starts.max(1)) {
        let (q, s) = planner.refine(pool[i].0.clone(), prior)?;
        if best.as_ref().is_none_or(|b| better(s, b.1)) {
            best = Some((q, s));
        }
    }
    best.ok_or_else(|| Error::Degenerate {
        what: "view planning",
        reason: "no start".into(),
    })
}

fn no_feasible_view(pool: &[(Vec<f64>, Eval)], options: &PlanOptions) -> Error {
    let count = |w: Why| pool.iter().filter(|(_, e)| e.why == Some(w)).count();
    Error::NotFound {
        what: "a feasible view",
        reason: format!(
            "none of {} configurations within the joint limits (and their local refinement) keeps the whole target in front of the camera and {} px inside the image: {} put a point behind the camera, {} put a point outside the image margin, {} look at the far side of the target",
            pool.len(),
            options.margin_px,
            count(Why::Behind),
            count(Why::OutOfImage),
            count(Why::FarSide)
        ),
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;
    use crate::locate::Locator;
    use crate::synth::scene::ArmScene;

    fn paper_options() -> PlanOptions {
        PlanOptions {
            focal_mm: crate::synth::scene::PAPER_FOCAL_MM,
            scale: 1.0,
            sigma_px: 0.25,
            k: 1,
            ..PlanOptions::default()
        }
    }

    fn plan(s: &ArmScene, o: &PlanOptions) -> Result<ViewPlan> {
        plan_views(
            &s.view.points,
            &s.view.sensor,
            &s.chain,
            &s.hand_from_camera,
            &s.ref_from_base,
            &s.joints,
            o,
        )
    }

    /// (planar position RMS, yaw RMS) of the single-view locator at `joints` (f and S
    /// known or estimated) over `trials` draws of 0.25 px uniform noise.
    fn monte_carlo(s: &ArmScene, joints: &[f64], known: bool, trials: usize, seed: u64) -> (f64, f64) {
        let view = s.view_at(joints).unwrap();
        let loc = Locator::for_arm_scene(s, known, Some(0.25));
        let mut rng = SceneRng::new(seed);
        let (mut pos, mut yaw) = (0.0, 0.0);
        let (x0, y0, yaw0) = crate::robot::base::planar_pose(&s.ref_from_base);
        for _ in 0..trials {
            let px: Vec<Vector2<f64>> = view.noisy_pixels_uniform(&mut rng, 0.25);
            let l = loc.locate_pixels(&px, joints).unwrap();
            let (x, y, w) = l.planar;
            pos += (x - x0).powi(2) + (y - y0).powi(2);
            yaw += (w - yaw0).powi(2);
        }
        ((pos / trials as f64).sqrt(), (yaw / trials as f64).sqrt())
    }

    /// Plans one view, checks it is feasible, and returns the plan with the Monte-Carlo
    /// (position, yaw) RMS of the planned and of the current (paper 150°) view.
    fn plan_and_measure(known: bool) -> (ViewPlan, (f64, f64), (f64, f64), f64) {
        let s = ArmScene::paper_150_youbot().unwrap();
        let t = std::time::Instant::now();
        let p = plan(
            &s,
            &PlanOptions {
                estimate_intrinsics: !known,
                ..paper_options()
            },
        )
        .unwrap();
        let took = t.elapsed().as_secs_f64();
        let q = &p.joints[0];
        let view = s.view_at(q).unwrap();
        let m = 10.0 - 1e-9;
        assert!(view
            .pixels
            .iter()
            .all(|px| px.x >= m && px.y >= m && px.x <= 767.0 - m && px.y <= 493.0 - m));
        s.chain.check_joints(q, &FkOptions::default()).unwrap();
        let planned = monte_carlo(&s, q, known, 500, 5);
        let now = monte_carlo(&s, &s.joints, known, 500, 5);
        let (px, py, pyaw) = p.predicted_std;
        let (cx, cy, cyaw) = p.current_std.unwrap();
        println!(
            "f, S {}: plan in {took:.3} s ({} evaluations), joints {q:?}\n  planned view: measured pos {:.4} mm yaw {:.5} deg, predicted pos {:.4} mm yaw {:.5} deg\n  paper 150° view: measured pos {:.4} mm yaw {:.5} deg, predicted pos {:.4} mm yaw {:.5} deg",
            if known { "known" } else { "estimated" },
            p.evaluations,
            planned.0 * 1e3,
            planned.1.to_degrees(),
            px.hypot(py) * 1e3,
            pyaw.to_degrees(),
            now.0 * 1e3,
            now.1.to_degrees(),
            cx.hypot(cy) * 1e3,
            cyaw.to_degrees()
        );
        // The Cramér-Rao prediction against the measurement, for the plan.
        assert!(
            (px.hypot(py) / planned.0 - 1.0).abs() < 0.2,
            "{} vs {}",
            px.hypot(py),
            planned.0
        );
        assert!((pyaw / planned.1 - 1.0).abs() < 0.2, "{pyaw} vs {}", planned.1);
        assert!(p.objective < p.current_objective.unwrap());
        (p, planned, now, took)
    }

    /// Issue 9: with f and S estimated from the image (the paper's method), the planned
    /// single view's measured planar base error is at most half the paper's 150° view's
    /// (which sits near the critical configuration), and the Cramér-Rao prediction is
    /// within 20 % of the Monte-Carlo measurement (500 trials, 0.25 px uniform noise).
    /// Planning takes < 1 s in the dev profile.
    #[test]
    fn planned_view_halves_the_paper_views_error_with_f_and_s_estimated() {
        let (_, planned, now, took) = plan_and_measure(false);
        assert!(planned.0 <= 0.5 * now.0, "{} vs {}", planned.0, now.0);
        assert!(took < 1.0, "planning took {took} s");
    }

    /// With f and S known the paper's view is already good (the bolt nearly fills the
    /// image): the plan still improves on it, as predicted.
    #[test]
    fn planned_view_beats_the_paper_view_with_known_intrinsics() {
        let (p, planned, now, _) = plan_and_measure(true);
        assert!(planned.0 < now.0, "{} vs {}", planned.0, now.0);
        let (cx, cy, _) = p.current_std.unwrap();
        assert!(
            (cx.hypot(cy) / now.0 - 1.0).abs() < 0.2,
            "{} vs {}",
            cx.hypot(cy),
            now.0
        );
    }

    #[test]
    fn planning_is_deterministic_and_more_views_help() {
        let s = ArmScene::paper_150_youbot().unwrap();
        let o = PlanOptions {
            samples: 2000,
            starts: 6,
            ..paper_options()
        };
        let a = plan(&s, &o).unwrap();
        let b = plan(&s, &o).unwrap();
        assert_eq!(a, b);
        let three = plan(&s, &PlanOptions { k: 3, ..o }).unwrap();
        assert_eq!(three.joints.len(), 3);
        assert!(three.objective < a.objective, "{} vs {}", three.objective, a.objective);
        // The predicted fused precision is what the fused estimator's covariance says.
        let obs: Vec<_> = three
            .joints
            .iter()
            .map(|q| (s.view_at(q).unwrap().pixels, q.clone()))
            .collect();
        let fused = crate::multiview::fuse::locate_base_multi(
            &s.view.points,
            &obs,
            &s.view.sensor,
            &s.chain,
            &s.hand_from_camera,
            &crate::multiview::fuse::FuseOptions {
                focal_mm: Some(o.focal_mm),
                scale: Some(1.0),
                sigma_px: Some(0.25),
                ..Default::default()
            },
        )
        .unwrap();
        let rel = (fused.planar_covariance - three.predicted_covariance).norm() / three.predicted_covariance.norm();
        assert!(rel < 1e-6, "{rel}");
    }

    #[test]
    fn no_feasible_view_says_why() {
        let s = ArmScene::paper_150_youbot().unwrap();
        // A 300 px margin leaves no room in a 494-row image.
        let e = plan(
            &s,
            &PlanOptions {
                margin_px: 300.0,
                samples: 200,
                ..paper_options()
            },
        )
        .unwrap_err();
        assert!(matches!(e, Error::NotFound { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("outside the image margin") && msg.contains("behind the camera"),
            "{msg}"
        );
        let mut q = s.joints.clone();
        q.pop();
        assert!(matches!(
            plan_views(
                &s.view.points,
                &s.view.sensor,
                &s.chain,
                &s.hand_from_camera,
                &s.ref_from_base,
                &q,
                &paper_options()
            ),
            Err(Error::JointCount { expected: 5, got: 4 })
        ));
        assert!(matches!(
            plan(
                &s,
                &PlanOptions {
                    k: 0,
                    ..paper_options()
                }
            ),
            Err(Error::InvalidValue { argument: "k", .. })
        ));
        for (k, samples, arg) in [(MAX_VIEWS + 1, 200, "k"), (1, MAX_SAMPLES + 1, "samples")] {
            let e = plan(
                &s,
                &PlanOptions {
                    k,
                    samples,
                    ..paper_options()
                },
            );
            assert!(
                matches!(e, Err(Error::InvalidValue { argument, .. }) if argument == arg),
                "{e:?}"
            );
        }
        // Coincident target points determine no pose: an error, never an infinite std.
        let e = plan_views(
            &[nalgebra::Vector3::zeros(); 6],
            &s.view.sensor,
            &s.chain,
            &s.hand_from_camera,
            &s.ref_from_base,
            &s.joints,
            &PlanOptions {
                samples: 200,
                ..paper_options()
            },
        );
        assert!(
            matches!(
                e,
                Err(Error::Collinear {
                    argument: "target_points",
                    ..
                })
            ),
            "{e:?}"
        );
    }
}
