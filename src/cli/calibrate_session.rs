//! `poselab calibrate-session PROJECT.ron [--axes x,y,z,a,b,c] [--runs N]
//! [--seed S] [--model M] [--table OUT.csv] [--ablation] [--save]`
//! (README "calibrate-session"): the guided calibration session of each
//! axis on the project's virtual bench
//! ([`crate::workflows::calibration_session`]) — the seed's plan (±35 mm in
//! 5 mm steps, ±5° in 0.5° steps, forward and backward), then a held-out
//! session (positions between the steps, one run in random order); the
//! model fitted to the first and checked on the second.
//!
//! Prints one JSON document: per axis the rows, the frames averaged per
//! stop, the raw and compensated maxima (calibration and held-out) and,
//! with `--ablation`, every model's held-out max and RMS. `--table` writes
//! the calibration table (FORMATS.md CSV, every axis); `--save` stores the
//! calibration record in PROJECT.ron (atomically), its id printed as
//! `record`, the reference instruments named by the serials of the
//! project's certificate list.

use std::path::PathBuf;

use serde::Serialize;

use super::{CliError, OutputFormat};
use crate::formats::calibration_table::write_table;
use crate::pipeline::compensation::ablation::ablation;
use crate::pipeline::compensation::{max_abs, rms, Axis, ModelKind};
use crate::project::{now_iso8601, Project, RigConnection};
use crate::sim::rig::VirtualRig;
use crate::workflows::calibration_session::{
    compensation_record, fit_and_check, run_virtual_session, SessionPlan, StopOrder,
};
use crate::workflows::job::JobContext;

fn parse_axes(text: &str) -> Result<Vec<Axis>, String> {
    text.split(',')
        .map(|t| {
            Axis::parse(t.trim()).ok_or_else(|| format!("'{t}' is not an axis (x, y, z, a, b, c)"))
        })
        .collect()
}

fn parse_model_kind(name: &str) -> Result<ModelKind, String> {
    ModelKind::parse(name).ok_or_else(|| format!("unknown model '{name}'"))
}

/// Arguments of `poselab calibrate-session`.
#[derive(Debug, Clone, clap::Args)]
pub struct CalibrateSessionArgs {
    /// The project (its rig seed and reference instruments).
    pub project: PathBuf,
    /// Axes to calibrate, comma-separated.
    #[arg(long, value_parser = parse_axes, default_value = "x,y,z,a,b,c")]
    pub axes: Vec<Axis>,
    /// Calibration runs per axis.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Seed of the virtual bench (default: the project's rig seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The model (default: the ablation's winner).
    #[arg(long, value_parser = parse_model_kind)]
    pub model: Option<ModelKind>,
    /// Write the calibration table here.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Also fit every model and report its held-out errors.
    #[arg(long)]
    pub ablation: bool,
    /// Store the calibration record in the project.
    #[arg(long)]
    pub save: bool,
    /// Output format (json only).
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
}

#[derive(Serialize)]
struct AblationJson {
    model: &'static str,
    held_out_max_abs: f64,
    held_out_rms: f64,
}

#[derive(Serialize)]
struct AxisJson {
    axis: &'static str,
    unit: &'static str,
    rows: usize,
    frames_per_stop: f64,
    raw_max_abs: f64,
    fit_max_abs: f64,
    cv_rms: f64,
    held_out_raw_max_abs: f64,
    held_out_max_abs: f64,
    held_out_rms: f64,
    ablation: Option<Vec<AblationJson>>,
}

#[derive(Serialize)]
struct SessionJson {
    format: u32,
    model: &'static str,
    seed: u64,
    axes: Vec<AxisJson>,
    record: Option<String>,
}

/// Runs the subcommand.
pub fn run(args: &CalibrateSessionArgs) -> Result<(), CliError> {
    if args.format != OutputFormat::Json {
        return Err(CliError::bad_input("calibrate-session prints json only"));
    }
    if args.runs < 2 {
        return Err(CliError::bad_input(format!(
            "--runs {}: at least 2 runs are needed",
            args.runs
        )));
    }
    let mut project = Project::load(&args.project).map_err(CliError::bad_input)?;
    let RigConnection::Virtual { seed: project_seed } = project.rig.connection;
    let seed = args.seed.unwrap_or(project_seed);
    let kind = args.model.unwrap_or_else(ModelKind::default_model);
    let rig = VirtualRig::new(seed);
    let ctx = JobContext::foreground();
    let failed = |e: crate::workflows::job::JobError| CliError::failure(e.to_string());
    let mut fitted = Vec::new();
    let mut tables = Vec::new();
    let mut axes = Vec::new();
    for (k, &axis) in args.axes.iter().enumerate() {
        let mut plan = SessionPlan::seed(axis);
        plan.runs = vec![StopOrder::Sweep; args.runs];
        let bench_seed = seed.wrapping_mul(31).wrapping_add(k as u64);
        let calibration = run_virtual_session(&ctx, &rig, &plan, bench_seed).map_err(failed)?;
        let held = run_virtual_session(&ctx, &rig, &plan.held_out(bench_seed), bench_seed + 1000)
            .map_err(failed)?;
        let f = fit_and_check(&calibration, &held, &plan, kind, seed).map_err(CliError::failure)?;
        let lines = if args.ablation {
            Some(
                ablation(&calibration.table, &held.table, seed)
                    .map_err(CliError::failure)?
                    .into_iter()
                    .map(|l| AblationJson {
                        model: l.name(),
                        held_out_max_abs: l.max_abs,
                        held_out_rms: l.rms,
                    })
                    .collect(),
            )
        } else {
            None
        };
        let held_raw: Vec<f64> = held.table.samples.iter().map(|s| s.error()).collect();
        axes.push(AxisJson {
            axis: axis.name(),
            unit: axis.unit(),
            rows: calibration.table.samples.len(),
            frames_per_stop: calibration.mean_frames(),
            raw_max_abs: f.model.summary.raw_max_abs,
            fit_max_abs: f.model.summary.fit_max_abs,
            cv_rms: f.model.summary.cv_rms,
            held_out_raw_max_abs: max_abs(&held_raw),
            held_out_max_abs: max_abs(&f.held_out_errors),
            held_out_rms: rms(&f.held_out_errors),
            ablation: lines,
        });
        tables.push(calibration.table);
        fitted.push(f);
    }
    if let Some(path) = &args.table {
        std::fs::write(path, write_table(&tables)).map_err(|e| {
            CliError::failure(format!("cannot write the table ({e}): {}", path.display()))
        })?;
    }
    let record = if args.save {
        let serials = project
            .certificate
            .reference_instruments
            .iter()
            .filter(|r| !r.serial.is_empty())
            .map(|r| r.serial.clone())
            .collect();
        let record = compensation_record(&project, &fitted, serials, &now_iso8601());
        let id = record.id.clone();
        project.calibrations.push(record);
        project.save(&args.project).map_err(CliError::failure)?;
        Some(id)
    } else {
        None
    };
    let doc = SessionJson {
        format: 1,
        model: kind.name(),
        seed,
        axes,
        record,
    };
    println!(
        "{}",
        serde_json::to_string(&doc).map_err(CliError::failure)?
    );
    Ok(())
}
