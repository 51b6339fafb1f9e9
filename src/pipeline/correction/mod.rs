//! Online relative pose correction of a drilling spindle (seed 001 §4.2,
//! §4.4, §4.5; FORMATS.md "Online pose correction").
//!
//! # Frames
//!
//! | name | frame |
//! |---|---|
//! | meas | the stereo system (the seed's world frame F_w) |
//! | base | the robot base F_b |
//! | flange | the robot flange |
//! | spindle | the spindle's target set (the seed's F_s) |
//! | fixture | the fixture's target set (the seed's F_t) |
//!
//! The stereo system measures `meas_from_spindle` and `meas_from_fixture`
//! in the same frame; the task gives `fixture_from_spindle_desired`. The
//! hand-eye calibration gives X = `flange_from_spindle` (AX = XB, eq. 16)
//! and, from AX = YB (eq. 14), Y = `meas_from_base`.
//!
//! # The loop
//!
//! 1. [`relative_error`]: the spindle's measured pose relative to its
//!    desired pose, as a pose and as the 6-vector (x, y, z mm; a, b, c deg)
//!    that FORMATS.md prints.
//! 2. [`flange_command`]: eq. 15 made frame-consistent — the relative
//!    flange motion that carries the spindle to the desired pose.
//! 3. [`iterative`] (§4.4: full correction, repeat until every component
//!    is below the tolerance) or [`pid`] (§4.5, eq. 20 discretised with the
//!    measurement's sample time: a fraction of the correction per step).
//! 4. [`safety`]: every move is limited in size and kept in a workspace box.
//!
//! Tuning and analysis: [`step_response`] (figures of a run per axis),
//! [`plant_fit`] (integrator + dead time + lag from a step test, SIMC
//! gains), [`stability`] (whether given gains are stable on a model).

pub mod flange_command;
pub mod iterative;
pub mod pid;
pub mod plant_fit;
pub mod relative_error;
pub mod safety;
pub mod stability;
pub mod step_response;

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use flange_command::{flange_command, flange_command_from_meas_motion};
pub use iterative::{IterativeCorrector, IterativeDecision, NotConverging};
pub use pid::{AxisGains, Pid6, PidGains};
pub use plant_fit::{fit_plant, simc_gains, PlantModel, StepTest};
pub use relative_error::{pose_from_error_vector, relative_error, RelativeError};
pub use safety::{LimitedStep, SafetyLimits};
pub use stability::{closed_loop_spectral_radius, Stability};
pub use step_response::{step_figures, AxisFigures};

/// The six axes of the error vector, in FORMATS.md order.
pub const AXES: [&str; 6] = ["x", "y", "z", "a", "b", "c"];

/// The seed's tolerance (§4.4.1): every component below it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    /// Largest translation component (mm).
    pub mm: f64,
    /// Largest rotation component (deg).
    pub deg: f64,
}

impl Default for Tolerance {
    /// 0.1 mm and 0.1° (seed 001 §4.4.1).
    fn default() -> Self {
        Self { mm: 0.1, deg: 0.1 }
    }
}

impl Tolerance {
    /// Whether every component of `error` (mm, deg) is below the tolerance.
    pub fn holds(&self, error: &nalgebra::Vector6<f64>) -> bool {
        (0..3).all(|i| error[i].abs() < self.mm) && (3..6).all(|i| error[i].abs() < self.deg)
    }

    /// The tolerance of axis `i` (mm for 0..3, deg for 3..6).
    pub fn of_axis(&self, i: usize) -> f64 {
        if i < 3 {
            self.mm
        } else {
            self.deg
        }
    }

    pub(crate) fn check(&self) -> Result<(), CorrectionError> {
        positive("tolerance mm", self.mm)?;
        positive("tolerance deg", self.deg)
    }
}

/// Errors of the correction pipeline.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CorrectionError {
    /// A pose or vector component is NaN or infinite.
    #[error("{0} is not finite")]
    NotFinite(&'static str),
    /// A setting that must be positive (or non-negative) is not.
    #[error("{name} = {value} is out of range ({expected})")]
    BadSetting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// A step test or response with too few samples to analyse.
    #[error("{what}: {found} samples, {needed} needed")]
    TooFewSamples {
        /// What was analysed.
        what: &'static str,
        /// Samples given.
        found: usize,
        /// Samples needed.
        needed: usize,
    },
    /// The step test shows no response above the noise.
    #[error("the step test shows no response (moved {moved:.4} of a {step:.4} step)")]
    NoResponse {
        /// Largest change seen.
        moved: f64,
        /// The commanded step.
        step: f64,
    },
}

pub(crate) fn finite_pose(
    what: &'static str,
    pose: &nalgebra::Isometry3<f64>,
) -> Result<(), CorrectionError> {
    let q = pose.rotation.coords;
    if pose
        .translation
        .vector
        .iter()
        .chain(q.iter())
        .all(|v| v.is_finite())
    {
        Ok(())
    } else {
        Err(CorrectionError::NotFinite(what))
    }
}

pub(crate) fn finite_vector(
    what: &'static str,
    v: &nalgebra::Vector6<f64>,
) -> Result<(), CorrectionError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CorrectionError::NotFinite(what))
    }
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), CorrectionError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CorrectionError::BadSetting {
            name,
            value,
            expected: "a positive number",
        })
    }
}

pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<(), CorrectionError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(CorrectionError::BadSetting {
            name,
            value,
            expected: "a non-negative number",
        })
    }
}
