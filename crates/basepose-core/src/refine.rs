//! Maximum-likelihood camera estimation (SPEC §3.2): Levenberg-Marquardt on the
//! reprojection error in pixels, from several linear starts, with a covariance.
//!
//! The model has up to 13 parameters `x = (f, S, δθx, δθy, δθz, Tx, Ty, Tz, k1, k2, p1,
//! p2, k3)` ([`PARAMETER_NAMES`]): the rotation is updated on the left,
//! `R ← exp([δθ]×)·R` (so δθ is a small rotation expressed in {R}), T is the camera centre
//! in {R}, and the distortion follows OpenCV. Any subset may be held fixed (given focal
//! length, given scale, given or absent distortion). The cost is
//!
//! ```text
//!     E(x) = ½ Σᵢ ρ(‖π(x, Pᵢ) − uᵢ‖²),
//! ```
//!
//! with ρ the identity (least squares, the maximum-likelihood estimate for i.i.d.
//! Gaussian pixel noise), Huber or Cauchy ([`RobustLoss`]). Each iteration solves the
//! damped normal equations `(JᵀWJ + λ diag(JᵀWJ)) δ = −JᵀW r` (Marquardt 1963, with
//! Nielsen's damping update) on fixed-size matrices, with the analytic Jacobian of
//! [`crate::camera::project_with_full_jacobian`].
//!
//! The steps are taken in an object-centred chart: the target centroid `c` sits at
//! `t = Rᵀ(c − T) = (a, b, 1)/κ` in the camera frame, the image scale is `m = f κ`, and the
//! rotation turns the target about its centroid in the camera frame, `Rᵀ ← exp([ω]×)Rᵀ`;
//! the chart's Jacobian is `J · ∂(f, T, δθ)/∂(m, a, b, κ, ω)`. The near-planar bolt's
//! flat valley (f and the distance trading off, the near-critical views of SPEC §3.1) is
//! curved in (f, T) and LM crawls along it (tens to hundreds of iterations, the planar
//! flip drifting towards f → ∞); in the chart it is the straight κ axis (m, a, b fixed
//! hold the centroid's image and the image size), and LM converges in ~10 iterations,
//! with κ → 0 (the affine limit) reachable instead of f → ∞. The minimum is the same:
//! only the path changes.
//!
//! Multi-start ([`estimate_camera`]): the 9-unknown linear solution, the planar-variant
//! solution and the *planar flip* of the best refined pose are each refined, and the
//! lowest cost wins. The flip: for a (near-)planar target seen under weak perspective the
//! image barely changes when the camera is turned by 180° about its line of sight to the
//! target centroid `c` and then by 180° about the target's plane normal `n` through `c`,
//! i.e. `M = D_n D_v` with the reflections `D_x = I − 2xxᵀ` (v the unit line of sight):
//! `R' = M R`, `T' = c + M (T − c)` ([`planar_flip`]). In the camera frame this negates
//! the target's tilt toward the camera, the classic two-fold ambiguity of planar pose
//! (Schweighofer & Pinz 2006). With f and S known the starts are the plane homography of
//! [`crate::pnp`] and the flip of the best; its calibrated DLT (targets with relief) is the
//! fallback, refined when the homography fails or leaves no plausible fit (see below).
//!
//! Every start is considered, but a later one stops early when it heads into the basin of
//! a minimum already found (the cost falls along the chord to it), or when after one
//! iteration its cost is still above both 10× the
//! best minimum's `E₀` and `E₀ + 40σ²`, σ the larger of the given and the residual σ: its
//! likelihood relative to the best is then below 4e-18, too small to win or to add to the
//! ambiguity term below. Starts are pruned only against a plausible fit (residual σ at most
//! 4× the given σ, or 1 px without one), since a start far above a wrong minimum may still
//! reach the right one.
//!
//! Stopping: a step is kept when the cost falls; the run stops when an accepted step lowers
//! the cost by less than `cost_tolerance` (relative), when every step component is below
//! `step_tolerance` (relative to the coordinate), or when the gradient cosine is below
//! `gradient_tolerance`. The Jacobian is not rebuilt after the step that ends the run.
//!
//! Covariance: `σ² (JᵀJ)⁻¹` at the optimum (J unweighted), σ the caller's `sigma_px` or
//! `√(Σ‖rᵢ‖² / (2N − p))`. The inverse is taken on the Jacobi-scaled matrix; a
//! direction the data do not determine (variance inflation above 1e10, or a singular
//! matrix, whose eigenvalues are then floored at 1e-14 of the largest) sets
//! `CameraEstimate::unobservable` and shows as a huge variance, never as a confident one.
//!
//! Ambiguity term: near-planar targets at weak perspective have a second pose (the planar
//! flip, or another converged minimum) that fits nearly as well, where the local
//! `(JᵀJ)⁻¹` sees only one. The covariance adds the second moment about the estimate of
//! those rivals, each weighted by its likelihood `exp(−(Eᵢ − E₀)/σ²)` relative to the
//! winner (a two-point mixture), so a confident pose is never reported when a rival a
//! large step away explains the pixels as well (found by the stress tests of issue #10:
//! a 30 px bolt with f known gave a 100 % translation error with a 1.4 % std).

use nalgebra::{Cholesky, Matrix2, Matrix3, SMatrix, SVector, SymmetricEigen, Vector2, Vector3};

use crate::camera::{
    project_in_camera, project_with_full_jacobian, undistort_pixels, Distortion, Intrinsics, Sensor, FULL_PARAMETERS,
};
use crate::error::{check_positive, Error, Result};
use crate::lines::{
    linear_solution, observability_from_normal, principal_axes, validate_correspondences_min, validate_for_lines, Axes,
    CameraEstimate, LineMethod, LineOptions,
};
use crate::pnp::{
    dlt_with_axes, homography_with_axes, normalised, pose_candidates, PoseStart, DLT_MIN_RELIEF, MIN_POSE_POINTS,
};
use crate::pose::Pose;
use crate::rotation::{exp_so3, log_so3, rotation_angle};

/// Names of the 13 model parameters, in the order of covariances and masks.
pub const PARAMETER_NAMES: [&str; FULL_PARAMETERS] = [
    "focal_mm", "scale", "dtheta_x", "dtheta_y", "dtheta_z", "tx", "ty", "tz", "k1", "k2", "p1", "p2", "k3",
];

/// The largest known pixel σ (defined with the input checks).
pub use crate::error::MAX_SIGMA_PX;

const UNOBSERVABLE_VIF: f64 = 1e10;
/// Eigenvalue floor (relative to the largest) when the normal matrix is singular.
const EIGEN_FLOOR: f64 = 1e-14;
/// Damping above which LM gives up looking for a decrease.
const MAX_DAMPING: f64 = 1e16;

/// The Levenberg-Marquardt damping schedule of Nielsen (1999), shared by the fixed-size
/// solver here and the multi-view one in `calibrate`: after an accepted step with gain
/// ratio ρ, `λ ← λ · max(1 − (2ρ − 1)³, 1/3)` and `ν ← 2`; after a rejected one (or a
/// failed factorisation), `λ ← λ · ν` and `ν ← 2ν`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Damping {
    /// The current λ.
    pub(crate) lambda: f64,
    nu: f64,
}

impl Damping {
    pub(crate) fn new(initial: f64) -> Self {
        Self {
            lambda: initial,
            nu: 2.0,
        }
    }

    /// After an accepted step with gain ratio `rho`.
    pub(crate) fn accept(&mut self, rho: f64) {
        self.lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
        self.nu = 2.0;
    }

    /// After a rejected step; false once λ passes [`MAX_DAMPING`] (no decrease to find).
    pub(crate) fn reject(&mut self) -> bool {
        self.lambda *= self.nu;
        self.nu *= 2.0;
        self.lambda <= MAX_DAMPING
    }
}

/// The loss applied to each point's squared reprojection distance `s = ‖r‖²` (px²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RobustLoss {
    /// Plain least squares, `ρ(s) = s` (maximum likelihood for Gaussian noise).
    #[default]
    None,
    /// Huber: quadratic up to `scale_px`, linear beyond.
    Huber {
        /// The residual (px) where the loss turns linear.
        scale_px: f64,
    },
    /// Cauchy: `ρ(s) = c² ln(1 + s/c²)`, strongly down-weights outliers.
    Cauchy {
        /// The scale c in px.
        scale_px: f64,
    },
}

impl RobustLoss {
    /// `(ρ(s), ρ'(s))` for a squared residual `s`.
    #[inline]
    pub(crate) fn rho(&self, s: f64) -> (f64, f64) {
        match *self {
            RobustLoss::None => (s, 1.0),
            RobustLoss::Huber { scale_px: c } => {
                if s <= c * c {
                    (s, 1.0)
                } else {
                    let r = s.sqrt();
                    (2.0 * c * r - c * c, c / r)
                }
            }
            RobustLoss::Cauchy { scale_px: c } => {
                let c2 = c * c;
                (c2 * (s / c2).ln_1p(), 1.0 / (1.0 + s / c2))
            }
        }
    }
}

/// Options of the Levenberg-Marquardt refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Maximum number of iterations (each solves the normal equations at least once).
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub cost_tolerance: f64,
    /// Stop when every step component is below this times (|parameter| + 1).
    pub step_tolerance: f64,
    /// Stop when every gradient component is below this times ‖J column‖·‖r‖ (the cosine
    /// between the residual and each Jacobian column, as MINPACK's gtol).
    pub gradient_tolerance: f64,
    /// The initial damping λ (relative to the diagonal of JᵀJ).
    pub initial_damping: f64,
    /// The loss on each point's reprojection distance.
    pub loss: RobustLoss,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 500,
            cost_tolerance: 1e-10,
            step_tolerance: 1e-12,
            gradient_tolerance: 1e-10,
            initial_damping: 1e-4,
            loss: RobustLoss::None,
        }
    }
}

impl LmOptions {
    pub(crate) fn validate(&self) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(Error::InvalidValue {
                argument: "lm.max_iterations",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        for (argument, value) in [
            ("lm.cost_tolerance", self.cost_tolerance),
            ("lm.step_tolerance", self.step_tolerance),
            ("lm.gradient_tolerance", self.gradient_tolerance),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(Error::InvalidValue {
                    argument,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        check_positive("lm.initial_damping", self.initial_damping)?;
        match self.loss {
            RobustLoss::None => Ok(()),
            RobustLoss::Huber { scale_px } | RobustLoss::Cauchy { scale_px } => {
                check_positive("lm.loss.scale_px", scale_px)
            }
        }
    }
}

/// Why the refinement stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The relative cost decrease fell below `cost_tolerance` (or the cost reached zero).
    CostConverged,
    /// The step fell below `step_tolerance`.
    StepConverged,
    /// The gradient fell below `gradient_tolerance`.
    GradientConverged,
    /// No damping found a decrease: a minimum to working precision.
    NoFurtherDecrease,
    /// `max_iterations` was reached: not converged.
    MaxIterations,
}

impl StopReason {
    /// Whether the reason counts as convergence.
    pub fn converged(&self) -> bool {
        !matches!(self, StopReason::MaxIterations)
    }
    /// A short name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            StopReason::CostConverged => "cost converged",
            StopReason::StepConverged => "step converged",
            StopReason::GradientConverged => "gradient converged",
            StopReason::NoFurtherDecrease => "no further decrease",
            StopReason::MaxIterations => "maximum iterations reached",
        }
    }
}

/// Where a refinement started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartKind {
    /// The 9-unknown linear line-plane solution (or its automatic planar switch).
    Linear,
    /// The planar variant of the line-plane solver.
    Planar,
    /// The planar flip of the best refined pose.
    Flip,
    /// The plane-homography pose (known intrinsics).
    Homography,
    /// The calibrated 3-D DLT pose (known intrinsics).
    Dlt,
    /// A caller-given start ([`refine_camera`]).
    Given,
}

impl StartKind {
    /// A short name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            StartKind::Linear => "linear",
            StartKind::Planar => "planar",
            StartKind::Flip => "planar flip",
            StartKind::Homography => "homography",
            StartKind::Dlt => "DLT",
            StartKind::Given => "given",
        }
    }
}

/// What the refinement did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmReport {
    /// Iterations of the winning start.
    pub iterations: usize,
    /// Its cost `½ Σ ρ(‖r‖²)` (px²) at the start.
    pub initial_cost: f64,
    /// Its cost at the end.
    pub final_cost: f64,
    /// Why it stopped.
    pub stop: StopReason,
    /// Which start won.
    pub start: StartKind,
    /// How many starts were refined.
    pub starts_refined: usize,
}

