//! A reference instrument: the traceable measurement a calibration is made
//! against — a laser interferometer (displacement), a theodolite (angle), a
//! laser tracker with a 6D probe (pose). Every reading carries its standard
//! uncertainty, which the certificate's budget needs.

use nalgebra::Isometry3;
use thiserror::Error;

use crate::pipeline::compensation::air_refraction::Environment;

/// Errors of reference instruments.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum InstrumentError {
    /// The instrument lost its target (beam interrupted, probe not seen).
    #[error("{instrument}: no reading: {message}")]
    NoReading {
        /// The instrument.
        instrument: String,
        /// Why.
        message: String,
    },
    /// The instrument cannot be reached (real drivers).
    #[error("{instrument}: {message}")]
    Connection {
        /// The instrument.
        instrument: String,
        /// What went wrong.
        message: String,
    },
}

/// What an instrument measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InstrumentKind {
    /// Displacement along its beam (mm): a laser interferometer.
    Interferometer,
    /// Angle about one axis (deg): a theodolite or autocollimator.
    Theodolite,
    /// The pose of a 6D probe (mm, deg): a laser tracker.
    LaserTracker,
    /// The pose of the laser-cross fixture (mm, deg) from its three
    /// cameras and the image chain (seed 000): poselab's own measuring
    /// system, read through the same trait as a tracker.
    LaserCrossFixture,
    /// The pose of a target set (mm, deg) from an IR stereo system:
    /// targets located, triangulated and fitted to their layout.
    StereoSystem,
}

/// What an instrument is, for the traceability chain.
#[derive(Debug, Clone, PartialEq)]
pub struct InstrumentInfo {
    /// What it measures.
    pub kind: InstrumentKind,
    /// Maker, model and serial.
    pub name: String,
}

/// One reading with its standard (1σ) uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// A displacement (mm) relative to the instrument's zero.
    DisplacementMm {
        /// The displacement (mm).
        value_mm: f64,
        /// Its standard uncertainty (mm).
        sigma_mm: f64,
    },
    /// An angle (deg) relative to the instrument's zero.
    AngleDeg {
        /// The angle (deg).
        value_deg: f64,
        /// Its standard uncertainty (deg).
        sigma_deg: f64,
    },
    /// The pose of the probe in the instrument's frame.
    Pose {
        /// `T_meas<-probe`.
        meas_from_probe: Isometry3<f64>,
        /// Standard uncertainty of each position coordinate (mm); `None`
        /// where the instrument states none per reading (a stereo system's
        /// fit depends on the pose and the targets seen).
        sigma_mm: Option<f64>,
        /// Standard uncertainty of each rotation component (deg), likewise.
        sigma_deg: Option<f64>,
        /// Targets the pose was fitted to (a stereo system), `None` for a
        /// single probe.
        targets_used: Option<usize>,
    },
}

/// What an interferometer's weather station and material sensors read,
/// with the wavelength its raw readings were computed with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvironmentReading {
    /// Air temperature, pressure, humidity and material temperature.
    pub environment: Environment,
    /// The vacuum wavelength (µm) the raw reading's fringes were counted in.
    pub vacuum_wavelength_um: f64,
}

/// A reference instrument.
///
/// `Send` so that a session can run on a worker thread.
pub trait ReferenceInstrument: Send {
    /// Kind and name.
    fn info(&self) -> InstrumentInfo;

    /// Takes one reading now.
    fn read(&mut self) -> Result<Reading, InstrumentError>;

    /// The environment now, for an instrument whose [`read`](Self::read)
    /// returns a raw optical path that the caller corrects (a laser
    /// interferometer: `crate::pipeline::compensation::air_refraction`);
    /// `None` (the default) for an instrument that reports corrected values.
    fn environment(&mut self) -> Result<Option<EnvironmentReading>, InstrumentError> {
        Ok(None)
    }
}
