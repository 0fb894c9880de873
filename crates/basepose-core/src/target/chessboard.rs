//! A chessboard's inner corners as a known object, in OpenCV's corner order
//! ([`crate::image::chessboard`]).

use nalgebra::Vector3;

use super::{DetectContext, ObservationDetail, Target, TargetObservation};
use crate::error::{Error, Result};
use crate::image::chessboard::{check_board, detect_chessboard, ChessboardOptions};
use crate::image::gray::GrayImage;

/// A flat chessboard of `cols × rows` inner corners and square side `square`: corner
/// `r · cols + c` (row `r`, column `c`, OpenCV's order) is at `(c · square, r · square, 0)`
/// in {R}, the frame OpenCV's calibration samples use.
#[derive(Debug, Clone, PartialEq)]
pub struct ChessboardTarget {
    cols: usize,
    rows: usize,
    square: f64,
    points: Vec<Vector3<f64>>,
    options: ChessboardOptions,
}

impl ChessboardTarget {
    /// A board of `cols × rows` inner corners with squares of side `square` (the caller's
    /// length unit).
    ///
    /// # Errors
    /// [`Error::InvalidValue`] for fewer than 2 corners along a side, more than
    /// [`MAX_BOARD_CORNERS`](crate::image::chessboard::MAX_BOARD_CORNERS) corners, or a
    /// square side that is not positive and finite.
    ///
    /// # Examples
    /// ```
    /// use basepose_core::target::{ChessboardTarget, Target};
    ///
    /// let board = ChessboardTarget::new(9, 6, 25.0)?;
    /// assert_eq!(board.object_points().len(), 54);
    /// assert_eq!(board.object_points()[10].x, 25.0); // row 1, column 1
    /// assert!(board.is_planar());
    /// # Ok::<(), basepose_core::Error>(())
    /// ```
    pub fn new(cols: usize, rows: usize, square: f64) -> Result<Self> {
        check_board(cols, rows)?;
        if !(square > 0.0 && square.is_finite()) {
            return Err(Error::InvalidValue {
                argument: "chessboard square",
                value: square,
                reason: "the square side must be positive and finite",
            });
        }
        let points = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| Vector3::new(c as f64 * square, r as f64 * square, 0.0)))
            .collect();
        Ok(Self {
            cols,
            rows,
            square,
            points,
            options: ChessboardOptions::default(),
        })
    }

    /// The same board with other detection options.
    pub fn with_options(mut self, options: ChessboardOptions) -> Self {
        self.options = options;
        self
    }

    /// Inner corners per row.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Rows of inner corners.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The square side.
    pub fn square(&self) -> f64 {
        self.square
    }
}

impl Target for ChessboardTarget {
    fn kind(&self) -> &'static str {
        "chessboard"
    }

    fn object_points(&self) -> &[Vector3<f64>] {
        &self.points
    }

    fn is_planar(&self) -> bool {
        true
    }

    fn detect(&self, image: &GrayImage, _context: &DetectContext<'_>) -> Result<TargetObservation> {
        let pixels = detect_chessboard(image, self.cols, self.rows, &self.options)?;
        Ok(TargetObservation {
            object_points: self.points.clone(),
            pixels,
            indices: (0..self.points.len()).collect(),
            detail: ObservationDetail::Chessboard {
                cols: self.cols,
                rows: self.rows,
            },
        })
    }
}
