//! The project (session) file: everything a measurement session needs to be
//! resumed or audited, in human-readable RON.
//!
//! - Versioned: `format` is [`PROJECT_FORMAT_VERSION`]; a file from a newer
//!   poselab is refused with a clear message, never half-read and
//!   re-saved (which would silently drop what this version does not know).
//!   A format-1 file is migrated in memory (ids assigned, kinds typed) and
//!   saved as format 2 on the next save, the original kept as `.bak`.
//! - Records ([`records`]) have stable ids (`run-N`, `cal-N`), a kind, and
//!   their settings and results as typed data.
//! - Errors name the position in the file (line:column, 1-based).
//! - Saving is atomic: the new contents go to a temporary file in the same
//!   folder, are flushed to disk, the previous file is copied to
//!   `<name>.bak`, and the temporary file is renamed over the original. A
//!   crash at any point leaves either the old or the new file whole.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

mod format1;
pub mod record_edit;
pub mod records;

pub use record_edit::{RecordEditError, RemovedRecord};
pub use records::{
    CalibrationRecord, CalibrationResult, CommandedPose, CompensationLine, CompensationResult,
    HandEyeResult, Iso9283Conditions, Iso9283PointResult, Iso9283Results, MeasurementRun,
    PoseResult, PoseSample, RecordKind, RecordRef,
};

/// The project format this poselab writes; format 1 is read and migrated
/// ([`format1`]).
pub const PROJECT_FORMAT_VERSION: u32 = 2;

/// Errors of loading and saving projects.
#[derive(Debug, Error)]
pub enum ProjectError {
    /// The file could not be read or written.
    #[error("{action}: {source}: {path}")]
    Io {
        /// What was being done.
        action: &'static str,
        /// The cause.
        source: std::io::Error,
        /// The file.
        path: String,
    },
    /// The file is not valid RON for a project.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The records break the project's own rules (an id missing or used
    /// twice); no position in the file names that.
    #[error("{path}: {message}")]
    BadRecords {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The file was written by a newer poselab.
    #[error("{path}: project format {found} is newer than this poselab supports ({PROJECT_FORMAT_VERSION}); update poselab to open it")]
    NewerFormat {
        /// The file.
        path: String,
        /// The version found.
        found: u32,
    },
    /// The project could not be serialised (a bug).
    #[error("cannot serialise project: {0}")]
    Serialise(String),
}

/// A stated uncertainty of a reference instrument, as its calibration
/// certificate gives it: the expanded uncertainty U with its coverage
/// factor k (so u = U / k, a normal distribution), in `mm` (positions,
/// displacements) or `deg` (angles).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatedUncertainty {
    /// The expanded uncertainty U.
    pub expanded: f64,
    /// Its unit: `mm` or `deg`.
    pub unit: String,
    /// The coverage factor k the certificate states with U.
    pub coverage_factor: f64,
    /// Degrees of freedom of u, where the certificate states them (`None`:
    /// infinite, the usual reading of a certificate's U with k = 2).
    #[serde(default)]
    pub dof: Option<f64>,
}

/// A reference instrument used for the certificate's traceability chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ReferenceInstrument {
    /// What it is ("laser interferometer").
    pub kind: String,
    /// Maker and model.
    pub model: String,
    /// Serial number.
    pub serial: String,
    /// Date of its last calibration (ISO 8601).
    pub calibrated_on: String,
    /// Its calibration certificate number.
    pub certificate: String,
    /// Its stated uncertainty, as written on its certificate ("±0.5 µm").
    pub uncertainty: String,
    /// The date its calibration expires (ISO 8601); a certificate of a
    /// measurement made after it is refused unless overridden.
    #[serde(default)]
    pub calibration_due: String,
    /// The measuring systems whose readings it is the traceable reference
    /// for, as parts of the name a record gives them ("pose meter" matches
    /// "virtual pose meter (σ 0.75 µm, 1″)", case-insensitively).
    #[serde(default)]
    pub measures: Vec<String>,
    /// The numeric uncertainties its certificate states (the budget's
    /// type B contributions).
    #[serde(default)]
    pub stated: Vec<StatedUncertainty>,
    /// The relative length error per kelvin of temperature change it
    /// leaves uncompensated (1/K), where its certificate states one.
    #[serde(default)]
    pub temperature_coefficient_per_k: Option<f64>,
}

