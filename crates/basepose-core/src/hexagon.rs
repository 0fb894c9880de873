//! Hexagon detection at sub-pixel accuracy, and the correspondence of the detected corners
//! with the model vertices (SPEC §6, issue 5).
//!
//! # Detection ([`detect_hexagon`])
//! 1. Threshold: Otsu's between-class-variance maximum over the ROI histogram (or a given
//!    level).
//! 2. Blobs: run-length connected components (4-connected) of the bright class, the dark
//!    class, or both ([`Polarity::Auto`]); blobs larger than half the ROI are background.
//! 3. Outline: the convex hull of each blob's pixel squares (from the first and last run of
//!    every row), reduced to six corners by Visvalingam–Whyatt (repeatedly drop the vertex
//!    that spans the smallest triangle with its neighbours).
//! 4. Score in [0, 1], a product of smooth terms: solidity (blob area / hull area); fit
//!    (the mean gap between hull and six-corner polygon, area difference / perimeter:
//!    0.3–0.7 px for a hexagon, 0.09 R for a circle of radius R; and the largest gap, which
//!    allows for the corners); corner distinctness (the smallest distance of a corner from
//!    the chord of its neighbours: a rectangle or pentagon has a spurious one of ≤ 1.5 px);
//!    and sides of at least ~10 px (what the sub-pixel fit needs). The best blob wins; the
//!    report counts the blobs that pass.
//! 5. Sub-pixel corners: every side is a straight edge. Its line is fitted to the grey
//!    levels of the pixels near it, away from the corners, by Gauss-Newton on the exact
//!    model of a blurred straight edge seen through square pixels:
//!
//!    ```text
//!      I(p) = b + (f − b) · F(−t(p)),      t(p) = n·p − c   (signed distance, n outward)
//!      F    = CDF of  U(−a/2, a/2) + U(−w/2, w/2) + N(0, σ²),   a = |n_x|, w = |n_y|
//!           = [Q(x + h₁) − Q(x + h₂) − Q(x − h₂) + Q(x − h₁)] / (a w),
//!             h₁ = (a + w)/2, h₂ = (a − w)/2,
//!      Q(y) = E[max(y + σZ, 0)²] / 2 = ½ [(y² + σ²) Φ(y/σ) + y σ φ(y/σ)],
//!    ```
//!
//!    i.e. the area of the pixel square on the inner side of the line (the projection of a
//!    unit square on n is the sum of two uniforms), convolved with a Gaussian blur. Unknowns
//!    per side: the line (angle, offset), σ² and the two levels b, f. Pixels are used only
//!    where the model is exact: within the band around the line and inside both
//!    neighbouring sides by more than the pixel half-diagonal plus 3.5 σ. The corners are
//!    the intersections of neighbouring lines. This is the area-based fit that removes the
//!    bias of gradient-weighted line fits at short sides and under blur (a plain weighted
//!    line fit, [`Subpixel::GradientLines`], is kept for comparison and as the start).
//!
//! Corners come out in cyclic order, counter-clockwise as seen on the screen (x to the
//! right, y down; the shoelace sum in pixel coordinates is negative), starting at the
//! topmost corner. Pixel convention: the centre of pixel (c, r) is (c, r).
//!
//! # Correspondence ([`match_vertices`])
//! The cyclic order is fixed by the outline; the start and direction are not. Every one of
//! the N rotations × 2 directions is passed to a camera estimator (a parameter; the linear
//! [`crate::lines::solve_lines`] by default via [`lines_estimator`]) and the
//! labelling with the lowest reprojection RMS is kept. Labellings whose cost ties with the
//! best (a symmetric target) are resolved by a pose prior when given, and reported.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2, Vector3};

use crate::camera::Sensor;
use crate::error::{check_finite, Error, Result};
use crate::gray::GrayImage;
use crate::lines::{solve_lines, LineOptions};
use crate::pose::Pose;
pub use crate::render::Polarity;

/// A rectangular region of interest in pixels (columns `x..x + width`, rows `y..y + height`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Roi {
    /// First column.
    pub x: u32,
    /// First row.
    pub y: u32,
    /// Number of columns.
    pub width: u32,
    /// Number of rows.
    pub height: u32,
}

/// How the corners are refined below the pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Subpixel {
    /// Area-based fit of a blurred straight-edge model to the grey levels of each side
    /// (default; see the module documentation).
    #[default]
    EdgeModel,
    /// Gradient-weighted total-least-squares line through the pixels near each side.
    GradientLines,
    /// No refinement: the corners of the reduced convex hull (about 0.5–1 px).
    None,
}

/// Options of [`detect_hexagon`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectOptions {
    /// Bright target, dark target, or both tried (default).
    pub polarity: Polarity,
    /// Search only this region (clipped to the image); `None` = the whole image.
    pub roi: Option<Roi>,
    /// A fixed threshold (pixels `> threshold` are bright); `None` = Otsu.
    pub threshold: Option<u8>,
    /// Blobs with fewer pixels are ignored.
    pub min_area_px: f64,
    /// Candidates scoring below this are not hexagons.
    pub min_score: f64,
    /// The sub-pixel method.
    pub subpixel: Subpixel,
    /// Extra clearance (px) kept from the neighbouring sides when sampling a side.
    pub corner_margin_px: f64,
    /// Gauss-Newton iterations per side and pass.
    pub max_iterations: usize,
    /// Largest image (width × height) searched; bigger ones are refused with
    /// [`Error::TooLarge`] (default [`DEFAULT_MAX_PIXELS`](crate::gray::DEFAULT_MAX_PIXELS), 64 Mpx).
    pub max_pixels: u64,
}

impl Default for DetectOptions {
    fn default() -> Self {
        Self {
            polarity: Polarity::Auto,
            roi: None,
            threshold: None,
            min_area_px: 64.0,
            min_score: 0.5,
            subpixel: Subpixel::EdgeModel,
            corner_margin_px: 0.5,
            max_iterations: 8,
            max_pixels: crate::gray::DEFAULT_MAX_PIXELS,
        }
    }
}

/// The fit of one side (from corner i to corner i + 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideFit {
    /// RMS of the grey-level residuals of the edge model (or, for gradient lines, the
    /// weighted RMS distance of the pixels from the line in px).
    pub residual_rms: f64,
    /// Fitted blur σ in px (0 for the other methods).
    pub blur_sigma: f64,
    /// Fitted grey level inside the target.
    pub inside_level: f64,
    /// Fitted grey level outside the target.
    pub outside_level: f64,
    /// Number of pixels used.
    pub samples: usize,
    /// Length of the side in px.
    pub length_px: f64,
}

/// What a detection found, so that a caller can reject a bad frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionReport {
    /// The chosen candidate's score in [0, 1].
    pub score: f64,
    /// Mean |inside − outside| grey level over the sides.
    pub contrast: f64,
    /// The threshold used.
    pub threshold: u8,
    /// The polarity of the chosen blob (Bright or Dark).
    pub polarity: Polarity,
    /// Blobs considered (area ≥ `min_area_px`, not background).
    pub candidates: usize,
    /// Blobs that scored as hexagons (more than one: the best was chosen).
    pub hexagons: usize,
    /// Pixel area of the chosen blob.
    pub area_px: f64,
    /// One entry per side, side i running from vertex i to vertex i + 1.
    pub sides: Vec<SideFit>,
    /// The corners before sub-pixel refinement, in the same order as the vertices.
    pub coarse_vertices: Vec<Vector2<f64>>,
}

/// A detected hexagon.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The six corners in pixels, counter-clockwise on the screen, from the topmost.
    pub vertices: Vec<Vector2<f64>>,
    /// Quality figures.
    pub report: DetectionReport,
}

/// Finds the hexagon in an image and its six corners to sub-pixel accuracy.
///
/// # Errors
/// [`Error::BadShape`] for a zero-size image or a wrong buffer length,
/// [`Error::InvalidValue`] for bad options or an empty ROI, [`Error::NotFound`] when no
/// blob scores as a hexagon (the message gives the best candidate's score),
/// [`Error::Clipped`] when the best target-like blob touches the image (or ROI) border,
/// [`Error::NotConverged`] when the sub-pixel fit of a side fails, [`Error::TooLarge`]
/// for an image over `options.max_pixels`.
pub fn detect_hexagon(image: &GrayImage, options: &DetectOptions) -> Result<Detection> {
    crate::gray::check_image_size(
        image.width,
        image.height,
        options.max_pixels,
        "; raise DetectOptions::max_pixels",
    )?;
    image.check_shape()?;
    validate_options(options)?;
    let roi = clip_roi(image, options.roi)?;
    let threshold = match options.threshold {
        Some(t) => t,
        None => otsu_threshold(image, &roi).ok_or_else(|| Error::NotFound {
            what: "hexagon",
            reason: "the image (ROI) has a single grey level: no contrast".into(),
        })?,
    };
    let classes: &[bool] = match options.polarity {
        Polarity::Auto => &[true, false],
        Polarity::Bright => &[true],
        Polarity::Dark => &[false],
    };
    let blobs = label_blobs(image, &roi, threshold, classes, options.min_area_px);

    let roi_area = f64::from(roi.width) * f64::from(roi.height);
    let mut candidates = 0usize;
    let mut best: Option<(f64, Candidate)> = None;
    let mut hexagons = 0usize;
    let mut clipped: Option<(f64, Vec<Vector2<f64>>, Vec<usize>)> = None;
    let mut best_rejected = 0.0f64;
    for blob in &blobs {
        if blob.area > 0.5 * roi_area {
            continue;
        }
        candidates += 1;
        let cand = evaluate_blob(blob);
        if blob.touches_border {
            if let Some(c) = clipped_outline(blob, &roi) {
                if clipped.as_ref().is_none_or(|(a, _, _)| blob.area > *a) {
                    clipped = Some((blob.area, c.0, c.1));
                }
            }
            continue;
        }
        if cand.score >= options.min_score {
            hexagons += 1;
            let better = match &best {
                None => true,
                Some((s, b)) => cand.score > s + 1e-3 || ((cand.score - s).abs() <= 1e-3 && blob.area > b.area),
            };
            if better {
                best = Some((cand.score, cand));
            }
        } else {
            best_rejected = best_rejected.max(cand.score);
        }
    }
    let Some((_, cand)) = best else {
        if let Some((_, corners, on_border)) = clipped {
            let detail = corners
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    format!(
                        "{i}: ({:.1}, {:.1}){}",
                        p.x,
                        p.y,
                        if on_border.contains(&i) { " on border" } else { "" }
                    )
                })
                .collect::<Vec<_>>()
                .join(", ");
            return Err(Error::Clipped {
                what: "hexagon",
                vertices: on_border,
                detail: format!("outline corners {detail}"),
            });
        }
        return Err(Error::NotFound {
            what: "hexagon",
            reason: format!(
                "no blob scored ≥ {:.2}: best candidate score {:.3} among {candidates} candidates (threshold {threshold})",
                options.min_score, best_rejected
            ),
        });
    };

    let coarse = order_corners(cand.corners.clone());
    let inside_bright = cand.bright;
    let (vertices, sides) = match options.subpixel {
        Subpixel::None => {
            let sides = (0..6)
                .map(|i| SideFit {
                    residual_rms: 0.0,
                    blur_sigma: 0.0,
                    inside_level: 0.0,
                    outside_level: 0.0,
                    samples: 0,
                    length_px: (coarse[(i + 1) % 6] - coarse[i]).norm(),
                })
                .collect();
            (coarse.clone(), sides)
        }
        method => refine_corners(image, &roi, &coarse, inside_bright, method, options)?,
    };
    let contrast = sides
        .iter()
        .map(|s| (s.inside_level - s.outside_level).abs())
        .sum::<f64>()
        / 6.0;
    Ok(Detection {
        vertices,
        report: DetectionReport {
            score: cand.score,
            contrast,
            threshold,
            polarity: if inside_bright {
                Polarity::Bright
            } else {
                Polarity::Dark
            },
            candidates,
            hexagons,
            area_px: cand.area,
            sides,
            coarse_vertices: coarse,
        },
    })
}

