//! A whole camera ([`Camera`]: pixel grid, principal point, f, S, distortion) to and from
//! the calibration files of [`crate::camera_file`].
//!
//! Calibration files give K in pixels; basepose's model is f in mm and S on a grid of
//! pitch (dx, dy) mm (`docs/conventions.md §5`): `f = K₁₁ dy`, `S = K₀₀ dx / f`, the
//! principal point `(K₀₂, K₁₂)` becomes the sensor's centre. The files carry no pitch,
//! so the caller gives it; only f and the pitch in mm depend on it, never the pixels.
//!
//! Lens models: none and `plumb_bob` are basepose's radial-tangential model;
//! `rational_polynomial` is accepted when its k4, k5, k6 are zero (then it is the same
//! model) and refused otherwise, as is `equidistant` (fisheye) and a non-zero skew.

use std::path::Path;

use basepose_core::error::{Error, Result, Source};
use basepose_core::{Distortion, Intrinsics, Sensor};
use nalgebra::Matrix3;

use crate::camera_file::{parse_camera_file, write_camera_file, CameraFile, CameraFileFormat, DistortionModel};

/// One camera: the pixel grid with its principal point, and the intrinsics.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Size, pitch and principal point (`cx`, `cy`).
    pub sensor: Sensor,
    /// f (mm), S and the distortion.
    pub intrinsics: Intrinsics,
    /// The camera's name (ROS's `camera_name`), if the file has one.
    pub name: Option<String>,
}

fn config_error(file: &str, message: impl std::fmt::Display) -> Error {
    Error::Config {
        message: format!("{file}: {message}"),
    }
}

impl Camera {
    /// The camera of a parsed calibration file on a grid of pitch `(dx, dy)` mm;
    /// `image_size` replaces or supplies the file's width and height (OpenCV files may
    /// not have them; when both are there they must agree). `name_for_errors` names the
    /// file in errors.
    ///
    /// # Errors
    /// [`Error::Config`] naming the file and field: no image size, a lens model basepose
    /// does not have, skew, or an image size that disagrees with the file's;
    /// [`Error::InvalidValue`] for a bad pitch.
    pub fn from_file(
        file: &CameraFile,
        dx: f64,
        dy: f64,
        image_size: Option<(u32, u32)>,
        name_for_errors: &str,
    ) -> Result<Self> {
        file.validate(name_for_errors)
            .map_err(|e| Error::Config { message: e.to_string() })?;
        let (width, height) = match (image_size, file.width.zip(file.height)) {
            (Some(given), Some(found)) if given != found => {
                return Err(config_error(
                    name_for_errors,
                    format!(
                        "image_width/image_height: the file says {}x{}, the caller {}x{}",
                        found.0, found.1, given.0, given.1
                    ),
                ))
            }
            (Some(given), _) => given,
            (None, _) => file
                .image_size(name_for_errors)
                .map_err(|e| Error::Config { message: e.to_string() })?,
        };
        let d = &file.distortion;
        let distortion = match file.distortion_model {
            DistortionModel::None => Distortion::default(),
            DistortionModel::PlumbBob => Distortion::from_opencv(d)?,
            DistortionModel::RationalPolynomial if d[5..].iter().all(|&c| c == 0.0) => {
                Distortion::from_opencv(&d[..5])?
            }
            DistortionModel::RationalPolynomial => {
                return Err(config_error(
                    name_for_errors,
                    format!(
                        "distortion_coefficients: rational_polynomial with k4, k5, k6 = {:?} is not basepose's \
                         radial-tangential model (k1, k2, p1, p2, k3); only k4 = k5 = k6 = 0 converts",
                        &d[5..]
                    ),
                ))
            }
            DistortionModel::Equidistant => {
                return Err(config_error(
                    name_for_errors,
                    "distortion_model: equidistant (fisheye) is not basepose's radial-tangential model",
                ))
            }
        };
        if file.k[0][1] != 0.0 {
            return Err(config_error(
                name_for_errors,
                format!(
                    "camera_matrix: skew K[0][1] = {} is not part of basepose's model",
                    file.k[0][1]
                ),
            ));
        }
        let grid = Sensor::new(width, height, dx, dy)?;
        let k = Matrix3::from_fn(|i, j| file.k[i][j]);
        let (intrinsics, sensor) = Intrinsics::from_k(&k, &grid)?;
        Ok(Self {
            sensor,
            intrinsics: intrinsics.with_distortion(distortion),
            name: file.camera_name.clone(),
        })
    }