/// How lens distortion is handled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum DistortionMode {
    /// No distortion (the paper's model).
    #[default]
    None,
    /// Known distortion: held fixed in the model; the linear starts see undistorted pixels
    /// (exactly when f and S are given, otherwise with the first linear estimate of f, S).
    Given(Distortion),
    /// Estimate the selected coefficients in the refinement (starting from zero).
    Estimate {
        /// Radial k1, k2.
        k1k2: bool,
        /// Tangential p1, p2.
        tangential: bool,
        /// Radial k3.
        k3: bool,
    },
}

/// Options of [`estimate_camera`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimateOptions {
    /// Known focal length in mm (held fixed); `None` estimates it.
    pub focal_mm: Option<f64>,
    /// Known scale factor S (held fixed); `None` estimates it. With both given the
    /// estimate is pose-only (6 parameters). A full K converts with
    /// [`Intrinsics::from_k`].
    pub scale: Option<f64>,
    /// Lens distortion handling.
    pub distortion: DistortionMode,
    /// Known pixel noise standard deviation for the covariance; `None` estimates it from
    /// the residual with 2N − p degrees of freedom.
    pub sigma_px: Option<f64>,
    /// The refinement.
    pub lm: LmOptions,
    /// The linear starts.
    pub line: LineOptions,
}

impl EstimateOptions {
    fn validate(&self) -> Result<()> {
        if let Some(f) = self.focal_mm {
            check_positive("focal_mm", f)?;
        }
        if let Some(s) = self.scale {
            check_positive("scale", s)?;
        }
        if let Some(s) = self.sigma_px {
            crate::error::check_sigma_px(s)?;
        }
        if let DistortionMode::Given(d) = self.distortion {
            crate::error::check_finite("distortion", d.to_opencv().iter())?;
        }
        self.lm.validate()
    }

    /// Which of the 13 parameters are estimated.
    pub fn estimated(&self) -> [bool; FULL_PARAMETERS] {
        let mut m = [false; FULL_PARAMETERS];
        m[0] = self.focal_mm.is_none();
        m[1] = self.scale.is_none();
        for v in &mut m[2..8] {
            *v = true;
        }
        if let DistortionMode::Estimate { k1k2, tangential, k3 } = self.distortion {
            m[8] = k1k2;
            m[9] = k1k2;
            m[10] = tangential;
            m[11] = tangential;
            m[12] = k3;
        }
        m
    }

    fn pose_only(&self) -> bool {
        self.focal_mm.is_some() && self.scale.is_some()
    }
}

/// A point of the parameter space.
#[derive(Debug, Clone, Copy)]
struct State {
    intr: Intrinsics,
    pose: Pose,
}

impl State {
    /// The value of full parameter `k` (0 for the rotation increments).
    fn value(&self, k: usize) -> f64 {
        let d = &self.intr.distortion;
        match k {
            0 => self.intr.focal_mm,
            1 => self.intr.scale,
            5..=7 => self.pose.translation[k - 5],
            8 => d.k1,
            9 => d.k2,
            10 => d.p1,
            11 => d.p2,
            12 => d.k3,
            _ => 0.0,
        }
    }
}

/// The object-centred chart in which LM steps (see the module doc): coordinates
/// `(m, S, ω, a, b, κ, k1…k3)` with the target centroid `c` at `t = Rᵀ(c − T) = (a, b, 1)/κ`
/// in the camera frame, `m = f κ` the image scale, and ω a rotation of the target about
/// its centroid in the camera frame, `Rᵀ ← exp([ω]×) Rᵀ`. With f free the f–distance
/// valley of near-planar targets is the straight κ axis here (m, a, b fixed keep the
/// image of the centroid and the image size), where in (f, T) it is curved.
#[derive(Debug, Clone, Copy)]
struct Chart {
    /// The target centroid `c` in {R}.
    centroid: Vector3<f64>,
    /// Whether f is free (m is then a coordinate; otherwise f is held and m follows κ).
    focal_free: bool,
    /// Whether some distortion coefficient is free (its Jacobian columns are needed).
    distortion_free: bool,
}

impl Chart {
    /// The centroid in the camera frame, `t = Rᵀ (c − T)`.
    fn centroid_in_camera(&self, st: &State) -> Vector3<f64> {
        st.pose.inverse_transform_point(&self.centroid)
    }

    /// The value of chart coordinate `k` at `st` (0 for ω).
    fn value(&self, st: &State, k: usize) -> f64 {
        let t = self.centroid_in_camera(st);
        match k {
            0 => st.intr.focal_mm / t.z,
            5 => t.x / t.z,
            6 => t.y / t.z,
            7 => 1.0 / t.z,
            _ => st.value(k),
        }
    }

    /// The pixel of `point_in_ref` and its 2×13 Jacobian with respect to the chart
    /// coordinates, given `rc = Rᵀ` and the centroid `t` in the camera frame. With
    /// `q = Rᵀ(P − c)` the point in the camera is `q + t`; `∂/∂ω = −[q]×`,
    /// `∂/∂(a, b, κ) = (e_x, e_y, −t)/κ`, and f = m/κ adds `∂π/∂f · (1/κ, −f/κ)` to the
    /// (m, κ) columns when f is free. `None` behind the camera. Inlined into
    /// [`Problem::linearise`] (the hot loop), so the 2×13 Jacobian is not copied out.
    #[inline(always)]
    fn project(
        &self,
        sensor: &Sensor,
        st: &State,
        rc: &Matrix3<f64>,
        t: &Vector3<f64>,
        point_in_ref: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, SMatrix<f64, 2, FULL_PARAMETERS>)> {
        let intr = &st.intr;
        let q = rc * (point_in_ref - self.centroid);
        let pc = q + t;
        if !(pc.z > 0.0 && pc.z.is_finite()) {
            return None;
        }
        let iz = 1.0 / pc.z;
        let n = Vector2::new(pc.x * iz, pc.y * iz);
        let (fx, fy) = (intr.fx(sensor), intr.fy(sensor));
        let (nd, jd) = if intr.distortion.is_zero() {
            (n, Matrix2::identity())
        } else {
            intr.distortion.distort_with_jacobian(&n)
        };
        let pixel = Vector2::new(fx * nd.x + sensor.cx, fy * nd.y + sensor.cy);
        let dn_dpc = SMatrix::<f64, 2, 3>::new(iz, 0.0, -n.x * iz, 0.0, iz, -n.y * iz);
        let dpix_dpc = Matrix2::new(fx, 0.0, 0.0, fy) * jd * dn_dpc;
        let dpix_df = Vector2::new(fx * nd.x, fy * nd.y) / intr.focal_mm;
        let tz = t.z;
        let mut j = SMatrix::<f64, 2, FULL_PARAMETERS>::zeros();
        j.set_column(0, &(dpix_df * tz));
        j[(0, 1)] = intr.focal_mm * nd.x / sensor.dx;
        j.fixed_view_mut::<2, 3>(0, 2)
            .copy_from(&(-dpix_dpc * crate::rotation::skew(&q)));
        j.set_column(5, &(dpix_dpc.column(0) * tz));
        j.set_column(6, &(dpix_dpc.column(1) * tz));
        let mut dk = -(dpix_dpc * t) * tz;
        if self.focal_free {
            dk -= dpix_df * (intr.focal_mm * tz);
        }
        j.set_column(7, &dk);
        if !intr.distortion.is_zero() || self.distortion_free {
            for (k, (a, b)) in Distortion::coefficient_jacobian(&n).into_iter().enumerate() {
                j[(0, 8 + k)] = fx * a;
                j[(1, 8 + k)] = fy * b;
            }
        }
        Some((pixel, j))
    }

    /// The chart step from `from` to `to` on the free coordinates `idx` (the inverse of
    /// [`Chart::apply`]: `apply(from, idx, delta(from, to))` is `to` when the fixed
    /// coordinates agree).
    fn delta<const P: usize>(&self, from: &State, to: &State, idx: &[usize; P]) -> SVector<f64, P> {
        // Rᵀ_to = exp([ω]×) Rᵀ_from.
        let omega = log_so3(&(to.pose.rotation.transpose() * from.pose.rotation));
        SVector::<f64, P>::from_fn(|c, _| match idx[c] {
            2..=4 => omega[idx[c] - 2],
            k => self.value(to, k) - self.value(from, k),
        })
    }

    /// `st` moved by the chart step `delta` on the free coordinates `idx`; `None` if f,
    /// S or the centroid depth would not be positive.
    fn apply<const P: usize>(&self, st: &State, idx: &[usize; P], delta: &SVector<f64, P>) -> Option<State> {
        let mut full = [0.0; FULL_PARAMETERS];
        for (c, &k) in idx.iter().enumerate() {
            full[k] = delta[c];
        }
        let t = self.centroid_in_camera(st);
        let kappa = 1.0 / t.z + full[7];
        let (a, b) = (t.x / t.z + full[5], t.y / t.z + full[6]);
        let mut s = *st;
        if self.focal_free {
            s.intr.focal_mm = (st.intr.focal_mm / t.z + full[0]) / kappa;
        }
        s.intr.scale += full[1];
        if !(kappa > 0.0 && s.intr.focal_mm > 0.0 && s.intr.scale > 0.0 && s.intr.focal_mm.is_finite()) {
            return None;
        }
        let omega = Vector3::new(full[2], full[3], full[4]);
        if omega != Vector3::zeros() {
            s.pose.rotation = st.pose.rotation * exp_so3(&omega).transpose();
        }
        s.pose.translation = self.centroid - s.pose.rotation * (Vector3::new(a, b, 1.0) / kappa);
        let d = &mut s.intr.distortion;
        d.k1 += full[8];
        d.k2 += full[9];
        d.p1 += full[10];
        d.p2 += full[11];
        d.k3 += full[12];
        Some(s)
    }
}

/// The data and loss of one refinement.
struct Problem<'a> {
    points: &'a [Vector3<f64>],
    pixels: &'a [Vector2<f64>],
    sensor: Sensor,
    loss: RobustLoss,
}

