//! Which detected corner is which model vertex: every cyclic labelling (and mirror) scored
//! by the reprojection error of a camera fitted to it.

use super::*;

/// Options of [`match_vertices`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MatchOptions {
    /// An expected camera pose (`ref_from_camera`, e.g. from the commanded base pose or the
    /// previous estimate) that decides between labellings of equal cost.
    pub prior_ref_from_camera: Option<Pose>,
    /// Labellings with `rms ≤ tie_ratio · best + tie_px` tie with the best.
    pub tie_ratio: f64,
    /// See `tie_ratio` (px).
    pub tie_px: f64,
}

crate::builder::with_methods!(MatchOptions {
    with_tie_ratio => tie_ratio: f64,
    with_tie_px => tie_px: f64,
} optional {
    with_prior_ref_from_camera => prior_ref_from_camera: Pose,
});

impl Default for MatchOptions {
    fn default() -> Self {
        Self {
            prior_ref_from_camera: None,
            tie_ratio: 3.0,
            tie_px: 0.5,
        }
    }
}

/// One cyclic labelling that was tried: model point k ↔ detected vertex
/// `(shift + k) mod N`, or `(shift − k) mod N` when `reversed`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct Labelling {
    /// Detected index of model point 0.
    pub shift: usize,
    /// Whether the detected order runs the other way round.
    pub reversed: bool,
    /// Reprojection RMS of the estimate for this labelling (∞ when the estimator failed).
    pub rms_px: f64,
}

/// The chosen correspondence between model points and detected vertices.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct VertexMatch {
    /// `order[k]` = index of the detected vertex matched to model point k.
    pub order: Vec<usize>,
    /// The detected pixels in model order (`pixels[k]` belongs to model point k).
    pub pixels: Vec<Vector2<f64>>,
    /// The chosen labelling.
    pub labelling: Labelling,
    /// The camera pose that the estimator found for it.
    pub ref_from_camera: Pose,
    /// Its reprojection RMS (px).
    pub rms_px: f64,
    /// The lowest RMS among the other labellings (∞ if none succeeded).
    pub second_rms_px: f64,
    /// best RMS / second RMS: near 0 is a clear choice, near 1 an ambiguous one.
    pub ambiguity: f64,
    /// How many labellings tie with the best (1 = unique; 6 for a regular hexagon).
    pub tied: usize,
    /// Whether the pose prior chose among tied labellings.
    pub chosen_by_prior: bool,
    /// Every labelling tried, in the order tried.
    pub labellings: Vec<Labelling>,
}

impl VertexMatch {
    /// More than one labelling fits the data equally well.
    pub fn is_ambiguous(&self) -> bool {
        self.tied > 1
    }
}

/// The linear line-plane estimator ([`solve_lines`] with default options) as a
/// [`match_vertices`] estimator.
pub fn lines_estimator(sensor: Sensor) -> impl Fn(&[Vector3<f64>], &[Vector2<f64>]) -> Result<LabelFit> {
    move |points, pixels| {
        let est = solve_lines(points, pixels, &sensor, &LineOptions::default())?;
        Ok(LabelFit {
            rms_px: est.rms_px,
            ref_from_camera: est.ref_from_camera,
        })
    }
}

/// What a [`match_vertices`] estimator returns for one labelling.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LabelFit {
    /// Reprojection RMS in px.
    pub rms_px: f64,
    /// The estimated camera pose `ref_from_camera`.
    pub ref_from_camera: Pose,
}

