//! The fused base pose from several views taken while the base stands still (issue 9,
//! part 3), with a covariance that carries pixel noise, joint-encoder noise and the
//! hand-eye uncertainty.
//!
//! # Model
//! View i has joints `q_i` and pixels `u_ij` of the target points `P_j`. The base does not
//! move, so every camera pose follows from one `ref_from_base = (R_b, t_b)`:
//!
//! ```text
//!     ref_from_camera_i = ref_from_base · base_from_hand(q_i) · hand_from_camera
//!     E(x) = ½ Σ_i Σ_j ρ(‖π(f, S, ref_from_camera_i, P_j) − u_ij‖²)
//! ```
//!
//! over `x = (f, S, δθ, δt)` (f and S only when not given; shared by all views), with the
//! left increment `R_b ← exp([δθ]×) R_b`, `t_b ← t_b + δt`. The camera of view i then moves
//! by `δθ_c = δθ`, `δT_c = δt − [T_c − t_b]× δθ`, so the pixel Jacobian is the camera's
//! ([`crate::camera::project_with_jacobian`]) times that 6×6 lever-arm map. It is minimised
//! by the crate's one Levenberg-Marquardt loop (`refine::lm_minimise`, generic over the
//! parameter count; this module implements its `LeastSquares` trait), started from every
//! view's single-view estimate ([`crate::solve::refine::estimate_camera`] composed with the
//! kinematics as in [`crate::locate`]); the lowest final cost wins. With one view the
//! single-view estimate is already the minimum, so the result is the [`crate::locate::Locator`]'s.
//!
//! # Covariance (the sandwich form)
//! The estimate is the *unweighted* least-squares solution, so its first-order error is
//! `δx = −(JᵀJ)⁻¹ Jᵀ δr` with `δr = ε + J_q δq + J_h δh` (pixel noise ε, joint readings
//! `δq`, hand-eye error `δh`), and
//!
//! ```text
//!     Σ_x = U (σ² JᵀJ + Σ_i K_i Σ_q K_iᵀ + K_h Σ_h K_hᵀ) U,   U = (JᵀJ)⁻¹,
//!     K_i = J_iᵀ J_q,i  (view i alone),   K_h = Σ_i J_iᵀ J_h,i  (all views together).
//! ```
//!
//! This is the covariance of the estimator actually computed (a weighted GLS solve with
//! `σ²I + J_q Σ_q J_qᵀ` per view would be slightly more efficient, but then it would not
//! describe our unweighted minimum). Joint readings of different views are independent,
//! so their term averages down with more views; the hand-eye error is the same in every
//! view, so `K_h` sums the views *before* the outer product and does not average down.
//! σ is `sigma_px` or `√(Σ‖r‖² / (2NV − p))`.
//!
//! Joint Jacobian: with the geometric Jacobian `(J_ω; J_v)` of the hand in the base frame
//! ([`SerialChain::jacobian`]) and `base_from_camera = (R_m, t_m)`, `base_from_hand` at
//! `p_h`, the camera moves by `δθ_c = R_b J_ω δq`, `δT_c = R_b (J_v − [t_m − p_h]× J_ω) δq`.
//! Hand-eye: `hand_from_camera = (exp([δφ]×) R̂_hc, t̂_hc + δu)`, increments in the hand
//! frame, order (δφ, δu) like every other covariance here; then `δθ_c = R_rh δφ`,
//! `δT_c = R_rh δu` with `R_rh` the rotation of ref_from_hand.
//!
//! Planar part: `(x, y, yaw)` of [`planar_pose`]; `yaw = atan2(r21, r11)` moves by
//! `δθ_z − r31 (r11 δθ_x + r21 δθ_y)/(r11² + r21²)` under the left increment, which is
//! the row of the 3×6 map from (δθ, δt) to (x, y, yaw) that gives `planar_covariance`.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

use crate::camera::{project_in_camera, Distortion, Intrinsics, Sensor, FULL_PARAMETERS};
use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::pose::{check_pose, Pose};
use crate::geometry::rotation::exp_so3;
use crate::robot::base::{planar_correction, planar_pose};
use crate::robot::base_jacobians::{base_point_jacobian, joint_to_camera, planar_jacobian};
use crate::robot::kinematics::SerialChain;
use crate::solve::lines::CameraEstimate;
use crate::solve::refine::{
    estimate_camera, lm_minimise, unit_covariance, DistortionMode, EstimateOptions, LeastSquares, LmOptions,
    RobustLoss, StopReason,
};

/// Options of [`locate_base_multi`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct FuseOptions {
    /// Known focal length (mm), held fixed; `None` estimates one f shared by all views.
    pub focal_mm: Option<f64>,
    /// Known scale factor S, held fixed; `None` estimates one S shared by all views.
    pub scale: Option<f64>,
    /// Known lens distortion (held fixed; zero for the paper's model).
    pub distortion: Distortion,
    /// Pixel noise σ (px); `None` estimates it from the fused residual.
    pub sigma_px: Option<f64>,
    /// Joint-encoder standard deviations, one per joint of the chain (rad or length unit);
    /// `None` treats the joints as exact.
    pub joint_sigma: Option<Vec<f64>>,
    /// Covariance (6×6, order δφ then δu, see the module doc) of `hand_from_camera`;
    /// `None` treats it as exact.
    pub hand_eye_covariance: Option<SMatrix<f64, 6, 6>>,
    /// The commanded base pose, for the planar correction.
    pub commanded_ref_from_base: Option<Pose>,
    /// Refine from every view's single-view estimate (true) or from the one with the
    /// lowest fused cost only.
    pub all_starts: bool,
    /// The Levenberg-Marquardt settings (also used for the single-view starts).
    pub lm: LmOptions,
}

