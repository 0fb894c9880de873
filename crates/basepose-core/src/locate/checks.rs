//! The health checks of a located base: the residual against σ, the out-of-plane offset and
//! tilt against the floor model, the size of the covariance. A failed check does not hide
//! the pose: it marks it [`LocationStatus::Suspect`] with a [`HealthWarning`] that names
//! the figure and its limit (`docs/method.md §17`).

use std::fmt;

use crate::robot::base::OutOfPlane;
use crate::solve::lines::CameraEstimate;

/// The thresholds of the health checks run by [`Locator::locate`](super::Locator::locate)
/// and [`Locator::locate_pixels`](super::Locator::locate_pixels). Lengths are in the
/// locator's length unit (metres for a URDF arm, as the defaults assume); an infinite
/// limit turns its check off.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct HealthChecks {
    /// Largest reprojection RMS (px, Euclidean over the points) whatever σ.
    pub max_rms_px: f64,
    /// Largest ratio of the reprojection RMS to the given pixel σ (checked only when the
    /// locator has a σ; the RMS of a correct fit is about σ).
    pub max_rms_over_sigma: f64,
    /// Largest |dz| of the base origin from the floor height (length unit).
    pub max_offset: f64,
    /// Largest tilt of the base z axis from the floor normal (radians).
    pub max_tilt: f64,
    /// Largest standard deviation of the planar x or y (length unit).
    pub max_position_std: f64,
    /// Largest standard deviation of the yaw (radians).
    pub max_yaw_std: f64,
}

impl Default for HealthChecks {
    /// RMS 1 px and 5 σ, offset 0.02, tilt 2°, position std 0.05, yaw std 5°
    /// (`docs/config.md`, `[checks]`).
    fn default() -> Self {
        Self {
            max_rms_px: 1.0,
            max_rms_over_sigma: 5.0,
            max_offset: 0.02,
            max_tilt: 2f64.to_radians(),
            max_position_std: 0.05,
            max_yaw_std: 5f64.to_radians(),
        }
    }
}

impl HealthChecks {
    /// Every check off (all limits infinite).
    pub fn off() -> Self {
        Self {
            max_rms_px: f64::INFINITY,
            max_rms_over_sigma: f64::INFINITY,
            max_offset: f64::INFINITY,
            max_tilt: f64::INFINITY,
            max_position_std: f64::INFINITY,
            max_yaw_std: f64::INFINITY,
        }
    }

    /// The warnings of a located base: its camera estimate, the σ the locator was given
    /// (`None`: estimated from the residual, so only the absolute RMS limit applies), its
    /// out-of-plane residual and its planar standard deviations (x, y, yaw). Empty when
    /// every check passes. A NaN limit fails its check (a limit must be a number).
    pub fn evaluate(
        &self,
        camera: &CameraEstimate,
        sigma_px: Option<f64>,
        out_of_plane: &OutOfPlane,
        planar_std: (f64, f64, f64),
    ) -> Vec<HealthWarning> {
        let mut warnings = Vec::new();
        // `!(v <= limit)` rather than `v > limit`: a NaN figure or limit fails the check.
        let exceeds = |value: f64, limit: f64| !(value <= limit);
        let rms_px = camera.rms_px;
        if exceeds(rms_px, self.max_rms_px) {
            warnings.push(HealthWarning::Residual {
                rms_px,
                limit_px: self.max_rms_px,
            });
        }
        if let Some(sigma_px) = sigma_px {
            if exceeds(rms_px, self.max_rms_over_sigma * sigma_px) {
                warnings.push(HealthWarning::ResidualOverSigma {
                    rms_px,
                    sigma_px,
                    limit_ratio: self.max_rms_over_sigma,
                });
            }
        }
        if exceeds(out_of_plane.dz.abs(), self.max_offset) {
            warnings.push(HealthWarning::Offset {
                dz: out_of_plane.dz,
                limit: self.max_offset,
            });
        }
        if exceeds(out_of_plane.tilt, self.max_tilt) {
            warnings.push(HealthWarning::Tilt {
                tilt: out_of_plane.tilt,
                limit: self.max_tilt,
            });
        }
        let position_std = planar_std.0.max(planar_std.1);
        if exceeds(position_std, self.max_position_std) {
            warnings.push(HealthWarning::PositionStd {
                std: position_std,
                limit: self.max_position_std,
            });
        }
        if exceeds(planar_std.2, self.max_yaw_std) {
            warnings.push(HealthWarning::YawStd {
                std: planar_std.2,
                limit: self.max_yaw_std,
            });
        }
        if camera.unobservable {
            warnings.push(HealthWarning::Unobservable);
        }
        warnings
    }
}

