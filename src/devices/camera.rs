//! A camera as a measurement session reads it: frames with timestamps, a
//! fixed size and bit depth, and exposure and gain where the camera has
//! them.

use thiserror::Error;

use crate::pipeline::image::{BitDepth, GrayImage};

/// Errors of camera sources.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CameraError {
    /// The camera has no such setting (a folder of images has no gain).
    #[error("{setting} is not available on {camera}")]
    Unsupported {
        /// The camera.
        camera: String,
        /// The setting asked for.
        setting: &'static str,
    },
    /// A setting outside what the camera accepts.
    #[error("{setting} = {value} is outside {camera}'s range")]
    OutOfRange {
        /// The camera.
        camera: String,
        /// The setting.
        setting: &'static str,
        /// The value asked for.
        value: f64,
    },
    /// No frame could be had (rendering failed, the device stopped, the end
    /// of a recording).
    #[error("{camera}: {message}")]
    Acquisition {
        /// The camera.
        camera: String,
        /// What went wrong.
        message: String,
    },
}

/// What a camera is.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    /// Name shown to the user and kept in records ("virtual k", "/dev/video0").
    pub name: String,
    /// Frame width (px).
    pub width: u32,
    /// Frame height (px).
    pub height: u32,
    /// Sample depth of the frames.
    pub bit_depth: BitDepth,
}

/// One frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The image.
    pub image: GrayImage,
    /// Exposure start, seconds on the source's clock.
    pub timestamp_s: f64,
    /// Exposure time (µs), where the camera reports it.
    pub exposure_us: Option<f64>,
    /// Gain (dB), where the camera reports it.
    pub gain_db: Option<f64>,
}

/// A source of frames.
///
/// `Send` so that a session can run on a worker thread.
pub trait CameraSource: Send {
    /// Name, size and bit depth.
    fn info(&self) -> CameraInfo;

    /// Takes the next frame (blocks until it is exposed).
    fn grab(&mut self) -> Result<Frame, CameraError>;

    /// Sets the exposure time (µs). The default: a camera without an exposure control.
    fn set_exposure_us(&mut self, _exposure_us: f64) -> Result<(), CameraError> {
        Err(CameraError::Unsupported {
            camera: self.info().name,
            setting: "exposure",
        })
    }

    /// Sets the gain (dB). The default: a camera without a gain control.
    fn set_gain_db(&mut self, _gain_db: f64) -> Result<(), CameraError> {
        Err(CameraError::Unsupported {
            camera: self.info().name,
            setting: "gain",
        })
    }
}
