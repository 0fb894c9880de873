//! Eye-in-hand calibration `AX = XB` with the base standing still and the target fixed in
//! {R} (issue #9): `X = hand_from_camera` from poses `base_from_hand_i` (forward
//! kinematics) and `ref_from_camera_i` (camera estimates) of the same instants.
//!
//! Motions: for every pair of views i < j, `A_ij = hand_i_from_hand_j =
//! base_from_hand_i⁻¹ · base_from_hand_j` and `B_ij = camera_i_from_camera_j =
//! ref_from_camera_i⁻¹ · ref_from_camera_j`; both ends see the same fixed world, so
//! `A_ij X = X B_ij`. All pairs are used, not only consecutive ones: a consecutive motion
//! can be small or turn about the same axis as its neighbour where a pair across the set
//! does not, and the cost is trivial (V(V−1)/2 small 3×3 terms). Pairs whose hand
//! rotation is below `min_rotation_deg` are left out (their axis is noise).
//!
//! Methods:
//! - Tsai & Lenz (1989, "A new technique for fully autonomous and efficient 3D robotics
//!   hand/eye calibration", the paper's ref. \[12\]): with `P = 2 sin(θ/2) n` of each
//!   rotation, `[P_A + P_B]× g = P_B − P_A` in the least-squares sense for the Gibbs vector
//!   `g = tan(θ_X/2) n_X` of R_X; then `(R_A − I) t_X = R_X t_B − t_A` for t_X.
//! - Park & Martin (1994, "Robot sensor calibration: solving AX = XB on the Euclidean
//!   group"): `α = log R_A = R_X β`, `β = log R_B`; `M = Σ β αᵀ`,
//!   `R_X = (MᵀM)^(−1/2) Mᵀ`, computed as the orthogonal factor `V Uᵀ` of `M = U Σ Vᵀ`
//!   (det +1); the same translation step.
//! - Refined: Levenberg-Marquardt from Park's solution over `X` and the fixed, unknown
//!   `ref_from_base = Z` jointly (12 parameters), with each view's camera pose predicted as
//!   `Z · base_from_hand_i · X`. Without pixels ([`calibrate_hand_eye`]) the residual of
//!   view i is `(W_r R_iᵀ log(R_pred R_iᵀ), W_t (t_pred − t_i))` with `t = −Rᵀ T` the {R}
//!   origin in the camera frame, both in the camera's axes: W_r the inverse RMS of the
//!   rotation residual at the Park start, W_t diagonal with the inverse RMS of each axis of
//!   the translation residual (each part counts by its own noise level, whatever the
//!   length unit; a single-image pose is much less certain along the line of sight): no
//!   pair correlations, every measured pose once.
//!   The target's position in the camera frame is used rather than the camera centre in
//!   {R} because a single-image pose has its rotation error nearly independent of the
//!   former, while the latter carries it times the viewing distance.
//!   With pixels ([`calibrate_hand_eye_refined`]) the residuals are the reprojection errors
//!   of the target points through FK: the maximum-likelihood estimate for pixel noise.
//!   Perturbations: `R_Z ← exp([δz]×) R_Z`, `t_Z += δt_Z`, `R_X ← exp([δx]×) R_X`,
//!   `t_X += δt_X`; with `M = R_Z R_A` the camera pose moves by
//!   `δθ_c = δz + M δx`, `δT_c = −[T_c − t_Z]× δz + δt_Z + M δt_X`.
//!
//! Degeneracy: the rotation needs two motions with non-parallel axes (one axis leaves the
//! rotation about it, and the translation along it, undetermined). The spread of the
//! usable motions' axes is `2 atan √(λ₂/λ₁)` of `Σ n nᵀ` (λ₁ ≥ λ₂ its eigenvalues; for
//! two axes it is their angle); below `min_axis_spread_deg`, or with fewer than two
//! usable motions, the calibration fails with [`Error::Degenerate`] naming the views.

use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, SymmetricEigen, Vector2, Vector3};

use crate::camera::{project_with_jacobian, Intrinsics, Sensor};
use crate::error::{check_finite, Error, Result};
use crate::geometry::pose::{Pose, RIGID_TOLERANCE};
use crate::geometry::rotation::{check_rotation, exp_so3, log_so3, nearest_rotation, rotation_angle, skew};
use crate::solve::lines::{check_magnitude, MAX_COORDINATE};
use crate::solve::refine::{estimate_camera, DistortionMode, EstimateOptions, LmOptions, LmReport, StartKind};

/// The hand-eye solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum HandEyeMethod {
    /// Tsai & Lenz (1989) closed form.
    #[default]
    TsaiLenz,
    /// Park & Martin (1994) closed form.
    ParkMartin,
    /// Joint Levenberg-Marquardt of hand_from_camera and ref_from_base from Park's start.
    Refined,
}

impl HandEyeMethod {
    /// From `"tsai"`, `"park"` or `"refined"` (case-insensitive).
    pub fn parse(value: &str) -> Result<Self> {
        match value.to_ascii_lowercase().as_str() {
            "tsai" | "tsai-lenz" => Ok(Self::TsaiLenz),
            "park" | "park-martin" => Ok(Self::ParkMartin),
            "refined" => Ok(Self::Refined),
            _ => Err(Error::UnknownChoice {
                argument: "method",
                value: value.to_string(),
                allowed: "\"tsai\", \"park\", \"refined\"",
            }),
        }
    }
    /// The short name `parse` accepts.
    pub fn name(&self) -> &'static str {
        match self {
            Self::TsaiLenz => "tsai",
            Self::ParkMartin => "park",
            Self::Refined => "refined",
        }
    }
}

/// Options of the hand-eye calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HandEyeOptions {
    /// Hand motions that rotate less than this (degrees) are left out.
    pub min_rotation_deg: f64,
    /// The usable motions' rotation axes must spread at least this much (degrees).
    pub min_axis_spread_deg: f64,
    /// The refinement.
    pub lm: LmOptions,
}

