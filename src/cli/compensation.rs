//! `poselab compensation fit TABLE.csv --out MODEL.ron [--model M] [--seed S] [--format json|csv]`
//! and `poselab compensation apply MODEL.ron MEAS.csv [--format json|csv]`
//! (FORMATS.md "Reference-instrument calibration tables").
//!
//! `fit` reads the session table ([`crate::formats::calibration_table`]),
//! fits one model per axis ([`crate::pipeline::compensation::fit_axis`]),
//! writes MODEL.ron ([`crate::formats::compensation_model`]) and prints the
//! fit summary ([`crate::formats::compensation_report`]). `apply` reads the
//! model and MEAS.csv and prints every row compensated, in the input's
//! order.
//!
//! Bad input is exit status 2 with the file, line and column: the table's
//! own errors, an axis with too few positions for the model (its first
//! line), a measured value outside the fitted range or an axis the model
//! has no fit for (the line, column `measured` or `axis`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::{CliError, OutputFormat};
use crate::formats::calibration_table::{locate_fit_error, parse_measurements, parse_table};
use crate::formats::compensation_model::{parse_model, write_model, ModelFile, MODEL_FORMAT};
use crate::formats::compensation_report::{
    apply_csv, apply_json, fit_csv, fit_json, CompensatedRow, FittedAxis,
};
use crate::formats::FormatError;
use crate::pipeline::compensation::{apply_axis, fit_axis, CompensationError, ModelKind};

fn parse_model_kind(name: &str) -> Result<ModelKind, String> {
    ModelKind::parse(name).ok_or_else(|| {
        let names: Vec<&str> = ModelKind::ALL.iter().map(|m| m.name()).collect();
        format!("unknown model '{name}' (one of: {})", names.join(", "))
    })
}

/// Arguments of `poselab compensation`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompensationArgs {
    /// fit or apply.
    #[command(subcommand)]
    pub command: CompensationCommand,
}

/// The two halves of `poselab compensation`.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum CompensationCommand {
    /// Fit one model per axis of a calibration table and write MODEL.ron.
    Fit {
        /// The calibration table (axis,run,step,direction,reference,measured).
        table: PathBuf,
        /// Where to write the model.
        #[arg(long)]
        out: PathBuf,
        /// csf-ppso-esn, csf-ppso, csf, smoothing-spline or polynomial
        /// (default: the held-out ablation's winner).
        #[arg(long, value_parser = parse_model_kind)]
        model: Option<ModelKind>,
        /// Seed of the swarm and the reservoir.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output format.
        #[arg(long, value_enum, default_value = "json")]
        format: OutputFormat,
    },
    /// Compensate the readings of MEAS.csv (axis,run,step,measured).
    Apply {
        /// The model written by `fit`.
        model: PathBuf,
        /// The readings.
        meas: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value = "json")]
        format: OutputFormat,
    },
}

/// What `fit` produces: the model file's text and the printed summary.
pub fn fit_output(
    text: &str,
    file: &str,
    kind: ModelKind,
    seed: u64,
    format: OutputFormat,
) -> Result<(String, String), CliError> {
    let axes = parse_table(text, file).map_err(CliError::bad_input)?;
    let start = Instant::now();
    let mut models = Vec::with_capacity(axes.len());
    for a in &axes {
        let m = fit_axis(&a.table, kind, seed)
            .map_err(|e| CliError::bad_input(locate_fit_error(&e, a, file)))?;
        models.push(m);
    }
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    let fitted: Vec<FittedAxis<'_>> = models
        .iter()
        .zip(&axes)
        .map(|(m, a)| FittedAxis {
            model: m,
            downweighted_lines: m.summary.downweighted.iter().map(|&r| a.lines[r]).collect(),
        })
        .collect();
    let printed = match format {
        OutputFormat::Json => fit_json(kind, &fitted, elapsed_ms).map_err(CliError::failure)?,
        OutputFormat::Csv => fit_csv(&fitted),
    };
    let file = ModelFile {
        format: MODEL_FORMAT,
        model: kind,
        seed,
        axes: models,
    };
    let ron = write_model(&file).map_err(CliError::failure)?;
    Ok((ron, printed))
}

/// What `apply` prints, from the texts of MODEL.ron and MEAS.csv.
pub fn apply_output(
    model_text: &str,
    model_file: &str,
    meas_text: &str,
    meas_file: &str,
    format: OutputFormat,
) -> Result<String, CliError> {
    let model = parse_model(model_text, model_file).map_err(CliError::bad_input)?;
    let axes = parse_measurements(meas_text, meas_file).map_err(CliError::bad_input)?;
    let total: usize = axes.iter().map(|a| a.samples.len()).sum();
    let mut rows: Vec<Option<CompensatedRow>> = vec![None; total];
    for a in &axes {
        let Some(m) = model.axis(a.axis) else {
            return Err(CliError::bad_input(FormatError::at(
                meas_file,
                a.lines.first().copied(),
                Some("axis"),
                format!("the model {model_file} has no fit for axis {}", a.axis),
            )));
        };
        let compensated = apply_axis(m, &a.samples).map_err(|e| {
            let (line, column) = match &e {
                CompensationError::OutOfRange { row, .. }
                | CompensationError::BadValue { row, .. } => {
                    (a.lines.get(*row).copied(), "measured")
                }
                _ => (a.lines.first().copied(), "axis"),
            };
            CliError::bad_input(FormatError::at(
                meas_file,
                line,
                Some(column),
                e.to_string(),
            ))
        })?;
        for (k, c) in compensated.into_iter().enumerate() {
            let s = a.samples[k];
            rows[a.file_rows[k]] = Some(CompensatedRow {
                axis: a.axis,
                run: s.run,
                step: s.step,
                measured: s.measured,
                compensated: c,
            });
        }
    }
    let rows: Vec<CompensatedRow> = rows.into_iter().flatten().collect();
    match format {
        OutputFormat::Json => apply_json(&rows).map_err(CliError::failure),
        OutputFormat::Csv => Ok(apply_csv(&rows)),
    }
}

fn print(out: &str) {
    if out.ends_with('\n') {
        print!("{out}");
    } else {
        println!("{out}");
    }
}

fn read(path: &Path, what: &str) -> Result<String, CliError> {
    let name = path.display().to_string();
    super::read_text_or(path, |e| format!("cannot read the {what}: {e}: {name}"))
}

/// Runs the subcommand.
pub fn run(args: &CompensationArgs) -> Result<(), CliError> {
    match &args.command {
        CompensationCommand::Fit {
            table,
            out,
            model,
            seed,
            format,
        } => {
            let text = read(table, "table")?;
            let kind = model.unwrap_or_else(ModelKind::default_model);
            let (ron, printed) =
                fit_output(&text, &table.display().to_string(), kind, *seed, *format)?;
            std::fs::write(out, ron).map_err(|e| {
                CliError::failure(format!("cannot write the model ({e}): {}", out.display()))
            })?;
            print(&printed);
            Ok(())
        }
        CompensationCommand::Apply {
            model,
            meas,
            format,
        } => {
            let model_text = read(model, "model")?;
            let meas_text = read(meas, "measurements")?;
            let out = apply_output(
                &model_text,
                &model.display().to_string(),
                &meas_text,
                &meas.display().to_string(),
                *format,
            )?;
            print(&out);
            Ok(())
        }
    }
}
