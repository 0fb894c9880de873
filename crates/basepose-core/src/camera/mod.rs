//! The camera model of SPEC §2: a pixel grid ([`Sensor`]) and the intrinsics the paper
//! estimates ([`Intrinsics`]: effective focal length `f` in mm, horizontal scale factor `S`,
//! optional radial-tangential distortion as OpenCV defines it).
//!
//! Pixel convention (OpenCV's): the centre of the pixel in column `c`, row `r` is at
//! `(X_f, Y_f) = (c, r)`; the top-left pixel's centre is (0, 0), its outer corner is at
//! (−0.5, −0.5). Sensor-plane coordinates in mm are `X̄ = dx (X_f − Cx)`, `Ȳ = dy (Y_f − Cy)`.
//! Camera axes: +z along the optical axis, +x toward increasing column, +y toward
//! increasing row. Projection: `X̄ = S f x_c / z_c`, `Ȳ = f y_c / z_c`, equivalently
//! `K = [[S f/dx, 0, Cx], [0, f/dy, Cy], [0, 0, 1]]`.

use nalgebra::{Matrix2, Matrix3, SMatrix, Vector2, Vector3};

use crate::error::{check_finite, check_positive, Error, Result};
use crate::geometry::pose::Pose;

/// Smallest accepted pixel pitch in mm (1 pm): far below any sensor, far above the
/// subnormals that make f/dx overflow.
pub const MIN_PITCH_MM: f64 = 1e-9;
/// Largest accepted pixel pitch in mm (1 km).
pub const MAX_PITCH_MM: f64 = 1e6;

/// The pixel grid: size, pixel pitch and image centre.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Sensor {
    /// Width in pixels (columns).
    pub width: u32,
    /// Height in pixels (rows).
    pub height: u32,
    /// Horizontal pixel pitch in mm per pixel.
    pub dx: f64,
    /// Vertical pixel pitch in mm per pixel.
    pub dy: f64,
    /// Image centre column `Cx` in pixels.
    pub cx: f64,
    /// Image centre row `Cy` in pixels.
    pub cy: f64,
}

impl Sensor {
    /// A sensor whose image centre is the grid centre ((width−1)/2, (height−1)/2).
    ///
    /// Fails when a size is zero or a pitch is not finite and positive.
    pub fn new(width: u32, height: u32, dx: f64, dy: f64) -> Result<Self> {
        Self::with_centre(
            width,
            height,
            dx,
            dy,
            (f64::from(width) - 1.0) / 2.0,
            (f64::from(height) - 1.0) / 2.0,
        )
    }

    /// A sensor with an explicit image centre (in pixels). The pitches must lie in
    /// [`MIN_PITCH_MM`, `MAX_PITCH_MM`].
    pub fn with_centre(width: u32, height: u32, dx: f64, dy: f64, cx: f64, cy: f64) -> Result<Self> {
        if width == 0 {
            return Err(Error::InvalidValue {
                argument: "width",
                value: 0.0,
                reason: "must be > 0",
            });
        }
        if height == 0 {
            return Err(Error::InvalidValue {
                argument: "height",
                value: 0.0,
                reason: "must be > 0",
            });
        }
        check_positive("dx", dx)?;
        check_positive("dy", dy)?;
        // f/dx must stay far from overflow (a subnormal pitch made it infinite).
        for (argument, value) in [("dx", dx), ("dy", dy)] {
            if !(MIN_PITCH_MM..=MAX_PITCH_MM).contains(&value) {
                return Err(Error::InvalidValue {
                    argument,
                    value,
                    reason: "pixel pitch must be in [1e-9, 1e6] mm",
                });
            }
        }
        if !cx.is_finite() {
            return Err(Error::InvalidValue {
                argument: "cx",
                value: cx,
                reason: "must be finite",
            });
        }
        if !cy.is_finite() {
            return Err(Error::InvalidValue {
                argument: "cy",
                value: cy,
                reason: "must be finite",
            });
        }
        Ok(Self {
            width,
            height,
            dx,
            dy,
            cx,
            cy,
        })
    }

    /// The paper's camera: 768 × 494 pixels, dx = 0.0085 mm, dy = 0.0098 mm, centre (384, 247).
    pub fn paper() -> Self {
        Self {
            width: 768,
            height: 494,
            dx: 0.0085,
            dy: 0.0098,
            cx: 384.0,
            cy: 247.0,
        }
    }

