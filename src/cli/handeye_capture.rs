//! `poselab handeye-capture [--robot R] [--tool spindle|plate]
//! [--instrument stereo|tracker] [--stations N] [--spread-deg D]
//! [--seed S] [--out STATIONS.csv] [--format json]`: the hand-eye wizard's
//! capture (steps 2–3) on the virtual cell — the same session,
//! `workflows::handeye_capture` — and its `refined` solution. `--out`
//! writes the captured stations as a FORMATS.md station table, which
//! `poselab handeye` reads back.
//!
//! Output (one JSON line): `format` 1, `robot`, `tool`, `instrument`,
//! `seed`, `planned`, `captured`, `skipped` (`[{row, reason}]`), `x` and
//! `y` (FORMATS.md poses, `refined` on all captured stations), `residual`
//! `{e_m, rms_mm, rms_deg}`, `stations_file` (the `--out` path or null).

use std::path::PathBuf;

use serde::Serialize;

use super::{CliError, OutputFormat};
use crate::formats::station_csv::write_stations;
use crate::pipeline::geometry::pose::PoseRecord;
use crate::sim::rig::{
    resolve_robot_model, HandEyeInstrument, HandEyePlan, HandEyeTool, VirtualRig,
};
use crate::workflows::handeye_capture::{run_virtual_capture, CaptureSettings};
use crate::workflows::job::JobContext;

/// The tool on the flange.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ToolArg {
    /// Spindle with retro-reflective targets 180 mm down.
    Spindle,
    /// A short target plate 60 mm from the flange.
    Plate,
}

/// The measuring system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum InstrumentArg {
    /// The virtual IR stereo system.
    Stereo,
    /// A virtual laser tracker with a 6-DoF probe.
    Tracker,
}

/// Arguments of `poselab handeye-capture` (defaults: the wizard's).
#[derive(Debug, clap::Args)]
pub struct HandeyeCaptureArgs {
    /// The robot model.
    #[arg(long, default_value = "ABB IRB 2600")]
    pub robot: String,
    /// The tool.
    #[arg(long, value_enum, default_value = "spindle")]
    pub tool: ToolArg,
    /// The measuring system.
    #[arg(long, value_enum, default_value = "stereo")]
    pub instrument: InstrumentArg,
    /// Stations to plan.
    #[arg(long, default_value_t = 40)]
    pub stations: usize,
    /// Orientation spread (± deg per Euler angle).
    #[arg(long, default_value_t = 15.0)]
    pub spread_deg: f64,
    /// Seed of the virtual rig and the plan.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the captured stations here (FORMATS.md station table).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output format (json only).
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
}

#[derive(Serialize)]
struct Skip {
    row: u64,
    reason: String,
}

#[derive(Serialize)]
struct Residual {
    e_m: f64,
    rms_mm: f64,
    rms_deg: f64,
}

#[derive(Serialize)]
struct Output<'a> {
    format: u32,
    robot: &'a str,
    tool: &'a str,
    instrument: &'a str,
    seed: u64,
    planned: usize,
    captured: usize,
    skipped: Vec<Skip>,
    x: PoseRecord,
    y: PoseRecord,
    residual: Residual,
    stations_file: Option<String>,
}

/// Runs the subcommand.
pub fn run(args: &HandeyeCaptureArgs) -> Result<(), CliError> {
    if args.format != OutputFormat::Json {
        return Err(CliError::bad_input(
            "handeye-capture prints JSON only (--format json)",
        ));
    }
    if args.stations < 3 {
        return Err(CliError::bad_input(format!(
            "--stations {}: at least 3 are needed",
            args.stations
        )));
    }
    if !(args.spread_deg.is_finite() && (0.0..=90.0).contains(&args.spread_deg)) {
        return Err(CliError::bad_input(format!(
            "--spread-deg {}: must be in [0, 90]",
            args.spread_deg
        )));
    }
    let tool = match args.tool {
        ToolArg::Spindle => HandEyeTool::SpindleTarget,
        ToolArg::Plate => HandEyeTool::TargetPlate,
    };
    let instrument = match args.instrument {
        InstrumentArg::Stereo => HandEyeInstrument::VirtualStereo,
        InstrumentArg::Tracker => HandEyeInstrument::VirtualTracker,
    };
    let robot = resolve_robot_model(&args.robot).map_err(CliError::bad_input)?;
    let cell = VirtualRig::new(args.seed)
        .handeye_cell(&robot, tool, instrument)
        .map_err(CliError::bad_input)?;
    let plan = HandEyePlan {
        count: args.stations,
        orientation_spread_deg: args.spread_deg,
        volume_half_extent_mm: instrument.volume_half_extent_mm(),
        seed: args.seed,
    };
    let captured = run_virtual_capture(
        &JobContext::foreground(),
        &cell,
        &plan,
        // The wizard's default; the final solve uses every station anyway.
        CaptureSettings {
            resolve_every: 4,
            pause_ms: 0,
        },
        |_| {},
    )
    .map_err(CliError::failure)?;
    let solution = captured
        .solution
        .clone()
        .unwrap_or_else(|| Err("no station was captured".into()))
        .map_err(|e| CliError::bad_input(format!("the captured stations cannot be solved: {e}")))?;
    let stations_file = match &args.out {
        Some(path) => {
            let stations: Vec<_> = captured.rows.iter().map(|r| r.station).collect();
            std::fs::write(path, write_stations(&stations))
                .map_err(|e| CliError::failure(format!("cannot write {}: {e}", path.display())))?;
            Some(path.display().to_string())
        }
        None => None,
    };
    for w in &solution.warnings {
        eprintln!("poselab: warning: {w}");
    }
    let out = Output {
        format: 1,
        robot: &robot,
        tool: tool.name(),
        instrument: instrument.name(),
        seed: args.seed,
        // Every planned station is either captured or skipped.
        planned: captured.rows.len() + captured.skipped.len(),
        captured: captured.rows.len(),
        skipped: captured
            .skipped
            .iter()
            .map(|s| Skip {
                row: s.row,
                reason: s.reason.clone(),
            })
            .collect(),
        x: PoseRecord::from_isometry(&solution.flange_from_target),
        y: PoseRecord::from_isometry(&solution.meas_from_base),
        residual: Residual {
            e_m: solution.residual.e_m,
            rms_mm: solution.residual.rms_mm,
            rms_deg: solution.residual.rms_deg,
        },
        stations_file,
    };
    println!(
        "{}",
        serde_json::to_string(&out).map_err(CliError::failure)?
    );
    Ok(())
}