fn validate_options(o: &DetectOptions) -> Result<()> {
    for (argument, value) in [
        ("min_area_px", o.min_area_px),
        ("min_score", o.min_score),
        ("corner_margin_px", o.corner_margin_px),
    ] {
        if !value.is_finite() || value < 0.0 {
            return Err(Error::InvalidValue {
                argument,
                value,
                reason: "must be finite and ≥ 0",
            });
        }
    }
    if o.max_iterations == 0 {
        return Err(Error::InvalidValue {
            argument: "max_iterations",
            value: 0.0,
            reason: "must be ≥ 1",
        });
    }
    Ok(())
}

/// The ROI as half-open pixel ranges, clipped to the image.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: u32,
    y0: u32,
    width: u32,
    height: u32,
}

fn clip_roi(image: &GrayImage, roi: Option<Roi>) -> Result<Rect> {
    let Some(r) = roi else {
        return Ok(Rect {
            x0: 0,
            y0: 0,
            width: image.width,
            height: image.height,
        });
    };
    let x1 = r.x.saturating_add(r.width).min(image.width);
    let y1 = r.y.saturating_add(r.height).min(image.height);
    if r.x >= x1 || r.y >= y1 {
        return Err(Error::InvalidValue {
            argument: "roi",
            value: f64::from(r.width.min(r.height)),
            reason: "the region of interest is empty or outside the image",
        });
    }
    Ok(Rect {
        x0: r.x,
        y0: r.y,
        width: x1 - r.x,
        height: y1 - r.y,
    })
}

/// Otsu's threshold k: pixels `> k` are the bright class. `None` for a constant image.
fn otsu_threshold(image: &GrayImage, roi: &Rect) -> Option<u8> {
    let mut hist = [0u64; 256];
    let w = image.width as usize;
    // Every 8th row of a tall ROI (≥ 32 rows sampled) is plenty for a threshold.
    let step = if roi.height >= 256 {
        8
    } else if roi.height >= 128 {
        4
    } else if roi.height >= 64 {
        2
    } else {
        1
    };
    // Four interleaved histograms: a run of equal grey levels (a flat background) would
    // otherwise make every increment wait for the previous store to the same bin.
    let mut part = [[0u32; 256]; 4];
    for r in (roi.y0..roi.y0 + roi.height).step_by(step) {
        let row = &image.data[r as usize * w + roi.x0 as usize..][..roi.width as usize];
        let mut quads = row.chunks_exact(4);
        for q in &mut quads {
            part[0][q[0] as usize] += 1;
            part[1][q[1] as usize] += 1;
            part[2][q[2] as usize] += 1;
            part[3][q[3] as usize] += 1;
        }
        for &v in quads.remainder() {
            part[0][v as usize] += 1;
        }
    }
    for (k, h) in hist.iter_mut().enumerate() {
        *h = part.iter().map(|p| u64::from(p[k])).sum();
    }
    let total: f64 = hist.iter().sum::<u64>() as f64;
    let sum_all: f64 = hist.iter().enumerate().map(|(i, &h)| i as f64 * h as f64).sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let mut best: Option<(f64, usize)> = None;
    for (k, &h) in hist.iter().enumerate().take(255) {
        w0 += h as f64;
        sum0 += k as f64 * h as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let d = sum0 / w0 - (sum_all - sum0) / w1;
        let between = w0 * w1 * d * d;
        if best.is_none_or(|(b, _)| between > b) {
            best = Some((between, k));
        }
    }
    // Plateaus of equal variance (empty bins between two modes): take their middle.
    let (bv, k0) = best?;
    let mut k1 = k0;
    let (mut w0, mut sum0) = (0.0, 0.0);
    for (k, &h) in hist.iter().enumerate().take(255) {
        w0 += h as f64;
        sum0 += k as f64 * h as f64;
        if k > k0 {
            let w1 = total - w0;
            if w1 == 0.0 {
                break;
            }
            let d = sum0 / w0 - (sum_all - sum0) / w1;
            if w0 * w1 * d * d >= bv * (1.0 - 1e-12) {
                k1 = k;
            } else {
                break;
            }
        }
    }
    Some(((k0 + k1) / 2) as u8)
}

/// A connected component: its class, area, border contact and per-row extents.
#[derive(Debug, Clone)]
struct Blob {
    bright: bool,
    area: f64,
    touches_border: bool,
    /// (row, first column, last column + 1) of the blob in every row it occupies.
    rows: Vec<(u32, u32, u32)>,
}