/// The calibration laboratory (ISO/IEC 17025 §7.8.2.1 b).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Laboratory {
    /// Name.
    pub name: String,
    /// Postal address.
    pub address: String,
    /// Where the work was done, if not at the address (a customer's site).
    pub site: String,
    /// Prefix of its certificate ids ("PL" → `PL-run-1-01`).
    pub certificate_prefix: String,
}

/// The environmental conditions during the measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Environment {
    /// Mean air temperature (°C).
    pub temperature_c: Option<f64>,
    /// Half-width of its variation during the measurement (K), read as a
    /// rectangular distribution.
    pub temperature_variation_k: Option<f64>,
    /// Relative humidity (%).
    pub humidity_percent: Option<f64>,
}

/// What a decision rule tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SpecifiedQuantity {
    /// The largest pose repeatability RP of an ISO 9283 test (mm).
    RpMax,
    /// The largest pose accuracy AP of an ISO 9283 test (mm).
    ApMax,
}

/// A specification and the decision rule of the conformity statement
/// (ISO/IEC 17025 §7.8.6; ILAC-G8): conforming when the value is at most
/// `limit − guard_band` (a guard band of 0 is simple acceptance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecisionRule {
    /// The quantity specified.
    pub quantity: SpecifiedQuantity,
    /// The upper limit (mm).
    pub limit: f64,
    /// The guard band subtracted from the limit (mm).
    pub guard_band: f64,
    /// Where the specification comes from ("ABB IRB 2600 data sheet").
    pub source: String,
}

/// A certificate issued from a record of this project.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IssuedCertificate {
    /// Its unique id.
    pub id: String,
    /// The record it certifies.
    pub record: String,
    /// SHA-256 of the record's canonical serialisation (hex).
    pub record_sha256: String,
    /// Date of issue (ISO 8601).
    pub issued_on: String,
    /// The id of the certificate it replaces, for a reissue.
    pub replaces: Option<String>,
}

/// What goes on the test certificate besides the results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct CertificateMeta {
    /// Customer name.
    pub customer: String,
    /// Operator who measured.
    pub operator: String,
    /// Robot under test (model and serial).
    pub robot_under_test: String,
    /// Serial numbers of poselab's own measuring instruments (cameras, fixture).
    pub instrument_serials: Vec<String>,
    /// The reference instruments and their calibration dates.
    pub reference_instruments: Vec<ReferenceInstrument>,
    /// Free-text notes (environment, load, speed).
    pub notes: String,
    /// The laboratory.
    #[serde(default)]
    pub laboratory: Laboratory,
    /// The customer's address.
    #[serde(default)]
    pub customer_address: String,
    /// Who authorises the certificate (name and function).
    #[serde(default)]
    pub authoriser: String,
    /// The condition of the item on receipt ("new, no visible damage").
    #[serde(default)]
    pub item_condition: String,
    /// Environmental conditions during the measurement.
    #[serde(default)]
    pub environment: Environment,
    /// The specification and decision rule, where the customer gives one.
    #[serde(default)]
    pub decision_rule: Option<DecisionRule>,
    /// Certificates issued from this project (reissues name what they replace).
    #[serde(default)]
    pub issued: Vec<IssuedCertificate>,
}

/// Where measurements come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RigConnection {
    /// The simulated rig of `sim/`, with the seed of its random processes.
    Virtual {
        /// Seed of every random process of the virtual rig.
        seed: u64,
    },
}

