//! basepose-config: the config file schema shared by the CLI and the Python `Locator` (TOML, or JSON by
//! extension or from a Python dict). Every field is documented in `docs/config.md`;
//! unknown keys are errors that name the key and the file. Reading the config file and an
//! `[arm] urdf` file is the only I/O here.

pub mod camera_file;
pub mod target;

pub use target::{BuiltTarget, TagConfig, TargetConfig, TargetKind};

use std::path::{Path, PathBuf};

use basepose_core::error::{Error, Result};
use basepose_core::geometry::rotation::from_rpy;
use basepose_core::robot::kinematics::{examples, SerialChain};
use basepose_core::Pose;
use basepose_core::{Distortion, Intrinsics, Sensor};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

/// A config error: one line naming the file and the field.
fn cfg_error(message: impl Into<String>) -> Error {
    Error::Config {
        message: message.into(),
    }
}

/// `.usage(context)`: a config error with the context and the cause.
trait Context<T> {
    fn usage(self, context: impl std::fmt::Display) -> Result<T>;
}

impl<T, E: std::fmt::Display> Context<T> for std::result::Result<T, E> {
    fn usage(self, context: impl std::fmt::Display) -> Result<T> {
        self.map_err(|e| cfg_error(format!("{context}: {e}")))
    }
}

/// The whole config.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The camera.
    pub camera: CameraConfig,
    /// The target object.
    pub target: TargetConfig,
    /// Solver choices.
    #[serde(default)]
    pub solver: SolverConfig,
    /// The arm (for locate, demo, render from joints).
    pub arm: Option<ArmConfig>,
    /// The hand-eye transform, when the arm's URDF has no camera link.
    pub hand_eye: Option<PoseConfig>,
    /// The base: commanded pose and floor.
    pub base: Option<BaseConfig>,
    /// Pixel noise.
    pub noise: Option<NoiseConfig>,
    /// View planning (`basepose plan`).
    pub plan: Option<PlanConfig>,
}

/// `[plan]`: options of the view planner ([`basepose_core::multiview::plan::plan_views`]); every field is
/// optional.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanConfig {
    /// Number of views to plan (default 1).
    pub k: Option<usize>,
    /// Every target point at least this far inside the image, px (default 10).
    pub margin_px: Option<f64>,
    /// The length (metres) weighting the yaw variance (default: base-to-target distance).
    pub yaw_length: Option<f64>,
    /// Predict for f and S estimated from the images instead of known (default false).
    pub estimate_intrinsics: Option<bool>,
    /// Random configurations sampled within the joint limits (default 20000).
    pub samples: Option<usize>,
    /// Seed of the sampling (default 1).
    pub seed: Option<u64>,
}

/// `[arm]`: a serial chain from a URDF (or a built-in example) between two links.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    /// A built-in example robot: "youbot" or "ur5" (instead of `urdf`).
    pub builtin: Option<String>,
    /// Path of a URDF file, relative to the config file.
    pub urdf: Option<PathBuf>,
    /// Base link (default: the built-in's base).
    pub base_link: Option<String>,
    /// Hand link, the tip of the chain (default: the built-in's hand).
    pub tip_link: Option<String>,
    /// Camera link fixed to the hand: the hand-eye transform is read from the URDF.
    pub camera_link: Option<String>,
    /// Default joint values (radians / metres), base to tip.
    pub joints: Option<Vec<f64>>,
}

/// A rigid transform: translation `xyz` (metres) and URDF `rpy` (radians).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseConfig {
    /// Translation in metres.
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw in radians (R = Rz(yaw) Ry(pitch) Rx(roll)).
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl PoseConfig {
    /// The pose.
    pub fn pose(&self) -> Pose {
        Pose::new(from_rpy(self.rpy[0], self.rpy[1], self.rpy[2]), Vector3::from(self.xyz))
    }
}

/// `[base]`: the commanded base pose and the floor height.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseConfig {
    /// Commanded planar pose (x m, y m, yaw rad) of the base in {R}.
    pub commanded: Option<[f64; 3]>,
    /// Height of the floor (the base frame) in {R}, metres.
    #[serde(default)]
    pub floor_height: f64,
}

/// `[noise]`: the pixel noise of the vertex measurements.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Standard deviation of the vertex pixel coordinates (px), for the covariance.
    pub sigma_px: f64,
}