    /// Pixel `(X_f, Y_f)` to sensor-plane mm `(X̄, Ȳ)`.
    #[inline]
    pub fn pixel_to_mm(&self, pixel: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.dx * (pixel.x - self.cx), self.dy * (pixel.y - self.cy))
    }

    /// Sensor-plane mm `(X̄, Ȳ)` to pixel `(X_f, Y_f)`.
    #[inline]
    pub fn mm_to_pixel(&self, mm: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(mm.x / self.dx + self.cx, mm.y / self.dy + self.cy)
    }

    /// Whether a pixel position lies inside the grid (pixel centres 0..width−1 widened by
    /// half a pixel to the outer edge).
    pub fn contains(&self, pixel: &Vector2<f64>) -> bool {
        pixel.x >= -0.5
            && pixel.y >= -0.5
            && pixel.x <= f64::from(self.width) - 0.5
            && pixel.y <= f64::from(self.height) - 0.5
    }
}

/// Radial-tangential lens distortion in OpenCV's definition, applied to normalised camera
/// coordinates `(x, y) = (x_c/z_c, y_c/z_c)`:
/// `x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2x²)`,
/// `y_d = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2y²) + 2 p2 x y`.
///
/// As in OpenCV the model acts before `K`: `x = x_c / z_c`, `y = y_c / z_c`, then
/// `u = fx x_d + Cx`, `v = fy y_d + Cy` (so `S` is applied after the distortion).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Distortion {
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// Tangential coefficient p1.
    pub p1: f64,
    /// Tangential coefficient p2.
    pub p2: f64,
    /// Radial coefficient of r⁶.
    pub k3: f64,
}

impl Distortion {
    /// From OpenCV's coefficient order `[k1, k2, p1, p2, k3]` (fewer entries allowed:
    /// missing ones are zero; more than five is an error).
    pub fn from_opencv(coeffs: &[f64]) -> Result<Self> {
        if coeffs.len() > 5 {
            return Err(Error::BadShape {
                argument: "distortion".into(),
                expected: "at most 5 coefficients (k1, k2, p1, p2, k3)".into(),
                got: format!("{} coefficients", coeffs.len()),
            });
        }
        check_finite("distortion", coeffs.iter())?;
        let g = |i: usize| coeffs.get(i).copied().unwrap_or(0.0);
        Ok(Self {
            k1: g(0),
            k2: g(1),
            p1: g(2),
            p2: g(3),
            k3: g(4),
        })
    }