crate::builder::with_methods!(HandEyeOptions {
    with_min_rotation_deg => min_rotation_deg: f64,
    with_min_axis_spread_deg => min_axis_spread_deg: f64,
    with_lm => lm: LmOptions,
});

impl Default for HandEyeOptions {
    fn default() -> Self {
        Self {
            min_rotation_deg: 1.0,
            min_axis_spread_deg: 2.0,
            lm: LmOptions::default(),
        }
    }
}

/// One view for the pixel-level refinement: the hand pose and the target's image.
#[derive(Debug, Clone, PartialEq)]
pub struct HandEyeView {
    /// `base_from_hand` by forward kinematics at the instant of the image.
    pub base_from_hand: Pose,
    /// Target points in {R}.
    pub object_points: Vec<Vector3<f64>>,
    /// Their measured pixels.
    pub pixels: Vec<Vector2<f64>>,
}

/// The result of a hand-eye calibration.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct HandEyeCalibration {
    /// `X = hand_from_camera`.
    pub hand_from_camera: Pose,
    /// The fixed base pose `ref_from_base` implied by X (for the closed forms: the chordal
    /// mean of `ref_from_camera_i · X⁻¹ · base_from_hand_i⁻¹`).
    pub ref_from_base: Pose,
    /// The method used.
    pub method: HandEyeMethod,
    /// Motion pairs used (hand rotation ≥ `min_rotation_deg`).
    pub pairs_used: usize,
    /// Motion pairs left out as too small.
    pub pairs_skipped: usize,
    /// RMS over the used pairs of the rotation angle of `(A X)⁻¹ X B` (degrees).
    pub rotation_residual_deg: f64,
    /// RMS over the used pairs of `‖t(A X) − t(X B)‖` (length unit of the poses).
    pub translation_residual: f64,
    /// Spread of the usable rotation axes (degrees, see the module doc).
    pub axis_spread_deg: f64,
    /// Singular values (descending) of the stacked `R_A − I` of the translation step: its
    /// conditioning (the smallest near zero means t_X is poorly determined).
    pub translation_singular_values: [f64; 3],
    /// RMS reprojection distance (px) of the pixel-level refinement; `None` otherwise.
    pub rms_px: Option<f64>,
    /// The refinement's report; `None` for the closed forms.
    pub report: Option<LmReport>,
}

/// One motion pair.
struct Motion {
    i: usize,
    j: usize,
    a: Pose,
    b: Pose,
}

fn check_poses(argument: &'static str, poses: &[Pose]) -> Result<()> {
    for (row, p) in poses.iter().enumerate() {
        // A bounded translation keeps the squared residuals finite (a 1e306 translation
        // gave an infinite residual from an Ok result; fuzz/regressions/multiview/).
        check_finite(argument, p.rotation.iter().chain(p.translation.iter()))
            .and_then(|()| check_magnitude(argument, p.translation.iter(), MAX_COORDINATE))
            .and_then(|()| check_rotation(argument, &p.rotation, RIGID_TOLERANCE))
            .map_err(|e| Error::InRow {
                argument,
                row,
                error: Box::new(e),
            })?;
    }
    Ok(())
}

/// The calibration if every number in it is finite, else [`Error::Degenerate`]: the last
/// guard of the contract "never NaN or inf in an `Ok`" (inputs are bounded, so this
/// should not fire).
fn checked(c: HandEyeCalibration) -> Result<HandEyeCalibration> {
    let poses = [c.hand_from_camera, c.ref_from_base];
    let mut values = poses
        .iter()
        .flat_map(|p| p.rotation.iter().chain(p.translation.iter()).copied())
        .chain([c.rotation_residual_deg, c.translation_residual, c.axis_spread_deg])
        .chain(c.translation_singular_values)
        .chain(c.rms_px);
    if let Some(v) = values.find(|v| !v.is_finite()) {
        return Err(Error::Degenerate {
            what: "calibrate_hand_eye",
            reason: format!("a non-finite number ({v}) in the result"),
        });
    }
    Ok(c)
}

fn validate_options(o: &HandEyeOptions) -> Result<()> {
    for (argument, value) in [
        ("min_rotation_deg", o.min_rotation_deg),
        ("min_axis_spread_deg", o.min_axis_spread_deg),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(Error::InvalidValue {
                argument,
                value,
                reason: "must be finite and >= 0",
            });
        }
    }
    o.lm.validate()
}