/// `[camera]`: the sensor form (width, height, dx, dy, optional cx, cy) and optional
/// intrinsics (focal_mm, scale or an OpenCV K) and distortion.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Horizontal pixel pitch, mm per pixel.
    pub dx: f64,
    /// Vertical pixel pitch, mm per pixel.
    pub dy: f64,
    /// Image centre column in pixels (default (width − 1)/2).
    pub cx: Option<f64>,
    /// Image centre row in pixels (default (height − 1)/2).
    pub cy: Option<f64>,
    /// Effective focal length in mm, when known.
    pub focal_mm: Option<f64>,
    /// Horizontal scale factor S, when known.
    pub scale: Option<f64>,
    /// An OpenCV-style 3×3 K instead of focal_mm/scale/cx/cy.
    #[serde(rename = "K")]
    pub k: Option<[[f64; 3]; 3]>,
    /// Distortion coefficients (k1, k2, p1, p2, k3), OpenCV order; up to five.
    pub distortion: Option<Vec<f64>>,
}

/// Length units of the target points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum Units {
    /// Metres.
    #[serde(rename = "m")]
    Metre,
    /// Centimetres.
    #[serde(rename = "cm")]
    Centimetre,
    /// Millimetres.
    #[serde(rename = "mm")]
    Millimetre,
}

impl Units {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Units::Metre => 1.0,
            Units::Centimetre => 0.01,
            Units::Millimetre => 0.001,
        }
    }

    /// The unit's name.
    pub fn name(self) -> &'static str {
        match self {
            Units::Metre => "m",
            Units::Centimetre => "cm",
            Units::Millimetre => "mm",
        }
    }
}

/// `[solver]`: choices of the estimation.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// Linear form: "homogeneous" (default), "paper" or "planar".
    pub method: Option<String>,
}

impl Config {
    /// Loads a config from a TOML or JSON (by extension `.json`) file.
    pub fn load(path: &Path) -> Result<Self> {
        let mut cfg = Self::load_unresolved(path)?;
        if let Some(arm) = cfg.arm.as_mut() {
            if let Some(u) = arm.urdf.as_mut() {
                if u.is_relative() {
                    *u = path.parent().unwrap_or(Path::new(".")).join(&*u);
                }
            }
        }
        Ok(cfg)
    }

