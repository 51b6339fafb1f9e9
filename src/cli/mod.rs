//! The headless command line (FORMATS.md). Each subcommand lives in its own
//! file and exists only once its pipeline does.
//!
//! Exit status: 0 success, 2 malformed or unusable input (one message on
//! stderr naming the file and the place), 1 any other failure.

pub mod calibrate_camera;
pub mod calibrate_session;
pub mod certificate;
pub mod compensation;
pub mod correction;
pub mod cross;
pub mod handeye;
pub mod handeye_capture;
pub mod iso9283_run;
pub mod lasercross;
pub mod lasercross_screen;
pub mod repeatability;
pub mod seed_experiments;
pub mod stereo_capture;
pub mod targets;
pub mod triangulate;

use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use crate::formats::ReadError;

/// Exit status for malformed input (FORMATS.md).
pub const EXIT_BAD_INPUT: i32 = 2;

/// A CLI failure: what to print and the exit status.
#[derive(Debug)]
pub struct CliError {
    /// Exit status (2 for bad input).
    pub status: i32,
    /// The one-line message for stderr.
    pub message: String,
}

impl CliError {
    /// Malformed or unusable input (exit 2).
    pub fn bad_input(message: impl std::fmt::Display) -> Self {
        Self {
            status: EXIT_BAD_INPUT,
            message: message.to_string(),
        }
    }

    /// Any other failure (exit 1).
    pub fn failure(message: impl std::fmt::Display) -> Self {
        Self {
            status: 1,
            message: message.to_string(),
        }
    }
}

/// Output format of a subcommand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OutputFormat {
    /// One JSON document (FORMATS.md).
    Json,
    /// CSV with a header line.
    Csv,
}

/// poselab: metrology workbench for industrial-robot pose measurement.
///
/// With no subcommand, opens the workbench on the demo project (or on
/// --project FILE) wired to the virtual rig.
#[derive(Debug, Parser)]
#[command(name = "poselab", version, about, long_about = None)]
pub struct Cli {
    /// Project file to open in the workbench (default: projects/demo.ron).
    #[arg(long, value_name = "FILE", global = false)]
    pub project: Option<PathBuf>,
    /// The headless subcommand; none opens the workbench.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The headless subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the program version.
    Version,
    /// ISO 9283 pose repeatability (RP, RPa, RPb, RPc) of a measurement table
    /// `point,cycle,x,y,z,a,b,c`.
    Repeatability {
        /// The measurement table (CSV).
        meas: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value = "json")]
        format: OutputFormat,
    },
    /// Calibrate one camera from planar boards or a 3D point set (FORMATS.md).
    CalibrateCamera {
        /// Observation file: views of object points and their pixels.
        obs: PathBuf,
        /// Output format (json only).
        #[arg(long, value_enum, default_value = "json")]
        format: OutputFormat,
    },
    /// Triangulate targets seen by a calibrated rig (FORMATS.md).
    Triangulate {
        /// Rig file: the calibrated cameras.
        rig: PathBuf,
        /// Observation file: one raw pixel per camera per target.
        obs: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value = "json")]
        format: OutputFormat,
    },
    /// Find the laser cross in an image: centre, tilt, per-line angles (FORMATS.md `cross`).
    Cross(cross::CrossArgs),
    /// Find every circular target in a grayscale image (FORMATS.md).
    Targets(targets::TargetsArgs),
    /// The laser-cross fixture's 6-DoF deviation from reference and current crosses.
    Lasercross(lasercross::LaserCrossArgs),
    /// One laser-cross screen's image_from_screen from a dot-grid image
    /// (README "lasercross-screen"); --write stores it in the rig.
    LasercrossScreen(lasercross_screen::LaserCrossScreenArgs),
    /// Hand-eye calibration: X = flange_from_target and Y = meas_from_base
    /// from a station table (FORMATS.md).
    Handeye(handeye::HandeyeArgs),
    /// The hand-eye wizard's capture on the virtual cell and its `refined`
    /// solution (README "handeye-capture"); --out writes the station table.
    HandeyeCapture(handeye_capture::HandeyeCaptureArgs),
    /// Plan and run an ISO 9283 pose test on the project's virtual rig
    /// (FORMATS.md `iso9283-run`); --save stores it in the project.
    Iso9283Run(iso9283_run::Iso9283RunArgs),
    /// Guided calibration sessions against the interferometer and the
    /// theodolite on the virtual bench, fitted and checked on held-out runs
    /// (README "calibrate-session"); --save stores the record.
    CalibrateSession(calibrate_session::CalibrateSessionArgs),
    /// Fit an error-compensation model to a reference-instrument
    /// calibration table, or apply one (FORMATS.md `compensation`).
    Compensation(compensation::CompensationArgs),
    /// Seed 001 §3.2–3.4 on the virtual stereo rig: calibration, 3D
    /// distance and 6D accuracy tables (README "seed-experiments").
    SeedExperiments(seed_experiments::SeedExperimentsArgs),
    /// The Stereo panel's capture on the virtual IR stereo system:
    /// calibration, matched and triangulated targets with σ and the
    /// bias-corrected points (README "stereo-capture").
    StereoCapture(stereo_capture::StereoCaptureArgs),
    /// Online correction of the drilling spindle on the virtual cell,
    /// iterative or PID (FORMATS.md "Online pose correction").
    Correction(correction::CorrectionArgs),
    /// Write the signed PDF (and CSV) certificate of a record (FORMATS.md
    /// "Test certificates").
    Certificate(certificate::CertificateArgs),
    /// Check a certificate PDF against its project: signature, rendering,
    /// record hash.
    VerifyCertificate(certificate::VerifyCertificateArgs),
    /// Make a new laboratory signing key (Ed25519) for certificates.
    CertificateKey(certificate::CertificateKeyArgs),
}

