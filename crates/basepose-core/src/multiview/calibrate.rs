//! Multi-image intrinsics calibration (issue #9, SPEC §3.2): one focal length f, scale
//! factor S (and optionally lens distortion) shared by V images of known targets, with a
//! camera pose `ref_from_camera` per image.
//!
//! The estimate minimises all reprojection errors at once,
//!
//! ```text
//!     E(c, x₁…x_V) = ½ Σ_v Σ_i ρ(‖π(c, x_v, P_vi) − u_vi‖²),
//! ```
//!
//! with `c = (f, S, k1, k2, p1, p2, k3)` the shared block (coefficients held fixed take no
//! part) and `x_v = (δθ, T)` the pose of view v (left increment `R ← exp([δθ]×)·R`, T the
//! camera centre in {R}), by Levenberg-Marquardt (Marquardt 1963, Nielsen's damping
//! update) with the analytic Jacobian of [`crate::camera::project_with_full_jacobian`].
//!
//! Start: each view alone by [`estimate_camera`] (linear line-plane starts + LM), then the
//! median f and S over the views that succeeded (robust to a view near the critical
//! configuration, SPEC §3.1), then each view's pose again with that f and S held fixed.
//!
//! The normal equations have arrow structure (the shared block couples to every view,
//! views do not couple to each other):
//!
//! ```text
//!     [ U   W₁ … W_V ] [δc ]     [g_c]
//!     [ W₁ᵀ V₁       ] [δx₁]  = −[g₁ ]
//!     [ ⋮       ⋱    ] [ ⋮ ]     [ ⋮ ]
//! ```
//!
//! and are solved by the Schur complement on the shared block,
//! `(U − Σ W_v V_v⁻¹ W_vᵀ) δc = −g_c + Σ W_v V_v⁻¹ g_v`, `δx_v = −V_v⁻¹ (g_v + W_vᵀ δc)`,
//! O(V) with fixed-size 6×6 and 7×7 blocks (the bundle-adjustment reduction, Triggs et al.
//! 2000). [`NormalSolver::Dense`] solves the same system as one dense Cholesky (kept for
//! the benchmark that measured the choice, `benches/calibrate.rs`).
//!
//! Covariance of the shared parameters: `σ² (U − Σ W_v V_v⁻¹ W_vᵀ)⁻¹` at the optimum with
//! no damping (the shared block of the inverse of the whole normal matrix), σ the caller's
//! `sigma_px` or `√(Σ‖r‖² / (2ΣN − p))`.

use nalgebra::{Cholesky, DMatrix, DVector, Matrix6, SMatrix, SVector, Vector2, Vector3, Vector6};

use crate::camera::{project_with_full_jacobian, Distortion, Intrinsics, Sensor};
use crate::error::{Error, Result};
use crate::geometry::pose::Pose;
use crate::geometry::rotation::exp_so3;
use crate::solve::lines::{validate_correspondences, LineOptions};
use crate::solve::refine::{
    estimate_camera, Damping, DistortionMode, EstimateOptions, LmOptions, LmReport, StartKind, StopReason,
};

/// Number of shared parameters: f, S, k1, k2, p1, p2, k3.
pub const SHARED_PARAMETERS: usize = 7;

/// Names of the shared parameters, in the order of [`IntrinsicsCalibration::covariance`].
pub const SHARED_NAMES: [&str; SHARED_PARAMETERS] = ["focal_mm", "scale", "k1", "k2", "p1", "p2", "k3"];

/// Columns of the 13-parameter point Jacobian that hold the shared parameters.
const SHARED_COLUMNS: [usize; SHARED_PARAMETERS] = [0, 1, 8, 9, 10, 11, 12];

/// Variance inflation (Jacobi-scaled) above which a shared direction is unobservable.
const UNOBSERVABLE_VIF: f64 = 1e10;

/// One image of a known target: its points in {R} and their measured pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationView {
    /// Target points in {R} (the length unit of the poses).
    pub object_points: Vec<Vector3<f64>>,
    /// Their measured pixels (OpenCV convention: pixel centre of column c, row r at (c, r)).
    pub pixels: Vec<Vector2<f64>>,
}

impl CalibrationView {
    /// A view from its points and pixels (checked by [`calibrate_intrinsics`]).
    pub fn new(object_points: Vec<Vector3<f64>>, pixels: Vec<Vector2<f64>>) -> Self {
        Self { object_points, pixels }
    }
}

/// How the damped normal equations are solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum NormalSolver {
    /// Schur complement on the shared block: O(V), the fastest at every V measured.
    #[default]
    Schur,
    /// One dense Cholesky of the whole (p + 6V)² matrix: O(V³), for comparison.
    Dense,
}

/// Options of [`calibrate_intrinsics`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CalibrateOptions {
    /// Lens distortion: none, given (held fixed) or estimated (shared by all views), with
    /// the semantics of [`DistortionMode`].
    pub distortion: DistortionMode,
    /// Known pixel noise standard deviation for the covariance; `None` estimates it from
    /// the residual with 2ΣN − p degrees of freedom.
    pub sigma_px: Option<f64>,
    /// The joint refinement (the per-view starts use the default settings with this loss).
    pub lm: LmOptions,
    /// The per-view linear starts.
    pub line: LineOptions,
    /// The normal-equation solver.
    pub solver: NormalSolver,
}