/// The measurement set-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigDescription {
    /// Where data comes from.
    pub connection: RigConnection,
    /// Robots on the rig, by model name ("ABB IRB 2600").
    pub robots: Vec<String>,
    /// Measuring systems ("laser-cross fixture", "IR stereo").
    pub measuring_systems: Vec<String>,
}

impl Default for RigDescription {
    fn default() -> Self {
        Self {
            connection: RigConnection::Virtual { seed: 1 },
            robots: Vec::new(),
            measuring_systems: Vec::new(),
        }
    }
}

/// A poselab project.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Project {
    /// File format version ([`PROJECT_FORMAT_VERSION`]).
    pub format: u32,
    /// Display name.
    pub name: String,
    /// The measurement set-up.
    pub rig: RigDescription,
    /// Calibrations done.
    pub calibrations: Vec<CalibrationRecord>,
    /// Measurement runs.
    pub runs: Vec<MeasurementRun>,
    /// Certificate metadata.
    pub certificate: CertificateMeta,
}

impl Default for Project {
    fn default() -> Self {
        Self {
            format: PROJECT_FORMAT_VERSION,
            name: "Untitled".into(),
            rig: RigDescription::default(),
            calibrations: Vec::new(),
            runs: Vec::new(),
            certificate: CertificateMeta::default(),
        }
    }
}

/// Only the version, read first so that a newer file is refused by version
/// and not by whatever field it added.
#[derive(Deserialize)]
#[serde(rename = "Project")]
struct VersionProbe {
    format: u32,
}

impl Project {
    /// Parses a project from RON text; `path` names it in errors.
    pub fn from_ron(text: &str, path: &str) -> Result<Self, ProjectError> {
        let parse_error = |e: ron::error::SpannedError| ProjectError::Parse {
            path: path.to_string(),
            line: e.position.line,
            column: e.position.col,
            message: e.code.to_string(),
        };
        let probe: VersionProbe = ron::from_str(text).map_err(parse_error)?;
        if probe.format > PROJECT_FORMAT_VERSION {
            return Err(ProjectError::NewerFormat {
                path: path.to_string(),
                found: probe.format,
            });
        }
        if probe.format <= 1 {
            let v1: format1::ProjectV1 = ron::from_str(text).map_err(parse_error)?;
            return Ok(v1.migrate());
        }
        let project: Project = ron::from_str(text).map_err(parse_error)?;
        project.check_ids(path)?;
        Ok(project)
    }

    /// Refuses a file whose record ids are missing or repeated (an id must
    /// name one record).
    fn check_ids(&self, path: &str) -> Result<(), ProjectError> {
        let mut seen = std::collections::HashSet::new();
        let ids = self
            .runs
            .iter()
            .map(|r| r.id.as_str())
            .chain(self.calibrations.iter().map(|c| c.id.as_str()));
        for id in ids {
            if id.trim().is_empty() || !seen.insert(id) {
                return Err(ProjectError::BadRecords {
                    path: path.to_string(),
                    message: if id.trim().is_empty() {
                        "a record has an empty id".into()
                    } else {
                        format!("record id \"{id}\" is used twice")
                    },
                });
            }
        }
        Ok(())
    }

    /// A new record id `PREFIX-N` (`run`, `cal`), N one more than the
    /// largest such id in the project.
    pub fn new_record_id(&self, prefix: &str) -> String {
        let largest = self
            .runs
            .iter()
            .map(|r| r.id.as_str())
            .chain(self.calibrations.iter().map(|c| c.id.as_str()))
            .filter_map(|id| {
                id.strip_prefix(prefix)?
                    .strip_prefix('-')?
                    .parse::<u64>()
                    .ok()
            })
            .max()
            .unwrap_or(0);
        format!("{prefix}-{}", largest + 1)
    }

