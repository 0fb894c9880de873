//! AprilTag detection through the reference C library (AprilTag 3.2, built from the source
//! vendored by `apriltag-sys`), with the corners moved to basepose's pixel convention.
//!
//! The C library puts (0, 0) at the outer corner of the first pixel; basepose (like
//! OpenCV) puts it at that pixel's centre, so every corner and centre is shifted by
//! −0.5 px in x and y. Corner order is the library's: counter-clockwise on screen; in the
//! tag frame of AprilTag 3 (origin at the centre, x right, y down, z into the tag) the
//! corners of a tag of side `s` (the black border's outer edge) are
//! `(−s/2, s/2), (s/2, s/2), (s/2, −s/2), (−s/2, −s/2)`, the order OpenCV's
//! `SOLVEPNP_IPPE_SQUARE` expects too ([`tag_corners`]).
//!
//! A detector is not `Send` (the C struct holds thread pools and caches), so one is kept
//! per thread and per family and reused; its family tables (a few kB) live as long as the
//! thread, because the binding hands them to the detector without freeing them.

use std::cell::RefCell;

use apriltag::{Detector, DetectorBuilder, Family, Image};
use nalgebra::Vector2;

use super::gray::GrayImage;
use crate::error::{Error, Result};

/// The tag families basepose detects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum TagFamily {
    /// 36-bit codes, minimum Hamming distance 11 (587 tags): the common choice.
    Tag36h11,
    /// 25-bit codes, distance 9 (35 tags).
    Tag25h9,
    /// 16-bit codes, distance 5 (30 tags): small tags, more false positives.
    Tag16h5,
    /// 41-bit codes, distance 12 (2115 tags), with data bits outside the border.
    TagStandard41h12,
}

impl TagFamily {
    /// The names accepted by [`TagFamily::parse`], as the C library spells them.
    pub const NAMES: &'static str = "tag36h11, tag25h9, tag16h5, tagStandard41h12";

    /// The family of a name as the C library spells it (`"tag36h11"`, ...).
    ///
    /// # Errors
    /// [`Error::UnknownChoice`] for any other name.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "tag36h11" => Ok(Self::Tag36h11),
            "tag25h9" => Ok(Self::Tag25h9),
            "tag16h5" => Ok(Self::Tag16h5),
            "tagStandard41h12" => Ok(Self::TagStandard41h12),
            _ => Err(Error::UnknownChoice {
                argument: "AprilTag family",
                value: name.to_string(),
                allowed: Self::NAMES,
            }),
        }
    }

    /// The C library's name of the family.
    pub fn name(self) -> &'static str {
        match self {
            Self::Tag36h11 => "tag36h11",
            Self::Tag25h9 => "tag25h9",
            Self::Tag16h5 => "tag16h5",
            Self::TagStandard41h12 => "tagStandard41h12",
        }
    }

    fn family(self) -> Family {
        match self {
            Self::Tag36h11 => Family::tag_36h11(),
            Self::Tag25h9 => Family::tag_25h9(),
            Self::Tag16h5 => Family::tag_16h5(),
            Self::TagStandard41h12 => Family::tag_standard_41h12(),
        }
    }
}

/// The detector's settings (the C library's, with its defaults except `decimation`,
/// which is 1: full resolution for the best corners).
#[derive(Debug, Clone, PartialEq)]
pub struct AprilTagOptions {
    /// The tag family.
    pub family: TagFamily,
    /// Quad detection on an image decimated by this factor (≥ 1); decoding stays at full
    /// resolution. 1 keeps every pixel.
    pub decimation: f32,
    /// σ (px) of a Gaussian blur before quad detection (0: none).
    pub blur_sigma: f32,
    /// Whether quad edges snap to strong gradients nearby.
    pub refine_edges: bool,
    /// Sharpening of the decoded samples (the library's 0.25).
    pub sharpening: f64,
    /// Most bit errors corrected per tag (the library binding's default 2; at most 3).
    pub max_hamming: usize,
    /// Threads of the C detector (1: the calling thread only).
    pub threads: u8,
    /// The largest image accepted (width × height).
    pub max_pixels: u64,
}

impl Default for AprilTagOptions {
    fn default() -> Self {
        Self {
            family: TagFamily::Tag36h11,
            decimation: 1.0,
            blur_sigma: 0.0,
            refine_edges: true,
            sharpening: 0.25,
            max_hamming: 2,
            threads: 1,
            max_pixels: crate::image::gray::DEFAULT_MAX_PIXELS,
        }
    }
}

impl AprilTagOptions {
    /// The default options for another family.
    pub fn for_family(family: TagFamily) -> Self {
        Self {
            family,
            ..Self::default()
        }
    }
}

/// One tag found in an image.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub struct TagDetection {
    /// The family it was decoded in.
    pub family: TagFamily,
    /// The tag's id in its family.
    pub id: u32,
    /// Bit errors corrected while decoding.
    pub hamming: u32,
    /// The library's decoding confidence (mean difference of the bit samples from the
    /// threshold, in grey levels); low values are likely false positives.
    pub decision_margin: f64,
    /// The four outer corners of the black border, pixel centres at integers, in the
    /// library's order (see the module docs).
    pub corners: [Vector2<f64>; 4],
    /// The tag centre (image of the tag's origin), same convention.
    pub center: Vector2<f64>,
}