/// The usable motion pairs, after the degeneracy checks; also the pairs skipped and the
/// axis spread (degrees).
fn motions(
    base_from_hand: &[Pose],
    ref_from_camera: &[Pose],
    options: &HandEyeOptions,
) -> Result<(Vec<Motion>, usize, f64)> {
    if base_from_hand.len() != ref_from_camera.len() {
        return Err(Error::LengthMismatch {
            left: "base_from_hand",
            left_len: base_from_hand.len(),
            right: "ref_from_camera",
            right_len: ref_from_camera.len(),
        });
    }
    if base_from_hand.len() < 3 {
        return Err(Error::TooFewPoints {
            what: "calibrate_hand_eye",
            need: 3,
            got: base_from_hand.len(),
            hint: "; these are poses: two motions with non-parallel rotation axes need three poses",
        });
    }
    check_poses("base_from_hand", base_from_hand)?;
    check_poses("ref_from_camera", ref_from_camera)?;
    let n = base_from_hand.len();
    let min_angle = options.min_rotation_deg.to_radians();
    let mut used = Vec::new();
    let mut skipped = 0;
    let mut largest = (0.0, 0, 1);
    for i in 0..n {
        for j in i + 1..n {
            let a = base_from_hand[i].inverse() * base_from_hand[j];
            let angle = rotation_angle(&a.rotation);
            if angle > largest.0 {
                largest = (angle, i, j);
            }
            if angle >= min_angle {
                let b = ref_from_camera[i].inverse() * ref_from_camera[j];
                used.push(Motion { i, j, a, b });
            } else {
                skipped += 1;
            }
        }
    }
    if used.len() < 2 {
        return Err(Error::Degenerate {
            what: "calibrate_hand_eye",
            reason: format!(
                "rotations too small: {} of {} hand motions turn by at least {}° (the largest, {:.3}°, between views {} and {}); need two motions with non-parallel axes",
                used.len(),
                used.len() + skipped,
                options.min_rotation_deg,
                largest.0.to_degrees(),
                largest.1,
                largest.2
            ),
        });
    }
    // Σ n nᵀ of the hand-motion axes (each expressed in {B}, so they are comparable).
    let mut s = Matrix3::zeros();
    for m in &used {
        let axis = base_from_hand[m.i].rotation * log_so3(&m.a.rotation).normalize();
        s += axis * axis.transpose();
    }
    let mut ev: Vec<f64> = SymmetricEigen::new(s).eigenvalues.iter().copied().collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    let spread = 2.0 * (ev[1].max(0.0) / ev[0]).sqrt().atan();
    let spread_deg = spread.to_degrees();
    if !(spread_deg >= options.min_axis_spread_deg) {
        let pairs: Vec<String> = used.iter().take(8).map(|m| format!("({},{})", m.i, m.j)).collect();
        return Err(Error::Degenerate {
            what: "calibrate_hand_eye",
            reason: format!(
                "all {} usable hand motions turn about (nearly) the same axis (axis spread {:.3}°, need >= {}°): motions between views {}{}; the rotation about that axis and the translation along it are not determined",
                used.len(),
                spread_deg,
                options.min_axis_spread_deg,
                pairs.join(", "),
                if used.len() > 8 { ", ..." } else { "" }
            ),
        });
    }
    Ok((used, skipped, spread_deg))
}

/// `2 sin(θ/2) n` of a rotation (Tsai's modified Rodrigues vector).
fn tsai_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = log_so3(r);
    let theta = v.norm();
    if theta < 1e-300 {
        return Vector3::zeros();
    }
    v * (2.0 * (0.5 * theta).sin() / theta)
}

/// Least squares for `x` from `Σ AᵀA x = Σ Aᵀ b`; `None` if singular.
fn normal_solve(ata: &Matrix3<f64>, atb: &Vector3<f64>) -> Option<Vector3<f64>> {
    Cholesky::new(*ata).map(|c| c.solve(atb))
}

fn tsai_rotation(motions: &[Motion]) -> Result<Matrix3<f64>> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for m in motions {
        let pa = tsai_vector(&m.a.rotation);
        let pb = tsai_vector(&m.b.rotation);
        let k = skew(&(pa + pb));
        ata += k.transpose() * k;
        atb += k.transpose() * (pb - pa);
    }
    let g = normal_solve(&ata, &atb).ok_or_else(|| Error::Degenerate {
        what: "calibrate_hand_eye (Tsai)",
        reason: "the rotation system is singular".into(),
    })?;
    let t = g.norm();
    Ok(if t < 1e-300 {
        Matrix3::identity()
    } else {
        exp_so3(&(g * (2.0 * t.atan() / t)))
    })
}

fn park_rotation(motions: &[Motion]) -> Result<Matrix3<f64>> {
    let mut m = Matrix3::zeros();
    for mo in motions {
        m += log_so3(&mo.b.rotation) * log_so3(&mo.a.rotation).transpose();
    }
    let svd = m.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(Error::Degenerate {
            what: "calibrate_hand_eye (Park)",
            reason: "the SVD of M failed".into(),
        });
    };
    let v = vt.transpose();
    let mut d = Matrix3::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Ok(v * d * u.transpose())
}

/// `(R_A − I) t_X = R_X t_B − t_A` in least squares, and the singular values of the
/// stacked `R_A − I`.
fn translation(motions: &[Motion], rx: &Matrix3<f64>) -> Result<(Vector3<f64>, [f64; 3])> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for m in motions {
        let c = m.a.rotation - Matrix3::identity();
        ata += c.transpose() * c;
        atb += c.transpose() * (rx * m.b.translation - m.a.translation);
    }
    let mut sv: Vec<f64> = SymmetricEigen::new(ata)
        .eigenvalues
        .iter()
        .map(|l| l.max(0.0).sqrt())
        .collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    let t = normal_solve(&ata, &atb).ok_or_else(|| Error::Degenerate {
        what: "calibrate_hand_eye",
        reason: format!(
            "the translation system is singular (singular values of the stacked R_A - I: {:.3e}, {:.3e}, {:.3e})",
            sv[0], sv[1], sv[2]
        ),
    })?;
    Ok((t, [sv[0], sv[1], sv[2]]))
}

/// The chordal mean of `ref_from_camera_i · X⁻¹ · base_from_hand_i⁻¹`.
fn mean_ref_from_base(base_from_hand: &[Pose], ref_from_camera: &[Pose], x: &Pose) -> Result<Pose> {
    let mut r = Matrix3::zeros();
    let mut t = Vector3::zeros();
    for (a, c) in base_from_hand.iter().zip(ref_from_camera) {
        let z = *c * x.inverse() * a.inverse();
        r += z.rotation;
        t += z.translation;
    }
    Ok(Pose::new(nearest_rotation(&r)?, t / base_from_hand.len() as f64))
}

/// RMS rotation (degrees) and translation residuals of `A X = X B` over the motions.
fn pair_residuals(motions: &[Motion], x: &Pose) -> (f64, f64) {
    let (mut rr, mut tt) = (0.0, 0.0);
    for m in motions {
        let (l, r) = (m.a * *x, *x * m.b);
        rr += rotation_angle(&(l.rotation.transpose() * r.rotation)).powi(2);
        tt += (l.translation - r.translation).norm_squared();
    }
    let n = motions.len().max(1) as f64;
    ((rr / n).sqrt().to_degrees(), (tt / n).sqrt())
}

