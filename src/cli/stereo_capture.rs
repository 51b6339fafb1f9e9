//! `poselab stereo-capture [--method M] [--seed S] [--grid-sigma-px P]
//! [--format json|csv]` (README "stereo-capture"): the Stereo panel's
//! capture on the virtual IR stereo system — the same session,
//! `workflows::stereo_capture::run_capture` — printed as
//! `formats::stereo_capture_report`. The defaults are the panel's
//! (point-line, seed 1, 0.02 px). A grid noise that is not a non-negative
//! number exits 2.

use std::time::Instant;

use clap::Args;

use super::{CliError, OutputFormat};
use crate::formats::stereo_capture_report::{self, CaptureHeader, CorrectedRow, TargetRow};
use crate::pipeline::targets::Method;
use crate::workflows::job::{JobContext, JobError};
use crate::workflows::stereo_capture::{run_capture, StereoCapture, StereoSettings};

fn parse_method(s: &str) -> Result<Method, String> {
    s.parse::<Method>().map_err(|e| e.to_string())
}

/// Arguments of `poselab stereo-capture`.
#[derive(Debug, Clone, Args)]
pub struct StereoCaptureArgs {
    /// Target localisation method (a `targets` method).
    #[arg(long, value_name = "M", default_value = "point-line", value_parser = parse_method)]
    pub method: Method,
    /// Seed of the virtual rig, the tracker and the sensor noise.
    #[arg(long, value_name = "S", default_value_t = StereoSettings::default().seed)]
    pub seed: u64,
    /// Localisation noise of the calibration grid's observations (px).
    #[arg(long, value_name = "P", default_value_t = StereoSettings::default().grid_sigma_px)]
    pub grid_sigma_px: f64,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
}

impl StereoCaptureArgs {
    /// The workflow's settings these arguments select.
    pub fn settings(&self) -> Result<StereoSettings, CliError> {
        if !(self.grid_sigma_px.is_finite() && self.grid_sigma_px >= 0.0) {
            return Err(CliError::bad_input(format!(
                "--grid-sigma-px {}: the grid noise must be a non-negative number of pixels",
                self.grid_sigma_px
            )));
        }
        Ok(StereoSettings {
            method: self.method,
            seed: self.seed,
            grid_sigma_px: self.grid_sigma_px,
        })
    }
}

/// The report's rows: the capture's points, lengths in mm.
fn rows(capture: &StereoCapture) -> Vec<TargetRow<'_>> {
    let mm = |um: f64| um / 1000.0;
    capture
        .points
        .iter()
        .map(|p| TargetRow {
            id: p.id,
            detections: p.detections,
            triangulated: &p.triangulated,
            sigma_mm: p.sigma_um.map(mm),
            error_mm: p.error_um.map(mm),
            corrected: p.corrected.as_ref().map(|c| CorrectedRow {
                triangulated: &c.triangulated,
                correction_px: c.correction_px,
                shift_mm: mm(c.shift_um),
                error_mm: mm(c.error_um),
            }),
        })
        .collect()
}

/// The subcommand's output text.
pub fn stereo_capture_output(args: &StereoCaptureArgs) -> Result<String, CliError> {
    let settings = args.settings()?;
    let start = Instant::now();
    let ctx = JobContext::foreground();
    let capture = run_capture(settings, &ctx).map_err(|e| match e {
        JobError::Failed(m) => CliError::failure(m),
        other => CliError::failure(other),
    })?;
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    for w in ctx.take_warnings() {
        eprintln!("poselab: warning: {w}");
    }
    let rows = rows(&capture);
    Ok(match args.format {
        OutputFormat::Json => {
            let header = CaptureHeader {
                method: settings.method.name(),
                seed: settings.seed,
                grid_sigma_px: settings.grid_sigma_px,
                layout_targets: capture.layout_len,
                located: capture.reports.iter().map(|r| r.targets.len()).collect(),
                correction_error: capture.correction_error.as_deref(),
                elapsed_ms,
            };
            stereo_capture_report::to_json(&header, &capture.calibrations, &rows)
                .map_err(CliError::failure)?
        }
        OutputFormat::Csv => stereo_capture_report::to_csv(&rows),
    })
}

/// Runs the subcommand.
pub fn run(args: &StereoCaptureArgs) -> Result<(), CliError> {
    let text = stereo_capture_output(args)?;
    println!("{}", text.trim_end());
    Ok(())
}