#[derive(Debug, Clone, Copy)]
struct Run {
    row: u32,
    start: u32,
    end: u32,
    bright: bool,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn label_blobs(image: &GrayImage, roi: &Rect, threshold: u8, classes: &[bool], min_area: f64) -> Vec<Blob> {
    let w = image.width as usize;
    let want_bright = classes.contains(&true);
    let want_dark = classes.contains(&false);
    let mut runs: Vec<Run> = Vec::new();
    let mut row_start: Vec<usize> = Vec::with_capacity(roi.height as usize + 1);
    for r in roi.y0..roi.y0 + roi.height {
        row_start.push(runs.len());
        let row = &image.data[r as usize * w + roi.x0 as usize..][..roi.width as usize];
        let mut c = 0usize;
        while c < row.len() {
            let bright = row[c] > threshold;
            let s = c;
            // Skip whole 64-byte chunks of one class, then 8-byte ones, then bytes: a chunk is all bright when
            // its minimum is, all dark when its maximum is (u8 min/max vectorise).
            let whole = |chunk: &[u8]| {
                if bright {
                    chunk.iter().fold(u8::MAX, |m, &v| m.min(v)) > threshold
                } else {
                    chunk.iter().fold(0, |m, &v| m.max(v)) <= threshold
                }
            };
            while row.get(c..c + 64).is_some_and(whole) {
                c += 64;
            }
            // The chunk with the run's end: 8 bytes at a time up to it, then bytes.
            while row.get(c..c + 8).is_some_and(whole) {
                c += 8;
            }
            while c < row.len() && (row[c] > threshold) == bright {
                c += 1;
            }
            if (bright && want_bright) || (!bright && want_dark) {
                runs.push(Run {
                    row: r,
                    start: roi.x0 + s as u32,
                    end: roi.x0 + c as u32,
                    bright,
                });
            }
        }
    }
    row_start.push(runs.len());
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for ri in 1..roi.height as usize {
        let (prev, cur) = (row_start[ri - 1]..row_start[ri], row_start[ri]..row_start[ri + 1]);
        let mut j = prev.start;
        for i in cur {
            let run = runs[i];
            while j < prev.end && runs[j].end <= run.start {
                j += 1;
            }
            let mut k = j;
            while k < prev.end && runs[k].start < run.end {
                if runs[k].bright == run.bright {
                    let (a, b) = (find(&mut parent, i as u32), find(&mut parent, k as u32));
                    if a != b {
                        parent[a.max(b) as usize] = a.min(b);
                    }
                }
                k += 1;
            }
        }
    }
    // Compact labels and gather per-blob rows (runs are in row-major order).
    let mut label = vec![u32::MAX; runs.len()];
    let mut blobs: Vec<Blob> = Vec::new();
    let x_last = roi.x0 + roi.width;
    let y_last = roi.y0 + roi.height - 1;
    for (i, &run) in runs.iter().enumerate() {
        let root = find(&mut parent, i as u32) as usize;
        if label[root] == u32::MAX {
            label[root] = blobs.len() as u32;
            blobs.push(Blob {
                bright: run.bright,
                area: 0.0,
                touches_border: false,
                rows: Vec::new(),
            });
        }
        let b = &mut blobs[label[root] as usize];
        b.area += f64::from(run.end - run.start);
        if run.start == roi.x0 || run.end == x_last || run.row == roi.y0 || run.row == y_last {
            b.touches_border = true;
        }
        match b.rows.last_mut() {
            Some(last) if last.0 == run.row => {
                last.1 = last.1.min(run.start);
                last.2 = last.2.max(run.end);
            }
            _ => b.rows.push((run.row, run.start, run.end)),
        }
    }
    blobs.retain(|b| b.area >= min_area);
    blobs
}

/// A scored blob.
#[derive(Debug, Clone)]
struct Candidate {
    bright: bool,
    area: f64,
    score: f64,
    corners: Vec<Vector2<f64>>,
}

#[inline]
fn cross(o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Convex hull of the blob's pixel squares: Andrew's monotone chain on the points ordered
/// by (y, x), which the rows give without sorting (at each horizontal pixel border only the
/// leftmost and rightmost square corners matter).
fn blob_hull(blob: &Blob) -> Vec<Vector2<f64>> {
    let mut pts: Vec<Vector2<f64>> = Vec::with_capacity(2 * blob.rows.len() + 2);
    let mut prev: Option<(u32, u32)> = None;
    for &(r, s, e) in &blob.rows {
        let (lo, hi) = match prev {
            Some((ps, pe)) => (s.min(ps), e.max(pe)),
            None => (s, e),
        };
        let y = f64::from(r) - 0.5;
        pts.push(Vector2::new(f64::from(lo) - 0.5, y));
        if hi > lo {
            pts.push(Vector2::new(f64::from(hi) - 0.5, y));
        }
        prev = Some((s, e));
    }
    if let (Some((ps, pe)), Some(&(r, _, _))) = (prev, blob.rows.last()) {
        let y = f64::from(r) + 0.5;
        pts.push(Vector2::new(f64::from(ps) - 0.5, y));
        pts.push(Vector2::new(f64::from(pe) - 0.5, y));
    }
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(64);
    for p in pts.iter().chain(pts.iter().rev().skip(1)) {
        while hull.len() >= 2 && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) >= 0.0 {
            hull.pop();
        }
        hull.push(*p);
    }
    hull.pop();
    hull
}

fn polygon_area(p: &[Vector2<f64>]) -> f64 {
    crate::render::signed_area(p).abs()
}

/// Distance of `v` from the chord of its neighbours `a`, `b`.
fn corner_height(a: &Vector2<f64>, v: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let base = (b - a).norm();
    if base <= 0.0 {
        return (v - a).norm();
    }
    cross(a, b, v).abs() / base
}

/// `k` vertices of a convex polygon spanning a large inscribed polygon: Visvalingam–Whyatt
/// (drop the vertex of smallest triangle area until `k` remain), then coordinate ascent on
/// the area (move each chosen vertex to the polygon vertex between its chosen neighbours
/// that lies farthest from their chord), which puts the corners on the extreme points even
/// where the greedy pass dropped a corner among a cluster of close vertices.
fn reduce_polygon(poly: &[Vector2<f64>], k: usize) -> Vec<Vector2<f64>> {
    let n = poly.len();
    if n <= k {
        return poly.to_vec();
    }
    let mut idx: Vec<usize> = (0..n).collect();
    while idx.len() > k {
        let m = idx.len();
        let mut min = (f64::INFINITY, 0usize);
        for i in 0..m {
            let a = cross(&poly[idx[(i + m - 1) % m]], &poly[idx[i]], &poly[idx[(i + 1) % m]]).abs();
            if a < min.0 {
                min = (a, i);
            }
        }
        idx.remove(min.1);
    }
    for _round in 0..10 {
        let mut moved = false;
        for j in 0..k {
            let (a, b) = (idx[(j + k - 1) % k], idx[(j + 1) % k]);
            let (pa, pb) = (poly[a], poly[b]);
            let mut best = (cross(&pa, &pb, &poly[idx[j]]).abs(), idx[j]);
            let mut i = (a + 1) % n;
            while i != b {
                let h = cross(&pa, &pb, &poly[i]).abs();
                if h > best.0 + 1e-9 {
                    best = (h, i);
                }
                i = (i + 1) % n;
            }
            if best.1 != idx[j] {
                idx[j] = best.1;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    idx.iter().map(|&i| poly[i]).collect()
}

fn segment_distance(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

fn evaluate_blob(blob: &Blob) -> Candidate {
    let hull = blob_hull(blob);
    let mut cand = Candidate {
        bright: blob.bright,
        area: blob.area,
        score: 0.0,
        corners: Vec::new(),
    };
    if hull.len() < 6 {
        return cand;
    }
    let hull_area = polygon_area(&hull);
    let six = reduce_polygon(&hull, 6);
    let size = hull_area.sqrt();
    let d6 = hull
        .iter()
        .map(|v| {
            (0..6)
                .map(|i| segment_distance(v, &six[i], &six[(i + 1) % 6]))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    let h_min = (0..6)
        .map(|i| corner_height(&six[(i + 5) % 6], &six[i], &six[(i + 1) % 6]))
        .fold(f64::INFINITY, f64::min);
    let solidity = blob.area / hull_area.max(1e-12);
    let perimeter: f64 = (0..6).map(|i| (six[(i + 1) % 6] - six[i]).norm()).sum();
    let shortest = (0..6)
        .map(|i| (six[(i + 1) % 6] - six[i]).norm())
        .fold(f64::INFINITY, f64::min);
    // Mean gap between the hull and the six-corner polygon: ~0.1–0.3 px for a hexagon,
    // 0.09 R for a circle of radius R. The largest gap allows for the corners.
    let gap = (hull_area - polygon_area(&six)) / perimeter.max(1e-12);
    let fit_mean = 1.0 / (1.0 + (gap / (1.0 + 0.003 * size)).powi(4));
    let fit_max = 1.0 / (1.0 + (d6 / (3.0 + 0.02 * size)).powi(4));
    // The sub-pixel fit needs sides of ~10 px and more.
    let long_enough = ((shortest - 6.0) / 4.0).clamp(0.0, 1.0);
    // Spurious corners (a side split in two) stand out by at most ~1.5 px at any size.
    let corner = ((h_min - 1.5) / 2.0).clamp(0.0, 1.0);
    let solid = ((solidity - 0.8) / 0.15).clamp(0.0, 1.0);
    cand.score = fit_mean * fit_max * corner * solid * long_enough;
    cand.corners = six;
    cand
}

/// For a blob touching the border: its outline corners (vertices whose removal would cut
/// more than 1.5 px) and which of them lie on the ROI border, when it looks like a
/// clipped convex target (solid, 5–9 corners, at least one on the border).
fn clipped_outline(blob: &Blob, roi: &Rect) -> Option<(Vec<Vector2<f64>>, Vec<usize>)> {
    let hull = blob_hull(blob);
    if hull.len() < 5 {
        return None;
    }
    if blob.area / polygon_area(&hull).max(1e-12) < 0.85 {
        return None;
    }
    let mut p = hull;
    while p.len() > 3 {
        let n = p.len();
        let (h, i) = (0..n)
            .map(|i| (corner_height(&p[(i + n - 1) % n], &p[i], &p[(i + 1) % n]), i))
            .fold((f64::INFINITY, 0), |m, x| if x.0 < m.0 { x } else { m });
        if h > 1.5 {
            break;
        }
        p.remove(i);
    }
    let (x0, y0) = (f64::from(roi.x0) - 0.5, f64::from(roi.y0) - 0.5);
    let (x1, y1) = (x0 + f64::from(roi.width), y0 + f64::from(roi.height));
    let on: Vec<usize> = p
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            (v.x - x0).abs() < 1.01 || (v.x - x1).abs() < 1.01 || (v.y - y0).abs() < 1.01 || (v.y - y1).abs() < 1.01
        })
        .map(|(i, _)| i)
        .collect();
    if (5..=9).contains(&p.len()) && !on.is_empty() {
        Some((p, on))
    } else {
        None
    }
}

/// Counter-clockwise on the screen (negative shoelace sum), starting at the topmost corner.
fn order_corners(mut c: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    if crate::render::signed_area(&c) > 0.0 {
        c.reverse();
    }
    let start = (0..c.len())
        .min_by(|&a, &b| c[a].y.total_cmp(&c[b].y).then(c[a].x.total_cmp(&c[b].x)))
        .unwrap_or(0);
    c.rotate_left(start);
    c
}

/// A line `n · p = c` with unit normal `n` pointing out of the target.
#[derive(Debug, Clone, Copy)]
struct Line {
    n: Vector2<f64>,
    c: f64,
}

impl Line {
    fn through(a: &Vector2<f64>, b: &Vector2<f64>, inside: &Vector2<f64>) -> Self {
        let d = (b - a).try_normalize(1e-12).unwrap_or(Vector2::x());
        let mut n = Vector2::new(d.y, -d.x);
        if n.dot(&(inside - a)) > 0.0 {
            n = -n;
        }
        Line { n, c: n.dot(a) }
    }
    #[inline]
    fn dist(&self, p: &Vector2<f64>) -> f64 {
        self.n.dot(p) - self.c
    }
    fn intersect(&self, o: &Line) -> Option<Vector2<f64>> {
        let m = Matrix2::new(self.n.x, self.n.y, o.n.x, o.n.y);
        let det = m.determinant();
        if det.abs() < 1e-9 {
            return None;
        }
        m.try_inverse().map(|inv| inv * Vector2::new(self.c, o.c))
    }
}

/// Where the pixels of one side are taken from.
#[derive(Debug, Clone, Copy)]
struct Sampler<'a> {
    image: &'a GrayImage,
    roi: &'a Rect,
}

/// Which pixels of a side to take: the band `|t| ≤ band` around the line, inside both
/// neighbouring sides by at least `clear` px, every `stride`-th column (or row) so that at
/// most `max_lines` are used.
#[derive(Debug, Clone, Copy)]
struct Band {
    band: f64,
    clear: f64,
    max_lines: usize,
}

/// One sampled pixel: its centre, grey level and index in the image buffer.
#[derive(Debug, Clone, Copy)]
struct Sample {
    p: Vector2<f64>,
    g: f64,
    index: usize,
}

/// `x.floor() as i64` without the libm call (no SSE4.1 `roundsd` on baseline x86-64).
#[inline(always)]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if t as f64 > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `x.ceil() as i64` without the libm call.
#[inline(always)]
fn ceil_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) < x {
        t.saturating_add(1)
    } else {
        t
    }
}

/// Narrows the steps `j ∈ [lo, hi]` to those with `v0 + j·dv ≤ bound` (a linear condition
/// holds on an interval of steps; `inv_dv` = 1/dv).
#[inline(always)]
fn steps_within(v0: f64, dv: f64, inv_dv: f64, bound: f64, lo: &mut i64, hi: &mut i64) {
    let room = bound - v0;
    if dv > 0.0 {
        *hi = (*hi).min(floor_i64(room * inv_dv));
    } else if dv < 0.0 {
        *lo = (*lo).max(ceil_i64(room * inv_dv));
    } else if !(room >= 0.0) {
        *hi = -1;
    }
}

impl Sampler<'_> {
    /// The pixels (centre, grey level) of side `i` (from corner i to corner i + 1) within
    /// the ROI, one pixel in from its edge so that gradients exist.
    fn side(&self, lines: &[Line; 6], corners: &[Vector2<f64>], i: usize, b: Band, out: &mut Vec<Sample>) {
        out.clear();
        let (image, roi) = (self.image, self.roi);
        let line = lines[i];
        let (prev, next) = (lines[(i + 5) % 6], lines[(i + 1) % 6]);
        let (pa, pb) = (corners[i], corners[(i + 1) % 6]);
        let w = image.width as usize;
        let horizontal = line.n.y.abs() >= line.n.x.abs();
        let lo = pa.inf(&pb).add_scalar(-b.band - 1.0);
        let hi = pa.sup(&pb).add_scalar(b.band + 1.0);
        let (x_lo, x_hi) = (i64::from(roi.x0) + 1, i64::from(roi.x0 + roi.width) - 2);
        let (y_lo, y_hi) = (i64::from(roi.y0) + 1, i64::from(roi.y0 + roi.height) - 2);
        // Outer loop along the side (columns for a more horizontal side, else rows).
        let (o_lo, o_hi, n_main, n_other) = if horizontal {
            (floor_i64(lo.x).max(x_lo), ceil_i64(hi.x).min(x_hi), line.n.y, line.n.x)
        } else {
            (floor_i64(lo.y).max(y_lo), ceil_i64(hi.y).min(y_hi), line.n.x, line.n.y)
        };
        if o_hi < o_lo {
            return;
        }
        let count = (o_hi - o_lo + 1) as usize;
        let stride = pick_stride(count.div_ceil(b.max_lines.max(1)).max(1), (n_other / n_main).abs());
        let half = b.band / n_main.abs();
        let (i_lo, i_hi) = if horizontal { (y_lo, y_hi) } else { (x_lo, x_hi) };
        // Steps of the three signed distances from one pixel of a cross-section to the next.
        let along = |l: &Line| if horizontal { l.n.y } else { l.n.x };
        let (dt, dtp, dtn) = (along(&line), along(&prev), along(&next));
        let (inv_dt, inv_dtp, inv_dtn) = (1.0 / dt, 1.0 / dtp, 1.0 / dtn);
        for o in (o_lo..=o_hi).step_by(stride) {
            let of = o as f64;
            let mid = (line.c - n_other * of) / n_main;
            // Whole cross-sections only: a column cut by a neighbouring side would sample
            // the edge profile asymmetrically, and any mismatch between the model's and the
            // image's profile would then tilt the line.
            let on_line = if horizontal {
                Vector2::new(of, mid)
            } else {
                Vector2::new(mid, of)
            };
            let ends = [on_line + line.n * b.band, on_line - line.n * b.band];
            if ends.iter().any(|e| prev.dist(e) > -b.clear || next.dist(e) > -b.clear) {
                continue;
            }
            let a0 = floor_i64(mid - half).max(i_lo);
            let a1 = ceil_i64(mid + half).min(i_hi);
            if a1 < a0 {
                continue;
            }
            // The three signed distances are linear along the cross-section, so each
            // condition holds on an interval of it: the pixels taken are their intersection.
            let first = if horizontal {
                Vector2::new(of, a0 as f64)
            } else {
                Vector2::new(a0 as f64, of)
            };
            let (t, tp, tn) = (line.dist(&first), prev.dist(&first), next.dist(&first));
            let (mut lo, mut hi) = (0i64, a1 - a0);
            steps_within(t, dt, inv_dt, b.band, &mut lo, &mut hi);
            steps_within(-t, -dt, -inv_dt, b.band, &mut lo, &mut hi);
            steps_within(tp, dtp, inv_dtp, -b.clear, &mut lo, &mut hi);
            steps_within(tn, dtn, inv_dtn, -b.clear, &mut lo, &mut hi);
            if hi < lo {
                continue;
            }
            let (step, index0) = if horizontal {
                (w, a0 as usize * w + o as usize)
            } else {
                (1, o as usize * w + a0 as usize)
            };
            out.reserve((hi - lo + 1) as usize);
            for j in lo..=hi {
                let inner = (a0 + j) as f64;
                let index = index0 + j as usize * step;
                let Some(&g) = image.data.get(index) else {
                    continue;
                };
                let p = if horizontal {
                    Vector2::new(of, inner)
                } else {
                    Vector2::new(inner, of)
                };
                out.push(Sample {
                    p,
                    g: f64::from(g),
                    index,
                });
            }
        }
    }
}

/// A subsampling stride ≥ `min` (columns or rows) whose step of the edge's sub-pixel phase,
/// `frac(stride · slope)`, is nearest a golden-ratio fraction: the sampled cross-sections
/// then cover all phases evenly. With a stride that makes the phase step nearly 0 (e.g.
/// 3 for a slope of 1/3), every sample sees the edge at the same phase and any small
/// phase-dependent mismatch of the edge model (e.g. a sampled blur kernel in the image)
/// no longer averages out.
fn pick_stride(min: usize, slope: f64) -> usize {
    if min <= 1 {
        return 1;
    }
    let badness = |s: usize| {
        let beta = (s as f64 * slope).fract();
        (beta - 0.381_966).abs().min((beta - 0.618_034).abs())
    };
    (min..min + 4)
        .min_by(|&a, &b| badness(a).total_cmp(&badness(b)))
        .unwrap_or(min)
}

fn corners_of(lines: &[Line; 6]) -> Option<Vec<Vector2<f64>>> {
    (0..6).map(|i| lines[(i + 5) % 6].intersect(&lines[i])).collect()
}

fn refine_corners(
    image: &GrayImage,
    roi: &Rect,
    coarse: &[Vector2<f64>],
    inside_bright: bool,
    method: Subpixel,
    options: &DetectOptions,
) -> Result<(Vec<Vector2<f64>>, Vec<SideFit>)> {
    let centre = coarse.iter().sum::<Vector2<f64>>() / 6.0;
    let mut lines: [Line; 6] = std::array::from_fn(|i| Line::through(&coarse[i], &coarse[(i + 1) % 6], &centre));
    let mut corners = coarse.to_vec();
    let mut buf = Vec::new();
    let sampler = Sampler { image, roi };
    let sign = if inside_bright { 1.0 } else { -1.0 };
    let mut fits = [SideFit {
        residual_rms: 0.0,
        blur_sigma: 0.0,
        inside_level: 0.0,
        outside_level: 0.0,
        samples: 0,
        length_px: 0.0,
    }; 6];
    // Gradient lines on a subsample: as the result, two passes of 48 lines (the second on
    // the window of the first's lines); as the start of the edge-model fit, whose first pass
    // has a band of ±3.6 px and a blur to fit anyway, one pass of 24 lines (same vertex
    // accuracy in the tests, 12 % fewer instructions per detection).
    let (gradient_passes, gradient_lines) = if method == Subpixel::EdgeModel {
        (1, 24)
    } else {
        (2, 48)
    };
    for pass in 0..gradient_passes {
        let width = if pass == 0 { 3.0 } else { 2.5 };
        let band = Band {
            band: width,
            clear: width + options.corner_margin_px,
            max_lines: gradient_lines,
        };
        for i in 0..6 {
            sampler.side(&lines, &corners, i, band, &mut buf);
            let Some((l, fit)) = gradient_line(image, &buf, &lines[i], sign) else {
                return Err(side_error(i, &corners, buf.len(), roi));
            };
            lines[i] = l;
            fits[i] = fit;
        }
        corners = corners_of(&lines).ok_or_else(|| not_converged("parallel neighbouring sides"))?;
    }
    if method == Subpixel::EdgeModel {
        let mut sigma = [0.7f64; 6];
        let mut levels: [Option<(f64, f64)>; 6] = [None; 6];
        // Coarse to fine. The band and the corner clearance depend on the blur, which is
        // not known yet: a first pass on a quarter of the lines (24) fits the blur, the
        // levels and the line (to ~0.01 px) at a quarter of the cost; then up to 96 lines
        // across each side (the noise limit is a few thousandths of a pixel) start from
        // there and converge in a few steps. Another full pass runs only when the fitted
        // blur is far from the one its band was chosen for.
        for pass in 0..3 {
            let max_lines = if pass == 0 { 24 } else { 96 };
            let assumed = sigma;
            let mut new_lines = lines;
            for i in 0..6 {
                let sg = sigma[i].clamp(0.0, 3.0);
                let band = Band {
                    band: 1.5 + 3.0 * sg,
                    clear: std::f64::consts::FRAC_1_SQRT_2 + 3.5 * sg + options.corner_margin_px,
                    max_lines,
                };
                sampler.side(&lines, &corners, i, band, &mut buf);
                if buf.len() < 12 {
                    return Err(side_error(i, &corners, buf.len(), roi));
                }
                let fit = fit_edge_model(
                    &buf,
                    &lines[i],
                    sg,
                    levels[i],
                    sign,
                    options.max_iterations,
                    ACCEPT_STEP_PX,
                )
                .ok_or_else(|| not_converged("the edge-model fit of a side"))?;
                new_lines[i] = fit.line;
                sigma[i] = fit.sigma;
                levels[i] = Some((fit.inside, fit.outside));
                fits[i] = SideFit {
                    residual_rms: fit.rms,
                    blur_sigma: fit.sigma,
                    inside_level: fit.inside,
                    outside_level: fit.outside,
                    samples: buf.len(),
                    length_px: 0.0,
                };
            }
            lines = new_lines;
            corners = corners_of(&lines).ok_or_else(|| not_converged("parallel neighbouring sides"))?;
            if pass > 0 && sigma.iter().zip(&assumed).all(|(a, b)| (a - b).abs() < 0.25) {
                break;
            }
        }
    }
    // A refined corner far from the coarse one means the fit ran away.
    let size = polygon_area(coarse).sqrt();
    for (i, (c, k)) in corners.iter().zip(coarse).enumerate() {
        // (At an obtuse corner the hull vertex can sit a few px along a side.)
        if !(c.x.is_finite() && c.y.is_finite()) || (c - k).norm() > 3.0 + 0.15 * size {
            return Err(Error::NotConverged {
                what: "sub-pixel corner refinement",
                reason: format!(
                    "corner {i} moved from ({:.2}, {:.2}) to ({:.2}, {:.2})",
                    k.x, k.y, c.x, c.y
                ),
            });
        }
    }
    for (i, f) in fits.iter_mut().enumerate() {
        f.length_px = (corners[(i + 1) % 6] - corners[i]).norm();
    }
    Ok((corners, fits.to_vec()))
}

fn not_converged(reason: &str) -> Error {
    Error::NotConverged {
        what: "sub-pixel corner refinement",
        reason: reason.to_string(),
    }
}

/// Too few pixels to fit a side: near the border it is a clipped target.
fn side_error(i: usize, corners: &[Vector2<f64>], got: usize, roi: &Rect) -> Error {
    let (a, b) = (corners[i], corners[(i + 1) % 6]);
    let near = |p: &Vector2<f64>| {
        p.x < f64::from(roi.x0) + 3.0
            || p.y < f64::from(roi.y0) + 3.0
            || p.x > f64::from(roi.x0 + roi.width) - 4.0
            || p.y > f64::from(roi.y0 + roi.height) - 4.0
    };
    let on: Vec<usize> = [i, (i + 1) % 6].into_iter().filter(|&k| near(&corners[k])).collect();
    if on.is_empty() {
        Error::NotConverged {
            what: "sub-pixel corner refinement",
            reason: format!(
                "side {i} from ({:.1}, {:.1}) to ({:.1}, {:.1}) has only {got} usable pixels (too short)",
                a.x, a.y, b.x, b.y
            ),
        }
    } else {
        Error::Clipped {
            what: "hexagon",
            detail: format!(
                "side {i} from ({:.1}, {:.1}) to ({:.1}, {:.1}) runs along the border ({got} usable pixels)",
                a.x, a.y, b.x, b.y
            ),
            vertices: on,
        }
    }
}

/// Gradient-weighted total-least-squares line through the band's pixel centres; the
/// weight is the squared gradient along the normal when it has the target's sign.
fn gradient_line(image: &GrayImage, pixels: &[Sample], line: &Line, sign: f64) -> Option<(Line, SideFit)> {
    let w = image.width as usize;
    // The sampler keeps one pixel in from the ROI's (and so the image's) edge.
    let at = |i: usize| f64::from(image.data.get(i).copied().unwrap_or(0));
    let mut sw = 0.0;
    let mut mean = Vector2::zeros();
    let mut weights = Vec::with_capacity(pixels.len());
    for &Sample { p, index: i, .. } in pixels {
        let g = Vector2::new(at(i + 1) - at(i - 1), at(i + w) - at(i - w)) * 0.5;
        // Inside brighter: the grey level falls outward, so g · n < 0.
        let gn = -sign * g.dot(&line.n);
        let wt = if gn > 0.0 { gn * gn } else { 0.0 };
        weights.push(wt);
        sw += wt;
        mean += p * wt;
    }
    if sw <= 0.0 || pixels.len() < 6 {
        return None;
    }
    mean /= sw;
    let mut cov = Matrix2::zeros();
    for (s, wt) in pixels.iter().zip(&weights) {
        let d = s.p - mean;
        cov += d * d.transpose() * *wt;
    }
    let eig = cov.symmetric_eigen();
    let k = if eig.eigenvalues[0] < eig.eigenvalues[1] { 0 } else { 1 };
    let mut n = eig.eigenvectors.column(k).into_owned();
    if n.dot(&line.n) < 0.0 {
        n = -n;
    }
    let rms = (eig.eigenvalues[k].max(0.0) / sw).sqrt();
    Some((
        Line { n, c: n.dot(&mean) },
        SideFit {
            residual_rms: rms,
            blur_sigma: 0.0,
            inside_level: 0.0,
            outside_level: 0.0,
            samples: pixels.len(),
            length_px: 0.0,
        },
    ))
}

/// Nodes per unit of z in [`NormalTable`].
const NORMAL_NODES_PER_UNIT: f64 = 32.0;
/// Φ's tails beyond this many σ are cut (0 or 1 exactly).
const NORMAL_CUT: f64 = 7.0;
/// Intervals of [`NormalTable`] on [−7, 7].
const NORMAL_INTERVALS: usize = 448;

/// Φ and φ of the standard normal on z ∈ [−7, 7] every 1/32, for cubic Hermite
/// interpolation: per node (Φ, hφ, φ, hφ') with h = 1/32 and φ' = −zφ, so that both are
/// interpolated with their exact derivatives. The interpolation error is at most
/// h⁴/384 · max|Φ⁗| ≈ 3.4e-9 for Φ (and 3e-9 for φ), well below the 1.5e-7 of the
/// Abramowitz & Stegun 7.1.26 formula it replaces, at a third of its cost (no
/// exponential, no division: those were over a third of a blurred frame's detection).
#[derive(Debug)]
struct NormalTable {
    nodes: Vec<[f64; 4]>,
}

/// Built on first use from libm's `erfc` and `exp` (correctly rounded to ~1 ulp).
static NORMAL: std::sync::LazyLock<NormalTable> = std::sync::LazyLock::new(|| {
    let h = 1.0 / NORMAL_NODES_PER_UNIT;
    let nodes = (0..=NORMAL_INTERVALS)
        .map(|i| {
            let z = -NORMAL_CUT + i as f64 * h;
            let cdf = 0.5 * libm::erfc(-z * std::f64::consts::FRAC_1_SQRT_2);
            let pdf = libm::exp(-0.5 * z * z) * 0.398_942_280_401_432_7;
            [cdf, h * pdf, pdf, -h * z * pdf]
        })
        .collect();
    NormalTable { nodes }
});

impl NormalTable {
    /// (Φ(z), φ(z)) of the standard normal for z = y/σ; tails beyond 7σ are cut.
    #[inline(always)]
    fn smooth_step(&self, y: f64, inv_sigma: f64) -> (f64, f64) {
        let z = y * inv_sigma;
        if z < -NORMAL_CUT {
            return (0.0, 0.0);
        }
        if z > NORMAL_CUT {
            return (1.0, 0.0);
        }
        let u = (z + NORMAL_CUT) * NORMAL_NODES_PER_UNIT;
        // u ∈ [0, 448]: the cast is the floor (to i32: one instruction, where a cast to
        // usize needs a fix-up for the unsigned range); z = 7 exactly uses the last interval.
        let i = (u as i32).min(NORMAL_INTERVALS as i32 - 1) as usize;
        let f = u - i as f64;
        let (Some(n0), Some(n1)) = (self.nodes.get(i), self.nodes.get(i + 1)) else {
            return (if z > 0.0 { 1.0 } else { 0.0 }, 0.0);
        };
        // Cubic Hermite basis on [0, 1].
        let f2 = f * f;
        let f3 = f2 * f;
        let h01 = 3.0 * f2 - 2.0 * f3;
        let h00 = 1.0 - h01;
        let h10 = f3 - 2.0 * f2 + f;
        let h11 = f3 - f2;
        (
            h00 * n0[0] + h10 * n0[1] + h01 * n1[0] + h11 * n1[1],
            h00 * n0[2] + h10 * n0[3] + h01 * n1[2] + h11 * n1[3],
        )
    }
}

/// [`edge_profile_in`] with the shared table.
#[cfg(test)]
fn edge_profile(x: f64, a: f64, w: f64, sigma: f64) -> (f64, f64, f64) {
    edge_profile_in(&NORMAL, x, a, w, sigma)
}

/// The edge profile F(x) = P(U_a + U_w + σZ ≤ x) and its derivatives dF/dx and dF/d(σ²)
/// (see the module documentation), for box widths `a ≥ w ≥ 0`; `table` is [`NORMAL`],
/// fetched once per pass over the pixels.
#[inline(always)]
fn edge_profile_in(table: &NormalTable, x: f64, a: f64, w: f64, sigma: f64) -> (f64, f64, f64) {
    let h1 = 0.5 * (a + w);
    let h2 = 0.5 * (a - w);
    if sigma < 1e-6 {
        let q = |y: f64| if y > 0.0 { 0.5 * y * y } else { 0.0 };
        let p = |y: f64| y.max(0.0);
        let s = |y: f64| {
            if y > 0.0 {
                1.0
            } else if y < 0.0 {
                0.0
            } else {
                0.5
            }
        };
        if w < 1e-3 {
            let f = (p(x + h1) - p(x - h1)) / a;
            let d = (s(x + h1) - s(x - h1)) / a;
            return (f, d, 0.0);
        }
        let norm = 1.0 / (a * w);
        let f = (q(x + h1) - q(x + h2) - q(x - h2) + q(x - h1)) * norm;
        let d = (p(x + h1) - p(x + h2) - p(x - h2) + p(x - h1)) * norm;
        let v = 0.5 * (s(x + h1) - s(x + h2) - s(x - h2) + s(x - h1)) * norm;
        return (f, d, v);
    }
    let inv = 1.0 / sigma;
    // For each offset: (S, P, Q) of y = x + offset.
    let spq = |y: f64| {
        let (s, phi) = table.smooth_step(y, inv);
        let p = y * s + sigma * phi;
        let q = 0.5 * ((y * y + sigma * sigma) * s + y * sigma * phi);
        (s, p, q, phi * inv)
    };
    if w < 1e-3 {
        let (s1, p1, _, g1) = spq(x + h1);
        let (s2, p2, _, g2) = spq(x - h1);
        return ((p1 - p2) / a, (s1 - s2) / a, 0.5 * (g1 - g2) / a);
    }
    let norm = 1.0 / (a * w);
    let (s1, p1, q1, _) = spq(x + h1);
    let (s2, p2, q2, _) = spq(x + h2);
    let (s3, p3, q3, _) = spq(x - h2);
    let (s4, p4, q4, _) = spq(x - h1);
    (
        (q1 - q2 - q3 + q4) * norm,
        (p1 - p2 - p3 + p4) * norm,
        0.5 * (s1 - s2 - s3 + s4) * norm,
    )
}

#[derive(Debug, Clone, Copy)]
struct EdgeFit {
    line: Line,
    sigma: f64,
    inside: f64,
    outside: f64,
    rms: f64,
    /// Passes over the pixels (what the tests check the early stop against).
    #[cfg_attr(not(test), allow(dead_code))]
    evals: usize,
}

/// A Gauss-Newton step that moves the line by less than this (px) is the last one.
const ACCEPT_STEP_PX: f64 = 0.05;

/// Gauss-Newton on (rotation α about the band's centre, offset δ, σ², inside level,
/// outside level) of the blurred-edge model. Each iteration is one pass over the pixels
/// (cost, gradient and normal matrix together); a step that raises the cost is halved.
fn fit_edge_model(
    pixels: &[Sample],
    start: &Line,
    sigma0: f64,
    levels0: Option<(f64, f64)>,
    sign: f64,
    max_iterations: usize,
    accept_step_px: f64,
) -> Option<EdgeFit> {
    let n_px = pixels.len() as f64;
    let mid = pixels.iter().map(|s| s.p).sum::<Vector2<f64>>() / n_px;
    let n0 = start.n;
    let m0 = mid - n0 * start.dist(&mid);
    let levels = levels0.unwrap_or_else(|| {
        // Levels from the pixels well inside / outside the line.
        let (mut si, mut ni, mut so, mut no) = (0.0, 0.0, 0.0, 0.0);
        for &Sample { p, g, .. } in pixels {
            let t = n0.dot(&(p - m0));
            if t < -1.5 {
                si += g;
                ni += 1.0;
            } else if t > 1.5 {
                so += g;
                no += 1.0;
            }
        }
        let default_in = if sign > 0.0 { 255.0 } else { 0.0 };
        (
            if ni > 0.0 { si / ni } else { default_in },
            if no > 0.0 { so / no } else { 255.0 - default_in },
        )
    });
    let mut cur = EdgeParams {
        n: n0,
        m: m0,
        v: sigma0 * sigma0,
        fin: levels.0,
        fout: levels.1,
    };
    // The last evaluated point that lowered the cost, and the step taken from it.
    let mut base: Option<(EdgeParams, f64, SVector<f64, 5>)> = None;
    let mut best = (cur, f64::INFINITY);
    let mut halvings = 0;
    let mut steps = 0;
    let mut evals = 0;
    for _ in 0..max_iterations + 7 {
        evals += 1;
        let (cost, jtj, jtr) = normal_equations(pixels, &cur);
        if !cost.is_finite() {
            return None;
        }
        if let Some((b, bcost, step)) = base {
            if cost > bcost {
                halvings += 1;
                if halvings > 6 {
                    break;
                }
                let half = step * 0.5;
                cur = b.apply(&half);
                base = Some((b, bcost, half));
                continue;
            }
        }
        if cost < best.1 {
            best = (cur, cost);
        }
        halvings = 0;
        if steps == max_iterations {
            break;
        }
        let mut a = jtj;
        for k in 0..5 {
            a[(k, k)] = a[(k, k)] * (1.0 + 1e-9) + 1e-12;
        }
        let step = a.cholesky()?.solve(&jtr);
        // How far the step moves the line (offset, or the end of a 100 px side).
        let line_step = step[1].abs().max((step[0] * 50.0).abs());
        // Converged: the line moves by less than 2e-4 px.
        if line_step < 2e-4 {
            break;
        }
        // Near the optimum the Gauss-Newton model is accurate: once the blur has settled
        // (σ² moves by < 0.01, or sits at its bound 0) a step of a few hundredths of a pixel
        // leaves the next one below ~1e-4 px, so a step that small is taken without the
        // pass over the pixels that would only confirm it; its cost is the model's
        // prediction |r − Jδ|² = cost − δᵀJᵀr. (While σ² still moves, the line follows it:
        // a 0.02 px step with σ² moving by 0.17 was followed by one of 2e-3 px.)
        let blur_step = (cur.v + step[2]).clamp(0.0, 9.0) - cur.v;
        if line_step < accept_step_px && blur_step.abs() < 0.01 {
            best = (cur.apply(&step), (cost - step.dot(&jtr)).max(0.0));
            break;
        }
        base = Some((cur, cost, step));
        cur = cur.apply(&step);
        steps += 1;
    }
    let (p, cost) = best;
    Some(EdgeFit {
        line: Line {
            n: p.n,
            c: p.n.dot(&p.m),
        },
        sigma: p.v.max(0.0).sqrt(),
        inside: p.fin,
        outside: p.fout,
        rms: (cost / n_px.max(1.0)).sqrt(),
        evals,
    })
}

/// Parameters of one side's edge model: outward normal, a point on the line, σ², levels.
#[derive(Debug, Clone, Copy)]
struct EdgeParams {
    n: Vector2<f64>,
    m: Vector2<f64>,
    v: f64,
    fin: f64,
    fout: f64,
}

impl EdgeParams {
    fn apply(&self, step: &SVector<f64, 5>) -> Self {
        let u = Vector2::new(-self.n.y, self.n.x);
        let (sa, ca) = step[0].sin_cos();
        let n = self.n * ca + u * sa;
        Self {
            n,
            m: self.m + n * step[1],
            v: (self.v + step[2]).clamp(0.0, 9.0),
            fin: self.fin + step[3],
            fout: self.fout + step[4],
        }
    }
}

/// Sum of squared residuals, JᵀJ and Jᵀr of the edge model at `p`.
fn normal_equations(pixels: &[Sample], p: &EdgeParams) -> (f64, SMatrix<f64, 5, 5>, SVector<f64, 5>) {
    let (a, w) = box_widths(&p.n);
    let s = p.v.max(0.0).sqrt();
    let u = Vector2::new(-p.n.y, p.n.x);
    let e = p.fin - p.fout;
    // The 15 distinct entries of the symmetric JᵀJ, row by row of its upper triangle.
    let mut upper = [0.0f64; 15];
    let mut jtr = [0.0f64; 5];
    let mut cost = 0.0;
    // Beyond h₁ + 7σ from the line a pixel is wholly inside or outside (Φ's tails are cut
    // at 7σ, so the profile is exactly 0 or 1 there): its residual depends only on one level
    // (J = e₃ or e₄), and the profile need not be evaluated.
    let flat = 0.5 * (a + w) + NORMAL_CUT * s;
    let table: &NormalTable = &NORMAL;
    // (Row-major index of the level entries (3, 3) and (4, 4) in `upper`.)
    const IN_IN: usize = 12;
    const OUT_OUT: usize = 14;
    let (mut n_in, mut n_out) = (0.0, 0.0);
    for &Sample { p: q, g, .. } in pixels {
        let d = q - p.m;
        let t = p.n.dot(&d);
        if t.abs() > flat {
            let r = if t < 0.0 { g - p.fin } else { g - p.fout };
            cost += r * r;
            if t < 0.0 {
                jtr[3] += r;
                n_in += 1.0;
            } else {
                jtr[4] += r;
                n_out += 1.0;
            }
            continue;
        }
        let (cov, dens, dv) = edge_profile_in(table, -t, a, w, s);
        let r = g - (p.fout + e * cov);
        cost += r * r;
        // ∂I/∂t = −e·F'(−t); ∂t/∂α = along-side coordinate, ∂t/∂δ = −1.
        let j = [-e * dens * u.dot(&d), e * dens, e * dv, cov, 1.0 - cov];
        let mut k = 0;
        for a in 0..5 {
            jtr[a] += j[a] * r;
            for b in a..5 {
                upper[k] += j[a] * j[b];
                k += 1;
            }
        }
    }
    upper[IN_IN] += n_in;
    upper[OUT_OUT] += n_out;
    let mut jtj = SMatrix::<f64, 5, 5>::zeros();
    let mut k = 0;
    for a in 0..5 {
        for b in a..5 {
            jtj[(a, b)] = upper[k];
            jtj[(b, a)] = upper[k];
            k += 1;
        }
    }
    (cost, jtj, SVector::<f64, 5>::from(jtr))
}

#[inline]
fn box_widths(n: &Vector2<f64>) -> (f64, f64) {
    let (x, y) = (n.x.abs(), n.y.abs());
    if x >= y {
        (x, y)
    } else {
        (y, x)
    }
}

// ---------------------------------------------------------------------------------------
// Correspondence
// ---------------------------------------------------------------------------------------

/// Options of [`match_vertices`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchOptions {
    /// An expected camera pose (`ref_from_camera`, e.g. from the commanded base pose or the
    /// previous estimate) that decides between labellings of equal cost.
    pub prior_ref_from_camera: Option<Pose>,
    /// Labellings with `rms ≤ tie_ratio · best + tie_px` tie with the best.
    pub tie_ratio: f64,
    /// See `tie_ratio` (px).
    pub tie_px: f64,
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{render_polygons, render_target, RenderOptions};
    use crate::scene::{Scene, SceneRng};