/// The unknowns of the refinement.
#[derive(Debug, Clone, Copy)]
struct Unknowns {
    ref_from_base: Pose,
    hand_from_camera: Pose,
}

impl Unknowns {
    fn camera(&self, base_from_hand: &Pose) -> Pose {
        self.ref_from_base * *base_from_hand * self.hand_from_camera
    }

    /// `∂(δθ_c, T_c)/∂(δz, δt_Z, δx, δt_X)` for one view (see the module doc).
    fn camera_jacobian(&self, base_from_hand: &Pose, camera: &Pose) -> SMatrix<f64, 6, 12> {
        let m = self.ref_from_base.rotation * base_from_hand.rotation;
        let mut g = SMatrix::<f64, 6, 12>::zeros();
        let i3 = Matrix3::identity();
        g.fixed_view_mut::<3, 3>(0, 0).copy_from(&i3);
        g.fixed_view_mut::<3, 3>(0, 6).copy_from(&m);
        g.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-skew(&(camera.translation - self.ref_from_base.translation))));
        g.fixed_view_mut::<3, 3>(3, 3).copy_from(&i3);
        g.fixed_view_mut::<3, 3>(3, 9).copy_from(&m);
        g
    }

    fn apply(&self, d: &SVector<f64, 12>) -> Self {
        let v = |k: usize| Vector3::new(d[k], d[k + 1], d[k + 2]);
        Self {
            ref_from_base: Pose::new(
                exp_so3(&v(0)) * self.ref_from_base.rotation,
                self.ref_from_base.translation + v(3),
            ),
            hand_from_camera: Pose::new(
                exp_so3(&v(6)) * self.hand_from_camera.rotation,
                self.hand_from_camera.translation + v(9),
            ),
        }
    }
}

/// The inverse of the left Jacobian of SO(3): `∂ log(exp([δ]×) exp([φ]×)) / ∂δ` at δ = 0.
fn left_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t = phi.norm();
    let k = skew(phi);
    let c = if t < 1e-4 {
        1.0 / 12.0 + t * t / 720.0
    } else {
        1.0 / (t * t) - (1.0 + t.cos()) / (2.0 * t * t.sin())
    };
    Matrix3::identity() - 0.5 * k + c * k * k
}

/// The residual model of the refinement.
trait Residuals {
    /// ½ Σ‖r‖², `None` when not evaluable (a point behind the camera).
    fn cost(&self, x: &Unknowns) -> Option<f64>;
    /// JᵀJ, Jᵀr and the cost.
    fn linearise(&self, x: &Unknowns) -> Option<(SMatrix<f64, 12, 12>, SVector<f64, 12>, f64)>;
    /// Number of scalar residuals.
    fn count(&self) -> usize;
}

/// Pose residuals `(log(R_pred R_iᵀ), W (t_pred − t_i))` with `t = −Rᵀ T` the {R} origin
/// in the camera frame (see the module doc) and W a diagonal weight per camera axis.
struct PoseResiduals<'a> {
    base_from_hand: &'a [Pose],
    ref_from_camera: &'a [Pose],
    /// Weights of the rotation residual's camera-frame axes.
    rotation_weight: Vector3<f64>,
    weight: Vector3<f64>,
}

impl PoseResiduals<'_> {
    /// The camera pose, `φ = log(R_pred R_iᵀ)`, the weighted rotation residual
    /// `W_r R_iᵀ φ` (in the measured camera's axes) and the weighted translation residual.
    fn residual(&self, x: &Unknowns, k: usize) -> (Pose, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let c = x.camera(&self.base_from_hand[k]);
        let m = &self.ref_from_camera[k];
        let phi = log_so3(&(c.rotation * m.rotation.transpose()));
        let rr = (m.rotation.transpose() * phi).component_mul(&self.rotation_weight);
        let origin = |p: &Pose| -(p.rotation.transpose() * p.translation);
        let rt = (origin(&c) - origin(m)).component_mul(&self.weight);
        (c, phi, rr, rt)
    }
}

impl Residuals for PoseResiduals<'_> {
    fn cost(&self, x: &Unknowns) -> Option<f64> {
        Some(
            0.5 * (0..self.base_from_hand.len())
                .map(|k| {
                    let (_, _, rr, rt) = self.residual(x, k);
                    rr.norm_squared() + rt.norm_squared()
                })
                .sum::<f64>(),
        )
    }
    fn linearise(&self, x: &Unknowns) -> Option<(SMatrix<f64, 12, 12>, SVector<f64, 12>, f64)> {
        let mut a = SMatrix::<f64, 12, 12>::zeros();
        let mut g = SVector::<f64, 12>::zeros();
        let mut cost = 0.0;
        for k in 0..self.base_from_hand.len() {
            let (c, phi, rr, rt) = self.residual(x, k);
            let gk = x.camera_jacobian(&self.base_from_hand[k], &c);
            let mut j = SMatrix::<f64, 6, 12>::zeros();
            let wr = Matrix3::from_diagonal(&self.rotation_weight) * self.ref_from_camera[k].rotation.transpose();
            j.fixed_rows_mut::<3>(0)
                .copy_from(&(wr * left_jacobian_inverse(&phi) * gk.fixed_rows::<3>(0)));
            // t = −Rᵀ T: ∂t/∂δθ_c = −Rᵀ [T]×, ∂t/∂T = −Rᵀ.
            let rt_c = c.rotation.transpose();
            let dt = -(rt_c * skew(&c.translation)) * gk.fixed_rows::<3>(0) - rt_c * gk.fixed_rows::<3>(3);
            j.fixed_rows_mut::<3>(3)
                .copy_from(&(Matrix3::from_diagonal(&self.weight) * dt));
            let r = SVector::<f64, 6>::new(rr.x, rr.y, rr.z, rt.x, rt.y, rt.z);
            a += j.transpose() * j;
            g += j.transpose() * r;
            cost += r.norm_squared();
        }
        Some((a, g, 0.5 * cost))
    }
    fn count(&self) -> usize {
        6 * self.base_from_hand.len()
    }
}