crate::builder::with_methods!(FuseOptions {
    with_distortion => distortion: Distortion,
    with_all_starts => all_starts: bool,
    with_lm => lm: LmOptions,
} optional {
    with_focal_mm => focal_mm: f64,
    with_scale => scale: f64,
    with_sigma_px => sigma_px: f64,
    with_joint_sigma => joint_sigma: Vec<f64>,
    with_hand_eye_covariance => hand_eye_covariance: SMatrix<f64, 6, 6>,
    with_commanded_ref_from_base => commanded_ref_from_base: Pose,
});

impl Default for FuseOptions {
    fn default() -> Self {
        Self {
            focal_mm: None,
            scale: None,
            distortion: Distortion::default(),
            sigma_px: None,
            joint_sigma: None,
            hand_eye_covariance: None,
            commanded_ref_from_base: None,
            all_starts: true,
            lm: LmOptions::default(),
        }
    }
}

/// What the fused refinement did.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct FuseReport {
    /// Iterations of the winning start.
    pub iterations: usize,
    /// Its fused cost `½ Σ ρ(‖r‖²)` (px²) at the start.
    pub initial_cost: f64,
    /// Its cost at the end.
    pub final_cost: f64,
    /// Why it stopped.
    pub stop: StopReason,
    /// The view whose single-view estimate was the winning start.
    pub start_view: usize,
    /// How many starts were refined.
    pub starts_refined: usize,
}

/// The fused base pose of [`locate_base_multi`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct BaseEstimate {
    /// The base pose `ref_from_base`.
    pub ref_from_base: Pose,
    /// The shared intrinsics (estimated, or the given ones).
    pub intrinsics: Intrinsics,
    /// Total 6×6 covariance over (δθ, δt) (left rotation increment, then translation), as
    /// [`crate::locate::Location::base_covariance`].
    pub covariance: SMatrix<f64, 6, 6>,
    /// The pixel-noise part of `covariance`.
    pub covariance_pixels: SMatrix<f64, 6, 6>,
    /// The joint-encoder part of `covariance` (zero without `joint_sigma`).
    pub covariance_joints: SMatrix<f64, 6, 6>,
    /// The hand-eye part of `covariance` (zero without `hand_eye_covariance`).
    pub covariance_hand_eye: SMatrix<f64, 6, 6>,
    /// Total covariance of all 8 parameters (f, S, δθ, δt); zero rows and columns for f
    /// and S when given.
    pub full_covariance: SMatrix<f64, 8, 8>,
    /// True when some estimated direction is not observable (huge variances follow).
    pub unobservable: bool,
    /// The planar base pose (x, y, yaw).
    pub planar: (f64, f64, f64),
    /// Standard deviations of (x, y, yaw).
    pub planar_std: (f64, f64, f64),
    /// Covariance of (x, y, yaw).
    pub planar_covariance: Matrix3<f64>,
    /// The planar correction against `commanded_ref_from_base` ([`planar_correction`]).
    pub correction: Option<(f64, f64, f64)>,
    /// Covariance of the correction (dx, dy, dyaw).
    pub correction_covariance: Option<Matrix3<f64>>,
    /// Every view's own single-view camera estimate (the starts).
    pub camera_estimates: Vec<CameraEstimate>,
    /// Every view's camera pose under the fused base.
    pub ref_from_cameras: Vec<Pose>,
    /// Every view's RMS reprojection distance (px) under the fused solution.
    pub view_rms_px: Vec<f64>,
    /// RMS reprojection distance over all points of all views (px).
    pub rms_px: f64,
    /// The pixel σ behind the covariance (given or estimated).
    pub sigma_px_used: f64,
    /// The refinement report.
    pub report: FuseReport,
}

/// The 3×3 map from the measured planar pose (x, y, yaw) to the correction (dx, dy,
/// dyaw) of [`planar_correction`].
fn correction_jacobian(correction: (f64, f64, f64), measured_yaw: f64) -> Matrix3<f64> {
    let (s, c) = measured_yaw.sin_cos();
    let (dx, dy, _) = correction;
    Matrix3::new(-c, -s, dy, s, -c, -dx, 0.0, 0.0, -1.0)
}

/// A point of the fused parameter space.
#[derive(Debug, Clone, Copy)]
struct FState {
    intr: Intrinsics,
    ref_from_base: Pose,
}

/// The fused problem: the target, every view's pixels and `base_from_camera`.
struct Fused<'a> {
    points: &'a [Vector3<f64>],
    pixels: Vec<&'a [Vector2<f64>]>,
    base_from_cameras: Vec<Pose>,
    sensor: Sensor,
    loss: RobustLoss,
}