    /// Renders a scene and returns (detection, per-vertex errors in px against the truth,
    /// matched by nearest neighbour).
    pub(crate) fn detect_scene(
        scene: &Scene,
        render: &RenderOptions,
        detect: &DetectOptions,
    ) -> Result<(Detection, Vec<f64>)> {
        let img = render_target(
            &scene.points,
            &scene.sensor,
            &scene.intrinsics,
            &scene.ref_from_camera,
            render,
        )?;
        let det = detect_hexagon(&img, detect)?;
        let errs = scene
            .pixels
            .iter()
            .map(|t| {
                det.vertices
                    .iter()
                    .map(|v| (v - t).norm())
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        Ok((det, errs))
    }

    fn rms(e: &[f64]) -> f64 {
        (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
    }

    fn opts(render_seed: u64, blur: f64, dark: bool) -> RenderOptions {
        RenderOptions {
            noise_sigma: 2.0,
            blur_sigma: blur,
            seed: render_seed,
            polarity: if dark { Polarity::Dark } else { Polarity::Bright },
            ..RenderOptions::default()
        }
    }

    /// Vertex RMS over scenes, both polarities alternating.
    fn rms_over(scenes: &[Scene], blur: f64, method: Subpixel) -> (f64, f64) {
        let mut all = Vec::new();
        for (k, s) in scenes.iter().enumerate() {
            let (_, e) = detect_scene(
                s,
                &opts(k as u64 + 100, blur, k % 2 == 1),
                &DetectOptions {
                    subpixel: method,
                    ..Default::default()
                },
            )
            .unwrap_or_else(|e| panic!("scene {k}: {e}"));
            all.extend(e);
        }
        (rms(&all), all.iter().cloned().fold(0.0, f64::max))
    }

    fn paper_scenes() -> Vec<Scene> {
        // View 2 (145°) is partly outside the image (see the clipped test).
        [0, 1, 3, 4].iter().map(|&i| Scene::paper(i).unwrap()).collect()
    }

    #[test]
    fn edge_profile_matches_exact_pixel_coverage_and_its_derivatives() {
        // σ = 0: F(−t) is the area of the pixel square inside the half-plane n·p ≤ c.
        for angle in [0.0f64, 0.2, 0.7, std::f64::consts::FRAC_PI_4, 1.3] {
            let n = Vector2::new(angle.cos(), angle.sin());
            let c = n.dot(&Vector2::new(10.3, 9.8));
            let u = Vector2::new(-n.y, n.x);
            // A big polygon whose one side is the line.
            let p0 = Vector2::new(10.3, 9.8) - u * 40.0;
            let p1 = Vector2::new(10.3, 9.8) + u * 40.0;
            let poly = vec![p0, p1, p1 - n * 40.0, p0 - n * 40.0];
            let cov = crate::render::coverage(20, 20, &[poly], crate::render::Antialias::Exact).unwrap();
            let (a, w) = box_widths(&n);
            for r in 5..15 {
                for col in 5..15 {
                    let p = Vector2::new(col as f64, r as f64);
                    let t = n.dot(&p) - c;
                    let (f, _, _) = edge_profile(-t, a, w, 0.0);
                    assert!(
                        (f - cov[r * 20 + col]).abs() < 1e-9,
                        "angle {angle} pixel ({col},{r}): {f} vs {}",
                        cov[r * 20 + col]
                    );
                }
            }
        }
        // Derivatives by central differences, blurred and sharp-limit forms.
        for (a, w, sigma) in [(0.9, 0.43, 0.6), (1.0, 0.0, 0.5), (0.8, 0.6, 0.05)] {
            for x in [-1.3, -0.4, 0.0, 0.25, 0.9] {
                let (_, d, dv) = edge_profile(x, a, w, sigma);
                let h = 1e-5;
                let fd = (edge_profile(x + h, a, w, sigma).0 - edge_profile(x - h, a, w, sigma).0) / (2.0 * h);
                let v = sigma * sigma;
                let fv =
                    (edge_profile(x, a, w, (v + h).sqrt()).0 - edge_profile(x, a, w, (v - h).sqrt()).0) / (2.0 * h);
                assert!((d - fd).abs() < 1e-5, "dF/dx {d} vs {fd}");
                assert!((dv - fv).abs() < 1e-4, "dF/dv {dv} vs {fv}");
            }
        }
    }

    #[test]
    fn normal_table_matches_erfc_and_exp() {
        let (mut worst_cdf, mut worst_pdf) = (0.0f64, 0.0f64);
        for i in 0..=100_000 {
            let z = -7.5 + 15.0 * f64::from(i) / 100_000.0;
            let (cdf, pdf) = NORMAL.smooth_step(z, 1.0);
            let (cut_cdf, cut_pdf) = if z < -7.0 {
                (0.0, 0.0)
            } else if z > 7.0 {
                (1.0, 0.0)
            } else {
                (
                    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2),
                    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt(),
                )
            };
            worst_cdf = worst_cdf.max((cdf - cut_cdf).abs());
            worst_pdf = worst_pdf.max((pdf - cut_pdf).abs());
        }
        // The Hermite bound h⁴/384 · max|Φ⁗| with h = 1/32 is 3.4e-9.
        assert!(worst_cdf < 4e-9 && worst_pdf < 4e-9, "Φ {worst_cdf:e} φ {worst_pdf:e}");
        // Exact at the nodes, and 1/σ scales y (y = 0.5, σ = 0.5: z = 1).
        let (c, p) = NORMAL.smooth_step(0.0, 1.0);
        assert!((c - 0.5).abs() < 1e-16 && (p - 0.398_942_280_401_432_7).abs() < 1e-16);
        let (c, _) = NORMAL.smooth_step(0.5, 2.0);
        assert!((c - 0.5 * libm::erfc(-1.0 / std::f64::consts::SQRT_2)).abs() < 1e-15);
    }

    /// A straight edge rendered by the model itself (σ = 0.6, noise σ = 2 grey levels),
    /// fitted from a start 0.3 px and 0.5° off: the last step taken unconfirmed (the
    /// default) lands within 5e-4 px of the fit iterated to convergence, at fewer passes.
    #[test]
    fn unconfirmed_last_step_matches_the_converged_fit() {
        let mut rng = SceneRng::new(11);
        for (angle, sigma) in [(0.3f64, 0.6), (1.1, 0.0), (0.05, 0.3)] {
            let n = Vector2::new(angle.cos(), angle.sin());
            let truth = Line {
                n,
                c: n.dot(&Vector2::new(50.2, 40.7)),
            };
            let (a, w) = box_widths(&n);
            let mut pixels = Vec::new();
            for r in 0..80 {
                for col in 0..100 {
                    let p = Vector2::new(f64::from(col), f64::from(r));
                    let t = truth.dist(&p);
                    if t.abs() <= 1.5 + 3.0 * sigma {
                        let (f, _, _) = edge_profile(-t, a, w, sigma);
                        let g = 30.0 + 190.0 * f + 2.0 * rng.gaussian();
                        pixels.push(Sample { p, g, index: 0 });
                    }
                }
            }
            let turn = 0.5f64.to_radians();
            let n0 = Vector2::new((angle + turn).cos(), (angle + turn).sin());
            let start = Line {
                n: n0,
                c: n0.dot(&Vector2::new(50.2, 40.7)) + 0.3,
            };
            let fast = fit_edge_model(&pixels, &start, 0.7, None, 1.0, 8, ACCEPT_STEP_PX).unwrap();
            let full = fit_edge_model(&pixels, &start, 0.7, None, 1.0, 30, 0.0).unwrap();
            let mid = Vector2::new(50.2, 40.7);
            let moved = |l: &Line| (l.dist(&mid) - truth.dist(&mid)).abs();
            let tilt = (fast.line.n - full.line.n).norm();
            assert!(
                (fast.line.dist(&mid) - full.line.dist(&mid)).abs() < 5e-4 && tilt * 50.0 < 5e-4,
                "angle {angle} σ {sigma}: offset {} vs {}, tilt {tilt:e}",
                moved(&fast.line),
                moved(&full.line)
            );
            assert!(fast.evals <= full.evals, "{} vs {} passes", fast.evals, full.evals);
            // Both at the noise level of the truth.
            assert!(
                moved(&full.line) < 0.02 && (full.sigma - sigma).abs() < 0.05,
                "{full:?}"
            );
        }
    }

    #[test]
    fn paper_views_sharp_meet_0_01_px() {
        let (r, m) = rms_over(&paper_scenes(), 0.0, Subpixel::EdgeModel);
        assert!(r <= 0.01, "vertex RMS {r:.4} px (max {m:.4})");
    }

    #[test]
    fn paper_views_blurred_meet_0_02_px() {
        let (r, m) = rms_over(&paper_scenes(), 0.6, Subpixel::EdgeModel);
        assert!(r <= 0.02, "vertex RMS {r:.4} px (max {m:.4})");
    }

    #[test]
    fn random_views_both_polarities_meet_the_targets() {
        let mut rng = SceneRng::new(2024);
        let scenes: Vec<Scene> = (0..4).map(|_| Scene::random_paper_view(&mut rng).unwrap()).collect();
        let (sharp, _) = rms_over(&scenes, 0.0, Subpixel::EdgeModel);
        let (blur, _) = rms_over(&scenes, 0.6, Subpixel::EdgeModel);
        assert!(sharp <= 0.01 && blur <= 0.02, "sharp {sharp:.4} blur {blur:.4}");
        // The coarse corners are what the refinement starts from: about a pixel.
        let (coarse, _) = rms_over(&scenes, 0.0, Subpixel::None);
        assert!(coarse > 0.2 && coarse < 3.0, "coarse {coarse}");
    }

    /// The 100-view accuracy run of issue 5 (run with `--release -- --ignored`).
    #[test]
    #[ignore]
    fn hundred_random_views_accuracy() {
        let mut rng = SceneRng::new(5);
        let scenes: Vec<Scene> = (0..100).map(|_| Scene::random_paper_view(&mut rng).unwrap()).collect();
        let mut report = Vec::new();
        for method in [Subpixel::EdgeModel, Subpixel::GradientLines] {
            for blur in [0.0, 0.6] {
                let (r, m) = rms_over(&scenes, blur, method);
                println!("100 random views, {method:?}, blur {blur}: vertex RMS {r:.4} px, max {m:.4} px");
                report.push((method, blur, r));
            }
        }
        let (p_sharp, _) = rms_over(&paper_scenes(), 0.0, Subpixel::EdgeModel);
        let (p_blur, _) = rms_over(&paper_scenes(), 0.6, Subpixel::EdgeModel);
        println!("paper views, EdgeModel: sharp {p_sharp:.4} px, blur 0.6 {p_blur:.4} px");
        assert!(report[0].2 <= 0.01, "{report:?}");
        assert!(report[1].2 <= 0.02, "{report:?}");
    }

    #[test]
    fn vertices_are_counter_clockwise_on_screen_from_the_topmost() {
        let s = Scene::paper_150().unwrap();
        let (det, _) = detect_scene(&s, &opts(1, 0.0, false), &DetectOptions::default()).unwrap();
        let v = &det.vertices;
        assert_eq!(v.len(), 6);
        assert!(crate::render::signed_area(v) < 0.0);
        assert!(v.iter().all(|p| p.y >= v[0].y));
        // The report describes the same polygon.
        assert_eq!(det.report.sides.len(), 6);
        assert_eq!(det.report.candidates, 1);
        assert_eq!(det.report.hexagons, 1);
        assert_eq!(det.report.polarity, Polarity::Bright);
        assert!((det.report.contrast - 190.0).abs() < 3.0, "{}", det.report.contrast);
        assert!(det.report.score > 0.9);
        for (side, (a, b)) in det.report.sides.iter().zip(v.iter().zip(v.iter().cycle().skip(1))) {
            assert!((side.length_px - (b - a).norm()).abs() < 1e-9);
            // Residuals at the noise level (σ = 2 plus quantisation).
            assert!(side.residual_rms > 1.5 && side.residual_rms < 2.6, "{side:?}");
            assert!(side.blur_sigma < 0.1);
        }
        for (c, f) in det.report.coarse_vertices.iter().zip(v) {
            assert!((c - f).norm() < 3.0);
        }
        // The blur is measured.
        let (det, _) = detect_scene(&s, &opts(1, 1.0, true), &DetectOptions::default()).unwrap();
        assert_eq!(det.report.polarity, Polarity::Dark);
        for side in &det.report.sides {
            assert!((side.blur_sigma - 1.0).abs() < 0.1, "{side:?}");
        }
    }

    #[test]
    fn polarity_option_restricts_the_search() {
        let s = Scene::paper_150().unwrap();
        let dark_only = DetectOptions {
            polarity: Polarity::Dark,
            ..Default::default()
        };
        let err = detect_scene(&s, &opts(1, 0.0, false), &dark_only).unwrap_err();
        assert!(matches!(err, Error::NotFound { .. }), "{err}");
        assert!(detect_scene(&s, &opts(1, 0.0, true), &dark_only).is_ok());
    }

    fn hexagon_at(centre: Vector2<f64>, radius: f64, turn: f64, squash: f64) -> Vec<Vector2<f64>> {
        (0..6)
            .map(|i| {
                let a = turn + i as f64 * std::f64::consts::TAU / 6.0;
                centre + Vector2::new(radius * a.cos(), squash * radius * a.sin())
            })
            .collect()
    }

    fn nearest_errors(found: &[Vector2<f64>], truth: &[Vector2<f64>]) -> Vec<f64> {
        truth
            .iter()
            .map(|t| found.iter().map(|v| (v - t).norm()).fold(f64::INFINITY, f64::min))
            .collect()
    }

    #[test]
    fn no_hexagon_is_not_found_with_the_best_score() {
        let circle: Vec<Vector2<f64>> = (0..48)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 48.0;
                Vector2::new(80.0 + 40.0 * a.cos(), 60.0 + 40.0 * a.sin())
            })
            .collect();
        let rect = vec![
            Vector2::new(150.0, 20.0),
            Vector2::new(220.0, 25.0),
            Vector2::new(215.0, 90.0),
            Vector2::new(148.0, 85.0),
        ];
        let img = render_polygons(240, 130, &[circle, rect], &opts(3, 0.0, false)).unwrap();
        let err = detect_hexagon(&img, &DetectOptions::default()).unwrap_err();
        match &err {
            Error::NotFound { what, reason } => {
                assert_eq!(*what, "hexagon");
                assert!(
                    reason.contains("best candidate score") && reason.contains("2 candidates"),
                    "{reason}"
                );
            }
            other => panic!("{other}"),
        }
        // A flat image has nothing to threshold.
        let flat = GrayImage::filled(50, 40, 77);
        assert!(matches!(
            detect_hexagon(&flat, &DetectOptions::default()),
            Err(Error::NotFound { .. })
        ));
    }