impl Problem<'_> {
    /// The cost, `None` when a point is behind the camera.
    fn cost(&self, st: &State) -> Option<f64> {
        if !st.intr.distortion.is_zero() || self.loss != RobustLoss::None {
            let mut c = 0.0;
            for (p, m) in self.points.iter().zip(self.pixels) {
                let pc = st.pose.inverse_transform_point(p);
                let px = project_in_camera(&self.sensor, &st.intr, &pc)?;
                c += self.loss.rho((px - m).norm_squared()).0;
            }
            return Some(0.5 * c);
        }
        // The common case (no distortion, least squares), evaluated most often (every
        // trial step and the merge test's chord): the same arithmetic as above, with the
        // transpose and the focal lengths taken once and the identity distortion skipped.
        let rt = st.pose.rotation.transpose();
        let (fx, fy) = (st.intr.fx(&self.sensor), st.intr.fy(&self.sensor));
        let (cx, cy) = (self.sensor.cx, self.sensor.cy);
        let mut c = 0.0;
        for (p, m) in self.points.iter().zip(self.pixels) {
            let pc = rt * (p - st.pose.translation);
            let z = pc.z;
            if z <= 0.0 || !z.is_finite() {
                return None;
            }
            let px = Vector2::new(fx * (pc.x / z) + cx, fy * (pc.y / z) + cy);
            c += (px - m).norm_squared();
        }
        Some(0.5 * c)
    }

    /// The cost evaluated as [`Problem::linearise`] does (the same arithmetic, through the
    /// chart's centroid in the camera frame), so that LM compares costs of one formula:
    /// near the affine limit (a far camera) the plain `Rᵀ(P − T)` of [`Problem::cost`]
    /// differs from it by far more than the cost tolerance.
    fn cost_in_chart(&self, st: &State, chart: &Chart) -> Option<f64> {
        let intr = &st.intr;
        let rc = st.pose.rotation.transpose();
        let t = chart.centroid_in_camera(st);
        let (fx, fy) = (intr.fx(&self.sensor), intr.fy(&self.sensor));
        let zero = intr.distortion.is_zero();
        let mut c = 0.0;
        for (p, m) in self.points.iter().zip(self.pixels) {
            let pc = rc * (p - chart.centroid) + t;
            if !(pc.z > 0.0 && pc.z.is_finite()) {
                return None;
            }
            let iz = 1.0 / pc.z;
            let n = Vector2::new(pc.x * iz, pc.y * iz);
            let nd = if zero {
                n
            } else {
                intr.distortion.distort_with_jacobian(&n).0
            };
            let px = Vector2::new(fx * nd.x + self.sensor.cx, fy * nd.y + self.sensor.cy);
            c += self.loss.rho((px - m).norm_squared()).0;
        }
        Some(0.5 * c)
    }

    /// Fails with the first point behind the camera.
    fn check_front(&self, st: &State) -> Result<()> {
        for (index, p) in self.points.iter().enumerate() {
            let depth = st.pose.inverse_transform_point(p).z;
            if !(depth > 0.0) {
                return Err(Error::BehindCamera { index, depth });
            }
        }
        Ok(())
    }

    /// Weighted normal matrix, gradient and cost on the free chart coordinates `idx`
    /// (the Jacobian of each point from [`Chart::project`]).
    #[allow(clippy::type_complexity)]
    fn linearise<const P: usize>(
        &self,
        st: &State,
        chart: &Chart,
        idx: &[usize; P],
    ) -> Option<(SMatrix<f64, P, P>, SVector<f64, P>, f64)> {
        if self.loss == RobustLoss::None && !chart.distortion_free && st.intr.distortion.is_zero() {
            self.linearise_plain(st, chart, idx)
        } else {
            self.linearise_general(st, chart, idx)
        }
    }

    /// [`Problem::linearise`] for any model and loss.
    #[allow(clippy::type_complexity)]
    fn linearise_general<const P: usize>(
        &self,
        st: &State,
        chart: &Chart,
        idx: &[usize; P],
    ) -> Option<(SMatrix<f64, P, P>, SVector<f64, P>, f64)> {
        let mut a = SMatrix::<f64, P, P>::zeros();
        let mut g = SVector::<f64, P>::zeros();
        let mut c = 0.0;
        let rc = st.pose.rotation.transpose();
        let t = chart.centroid_in_camera(st);
        for (p, m) in self.points.iter().zip(self.pixels) {
            let (px, j) = chart.project(&self.sensor, st, &rc, &t, p)?;
            let r = px - m;
            let (rho, w) = self.loss.rho(r.norm_squared());
            c += rho;
            // Rows of the weighted Jacobian on the free coordinates (w = 1 without a robust
            // loss: the multiplications by √w are then skipped, exactly).
            let sw = w.sqrt();
            let (mut j0, mut j1) = ([0.0; P], [0.0; P]);
            for col in 0..P {
                (j0[col], j1[col]) = (j[(0, idx[col])], j[(1, idx[col])]);
            }
            if sw != 1.0 {
                for col in 0..P {
                    j0[col] *= sw;
                    j1[col] *= sw;
                }
            }
            // The upper triangle of JᵀWJ (mirrored below), and JᵀWr.
            let a = a.as_mut_slice();
            for col in 0..P {
                let (u, v) = (j0[col], j1[col]);
                let a_col = &mut a[col * P..col * P + col + 1];
                for (row, a_rc) in a_col.iter_mut().enumerate() {
                    *a_rc += j0[row] * u + j1[row] * v;
                }
                let gc = u * r.x + v * r.y;
                g[col] += if sw != 1.0 { gc * sw } else { gc };
            }
        }
        for col in 0..P {
            for row in col + 1..P {
                a[(row, col)] = a[(col, row)];
            }
        }
        Some((a, g, 0.5 * c))
    }

    /// [`Problem::linearise`] without distortion or robust loss (the common model, and the
    /// hot loop of the refinement): the eight chart columns of [`Chart::project`] written
    /// out per point, with `∂pixel/∂p_c = [[fx/z, 0, −fx x/z²], [0, fy/z, −fy y/z²]]`, and
    /// accumulated straight into the upper triangle of JᵀJ (no 2×13 intermediate).
    #[allow(clippy::type_complexity)]
    fn linearise_plain<const P: usize>(
        &self,
        st: &State,
        chart: &Chart,
        idx: &[usize; P],
    ) -> Option<(SMatrix<f64, P, P>, SVector<f64, P>, f64)> {
        let intr = &st.intr;
        let sensor = &self.sensor;
        let rc = st.pose.rotation.transpose();
        let t = chart.centroid_in_camera(st);
        let (fx, fy) = (intr.fx(sensor), intr.fy(sensor));
        let (f, tz) = (intr.focal_mm, t.z);
        let mut a = SMatrix::<f64, P, P>::zeros();
        let mut g = SVector::<f64, P>::zeros();
        let mut c = 0.0;
        for (p, m) in self.points.iter().zip(self.pixels) {
            let q = rc * (p - chart.centroid);
            let pc = q + t;
            if !(pc.z > 0.0 && pc.z.is_finite()) {
                return None;
            }
            let iz = 1.0 / pc.z;
            let n = Vector2::new(pc.x * iz, pc.y * iz);
            let px = Vector2::new(fx * n.x + sensor.cx, fy * n.y + sensor.cy);
            let r = px - m;
            c += r.norm_squared();
            // ∂pixel/∂p_c rows (a0, 0, a2) and (0, b1, b2).
            let (a0, a2) = (fx * iz, -fx * n.x * iz);
            let (b1, b2) = (fy * iz, -fy * n.y * iz);
            let (du_df, dv_df) = (fx * n.x / f, fy * n.y / f);
            let mut dk = (-(a0 * t.x + a2 * t.z) * tz, -(b1 * t.y + b2 * t.z) * tz);
            if chart.focal_free {
                dk.0 -= du_df * (f * tz);
                dk.1 -= dv_df * (f * tz);
            }
            // Columns (m, S, ω, a, b, κ): ∂/∂ω = −∂pixel/∂p_c · [q]×.
            let ju = [
                du_df * tz,
                f * n.x / sensor.dx,
                a2 * q.y,
                a0 * q.z - a2 * q.x,
                -a0 * q.y,
                a0 * tz,
                0.0,
                dk.0,
            ];
            let jv = [
                dv_df * tz,
                0.0,
                b2 * q.y - b1 * q.z,
                -b2 * q.x,
                b1 * q.x,
                0.0,
                b1 * tz,
                dk.1,
            ];
            let (mut j0, mut j1) = ([0.0; P], [0.0; P]);
            for col in 0..P {
                (j0[col], j1[col]) = (ju[idx[col]], jv[idx[col]]);
            }
            let a = a.as_mut_slice();
            for col in 0..P {
                let (u, v) = (j0[col], j1[col]);
                let a_col = &mut a[col * P..col * P + col + 1];
                for (row, a_rc) in a_col.iter_mut().enumerate() {
                    *a_rc += j0[row] * u + j1[row] * v;
                }
                g[col] += u * r.x + v * r.y;
            }
        }
        for col in 0..P {
            for row in col + 1..P {
                a[(row, col)] = a[(col, row)];
            }
        }
        Some((a, g, 0.5 * c))
    }

    /// Unweighted JᵀJ on the `estimated` parameters (zero elsewhere: the covariance and
    /// the ambiguity term only read that block) and Σ‖r‖². Only the upper triangle of the
    /// block is accumulated (a 6×6 or 8×8 of the 13×13 in the usual models), then mirrored.
    fn normal_full(
        &self,
        st: &State,
        estimated: &[bool; FULL_PARAMETERS],
    ) -> Result<(SMatrix<f64, FULL_PARAMETERS, FULL_PARAMETERS>, f64)> {
        let (idx, p) = estimated_indices(estimated);
        let idx = &idx[..p];
        let mut a = SMatrix::<f64, FULL_PARAMETERS, FULL_PARAMETERS>::zeros();
        let mut ss = 0.0;
        for (index, (pt, m)) in self.points.iter().zip(self.pixels).enumerate() {
            let Some((px, j)) = project_with_full_jacobian(&self.sensor, &st.intr, &st.pose, pt) else {
                let depth = st.pose.inverse_transform_point(pt).z;
                return Err(Error::BehindCamera { index, depth });
            };
            ss += (px - m).norm_squared();
            for (c, &kc) in idx.iter().enumerate() {
                let (u, v) = (j[(0, kc)], j[(1, kc)]);
                for &kr in &idx[..=c] {
                    a[(kr, kc)] += j[(0, kr)] * u + j[(1, kr)] * v;
                }
            }
        }
        for (c, &kc) in idx.iter().enumerate() {
            for &kr in &idx[..c] {
                a[(kc, kr)] = a[(kr, kc)];
            }
        }
        Ok((a, ss))
    }
}

/// The outcome of one LM run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LmCore {
    /// Iterations taken.
    pub(crate) iterations: usize,
    /// Cost at the start.
    pub(crate) initial_cost: f64,
    /// Cost at the end.
    pub(crate) final_cost: f64,
    /// Why it stopped.
    pub(crate) stop: StopReason,
    /// The run was stopped early, not at a minimum: on its way into the basin of an
    /// already converged minimum, or pruned as far above the best one.
    pub(crate) merged: bool,
}

/// Iterations a start runs before it may be merged into a known minimum.
const MERGE_AFTER_ITERATIONS: usize = 2;
/// Iterations a start runs before it is pruned when its cost is still far above the best
/// minimum. One suffices: with two, or with a Gauss-Newton bound on the reachable cost
/// after one, the 500-trial accuracy tests and the stress tests give the same minima.
const PRUNE_AFTER_ITERATIONS: usize = 1;
/// A start is pruned when its reachable cost stays above the best minimum's `E₀` by
/// more than this many σ² (and above 10 E₀): its likelihood relative to the best,
/// `exp(−ΔE/σ²)` < 4e-18, is far below [`AMBIGUITY_MIN_WEIGHT`], so it could neither win
/// nor add to the ambiguity term.
const PRUNE_SIGMAS2: f64 = 40.0;
/// Without a given σ, starts are pruned only against a minimum whose residual σ is at
/// most this (px): a worse fit may be a wrong minimum.
const PRUNE_MAX_RESIDUAL_PX: f64 = 1.0;
/// Chord samples (fractions of the way) of the merge test.
const MERGE_CHORD: [f64; 4] = [0.2, 0.4, 0.6, 0.8];

/// Whether LM from `x` (cost `cost`) is on its way to the known minimum `(k, k_cost)`:
/// the cost is above the minimum's (LM only descends, so from below it cannot get there)
/// and falls strictly along the chord from `x` to the minimum in the chart, where the flat
/// valleys are straight. A start heading for another minimum has a ridge between the two.
fn heading_to<const P: usize>(
    prob: &Problem,
    chart: &Chart,
    idx: &[usize; P],
    x: &State,
    cost: f64,
    k: &State,
    k_cost: f64,
) -> bool {
    if !(cost > k_cost) {
        return false;
    }
    let d = chart.delta(x, k, idx);
    let mut prev = cost;
    for s in MERGE_CHORD {
        let Some(c) = chart.apply(x, idx, &(d * s)).and_then(|st| prob.cost(&st)) else {
            return false;
        };
        if !(c < prev && c > k_cost) {
            return false;
        }
        prev = c;
    }
    true
}

/// A least-squares problem on `P` parameters for [`lm_minimise`], the one
/// Levenberg-Marquardt loop of the crate: the single-camera refinement here and the fused
/// multi-view base pose ([`crate::fuse`]) implement it. States live on a manifold (poses);
/// `apply` is the chart's retraction.
pub(crate) trait LeastSquares<const P: usize> {
    /// A point of the parameter space.
    type State: Copy;
    /// The cost `½ Σ ρ(‖r‖²)`; `None` when the state cannot be evaluated (a point behind
    /// a camera).
    fn cost(&self, x: &Self::State) -> Option<f64>;
    /// The weighted normal matrix `JᵀWJ`, the gradient `JᵀWr` and the cost at `x`.
    #[allow(clippy::type_complexity)]
    fn linearise(&self, x: &Self::State) -> Option<(SMatrix<f64, P, P>, SVector<f64, P>, f64)>;
    /// `x` moved by the step `delta`; `None` when the step leaves the valid domain.
    fn apply(&self, x: &Self::State, delta: &SVector<f64, P>) -> Option<Self::State>;
    /// `|x_k| + 1` per coordinate: the scale of the step test.
    fn magnitude(&self, x: &Self::State) -> SVector<f64, P>;
    /// The cost below which the data are exact to double precision.
    fn zero_cost(&self) -> f64;
    /// Whether the run at `x` (cost `cost`) heads into an already known minimum and may
    /// stop there (the multi-start's dedupe); never by default.
    fn heads_to_known(&self, _x: &Self::State, _cost: f64) -> bool {
        false
    }
    /// A cost above which a run is abandoned after its first iteration (the multi-start's
    /// pruning of starts far above the best minimum); never by default.
    fn prune_above(&self) -> f64 {
        f64::INFINITY
    }
}