/// The result of [`calibrate_intrinsics`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct IntrinsicsCalibration {
    /// The shared focal length, scale factor and distortion.
    pub intrinsics: Intrinsics,
    /// The camera pose `ref_from_camera` of each view, in input order.
    pub ref_from_camera: Vec<Pose>,
    /// RMS reprojection distance (px) of each view.
    pub rms_px: Vec<f64>,
    /// RMS reprojection distance (px) over all points of all views.
    pub rms_px_all: f64,
    /// Covariance of the shared parameters in [`SHARED_NAMES`] order; zero rows and
    /// columns for those held fixed. `None` when 2ΣN = p and no `sigma_px` is given, or
    /// when a view's pose block is singular.
    pub covariance: Option<SMatrix<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>>,
    /// Which shared parameters were estimated.
    pub estimated: [bool; SHARED_PARAMETERS],
    /// The σ behind the covariance (given or estimated), `None` when neither.
    pub sigma_px_used: Option<f64>,
    /// True when some shared direction is not determined by these views (huge variance
    /// or a singular normal matrix): the numbers are then not to be trusted.
    pub unobservable: bool,
    /// The start of the joint refinement: median f and S of the per-view estimates.
    pub start_intrinsics: Intrinsics,
    /// Views whose own estimate failed (they still take part with the median start).
    pub failed_starts: Vec<usize>,
    /// The joint Levenberg-Marquardt run (`start` is `Linear`: per-view linear starts;
    /// `starts_refined` counts the per-view refinements of the start).
    pub report: LmReport,
}

impl IntrinsicsCalibration {
    /// Focal length in mm.
    pub fn focal_mm(&self) -> f64 {
        self.intrinsics.focal_mm
    }
    /// Scale factor S.
    pub fn scale(&self) -> f64 {
        self.intrinsics.scale
    }
    /// Standard deviations of the shared parameters (square roots of the diagonal).
    pub fn std(&self) -> Option<SVector<f64, SHARED_PARAMETERS>> {
        self.covariance
            .map(|c| SVector::<f64, SHARED_PARAMETERS>::from_fn(|k, _| c[(k, k)].max(0.0).sqrt()))
    }
}

/// A point of the parameter space.
#[derive(Debug, Clone)]
struct State {
    intr: Intrinsics,
    poses: Vec<Pose>,
}

/// The linearised problem at one state: the arrow blocks and the gradient.
struct Normal {
    u: SMatrix<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>,
    w: Vec<SMatrix<f64, SHARED_PARAMETERS, 6>>,
    v: Vec<Matrix6<f64>>,
    gc: SVector<f64, SHARED_PARAMETERS>,
    gv: Vec<Vector6<f64>>,
    cost: f64,
}

struct Problem<'a> {
    views: &'a [CalibrationView],
    sensor: Sensor,
    estimated: [bool; SHARED_PARAMETERS],
    lm: LmOptions,
}

impl Problem<'_> {
    fn points(&self) -> usize {
        self.views.iter().map(|v| v.object_points.len()).sum()
    }

    /// The cost, `None` when a point is behind its camera.
    fn cost(&self, st: &State) -> Option<f64> {
        let mut c = 0.0;
        for (view, pose) in self.views.iter().zip(&st.poses) {
            for (p, m) in view.object_points.iter().zip(&view.pixels) {
                let pc = pose.inverse_transform_point(p);
                let px = crate::camera::project_in_camera(&self.sensor, &st.intr, &pc)?;
                c += self.lm.loss.rho((px - m).norm_squared()).0;
            }
        }
        Some(0.5 * c)
    }

    /// The (robustly weighted) arrow blocks, gradient and cost; `weighted = false` gives
    /// the plain JᵀJ and Σ‖r‖²/2 of the covariance.
    fn linearise(&self, st: &State, weighted: bool) -> Option<Normal> {
        let nv = self.views.len();
        let mut n = Normal {
            u: SMatrix::zeros(),
            w: vec![SMatrix::zeros(); nv],
            v: vec![Matrix6::zeros(); nv],
            gc: SVector::zeros(),
            gv: vec![Vector6::zeros(); nv],
            cost: 0.0,
        };
        for (k, (view, pose)) in self.views.iter().zip(&st.poses).enumerate() {
            for (p, m) in view.object_points.iter().zip(&view.pixels) {
                let (px, j) = project_with_full_jacobian(&self.sensor, &st.intr, pose, p)?;
                let r = px - m;
                let (rho, w) = if weighted {
                    self.lm.loss.rho(r.norm_squared())
                } else {
                    (r.norm_squared(), 1.0)
                };
                n.cost += rho;
                let sw = w.sqrt();
                let jc = SMatrix::<f64, 2, SHARED_PARAMETERS>::from_fn(|row, col| {
                    if self.estimated[col] {
                        j[(row, SHARED_COLUMNS[col])] * sw
                    } else {
                        0.0
                    }
                });
                let jv = SMatrix::<f64, 2, 6>::from_fn(|row, col| j[(row, 2 + col)] * sw);
                let rw = r * sw;
                n.u += jc.transpose() * jc;
                n.w[k] += jc.transpose() * jv;
                n.v[k] += jv.transpose() * jv;
                n.gc += jc.transpose() * rw;
                n.gv[k] += jv.transpose() * rw;
            }
        }
        n.cost *= 0.5;
        Some(n)
    }

    /// `st` moved by the step (shared part `dc`, per-view `dx`); `None` if f or S ≤ 0.
    fn apply(&self, st: &State, dc: &SVector<f64, SHARED_PARAMETERS>, dx: &[Vector6<f64>]) -> Option<State> {
        let mut intr = st.intr;
        intr.focal_mm += dc[0];
        intr.scale += dc[1];
        let d = &mut intr.distortion;
        d.k1 += dc[2];
        d.k2 += dc[3];
        d.p1 += dc[4];
        d.p2 += dc[5];
        d.k3 += dc[6];
        if !(intr.focal_mm > 0.0 && intr.scale > 0.0 && intr.focal_mm.is_finite() && intr.scale.is_finite()) {
            return None;
        }
        let poses = st
            .poses
            .iter()
            .zip(dx)
            .map(|(p, d)| {
                Pose::new(
                    exp_so3(&Vector3::new(d[0], d[1], d[2])) * p.rotation,
                    p.translation + Vector3::new(d[3], d[4], d[5]),
                )
            })
            .collect();
        Some(State { intr, poses })
    }
}