    #[test]
    fn several_hexagons_best_chosen_and_counted_roi_selects() {
        let big = hexagon_at(Vector2::new(90.0, 80.0), 55.0, 0.2, 0.9);
        let small = hexagon_at(Vector2::new(250.0, 90.0), 35.0, 0.5, 1.0);
        let img = render_polygons(320, 180, &[big.clone(), small.clone()], &opts(4, 0.0, false)).unwrap();
        let det = detect_hexagon(&img, &DetectOptions::default()).unwrap();
        assert_eq!(det.report.hexagons, 2);
        let e_big = rms(&nearest_errors(&det.vertices, &big));
        let e_small = rms(&nearest_errors(&det.vertices, &small));
        assert!(e_big.min(e_small) < 0.02, "{e_big} {e_small}");
        // A ROI around the small one finds exactly it, in full-image coordinates.
        let roi = DetectOptions {
            roi: Some(Roi {
                x: 190,
                y: 30,
                width: 120,
                height: 120,
            }),
            ..Default::default()
        };
        let det = detect_hexagon(&img, &roi).unwrap();
        assert_eq!(det.report.hexagons, 1);
        assert!(rms(&nearest_errors(&det.vertices, &small)) < 0.02);
        let outside = DetectOptions {
            roi: Some(Roi {
                x: 400,
                y: 0,
                width: 10,
                height: 10,
            }),
            ..Default::default()
        };
        assert!(matches!(
            detect_hexagon(&img, &outside),
            Err(Error::InvalidValue { argument: "roi", .. })
        ));
    }