/// Reprojection residuals through FK.
struct PixelResiduals<'a> {
    views: &'a [HandEyeView],
    sensor: Sensor,
    intrinsics: Intrinsics,
}

impl Residuals for PixelResiduals<'_> {
    fn cost(&self, x: &Unknowns) -> Option<f64> {
        let mut c = 0.0;
        for v in self.views {
            let cam = x.camera(&v.base_from_hand);
            for (p, m) in v.object_points.iter().zip(&v.pixels) {
                let pc = cam.inverse_transform_point(p);
                c += (crate::camera::project_in_camera(&self.sensor, &self.intrinsics, &pc)? - m).norm_squared();
            }
        }
        Some(0.5 * c)
    }
    fn linearise(&self, x: &Unknowns) -> Option<(SMatrix<f64, 12, 12>, SVector<f64, 12>, f64)> {
        let mut a = SMatrix::<f64, 12, 12>::zeros();
        let mut g = SVector::<f64, 12>::zeros();
        let mut cost = 0.0;
        for v in self.views {
            let cam = x.camera(&v.base_from_hand);
            let gk = x.camera_jacobian(&v.base_from_hand, &cam);
            for (p, m) in v.object_points.iter().zip(&v.pixels) {
                let (px, jc) = project_with_jacobian(&self.sensor, &self.intrinsics, &cam, p)?;
                let j = jc.fixed_columns::<6>(2) * gk;
                let r = px - m;
                a += j.transpose() * j;
                g += j.transpose() * r;
                cost += r.norm_squared();
            }
        }
        Some((a, g, 0.5 * cost))
    }
    fn count(&self) -> usize {
        self.views.iter().map(|v| 2 * v.pixels.len()).sum()
    }
}

/// The hand-eye residuals as the shared Levenberg-Marquardt problem
/// ([`crate::solve::refine::lm_minimise`]) over (δθ_b, δt_b, δθ_x, δt_x).
struct HandEyeLsq<'a>(&'a dyn Residuals);

impl crate::solve::refine::LeastSquares<12> for HandEyeLsq<'_> {
    type State = Unknowns;
    fn cost(&self, x: &Unknowns) -> Option<f64> {
        self.0.cost(x)
    }
    fn linearise(&self, x: &Unknowns) -> Option<(SMatrix<f64, 12, 12>, SVector<f64, 12>, f64)> {
        self.0.linearise(x)
    }
    fn apply(&self, x: &Unknowns, delta: &SVector<f64, 12>) -> Option<Unknowns> {
        Some(x.apply(delta))
    }
    fn magnitude(&self, x: &Unknowns) -> SVector<f64, 12> {
        SVector::from_fn(|k, _| match k {
            3..=5 => x.ref_from_base.translation[k - 3].abs() + 1.0,
            9..=11 => x.hand_from_camera.translation[k - 9].abs() + 1.0,
            _ => 1.0,
        })
    }
    fn zero_cost(&self) -> f64 {
        1e-30 * self.0.count() as f64
    }
}

/// Levenberg-Marquardt (Nielsen's damping update) on the 12 unknowns.
fn refine(model: &dyn Residuals, x0: Unknowns, opts: &LmOptions) -> Result<(Unknowns, LmReport)> {
    if model.linearise(&x0).is_none() {
        return Err(Error::Degenerate {
            what: "calibrate_hand_eye (refined)",
            reason: "the start puts a target point behind the camera".into(),
        });
    }
    let (x, run) = crate::solve::refine::lm_minimise(&HandEyeLsq(model), x0, opts)?;
    let (iterations, initial_cost, cost, stop) = (run.iterations, run.initial_cost, run.final_cost, run.stop);
    let report = LmReport {
        iterations,
        initial_cost,
        final_cost: cost,
        stop,
        start: StartKind::Given,
        starts_refined: 1,
    };
    if !stop.converged() {
        return Err(Error::NotConverged {
            what: "calibrate_hand_eye (refined)",
            reason: format!(
                "{} after {} iterations (cost {:.6e} -> {:.6e})",
                stop.name(),
                iterations,
                initial_cost,
                cost
            ),
        });
    }
    Ok((x, report))
}

/// [`calibrate_hand_eye_with`] with the default options.
///
/// # Errors
/// As [`calibrate_hand_eye_with`].
///
/// # Examples
/// ```
/// use basepose_core::{calibrate_hand_eye, examples, HandEyeMethod};
///
/// let chain = examples::ur5()?;
/// let hand_from_camera = examples::ur5_hand_from_camera()?;
/// let ref_from_base = basepose_core::pose_from_planar(0.5, 0.2, 0.3);
/// let configurations = [
///     [0.1, -1.2, 1.4, -0.3, 1.2, 0.2],
///     [0.5, -1.0, 1.1, -0.8, 1.5, -0.4],
///     [-0.3, -1.5, 1.6, 0.2, 0.9, 0.6],
///     [0.8, -0.8, 0.9, -1.0, 1.8, 1.0],
/// ];
/// let base_from_hand: Vec<_> = configurations.iter().map(|q| chain.base_from_tip(q)).collect::<Result<_, _>>()?;
/// let ref_from_camera: Vec<_> = base_from_hand.iter().map(|h| ref_from_base * *h * hand_from_camera).collect();
/// let found = calibrate_hand_eye(&base_from_hand, &ref_from_camera, HandEyeMethod::TsaiLenz)?;
/// assert!((found.hand_from_camera.translation - hand_from_camera.translation).norm() < 1e-9);
/// # Ok::<(), basepose_core::Error>(())
/// ```
pub fn calibrate_hand_eye(
    base_from_hand: &[Pose],
    ref_from_camera: &[Pose],
    method: HandEyeMethod,
) -> Result<HandEyeCalibration> {
    calibrate_hand_eye_with(base_from_hand, ref_from_camera, method, &HandEyeOptions::default())
}