/// The damped diagonal: `diag(A) · λ` with a floor for columns that do not act on the
/// data (so the system stays positive definite), and 1 on parameters held fixed.
fn damp<const N: usize>(
    a: &SMatrix<f64, N, N>,
    lambda: f64,
    floor: f64,
    free: impl Fn(usize) -> bool,
) -> SMatrix<f64, N, N> {
    let mut m = *a;
    for k in 0..N {
        if free(k) {
            m[(k, k)] += lambda * a[(k, k)].max(floor);
        } else {
            m[(k, k)] = 1.0;
        }
    }
    m
}

/// Solves the damped arrow system by the Schur complement; `None` if a block is not
/// positive definite.
#[allow(clippy::type_complexity)]
fn solve_schur(
    n: &Normal,
    lambda: f64,
    floor: f64,
    estimated: &[bool; SHARED_PARAMETERS],
) -> Option<(SVector<f64, SHARED_PARAMETERS>, Vec<Vector6<f64>>)> {
    let mut s = damp(&n.u, lambda, floor, |k| estimated[k]);
    let mut rhs = -n.gc;
    let mut vinv = Vec::with_capacity(n.v.len());
    for ((w, v), gv) in n.w.iter().zip(&n.v).zip(&n.gv) {
        let ch = Cholesky::new(damp(v, lambda, floor, |_| true))?;
        // Y = W V⁻¹ (V symmetric: (V⁻¹ Wᵀ)ᵀ).
        let y = ch.solve(&w.transpose()).transpose();
        s -= y * w.transpose();
        rhs += y * gv;
        vinv.push(ch);
    }
    let dc = Cholesky::new(s)?.solve(&rhs);
    let dx = vinv
        .iter()
        .zip(&n.w)
        .zip(&n.gv)
        .map(|((ch, w), gv)| -ch.solve(&(gv + w.transpose() * dc)))
        .collect();
    Some((dc, dx))
}

/// The same system as one dense Cholesky of the (7 + 6V)² matrix.
#[allow(clippy::type_complexity)]
fn solve_dense(
    n: &Normal,
    lambda: f64,
    floor: f64,
    estimated: &[bool; SHARED_PARAMETERS],
) -> Option<(SVector<f64, SHARED_PARAMETERS>, Vec<Vector6<f64>>)> {
    const C: usize = SHARED_PARAMETERS;
    let nv = n.v.len();
    let dim = C + 6 * nv;
    let mut a = DMatrix::<f64>::zeros(dim, dim);
    let mut g = DVector::<f64>::zeros(dim);
    a.fixed_view_mut::<C, C>(0, 0)
        .copy_from(&damp(&n.u, lambda, floor, |k| estimated[k]));
    g.fixed_rows_mut::<C>(0).copy_from(&n.gc);
    for k in 0..nv {
        let o = C + 6 * k;
        a.fixed_view_mut::<C, 6>(0, o).copy_from(&n.w[k]);
        a.fixed_view_mut::<6, C>(o, 0).copy_from(&n.w[k].transpose());
        a.fixed_view_mut::<6, 6>(o, o)
            .copy_from(&damp(&n.v[k], lambda, floor, |_| true));
        g.fixed_rows_mut::<6>(o).copy_from(&n.gv[k]);
    }
    let d = -Cholesky::new(a)?.solve(&g);
    let dc = d.fixed_rows::<C>(0).into_owned();
    let dx = (0..nv).map(|k| d.fixed_rows::<6>(C + 6 * k).into_owned()).collect();
    Some((dc, dx))
}