    #[test]
    fn clutter_does_not_disturb_the_detection() {
        let s = Scene::paper(4).unwrap();
        let ro = RenderOptions {
            clutter: 8,
            ..opts(9, 0.0, false)
        };
        let (det, e) = detect_scene(&s, &ro, &DetectOptions::default()).unwrap();
        assert!(det.report.candidates > 1, "{:?}", det.report);
        assert_eq!(det.report.hexagons, 1);
        assert!(rms(&e) < 0.01, "{}", rms(&e));
    }

    #[test]
    fn hexagon_touching_the_border_is_clipped_naming_the_corners() {
        // The paper's 145° view falls partly below the bottom edge.
        let s = Scene::paper(2).unwrap();
        let err = detect_scene(&s, &opts(1, 0.0, false), &DetectOptions::default()).unwrap_err();
        match &err {
            Error::Clipped { vertices, detail, .. } => {
                assert!(!vertices.is_empty());
                assert!(detail.contains("on border"), "{detail}");
            }
            other => panic!("expected Clipped, got {other}"),
        }
        assert_eq!(err.kind(), crate::ErrorKind::NotFound);
        // A ROI that cuts through a hexagon clips it too.
        let s = Scene::paper_150().unwrap();
        let roi = DetectOptions {
            roi: Some(Roi {
                x: 0,
                y: 0,
                width: 768,
                height: 300,
            }),
            ..Default::default()
        };
        assert!(matches!(
            detect_scene(&s, &opts(1, 0.0, false), &roi),
            Err(Error::Clipped { .. })
        ));
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let zero = GrayImage {
            width: 0,
            height: 0,
            data: vec![],
        };
        assert!(matches!(
            detect_hexagon(&zero, &DetectOptions::default()),
            Err(Error::BadShape { .. })
        ));
        let short = GrayImage {
            width: 10,
            height: 10,
            data: vec![0; 99],
        };
        assert!(matches!(
            detect_hexagon(&short, &DetectOptions::default()),
            Err(Error::BadShape { .. })
        ));
        let img = GrayImage::filled(10, 10, 0);
        let bad = DetectOptions {
            min_area_px: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            detect_hexagon(&img, &bad),
            Err(Error::InvalidValue {
                argument: "min_area_px",
                ..
            })
        ));
    }

    fn true_order(det: &[Vector2<f64>], truth: &[Vector2<f64>]) -> Vec<usize> {
        truth
            .iter()
            .map(|t| {
                (0..det.len())
                    .min_by(|&a, &b| (det[a] - t).norm().total_cmp(&(det[b] - t).norm()))
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn correspondence_is_right_on_the_irregular_paper_bolt() {
        let mut scenes = paper_scenes();
        let mut rng = SceneRng::new(77);
        scenes.extend((0..4).map(|_| Scene::random_paper_view(&mut rng).unwrap()));
        for (k, s) in scenes.iter().enumerate() {
            let (det, _) = detect_scene(s, &opts(k as u64, 0.6, k % 2 == 0), &DetectOptions::default()).unwrap();
            let m = match_vertices(
                &s.points,
                &det.vertices,
                lines_estimator(s.sensor),
                &MatchOptions::default(),
            )
            .unwrap();
            assert_eq!(m.order, true_order(&det.vertices, &s.pixels), "scene {k}");
            assert_eq!(m.tied, 1, "scene {k}: {:?}", m.labellings);
            assert!(!m.is_ambiguous());
            assert!(m.ambiguity < 0.1, "scene {k}: {}", m.ambiguity);
            // (The linear solver is no least-squares fit: on the ill-conditioned bolt its
            // RMS reaches ~1 px even for 0.005 px vertices, so only the margin to the
            // runner-up is asserted.)
            assert!(m.second_rms_px > 10.0 * m.rms_px);
            assert_eq!(m.labellings.len(), 12);
            for (p, q) in m.pixels.iter().zip(&s.pixels) {
                assert!((p - q).norm() < 0.05);
            }
        }
    }

    #[test]
    fn symmetric_hexagon_is_ambiguous_and_resolved_by_the_prior() {
        let regular: Vec<Vector3<f64>> = (0..6)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 6.0;
                Vector3::new(4.0 * a.cos(), 4.0 * a.sin(), 0.0)
            })
            .collect();
        let mut rng = SceneRng::new(3);
        let s = Scene::random_view(&mut rng, &regular, &Vector3::z(), (200.0, 300.0), 40.0).unwrap();
        let (det, _) = detect_scene(&s, &opts(2, 0.0, false), &DetectOptions::default()).unwrap();
        let truth = true_order(&det.vertices, &s.pixels);
        let plain = match_vertices(
            &regular,
            &det.vertices,
            lines_estimator(s.sensor),
            &MatchOptions::default(),
        )
        .unwrap();
        assert!(plain.is_ambiguous() && plain.tied >= 6, "{:?}", plain.labellings);
        assert!(plain.ambiguity > 0.3, "{}", plain.ambiguity);
        // A prior within a few degrees and centimetres of the truth picks the right one.
        let prior = Pose::new(
            crate::rotation::exp_so3(&Vector3::new(0.03, -0.02, 0.05)) * s.ref_from_camera.rotation,
            s.ref_from_camera.translation + Vector3::new(0.5, -0.3, 0.4),
        );
        let with_prior = match_vertices(
            &regular,
            &det.vertices,
            lines_estimator(s.sensor),
            &MatchOptions {
                prior_ref_from_camera: Some(prior),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(with_prior.order, truth);
        assert!(with_prior.is_ambiguous());
    }

    #[test]
    fn match_vertices_errors() {
        let s = Scene::paper_150().unwrap();
        let est = lines_estimator(s.sensor);
        assert!(matches!(
            match_vertices(&s.points, &s.pixels[..5], &est, &MatchOptions::default()),
            Err(Error::LengthMismatch { .. })
        ));
        let failing = |_: &[Vector3<f64>], _: &[Vector2<f64>]| -> Result<LabelFit> {
            Err(Error::Degenerate {
                what: "test",
                reason: "always".into(),
            })
        };
        let err = match_vertices(&s.points, &s.pixels, failing, &MatchOptions::default()).unwrap_err();
        assert!(
            matches!(err, Error::NotFound { .. }) && err.to_string().contains("always"),
            "{err}"
        );
        let mut nan = s.pixels.clone();
        nan[2].x = f64::NAN;
        assert!(matches!(
            match_vertices(&s.points, &nan, &est, &MatchOptions::default()),
            Err(Error::NonFinite { .. })
        ));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 12,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED),
            failure_persistence: None,
            .. proptest::prelude::ProptestConfig::default()
        })]

        /// Random irregular hexagons (any roll, squashed, both polarities), 80–120 px
        /// across: every corner within 0.05 px under σ = 2 noise (the noise limit at this
        /// size is ~0.01–0.02 px per corner).
        #[test]
        fn random_hexagons_are_found_accurately(
            cx in 95.0f64..105.0, cy in 70.0f64..80.0, radius in 40.0f64..60.0,
            turn in 0.0f64..6.3, squash in 0.55f64..1.0, dark: bool, seed in 0u64..1000,
        ) {
            let mut hex = hexagon_at(Vector2::new(cx, cy), radius, turn, squash);
            // Irregular: move every corner a little.
            let mut rng = SceneRng::new(seed);
            for p in &mut hex {
                *p += Vector2::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
            }
            let img = render_polygons(200, 150, &[hex.clone()], &opts(seed, 0.0, dark)).unwrap();
            let det = detect_hexagon(&img, &DetectOptions::default()).unwrap();
            let e = nearest_errors(&det.vertices, &hex);
            proptest::prop_assert!(e.iter().all(|x| *x < 0.05), "{:?}", e);
        }

        /// Arbitrary bytes never panic the decoder, and arbitrary small images never panic
        /// the detector.
        #[test]
        fn random_bytes_and_images_do_not_panic(
            bytes in proptest::collection::vec(0u8..=255, 0..200),
            w in 1u32..40, h in 1u32..40, seed in 0u64..1000,
        ) {
            let _ = crate::gray::decode_image(&bytes);
            let mut png_like = b"\x89PNG\r\n\x1a\n".to_vec();
            png_like.extend_from_slice(&bytes);
            let _ = crate::gray::decode_image(&png_like);
            let mut rng = SceneRng::new(seed);
            let data: Vec<u8> = (0..w * h).map(|_| (rng.next_u64() % 256) as u8).collect();
            let img = GrayImage::new(w, h, data).unwrap();
            if let Ok(det) = detect_hexagon(&img, &DetectOptions { min_area_px: 4.0, ..Default::default() }) {
                proptest::prop_assert!(det.vertices.iter().all(|v| v.x.is_finite() && v.y.is_finite()));
            }
        }
    }
}