    fn load_unresolved(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).usage(format!("cannot read config {}", path.display()))?;
        let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
        Self::parse(&text, is_json, path)
    }

    /// Parses config text (TOML, or JSON when `json`); `source` names it in errors (and
    /// relative URDF paths stay relative to the working directory).
    pub fn parse(text: &str, json: bool, source: &Path) -> Result<Self> {
        let cfg: Config = if json {
            serde_json::from_str(text).map_err(|e| cfg_error(format!("config {}: {e}", source.display())))?
        } else {
            toml::from_str(text)
                .map_err(|e| cfg_error(format!("config {}: {}", source.display(), one_line(&e.to_string()))))?
        };
        cfg.validate(source)?;
        Ok(cfg)
    }

    fn validate(&self, path: &Path) -> Result<()> {
        self.sensor()
            .map_err(|e| cfg_error(format!("config {}: [camera]: {e}", path.display())))?;
        self.known_intrinsics()
            .map_err(|e| cfg_error(format!("config {}: [camera]: {e}", path.display())))?;
        for (i, p) in self.target.points.iter().enumerate() {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(cfg_error(format!(
                    "config {}: target.points[{i}] is not finite",
                    path.display()
                )));
            }
        }
        self.target.check_kind(&path.display().to_string())?;
        if self.target.kind != TargetKind::Hexagon {
            self.target.build(1.0, &path.display().to_string())?;
        }
        if let Some(m) = &self.solver.method {
            m.parse::<basepose_core::LineMethod>()
                .map_err(|e| cfg_error(format!("config {}: solver.method: {e}", path.display())))?;
        }
        Ok(())
    }

    /// The sensor, with K's principal point when a K is given.
    pub fn sensor(&self) -> Result<Sensor> {
        let c = &self.camera;
        let base = Sensor::new(c.width, c.height, c.dx, c.dy)?;
        let s = Sensor::with_centre(
            c.width,
            c.height,
            c.dx,
            c.dy,
            c.cx.unwrap_or(base.cx),
            c.cy.unwrap_or(base.cy),
        )?;
        match self.k_matrix() {
            Some(k) => Ok(Intrinsics::from_k(&k, &s)?.1),
            None => Ok(s),
        }
    }

    fn k_matrix(&self) -> Option<Matrix3<f64>> {
        self.camera.k.map(|k| Matrix3::from_fn(|i, j| k[i][j]))
    }

    /// The distortion model (zero when absent).
    pub fn distortion(&self) -> Result<Distortion> {
        match &self.camera.distortion {
            Some(d) => Distortion::from_opencv(d),
            None => Ok(Distortion::default()),
        }
    }

    /// The known intrinsics, when the config gives focal_mm and scale (or K).
    pub fn known_intrinsics(&self) -> Result<Option<Intrinsics>> {
        let d = self.distortion()?;
        if let Some(k) = self.k_matrix() {
            let s = self.sensor_without_k()?;
            return Ok(Some(Intrinsics::from_k(&k, &s)?.0.with_distortion(d)));
        }
        match (self.camera.focal_mm, self.camera.scale) {
            (Some(f), s) => Ok(Some(Intrinsics::new(f, s.unwrap_or(1.0))?.with_distortion(d))),
            (None, Some(_)) => Err(basepose_core::Error::InvalidValue {
                argument: "scale",
                value: f64::NAN,
                reason: "given without focal_mm",
            }),
            (None, None) => Ok(None),
        }
    }

    fn sensor_without_k(&self) -> Result<Sensor> {
        let c = &self.camera;
        Sensor::new(c.width, c.height, c.dx, c.dy)
    }

    /// The target's model points (in the target's unit): `points` for the hexagon kind
    /// (any number, for the solvers on pixel files), the tag corners (four per tag, tag
    /// after tag) or the board's inner corners.
    pub fn points(&self) -> Vec<Vector3<f64>> {
        let raw = || {
            self.target
                .points
                .iter()
                .map(|p| Vector3::new(p[0], p[1], p[2]))
                .collect()
        };
        if self.target.kind == TargetKind::Hexagon {
            return raw();
        }
        match self.target.build(1.0, "") {
            Ok(t) => t.as_target().object_points().to_vec(),
            // A validated config always builds.
            Err(_) => raw(),
        }
    }

    /// The target points in metres (for everything that meets the arm).
    pub fn points_m(&self) -> Vec<Vector3<f64>> {
        let k = self.target.units.metres();
        self.points().iter().map(|p| p * k).collect()
    }

    /// The target in metres; `file` names the config in errors.
    pub fn target_m(&self, file: &Path) -> Result<BuiltTarget> {
        self.target
            .build(self.target.units.metres(), &file.display().to_string())
    }

    /// The arm chain (base to hand) and the hand-eye transform; a usage error naming the
    /// field when the config has no arm or no hand-eye transform.
    pub fn arm(&self, file: &Path) -> Result<(SerialChain, Pose)> {
        let ctx = |field: &str| format!("config {}: {field}", file.display());
        let arm = self
            .arm
            .as_ref()
            .ok_or_else(|| cfg_error(format!("{}: missing [arm] section", ctx("arm"))))?;
        let (urdf_text, source, base, tip, camera): (String, String, String, String, Option<String>) =
            match (&arm.builtin, &arm.urdf) {
                (Some(_), Some(_)) => return Err(cfg_error(format!("{}: give builtin or urdf, not both", ctx("arm")))),
                (None, None) => return Err(cfg_error(format!("{}: needs builtin or urdf", ctx("arm")))),
                (Some(b), None) => {
                    let (u, bl, hl, cl) = match b.as_str() {
                        "youbot" => (
                            examples::YOUBOT_URDF,
                            examples::YOUBOT_BASE,
                            examples::YOUBOT_HAND,
                            examples::YOUBOT_CAMERA,
                        ),
                        "ur5" => (
                            examples::UR5_URDF,
                            examples::UR5_BASE,
                            examples::UR5_HAND,
                            examples::UR5_CAMERA,
                        ),
                        other => {
                            return Err(cfg_error(format!(
                                "{}: {other:?} is not one of \"youbot\", \"ur5\"",
                                ctx("arm.builtin")
                            )))
                        }
                    };
                    (
                        u.to_string(),
                        format!("builtin {b}"),
                        arm.base_link.clone().unwrap_or(bl.into()),
                        arm.tip_link.clone().unwrap_or(hl.into()),
                        Some(arm.camera_link.clone().unwrap_or(cl.into())),
                    )
                }
                (None, Some(p)) => {
                    let text = std::fs::read_to_string(p).usage(format!(
                        "{}: cannot read {}",
                        ctx("arm.urdf"),
                        p.display()
                    ))?;
                    let base = arm
                        .base_link
                        .clone()
                        .ok_or_else(|| cfg_error(format!("{}: missing", ctx("arm.base_link"))))?;
                    let tip = arm
                        .tip_link
                        .clone()
                        .ok_or_else(|| cfg_error(format!("{}: missing", ctx("arm.tip_link"))))?;
                    (text, p.display().to_string(), base, tip, arm.camera_link.clone())
                }
            };
        let chain = SerialChain::from_urdf_str(&urdf_text, &base, &tip).usage(format!("{}: {source}", ctx("arm")))?;
        let hand_from_camera = match (&self.hand_eye, camera) {
            (Some(h), _) => h.pose(),
            (None, Some(cl)) => SerialChain::from_urdf_str(&urdf_text, &tip, &cl)
                .and_then(|c| c.base_from_tip(&[]))
                .usage(format!("{}: camera link {cl:?} below {tip:?}", ctx("arm.camera_link")))?,
            (None, None) => {
                return Err(cfg_error(format!(
                    "{}: give [hand_eye] or arm.camera_link",
                    ctx("hand_eye")
                )));
            }
        };
        Ok((chain, hand_from_camera))
    }

    /// The locator this config describes (target in metres; `file` names it in errors).
    pub fn locator(&self, file: &Path) -> Result<basepose_core::locate::Locator> {
        let (chain, hand_from_camera) = self.arm(file)?;
        let sensor = self.sensor().usage(format!("config {}: [camera]", file.display()))?;
        let intrinsics = self
            .known_intrinsics()
            .usage(format!("config {}: [camera]", file.display()))?;
        let floor = self.base.map_or(0.0, |b| b.floor_height);
        let commanded = self.base.and_then(|b| b.commanded).map(|[x, y, yaw]| {
            let p = basepose_core::robot::base::pose_from_planar(x, y, yaw);
            Pose::new(p.rotation, p.translation + Vector3::new(0.0, 0.0, floor))
        });
        let locator = match self.target_m(file)? {
            BuiltTarget::Hexagon(t) => basepose_core::locate::Locator::with_target(sensor, t, chain, hand_from_camera),
            BuiltTarget::AprilTags(t) => {
                basepose_core::locate::Locator::with_target(sensor, t, chain, hand_from_camera)
            }
            BuiltTarget::Chessboard(t) => {
                basepose_core::locate::Locator::with_target(sensor, t, chain, hand_from_camera)
            }
        }
        .usage(format!("config {}: [target] / [hand_eye]", file.display()))?;
        Ok(locator
            .with_intrinsics_opt(intrinsics)
            .with_commanded(commanded)
            .with_sigma_px(self.noise.map(|n| n.sigma_px))
            .with_floor_height(floor))
    }

    /// The view-planning options of `[plan]`, with the camera's (nominal) intrinsics and
    /// `noise.sigma_px` (default 0.25 px); `file` names the config in errors.
    pub fn plan_options(&self, file: &Path) -> Result<basepose_core::multiview::plan::PlanOptions> {
        let intr = self
            .known_intrinsics()
            .usage(format!("config {}: [camera]", file.display()))?
            .ok_or_else(|| {
                cfg_error(format!(
                    "config {}: [camera]: planning needs camera.focal_mm (or K), the nominal focal length",
                    file.display()
                ))
            })?;
        let p = self.plan.unwrap_or_default();
        let d = basepose_core::multiview::plan::PlanOptions::default();
        let o = basepose_core::multiview::plan::PlanOptions {
            focal_mm: intr.focal_mm,
            scale: intr.scale,
            distortion: intr.distortion,
            sigma_px: self.noise.map_or(d.sigma_px, |n| n.sigma_px),
            k: p.k.unwrap_or(d.k),
            margin_px: p.margin_px.unwrap_or(d.margin_px),
            yaw_length: p.yaw_length.or(d.yaw_length),
            estimate_intrinsics: p.estimate_intrinsics.unwrap_or(d.estimate_intrinsics),
            samples: p.samples.unwrap_or(d.samples),
            seed: p.seed.unwrap_or(d.seed),
            ..d
        };
        if o.k == 0 {
            return Err(cfg_error(format!("config {}: plan.k: must be >= 1", file.display())));
        }
        for (name, v) in [
            ("plan.margin_px", o.margin_px),
            ("plan.yaw_length", o.yaw_length.unwrap_or(0.0)),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(cfg_error(format!(
                    "config {}: {name} = {v}: must be finite and >= 0",
                    file.display()
                )));
            }
        }
        Ok(o)
    }

    /// The solver options.
    pub fn line_options(&self) -> basepose_core::LineOptions {
        let method = self
            .solver
            .method
            .as_deref()
            .and_then(|m| m.parse().ok())
            .unwrap_or_default();
        basepose_core::LineOptions {
            method,
            ..Default::default()
        }
    }
}

fn one_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}