/// The camera refinement as a [`LeastSquares`] problem in the object-centred chart.
struct CameraLsq<'a, 'p, const P: usize> {
    prob: &'a Problem<'p>,
    chart: Chart,
    idx: &'a [usize; P],
    known: &'a [(State, f64)],
    prune_above: f64,
}

impl<const P: usize> LeastSquares<P> for CameraLsq<'_, '_, P> {
    type State = State;
    fn cost(&self, x: &State) -> Option<f64> {
        self.prob.cost_in_chart(x, &self.chart)
    }
    fn linearise(&self, x: &State) -> Option<(SMatrix<f64, P, P>, SVector<f64, P>, f64)> {
        self.prob.linearise(x, &self.chart, self.idx)
    }
    fn apply(&self, x: &State, delta: &SVector<f64, P>) -> Option<State> {
        self.chart.apply(x, self.idx, delta)
    }
    fn magnitude(&self, x: &State) -> SVector<f64, P> {
        SVector::<f64, P>::from_fn(|c, _| self.chart.value(x, self.idx[c]).abs() + 1.0)
    }
    fn zero_cost(&self) -> f64 {
        // A cost of 1e-30 px² per point is exact data to double precision.
        1e-30 * self.prob.points.len() as f64
    }
    fn prune_above(&self) -> f64 {
        self.prune_above
    }
    fn heads_to_known(&self, x: &State, cost: f64) -> bool {
        self.known
            .iter()
            .any(|(k, kc)| heading_to(self.prob, &self.chart, self.idx, x, cost, k, *kc))
    }
}

fn levenberg_marquardt<const P: usize>(
    prob: &Problem,
    idx: &[usize; P],
    x0: State,
    opts: &LmOptions,
    known: &[(State, f64)],
    prune_above: f64,
) -> Result<(State, LmCore)> {
    prob.check_front(&x0)?;
    let n = prob.points.len().max(1) as f64;
    let chart = Chart {
        centroid: prob.points.iter().sum::<Vector3<f64>>() / n,
        focal_free: idx.contains(&0),
        distortion_free: idx.iter().any(|&k| k >= 8),
    };
    lm_minimise(
        &CameraLsq {
            prob,
            chart,
            idx,
            known,
            prune_above,
        },
        x0,
        opts,
    )
}

/// Levenberg-Marquardt (Marquardt 1963, Nielsen's damping update) on any
/// [`LeastSquares`] problem of fixed size `P`: damped normal equations
/// `(A + λ diag(A)) δ = −g` by Cholesky, a step kept only when the cost falls.
pub(crate) fn lm_minimise<const P: usize, M: LeastSquares<P>>(
    model: &M,
    x0: M::State,
    opts: &LmOptions,
) -> Result<(M::State, LmCore)> {
    let Some((mut a, mut g, mut cost)) = model.linearise(&x0) else {
        return Err(Error::Degenerate {
            what: "Levenberg-Marquardt",
            reason: "the start cannot be projected".into(),
        });
    };
    let mut x = x0;
    let initial_cost = cost;
    let mut damping = Damping::new(opts.initial_damping);
    let mut stop = StopReason::MaxIterations;
    let mut iterations = 0;
    let zero_cost = model.zero_cost();
    let mut merged = false;
    // The coordinate magnitudes of x, for the step test.
    let mut xv = model.magnitude(&x);
    'outer: while iterations < opts.max_iterations {
        if cost <= zero_cost {
            stop = StopReason::CostConverged;
            break;
        }
        if iterations >= MERGE_AFTER_ITERATIONS && model.heads_to_known(&x, cost) {
            merged = true;
            stop = StopReason::CostConverged;
            break;
        }
        let mut gmax: f64 = 0.0;
        let mut dmax: f64 = 0.0;
        for k in 0..P {
            let d = a[(k, k)];
            dmax = dmax.max(d);
            if d > 0.0 {
                gmax = gmax.max(g[k].abs() / (d * 2.0 * cost).sqrt());
            }
        }
        if gmax <= opts.gradient_tolerance {
            stop = StopReason::GradientConverged;
            break;
        }
        // Columns that do not act on the data get a small floor so the system stays SPD.
        let floor = 1e-12 * dmax.max(f64::MIN_POSITIVE);
        if iterations >= PRUNE_AFTER_ITERATIONS && cost > model.prune_above() {
            merged = true;
            stop = StopReason::CostConverged;
            break;
        }
        iterations += 1;
        loop {
            let mut diag = SVector::<f64, P>::zeros();
            let mut m = a;
            for k in 0..P {
                diag[k] = a[(k, k)].max(floor);
                m[(k, k)] += damping.lambda * diag[k];
            }
            let Some(ch) = Cholesky::new(m) else {
                if !damping.reject() {
                    stop = StopReason::NoFurtherDecrease;
                    break 'outer;
                }
                continue;
            };
            let delta = -ch.solve(&g);
            let small = (0..P).all(|k| delta[k].abs() <= opts.step_tolerance * xv[k]);
            // The cost alone decides; the Jacobian is only built for an accepted step that
            // does not end the run (the last linearisation would only be thrown away).
            let cand = model
                .apply(&x, &delta)
                .and_then(|c| model.cost(&c).filter(|new_cost| *new_cost < cost).map(|nc| (c, nc)));
            if let Some((c, new_cost)) = cand {
                let done = if small {
                    Some(StopReason::StepConverged)
                } else if cost - new_cost <= opts.cost_tolerance * cost {
                    Some(StopReason::CostConverged)
                } else {
                    None
                };
                let lin = match done {
                    Some(_) => None,
                    None => model.linearise(&c).filter(|l| l.2 < cost),
                };
                if done.is_some() || lin.is_some() {
                    let predicted = 0.5 * (damping.lambda * delta.component_mul(&diag).dot(&delta) - delta.dot(&g));
                    let rho = (cost - new_cost) / predicted.max(f64::MIN_POSITIVE);
                    x = c;
                    cost = new_cost;
                    if let Some(reason) = done {
                        stop = reason;
                        break 'outer;
                    }
                    if let Some((a2, g2, lin_cost)) = lin {
                        a = a2;
                        g = g2;
                        cost = lin_cost;
                    }
                    xv = model.magnitude(&x);
                    damping.accept(rho);
                    break;
                }
            }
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
    Ok((
        x,
        LmCore {
            iterations,
            initial_cost,
            final_cost: cost,
            stop,
            merged,
        },
    ))
}

/// LM on the free parameters `free` (indices into the 13), dispatched to a fixed size.
fn run_lm(prob: &Problem, free: &[usize], x0: State, opts: &LmOptions) -> Result<(State, LmCore)> {
    run_lm_merging(prob, free, x0, opts, &[], f64::INFINITY)
}

/// [`run_lm`] that stops early (`merged`) once the run heads into the basin of one of the
/// `known` converged minima `(state, cost)`: the multi-start's dedupe of starts.
fn run_lm_merging(
    prob: &Problem,
    free: &[usize],
    x0: State,
    opts: &LmOptions,
    known: &[(State, f64)],
    prune_above: f64,
) -> Result<(State, LmCore)> {
    macro_rules! dispatch {
        ($($p:literal),*) => {
            match free.len() {
                $($p => {
                    let mut idx = [0usize; $p];
                    idx.copy_from_slice(free);
                    levenberg_marquardt::<$p>(prob, &idx, x0, opts, known, prune_above)
                })*
                n => Err(Error::Degenerate {
                    what: "refinement",
                    reason: format!("{n} free parameters is not a supported model (6 to 13)"),
                }),
            }
        };
    }
    dispatch!(6, 7, 8, 9, 10, 11, 12, 13)
}

/// The indices of the `estimated` parameters (the first of the pair's count).
fn estimated_indices(estimated: &[bool; FULL_PARAMETERS]) -> ([usize; FULL_PARAMETERS], usize) {
    let mut idx = [0usize; FULL_PARAMETERS];
    let mut p = 0;
    for k in (0..FULL_PARAMETERS).filter(|&k| estimated[k]) {
        idx[p] = k;
        p += 1;
    }
    (idx, p)
}

/// `(JᵀJ)⁻¹` restricted to the `estimated` parameters (zero rows/columns elsewhere), and
/// whether some direction is unobservable. See the module doc for the method.
pub(crate) fn unit_covariance(
    jtj: &SMatrix<f64, FULL_PARAMETERS, FULL_PARAMETERS>,
    estimated: &[bool; FULL_PARAMETERS],
) -> (SMatrix<f64, FULL_PARAMETERS, FULL_PARAMETERS>, bool) {
    // The usual case first, on the estimated block at its fixed size: the same numbers
    // as the 13×13 embedding with an identity on the held parameters, at a fraction of
    // the cost. Dead or singular directions take the eigen-decomposition below.
    let (idx, p) = estimated_indices(estimated);
    macro_rules! dispatch {
        ($($p:literal),*) => {
            match p {
                $($p => {
                    let sub = SMatrix::<f64, $p, $p>::from_fn(|i, j| jtj[(idx[i], idx[j])]);
                    if let Some((inv, unobservable)) = scaled_inverse(&sub) {
                        let mut out = SMatrix::<f64, FULL_PARAMETERS, FULL_PARAMETERS>::zeros();
                        for i in 0..$p {
                            for j in 0..$p {
                                out[(idx[i], idx[j])] = inv[(i, j)];
                            }
                        }
                        return (out, unobservable);
                    }
                })*
                _ => {}
            }
        };
    }
    dispatch!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13);
    unit_covariance_eigen(jtj, estimated)
}

/// The Jacobi-scaled Cholesky inverse of a normal matrix, and whether its variance
/// inflation marks a direction unobservable; `None` when a parameter does not act on the
/// data or the matrix is not positive definite.
fn scaled_inverse<const N: usize>(jtj: &SMatrix<f64, N, N>) -> Option<(SMatrix<f64, N, N>, bool)> {
    let mut d = SVector::<f64, N>::zeros();
    for k in 0..N {
        let v = jtj[(k, k)];
        if !(v > 0.0 && v.is_finite()) {
            return None;
        }
        d[k] = 1.0 / v.sqrt();
    }
    let s = SMatrix::<f64, N, N>::from_fn(|i, j| jtj[(i, j)] * d[i] * d[j]);
    let inv = Cholesky::new(s)?.inverse();
    if !(0..N).all(|k| inv[(k, k)].is_finite() && inv[(k, k)] > 0.0) {
        return None;
    }
    let vif = (0..N).map(|k| inv[(k, k)]).fold(0.0, f64::max);
    Some((
        SMatrix::<f64, N, N>::from_fn(|i, j| inv[(i, j)] * d[i] * d[j]),
        !(vif <= UNOBSERVABLE_VIF),
    ))
}

/// [`unit_covariance`] on the 13×13 embedding, with the eigenvalue floor for singular
/// matrices.
fn unit_covariance_eigen(
    jtj: &SMatrix<f64, FULL_PARAMETERS, FULL_PARAMETERS>,
    estimated: &[bool; FULL_PARAMETERS],
) -> (SMatrix<f64, FULL_PARAMETERS, FULL_PARAMETERS>, bool) {
    const N: usize = FULL_PARAMETERS;
    let mut d = SVector::<f64, N>::zeros();
    let mut dead = false;
    for k in 0..N {
        if estimated[k] {
            let v = jtj[(k, k)];
            if v > 0.0 && v.is_finite() {
                d[k] = 1.0 / v.sqrt();
            } else {
                // The parameter does not act on the data.
                d[k] = 1.0;
                dead = true;
            }
        }
    }
    let mut s = SMatrix::<f64, N, N>::identity();
    for i in 0..N {
        for j in 0..N {
            if estimated[i] && estimated[j] {
                s[(i, j)] = jtj[(i, j)] * d[i] * d[j];
            }
        }
    }
    let healthy = |inv: &SMatrix<f64, N, N>| {
        (0..N)
            .filter(|&k| estimated[k])
            .all(|k| inv[(k, k)].is_finite() && inv[(k, k)] > 0.0)
    };
    let (inv, unobservable) = match Cholesky::new(s).map(|c| c.inverse()) {
        Some(inv) if !dead && healthy(&inv) => {
            let vif = (0..N)
                .filter(|&k| estimated[k])
                .map(|k| inv[(k, k)])
                .fold(0.0, f64::max);
            (inv, !(vif <= UNOBSERVABLE_VIF))
        }
        _ => {
            let eig = SymmetricEigen::new(s);
            let top = eig.eigenvalues.max().max(f64::MIN_POSITIVE);
            let inv_vals = eig.eigenvalues.map(|l| 1.0 / l.max(EIGEN_FLOOR * top));
            let inv = eig.eigenvectors * SMatrix::<f64, N, N>::from_diagonal(&inv_vals) * eig.eigenvectors.transpose();
            (inv, true)
        }
    };
    let mut out = SMatrix::<f64, N, N>::zeros();
    for i in 0..N {
        for j in 0..N {
            if estimated[i] && estimated[j] {
                out[(i, j)] = inv[(i, j)] * d[i] * d[j];
            }
        }
    }
    (out, unobservable)
}