/// Matches detected vertices (in cyclic order, e.g. from [`detect_hexagon`]) to the model
/// points (in their cyclic order) by trying the N rotations × 2 directions and keeping
/// the labelling whose camera estimate has the lowest reprojection RMS. `estimator` maps
/// (model points, pixels in model order) to (RMS in px, `ref_from_camera`).
///
/// When several labellings tie (a symmetric target) the prior pose, if given, chooses:
/// the smallest rotation angle to the prior plus the translation distance relative to the
/// prior's distance from the target. Without a prior the lowest cost is kept and
/// [`VertexMatch::is_ambiguous`] tells.
///
/// # Errors
/// [`Error::LengthMismatch`], [`Error::TooFewPoints`] (fewer than 3), [`Error::NonFinite`],
/// and [`Error::NotFound`] when the estimator fails for every labelling.
pub fn match_vertices<E>(
    model_points: &[Vector3<f64>],
    detected_pixels: &[Vector2<f64>],
    estimator: E,
    options: &MatchOptions,
) -> Result<VertexMatch>
where
    E: Fn(&[Vector3<f64>], &[Vector2<f64>]) -> Result<LabelFit>,
{
    let n = model_points.len();
    if detected_pixels.len() != n {
        return Err(Error::LengthMismatch {
            left: "model_points",
            left_len: n,
            right: "detected_pixels",
            right_len: detected_pixels.len(),
        });
    }
    if n < 3 {
        return Err(Error::TooFewPoints {
            what: "vertex correspondence",
            need: 3,
            got: n,
            hint: "",
        });
    }
    check_finite("model_points", model_points.iter().flat_map(|p| p.iter()))?;
    check_finite("detected_pixels", detected_pixels.iter().flat_map(|p| p.iter()))?;
    for (argument, value) in [("tie_ratio", options.tie_ratio), ("tie_px", options.tie_px)] {
        if !value.is_finite() || value < 0.0 {
            return Err(Error::InvalidValue {
                argument,
                value,
                reason: "must be finite and ≥ 0",
            });
        }
    }
    let index = |shift: usize, reversed: bool, k: usize| {
        if reversed {
            (shift + n - k % n) % n
        } else {
            (shift + k) % n
        }
    };
    let mut tried: Vec<(Labelling, Option<Pose>)> = Vec::with_capacity(2 * n);
    let mut last_error = None;
    for reversed in [false, true] {
        for shift in 0..n {
            let px: Vec<Vector2<f64>> = (0..n).map(|k| detected_pixels[index(shift, reversed, k)]).collect();
            let (rms, pose) = match estimator(model_points, &px) {
                Ok(fit) if fit.rms_px.is_finite() => (fit.rms_px, Some(fit.ref_from_camera)),
                Ok(_) => (f64::INFINITY, None),
                Err(e) => {
                    last_error = Some(e);
                    (f64::INFINITY, None)
                }
            };
            tried.push((
                Labelling {
                    shift,
                    reversed,
                    rms_px: rms,
                },
                pose,
            ));
        }
    }
    let best_idx = (0..tried.len())
        .min_by(|&a, &b| tried[a].0.rms_px.total_cmp(&tried[b].0.rms_px))
        .unwrap_or(0);
    let best_rms = tried[best_idx].0.rms_px;
    if !best_rms.is_finite() {
        return Err(Error::NotFound {
            what: "vertex correspondence",
            reason: format!(
                "the camera estimator failed for all {} labellings (last error: {})",
                tried.len(),
                last_error.map_or_else(|| "non-finite cost".to_string(), |e| e.to_string())
            ),
        });
    }
    let limit = options.tie_ratio * best_rms + options.tie_px;
    let ties: Vec<usize> = (0..tried.len()).filter(|&i| tried[i].0.rms_px <= limit).collect();
    let mut chosen = best_idx;
    let mut by_prior = false;
    if let (Some(prior), true) = (options.prior_ref_from_camera, ties.len() > 1) {
        let centroid = model_points.iter().sum::<Vector3<f64>>() / n as f64;
        let reach = (prior.translation - centroid).norm().max(1e-12);
        let distance = |pose: &Pose| {
            let dr = prior.rotation.transpose() * pose.rotation;
            let angle = ((dr.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
            angle + (pose.translation - prior.translation).norm() / reach
        };
        if let Some(&i) = ties.iter().min_by(|&&a, &&b| {
            let da = tried[a].1.as_ref().map_or(f64::INFINITY, distance);
            let db = tried[b].1.as_ref().map_or(f64::INFINITY, distance);
            da.total_cmp(&db)
        }) {
            by_prior = i != best_idx;
            chosen = i;
        }
    }
    let second = tried
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != chosen)
        .map(|(_, t)| t.0.rms_px)
        .fold(f64::INFINITY, f64::min);
    let (lab, pose) = tried[chosen];
    let order: Vec<usize> = (0..n).map(|k| index(lab.shift, lab.reversed, k)).collect();
    let ref_from_camera = pose.ok_or_else(|| Error::NotFound {
        what: "vertex correspondence",
        reason: "the chosen labelling has no pose".into(),
    })?;
    let ambiguity = if second.is_finite() && second > 0.0 {
        (lab.rms_px / second).min(1.0)
    } else if second == 0.0 {
        1.0
    } else {
        0.0
    };
    Ok(VertexMatch {
        pixels: order.iter().map(|&i| detected_pixels[i]).collect(),
        order,
        labelling: lab,
        ref_from_camera,
        rms_px: lab.rms_px,
        second_rms_px: second,
        ambiguity,
        tied: ties.len(),
        chosen_by_prior: by_prior,
        labellings: tried.iter().map(|t| t.0).collect(),
    })
}