    /// The record with `id`.
    pub fn record(&self, id: &str) -> Option<RecordRef<'_>> {
        self.runs
            .iter()
            .find(|r| r.id == id)
            .map(RecordRef::Run)
            .or_else(|| {
                self.calibrations
                    .iter()
                    .find(|c| c.id == id)
                    .map(RecordRef::Calibration)
            })
    }

    /// The measurement run with `id`, to append to.
    pub fn run_mut(&mut self, id: &str) -> Option<&mut MeasurementRun> {
        self.runs.iter_mut().find(|r| r.id == id)
    }

    /// The project as RON text.
    pub fn to_ron(&self) -> Result<String, ProjectError> {
        let config = ron::ser::PrettyConfig::new().struct_names(true);
        ron::ser::to_string_pretty(self, config).map_err(|e| ProjectError::Serialise(e.to_string()))
    }

    /// Loads a project file. Never writes anything.
    pub fn load(path: &Path) -> Result<Self, ProjectError> {
        let bytes = std::fs::read(path).map_err(|source| ProjectError::Io {
            action: "cannot read project",
            source,
            path: path.display().to_string(),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let prefix = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = prefix.iter().filter(|&&b| b == b'\n').count() + 1;
            let column = prefix.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
            ProjectError::Parse {
                path: path.display().to_string(),
                line,
                column,
                message: "not valid UTF-8".into(),
            }
        })?;
        Self::from_ron(&text, &path.display().to_string())
    }

    /// Saves atomically, keeping the previous file as `<path>.bak`.
    pub fn save(&self, path: &Path) -> Result<(), ProjectError> {
        save_text_atomically(path, &self.to_ron()?)
    }
}

/// Writes `text` to `path` atomically as the module doc describes (the
/// previous file kept as `<path>.bak`); also used for the other files
/// poselab rewrites in place (the laser-cross rig).
pub fn save_text_atomically(path: &Path, text: &str) -> Result<(), ProjectError> {
    let io = |action: &'static str, p: &Path| {
        let p = p.display().to_string();
        move |source| ProjectError::Io {
            action,
            source,
            path: p,
        }
    };
    let tmp = sibling(path, ".tmp");
    {
        let mut file =
            std::fs::File::create(&tmp).map_err(io("cannot create temporary file", &tmp))?;
        file.write_all(text.as_bytes())
            .map_err(io("cannot write temporary file", &tmp))?;
        file.sync_all()
            .map_err(io("cannot flush temporary file", &tmp))?;
    }
    if path.exists() {
        let bak = sibling(path, ".bak");
        if let Err(e) = std::fs::copy(path, &bak) {
            let _ = std::fs::remove_file(&tmp);
            return Err(io("cannot keep backup", &bak)(e));
        }
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io("cannot replace file", path)(e)
    })
}

/// The current UTC time as ISO 8601 (`2026-12-12T19:04:05Z`), for record
/// time stamps.
pub fn now_iso8601() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    iso8601_from_unix(secs)
}