/// The outcome of the joint LM run.
struct LmRun {
    iterations: usize,
    initial_cost: f64,
    final_cost: f64,
    stop: StopReason,
}

fn levenberg_marquardt(prob: &Problem, x0: State, solver: NormalSolver) -> Result<(State, LmRun)> {
    let opts = &prob.lm;
    let est = prob.estimated;
    let Some(mut n) = prob.linearise(&x0, true) else {
        return Err(Error::Degenerate {
            what: "calibrate_intrinsics",
            reason: "the start puts a point behind its camera".into(),
        });
    };
    let mut x = x0;
    let initial_cost = n.cost;
    let mut damping = Damping::new(opts.initial_damping);
    let mut stop = StopReason::MaxIterations;
    let mut iterations = 0;
    let zero_cost = 1e-30 * prob.points() as f64;
    'outer: while iterations < opts.max_iterations {
        if n.cost <= zero_cost {
            stop = StopReason::CostConverged;
            break;
        }
        // The gradient test on every free coordinate (cosine of residual and column).
        let mut gmax: f64 = 0.0;
        let mut dmax: f64 = 0.0;
        let mut test = |g: f64, d: f64| {
            dmax = dmax.max(d);
            if d > 0.0 {
                gmax = gmax.max(g.abs() / (d * 2.0 * n.cost).sqrt());
            }
        };
        for k in (0..SHARED_PARAMETERS).filter(|&k| est[k]) {
            test(n.gc[k], n.u[(k, k)]);
        }
        for (v, g) in n.v.iter().zip(&n.gv) {
            for k in 0..6 {
                test(g[k], v[(k, k)]);
            }
        }
        if gmax <= opts.gradient_tolerance {
            stop = StopReason::GradientConverged;
            break;
        }
        iterations += 1;
        let floor = 1e-12 * dmax.max(f64::MIN_POSITIVE);
        loop {
            let lambda = damping.lambda;
            let solved = match solver {
                NormalSolver::Schur => solve_schur(&n, lambda, floor, &est),
                NormalSolver::Dense => solve_dense(&n, lambda, floor, &est),
            };
            let Some((dc, dx)) = solved else {
                if !damping.reject() {
                    stop = StopReason::NoFurtherDecrease;
                    break 'outer;
                }
                continue;
            };
            let small = (0..SHARED_PARAMETERS).all(|k| {
                let v = [x.intr.focal_mm, x.intr.scale, 0.0, 0.0, 0.0, 0.0, 0.0][k];
                dc[k].abs() <= opts.step_tolerance * (v.abs() + 1.0)
            }) && dx.iter().zip(&x.poses).all(|(d, p)| {
                (0..6).all(|k| {
                    let v = if k < 3 { 0.0 } else { p.translation[k - 3] };
                    d[k].abs() <= opts.step_tolerance * (v.abs() + 1.0)
                })
            });
            let cand = prob
                .apply(&x, &dc, &dx)
                .filter(|c| prob.cost(c).is_some_and(|new_cost| new_cost < n.cost));
            let lin = cand.as_ref().and_then(|c| prob.linearise(c, true));
            match (cand, lin) {
                (Some(c), Some(n2)) if n2.cost < n.cost => {
                    // Predicted decrease ½ δᵀ(λ D δ − g) of the damped model.
                    let mut predicted = 0.0;
                    for k in (0..SHARED_PARAMETERS).filter(|&k| est[k]) {
                        predicted += dc[k] * (lambda * n.u[(k, k)].max(floor) * dc[k] - n.gc[k]);
                    }
                    for ((d, v), g) in dx.iter().zip(&n.v).zip(&n.gv) {
                        for k in 0..6 {
                            predicted += d[k] * (lambda * v[(k, k)].max(floor) * d[k] - g[k]);
                        }
                    }
                    let rho = (n.cost - n2.cost) / (0.5 * predicted).max(f64::MIN_POSITIVE);
                    let old = n.cost;
                    x = c;
                    n = n2;
                    damping.accept(rho);
                    if small {
                        stop = StopReason::StepConverged;
                        break 'outer;
                    }
                    if old - n.cost <= opts.cost_tolerance * old {
                        stop = StopReason::CostConverged;
                        break 'outer;
                    }
                    break;
                }
                _ => {
                    if small {
                        stop = StopReason::StepConverged;
                        break 'outer;
                    }
                    if !damping.reject() {
                        stop = StopReason::NoFurtherDecrease;
                        break 'outer;
                    }
                }
            }
        }
    }
    Ok((
        x,
        LmRun {
            iterations,
            initial_cost,
            final_cost: n.cost,
            stop,
        },
    ))
}