/// Whether a located base passed its health checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum LocationStatus {
    /// Every check passed.
    #[default]
    Ok,
    /// At least one check failed: the pose is reported, with its warnings, but is not to be
    /// trusted without a look.
    Suspect,
}

impl LocationStatus {
    /// `"ok"` or `"suspect"`, as the CLI, the JSON and Python print it.
    pub fn name(&self) -> &'static str {
        match self {
            LocationStatus::Ok => "ok",
            LocationStatus::Suspect => "suspect",
        }
    }

    /// [`LocationStatus::Suspect`] when there are warnings.
    pub fn of(warnings: &[HealthWarning]) -> Self {
        if warnings.is_empty() {
            LocationStatus::Ok
        } else {
            LocationStatus::Suspect
        }
    }
}

impl fmt::Display for LocationStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A failed health check, with the figure and the limit it exceeded (lengths in the
/// locator's unit, angles in radians; the text prints angles in degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum HealthWarning {
    /// The reprojection RMS exceeds the absolute limit.
    Residual {
        /// Reprojection RMS (px).
        rms_px: f64,
        /// [`HealthChecks::max_rms_px`].
        limit_px: f64,
    },
    /// The reprojection RMS exceeds the limit relative to the given σ.
    ResidualOverSigma {
        /// Reprojection RMS (px).
        rms_px: f64,
        /// The locator's pixel σ (px).
        sigma_px: f64,
        /// [`HealthChecks::max_rms_over_sigma`].
        limit_ratio: f64,
    },
    /// The base origin is off the floor.
    Offset {
        /// Height above the floor height (length unit).
        dz: f64,
        /// [`HealthChecks::max_offset`].
        limit: f64,
    },
    /// The base is not level.
    Tilt {
        /// Tilt (radians).
        tilt: f64,
        /// [`HealthChecks::max_tilt`].
        limit: f64,
    },
    /// The planar position is poorly determined.
    PositionStd {
        /// The larger of std(x), std(y) (length unit).
        std: f64,
        /// [`HealthChecks::max_position_std`].
        limit: f64,
    },
    /// The yaw is poorly determined.
    YawStd {
        /// std(yaw) (radians).
        std: f64,
        /// [`HealthChecks::max_yaw_std`].
        limit: f64,
    },
    /// Some direction of the camera estimate is not determined by the view.
    Unobservable,
}

impl HealthWarning {
    /// A stable key of the check: `residual`, `residual_over_sigma`, `offset`, `tilt`,
    /// `position_std`, `yaw_std`, `unobservable`.
    pub fn check(&self) -> &'static str {
        match self {
            HealthWarning::Residual { .. } => "residual",
            HealthWarning::ResidualOverSigma { .. } => "residual_over_sigma",
            HealthWarning::Offset { .. } => "offset",
            HealthWarning::Tilt { .. } => "tilt",
            HealthWarning::PositionStd { .. } => "position_std",
            HealthWarning::YawStd { .. } => "yaw_std",
            HealthWarning::Unobservable => "unobservable",
        }
    }
}