/// Reads an input file as text ([`crate::formats::read_text`]); a missing or
/// unreadable file is bad input, and so is text that is not UTF-8 (named
/// by file, line and column).
pub(crate) fn read_input(path: &Path) -> Result<String, CliError> {
    read_text_or(path, |e| {
        format!("failed to read input ({e}): {}", path.display())
    })
}

/// [`read_input`] with the subcommand's own message for a file that cannot
/// be read at all.
pub(crate) fn read_text_or(
    path: &Path,
    io_message: impl FnOnce(&std::io::Error) -> String,
) -> Result<String, CliError> {
    crate::formats::read_text(path).map_err(|e| match e {
        ReadError::Io { source, .. } => CliError::bad_input(io_message(&source)),
        ReadError::NotText(e) => CliError::bad_input(e),
    })
}

/// Runs a headless subcommand, printing its output on stdout.
pub fn run(command: &Command) -> Result<(), CliError> {
    match command {
        Command::Version => {
            println!("poselab {}", crate::VERSION);
            Ok(())
        }
        Command::Repeatability { meas, format } => repeatability::run(meas, *format),
        Command::Cross(args) => cross::run(args),
        Command::Targets(args) => targets::run(args),
        Command::Lasercross(args) => lasercross::run(args),
        Command::LasercrossScreen(args) => lasercross_screen::run(args),
        Command::Handeye(args) => handeye::run(args),
        Command::SeedExperiments(args) => seed_experiments::run(args),
        Command::Compensation(args) => compensation::run(args),
        Command::CalibrateSession(args) => calibrate_session::run(args),
        Command::StereoCapture(args) => stereo_capture::run(args),
        Command::Iso9283Run(args) => iso9283_run::run(args),
        Command::HandeyeCapture(args) => handeye_capture::run(args),
        Command::Certificate(args) => certificate::run(args),
        Command::CertificateKey(args) => certificate::run_key(args),
        Command::Correction(args) => correction::run(args),
        Command::VerifyCertificate(args) => certificate::run_verify(args),
        Command::CalibrateCamera { obs, format } => calibrate_camera::run(obs, *format),
        Command::Triangulate { rig, obs, format } => triangulate::run(rig, obs, *format),
    }
}
