//! Project format 1 (poselab up to 0.1, December 2026) and its migration to
//! the current format: records had no ids, their kind was free text and
//! runs kept only their samples. Loading a format-1 file migrates it in
//! memory; the first save writes the current format and keeps the
//! original as `<name>.bak`.

use serde::Deserialize;

use super::records::{CalibrationRecord, MeasurementRun, PoseSample, RecordKind};
use super::{CertificateMeta, Project, RigDescription, PROJECT_FORMAT_VERSION};

#[derive(Deserialize)]
#[serde(rename = "CalibrationRecord")]
struct CalibrationRecordV1 {
    name: String,
    kind: String,
    date: String,
    summary: Vec<(String, String)>,
}

#[derive(Deserialize)]
#[serde(rename = "MeasurementRun")]
struct MeasurementRunV1 {
    name: String,
    kind: String,
    started: String,
    samples: Vec<PoseSample>,
}

#[derive(Deserialize)]
#[serde(rename = "Project")]
pub(super) struct ProjectV1 {
    #[allow(dead_code)]
    format: u32,
    name: String,
    rig: RigDescription,
    calibrations: Vec<CalibrationRecordV1>,
    runs: Vec<MeasurementRunV1>,
    certificate: CertificateMeta,
}

/// The kind a format-1 calibration's free text names.
fn calibration_kind(text: &str) -> RecordKind {
    let t = text.to_ascii_lowercase();
    if t.contains("hand-eye") || t.contains("hand eye") {
        RecordKind::HandEyeCalibration
    } else if t.contains("stereo") {
        RecordKind::StereoCalibration
    } else if t.contains("screen") {
        RecordKind::LaserCrossScreenCalibration
    } else {
        RecordKind::Other
    }
}

impl ProjectV1 {
    /// The same project in the current format: ids `run-1`, `run-2`, … and
    /// `cal-1`, … in file order; every format-1 run is an ISO 9283 table
    /// (the only kind format 1 could hold), its text kept as the
    /// description; no conditions, commanded poses or results (format 1
    /// did not keep them: they are not invented).
    pub(super) fn migrate(self) -> Project {
        let runs = self
            .runs
            .into_iter()
            .enumerate()
            .map(|(i, r)| MeasurementRun {
                id: format!("run-{}", i + 1),
                name: r.name,
                kind: RecordKind::Iso9283PoseTest,
                description: r.kind,
                started: r.started,
                conditions: None,
                commanded: Vec::new(),
                samples: r.samples,
                results: None,
                correction: None,
            })
            .collect();
        let calibrations = self
            .calibrations
            .into_iter()
            .enumerate()
            .map(|(i, c)| CalibrationRecord {
                id: format!("cal-{}", i + 1),
                kind: calibration_kind(&c.kind),
                name: c.name,
                date: c.date,
                settings: Vec::new(),
                result: None,
                summary: c.summary,
                notes: String::new(),
            })
            .collect();
        Project {
            format: PROJECT_FORMAT_VERSION,
            name: self.name,
            rig: self.rig,
            calibrations,
            runs,
            certificate: self.certificate,
        }
    }
}