impl Fused<'_> {
    fn cost_of(&self, st: &FState) -> Option<f64> {
        let mut c = 0.0;
        for (pix, bc) in self.pixels.iter().zip(&self.base_from_cameras) {
            let cam = st.ref_from_base * *bc;
            for (p, m) in self.points.iter().zip(pix.iter()) {
                let px = project_in_camera(&self.sensor, &st.intr, &cam.inverse_transform_point(p))?;
                c += self.loss.rho((px - m).norm_squared()).0;
            }
        }
        Some(0.5 * c)
    }

    /// Σ‖r‖² per view (unweighted).
    fn view_sums(&self, st: &FState) -> Option<Vec<f64>> {
        let mut out = Vec::with_capacity(self.pixels.len());
        for (pix, bc) in self.pixels.iter().zip(&self.base_from_cameras) {
            let cam = st.ref_from_base * *bc;
            let mut s = 0.0;
            for (p, m) in self.points.iter().zip(pix.iter()) {
                let px = project_in_camera(&self.sensor, &st.intr, &cam.inverse_transform_point(p))?;
                s += (px - m).norm_squared();
            }
            out.push(s);
        }
        Some(out)
    }
}

/// [`Fused`] on the free coordinates `idx` (into (f, S, δθ, δt)).
struct FusedLsq<'a, 'b, const P: usize> {
    prob: &'a Fused<'b>,
    idx: [usize; P],
}

impl<const P: usize> LeastSquares<P> for FusedLsq<'_, '_, P> {
    type State = FState;

    fn cost(&self, x: &FState) -> Option<f64> {
        self.prob.cost_of(x)
    }

    fn linearise(&self, x: &FState) -> Option<(SMatrix<f64, P, P>, SVector<f64, P>, f64)> {
        let prob = self.prob;
        let mut a = SMatrix::<f64, P, P>::zeros();
        let mut g = SVector::<f64, P>::zeros();
        let mut c = 0.0;
        for (pix, bc) in prob.pixels.iter().zip(&prob.base_from_cameras) {
            let cam = x.ref_from_base * *bc;
            for (p, m) in prob.points.iter().zip(pix.iter()) {
                let (px, j, _) = base_point_jacobian(&prob.sensor, &x.intr, &x.ref_from_base, &cam, p)?;
                let r = px - m;
                let (rho, w) = prob.loss.rho(r.norm_squared());
                c += rho;
                let jp = SMatrix::<f64, 2, P>::from_fn(|row, col| j[(row, self.idx[col])]);
                a += jp.transpose() * jp * w;
                g += jp.transpose() * r * w;
            }
        }
        Some((a, g, 0.5 * c))
    }

    fn apply(&self, x: &FState, delta: &SVector<f64, P>) -> Option<FState> {
        let mut full = [0.0; 8];
        for (c, &k) in self.idx.iter().enumerate() {
            full[k] = delta[c];
        }
        let mut s = *x;
        s.intr.focal_mm += full[0];
        s.intr.scale += full[1];
        if !(s.intr.focal_mm > 0.0 && s.intr.scale > 0.0 && s.intr.focal_mm.is_finite()) {
            return None;
        }
        let dtheta = Vector3::new(full[2], full[3], full[4]);
        s.ref_from_base.rotation = exp_so3(&dtheta) * x.ref_from_base.rotation;
        s.ref_from_base.translation += Vector3::new(full[5], full[6], full[7]);
        Some(s)
    }

    fn magnitude(&self, x: &FState) -> SVector<f64, P> {
        SVector::<f64, P>::from_fn(|c, _| {
            1.0 + match self.idx[c] {
                0 => x.intr.focal_mm.abs(),
                1 => x.intr.scale.abs(),
                k @ 5..=7 => x.ref_from_base.translation[k - 5].abs(),
                _ => 0.0,
            }
        })
    }

    fn zero_cost(&self) -> f64 {
        1e-30 * (self.prob.points.len() * self.prob.pixels.len()) as f64
    }
}

/// LM on the free coordinates `free`, dispatched to a fixed size (6, 7 or 8).
fn run_fused_lm(
    prob: &Fused,
    free: &[usize],
    x0: FState,
    opts: &LmOptions,
) -> Result<(FState, crate::solve::refine::LmCore)> {
    macro_rules! dispatch {
        ($($p:literal),*) => {
            match free.len() {
                $($p => {
                    let mut idx = [0usize; $p];
                    idx.copy_from_slice(free);
                    lm_minimise(&FusedLsq::<$p> { prob, idx }, x0, opts)
                })*
                n => Err(Error::Degenerate {
                    what: "fused base pose",
                    reason: format!("{n} free parameters is not a supported model (6 to 8)"),
                }),
            }
        };
    }
    dispatch!(6, 7, 8)
}