    /// Reads a calibration file (ROS camera_info YAML, OpenCV FileStorage YAML or XML,
    /// detected from the text), as [`Camera::from_file`].
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read; [`Error::Config`] naming the file and
    /// the field for a file that is not a calibration or not basepose's model.
    pub fn load(path: &Path, dx: f64, dy: f64, image_size: Option<(u32, u32)>) -> Result<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: name.clone(),
            source: Source::new(e),
        })?;
        let (file, _) = parse_camera_file(&text, &name).map_err(|e| Error::Config { message: e.to_string() })?;
        Self::from_file(&file, dx, dy, image_size, &name)
    }

    /// The calibration-file form: K, the five coefficients as `plumb_bob` (none when all
    /// are zero), the image size and the name.
    pub fn to_file(&self) -> CameraFile {
        let k = self.intrinsics.k_matrix(&self.sensor);
        let mut file = CameraFile::pinhole([
            [k[(0, 0)], 0.0, k[(0, 2)]],
            [0.0, k[(1, 1)], k[(1, 2)]],
            [0.0, 0.0, 1.0],
        ]);
        file.width = Some(self.sensor.width);
        file.height = Some(self.sensor.height);
        if !self.intrinsics.distortion.is_zero() {
            file.distortion_model = DistortionModel::PlumbBob;
            file.distortion = self.intrinsics.distortion.to_opencv().to_vec();
        }
        file.camera_name = self.name.clone();
        file
    }

    /// Writes the camera as a calibration file in `format`.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be written.
    pub fn save(&self, path: &Path, format: CameraFileFormat) -> Result<()> {
        std::fs::write(path, write_camera_file(&self.to_file(), format)).map_err(|e| Error::Io {
            path: path.display().to_string(),
            source: Source::new(e),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LEFT: &str = include_str!("../tests/data/left_intrinsics.yml");

    #[test]
    fn skew_and_fisheye_are_refused_by_name() {
        let (file, _) = parse_camera_file(LEFT, "left.yml").unwrap();
        let ok = Camera::from_file(&file, 0.006, 0.006, None, "left.yml").unwrap();
        assert!((ok.intrinsics.fy(&ok.sensor) - file.k[1][1]).abs() < 1e-9);
        let mut skew = file.clone();
        skew.k[0][1] = 0.5;
        let e = Camera::from_file(&skew, 0.006, 0.006, None, "left.yml").unwrap_err();
        assert!(e.to_string().contains("left.yml: camera_matrix: skew"), "{e}");
        let mut fish = file.clone();
        fish.distortion_model = DistortionModel::Equidistant;
        fish.distortion = vec![0.1, 0.0, 0.0, 0.0];
        let e = Camera::from_file(&fish, 0.006, 0.006, None, "left.yml").unwrap_err();
        assert!(e.to_string().contains("equidistant"), "{e}");
        let e = Camera::from_file(&file, 0.006, 0.006, Some((800, 600)), "left.yml").unwrap_err();
        assert!(e.to_string().contains("the file says 640x480"), "{e}");
        let mut rational = file.clone();
        rational.distortion_model = DistortionModel::RationalPolynomial;
        rational.distortion.extend([0.0, 0.0, 0.0]);
        let same = Camera::from_file(&rational, 0.006, 0.006, None, "left.yml").unwrap();
        assert_eq!(same.intrinsics, ok.intrinsics);
        rational.distortion[6] = 0.01;
        let e = Camera::from_file(&rational, 0.006, 0.006, None, "left.yml").unwrap_err();
        assert!(e.to_string().contains("rational_polynomial with k4, k5, k6"), "{e}");
        let e = Camera::from_file(&file, -1.0, 0.006, None, "left.yml").unwrap_err();
        assert!(matches!(e, Error::InvalidValue { argument: "dx", .. }), "{e}");
    }
}
