//! The records of a project (format 2): every measurement run and
//! calibration has a stable id, a kind, its settings and its results as
//! typed data, so that a certificate can be written from the record alone
//! and `--record ID` can name it.
//!
//! Ids are `run-N` for measurement runs and `cal-N` for calibrations, N one
//! more than the largest in use ([`super::Project::new_record_id`]); an id
//! is never reused within a project, even after a record is deleted, as
//! long as a higher one remains.

use serde::{Deserialize, Serialize};

/// What a record holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RecordKind {
    /// An ISO 9283 pose test (repeatability, accuracy, drift).
    Iso9283PoseTest,
    /// A hand-eye (AX = YB) calibration.
    HandEyeCalibration,
    /// A stereo camera calibration.
    StereoCalibration,
    /// A laser-cross screen (camera map) calibration.
    LaserCrossScreenCalibration,
    /// An online pose correction run (seed 001 §4.4–4.5).
    CorrectionRun,
    /// An error-compensation calibration against a reference instrument
    /// (interferometer, theodolite; issue 16).
    CompensationCalibration,
    /// Anything else, described by the record's text.
    Other,
}

impl RecordKind {
    /// The kind as shown in the project tree and on certificates.
    pub fn label(self) -> &'static str {
        match self {
            RecordKind::Iso9283PoseTest => "ISO 9283 pose test",
            RecordKind::HandEyeCalibration => "hand-eye calibration",
            RecordKind::StereoCalibration => "stereo camera calibration",
            RecordKind::LaserCrossScreenCalibration => "laser-cross screen calibration",
            RecordKind::CorrectionRun => "online pose correction",
            RecordKind::CompensationCalibration => "error-compensation calibration",
            RecordKind::Other => "other",
        }
    }
}

/// One attained pose of a measurement run (ISO 9283 layout).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseSample {
    /// Pose point index (1 = P1).
    pub point: u32,
    /// Cycle, from 1.
    pub cycle: u32,
    /// Position x (mm).
    pub x_mm: f64,
    /// Position y (mm).
    pub y_mm: f64,
    /// Position z (mm).
    pub z_mm: f64,
    /// Orientation a about X (deg).
    pub a_deg: f64,
    /// Orientation b about Y (deg).
    pub b_deg: f64,
    /// Orientation c about Z (deg).
    pub c_deg: f64,
    /// When the pose was read, on the robot controller's clock (s since
    /// the session's robot was opened); 0 in records migrated from format
    /// 1, which had no timestamps.
    #[serde(default)]
    pub t_s: f64,
}

/// A commanded pose of an ISO 9283 test (ISO 9283 §6.2: P1–P5 in the cube).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandedPose {
    /// "P1" … "P5".
    pub label: String,
    /// Position x (mm, robot base frame).
    pub x_mm: f64,
    /// Position y (mm).
    pub y_mm: f64,
    /// Position z (mm).
    pub z_mm: f64,
    /// Orientation a about X (deg).
    pub a_deg: f64,
    /// Orientation b about Y (deg).
    pub b_deg: f64,
    /// Orientation c about Z (deg).
    pub c_deg: f64,
}

/// The test conditions of an ISO 9283 run (ISO 9283 §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Iso9283Conditions {
    /// The robot under test (maker and model).
    pub robot: String,
    /// The measuring system that read the attained poses.
    pub measuring_system: String,
    /// Cycles per point.
    pub cycles: u32,
    /// Edge of the test cube (mm).
    pub cube_edge_mm: f64,
    /// Path speed of the moves (mm/s).
    pub speed_mm_s: f64,
    /// Load on the flange (kg).
    pub load_kg: f64,
    /// Seed of the virtual rig, where the run was made on it.
    pub virtual_rig_seed: Option<u64>,
    /// How the robot and the measuring system were mounted (ISO 9283
    /// §6.1); `None` where the session does not know (a real rig: the
    /// operator enters it), and a certificate is refused until it is.
    #[serde(default)]
    pub mounting: Option<String>,
    /// The warm-up before the first measured move (ISO 9283 §6.3), as the
    /// session did it ("none"); `None` where not known.
    #[serde(default)]
    pub warm_up: Option<String>,
}