/// Input checks of [`locate_base_multi`]; returns every view's `(base_from_hand,
/// base_from_camera)`.
fn check_views<PX, Q>(
    target_points: &[Vector3<f64>],
    observations: &[(PX, Q)],
    chain: &SerialChain,
    hand_from_camera: &Pose,
    options: &FuseOptions,
) -> Result<Vec<(Pose, Pose)>>
where
    PX: AsRef<[Vector2<f64>]>,
    Q: AsRef<[f64]>,
{
    if observations.is_empty() {
        return Err(Error::TooFewPoints {
            what: "the fused base pose",
            need: 1,
            got: 0,
            hint: "; observations must hold at least one (pixels, joints) view",
        });
    }
    check_finite("target_points", target_points.iter().flat_map(|p| p.iter()))?;
    check_pose("hand_from_camera", hand_from_camera)?;
    if let Some(c) = &options.commanded_ref_from_base {
        // Unchecked, a NaN commanded rotation gave an Ok estimate with a NaN yaw correction
        // (fuzz/regressions/multiview/).
        check_pose("commanded_ref_from_base", c)?;
    }
    if let Some(f) = options.focal_mm {
        check_positive("focal_mm", f)?;
    }
    if let Some(s) = options.scale {
        check_positive("scale", s)?;
    }
    if let Some(s) = options.sigma_px {
        crate::error::check_sigma_px(s)?;
    }
    check_finite("distortion", options.distortion.to_opencv().iter())?;
    options.lm.validate()?;
    if let Some(js) = &options.joint_sigma {
        if js.len() != chain.dof() {
            return Err(Error::LengthMismatch {
                left: "joint_sigma",
                left_len: js.len(),
                right: "the chain's moving joints",
                right_len: chain.dof(),
            });
        }
        for &v in js {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidValue {
                    argument: "joint_sigma",
                    value: v,
                    reason: "every entry must be finite and >= 0",
                });
            }
        }
    }
    if let Some(h) = &options.hand_eye_covariance {
        check_finite("hand_eye_covariance", h.iter())?;
        for k in 0..6 {
            if h[(k, k)] < 0.0 {
                return Err(Error::InvalidValue {
                    argument: "hand_eye_covariance",
                    value: h[(k, k)],
                    reason: "diagonal entries (variances) must be >= 0",
                });
            }
        }
    }
    let in_view = |row: usize, e: Error| Error::InRow {
        argument: "observations",
        row,
        error: Box::new(e),
    };
    let mut out = Vec::with_capacity(observations.len());
    for (i, (pixels, joints)) in observations.iter().enumerate() {
        let pixels = pixels.as_ref();
        if pixels.len() != target_points.len() {
            return Err(in_view(
                i,
                Error::LengthMismatch {
                    left: "pixels",
                    left_len: pixels.len(),
                    right: "target_points",
                    right_len: target_points.len(),
                },
            ));
        }
        check_finite("pixels", pixels.iter().flat_map(|p| p.iter())).map_err(|e| in_view(i, e))?;
        let base_from_hand = chain.base_from_tip(joints.as_ref()).map_err(|e| in_view(i, e))?;
        out.push((base_from_hand, base_from_hand * *hand_from_camera));
    }
    Ok(out)
}