/// Eye-in-hand calibration from equal-length lists of `base_from_hand` (FK) and
/// `ref_from_camera` (camera estimates) taken with the base still and the target fixed;
/// `Refined` minimises the pose residuals of every view (see the module doc).
///
/// # Errors
/// [`Error::LengthMismatch`] for lists of different lengths; [`Error::TooFewPoints`] for
/// fewer than 3 poses; [`Error::InRow`] naming the list and index of a non-finite or
/// non-rigid pose; [`Error::Degenerate`] for a degenerate motion set (rotations too small,
/// axes parallel) naming the views, or a singular translation system;
/// [`Error::NotConverged`] when the refinement does not converge.
pub fn calibrate_hand_eye_with(
    base_from_hand: &[Pose],
    ref_from_camera: &[Pose],
    method: HandEyeMethod,
    options: &HandEyeOptions,
) -> Result<HandEyeCalibration> {
    validate_options(options)?;
    let (used, skipped, spread) = motions(base_from_hand, ref_from_camera, options)?;
    let rx = match method {
        HandEyeMethod::TsaiLenz => tsai_rotation(&used)?,
        _ => park_rotation(&used)?,
    };
    let (tx, sv) = translation(&used, &rx)?;
    let mut x = Pose::new(rx, tx);
    let mut z = mean_ref_from_base(base_from_hand, ref_from_camera, &x)?;
    let mut report = None;
    if method == HandEyeMethod::Refined {
        let start = Unknowns {
            ref_from_base: z,
            hand_from_camera: x,
        };
        // Weights: each axis of the translation residual counted in units of its own RMS
        // at the start, relative to the rotation's (single-image poses are much less
        // certain along the line of sight); without residuals (exact data) any weight
        // works, so take the spread of the camera centres as the length scale.
        let unit = PoseResiduals {
            base_from_hand,
            ref_from_camera,
            rotation_weight: Vector3::repeat(1.0),
            weight: Vector3::repeat(1.0),
        };
        let mut rr = Vector3::<f64>::zeros();
        let mut tt = Vector3::<f64>::zeros();
        for k in 0..base_from_hand.len() {
            let (_, _, r, t) = unit.residual(&start, k);
            rr += r.component_mul(&r);
            tt += t.component_mul(&t);
        }
        let scale = rr.max().max(tt.max());
        let (rotation_weight, weight) = if scale > 1e-24 && rr.iter().chain(tt.iter()).all(|v| *v > 1e-12 * scale) {
            // One weight for the rotation (per-axis weights from a few views are too noisy
            // to help: measured worse), one per camera axis for the translation.
            (
                Vector3::repeat(1.0 / (rr.sum() / 3.0).sqrt()),
                tt.map(|v| 1.0 / v.sqrt()),
            )
        } else {
            let n = ref_from_camera.len() as f64;
            let c = ref_from_camera.iter().map(|p| p.translation).sum::<Vector3<f64>>() / n;
            let spread = (ref_from_camera
                .iter()
                .map(|p| (p.translation - c).norm_squared())
                .sum::<f64>()
                / n)
                .sqrt();
            (
                Vector3::repeat(1.0),
                Vector3::repeat(if spread > 0.0 { 1.0 / spread } else { 1.0 }),
            )
        };
        let model = PoseResiduals {
            base_from_hand,
            ref_from_camera,
            rotation_weight,
            weight,
        };
        let (u, rep) = refine(&model, start, &options.lm)?;
        x = u.hand_from_camera;
        z = u.ref_from_base;
        report = Some(rep);
    }
    let (rot_deg, trans) = pair_residuals(&used, &x);
    checked(HandEyeCalibration {
        hand_from_camera: x,
        ref_from_base: z,
        method,
        pairs_used: used.len(),
        pairs_skipped: skipped,
        rotation_residual_deg: rot_deg,
        translation_residual: trans,
        axis_spread_deg: spread,
        translation_singular_values: sv,
        rms_px: None,
        report,
    })
}