    /// OpenCV's coefficient order `[k1, k2, p1, p2, k3]`.
    pub fn to_opencv(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Whether all coefficients are zero.
    pub fn is_zero(&self) -> bool {
        self.to_opencv().iter().all(|c| *c == 0.0)
    }

    /// Distorts a normalised point.
    #[inline]
    pub fn distort(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        Vector2::new(
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// Distorts a normalised point and returns the 2×2 Jacobian `∂(x_d, y_d)/∂(x, y)`.
    pub fn distort_with_jacobian(&self, p: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d radial / d r2
        let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * dr + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
            2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
            radial + 2.0 * y * y * dr + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// `∂(x_d, y_d)/∂(k1, k2, p1, p2, k3)` at a normalised point, one pair per coefficient.
    #[inline]
    pub fn coefficient_jacobian(n: &Vector2<f64>) -> [(f64, f64); 5] {
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let (r4, xy2) = (r2 * r2, 2.0 * x * y);
        [
            (x * r2, y * r2),
            (x * r4, y * r4),
            (xy2, r2 + 2.0 * y * y),
            (r2 + 2.0 * x * x, xy2),
            (x * r4 * r2, y * r4 * r2),
        ]
    }

    /// Inverts [`Distortion::distort`] by Gauss-Newton (converges in a few steps for the
    /// distortion of real lenses); fails when it does not converge to `1e-12`.
    pub fn undistort(&self, pd: &Vector2<f64>) -> Result<Vector2<f64>> {
        if self.is_zero() {
            return Ok(*pd);
        }
        let mut p = *pd;
        for _ in 0..50 {
            let (d, j) = self.distort_with_jacobian(&p);
            let r = d - pd;
            if r.norm() < 1e-14 * (1.0 + pd.norm()) {
                return Ok(p);
            }
            let Some(ji) = j.try_inverse() else { break };
            p -= ji * r;
            if !p.iter().all(|v| v.is_finite()) {
                break;
            }
        }
        let r = (self.distort(&p) - pd).norm();
        if r < 1e-10 * (1.0 + pd.norm()) {
            return Ok(p);
        }
        Err(Error::NotConverged {
            what: "undistortion",
            reason: format!(
                "normalised point ({:.6}, {:.6}) left a residual {r:.3e}; the distortion model is not invertible there",
                pd.x, pd.y
            ),
        })
    }
}

/// The intrinsics the paper estimates: `f` (mm), `S` and optional distortion.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Intrinsics {
    /// Effective focal length in mm.
    pub focal_mm: f64,
    /// Horizontal scale factor S (1 for square sampling).
    pub scale: f64,
    /// Lens distortion (zero by default, as in the paper).
    pub distortion: Distortion,
}

impl Intrinsics {
    /// Intrinsics without distortion; fails unless `focal_mm` and `scale` are finite and > 0.
    pub fn new(focal_mm: f64, scale: f64) -> Result<Self> {
        check_positive("focal_mm", focal_mm)?;
        check_positive("scale", scale)?;
        Ok(Self {
            focal_mm,
            scale,
            distortion: Distortion::default(),
        })
    }

    /// The same intrinsics with a distortion model.
    pub fn with_distortion(mut self, distortion: Distortion) -> Self {
        self.distortion = distortion;
        self
    }

    /// Horizontal focal length in pixels, `S f / dx`.
    #[inline]
    pub fn fx(&self, sensor: &Sensor) -> f64 {
        self.scale * self.focal_mm / sensor.dx
    }

    /// Vertical focal length in pixels, `f / dy`.
    #[inline]
    pub fn fy(&self, sensor: &Sensor) -> f64 {
        self.focal_mm / sensor.dy
    }

    /// The pinhole matrix `K = [[S f/dx, 0, Cx], [0, f/dy, Cy], [0, 0, 1]]`.
    pub fn k_matrix(&self, sensor: &Sensor) -> Matrix3<f64> {
        Matrix3::new(
            self.fx(sensor),
            0.0,
            sensor.cx,
            0.0,
            self.fy(sensor),
            sensor.cy,
            0.0,
            0.0,
            1.0,
        )
    }

    /// Intrinsics from an OpenCV-style `K` and the pixel pitch of `sensor`: `f = K₁₁ dy`,
    /// `S = K₀₀ dx / f`. Returns the sensor with its centre replaced by `K`'s principal
    /// point. Fails on skew, a bad last row, or non-positive focal lengths.
    pub fn from_k(k: &Matrix3<f64>, sensor: &Sensor) -> Result<(Self, Sensor)> {
        check_finite("K", k.iter())?;
        let tol = 1e-9 * k[(0, 0)].abs().max(1.0);
        if k[(0, 1)].abs() > tol || k[(1, 0)].abs() > tol {
            return Err(Error::InvalidValue {
                argument: "K[0][1]",
                value: k[(0, 1)],
                reason: "skew is not part of the model; K must be [[fx,0,cx],[0,fy,cy],[0,0,1]]",
            });
        }
        let last = [k[(2, 0)], k[(2, 1)], k[(2, 2)] - 1.0];
        if last.iter().any(|v| v.abs() > 1e-12) {
            return Err(Error::InvalidValue {
                argument: "K[2]",
                value: k[(2, 2)],
                reason: "the last row of K must be (0, 0, 1)",
            });
        }
        check_positive("K[0][0] (fx)", k[(0, 0)])?;
        check_positive("K[1][1] (fy)", k[(1, 1)])?;
        let focal_mm = k[(1, 1)] * sensor.dy;
        let scale = k[(0, 0)] * sensor.dx / focal_mm;
        let s = Sensor::with_centre(sensor.width, sensor.height, sensor.dx, sensor.dy, k[(0, 2)], k[(1, 2)])?;
        Ok((Self::new(focal_mm, scale)?, s))
    }
}

/// Projects a point given in camera coordinates to pixels; `None` when `z_c ≤ 0`.
#[inline]
pub fn project_in_camera(sensor: &Sensor, intr: &Intrinsics, point_in_camera: &Vector3<f64>) -> Option<Vector2<f64>> {
    let z = point_in_camera.z;
    if z <= 0.0 || !z.is_finite() {
        return None;
    }
    let n = Vector2::new(point_in_camera.x / z, point_in_camera.y / z);
    let d = intr.distortion.distort(&n);
    Some(Vector2::new(
        intr.fx(sensor) * d.x + sensor.cx,
        intr.fy(sensor) * d.y + sensor.cy,
    ))
}

/// Projects points given in the reference frame through `ref_from_camera` to pixels.
///
/// Fails with [`Error::BehindCamera`] naming the first point with `z_c ≤ 0`.
pub fn project_points(
    sensor: &Sensor,
    intr: &Intrinsics,
    ref_from_camera: &Pose,
    points_in_ref: &[Vector3<f64>],
) -> Result<Vec<Vector2<f64>>> {
    points_in_ref
        .iter()
        .enumerate()
        .map(|(index, p)| {
            let pc = ref_from_camera.inverse_transform_point(p);
            project_in_camera(sensor, intr, &pc).ok_or(Error::BehindCamera { index, depth: pc.z })
        })
        .collect()
}

/// Back-projects a pixel to the unit ray (in camera coordinates) through it, undoing the
/// distortion first.
pub fn backproject(sensor: &Sensor, intr: &Intrinsics, pixel: &Vector2<f64>) -> Result<Vector3<f64>> {
    check_finite("pixel", pixel.iter())?;
    let nd = Vector2::new(
        (pixel.x - sensor.cx) / intr.fx(sensor),
        (pixel.y - sensor.cy) / intr.fy(sensor),
    );
    let n = intr.distortion.undistort(&nd)?;
    Ok(Vector3::new(n.x, n.y, 1.0).normalize())
}

/// Undistorts pixels: the pixels an ideal (distortion-free) camera with the same `f`, `S`
/// and centre would have measured.
pub fn undistort_pixels(sensor: &Sensor, intr: &Intrinsics, pixels: &[Vector2<f64>]) -> Result<Vec<Vector2<f64>>> {
    if intr.distortion.is_zero() {
        return Ok(pixels.to_vec());
    }
    let (fx, fy) = (intr.fx(sensor), intr.fy(sensor));
    pixels
        .iter()
        .map(|p| {
            let nd = Vector2::new((p.x - sensor.cx) / fx, (p.y - sensor.cy) / fy);
            let n = intr.distortion.undistort(&nd)?;
            Ok(Vector2::new(fx * n.x + sensor.cx, fy * n.y + sensor.cy))
        })
        .collect()
}

/// The 2×8 Jacobian of one projected pixel with respect to the parameters
/// `(f, S, δθx, δθy, δθz, Tx, Ty, Tz)` of `ref_from_camera = (exp([δθ]×) R, T)`,
/// with the distortion held fixed. Returns `None` when the point is behind the camera.
///
/// Derivation: `p_c = Rᵀ(P − T)`; a left increment gives `∂p_c/∂δθ = Rᵀ [P − T]×` and
/// `∂p_c/∂T = −Rᵀ`; `u = Cx + (S f/dx) x_d`, `v = Cy + (f/dy) y_d`.
pub fn project_with_jacobian(
    sensor: &Sensor,
    intr: &Intrinsics,
    ref_from_camera: &Pose,
    point_in_ref: &Vector3<f64>,
) -> Option<(Vector2<f64>, SMatrix<f64, 2, 8>)> {
    project_with_full_jacobian(sensor, intr, ref_from_camera, point_in_ref)
        .map(|(px, j)| (px, j.fixed_columns::<8>(0).into_owned()))
}

/// Number of parameters of the full camera model: f, S, δθ (3), T (3), k1, k2, p1, p2, k3.
pub const FULL_PARAMETERS: usize = 13;

/// The 2×13 Jacobian of one projected pixel with respect to
/// `(f, S, δθx, δθy, δθz, Tx, Ty, Tz, k1, k2, p1, p2, k3)`: the columns of
/// [`project_with_jacobian`] followed by the distortion coefficients in OpenCV's order.
/// Returns `None` when the point is behind the camera.
///
/// Distortion columns, with `(x, y)` the normalised point and `r² = x² + y²`:
/// `∂(x_d, y_d)/∂k1 = r²(x, y)`, `/∂k2 = r⁴(x, y)`, `/∂k3 = r⁶(x, y)`,
/// `/∂p1 = (2xy, r² + 2y²)`, `/∂p2 = (r² + 2x², 2xy)`; pixels scale them by (fx, fy).
pub fn project_with_full_jacobian(
    sensor: &Sensor,
    intr: &Intrinsics,
    ref_from_camera: &Pose,
    point_in_ref: &Vector3<f64>,
) -> Option<(Vector2<f64>, SMatrix<f64, 2, FULL_PARAMETERS>)> {
    let rt = ref_from_camera.rotation.transpose();
    let d = point_in_ref - ref_from_camera.translation;
    let pc = rt * d;
    if pc.z <= 0.0 || !pc.z.is_finite() {
        return None;
    }
    let iz = 1.0 / pc.z;
    let n = Vector2::new(pc.x * iz, pc.y * iz);
    let (nd, jd) = intr.distortion.distort_with_jacobian(&n);
    let (fx, fy) = (intr.fx(sensor), intr.fy(sensor));
    let pixel = Vector2::new(fx * nd.x + sensor.cx, fy * nd.y + sensor.cy);
    // ∂n/∂p_c
    let dn_dpc = SMatrix::<f64, 2, 3>::new(iz, 0.0, -n.x * iz, 0.0, iz, -n.y * iz);
    let fdiag = Matrix2::new(fx, 0.0, 0.0, fy);
    let dpix_dpc = fdiag * jd * dn_dpc;
    let dpc_dtheta = rt * crate::geometry::rotation::skew(&d);
    let mut j = SMatrix::<f64, 2, FULL_PARAMETERS>::zeros();
    // ∂u/∂f = S x_d / dx, ∂v/∂f = y_d / dy; ∂u/∂S = f x_d / dx.
    j[(0, 0)] = intr.scale * nd.x / sensor.dx;
    j[(1, 0)] = nd.y / sensor.dy;
    j[(0, 1)] = intr.focal_mm * nd.x / sensor.dx;
    j.fixed_view_mut::<2, 3>(0, 2).copy_from(&(dpix_dpc * dpc_dtheta));
    j.fixed_view_mut::<2, 3>(0, 5).copy_from(&(-dpix_dpc * rt));
    for (k, (a, b)) in Distortion::coefficient_jacobian(&n).into_iter().enumerate() {
        j[(0, 8 + k)] = fx * a;
        j[(1, 8 + k)] = fy * b;
    }
    Some((pixel, j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rotation::rot_x;
    use approx::assert_relative_eq;

    fn paper_pose() -> Pose {
        Pose::new(rot_x(-150f64.to_radians()), Vector3::new(0.0, -18.0, 33.6))
    }

    #[test]
    fn k_round_trip() {
        let s = Sensor::paper();
        let i = Intrinsics::new(17.5, 0.997).unwrap();
        let k = i.k_matrix(&s);
        assert_relative_eq!(k[(0, 0)], 0.997 * 17.5 / 0.0085, epsilon = 1e-12);
        let (j, s2) = Intrinsics::from_k(&k, &s).unwrap();
        assert_relative_eq!(j.focal_mm, 17.5, epsilon = 1e-12);
        assert_relative_eq!(j.scale, 0.997, epsilon = 1e-12);
        assert_eq!(s2, s);
        let mut skew = k;
        skew[(0, 1)] = 1.0;
        assert!(Intrinsics::from_k(&skew, &s).is_err());
    }

    #[test]
    fn default_centre_is_grid_centre() {
        let s = Sensor::new(768, 494, 0.0085, 0.0098).unwrap();
        assert_eq!((s.cx, s.cy), (383.5, 246.5));
        assert!(Sensor::new(0, 10, 1.0, 1.0).is_err());
        assert!(matches!(
            Sensor::new(10, 10, 0.0, 1.0),
            Err(Error::InvalidValue { argument: "dx", .. })
        ));
        assert!(matches!(
            Sensor::new(10, 10, 1.0, -1.0),
            Err(Error::InvalidValue { argument: "dy", .. })
        ));
        assert!(Sensor::new(10, 10, f64::NAN, 1.0).is_err());
    }

    #[test]
    fn projection_matches_sensor_form() {
        // X̄ = S f x/z must equal dx (X_f − Cx).
        let s = Sensor::paper();
        let i = Intrinsics::new(17.5, 1.02).unwrap();
        let pose = paper_pose();
        let p = Vector3::new(-4.0, 3.0, 0.42);
        let px = project_points(&s, &i, &pose, &[p]).unwrap()[0];
        let pc = pose.inverse_transform_point(&p);
        let mm = s.pixel_to_mm(&px);
        assert_relative_eq!(mm.x, 1.02 * 17.5 * pc.x / pc.z, epsilon = 1e-12);
        assert_relative_eq!(mm.y, 17.5 * pc.y / pc.z, epsilon = 1e-12);
        assert_relative_eq!(s.mm_to_pixel(&mm), px, epsilon = 1e-12);
        // Behind the camera is an error naming the point.
        let behind = Vector3::new(0.0, -18.0 - 10.0 * 0.5, 33.6 + 10.0 * 0.866);
        assert!(matches!(
            project_points(&s, &i, &pose, &[p, behind]),
            Err(Error::BehindCamera { index: 1, .. })
        ));
    }

    #[test]
    fn backprojection_inverts_projection_with_distortion() {
        let s = Sensor::paper();
        let i = Intrinsics::new(17.5, 1.0)
            .unwrap()
            .with_distortion(Distortion::from_opencv(&[-0.2, 0.05, 1e-3, -2e-3, 0.01]).unwrap());
        let pc = Vector3::new(0.5, -0.3, 4.0);
        let px = project_in_camera(&s, &i, &pc).unwrap();
        let ray = backproject(&s, &i, &px).unwrap();
        assert_relative_eq!(ray, pc.normalize(), epsilon = 1e-12);
        let und = undistort_pixels(&s, &i, &[px]).unwrap()[0];
        let ideal = project_in_camera(&s, &Intrinsics::new(17.5, 1.0).unwrap(), &pc).unwrap();
        assert_relative_eq!(und, ideal, epsilon = 1e-9);
        assert!(Distortion::from_opencv(&[0.0; 6]).is_err());
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let s = Sensor::paper();
        let i = Intrinsics::new(17.5, 0.98)
            .unwrap()
            .with_distortion(Distortion::from_opencv(&[-0.1, 0.02, 1e-3, -1e-3, 0.0]).unwrap());
        let pose = paper_pose();
        let p = Vector3::new(3.0, -3.0, 0.4);
        let (px, j) = project_with_jacobian(&s, &i, &pose, &p).unwrap();
        let proj = |params: &[f64; 8]| {
            let ii = Intrinsics {
                focal_mm: params[0],
                scale: params[1],
                distortion: i.distortion,
            };
            let pp = Pose::new(
                crate::geometry::rotation::exp_so3(&Vector3::new(params[2], params[3], params[4])) * pose.rotation,
                Vector3::new(params[5], params[6], params[7]),
            );
            project_points(&s, &ii, &pp, &[p]).unwrap()[0]
        };
        let x0 = [17.5, 0.98, 0.0, 0.0, 0.0, 0.0, -18.0, 33.6];
        assert_relative_eq!(proj(&x0), px, epsilon = 1e-9);
        for k in 0..8 {
            let h = 1e-6;
            let (mut a, mut b) = (x0, x0);
            a[k] += h;
            b[k] -= h;
            let num = (proj(&a) - proj(&b)) / (2.0 * h);
            for r in 0..2 {
                assert!(
                    (num[r] - j[(r, k)]).abs() < 1e-5 * (1.0 + j[(r, k)].abs()),
                    "param {k} row {r}: {} vs {}",
                    num[r],
                    j[(r, k)]
                );
            }
        }
    }

    #[test]
    fn full_jacobian_distortion_columns_match_central_differences() {
        let s = Sensor::paper();
        let d0 = [-0.1, 0.02, 1e-3, -1e-3, 0.005];
        let i = Intrinsics::new(17.5, 0.98)
            .unwrap()
            .with_distortion(Distortion::from_opencv(&d0).unwrap());
        let pose = paper_pose();
        for p in [Vector3::new(3.0, -3.0, 0.4), Vector3::new(-5.0, -2.0, 0.32)] {
            let (px, j) = project_with_full_jacobian(&s, &i, &pose, &p).unwrap();
            let (px8, j8) = project_with_jacobian(&s, &i, &pose, &p).unwrap();
            assert_eq!(px, px8);
            assert_eq!(j.fixed_columns::<8>(0).into_owned(), j8);
            for k in 0..5 {
                let h = 1e-7;
                let (mut a, mut b) = (d0, d0);
                a[k] += h;
                b[k] -= h;
                let pa = project_points(
                    &s,
                    &i.with_distortion(Distortion::from_opencv(&a).unwrap()),
                    &pose,
                    &[p],
                )
                .unwrap()[0];
                let pb = project_points(
                    &s,
                    &i.with_distortion(Distortion::from_opencv(&b).unwrap()),
                    &pose,
                    &[p],
                )
                .unwrap()[0];
                let num = (pa - pb) / (2.0 * h);
                for r in 0..2 {
                    assert!(
                        (num[r] - j[(r, 8 + k)]).abs() < 1e-5 * (1.0 + j[(r, 8 + k)].abs()),
                        "coefficient {k} row {r}: {} vs {}",
                        num[r],
                        j[(r, 8 + k)]
                    );
                }
            }
        }
    }
}