/// ISO 8601 UTC text of a Unix time (Howard Hinnant's civil-from-days).
fn iso8601_from_unix(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// `path` with `suffix` appended to its file name (`demo.ron` → `demo.ron.bak`).
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(suffix);
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample_project() -> Project {
        Project {
            name: "Cell 4 acceptance".into(),
            rig: RigDescription {
                connection: RigConnection::Virtual { seed: 42 },
                robots: vec!["ABB IRB 2600".into()],
                measuring_systems: vec!["laser-cross fixture".into()],
            },
            calibrations: vec![CalibrationRecord {
                id: "cal-1".into(),
                name: "stereo-1".into(),
                kind: RecordKind::StereoCalibration,
                date: "2026-12-01".into(),
                settings: vec![("cameras".into(), "2".into())],
                result: None,
                summary: vec![("rms_px".into(), "0.031".into())],
                notes: String::new(),
            }],
            runs: vec![MeasurementRun {
                id: "run-1".into(),
                name: "run-1".into(),
                kind: RecordKind::Iso9283PoseTest,
                description: "ISO 9283 repeatability".into(),
                started: "2026-12-02T10:00:00Z".into(),
                conditions: Some(Iso9283Conditions {
                    robot: "ABB IRB 2600".into(),
                    measuring_system: "laser-cross fixture".into(),
                    cycles: 30,
                    cube_edge_mm: 630.5,
                    speed_mm_s: 1000.0,
                    load_kg: 12.0,
                    virtual_rig_seed: Some(42),
                    mounting: Some("floor".into()),
                    warm_up: None,
                }),
                commanded: vec![CommandedPose {
                    label: "P1".into(),
                    x_mm: 1200.0,
                    y_mm: 0.0,
                    z_mm: 900.0,
                    a_deg: 180.0,
                    b_deg: 0.0,
                    c_deg: 0.0,
                }],
                results: None,
                correction: None,
                samples: vec![PoseSample {
                    point: 1,
                    cycle: 1,
                    x_mm: 1200.125,
                    y_mm: -0.1 + 0.2,
                    z_mm: 1e-17,
                    a_deg: 179.99999999,
                    b_deg: 0.0,
                    c_deg: -90.0,
                    t_s: 12.5,
                }],
            }],
            certificate: CertificateMeta {
                customer: "ACME \"Drilling\" GmbH".into(),
                operator: "J. Doe".into(),
                reference_instruments: vec![ReferenceInstrument {
                    kind: "laser interferometer".into(),
                    calibrated_on: "2026-06-30".into(),
                    ..Default::default()
                }],
                ..Default::default()
            },
            ..Default::default()
        }
    }

    #[test]
    fn unix_times_format_as_iso8601() {
        assert_eq!(iso8601_from_unix(0), "1970-01-01T00:00:00Z");
        assert_eq!(iso8601_from_unix(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(iso8601_from_unix(1_797_102_245), "2026-12-12T19:04:05Z");
    }

    #[test]
    fn round_trip_is_exact_including_floats() {
        let p = sample_project();
        let back = Project::from_ron(&p.to_ron().unwrap(), "p.ron").unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn save_is_atomic_and_keeps_a_backup() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.ron");
        let mut p = sample_project();
        p.save(&path).unwrap();
        assert!(
            !sibling(&path, ".bak").exists(),
            "nothing to back up on first save"
        );
        p.name = "second".into();
        p.save(&path).unwrap();
        assert_eq!(Project::load(&path).unwrap().name, "second");
        assert_eq!(
            Project::load(&sibling(&path, ".bak")).unwrap().name,
            "Cell 4 acceptance"
        );
        assert!(!sibling(&path, ".tmp").exists());
    }

    #[test]
    fn newer_format_is_refused_and_nothing_is_touched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("new.ron");
        let text = sample_project()
            .to_ron()
            .unwrap()
            .replace("format: 2", "format: 7");
        std::fs::write(&path, &text).unwrap();
        match Project::load(&path) {
            Err(ProjectError::NewerFormat { found: 7, .. }) => {}
            other => panic!("expected NewerFormat, got {other:?}"),
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        // A newer file with fields this version does not know is refused by
        // version, not by the unknown field.
        let extra = text.replacen("name:", "future_field: 3, name:", 1);
        assert!(matches!(
            Project::from_ron(&extra, "x"),
            Err(ProjectError::NewerFormat { .. })
        ));
    }

    #[test]
    fn corrupt_file_names_the_position() {
        let text = sample_project().to_ron().unwrap();
        let broken = text.replacen("robots: [", "robots: [@", 1);
        match Project::from_ron(&broken, "p.ron") {
            Err(ProjectError::Parse { line, column, .. }) => {
                let expected_line = text.lines().position(|l| l.contains("robots: [")).unwrap() + 1;
                assert_eq!(line, expected_line);
                assert!(column > 1);
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.ron");
        std::fs::write(&path, b"Project(\n  name: \"\xff\xfe\"").unwrap();
        match Project::load(&path) {
            Err(ProjectError::Parse {
                line: 2,
                column: 10,
                ..
            }) => {}
            other => panic!("expected a UTF-8 error at 2:10, got {other:?}"),
        }
        assert!(matches!(
            Project::load(&dir.path().join("missing.ron")),
            Err(ProjectError::Io { .. })
        ));
    }

    #[test]
    fn shipped_demo_project_loads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("projects/demo.ron");
        let p = Project::load(&path).unwrap();
        assert_eq!(p.format, PROJECT_FORMAT_VERSION);
        assert!(matches!(p.rig.connection, RigConnection::Virtual { .. }));
    }

    #[test]
    fn a_format_1_project_is_migrated_and_saved_as_format_2_keeping_the_original() {
        let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/project_format1.ron");
        let original = std::fs::read(&fixture).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.ron");
        std::fs::write(&path, &original).unwrap();

        let p = Project::load(&path).unwrap();
        assert_eq!(p.format, 2);
        assert_eq!(p.runs.len(), 1);
        let run = &p.runs[0];
        assert_eq!(
            (run.id.as_str(), run.kind),
            ("run-1", RecordKind::Iso9283PoseTest)
        );
        assert!(run.description.contains("pose meter"));
        assert_eq!(run.samples.len(), 2);
        assert_eq!(run.samples[1].x_mm, 1200.0101);
        assert_eq!(run.samples[1].t_s, 0.0, "format 1 had no timestamps");
        assert!(run.conditions.is_none() && run.commanded.is_empty() && run.results.is_none());
        let kinds: Vec<_> = p
            .calibrations
            .iter()
            .map(|c| (c.id.as_str(), c.kind))
            .collect();
        assert_eq!(
            kinds,
            vec![
                ("cal-1", RecordKind::HandEyeCalibration),
                ("cal-2", RecordKind::StereoCalibration)
            ]
        );
        assert_eq!(
            p.calibrations[0].summary[0],
            ("method".into(), "refined".into())
        );
        assert!(
            matches!(p.record("cal-2"), Some(RecordRef::Calibration(c)) if c.name == "stereo-1")
        );
        assert!(matches!(p.record("run-1"), Some(RecordRef::Run(r)) if r.samples.len() == 2));
        assert_eq!(p.record("run-9"), None);
        assert_eq!(p.new_record_id("run"), "run-2");
        assert_eq!(p.new_record_id("cal"), "cal-3");

        // Loading writes nothing; saving writes format 2 and keeps the
        // format-1 original byte for byte.
        assert_eq!(std::fs::read(&path).unwrap(), original);
        p.save(&path).unwrap();
        assert_eq!(std::fs::read(sibling(&path, ".bak")).unwrap(), original);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("format: 2") && text.contains("id: \"run-1\""));
        assert_eq!(Project::load(&path).unwrap(), p);
    }

    #[test]
    fn record_ids_must_be_unique_and_present() {
        let mut p = sample_project();
        p.calibrations[0].id = "run-1".into();
        let text = p.to_ron().unwrap();
        match Project::from_ron(&text, "p.ron") {
            Err(ProjectError::BadRecords { message, .. }) => {
                assert!(message.contains("\"run-1\" is used twice"), "{message}")
            }
            other => panic!("expected a duplicate-id error, got {other:?}"),
        }
        p.calibrations[0].id = " ".into();
        assert!(matches!(
            Project::from_ron(&p.to_ron().unwrap(), "p.ron"),
            Err(ProjectError::BadRecords { message, .. }) if message.contains("empty id")
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let text = String::from_utf8_lossy(&bytes);
            let _ = Project::from_ron(&text, "fuzz.ron");
        }

        #[test]
        fn mutated_valid_files_never_panic(cut in 0usize..2000, insert in "[\\[\\](),:\"a-z0-9 ]{0,8}") {
            let text = sample_project().to_ron().unwrap();
            let at = cut.min(text.len());
            let at = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
            let mutated = format!("{}{}{}", &text[..at], insert, &text[at..]);
            let _ = Project::from_ron(&mutated, "fuzz.ron");
        }
    }
}
