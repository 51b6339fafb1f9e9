//! The errors of camera calibration (`calibration.rs`) and of its
//! initialisation (`calibration_init.rs`), in a file of their own so that
//! neither of the two imports the other's.

use thiserror::Error;

/// Errors of camera calibration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CalibrationError {
    /// No views were given.
    #[error("no calibration views")]
    NoViews,
    /// A view's object and image point counts differ.
    #[error("view {view}: {object} object points but {image} image points")]
    CountMismatch {
        /// The view's index.
        view: usize,
        /// Object points.
        object: usize,
        /// Image points.
        image: usize,
    },
    /// A view has too few points.
    #[error("view {view}: {points} points, need at least {needed}")]
    TooFewPoints {
        /// The view's index.
        view: usize,
        /// Points given.
        points: usize,
        /// Points needed.
        needed: usize,
    },
    /// A view's object points are all on one line.
    #[error("view {view}: all object points lie on one line")]
    Collinear {
        /// The view's index.
        view: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("view {view}: point {point} has a non-finite coordinate")]
    NotFinite {
        /// The view's index.
        view: usize,
        /// The point's index.
        point: usize,
    },
    /// The data cannot determine the camera model.
    #[error("the views cannot determine the camera: {0}")]
    Undetermined(String),
    /// A point ends up behind the camera.
    #[error("view {view}: point {point} is behind the camera at the solution")]
    BehindCamera {
        /// The view's index.
        view: usize,
        /// The point's index.
        point: usize,
    },
    /// The image size is zero.
    #[error("image size {width}x{height} is not valid")]
    BadImageSize {
        /// Width (px).
        width: u32,
        /// Height (px).
        height: u32,
    },
}