/// `(U − Σ W V⁻¹ Wᵀ)⁻¹` on the estimated shared parameters (zero elsewhere), and whether
/// a direction is unobservable; `None` when a view's pose block is singular.
#[allow(clippy::type_complexity)]
fn shared_unit_covariance(
    n: &Normal,
    estimated: &[bool; SHARED_PARAMETERS],
) -> Option<(SMatrix<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>, bool)> {
    let mut s = n.u;
    for (w, v) in n.w.iter().zip(&n.v) {
        let ch = Cholesky::new(*v)?;
        s -= w * ch.solve(&w.transpose());
    }
    let idx: Vec<usize> = (0..SHARED_PARAMETERS).filter(|&k| estimated[k]).collect();
    let p = idx.len();
    let mut out = SMatrix::<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>::zeros();
    // A direction the data do not determine: a huge variance, never a confident one.
    let unobservable = |mut out: SMatrix<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>| {
        for &k in &idx {
            out[(k, k)] = f64::MAX;
        }
        Some((out, true))
    };
    let mut d = DVector::<f64>::zeros(p);
    for (a, &k) in idx.iter().enumerate() {
        let v = s[(k, k)];
        if !(v > 0.0 && v.is_finite()) {
            return unobservable(out);
        }
        d[a] = 1.0 / v.sqrt();
    }
    let scaled = DMatrix::<f64>::from_fn(p, p, |i, j| s[(idx[i], idx[j])] * d[i] * d[j]);
    let Some(ch) = Cholesky::new(scaled) else {
        return unobservable(out);
    };
    let inv = ch.inverse();
    let vif = (0..p).map(|k| inv[(k, k)]).fold(0.0, f64::max);
    for i in 0..p {
        for j in 0..p {
            out[(idx[i], idx[j])] = inv[(i, j)] * d[i] * d[j];
        }
    }
    Some((out, !(vif <= UNOBSERVABLE_VIF)))
}

/// The median of a non-empty slice (mean of the two middle values for an even count).
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    if values.len() % 2 == 1 {
        values[m]
    } else {
        0.5 * (values[m - 1] + values[m])
    }
}

/// Which shared parameters are estimated under `mode` (f and S always).
fn estimated_shared(mode: &DistortionMode) -> [bool; SHARED_PARAMETERS] {
    let mut e = [true, true, false, false, false, false, false];
    if let DistortionMode::Estimate { k1k2, tangential, k3 } = *mode {
        e[2] = k1k2;
        e[3] = k1k2;
        e[4] = tangential;
        e[5] = tangential;
        e[6] = k3;
    }
    e
}