/// Hand-eye calibration at the pixel level: one Levenberg-Marquardt of
/// `hand_from_camera` and the fixed `ref_from_base` on all reprojection errors of the
/// target through FK (`ref_from_camera_i = ref_from_base · base_from_hand_i ·
/// hand_from_camera`), with known intrinsics. `start`: a hand_from_camera to start from,
/// or `None` for Park's closed form on per-view pose estimates (known intrinsics).
///
/// # Errors
/// [`Error::InRow`] (`argument = "views"`) for a view whose pose cannot be estimated
/// (too few points, mismatched lengths, NaN); the motion-set errors of
/// [`calibrate_hand_eye_with`]; [`Error::NotConverged`].
pub fn calibrate_hand_eye_refined(
    views: &[HandEyeView],
    sensor: &Sensor,
    intrinsics: &Intrinsics,
    start: Option<&Pose>,
    options: &HandEyeOptions,
) -> Result<HandEyeCalibration> {
    validate_options(options)?;
    let est = EstimateOptions {
        focal_mm: Some(intrinsics.focal_mm),
        scale: Some(intrinsics.scale),
        distortion: DistortionMode::Given(intrinsics.distortion),
        lm: options.lm,
        ..EstimateOptions::default()
    };
    let mut ref_from_camera = Vec::with_capacity(views.len());
    for (row, v) in views.iter().enumerate() {
        let e = estimate_camera(&v.object_points, &v.pixels, sensor, &est).map_err(|e| Error::InRow {
            argument: "views",
            row,
            error: Box::new(e),
        })?;
        ref_from_camera.push(e.ref_from_camera);
    }
    let base_from_hand: Vec<Pose> = views.iter().map(|v| v.base_from_hand).collect();
    let (used, skipped, spread) = motions(&base_from_hand, &ref_from_camera, options)?;
    let x0 = match start {
        Some(x) => {
            check_poses("start", std::slice::from_ref(x))?;
            *x
        }
        None => {
            let rx = park_rotation(&used)?;
            Pose::new(rx, translation(&used, &rx)?.0)
        }
    };
    let (_, sv) = translation(&used, &x0.rotation)?;
    let z0 = mean_ref_from_base(&base_from_hand, &ref_from_camera, &x0)?;
    let model = PixelResiduals {
        views,
        sensor: *sensor,
        intrinsics: *intrinsics,
    };
    let (u, report) = refine(
        &model,
        Unknowns {
            ref_from_base: z0,
            hand_from_camera: x0,
        },
        &options.lm,
    )?;
    let n_points: usize = views.iter().map(|v| v.pixels.len()).sum();
    let (rot_deg, trans) = pair_residuals(&used, &u.hand_from_camera);
    checked(HandEyeCalibration {
        hand_from_camera: u.hand_from_camera,
        ref_from_base: u.ref_from_base,
        method: HandEyeMethod::Refined,
        pairs_used: used.len(),
        pairs_skipped: skipped,
        rotation_residual_deg: rot_deg,
        translation_residual: trans,
        axis_spread_deg: spread,
        translation_singular_values: sv,
        rms_px: Some((2.0 * report.final_cost / n_points.max(1) as f64).sqrt()),
        report: Some(report),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::{ArmScene, Scene, SceneRng};

    struct Data {
        arm: ArmScene,
        joints: Vec<Vec<f64>>,
        scenes: Vec<Scene>,
        base_from_hand: Vec<Pose>,
    }

    fn data(count: usize, seed: u64, max_step: f64) -> Data {
        let arm = ArmScene::paper_150_youbot().unwrap();
        let mut rng = SceneRng::new(seed);
        let (joints, scenes): (Vec<_>, Vec<_>) = arm
            .views_around(&mut rng, count, max_step, 4.0)
            .unwrap()
            .into_iter()
            .unzip();
        let base_from_hand = joints.iter().map(|q| arm.chain.base_from_tip(q).unwrap()).collect();
        Data {
            arm,
            joints,
            scenes,
            base_from_hand,
        }
    }

    fn errors(x: &Pose, truth: &Pose) -> (f64, f64) {
        (
            rotation_angle(&(x.rotation * truth.rotation.transpose())),
            (x.translation - truth.translation).norm(),
        )
    }

    #[test]
    fn exact_poses_give_the_exact_hand_eye() {
        let d = data(6, 1, 0.2);
        let cams: Vec<Pose> = d.scenes.iter().map(|s| s.ref_from_camera).collect();
        for method in [
            HandEyeMethod::TsaiLenz,
            HandEyeMethod::ParkMartin,
            HandEyeMethod::Refined,
        ] {
            let c = calibrate_hand_eye(&d.base_from_hand, &cams, method).unwrap();
            let (r, t) = errors(&c.hand_from_camera, &d.arm.hand_from_camera);
            assert!(r < 1e-9 && t < 1e-9, "{method:?}: {r} {t}");
            let (r, t) = errors(&c.ref_from_base, &d.arm.ref_from_base);
            assert!(r < 1e-9 && t < 1e-9, "{method:?} base: {r} {t}");
            assert!(c.rotation_residual_deg < 1e-7 && c.translation_residual < 1e-9);
            assert_eq!(c.pairs_used + c.pairs_skipped, 15);
            assert!(c.axis_spread_deg > 2.0 && c.translation_singular_values[2] > 0.0);
        }
        let views: Vec<HandEyeView> = d
            .scenes
            .iter()
            .zip(&d.base_from_hand)
            .map(|(s, a)| HandEyeView {
                base_from_hand: *a,
                object_points: s.points.clone(),
                pixels: s.pixels.clone(),
            })
            .collect();
        let s = &d.scenes[0];
        let c = calibrate_hand_eye_refined(&views, &s.sensor, &s.intrinsics, None, &HandEyeOptions::default()).unwrap();
        let (r, t) = errors(&c.hand_from_camera, &d.arm.hand_from_camera);
        assert!(r < 1e-9 && t < 1e-9, "pixels: {r} {t}");
        assert!(c.rms_px.unwrap() < 1e-8);
    }

    /// The camera-pose Jacobian of the refinement against central differences.
    #[test]
    fn camera_jacobian_matches_central_differences() {
        let d = data(2, 2, 0.2);
        let u = Unknowns {
            ref_from_base: d.arm.ref_from_base,
            hand_from_camera: d.arm.hand_from_camera,
        };
        let a = d.base_from_hand[1];
        let c = u.camera(&a);
        let g = u.camera_jacobian(&a, &c);
        let h = 1e-6;
        for k in 0..12 {
            let mut e = SVector::<f64, 12>::zeros();
            e[k] = h;
            let (p, m) = (u.apply(&e).camera(&a), u.apply(&(-e)).camera(&a));
            let dr = log_so3(&(p.rotation * m.rotation.transpose())) / (2.0 * h);
            let dt = (p.translation - m.translation) / (2.0 * h);
            for r in 0..3 {
                assert!((dr[r] - g[(r, k)]).abs() < 1e-7, "rot {r} {k}");
                assert!((dt[r] - g[(3 + r, k)]).abs() < 1e-7, "trans {r} {k}");
            }
        }
        let phi = Vector3::new(0.3, -0.2, 0.5);
        let j = left_jacobian_inverse(&phi);
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            let num =
                (log_so3(&(exp_so3(&e) * exp_so3(&phi))) - log_so3(&(exp_so3(&(-e)) * exp_so3(&phi)))) / (2.0 * h);
            assert!((num - j.column(k)).norm() < 1e-7);
        }
    }

    #[test]
    fn degenerate_motion_sets_are_rejected() {
        let d = data(1, 3, 0.2);
        let q0 = d.joints[0].clone();
        // Only the wrist (joint 5) turns: one rotation axis.
        let one_axis: Vec<Vec<f64>> = [0.0, 0.3, -0.4, 0.6]
            .iter()
            .map(|dq| {
                let mut q = q0.clone();
                q[4] += dq;
                q
            })
            .collect();
        // Tiny motions: 0.2° on every joint.
        let tiny: Vec<Vec<f64>> = [0.0, 0.0035, -0.0035]
            .iter()
            .map(|dq| q0.iter().map(|q| q + dq).collect())
            .collect();
        for (set, needle) in [(one_axis, "same axis"), (tiny, "too small")] {
            let a: Vec<Pose> = set.iter().map(|q| d.arm.chain.base_from_tip(q).unwrap()).collect();
            let c: Vec<Pose> = set.iter().map(|q| d.arm.view_at(q).unwrap().ref_from_camera).collect();
            for method in [
                HandEyeMethod::TsaiLenz,
                HandEyeMethod::ParkMartin,
                HandEyeMethod::Refined,
            ] {
                let e = calibrate_hand_eye(&a, &c, method).unwrap_err();
                assert_eq!(e.kind(), crate::ErrorKind::Degenerate, "{e}");
                let m = e.to_string();
                assert!(m.contains(needle) && m.contains("views"), "{m}");
            }
        }
    }

    #[test]
    fn bad_inputs_are_named() {
        let d = data(4, 4, 0.2);
        let cams: Vec<Pose> = d.scenes.iter().map(|s| s.ref_from_camera).collect();
        let m = HandEyeMethod::TsaiLenz;
        assert!(matches!(
            calibrate_hand_eye(&d.base_from_hand, &cams[..3], m),
            Err(Error::LengthMismatch {
                left_len: 4,
                right_len: 3,
                ..
            })
        ));
        assert!(matches!(
            calibrate_hand_eye(&d.base_from_hand[..2], &cams[..2], m),
            Err(Error::TooFewPoints { need: 3, got: 2, .. })
        ));
        let mut bad = cams.clone();
        bad[2].translation.x = f64::NAN;
        let e = calibrate_hand_eye(&d.base_from_hand, &bad, m).unwrap_err();
        assert!(
            matches!(
                &e,
                Error::InRow {
                    argument: "ref_from_camera",
                    row: 2,
                    ..
                }
            ),
            "{e}"
        );
        let mut bad = d.base_from_hand.clone();
        bad[1].rotation *= 1.01;
        let e = calibrate_hand_eye(&bad, &cams, m).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("base_from_hand row 1: base_from_hand is not a rigid"),
            "{e}"
        );
        assert!(matches!(
            HandEyeMethod::parse("daniilidis"),
            Err(Error::UnknownChoice { .. })
        ));
        assert_eq!(HandEyeMethod::parse("Park").unwrap(), HandEyeMethod::ParkMartin);
    }

    /// With camera poses estimated from noisy pixels (known intrinsics), the refinements
    /// are no worse than the closed forms (RMS over trials).
    #[test]
    fn refinement_is_no_worse_than_the_closed_forms_with_noise() {
        let d = data(8, 5, 0.25);
        let s0 = &d.scenes[0];
        let est = EstimateOptions {
            focal_mm: Some(s0.intrinsics.focal_mm),
            scale: Some(s0.intrinsics.scale),
            ..EstimateOptions::default()
        };
        let mut rng = SceneRng::new(77);
        let trials = 100;
        let mut sums = [[0.0; 2]; 4];
        for _ in 0..trials {
            let mut views = Vec::new();
            let mut cams = Vec::new();
            for (s, a) in d.scenes.iter().zip(&d.base_from_hand) {
                let px = s.noisy_pixels_uniform(&mut rng, 0.25);
                cams.push(
                    estimate_camera(&s.points, &px, &s.sensor, &est)
                        .unwrap()
                        .ref_from_camera,
                );
                views.push(HandEyeView {
                    base_from_hand: *a,
                    object_points: s.points.clone(),
                    pixels: px,
                });
            }
            let mut results = Vec::new();
            for method in [
                HandEyeMethod::TsaiLenz,
                HandEyeMethod::ParkMartin,
                HandEyeMethod::Refined,
            ] {
                results.push(
                    calibrate_hand_eye(&d.base_from_hand, &cams, method)
                        .unwrap()
                        .hand_from_camera,
                );
            }
            results.push(
                calibrate_hand_eye_refined(&views, &s0.sensor, &s0.intrinsics, None, &HandEyeOptions::default())
                    .unwrap()
                    .hand_from_camera,
            );
            for (k, x) in results.iter().enumerate() {
                let (r, t) = errors(x, &d.arm.hand_from_camera);
                sums[k][0] += r * r;
                sums[k][1] += t * t;
            }
        }
        let rms: Vec<(f64, f64)> = sums
            .iter()
            .map(|s| {
                (
                    (s[0] / trials as f64).sqrt().to_degrees(),
                    (s[1] / trials as f64).sqrt() * 1000.0,
                )
            })
            .collect();
        eprintln!("hand-eye 0.25 px, 8 views, {trials} trials (rot deg, trans mm): tsai {:?} park {:?} refined {:?} pixels {:?}", rms[0], rms[1], rms[2], rms[3]);
        let closed = (rms[0].0.min(rms[1].0), rms[0].1.min(rms[1].1));
        for r in &rms[2..] {
            assert!(r.0 <= closed.0 * 1.02 && r.1 <= closed.1 * 1.02, "{rms:?}");
        }
    }
}