/// The four corners of a tag of side `side` in its own frame, in the order of
/// [`TagDetection::corners`] (see the module docs).
pub fn tag_corners(side: f64) -> [nalgebra::Vector3<f64>; 4] {
    let h = side / 2.0;
    [
        nalgebra::Vector3::new(-h, h, 0.0),
        nalgebra::Vector3::new(h, h, 0.0),
        nalgebra::Vector3::new(h, -h, 0.0),
        nalgebra::Vector3::new(-h, -h, 0.0),
    ]
}

thread_local! {
    /// One detector per family on this thread (the C detector is not `Send`).
    static DETECTORS: RefCell<Vec<(TagFamily, usize, Detector)>> = const { RefCell::new(Vec::new()) };
}

/// Finds every tag of `options.family` in `image`, sorted by id then by centre (row, then
/// column), pixel centres at integer coordinates.
///
/// # Errors
/// [`Error::InvalidValue`] for a decimation below 1 or not finite, a negative blur, a
/// sharpening outside \[0, 10\], more than 3 corrected bits or no threads;
/// [`Error::BadShape`] for an image whose buffer does not match its size;
/// [`Error::TooLarge`] for an image over `options.max_pixels`; [`Error::Config`] when
/// the C library cannot make a detector or an image buffer.
///
/// # Examples
/// ```
/// use basepose_core::image::apriltag::{detect_apriltags, AprilTagOptions};
/// use basepose_core::GrayImage;
///
/// let found = detect_apriltags(&GrayImage::filled(64, 48, 200), &AprilTagOptions::default())?;
/// assert!(found.is_empty()); // no tag in a blank image
/// # Ok::<(), basepose_core::Error>(())
/// ```
pub fn detect_apriltags(image: &GrayImage, options: &AprilTagOptions) -> Result<Vec<TagDetection>> {
    check_options(options)?;
    crate::image::gray::check_image_size(
        image.width,
        image.height,
        options.max_pixels,
        "; raise AprilTagOptions::max_pixels",
    )?;
    image.check_shape()?;
    let (w, h) = (image.width as usize, image.height as usize);
    let mut buffer = Image::zeros_with_alignment(w, h, 96).map_err(|e| Error::Config {
        message: format!("AprilTag image buffer of {w}×{h}: {e}"),
    })?;
    let stride = buffer.stride();
    let samples = buffer.as_slice_mut();
    for (r, row) in image.data.chunks_exact(w).enumerate() {
        samples[r * stride..r * stride + w].copy_from_slice(row);
    }
    let raw = DETECTORS.with(|cell| -> Result<Vec<apriltag::Detection>> {
        let mut detectors = cell.borrow_mut();
        let slot = match detectors
            .iter()
            .position(|(f, bits, _)| *f == options.family && *bits == options.max_hamming)
        {
            Some(i) => i,
            None => {
                let detector = DetectorBuilder::new()
                    .add_family_bits(options.family.family(), options.max_hamming)
                    .build()
                    .map_err(|e| Error::Config {
                        message: format!("AprilTag detector for {}: {e}", options.family.name()),
                    })?;
                detectors.push((options.family, options.max_hamming, detector));
                detectors.len() - 1
            }
        };
        let detector = &mut detectors[slot].2;
        detector.set_decimation(options.decimation);
        detector.set_sigma(options.blur_sigma);
        detector.set_refine_edges(options.refine_edges);
        detector.set_shapening(options.sharpening);
        detector.set_thread_number(options.threads);
        Ok(detector.detect(&buffer))
    })?;
    // The C library's (0, 0) is a pixel's outer corner; ours is its centre.
    let shift = |p: [f64; 2]| Vector2::new(p[0] - 0.5, p[1] - 0.5);
    let mut found: Vec<TagDetection> = raw
        .iter()
        .map(|d| {
            let c = d.corners();
            TagDetection {
                family: options.family,
                id: d.id() as u32,
                hamming: d.hamming() as u32,
                decision_margin: f64::from(d.decision_margin()),
                corners: [shift(c[0]), shift(c[1]), shift(c[2]), shift(c[3])],
                center: shift(d.center()),
            }
        })
        .filter(|d| {
            d.corners
                .iter()
                .chain([&d.center])
                .all(|p| p.x.is_finite() && p.y.is_finite())
        })
        .collect();
    found.sort_by(|a, b| {
        a.id.cmp(&b.id)
            .then(a.center.y.total_cmp(&b.center.y))
            .then(a.center.x.total_cmp(&b.center.x))
    });
    Ok(found)
}

fn check_options(options: &AprilTagOptions) -> Result<()> {
    let bad = |argument: &'static str, value: f64, reason: &'static str| {
        Err(Error::InvalidValue {
            argument,
            value,
            reason,
        })
    };
    if !(options.decimation >= 1.0 && options.decimation.is_finite()) {
        return bad(
            "AprilTagOptions::decimation",
            f64::from(options.decimation),
            "must be finite and at least 1",
        );
    }
    if !(options.blur_sigma >= 0.0 && options.blur_sigma.is_finite()) {
        return bad(
            "AprilTagOptions::blur_sigma",
            f64::from(options.blur_sigma),
            "must be finite and not negative",
        );
    }
    if !(0.0..=10.0).contains(&options.sharpening) {
        return bad("AprilTagOptions::sharpening", options.sharpening, "must lie in [0, 10]");
    }
    if options.max_hamming > 3 {
        return bad(
            "AprilTagOptions::max_hamming",
            options.max_hamming as f64,
            "at most 3 (the C library's decoding table grows steeply beyond)",
        );
    }
    if options.threads == 0 {
        return bad("AprilTagOptions::threads", 0.0, "needs at least one thread");
    }
    Ok(())
}