/// Multi-image calibration of the shared intrinsics (see the module doc for the method).
///
/// Every view needs at least 6 points in general position (the per-view linear start);
/// one view is allowed (f and S are then as poorly determined as from
/// [`estimate_camera`]); the model must have fewer unknowns than the 2ΣN pixel
/// coordinates. `options.distortion`: `Given` holds it fixed (the per-view starts see it
/// too), `Estimate` frees the chosen coefficients in the joint refinement only (the
/// per-view starts assume none).
///
/// # Errors
/// [`Error::TooFewPoints`] for no views or more unknowns than pixel coordinates;
/// [`Error::InRow`] with `argument = "views"` and the view index wrapping the view's own
/// error (mismatched lengths, too few points, NaN, collinear points; a view that cannot be
/// fitted even with the shared start); [`Error::InvalidValue`] for bad options;
/// [`Error::NotConverged`] with the LM report when the joint refinement does not converge.
pub fn calibrate_intrinsics(
    views: &[CalibrationView],
    sensor: &Sensor,
    options: &CalibrateOptions,
) -> Result<IntrinsicsCalibration> {
    if views.is_empty() {
        return Err(Error::TooFewPoints {
            what: "calibrate_intrinsics",
            need: 1,
            got: 0,
            hint: "; these are views, not points: give at least one view of the target",
        });
    }
    if let Some(s) = options.sigma_px {
        crate::error::check_sigma_px(s)?;
    }
    options.lm.validate()?;
    let in_view = |row: usize| {
        move |e: Error| Error::InRow {
            argument: "views",
            row,
            error: Box::new(e),
        }
    };
    for (k, v) in views.iter().enumerate() {
        validate_correspondences(&v.object_points, &v.pixels, options.line.collinear_threshold).map_err(in_view(k))?;
    }
    let estimated = estimated_shared(&options.distortion);
    let p = estimated.iter().filter(|&&e| e).count() + 6 * views.len();
    let n_points: usize = views.iter().map(|v| v.object_points.len()).sum();
    if 2 * n_points <= p {
        return Err(Error::TooFewPoints {
            what: "calibrate_intrinsics",
            need: p / 2 + 1,
            got: n_points,
            hint: "; the shared model and the view poses need more unknowns than the 2N pixel coordinates (add views or points, or estimate fewer distortion coefficients)",
        });
    }
    let start_mode = match options.distortion {
        DistortionMode::Given(d) => DistortionMode::Given(d),
        _ => DistortionMode::None,
    };
    let dist = match options.distortion {
        DistortionMode::Given(d) => d,
        _ => Distortion::default(),
    };
    let single = EstimateOptions {
        focal_mm: None,
        scale: None,
        distortion: start_mode,
        sigma_px: None,
        // The starts run to their own convergence; `options.lm` governs the joint run.
        lm: LmOptions {
            loss: options.lm.loss,
            ..LmOptions::default()
        },
        line: options.line,
    };
    // Per-view estimates; a view near the critical configuration may fail alone.
    let mut focals = Vec::with_capacity(views.len());
    let mut scales = Vec::with_capacity(views.len());
    let mut failed_starts = Vec::new();
    let mut first_err = None;
    for (k, v) in views.iter().enumerate() {
        match estimate_camera(&v.object_points, &v.pixels, sensor, &single) {
            Ok(e) => {
                focals.push(e.focal_mm());
                scales.push(e.scale());
            }
            Err(e) => {
                failed_starts.push(k);
                first_err.get_or_insert_with(|| in_view(k)(e));
            }
        }
    }
    if focals.is_empty() {
        return Err(first_err.unwrap_or(Error::Degenerate {
            what: "calibrate_intrinsics",
            reason: "no view could be estimated".into(),
        }));
    }
    let start_intr = Intrinsics::new(median(&mut focals), median(&mut scales))?.with_distortion(dist);
    // Each pose again with the median f and S held: a consistent start for the joint run.
    let pose_only = EstimateOptions {
        focal_mm: Some(start_intr.focal_mm),
        scale: Some(start_intr.scale),
        ..single
    };
    let mut poses = Vec::with_capacity(views.len());
    for (k, v) in views.iter().enumerate() {
        let e = estimate_camera(&v.object_points, &v.pixels, sensor, &pose_only).map_err(in_view(k))?;
        poses.push(e.ref_from_camera);
    }
    let prob = Problem {
        views,
        sensor: *sensor,
        estimated,
        lm: options.lm,
    };
    let (st, run) = levenberg_marquardt(
        &prob,
        State {
            intr: start_intr,
            poses,
        },
        options.solver,
    )?;
    let report = LmReport {
        iterations: run.iterations,
        initial_cost: run.initial_cost,
        final_cost: run.final_cost,
        stop: run.stop,
        start: StartKind::Linear,
        starts_refined: 2 * views.len(),
    };
    if !run.stop.converged() {
        return Err(Error::NotConverged {
            what: "calibrate_intrinsics",
            reason: format!(
                "{} after {} iterations (cost {:.6e} -> {:.6e} px², {} views); raise lm.max_iterations or check the views",
                run.stop.name(),
                run.iterations,
                run.initial_cost,
                run.final_cost,
                views.len()
            ),
        });
    }
    let Some(n) = prob.linearise(&st, false) else {
        return Err(Error::Degenerate {
            what: "calibrate_intrinsics",
            reason: "the optimum puts a point behind its camera".into(),
        });
    };
    let ss = 2.0 * n.cost;
    let dof = 2 * n_points - p;
    let sigma = options.sigma_px.or_else(|| (dof > 0).then(|| (ss / dof as f64).sqrt()));
    let (covariance, unobservable) = match shared_unit_covariance(&n, &estimated) {
        Some((unit, unobs)) => (sigma.map(|s| unit * (s * s)), unobs),
        None => (None, true),
    };
    let rms_px = views
        .iter()
        .zip(&st.poses)
        .map(|(v, pose)| crate::solve::lines::rms_reprojection(sensor, &st.intr, pose, &v.object_points, &v.pixels))
        .collect::<Result<Vec<f64>>>()?;
    Ok(IntrinsicsCalibration {
        intrinsics: st.intr,
        ref_from_camera: st.poses,
        rms_px,
        rms_px_all: (ss / n_points as f64).sqrt(),
        covariance,
        estimated,
        sigma_px_used: sigma,
        unobservable,
        start_intrinsics: start_intr,
        failed_starts,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::{ArmScene, Scene, SceneRng};

    /// The paper's 150° view reached by the youBot, and `count − 1` more views from the
    /// same base with the arm moved.
    fn arm_views(count: usize, seed: u64) -> Vec<Scene> {
        let arm = ArmScene::paper_150_youbot().unwrap();
        let mut rng = SceneRng::new(seed);
        arm.views_around(&mut rng, count, 0.2, 4.0)
            .unwrap()
            .into_iter()
            .map(|(_, v)| v)
            .collect()
    }

    fn views_of(scenes: &[Scene], mut pixels: impl FnMut(&Scene) -> Vec<Vector2<f64>>) -> Vec<CalibrationView> {
        scenes
            .iter()
            .map(|s| CalibrationView::new(s.points.clone(), pixels(s)))
            .collect()
    }

    #[test]
    fn exact_views_recover_the_intrinsics_and_poses() {
        let scenes = arm_views(5, 1);
        let views = views_of(&scenes, |s| s.pixels.clone());
        for solver in [NormalSolver::Schur, NormalSolver::Dense] {
            let o = CalibrateOptions {
                solver,
                ..Default::default()
            };
            let c = calibrate_intrinsics(&views, &scenes[0].sensor, &o).unwrap();
            assert!(
                (c.focal_mm() / scenes[0].intrinsics.focal_mm - 1.0).abs() < 1e-9,
                "{c:?}"
            );
            assert!((c.scale() - 1.0).abs() < 1e-9);
            for (p, s) in c.ref_from_camera.iter().zip(&scenes) {
                let t = &s.ref_from_camera;
                assert!(crate::geometry::rotation::rotation_angle(&(p.rotation * t.rotation.transpose())) < 1e-9);
                assert!((p.translation - t.translation).norm() < 1e-9 * t.translation.norm());
            }
            assert!(c.rms_px.iter().all(|r| *r < 1e-8) && c.rms_px.len() == 5);
            assert!(c.report.stop.converged());
        }
    }

    #[test]
    fn exact_views_recover_the_distortion() {
        let dist = Distortion {
            k1: -0.2,
            k2: 0.1,
            p1: 0.001,
            p2: -0.002,
            k3: 0.0,
        };
        let scenes: Vec<Scene> = arm_views(6, 2)
            .into_iter()
            .map(|s| {
                Scene::new(
                    s.sensor,
                    s.intrinsics.with_distortion(dist),
                    s.ref_from_camera,
                    s.points,
                )
                .unwrap()
            })
            .collect();
        let views = views_of(&scenes, |s| s.pixels.clone());
        let o = CalibrateOptions {
            distortion: DistortionMode::Estimate {
                k1k2: true,
                tangential: true,
                k3: false,
            },
            ..Default::default()
        };
        let c = calibrate_intrinsics(&views, &scenes[0].sensor, &o).unwrap();
        assert!((c.focal_mm() / 17.5 - 1.0).abs() < 1e-8, "{c:?}");
        let d = c.intrinsics.distortion;
        for (a, b) in d.to_opencv().iter().zip(dist.to_opencv()) {
            assert!((a - b).abs() < 1e-7, "{d:?}");
        }
        assert_eq!(c.estimated, [true, true, true, true, true, true, false]);
        // Given distortion is held and the views still fit exactly.
        let o = CalibrateOptions {
            distortion: DistortionMode::Given(dist),
            ..Default::default()
        };
        let c = calibrate_intrinsics(&views, &scenes[0].sensor, &o).unwrap();
        assert!((c.focal_mm() / 17.5 - 1.0).abs() < 1e-9);
        assert_eq!(c.intrinsics.distortion, dist);
    }

    /// The analytic gradient and Gauss-Newton matrix of the joint problem against central
    /// differences of the cost.
    #[test]
    fn gradient_matches_central_differences() {
        let scenes = arm_views(3, 3);
        let mut rng = SceneRng::new(9);
        let views = views_of(&scenes, |s| s.noisy_pixels_gaussian(&mut rng, 0.5));
        let prob = Problem {
            views: &views,
            sensor: scenes[0].sensor,
            estimated: [true, true, true, true, true, true, true],
            lm: LmOptions::default(),
        };
        let st = State {
            intr: Intrinsics::new(17.2, 1.01)
                .unwrap()
                .with_distortion(Distortion::from_opencv(&[0.05, -0.01, 0.001, 0.002, 0.01]).unwrap()),
            poses: scenes.iter().map(|s| s.ref_from_camera).collect(),
        };
        let n = prob.linearise(&st, true).unwrap();
        let h = 1e-6;
        let zeros = vec![Vector6::zeros(); views.len()];
        for k in 0..SHARED_PARAMETERS {
            let mut d = SVector::<f64, SHARED_PARAMETERS>::zeros();
            d[k] = h;
            let cp = prob.cost(&prob.apply(&st, &d, &zeros).unwrap()).unwrap();
            let cm = prob.cost(&prob.apply(&st, &(-d), &zeros).unwrap()).unwrap();
            let num = (cp - cm) / (2.0 * h);
            assert!(
                (num - n.gc[k]).abs() <= 1e-5 * (1.0 + n.gc[k].abs()),
                "shared {k}: {num} vs {}",
                n.gc[k]
            );
        }
        let dc = SVector::<f64, SHARED_PARAMETERS>::zeros();
        for v in 0..views.len() {
            for k in 0..6 {
                let mut dp = zeros.clone();
                dp[v][k] = h;
                let cp = prob.cost(&prob.apply(&st, &dc, &dp).unwrap()).unwrap();
                dp[v][k] = -h;
                let cm = prob.cost(&prob.apply(&st, &dc, &dp).unwrap()).unwrap();
                let num = (cp - cm) / (2.0 * h);
                assert!(
                    (num - n.gv[v][k]).abs() <= 1e-5 * (1.0 + n.gv[v][k].abs()),
                    "view {v} {k}: {num} vs {}",
                    n.gv[v][k]
                );
            }
        }
        // The Schur and the dense solve give the same step.
        let (a, b) = solve_schur(&n, 1e-3, 1e-12, &prob.estimated).unwrap();
        let (c, d) = solve_dense(&n, 1e-3, 1e-12, &prob.estimated).unwrap();
        assert!((a - c).norm() <= 1e-9 * (1.0 + a.norm()));
        for (x, y) in b.iter().zip(&d) {
            assert!((x - y).norm() <= 1e-9 * (1.0 + x.norm()));
        }
    }

    /// Issue #9: at 0.25 px uniform noise, f and S from 5 views have at most half the RMS
    /// error of the paper's 150° view alone; the covariance matches the spread.
    #[test]
    fn five_views_halve_the_single_view_errors() {
        let scenes = arm_views(5, 4);
        let sensor = scenes[0].sensor;
        let mut rng = SceneRng::new(2026);
        let trials = 500;
        let (mut f1, mut s1, mut f5, mut s5, mut nees) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let o = CalibrateOptions {
            sigma_px: Some(0.25),
            ..Default::default()
        };
        for _ in 0..trials {
            let views = views_of(&scenes, |s| s.noisy_pixels_uniform(&mut rng, 0.25));
            let one = estimate_camera(
                &views[0].object_points,
                &views[0].pixels,
                &sensor,
                &EstimateOptions::default(),
            )
            .unwrap();
            f1 += (one.focal_mm() / 17.5 - 1.0).powi(2);
            s1 += (one.scale() - 1.0).powi(2);
            let c = calibrate_intrinsics(&views, &sensor, &o).unwrap();
            let (df, ds) = (c.focal_mm() - 17.5, c.scale() - 1.0);
            f5 += (df / 17.5).powi(2);
            s5 += ds.powi(2);
            let cov = c.covariance.unwrap();
            let block = nalgebra::Matrix2::new(cov[(0, 0)], cov[(0, 1)], cov[(1, 0)], cov[(1, 1)]);
            let e = nalgebra::Vector2::new(df, ds);
            nees += (e.transpose() * block.try_inverse().unwrap() * e)[0];
        }
        let n = trials as f64;
        let (f1, s1, f5, s5) = ((f1 / n).sqrt(), (s1 / n).sqrt(), (f5 / n).sqrt(), (s5 / n).sqrt());
        let nees = nees / n;
        eprintln!("calibrate 0.25 px uniform, {trials} trials: f rms 1 view {f1:.4e} vs 5 views {f5:.4e} (ratio {:.3}); S {s1:.4e} vs {s5:.4e} (ratio {:.3}); NEES(f,S) {nees:.3}", f5 / f1, s5 / s1);
        assert!(f5 <= 0.5 * f1, "f: {f5} vs {f1}");
        assert!(s5 <= 0.5 * s1, "S: {s5} vs {s1}");
        assert!((nees - 2.0).abs() < 0.4, "NEES {nees}");
    }

    #[test]
    fn bad_inputs_name_the_view() {
        let scenes = arm_views(4, 5);
        let sensor = scenes[0].sensor;
        let o = CalibrateOptions::default();
        let e = calibrate_intrinsics(&[], &sensor, &o).unwrap_err();
        assert!(matches!(e, Error::TooFewPoints { got: 0, .. }), "{e}");
        let mut views = views_of(&scenes, |s| s.pixels.clone());
        views[2].pixels.pop();
        let e = calibrate_intrinsics(&views, &sensor, &o).unwrap_err();
        assert!(
            matches!(&e, Error::InRow { argument: "views", row: 2, error } if matches!(**error, Error::LengthMismatch { .. })),
            "{e}"
        );
        assert!(e.to_string().starts_with("views row 2: length mismatch"), "{e}");
        let mut views = views_of(&scenes, |s| s.pixels.clone());
        views[3].object_points[1].y = f64::NAN;
        let e = calibrate_intrinsics(&views, &sensor, &o).unwrap_err();
        assert!(
            matches!(&e, Error::InRow { row: 3, error, .. } if matches!(**error, Error::NonFinite { .. })),
            "{e}"
        );
        let views = views_of(&scenes, |s| s.pixels.clone());
        let bad = CalibrateOptions {
            sigma_px: Some(-1.0),
            ..Default::default()
        };
        assert!(matches!(
            calibrate_intrinsics(&views, &sensor, &bad),
            Err(Error::InvalidValue {
                argument: "sigma_px",
                ..
            })
        ));
        // One view is allowed (2N = 12 > p = 8) and exact.
        let c = calibrate_intrinsics(&views[..1], &sensor, &o).unwrap();
        assert!((c.focal_mm() / 17.5 - 1.0).abs() < 1e-9);
        // One view with k1..p2 estimated: 2N = 12 ≤ p = 12 is refused.
        let d = CalibrateOptions {
            distortion: DistortionMode::Estimate {
                k1k2: true,
                tangential: true,
                k3: false,
            },
            ..Default::default()
        };
        assert!(matches!(
            calibrate_intrinsics(&views[..1], &sensor, &d),
            Err(Error::TooFewPoints { .. })
        ));
    }

    #[test]
    fn non_convergence_is_reported() {
        let scenes = arm_views(3, 6);
        let mut rng = SceneRng::new(1);
        let views = views_of(&scenes, |s| s.noisy_pixels_uniform(&mut rng, 0.5));
        let o = CalibrateOptions {
            lm: LmOptions {
                max_iterations: 1,
                ..Default::default()
            },
            ..Default::default()
        };
        match calibrate_intrinsics(&views, &scenes[0].sensor, &o) {
            Err(Error::NotConverged { what, reason }) => {
                assert_eq!(what, "calibrate_intrinsics");
                assert!(reason.contains("after 1 iterations"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
    }
}