/// The ISO 9283 results of one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Iso9283PointResult {
    /// "P1" … "P5".
    pub point: String,
    /// Attained poses.
    pub n: usize,
    /// Pose repeatability RP (mm).
    pub rp_mm: f64,
    /// RPa (deg).
    pub rpa_deg: f64,
    /// RPb (deg).
    pub rpb_deg: f64,
    /// RPc (deg).
    pub rpc_deg: f64,
    /// Pose accuracy AP (mm), where commanded poses are known.
    pub ap_mm: Option<f64>,
}

/// Groups samples by point ("P1".."Pk", in point order) for the ISO 9283
/// statistics (`pipeline::iso9283`).
pub fn samples_by_point(samples: &[PoseSample]) -> Vec<crate::pipeline::iso9283::PointSamples> {
    let mut numbers: Vec<u32> = samples.iter().map(|s| s.point).collect();
    numbers.sort_unstable();
    numbers.dedup();
    numbers
        .into_iter()
        .map(|n| crate::pipeline::iso9283::PointSamples {
            point: format!("P{n}"),
            samples: samples
                .iter()
                .filter(|s| s.point == n)
                .map(|s| crate::pipeline::iso9283::Attained {
                    cycle: s.cycle,
                    position_mm: nalgebra::Vector3::new(s.x_mm, s.y_mm, s.z_mm),
                    abc_deg: nalgebra::Vector3::new(s.a_deg, s.b_deg, s.c_deg),
                })
                .collect(),
        })
        .collect()
}

/// The ISO 9283 results of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Iso9283Results {
    /// Per point.
    pub points: Vec<Iso9283PointResult>,
    /// The largest RP (mm).
    pub rp_max_mm: f64,
}

/// A measurement run: its raw data, saved as it comes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasurementRun {
    /// Stable id within the project (`run-N`).
    pub id: String,
    /// Display name.
    pub name: String,
    /// What was measured.
    pub kind: RecordKind,
    /// Free text: how it was measured ("virtual ABB IRB 2600, laser cross").
    pub description: String,
    /// When it started (ISO 8601).
    pub started: String,
    /// Test conditions, where the run was made by poselab.
    pub conditions: Option<Iso9283Conditions>,
    /// The commanded poses, where known (not for an imported table).
    pub commanded: Vec<CommandedPose>,
    /// The attained poses, in measurement order.
    pub samples: Vec<PoseSample>,
    /// The results, once the run is complete.
    pub results: Option<Iso9283Results>,
    /// An online correction run's data (kind `CorrectionRun`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction: Option<CorrectionRunRecord>,
}

/// One step of a correction run as the record keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionStepRecord {
    /// Moves made before this measurement.
    pub step: usize,
    /// Time since step 0 (s).
    pub t_s: f64,
    /// Measured error x, y, z (mm), a, b, c (deg).
    pub error: [f64; 6],
    /// The correction commanded after it (error coordinates), if any.
    pub command: Option<[f64; 6]>,
}

/// An online pose correction run (`poselab correction`, the PID tuning
/// panel): the cell, the seed, the gains and every step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionRunRecord {
    /// `iterative` or `pid`.
    pub mode: String,
    /// The cell file's text (RON), so the run can be repeated.
    pub cell: String,
    /// The virtual cell's seed.
    pub seed: u64,
    /// The PID gains per axis x, y, z, a, b, c as (kp, ki, kd), PID mode.
    pub gains: Option<[[f64; 3]; 6]>,
    /// Every step.
    pub steps: Vec<CorrectionStepRecord>,
    /// Within the tolerance (at the end / from some step on).
    pub converged: bool,
    /// Moves or steps to the tolerance.
    pub steps_to_tolerance: Option<usize>,
    /// Why the run stopped early, if it did.
    pub stopped: Option<String>,
}