impl fmt::Display for HealthWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const WRONG: &str = "a wrong camera, target units or image";
        match *self {
            HealthWarning::Residual { rms_px, limit_px } => write!(
                f,
                "reprojection RMS {rms_px:.3} px exceeds {limit_px} px (checks.max_rms_px): the model does not fit the image ({WRONG}?)"
            ),
            HealthWarning::ResidualOverSigma {
                rms_px,
                sigma_px,
                limit_ratio,
            } => write!(
                f,
                "reprojection RMS {rms_px:.3} px exceeds {limit_ratio} × sigma_px {sigma_px} px (checks.max_rms_over_sigma): the fit is worse than the stated noise"
            ),
            HealthWarning::Offset { dz, limit } => write!(
                f,
                "base height {dz:+.4} from the floor exceeds ±{limit} (checks.max_offset_m): {WRONG}, kinematics or hand-eye?"
            ),
            HealthWarning::Tilt { tilt, limit } => write!(
                f,
                "base tilt {:.2} deg exceeds {:.2} deg (checks.max_tilt_deg): {WRONG}, kinematics or hand-eye?",
                tilt.to_degrees(),
                limit.to_degrees()
            ),
            HealthWarning::PositionStd { std, limit } => write!(
                f,
                "position std {std:.3e} exceeds {limit} (checks.max_position_std_m): this view does not determine the base"
            ),
            HealthWarning::YawStd { std, limit } => write!(
                f,
                "yaw std {:.3} deg exceeds {:.3} deg (checks.max_yaw_std_deg): this view does not determine the heading",
                std.to_degrees(),
                limit.to_degrees()
            ),
            HealthWarning::Unobservable => f.write_str(
                "some direction of the camera estimate is not determined by this view (huge variance)",
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use crate::locate::Locator;
    use crate::synth::scene::ArmScene;

    #[test]
    fn every_check_fires_on_its_figure_and_only_then() {
        let s = ArmScene::paper_150_youbot().unwrap();
        let loc = Locator::for_arm_scene(&s, true, Some(0.05));
        let l = loc.locate_pixels(&s.view.pixels, &s.joints).unwrap();
        assert_eq!(l.status, LocationStatus::Ok, "{:?}", l.warnings);
        let c = HealthChecks::default();
        let level = OutOfPlane {
            dz: 0.0,
            roll: 0.0,
            pitch: 0.0,
            tilt: 0.0,
        };
        let small = (1e-4, 1e-4, 1e-4);
        assert!(c.evaluate(&l.camera, Some(0.05), &level, small).is_empty());
        let mut cam = l.camera.clone();
        cam.rms_px = 20.9;
        let keys = |w: Vec<HealthWarning>| w.iter().map(HealthWarning::check).collect::<Vec<_>>();
        assert_eq!(
            keys(c.evaluate(&cam, Some(0.05), &level, small)),
            ["residual", "residual_over_sigma"]
        );
        assert_eq!(keys(c.evaluate(&cam, None, &level, small)), ["residual"]);
        cam.rms_px = 0.3; // under 1 px but 6 σ
        assert_eq!(
            keys(c.evaluate(&cam, Some(0.05), &level, small)),
            ["residual_over_sigma"]
        );
        let off = OutOfPlane {
            dz: -0.187,
            roll: 0.0,
            pitch: 0.0,
            tilt: 12.4f64.to_radians(),
        };
        assert_eq!(keys(c.evaluate(&l.camera, None, &off, small)), ["offset", "tilt"]);
        assert_eq!(
            keys(c.evaluate(&l.camera, None, &level, (0.2, 0.0, 1.0))),
            ["position_std", "yaw_std"]
        );
        assert!(HealthChecks::off()
            .evaluate(&cam, Some(0.05), &off, (1.0, 1.0, 1.0))
            .is_empty());
        // A NaN figure fails rather than passes.
        let nan = OutOfPlane { dz: f64::NAN, ..level };
        assert_eq!(keys(c.evaluate(&l.camera, None, &nan, small)), ["offset"]);
        let text = HealthWarning::Tilt {
            tilt: 12.4f64.to_radians(),
            limit: 2f64.to_radians(),
        }
        .to_string();
        assert!(text.contains("12.40 deg") && text.contains("2.00 deg"), "{text}");
    }

    #[test]
    fn an_image_of_another_size_is_refused_naming_both_sizes() {
        let s = ArmScene::paper_150_youbot().unwrap();
        let loc = Locator::for_arm_scene(&s, true, Some(0.01));
        let img = s.view.render(2.0, 5).unwrap();
        let big =
            crate::image::gray::GrayImage::new(2 * img.width, 2 * img.height, vec![30; 4 * img.data.len()]).unwrap();
        let e = loc.locate(&big, &s.joints).unwrap_err();
        assert!(
            matches!(
                e,
                Error::ImageSize {
                    width: 1536,
                    height: 988,
                    sensor_width: 768,
                    sensor_height: 494
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string().contains("1536×988") && e.to_string().contains("768×494"),
            "{e}"
        );
    }

    #[test]
    fn a_target_in_the_wrong_unit_is_suspect() {
        let s = ArmScene::paper_150_youbot().unwrap();
        let img = s.view.render(2.0, 5).unwrap();
        let good = Locator::for_arm_scene(&s, true, Some(0.01))
            .locate(&img, &s.joints)
            .unwrap();
        assert_eq!(good.status, LocationStatus::Ok, "{:?}", good.warnings);
        // The bolt read in mm where it is in cm: one tenth of its size.
        let mm: Vec<_> = s.view.points.iter().map(|p| p / 10.0).collect();
        let loc = Locator::new(s.view.sensor, mm, s.chain.clone(), s.hand_from_camera)
            .unwrap()
            .with_intrinsics(s.view.intrinsics)
            .with_sigma_px(0.01)
            .with_floor_height(s.ref_from_base.translation.z);
        let l = loc.locate(&img, &s.joints).unwrap();
        assert_eq!(l.status, LocationStatus::Suspect);
        assert!(l.warnings.iter().any(|w| w.check() == "offset"), "{:?}", l.warnings);
        println!(
            "wrong unit: dz {:.4} m tilt {:.2} deg warnings {:?}",
            l.out_of_plane.dz,
            l.out_of_plane.tilt.to_degrees(),
            l.warnings
        );
    }
}