/// The base pose from several views taken while the base stands still, with f and S
/// shared (estimated when not given) and the covariance of pixel noise, joint noise and
/// hand-eye uncertainty (module doc). `observations` are `(pixels in target order,
/// joints)`; one view is allowed (the single-view [`crate::locate::Locator`] result). Lengths:
/// target points, `hand_from_camera` and the chain share one unit.
///
/// # Errors
/// [`Error::TooFewPoints`] for no views; [`Error::InRow`] (argument `observations`, the
/// view's index) wrapping [`Error::LengthMismatch`] for a pixel count other than the
/// target's, [`Error::JointCount`] / [`Error::JointLimit`] / [`Error::NonFinite`] for bad
/// joints, or the single-view estimation error of that view; [`Error::LengthMismatch`]
/// for a `joint_sigma` of the wrong length; [`Error::InvalidValue`] for bad options;
/// [`Error::NonFinite`], [`Error::InvalidValue`] (beyond ±`MAX_COORDINATE`) or a rotation
/// error for a bad `hand_from_camera` or `commanded_ref_from_base`;
/// [`Error::NotConverged`] when no start converged; [`Error::Degenerate`] when σ cannot
/// be estimated (no degrees of freedom left and no `sigma_px`).
pub fn locate_base_multi<PX, Q>(
    target_points: &[Vector3<f64>],
    observations: &[(PX, Q)],
    sensor: &Sensor,
    chain: &SerialChain,
    hand_from_camera: &Pose,
    options: &FuseOptions,
) -> Result<BaseEstimate>
where
    PX: AsRef<[Vector2<f64>]>,
    Q: AsRef<[f64]>,
{
    let frames = check_views(target_points, observations, chain, hand_from_camera, options)?;
    let est_opts = EstimateOptions {
        focal_mm: options.focal_mm,
        scale: options.scale,
        distortion: if options.distortion.is_zero() {
            DistortionMode::None
        } else {
            DistortionMode::Given(options.distortion)
        },
        sigma_px: options.sigma_px,
        lm: options.lm,
        ..EstimateOptions::default()
    };
    let prob = Fused {
        points: target_points,
        pixels: observations.iter().map(|(p, _)| p.as_ref()).collect(),
        base_from_cameras: frames.iter().map(|(_, bc)| *bc).collect(),
        sensor: *sensor,
        loss: options.lm.loss,
    };
    // Single-view starts, ranked by their fused cost.
    let mut camera_estimates = Vec::with_capacity(observations.len());
    let mut starts: Vec<(f64, usize, FState)> = Vec::with_capacity(observations.len());
    for (i, (pixels, _)) in observations.iter().enumerate() {
        let est = estimate_camera(target_points, pixels.as_ref(), sensor, &est_opts).map_err(|e| Error::InRow {
            argument: "observations",
            row: i,
            error: Box::new(e),
        })?;
        let st = FState {
            intr: est.intrinsics,
            ref_from_base: est.ref_from_camera * frames[i].1.inverse(),
        };
        if let Some(c) = prob.cost_of(&st) {
            starts.push((c, i, st));
        }
        camera_estimates.push(est);
    }
    if starts.is_empty() {
        return Err(Error::Degenerate {
            what: "fused base pose",
            reason: "every single-view start puts a target point behind another view's camera".into(),
        });
    }
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if !options.all_starts {
        starts.truncate(1);
    }
    let free: Vec<usize> = (0..8)
        .filter(|&k| match k {
            0 => options.focal_mm.is_none(),
            1 => options.scale.is_none(),
            _ => true,
        })
        .collect();
    let mut best: Option<(FState, crate::solve::refine::LmCore, usize)> = None;
    let mut unconverged: Option<(crate::solve::refine::LmCore, usize)> = None;
    let mut first_err = None;
    let refined = starts.len();
    for (_, view, st) in starts {
        match run_fused_lm(&prob, &free, st, &options.lm) {
            Ok((x, core)) if core.stop.converged() => {
                if best.as_ref().is_none_or(|b| core.final_cost < b.1.final_cost) {
                    best = Some((x, core, view));
                }
            }
            Ok((_, core)) => {
                unconverged.get_or_insert((core, view));
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    let Some((x, core, start_view)) = best else {
        return Err(match (unconverged, first_err) {
            (Some((core, view)), _) => Error::NotConverged {
                what: "fused base pose",
                reason: format!(
                    "{} after {} iterations from view {view}'s start (cost {:.6e} -> {:.6e} px²); raise lm.max_iterations",
                    core.stop.name(),
                    core.iterations,
                    core.initial_cost,
                    core.final_cost
                ),
            },
            (None, Some(e)) => e,
            (None, None) => Error::Degenerate {
                what: "fused base pose",
                reason: "no start".into(),
            },
        });
    };
    let report = FuseReport {
        iterations: core.iterations,
        initial_cost: core.initial_cost,
        final_cost: core.final_cost,
        stop: core.stop,
        start_view,
        starts_refined: refined,
    };
    finish(
        &prob,
        observations,
        &frames,
        chain,
        x,
        &free,
        options,
        camera_estimates,
        report,
    )
}

#[allow(clippy::too_many_arguments)]
fn finish<PX, Q>(
    prob: &Fused,
    observations: &[(PX, Q)],
    frames: &[(Pose, Pose)],
    chain: &SerialChain,
    x: FState,
    free: &[usize],
    options: &FuseOptions,
    camera_estimates: Vec<CameraEstimate>,
    report: FuseReport,
) -> Result<BaseEstimate>
where
    Q: AsRef<[f64]>,
{
    let degenerate = |reason: String| Error::Degenerate {
        what: "fused base pose",
        reason,
    };
    let b = x.ref_from_base;
    let mut jtj = SMatrix::<f64, 8, 8>::zeros();
    let mut joint_term = SMatrix::<f64, 8, 8>::zeros();
    let mut kh = SMatrix::<f64, 8, 6>::zeros();
    for (i, ((base_from_hand, base_from_camera), (_, joints))) in frames.iter().zip(observations).enumerate() {
        let cam = b * *base_from_camera;
        let dq = match &options.joint_sigma {
            Some(_) => Some(joint_to_camera(
                chain,
                joints.as_ref(),
                &b,
                base_from_hand,
                base_from_camera,
            )?),
            None => None,
        };
        let r_rh = b.rotation * base_from_hand.rotation;
        let mut dh = SMatrix::<f64, 6, 6>::zeros();
        dh.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_rh);
        dh.fixed_view_mut::<3, 3>(3, 3).copy_from(&r_rh);
        let mut kq = nalgebra::DMatrix::<f64>::zeros(8, chain.dof());
        for (index, p) in prob.points.iter().enumerate() {
            let Some((_, j, jpose)) = base_point_jacobian(&prob.sensor, &x.intr, &b, &cam, p) else {
                let depth = cam.inverse_transform_point(p).z;
                return Err(Error::InRow {
                    argument: "observations",
                    row: i,
                    error: Box::new(Error::BehindCamera { index, depth }),
                });
            };
            jtj += j.transpose() * j;
            if let Some(dq) = &dq {
                kq += j.transpose() * (jpose * dq);
            }
            kh += j.transpose() * (jpose * dh);
        }
        if let Some(js) = &options.joint_sigma {
            let sq =
                nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(js.len(), js.iter().map(|s| s * s)));
            let t = &kq * sq * kq.transpose();
            joint_term += SMatrix::<f64, 8, 8>::from_fn(|r, c| t[(r, c)]);
        }
    }
    // U = (JᵀJ)⁻¹ on the estimated block, through the camera refinement's inverse (Jacobi
    // scaling, eigenvalue floor and unobservability flag), embedded at its 13 slots.
    let mut estimated = [false; FULL_PARAMETERS];
    for &k in free {
        estimated[k] = true;
    }
    let mut big = SMatrix::<f64, FULL_PARAMETERS, FULL_PARAMETERS>::zeros();
    big.fixed_view_mut::<8, 8>(0, 0).copy_from(&jtj);
    let (unit13, unobservable) = unit_covariance(&big, &estimated);
    let u = unit13.fixed_view::<8, 8>(0, 0).into_owned();
    let sums = prob
        .view_sums(&x)
        .ok_or_else(|| degenerate("a target point is behind a camera at the fused solution".into()))?;
    let n_res = 2 * prob.points.len() * prob.pixels.len();
    let ss: f64 = sums.iter().sum();
    let sigma = match options.sigma_px {
        Some(s) => s,
        None => {
            let dof = n_res.saturating_sub(free.len());
            if dof == 0 {
                return Err(degenerate(format!(
                    "no degrees of freedom left to estimate the pixel noise ({n_res} residuals, {} parameters); give sigma_px",
                    free.len()
                )));
            }
            (ss / dof as f64).sqrt()
        }
    };
    let pixel_cov = u * (sigma * sigma);
    let joint_cov = u * joint_term * u;
    let hand_eye_cov = match &options.hand_eye_covariance {
        Some(h) => {
            let sym = (h + h.transpose()) * 0.5;
            u * kh * sym * kh.transpose() * u
        }
        None => SMatrix::<f64, 8, 8>::zeros(),
    };
    let full = pixel_cov + joint_cov + hand_eye_cov;
    let block = |m: &SMatrix<f64, 8, 8>| m.fixed_view::<6, 6>(2, 2).into_owned();
    let covariance = block(&full);
    let pj = planar_jacobian(&b);
    let planar_covariance = pj * covariance * pj.transpose();
    let sd = |k: usize| planar_covariance[(k, k)].max(0.0).sqrt();
    let planar = planar_pose(&b);
    let correction = options.commanded_ref_from_base.map(|c| planar_correction(&c, &b));
    let correction_covariance = correction.map(|c| {
        let jc = correction_jacobian(c, planar.2);
        jc * planar_covariance * jc.transpose()
    });
    let per_view = prob.points.len().max(1) as f64;
    let all_finite = b
        .translation
        .iter()
        .chain(b.rotation.iter())
        .chain(full.iter())
        .chain(sums.iter())
        .all(|v| v.is_finite());
    if !all_finite {
        return Err(degenerate("a non-finite value came out".into()));
    }
    Ok(BaseEstimate {
        ref_from_base: b,
        intrinsics: x.intr,
        covariance,
        covariance_pixels: block(&pixel_cov),
        covariance_joints: block(&joint_cov),
        covariance_hand_eye: block(&hand_eye_cov),
        full_covariance: full,
        unobservable,
        planar,
        planar_std: (sd(0), sd(1), sd(2)),
        planar_covariance,
        correction,
        correction_covariance,
        camera_estimates,
        ref_from_cameras: prob.base_from_cameras.iter().map(|bc| b * *bc).collect(),
        view_rms_px: sums.iter().map(|s| (s / per_view).sqrt()).collect(),
        rms_px: (ss / (per_view * prob.pixels.len() as f64)).sqrt(),
        sigma_px_used: sigma,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rotation::log_so3;
    use crate::locate::Locator;
    use crate::synth::scene::{ArmScene, Scene, SceneRng};

    /// The paper's 150° youBot scene and four more arm configurations (joints moved by up
    /// to ±0.25 rad) that keep the bolt 30 px inside the image; the base stands still.
    fn five_views() -> (ArmScene, Vec<(Vec<f64>, Scene)>) {
        let s = ArmScene::paper_150_youbot().unwrap();
        let views = s.views_around(&mut SceneRng::new(31), 5, 0.25, 30.0).unwrap();
        (s, views)
    }

    fn options(s: &ArmScene, known: bool, sigma: Option<f64>) -> FuseOptions {
        FuseOptions {
            focal_mm: known.then_some(s.view.intrinsics.focal_mm),
            scale: known.then_some(s.view.intrinsics.scale),
            sigma_px: sigma,
            commanded_ref_from_base: Some(s.ref_from_base),
            ..FuseOptions::default()
        }
    }

    fn run(s: &ArmScene, obs: &[(Vec<Vector2<f64>>, Vec<f64>)], o: &FuseOptions) -> Result<BaseEstimate> {
        locate_base_multi(&s.view.points, obs, &s.view.sensor, &s.chain, &s.hand_from_camera, o)
    }

    /// (δθ, δt) of `est` against the truth, in the covariance's order.
    fn error6(est: &Pose, truth: &Pose) -> SVector<f64, 6> {
        let dr = log_so3(&(est.rotation * truth.rotation.transpose()));
        let dt = est.translation - truth.translation;
        SVector::<f64, 6>::from_column_slice(&[dr.x, dr.y, dr.z, dt.x, dt.y, dt.z])
    }

    fn nees(e: &SVector<f64, 6>, cov: &SMatrix<f64, 6, 6>) -> f64 {
        let inv = cov.try_inverse().unwrap();
        (e.transpose() * inv * e)[0]
    }

    #[test]
    fn five_exact_views_recover_the_base_exactly() {
        let (s, views) = five_views();
        let obs: Vec<_> = views.iter().map(|(q, v)| (v.pixels.clone(), q.clone())).collect();
        for known in [true, false] {
            let b = run(&s, &obs, &options(&s, known, Some(0.25))).unwrap();
            let e = error6(&b.ref_from_base, &s.ref_from_base);
            assert!(e.norm() < 1e-9, "known {known}: {e:?}");
            assert!((b.intrinsics.focal_mm - s.view.intrinsics.focal_mm).abs() < 1e-9);
            assert!(b.rms_px < 1e-9 && b.view_rms_px.len() == 5);
            let (dx, dy, dyaw) = b.correction.unwrap();
            assert!(dx.abs() < 1e-9 && dy.abs() < 1e-9 && dyaw.abs() < 1e-9);
            assert_eq!(b.camera_estimates.len(), 5);
            for (c, (_, v)) in b.ref_from_cameras.iter().zip(&views) {
                assert!((c.translation - v.ref_from_camera.translation).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn one_view_is_the_single_view_locator() {
        let s = ArmScene::paper_150_youbot().unwrap();
        let noisy = s.view.noisy_pixels_uniform(&mut SceneRng::new(3), 0.25);
        for (known, sigma) in [(false, None), (true, Some(0.25)), (false, Some(0.25))] {
            let loc = Locator::for_arm_scene(&s, known, sigma);
            let single = loc.locate_pixels(&noisy, &s.joints).unwrap();
            let fused = loc.locate_multi(&[(noisy.clone(), s.joints.clone())]).unwrap();
            let e = error6(&fused.ref_from_base, &single.ref_from_base);
            assert!(e.norm() < 1e-9, "known {known}: pose differs by {e:?}");
            let rel = (fused.covariance - single.base_covariance).norm() / single.base_covariance.norm();
            assert!(rel < 1e-6, "known {known}: covariance differs by {rel:e}");
            let (a, b) = (fused.planar_std, single.planar_std);
            assert!((a.0 - b.0).abs() < 1e-6 * b.0 && (a.1 - b.1).abs() < 1e-6 * b.1);
            // The Locator reads the yaw variance off δθ_z alone (a level base); the fused
            // planar map adds the tilt coupling of yaw = atan2(r21, r11), a small change.
            assert!((a.2 - b.2).abs() < 1e-2 * b.2, "yaw std {} vs {}", a.2, b.2);
            assert_eq!(fused.report.starts_refined, 1);
        }
    }

    /// Issue 9: at 0.25 px uniform noise, f and S shared and estimated, 5 views give at most
    /// half the single-view base position RMS (500 trials), and the NEES of the 6-D base
    /// error against the propagated covariance is within 20 % of 6.
    #[test]
    fn five_views_halve_the_base_error_and_the_covariance_is_consistent() {
        let (s, views) = five_views();
        let o = options(&s, false, Some(0.25));
        let loc = Locator::for_arm_scene(&s, false, Some(0.25));
        let mut rng = SceneRng::new(2024);
        let trials = 500;
        let (mut single_ss, mut fused_ss, mut nees_sum) = (0.0, 0.0, 0.0);
        for _ in 0..trials {
            let obs: Vec<_> = views
                .iter()
                .map(|(q, v)| (v.noisy_pixels_uniform(&mut rng, 0.25), q.clone()))
                .collect();
            let single = loc.locate_pixels(&obs[0].0, &obs[0].1).unwrap();
            single_ss += (single.ref_from_base.translation - s.ref_from_base.translation).norm_squared();
            let b = run(&s, &obs, &o).unwrap();
            let e = error6(&b.ref_from_base, &s.ref_from_base);
            fused_ss += (b.ref_from_base.translation - s.ref_from_base.translation).norm_squared();
            nees_sum += nees(&e, &b.covariance);
        }
        let single_rms = (single_ss / trials as f64).sqrt();
        let fused_rms = (fused_ss / trials as f64).sqrt();
        let mean_nees = nees_sum / trials as f64;
        println!(
            "base position RMS: single view {:.3} mm, 5 views fused {:.3} mm (ratio {:.3}); mean NEES {mean_nees:.3}",
            single_rms * 1e3,
            fused_rms * 1e3,
            fused_rms / single_rms
        );
        assert!(fused_rms <= 0.5 * single_rms, "{fused_rms} vs {single_rms}");
        assert!((mean_nees - 6.0).abs() <= 1.2, "NEES {mean_nees}");
    }

    /// Joint-encoder noise alone (exact pixels, noisy joint readings): the Monte-Carlo spread
    /// of the base matches the propagated joint covariance (NEES ≈ 6, per-axis std within
    /// 15 %).
    #[test]
    fn joint_noise_propagation_matches_monte_carlo() {
        let (s, views) = five_views();
        let js = vec![1e-3, 2e-3, 1e-3, 1.5e-3, 1e-3];
        let o = FuseOptions {
            joint_sigma: Some(js.clone()),
            ..options(&s, true, Some(1e-9))
        };
        let mut rng = SceneRng::new(77);
        let trials = 300;
        let mut sq = SVector::<f64, 6>::zeros();
        let (mut nees_sum, mut predicted) = (0.0, SMatrix::<f64, 6, 6>::zeros());
        for _ in 0..trials {
            let obs: Vec<_> = views
                .iter()
                .map(|(q, v)| {
                    let noisy: Vec<f64> = q.iter().zip(&js).map(|(a, s)| a + s * rng.gaussian()).collect();
                    (v.pixels.clone(), noisy)
                })
                .collect();
            let b = run(&s, &obs, &o).unwrap();
            let e = error6(&b.ref_from_base, &s.ref_from_base);
            sq += e.component_mul(&e);
            nees_sum += nees(&e, &b.covariance);
            predicted = b.covariance_joints;
            assert!(b.covariance_pixels.norm() < 1e-6 * b.covariance_joints.norm());
        }
        let mean_nees = nees_sum / trials as f64;
        println!("joint noise: mean NEES {mean_nees:.3}");
        for k in 0..6 {
            let (mc, pr) = ((sq[k] / trials as f64).sqrt(), predicted[(k, k)].sqrt());
            println!("axis {k}: Monte Carlo std {mc:.3e}, predicted {pr:.3e}");
            assert!((mc / pr - 1.0).abs() < 0.15, "axis {k}: {mc} vs {pr}");
        }
        assert!((mean_nees - 6.0).abs() <= 1.2, "NEES {mean_nees}");
    }

    /// A hand-eye error is shared by every view: the Monte-Carlo spread under a perturbed
    /// hand_from_camera matches the hand-eye covariance term, which does not shrink with
    /// more views the way pixel noise does.
    #[test]
    fn hand_eye_covariance_propagates_and_does_not_average_down() {
        let (s, views) = five_views();
        let sh = SVector::<f64, 6>::from_column_slice(&[2e-3, 1e-3, 3e-3, 1e-3, 2e-3, 1e-3]);
        let cov_h = SMatrix::<f64, 6, 6>::from_diagonal(&sh.component_mul(&sh));
        let o = FuseOptions {
            hand_eye_covariance: Some(cov_h),
            ..options(&s, true, Some(1e-9))
        };
        let obs: Vec<_> = views.iter().map(|(q, v)| (v.pixels.clone(), q.clone())).collect();
        let mut rng = SceneRng::new(8);
        let trials = 300;
        let mut nees_sum = 0.0;
        let mut predicted = SMatrix::<f64, 6, 6>::zeros();
        for _ in 0..trials {
            let d = SVector::<f64, 6>::from_fn(|k, _| sh[k] * rng.gaussian());
            let he = Pose::new(
                exp_so3(&Vector3::new(d[0], d[1], d[2])) * s.hand_from_camera.rotation,
                s.hand_from_camera.translation + Vector3::new(d[3], d[4], d[5]),
            );
            let b = locate_base_multi(&s.view.points, &obs, &s.view.sensor, &s.chain, &he, &o).unwrap();
            nees_sum += nees(&error6(&b.ref_from_base, &s.ref_from_base), &b.covariance);
            predicted = b.covariance_hand_eye;
        }
        let mean_nees = nees_sum / trials as f64;
        println!("hand-eye noise: mean NEES {mean_nees:.3}");
        assert!((mean_nees - 6.0).abs() <= 1.2, "NEES {mean_nees}");
        let one = run(&s, &obs[..1], &o).unwrap();
        // Five views shrink the pixel part by ~5, but not the hand-eye part.
        assert!(predicted.trace() > 0.3 * one.covariance_hand_eye.trace());
    }

    #[test]
    fn bad_observations_are_errors_that_name_the_view() {
        let (s, views) = five_views();
        let mut obs: Vec<_> = views.iter().map(|(q, v)| (v.pixels.clone(), q.clone())).collect();
        let o = options(&s, true, Some(0.25));
        let empty: Vec<(Vec<Vector2<f64>>, Vec<f64>)> = Vec::new();
        assert!(matches!(run(&s, &empty, &o), Err(Error::TooFewPoints { got: 0, .. })));
        obs[2].1.pop();
        let e = run(&s, &obs, &o).unwrap_err();
        assert!(
            matches!(&e, Error::InRow { row: 2, error, .. } if matches!(**error, Error::JointCount { expected: 5, got: 4 }))
        );
        assert!(e.to_string().contains("observations row 2"), "{e}");
        obs[2].1 = views[2].0.clone();
        obs[3].0.pop();
        let e = run(&s, &obs, &o).unwrap_err();
        assert!(
            matches!(&e, Error::InRow { row: 3, error, .. } if matches!(**error, Error::LengthMismatch { left_len: 5, right_len: 6, .. })),
            "{e}"
        );
        obs[3].0 = views[3].1.pixels.clone();
        obs[1].1[0] = f64::NAN;
        assert!(matches!(run(&s, &obs, &o), Err(Error::InRow { row: 1, .. })));
        obs[1].1 = views[1].0.clone();
        let bad = FuseOptions {
            joint_sigma: Some(vec![1e-3; 3]),
            ..o.clone()
        };
        assert!(matches!(
            run(&s, &obs, &bad),
            Err(Error::LengthMismatch {
                left: "joint_sigma",
                ..
            })
        ));
        assert!(run(&s, &obs, &o).is_ok());
    }

    #[test]
    fn planar_jacobian_matches_finite_differences() {
        let truth = Pose::new(exp_so3(&Vector3::new(0.05, -0.08, 1.2)), Vector3::new(0.3, -0.2, 0.01));
        let p = planar_jacobian(&truth);
        let (x0, y0, yaw0) = planar_pose(&truth);
        for k in 0..6 {
            let mut d = [0.0; 6];
            d[k] = 1e-7;
            let moved = Pose::new(
                exp_so3(&Vector3::new(d[0], d[1], d[2])) * truth.rotation,
                truth.translation + Vector3::new(d[3], d[4], d[5]),
            );
            let (x, y, yaw) = planar_pose(&moved);
            let fd = [(x - x0) / 1e-7, (y - y0) / 1e-7, (yaw - yaw0) / 1e-7];
            for r in 0..3 {
                assert!(
                    (fd[r] - p[(r, k)]).abs() < 1e-6,
                    "row {r} col {k}: {} vs {}",
                    fd[r],
                    p[(r, k)]
                );
            }
        }
    }
}