/// The planar flip of `ref_from_camera` for `points` (see the module doc): the second pose
/// with almost the same image of a (near-)planar target. `None` when it coincides with the
/// pose (the camera looks along the plane normal) or the camera sits on the centroid.
pub fn planar_flip(ref_from_camera: &Pose, points: &[Vector3<f64>]) -> Option<Pose> {
    planar_flip_with_axes(ref_from_camera, &principal_axes(points))
}

/// [`planar_flip`] with the target's axes given.
fn planar_flip_with_axes(ref_from_camera: &Pose, axes: &Axes) -> Option<Pose> {
    let (c, _, q) = *axes;
    let n = q.column(2).into_owned();
    let d = c - ref_from_camera.translation;
    let dist = d.norm();
    if !(dist > 0.0) || !dist.is_finite() {
        return None;
    }
    let v = d / dist;
    let m = (Matrix3::identity() - 2.0 * n * n.transpose()) * (Matrix3::identity() - 2.0 * v * v.transpose());
    if rotation_angle(&m) < 1e-6 {
        return None;
    }
    Some(Pose::new(
        m * ref_from_camera.rotation,
        c + m * (ref_from_camera.translation - c),
    ))
}

/// Input checks shared by [`estimate_camera`] and [`refine_camera`]; returns the indices
/// of the free parameters and the target's axes.
fn check_inputs(
    points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    options: &EstimateOptions,
) -> Result<(Vec<usize>, Axes)> {
    options.validate()?;
    let axes = if options.pose_only() {
        validate_correspondences_min(
            points,
            pixels,
            options.line.collinear_threshold,
            MIN_POSE_POINTS,
            "the known-intrinsics pose",
            "; the plane-homography start needs 4 points",
        )?
    } else {
        // The linear starts work on all pairs: their limit first, before the O(N²) checks.
        crate::lines::check_line_points(points.len(), &options.line)?;
        validate_for_lines(points, pixels, options.line.collinear_threshold)?
    };
    let free: Vec<usize> = options
        .estimated()
        .iter()
        .enumerate()
        .filter_map(|(k, &e)| e.then_some(k))
        .collect();
    if 2 * points.len() < free.len() {
        return Err(Error::TooFewPoints {
            what: "the refinement",
            need: free.len().div_ceil(2),
            got: points.len(),
            hint: "; the model has more unknowns than the 2N pixel coordinates (estimate fewer distortion coefficients or add points)",
        });
    }
    Ok((free, axes))
}

/// The distortion the model starts from.
fn start_distortion(mode: &DistortionMode) -> Distortion {
    match mode {
        DistortionMode::Given(d) => *d,
        _ => Distortion::default(),
    }
}

/// A refined candidate.
struct Refined {
    state: State,
    core: LmCore,
    start: StartKind,
}

/// The runs so far of a multi-start refinement.
#[derive(Default)]
struct Runs {
    best: Option<Refined>,
    best_unconverged: Option<Refined>,
    first_err: Option<Error>,
    refined: usize,
}

impl Runs {
    fn consider(&mut self, r: Result<(State, LmCore)>, start: StartKind) {
        match r {
            Ok((_, core)) if core.merged => self.refined += 1,
            Ok((state, core)) => {
                self.refined += 1;
                let slot = if core.stop.converged() {
                    &mut self.best
                } else {
                    &mut self.best_unconverged
                };
                if slot.as_ref().is_none_or(|b| core.final_cost < b.core.final_cost) {
                    *slot = Some(Refined { state, core, start });
                }
            }
            Err(e) => {
                self.first_err.get_or_insert(e);
            }
        }
    }
}

/// Refines every start, then the flip of the best; the lowest-cost converged run wins.
/// Also returns every distinct converged minimum (the winner among them).
fn multi_start(
    prob: &Problem,
    free: &[usize],
    starts: Vec<(StartKind, State)>,
    fallback: impl FnOnce() -> Vec<(StartKind, State)>,
    axes: &Axes,
    opts: &LmOptions,
    sigma_px: Option<f64>,
) -> Result<(Refined, usize, Vec<State>)> {
    let mut runs = Runs::default();
    // Converged minima so far: a later start heading into one of them is stopped there.
    let mut known: Vec<(State, f64)> = Vec::with_capacity(3);
    let dof = (2 * prob.points.len()).saturating_sub(free.len());
    // Whether the best minimum so far is a plausible fit: its residual σ at most
    // MISFIT_RATIO times the given σ, or PRUNE_MAX_RESIDUAL_PX without one (never with a
    // robust loss, whose cost is not a χ²). A start far above a wrong minimum may still
    // reach the right one, so only a plausible best prunes starts or skips the fallback.
    let best_fit = |known: &[(State, f64)]| {
        let best = known.iter().map(|k| k.1).fold(f64::INFINITY, f64::min);
        let residual_var = if dof > 0 { 2.0 * best / dof as f64 } else { 0.0 };
        let plausible = prob.loss == RobustLoss::None
            && best.is_finite()
            && residual_var.sqrt() <= sigma_px.map_or(PRUNE_MAX_RESIDUAL_PX, |s| MISFIT_RATIO * s);
        (best, residual_var, plausible)
    };
    // The pruning bound of the next start (see PRUNE_SIGMAS2), from the best minimum so
    // far and the larger of the given σ and the residual's.
    let prune_above = |known: &[(State, f64)]| {
        let (best, residual_var, plausible) = best_fit(known);
        let var = residual_var.max(sigma_px.map_or(0.0, |s| s * s));
        if !plausible || !(var > 0.0) {
            return f64::INFINITY;
        }
        (10.0 * best).max(best + PRUNE_SIGMAS2 * var)
    };
    let run = |st: State, start: StartKind, known: &mut Vec<(State, f64)>, runs: &mut Runs| {
        let r = run_lm_merging(prob, free, st, opts, known, prune_above(known));
        if let Ok((x, core)) = &r {
            if core.stop.converged() && !core.merged {
                known.push((*x, core.final_cost));
            }
        }
        runs.consider(r, start);
    };
    let flip_of_best = |known: &mut Vec<(State, f64)>, runs: &mut Runs| {
        let flip_from = runs.best.as_ref().or(runs.best_unconverged.as_ref()).map(|b| b.state);
        if let Some(b) = flip_from {
            if let Some(pose) = planar_flip_with_axes(&b.pose, axes) {
                run(State { intr: b.intr, pose }, StartKind::Flip, known, runs);
            }
        }
    };
    for (start, st) in starts {
        run(st, start, &mut known, &mut runs);
    }
    flip_of_best(&mut known, &mut runs);
    if !best_fit(&known).2 {
        let extra = fallback();
        if !extra.is_empty() {
            let before = runs.best.as_ref().map(|b| b.core.final_cost);
            for (start, st) in extra {
                run(st, start, &mut known, &mut runs);
            }
            if runs.best.as_ref().map(|b| b.core.final_cost) != before {
                flip_of_best(&mut known, &mut runs);
            }
        }
    }
    let refined = runs.refined;
    let minima = known.into_iter().map(|(x, _)| x).collect();
    match (runs.best, runs.best_unconverged, runs.first_err) {
        (Some(b), _, _) => Ok((b, refined, minima)),
        (None, Some(b), _) => Err(Error::NotConverged {
            what: "Levenberg-Marquardt",
            reason: format!(
                "{} after {} iterations from the {} start (cost {:.6e} -> {:.6e} px², {} starts refined); raise lm.max_iterations or check the correspondences",
                b.core.stop.name(),
                b.core.iterations,
                b.start.name(),
                b.core.initial_cost,
                b.core.final_cost,
                refined
            ),
        }),
        (None, None, Some(e)) => Err(e),
        (None, None, None) => Err(Error::Degenerate {
            what: "refinement",
            reason: "no start".into(),
        }),
    }
}

/// Residual σ (`√(Σ‖r‖²/(2N − p))`) above this multiple of the given `sigma_px` marks a
/// misfit; the covariance then uses the residual's σ. A reduced χ² of 16 has probability
/// below 1e-12 on 4 degrees of freedom.
const MISFIT_RATIO: f64 = 4.0;

/// Relative likelihood below which a rival pose adds nothing to the covariance.
const AMBIGUITY_MIN_WEIGHT: f64 = 1e-12;

/// The ambiguity term of the covariance (see the module doc): the second moment about
/// `best` of the rival poses `rivals`, each weighted by its likelihood relative to `best`
/// under i.i.d. Gaussian pixel noise σ, `wᵢ = exp(−(Eᵢ − E₀)/σ²)` with the unweighted costs
/// `E = ½ Σ‖r‖²`: `Σᵢ wᵢ δᵢ δᵢᵀ / (1 + Σᵢ wᵢ)` over the estimated parameters, δᵢ the
/// parameter difference (δθ with `Rᵢ = exp([δθ]×)·R̂`). A rival within one local standard
/// deviation of `best` (`δᵀ JᵀJ δ < σ²`, `jtj` the normal matrix at `best`) is the same
/// minimum and is skipped. Zero when every rival is clearly worse.
fn ambiguity_moment(
    prob: &Problem,
    best: &State,
    best_cost: f64,
    rivals: &[State],
    jtj: &SMatrix<f64, FULL_PARAMETERS, FULL_PARAMETERS>,
    idx: &[usize],
    sigma: f64,
) -> SMatrix<f64, FULL_PARAMETERS, FULL_PARAMETERS> {
    let mut moment = SMatrix::<f64, FULL_PARAMETERS, FULL_PARAMETERS>::zeros();
    let mut total = 1.0;
    for rival in rivals {
        let Some(c) = reprojection_cost(&prob.sensor, &rival.intr, &rival.pose, prob.points, prob.pixels) else {
            continue;
        };
        let w = (-(c - best_cost) / (sigma * sigma)).exp().min(1.0);
        if !(w > AMBIGUITY_MIN_WEIGHT) {
            continue;
        }
        let dth = log_so3(&(rival.pose.rotation * best.pose.rotation.transpose()));
        let mut d = [0.0; FULL_PARAMETERS];
        for (i, &k) in idx.iter().enumerate() {
            d[i] = if (2..5).contains(&k) {
                dth[k - 2]
            } else {
                rival.value(k) - best.value(k)
            };
        }
        let d = &d[..idx.len()];
        // δᵀ JᵀJ δ on the estimated block (JᵀJ is zero elsewhere).
        let mut quad = 0.0;
        for (i, &ki) in idx.iter().enumerate() {
            for (j, &kj) in idx.iter().enumerate() {
                quad += d[i] * jtj[(ki, kj)] * d[j];
            }
        }
        if d.iter().all(|v| v.is_finite()) && quad >= sigma * sigma {
            for (i, &ki) in idx.iter().enumerate() {
                for (j, &kj) in idx.iter().enumerate() {
                    moment[(ki, kj)] += d[i] * d[j] * w;
                }
            }
            total += w;
        }
    }
    moment / total
}

