//! A positioning stage of a calibration session: a precision translation
//! stage (position in mm) or a rotary stage (angle in degrees), moved to a
//! commanded position and left to settle before the reference instrument
//! and the system under calibration read it (seed 000, "System
//! Calibration").

use thiserror::Error;

/// Errors of stage commands.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StageError {
    /// The commanded position is outside the travel.
    #[error("{stage}: position {position} {unit} is outside the travel [{min}, {max}]")]
    OutOfTravel {
        /// The stage.
        stage: String,
        /// The commanded position.
        position: f64,
        /// Its unit ("mm" or "deg").
        unit: &'static str,
        /// Lower end of the travel.
        min: f64,
        /// Upper end of the travel.
        max: f64,
    },
    /// The command is unusable (not finite).
    #[error("{stage}: bad command: {message}")]
    BadCommand {
        /// The stage.
        stage: String,
        /// What is wrong.
        message: String,
    },
    /// The controller failed (real drivers).
    #[error("{stage}: controller: {message}")]
    Controller {
        /// The stage.
        stage: String,
        /// What went wrong.
        message: String,
    },
}

/// What a stage moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageKind {
    /// A linear axis; positions in mm.
    TranslationMm,
    /// A rotary axis; positions in degrees.
    RotationDeg,
}

impl StageKind {
    /// The unit of positions, as printed.
    pub fn unit(self) -> &'static str {
        match self {
            StageKind::TranslationMm => "mm",
            StageKind::RotationDeg => "deg",
        }
    }
}

/// What a stage is.
#[derive(Debug, Clone, PartialEq)]
pub struct StageInfo {
    /// Maker, model and serial, for records.
    pub name: String,
    /// Linear or rotary.
    pub kind: StageKind,
    /// Lower end of the travel (mm or deg, see `kind`).
    pub min: f64,
    /// Upper end of the travel.
    pub max: f64,
}

/// A one-axis positioning stage.
///
/// `Send` so that a session can run on a worker thread.
pub trait Stage: Send {
    /// Name, kind and travel.
    fn info(&self) -> StageInfo;

    /// Moves to `position` (mm or deg, see [`StageInfo::kind`]) and returns
    /// once the stage has settled.
    fn move_to(&mut self, position: f64) -> Result<(), StageError>;

    /// The last commanded position (the stage's own encoder reading is not
    /// the reference: the reference instrument is).
    fn commanded_position(&self) -> f64;
}