impl MeasurementRun {
    /// An empty ISO 9283 run record.
    pub fn new(id: &str, name: &str, started: &str) -> Self {
        Self {
            id: id.to_string(),
            name: name.to_string(),
            kind: RecordKind::Iso9283PoseTest,
            description: String::new(),
            started: started.to_string(),
            conditions: None,
            commanded: Vec::new(),
            samples: Vec::new(),
            results: None,
            correction: None,
        }
    }
}

/// A pose with its standard uncertainties, as a calibration result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseResult {
    /// Translation x, y, z (mm).
    pub translation_mm: [f64; 3],
    /// Unit quaternion w, x, y, z.
    pub quaternion_wxyz: [f64; 4],
    /// 1σ of x, y, z (mm), where known.
    pub sigma_mm: Option<[f64; 3]>,
    /// 1σ of the rotation about x, y, z (deg), where known.
    pub sigma_deg: Option<[f64; 3]>,
}

/// The typed result of a hand-eye calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandEyeResult {
    /// The solver.
    pub method: String,
    /// Stations used.
    pub stations: usize,
    /// X = `T_flange<-target`.
    pub flange_from_target: PoseResult,
    /// Y = `T_meas<-base`.
    pub meas_from_base: PoseResult,
    /// The seed's e_m (mean relative-motion error norm).
    pub e_m: f64,
    /// RMS position residual (mm).
    pub rms_mm: f64,
    /// RMS rotation residual (deg).
    pub rms_deg: f64,
}

/// One line of a compensation calibration's ± table (seed 000, "System
/// Calibration"): the largest |error| over the range before and after
/// compensation, on the calibration runs and on held-out runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompensationLine {
    /// The axis (`x` … `c`).
    pub axis: String,
    /// The unit of the range ("mm", "deg").
    pub unit: String,
    /// The calibrated range relative to home [min, max].
    pub range: [f64; 2],
    /// Largest |measured − reference| before compensation (mm or deg).
    pub before_max_abs: f64,
    /// Largest |error| after compensation on the calibration runs.
    pub after_max_abs: f64,
    /// Largest |error| after compensation on the held-out runs, where
    /// there were any.
    pub held_out_max_abs: Option<f64>,
    /// RMS on the held-out runs.
    pub held_out_rms: Option<f64>,
}

/// The typed result of an error-compensation calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompensationResult {
    /// The fitted model of each axis (as in MODEL.ron).
    pub models: Vec<crate::pipeline::compensation::AxisModel>,
    /// The ± table, one line per axis.
    pub lines: Vec<CompensationLine>,
    /// Serial numbers of the reference instruments used, as listed in
    /// `project.certificate.reference_instruments` (matched by `serial`).
    pub instrument_serials: Vec<String>,
    /// Laser-cross frames averaged per stop (mean over the session).
    pub frames_per_stop: f64,
}

/// A calibration's typed result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
// A record is stored and read once per project load, never in bulk: the
// size difference of the variants costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
pub enum CalibrationResult {
    /// Hand-eye X and Y.
    HandEye(HandEyeResult),
    /// Error compensation against a reference instrument.
    Compensation(CompensationResult),
}

/// One calibration done in the project.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRecord {
    /// Stable id within the project (`cal-N`).
    pub id: String,
    /// Display name, unique within the project.
    pub name: String,
    /// What was calibrated.
    pub kind: RecordKind,
    /// When (ISO 8601).
    pub date: String,
    /// The settings it was made with (robot, measuring system, method, …).
    pub settings: Vec<(String, String)>,
    /// The typed result, where the kind has one.
    pub result: Option<CalibrationResult>,
    /// The result as key/value lines for display.
    pub summary: Vec<(String, String)>,
    /// The engineer's annotation (free text).
    #[serde(default)]
    pub notes: String,
}

/// A record of either list, found by id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RecordRef<'a> {
    /// A measurement run.
    Run(&'a MeasurementRun),
    /// A calibration.
    Calibration(&'a CalibrationRecord),
}