/// The final estimate: covariance (with the ambiguity term of `rivals`), observability,
/// report.
#[allow(clippy::too_many_arguments)]
fn finish(
    prob: &Problem,
    won: Refined,
    refined: usize,
    rivals: &[State],
    estimated: [bool; FULL_PARAMETERS],
    options: &EstimateOptions,
    singular_values: Vec<f64>,
    method: LineMethod,
) -> Result<CameraEstimate> {
    let st = won.state;
    // The normal matrix on the estimated parameters and, always, on (f, S, δθ, T): its
    // 8×8 block is what the observability figures need, so they take no second pass.
    let mut accumulated = estimated;
    accumulated[..8].fill(true);
    let (jtj, ss) = prob.normal_full(&st, &accumulated)?;
    // An overflowing model (e.g. f/dx beyond f64 for a subnormal pixel pitch) gives an
    // infinite cost and NaN normal equations: an error, never an Ok with NaN in it.
    if !ss.is_finite() || jtj.as_slice().iter().any(|v| !v.is_finite()) {
        return Err(Error::Degenerate {
            what: "estimate_camera",
            reason: format!(
                "the reprojection cost at the estimate is {ss:e} (not finite): the model overflows \
                 for f = {} mm, S = {} with pixel pitch ({}, {}) mm",
                st.intr.focal_mm, st.intr.scale, prob.sensor.dx, prob.sensor.dy
            ),
        });
    }
    let n = prob.points.len();
    let p = estimated.iter().filter(|&&e| e).count();
    let dof = 2 * n - p.min(2 * n);
    let residual_sigma = (dof > 0).then(|| (ss / dof as f64).sqrt());
    // A given σ that the residual contradicts (a wrong minimum, outliers) would make a
    // confident covariance of a misfit: the residual's σ is used instead.
    let sigma = match (options.sigma_px, residual_sigma) {
        (Some(s), Some(r)) if r > MISFIT_RATIO * s => Some(r),
        (Some(s), _) => Some(s),
        (None, r) => r,
    };
    let (unit, unobservable) = unit_covariance(&jtj, &estimated);
    let (idx, p) = estimated_indices(&estimated);
    let full = sigma.map(|s| unit * (s * s) + ambiguity_moment(prob, &st, 0.5 * ss, rivals, &jtj, &idx[..p], s));
    // Huge variances flag unobservable directions; a NaN (inf · 0) would be a lie. (Slice
    // iterators: nalgebra's matrix iterator costs several times more per entry.)
    if full.is_some_and(|c| c.as_slice().iter().any(|v| v.is_nan())) {
        return Err(Error::Degenerate {
            what: "estimate_camera",
            reason: format!(
                "the covariance overflows (σ = {:e} px, f = {} mm, S = {})",
                sigma.unwrap_or(f64::NAN),
                st.intr.focal_mm,
                st.intr.scale
            ),
        });
    }
    let covariance = full.map(|c| c.fixed_view::<8, 8>(0, 0).into_owned());
    let obs = observability_from_normal(
        &jtj.fixed_view::<8, 8>(0, 0).into_owned(),
        &st.intr,
        None,
        options.line.focal_flag_per_px,
    );
    Ok(CameraEstimate {
        intrinsics: st.intr,
        ref_from_camera: st.pose,
        rms_px: (ss / n as f64).sqrt(),
        singular_values,
        method,
        observability: obs,
        covariance,
        full_covariance: full,
        estimated,
        sigma_px_used: sigma,
        unobservable,
        report: Some(LmReport {
            iterations: won.core.iterations,
            initial_cost: won.core.initial_cost,
            final_cost: won.core.final_cost,
            stop: won.core.stop,
            start: won.start,
            starts_refined: refined,
        }),
    })
}

