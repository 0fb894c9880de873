//! Annotated images: the input in grey, the detected vertices (green crosses), the
//! reprojected model (red outline) and the image axes at the image centre (x: blue right,
//! y: yellow down), written as an RGB PNG of the input's size.

use basepose_core::GrayImage;
use nalgebra::Vector2;

use crate::fail::{Fail, FailExt};

/// An RGB canvas.
pub struct Canvas {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Canvas {
    /// A canvas showing a gray image.
    pub fn from_gray(img: &GrayImage) -> Self {
        let rgb = img.data.iter().flat_map(|&g| [g, g, g]).collect();
        Self {
            width: img.width,
            height: img.height,
            rgb,
        }
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height) {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// A straight line between two pixel positions (pixel-centre convention).
    pub fn line(&mut self, a: Vector2<f64>, b: Vector2<f64>, c: [u8; 3]) {
        if !(a.iter().chain(b.iter()).all(|v| v.is_finite())) {
            return;
        }
        let steps = ((b - a).abs().max().ceil() as i64).clamp(1, 100_000);
        for k in 0..=steps {
            let p = a + (b - a) * (k as f64 / steps as f64);
            self.put(p.x.round() as i64, p.y.round() as i64, c);
        }
    }

    /// A closed polygon.
    pub fn polygon(&mut self, pts: &[Vector2<f64>], c: [u8; 3]) {
        for i in 0..pts.len() {
            self.line(pts[i], pts[(i + 1) % pts.len()], c);
        }
    }

    /// A cross of half-size `r` pixels.
    pub fn cross(&mut self, p: Vector2<f64>, r: f64, c: [u8; 3]) {
        self.line(p - Vector2::new(r, 0.0), p + Vector2::new(r, 0.0), c);
        self.line(p - Vector2::new(0.0, r), p + Vector2::new(0.0, r), c);
    }

    /// The image axes drawn from the image centre.
    pub fn axes(&mut self, cx: f64, cy: f64) {
        let o = Vector2::new(cx, cy);
        self.line(o, o + Vector2::new(60.0, 0.0), [60, 120, 255]);
        self.line(o, o + Vector2::new(0.0, 60.0), [255, 220, 0]);
    }

    /// Writes the PNG.
    pub fn save(&self, path: &std::path::Path) -> Result<(), Fail> {
        image::save_buffer(path, &self.rgb, self.width, self.height, image::ExtendedColorType::Rgb8)
            .processing(format!("cannot write {}", path.display()))
    }
}

/// Draws the standard annotation: detected vertices, reprojected model, axes.
pub fn annotate(
    img: &GrayImage,
    detected: &[Vector2<f64>],
    reprojected: &[Vector2<f64>],
    cx: f64,
    cy: f64,
    path: &std::path::Path,
) -> Result<(), Fail> {
    let mut c = Canvas::from_gray(img);
    c.axes(cx, cy);
    c.polygon(reprojected, [255, 40, 40]);
    for p in detected {
        c.cross(*p, 6.0, [40, 230, 40]);
    }
    c.save(path)
}