/// The maximum-likelihood camera: linear starts, Levenberg-Marquardt from each and from
/// the planar flip of the best, lowest cost kept, with its covariance.
///
/// Starts: with f or S free, the line-plane solver (`options.line`, homogeneous or the
/// paper's form) and its planar variant; a start that fails is skipped. With f and S both
/// given (pose only, N ≥ 4), the plane homography of [`crate::pnp`], with its calibrated
/// DLT (targets with relief) refined as well when the homography fails or the best minimum
/// is not a plausible fit (residual σ above 4× the given σ, or above 1 px without one).
/// The planar flip of the best is refined in both modes. Given f or S replace the linear
/// values and are held fixed.
///
/// Covariance: `sigma_px` given, or estimated from the residual with 2N − p degrees of
/// freedom; when 2N = p and no `sigma_px` is given, `covariance` is `None` and
/// `sigma_px_used` is `None` (the estimate itself is still returned).
///
/// # Errors
/// Every error of [`solve_lines`](crate::lines::solve_lines) when all linear starts fail (the input checks always
/// apply); [`Error::InvalidValue`] for a non-positive or non-finite `focal_mm`, `scale`
/// or `sigma_px` (or bad LM options); [`Error::TooFewPoints`] when the model has more
/// unknowns than the 2N pixel coordinates; [`Error::NotConverged`] (with the iteration
/// count and costs) when no start converged within `lm.max_iterations`.
pub fn estimate_camera(
    object_points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    sensor: &Sensor,
    options: &EstimateOptions,
) -> Result<CameraEstimate> {
    let (free, axes) = check_inputs(object_points, pixels, options)?;
    let dist = start_distortion(&options.distortion);
    let mut starts = Vec::with_capacity(3);
    let mut first_err = None;
    let mut singular_values = Vec::new();
    let mut method = options.line.method;
    // Known intrinsics: the calibrated DLT start (for targets with relief) is the fallback,
    // refined only when the homography start and its flip leave no plausible fit or the
    // homography fails (in 27,000 trials on the paper views and random general and
    // near-planar targets it never changed the minimum found, and it costs as much as the
    // refinement).
    let mut dlt_rays = None;
    let mut dlt_intr = None;
    if let (Some(f), Some(s)) = (options.focal_mm, options.scale) {
        let ideal = Intrinsics::new(f, s)?;
        let intr = ideal.with_distortion(dist);
        let und = undistort_pixels(sensor, &intr, pixels)?;
        let rays = normalised(sensor, &ideal, &und);
        match homography_with_axes(object_points, &axes, &rays) {
            Ok(pose) => starts.push((StartKind::Homography, State { intr, pose })),
            Err(e) => first_err = Some(e),
        }
        if object_points.len() >= 6 && axes.1[2] > DLT_MIN_RELIEF * axes.1[0] {
            if starts.is_empty() {
                match dlt_with_axes(object_points, &axes, &rays) {
                    Ok(pose) => starts.push((StartKind::Dlt, State { intr, pose })),
                    Err(e) => {
                        first_err.get_or_insert(e);
                    }
                }
            } else {
                dlt_rays = Some(rays);
                dlt_intr = Some(intr);
            }
        }
    } else {
        // Pixels for the linear solver: undistorted when the distortion is given.
        let undist;
        let lin_pixels: &[Vector2<f64>] = if dist.is_zero() {
            pixels
        } else {
            let first = linear_solution(object_points, &axes, pixels, sensor, &options.line)?;
            let approx = Intrinsics::new(
                options.focal_mm.unwrap_or(first.intrinsics.focal_mm),
                options.scale.unwrap_or(first.intrinsics.scale),
            )?
            .with_distortion(dist);
            undist = undistort_pixels(sensor, &approx, pixels)?;
            &undist
        };
        let mut planar_done = false;
        for (kind, m) in [
            (StartKind::Linear, options.line.method),
            (StartKind::Planar, LineMethod::Planar),
        ] {
            if m == LineMethod::Planar && planar_done {
                continue;
            }
            let lo = LineOptions {
                method: m,
                ..options.line
            };
            // The inputs are validated: the bare solution, diagnostics come at the end.
            match linear_solution(object_points, &axes, lin_pixels, sensor, &lo) {
                Ok(est) => {
                    planar_done |= est.method == LineMethod::Planar;
                    if singular_values.is_empty() {
                        singular_values = est.singular_values.clone();
                        method = est.method;
                    }
                    let intr = Intrinsics {
                        focal_mm: options.focal_mm.unwrap_or(est.intrinsics.focal_mm),
                        scale: options.scale.unwrap_or(est.intrinsics.scale),
                        distortion: dist,
                    };
                    starts.push((
                        kind,
                        State {
                            intr,
                            pose: est.ref_from_camera,
                        },
                    ));
                }
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
    }
    if starts.is_empty() {
        // The pose-only starts still work (with S = 1 if free), e.g. near the critical
        // configuration where the line solver has no solution.
        // Without f, scan focal lengths (vertical field of view from ~160° down to ~3°)
        // and keep the best-reprojecting pose start: a rare fallback for noisy data where
        // the linear solution has a point behind the camera.
        let focals: Vec<f64> = match options.focal_mm {
            Some(f) => vec![f],
            None => (0..16)
                .map(|k| 0.1 * 1.5f64.powi(k) * f64::from(sensor.height) * sensor.dy)
                .collect(),
        };
        let mut best: Option<(f64, StartKind, State)> = None;
        for f in focals {
            let ideal = Intrinsics::new(f, options.scale.unwrap_or(1.0))?;
            let intr = ideal.with_distortion(dist);
            let Ok(und) = undistort_pixels(sensor, &intr, pixels) else {
                continue;
            };
            let Ok(c) = pose_candidates(object_points, &axes, &und, sensor, &ideal) else {
                continue;
            };
            for (kind, pose) in c {
                let kind = match kind {
                    PoseStart::Homography => StartKind::Homography,
                    PoseStart::Dlt => StartKind::Dlt,
                };
                let st = State { intr, pose };
                if let Some(cost) = reprojection_cost(sensor, &intr, &pose, object_points, pixels) {
                    if best.as_ref().is_none_or(|(b, _, _)| cost < *b) {
                        best = Some((cost, kind, st));
                    }
                }
            }
        }
        if let Some((_, kind, st)) = best {
            starts.push((kind, st));
        }
    }
    if starts.is_empty() {
        return Err(first_err.unwrap_or(Error::Degenerate {
            what: "estimate_camera",
            reason: "no linear start".into(),
        }));
    }
    let prob = Problem {
        points: object_points,
        pixels,
        sensor: *sensor,
        loss: options.lm.loss,
    };
    let fallback = || match (dlt_rays, dlt_intr) {
        (Some(rays), Some(intr)) => dlt_with_axes(object_points, &axes, &rays)
            .map(|pose| vec![(StartKind::Dlt, State { intr, pose })])
            .unwrap_or_default(),
        _ => Vec::new(),
    };
    let (won, refined, minima) = multi_start(&prob, &free, starts, fallback, &axes, &options.lm, options.sigma_px)?;
    // Rivals of the winner: the other converged minima and its own planar flip (not
    // refined: at weak perspective the flip is a point of the same flat valley).
    let mut rivals = minima;
    rivals.extend(planar_flip_with_axes(&won.state.pose, &axes).map(|pose| State {
        intr: won.state.intr,
        pose,
    }));
    finish(
        &prob,
        won,
        refined,
        &rivals,
        options.estimated(),
        options,
        singular_values,
        method,
    )
}

/// Levenberg-Marquardt from a caller-given start (no other starts, no flip): for tracking
/// from the previous frame's estimate, or to find the minimum nearest the truth in tests.
/// `options.focal_mm`/`scale` override the start's values and are held fixed; the
/// distortion is the given one, zero, or (when estimated) `initial.distortion`.
///
/// # Errors
/// As [`estimate_camera`], plus [`Error::BehindCamera`] when the start puts a point behind
/// the camera.
pub fn refine_camera(
    object_points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    sensor: &Sensor,
    initial: &Intrinsics,
    initial_pose: &Pose,
    options: &EstimateOptions,
) -> Result<CameraEstimate> {
    let (free, _) = check_inputs(object_points, pixels, options)?;
    let mut intr = *initial;
    if let Some(f) = options.focal_mm {
        intr.focal_mm = f;
    }
    if let Some(s) = options.scale {
        intr.scale = s;
    }
    check_positive("initial.focal_mm", intr.focal_mm)?;
    check_positive("initial.scale", intr.scale)?;
    crate::error::check_finite(
        "initial_pose",
        initial_pose.rotation.iter().chain(initial_pose.translation.iter()),
    )?;
    intr.distortion = match options.distortion {
        DistortionMode::None => Distortion::default(),
        DistortionMode::Given(d) => d,
        DistortionMode::Estimate { .. } => initial.distortion,
    };
    let prob = Problem {
        points: object_points,
        pixels,
        sensor: *sensor,
        loss: options.lm.loss,
    };
    let (state, core) = run_lm(
        &prob,
        &free,
        State {
            intr,
            pose: *initial_pose,
        },
        &options.lm,
    )?;
    if !core.stop.converged() {
        return Err(Error::NotConverged {
            what: "Levenberg-Marquardt",
            reason: format!(
                "{} after {} iterations from the given start (cost {:.6e} -> {:.6e} px²)",
                core.stop.name(),
                core.iterations,
                core.initial_cost,
                core.final_cost
            ),
        });
    }
    let won = Refined {
        state,
        core,
        start: StartKind::Given,
    };
    finish(
        &prob,
        won,
        1,
        &[],
        options.estimated(),
        options,
        Vec::new(),
        options.line.method,
    )
}

/// The unweighted cost `½ Σ‖π(x, Pᵢ) − uᵢ‖²` (px²) of an estimate; `None` when a point is
/// behind the camera. The figure multi-start compares (with the default loss).
pub fn reprojection_cost(
    sensor: &Sensor,
    intrinsics: &Intrinsics,
    ref_from_camera: &Pose,
    points: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
) -> Option<f64> {
    Problem {
        points,
        pixels,
        sensor: *sensor,
        loss: RobustLoss::None,
    }
    .cost(&State {
        intr: *intrinsics,
        pose: *ref_from_camera,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Scene, SceneRng, TargetKind};

    /// (|Δf|/f, |ΔS|, rotation error rad, |ΔT|/|T|).
    fn errors(scene: &Scene, est: &CameraEstimate) -> [f64; 4] {
        let t = &scene.ref_from_camera;
        [
            (est.focal_mm() - scene.intrinsics.focal_mm).abs() / scene.intrinsics.focal_mm,
            (est.scale() - scene.intrinsics.scale).abs(),
            rotation_angle(&(est.ref_from_camera.rotation * t.rotation.transpose())),
            (est.ref_from_camera.translation - t.translation).norm() / t.translation.norm(),
        ]
    }

    fn assert_exact(scene: &Scene, est: &CameraEstimate, tol: f64, what: &str) {
        let e = errors(scene, est);
        assert!(e.iter().all(|v| *v < tol), "{what}: {e:?} {:?}", est.report);
        assert!(est.report.is_some_and(|r| r.stop.converged()));
    }

    #[test]
    fn exact_data_recovers_the_truth_everywhere() {
        let o = EstimateOptions::default();
        for view in 0..5 {
            let sc = Scene::paper(view).unwrap();
            let est = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap();
            assert_exact(&sc, &est, 1e-9, &format!("paper view {view}"));
            assert!(est.rms_px < 1e-8);
        }
        let mut rng = SceneRng::new(21);
        for kind in [TargetKind::General, TargetKind::NearPlanar, TargetKind::Planar] {
            for _ in 0..20 {
                let sc = Scene::random(&mut rng, kind, 8, (6.0, 30.0), (0.95, 1.05)).unwrap();
                let est = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap();
                assert_exact(&sc, &est, 1e-7, &format!("{kind:?}"));
            }
        }
    }

    #[test]
    fn known_intrinsics_pose_only_on_all_target_kinds() {
        let mut rng = SceneRng::new(22);
        for kind in [TargetKind::General, TargetKind::NearPlanar, TargetKind::Planar] {
            for _ in 0..20 {
                let sc = Scene::random(&mut rng, kind, 6, (6.0, 30.0), (0.95, 1.05)).unwrap();
                let o = EstimateOptions {
                    focal_mm: Some(sc.intrinsics.focal_mm),
                    scale: Some(sc.intrinsics.scale),
                    ..Default::default()
                };
                let est = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap();
                assert_exact(&sc, &est, 1e-8, &format!("{kind:?}"));
                assert_eq!(&est.estimated[..8], &[false, false, true, true, true, true, true, true]);
                let noisy = sc.noisy_pixels_gaussian(&mut rng, 0.25);
                let est = estimate_camera(&sc.points, &noisy, &sc.sensor, &o).unwrap();
                let cov = est.covariance.unwrap();
                // f and S held fixed: zero rows and columns; the pose block is positive.
                assert!(cov.row(0).iter().chain(cov.row(1).iter()).all(|v| *v == 0.0));
                let pc = est.pose_covariance().unwrap();
                assert!((0..6).all(|k| pc[(k, k)] > 0.0));
                assert!(!est.unobservable);
            }
        }
        // The bolt with four points and known intrinsics still works (homography start).
        let sc = Scene::paper_150().unwrap();
        let o = EstimateOptions {
            focal_mm: Some(sc.intrinsics.focal_mm),
            scale: Some(1.0),
            ..Default::default()
        };
        let est = estimate_camera(&sc.points[..4], &sc.pixels[..4], &sc.sensor, &o).unwrap();
        assert_exact(&sc, &est, 1e-8, "bolt, 4 points");
    }

    #[test]
    fn known_intrinsics_dlt_start_is_the_fallback_for_a_misfit() {
        let mut rng = SceneRng::new(28);
        let sc = Scene::random(&mut rng, TargetKind::General, 10, (10.0, 20.0), (1.0, 1.0)).unwrap();
        let o = EstimateOptions {
            focal_mm: Some(sc.intrinsics.focal_mm),
            scale: Some(1.0),
            ..Default::default()
        };
        let px = sc.noisy_pixels_gaussian(&mut rng, 0.25);
        let est = estimate_camera(&sc.points, &px, &sc.sensor, &o).unwrap();
        let rep = est.report.unwrap();
        // A plausible fit (residual σ ≈ 0.25 px): the homography start and its flip only.
        assert_eq!(rep.start, StartKind::Homography);
        assert!(rep.starts_refined <= 2, "{rep:?}");
        // The global minimum: LM from the truth ends at the same cost.
        let truth = refine_camera(&sc.points, &px, &sc.sensor, &sc.intrinsics, &sc.ref_from_camera, &o).unwrap();
        let best = truth.report.unwrap().final_cost;
        assert!(rep.final_cost <= best * (1.0 + 1e-9), "{rep:?} vs {best}");
        // A gross outlier makes every fit implausible: the DLT start is refined as well.
        let mut bad = px.clone();
        bad[4].x += 60.0;
        let est = estimate_camera(&sc.points, &bad, &sc.sensor, &o).unwrap();
        let rep = est.report.unwrap();
        assert!(rep.starts_refined >= 3, "{rep:?}");
    }

    #[test]
    fn given_and_estimated_distortion() {
        let d = Distortion::from_opencv(&[-0.25, 0.1, 1e-3, -5e-4, 0.0]).unwrap();
        let mut rng = SceneRng::new(23);
        let sc0 = Scene::random(&mut rng, TargetKind::General, 30, (8.0, 12.0), (1.0, 1.0)).unwrap();
        let sc = Scene::new(
            sc0.sensor,
            sc0.intrinsics.with_distortion(d),
            sc0.ref_from_camera,
            sc0.points.clone(),
        )
        .unwrap();
        // Ignoring the distortion leaves a visible residual.
        let plain = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &Default::default()).unwrap();
        assert!(plain.rms_px > 0.05, "{}", plain.rms_px);
        // Given: held fixed, exact recovery.
        let o = EstimateOptions {
            distortion: DistortionMode::Given(d),
            ..Default::default()
        };
        let est = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap();
        assert_exact(&sc, &est, 1e-8, "given distortion");
        assert_eq!(est.intrinsics.distortion, d);
        // Estimated: k1, k2, p1, p2 recovered from 30 points.
        let o = EstimateOptions {
            distortion: DistortionMode::Estimate {
                k1k2: true,
                tangential: true,
                k3: false,
            },
            ..Default::default()
        };
        let est = estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o).unwrap();
        assert_exact(&sc, &est, 1e-6, "estimated distortion");
        let got = est.intrinsics.distortion.to_opencv();
        for (g, w) in got.iter().zip(d.to_opencv()) {
            assert!((g - w).abs() < 1e-6, "{got:?}");
        }
        assert_eq!(est.estimated.iter().filter(|e| **e).count(), 12);
        // Six points cannot carry 8 + 5 unknowns.
        let all = EstimateOptions {
            distortion: DistortionMode::Estimate {
                k1k2: true,
                tangential: true,
                k3: true,
            },
            ..Default::default()
        };
        let bolt = Scene::paper_150().unwrap();
        let err = estimate_camera(&bolt.points, &bolt.pixels, &bolt.sensor, &all).unwrap_err();
        assert!(matches!(err, Error::TooFewPoints { need: 7, got: 6, .. }), "{err}");
        assert!(err.to_string().contains("more unknowns"));
    }

    #[test]
    fn covariance_sigma_given_estimated_or_absent() {
        let sc = Scene::paper_150().unwrap();
        let mut rng = SceneRng::new(24);
        let noisy = sc.noisy_pixels_gaussian(&mut rng, 0.25);
        let given = EstimateOptions {
            sigma_px: Some(0.25),
            ..Default::default()
        };
        let a = estimate_camera(&sc.points, &noisy, &sc.sensor, &given).unwrap();
        assert_eq!(a.sigma_px_used, Some(0.25));
        let b = estimate_camera(&sc.points, &noisy, &sc.sensor, &Default::default()).unwrap();
        // σ̂² = Σ‖r‖² / (2N − 8) = N rms² / 4.
        let s = b.sigma_px_used.unwrap();
        approx::assert_relative_eq!(s * s, 6.0 * b.rms_px * b.rms_px / 4.0, max_relative = 1e-9);
        approx::assert_relative_eq!(
            b.covariance.unwrap(),
            a.covariance.unwrap() * (s * s / 0.0625),
            max_relative = 1e-6
        );
        let std = a.std().unwrap();
        assert!((std[0] / 17.5 - 0.073).abs() < 0.01, "{std:?}");
        // 2N = p: the estimate stands, the covariance needs a given σ.
        let o = EstimateOptions {
            distortion: DistortionMode::Estimate {
                k1k2: true,
                tangential: true,
                k3: false,
            },
            ..Default::default()
        };
        let c = estimate_camera(&sc.points, &noisy, &sc.sensor, &o).unwrap();
        assert!(c.covariance.is_none() && c.sigma_px_used.is_none());
        let c = estimate_camera(
            &sc.points,
            &noisy,
            &sc.sensor,
            &EstimateOptions {
                sigma_px: Some(0.25),
                ..o
            },
        )
        .unwrap();
        assert!(c.covariance.is_some());
        let full = c.full_covariance.unwrap();
        assert!(full.iter().all(|v| v.is_finite()));
        assert!((8..12).all(|k| full[(k, k)] > 0.0) && full[(12, 12)] == 0.0);
    }

    #[test]
    fn unobservable_direction_is_flagged_with_huge_variance() {
        // A planar target seen fronto-parallel: f and the distance trade off exactly.
        let sensor = Sensor::paper();
        let intr = Intrinsics::new(16.0, 1.0).unwrap();
        let pts: Vec<Vector3<f64>> = [
            (0.0, 0.0),
            (3.0, 0.5),
            (-2.0, 2.5),
            (1.0, -3.0),
            (-3.5, -1.0),
            (2.5, 3.0),
            (-1.0, 4.0),
        ]
        .iter()
        .map(|&(x, y)| Vector3::new(x, y, 0.0))
        .collect();
        let pose = Pose::new(
            crate::rotation::rot_x(std::f64::consts::PI),
            Vector3::new(0.0, 0.0, 40.0),
        );
        let sc = Scene::new(sensor, intr, pose, pts).unwrap();
        let crlb_cov = crate::crlb::crlb(&sc.points, &sensor, &intr, &pose, 0.25, false).unwrap();
        assert!(crlb_cov.iter().all(|v| v.is_finite()));
        assert!(crlb_cov[(0, 0)].sqrt() > 1e3 * 16.0, "{}", crlb_cov[(0, 0)]);
        let o = EstimateOptions {
            sigma_px: Some(0.25),
            focal_mm: Some(16.0),
            ..Default::default()
        };
        // f given: observable.
        let est = estimate_camera(&sc.points, &sc.pixels, &sensor, &o).unwrap();
        assert!(!est.unobservable);
        // f free from the perturbed start of a nearby pose: flagged.
        let free = EstimateOptions { focal_mm: None, ..o };
        let est = refine_camera(
            &sc.points,
            &sc.pixels,
            &sensor,
            &Intrinsics::new(15.0, 1.02).unwrap(),
            &Pose::new(pose.rotation, Vector3::new(0.3, -0.2, 37.0)),
            &free,
        )
        .unwrap();
        assert!(est.unobservable);
        let std = est.std().unwrap();
        assert!(std.iter().all(|v| v.is_finite()));
        assert!(std[0] > 1e3 * 16.0, "{std:?}");
    }

    #[test]
    fn planar_flip_gives_nearly_the_same_image() {
        let mut rng = SceneRng::new(25);
        let mut checked = 0;
        for _ in 0..30 {
            let sc = Scene::random(&mut rng, TargetKind::NearPlanar, 8, (10.0, 20.0), (1.0, 1.0)).unwrap();
            let Some(flip) = planar_flip(&sc.ref_from_camera, &sc.points) else {
                continue;
            };
            // Flipping twice is the identity.
            let back = planar_flip(&flip, &sc.points).unwrap();
            approx::assert_relative_eq!(back.to_matrix(), sc.ref_from_camera.to_matrix(), epsilon = 1e-9);
            let angle = rotation_angle(&(flip.rotation * sc.ref_from_camera.rotation.transpose()));
            if angle < 0.1 {
                continue;
            }
            // The same turn about the plane normal alone moves the image far more.
            let (c, _, q) = principal_axes(&sc.points);
            let turn = exp_so3(&(q.column(2) * angle));
            let other = Pose::new(
                turn * sc.ref_from_camera.rotation,
                c + turn * (sc.ref_from_camera.translation - c),
            );
            let rms = |p: &Pose| {
                crate::lines::rms_reprojection(&sc.sensor, &sc.intrinsics, p, &sc.points, &sc.pixels)
                    .unwrap_or(f64::INFINITY)
            };
            let (rf, ro) = (rms(&flip), rms(&other));
            assert!(
                rf < 0.25 * ro,
                "flip {rf:.2} px, plain turn {ro:.2} px, angle {angle:.2}"
            );
            checked += 1;
        }
        assert!(checked > 10, "{checked}");
    }

    #[test]
    fn robust_loss_resists_an_outlier() {
        let mut rng = SceneRng::new(26);
        let sc = Scene::random(&mut rng, TargetKind::General, 12, (10.0, 20.0), (1.0, 1.0)).unwrap();
        let mut px = sc.noisy_pixels_gaussian(&mut rng, 0.1);
        px[3].x += 40.0;
        let o = EstimateOptions {
            focal_mm: Some(sc.intrinsics.focal_mm),
            scale: Some(1.0),
            ..Default::default()
        };
        let plain = estimate_camera(&sc.points, &px, &sc.sensor, &o).unwrap();
        let robust = estimate_camera(
            &sc.points,
            &px,
            &sc.sensor,
            &EstimateOptions {
                lm: LmOptions {
                    loss: RobustLoss::Cauchy { scale_px: 1.0 },
                    ..Default::default()
                },
                ..o
            },
        )
        .unwrap();
        let huber = estimate_camera(
            &sc.points,
            &px,
            &sc.sensor,
            &EstimateOptions {
                lm: LmOptions {
                    loss: RobustLoss::Huber { scale_px: 1.0 },
                    ..Default::default()
                },
                ..o
            },
        )
        .unwrap();
        let (ep, er, eh) = (errors(&sc, &plain)[3], errors(&sc, &robust)[3], errors(&sc, &huber)[3]);
        assert!(
            er < ep / 5.0 && eh < ep,
            "plain {ep:.2e} cauchy {er:.2e} huber {eh:.2e}"
        );
    }

    #[test]
    fn bad_options_and_non_convergence_are_errors() {
        let sc = Scene::paper_150().unwrap();
        let run = |o: EstimateOptions| estimate_camera(&sc.points, &sc.pixels, &sc.sensor, &o);
        // A σ so large that σ²(JᵀJ)⁻¹ would overflow is rejected, not turned into inf.
        let e = run(EstimateOptions {
            sigma_px: Some(1e300),
            ..Default::default()
        });
        assert!(
            matches!(
                e,
                Err(Error::InvalidValue {
                    argument: "sigma_px",
                    ..
                })
            ),
            "{e:?}"
        );
        for v in [0.0, -0.25, f64::NAN, f64::INFINITY] {
            let e = run(EstimateOptions {
                sigma_px: Some(v),
                ..Default::default()
            });
            assert!(
                matches!(
                    e,
                    Err(Error::InvalidValue {
                        argument: "sigma_px",
                        ..
                    })
                ),
                "{e:?}"
            );
            let e = run(EstimateOptions {
                focal_mm: Some(v),
                ..Default::default()
            });
            assert!(matches!(
                e,
                Err(Error::InvalidValue {
                    argument: "focal_mm",
                    ..
                })
            ));
            let e = run(EstimateOptions {
                scale: Some(v),
                ..Default::default()
            });
            assert!(matches!(e, Err(Error::InvalidValue { argument: "scale", .. })));
        }
        let e = run(EstimateOptions {
            lm: LmOptions {
                loss: RobustLoss::Huber { scale_px: -1.0 },
                ..Default::default()
            },
            ..Default::default()
        });
        assert!(matches!(
            e,
            Err(Error::InvalidValue {
                argument: "lm.loss.scale_px",
                ..
            })
        ));
        // The linear solver's checks still apply.
        assert!(matches!(
            estimate_camera(&sc.points[..5], &sc.pixels[..5], &sc.sensor, &Default::default()),
            Err(Error::TooFewPoints { need: 6, got: 5, .. })
        ));
        let mut nan = sc.pixels.clone();
        nan[2].y = f64::NAN;
        assert!(matches!(
            estimate_camera(&sc.points, &nan, &sc.sensor, &Default::default()),
            Err(Error::NonFinite { argument: "pixels", .. })
        ));
        // One iteration from noisy data cannot converge: an error with the numbers.
        let mut rng = SceneRng::new(27);
        let noisy = sc.noisy_pixels_uniform(&mut rng, 0.5);
        let e = estimate_camera(
            &sc.points,
            &noisy,
            &sc.sensor,
            &EstimateOptions {
                lm: LmOptions {
                    max_iterations: 1,
                    ..Default::default()
                },
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(matches!(e, Error::NotConverged { .. }), "{e}");
        let msg = e.to_string();
        assert!(msg.contains("after 1 iterations") && msg.contains("cost"), "{msg}");
    }
}
#[cfg(test)]
mod chart_tests {
    use super::*;
    use crate::lines::solve_lines;
    use crate::scene::{Scene, SceneRng, TargetKind};

    #[test]
    fn chart_jacobian_matches_central_differences() {
        let mut rng = SceneRng::new(31);
        let d = Distortion::from_opencv(&[-0.2, 0.05, 1e-3, -5e-4, 0.01]).unwrap();
        let sc = Scene::random(&mut rng, TargetKind::General, 8, (8.0, 20.0), (0.95, 1.05)).unwrap();
        let st = State {
            intr: sc.intrinsics.with_distortion(d),
            pose: sc.ref_from_camera,
        };
        let idx: [usize; FULL_PARAMETERS] = std::array::from_fn(|k| k);
        for focal_free in [true, false] {
            let chart = Chart {
                centroid: sc.points.iter().sum::<Vector3<f64>>() / sc.points.len() as f64,
                focal_free,
                distortion_free: true,
            };
            let rc = st.pose.rotation.transpose();
            let t = chart.centroid_in_camera(&st);
            for p in &sc.points {
                let (px, j) = chart.project(&sc.sensor, &st, &rc, &t, p).unwrap();
                let at = |s: &State| {
                    let pc = s.pose.inverse_transform_point(p);
                    project_in_camera(&sc.sensor, &s.intr, &pc).unwrap()
                };
                approx::assert_relative_eq!(px, at(&st), epsilon = 1e-9);
                // With f held, m is not a coordinate (it follows κ).
                for k in usize::from(!focal_free)..FULL_PARAMETERS {
                    let h = 1e-6 * (chart.value(&st, k).abs() + 1e-3);
                    let step = |sign: f64| {
                        let delta =
                            SVector::<f64, FULL_PARAMETERS>::from_fn(|r, _| if r == k { sign * h } else { 0.0 });
                        at(&chart.apply(&st, &idx, &delta).unwrap())
                    };
                    let numeric = (step(1.0) - step(-1.0)) / (2.0 * h);
                    let analytic = j.column(k).into_owned();
                    let scale = numeric.norm().max(1.0);
                    assert!(
                        (numeric - analytic).norm() <= 1e-5 * scale,
                        "f free {focal_free}, coordinate {k}: numeric {numeric:?} analytic {analytic:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn plain_linearisation_matches_the_general_one() {
        let mut rng = SceneRng::new(32);
        for kind in [TargetKind::General, TargetKind::NearPlanar, TargetKind::Planar] {
            for _ in 0..5 {
                let sc = Scene::random(&mut rng, kind, 8, (8.0, 20.0), (0.95, 1.05)).unwrap();
                let px = sc.noisy_pixels_gaussian(&mut rng, 0.5);
                let prob = Problem {
                    points: &sc.points,
                    pixels: &px,
                    sensor: sc.sensor,
                    loss: RobustLoss::None,
                };
                let st = State {
                    intr: sc.intrinsics,
                    pose: sc.ref_from_camera,
                };
                let chart = |focal_free| Chart {
                    centroid: sc.points.iter().sum::<Vector3<f64>>() / sc.points.len() as f64,
                    focal_free,
                    distortion_free: false,
                };
                let full: [usize; 8] = std::array::from_fn(|k| k);
                let (a, g, c) = prob.linearise_plain(&st, &chart(true), &full).unwrap();
                let (a2, g2, c2) = prob.linearise_general(&st, &chart(true), &full).unwrap();
                approx::assert_relative_eq!(a, a2, max_relative = 1e-12, epsilon = 1e-12 * a.amax());
                approx::assert_relative_eq!(g, g2, max_relative = 1e-12, epsilon = 1e-12 * g.amax());
                approx::assert_relative_eq!(c, c2, max_relative = 1e-14);
                // The trial cost is the linearisation's, to the last bit.
                assert_eq!(prob.cost_in_chart(&st, &chart(true)), Some(c));
                let pose: [usize; 6] = std::array::from_fn(|k| k + 2);
                let (a, g, _) = prob.linearise_plain(&st, &chart(false), &pose).unwrap();
                let (a2, g2, _) = prob.linearise_general(&st, &chart(false), &pose).unwrap();
                approx::assert_relative_eq!(a, a2, max_relative = 1e-12, epsilon = 1e-12 * a.amax());
                approx::assert_relative_eq!(g, g2, max_relative = 1e-12, epsilon = 1e-12 * g.amax());
            }
        }
    }

    /// The speed claim behind the chart: on the near-planar bolt LM converges in a few
    /// iterations from every start (the linear and planar solutions and their flips),
    /// where steps in (f, T) took 48-82 from the linear starts and did not converge in
    /// 500 from the flip.
    #[test]
    fn lm_converges_in_few_iterations_from_every_start_on_the_bolt() {
        let o = EstimateOptions::default();
        let free: Vec<usize> = (0..8).collect();
        for view in 0..5 {
            let sc = Scene::paper(view).unwrap();
            let mut rng = SceneRng::new(1);
            let noisy = sc.noisy_pixels_uniform(&mut rng, 0.25);
            let prob = Problem {
                points: &sc.points,
                pixels: &noisy,
                sensor: sc.sensor,
                loss: RobustLoss::None,
            };
            let best = estimate_camera(&sc.points, &noisy, &sc.sensor, &o).unwrap();
            for m in [LineMethod::Homogeneous, LineMethod::Planar] {
                let lo = LineOptions {
                    method: m,
                    ..Default::default()
                };
                let Ok(est) = solve_lines(&sc.points, &noisy, &sc.sensor, &lo) else {
                    continue;
                };
                let st = State {
                    intr: est.intrinsics,
                    pose: est.ref_from_camera,
                };
                let (x, core) = run_lm(&prob, &free, st, &o.lm).unwrap();
                assert!(
                    core.stop.converged() && core.iterations <= 30,
                    "view {view} {m:?}: {core:?}"
                );
                // Both linear starts reach the minimum the multi-start keeps.
                let final_cost = best.report.unwrap().final_cost;
                assert!(
                    core.final_cost <= final_cost * (1.0 + 1e-9),
                    "view {view} {m:?}: {core:?}"
                );
                if let Some(pose) = planar_flip(&x.pose, &sc.points) {
                    let (_, core) = run_lm(&prob, &free, State { intr: x.intr, pose }, &o.lm).unwrap();
                    assert!(
                        core.stop.converged() && core.iterations <= 60,
                        "view {view} {m:?} flip: {core:?}"
                    );
                }
            }
        }
    }
}
