//! `poselab correction CELL.ron --mode iterative|pid [--gains GAINS.csv]
//! [--seed S] [--format json|csv]` (FORMATS.md "Online pose correction"):
//! the correction loop on the virtual drilling cell of CELL.ron
//! (`workflows::correction_run`), every step printed. Without `--gains`
//! the PID runs the seed's Table II. A run that stops "not converging" or
//! at a safety limit is still printed (`converged` false, `stopped` says
//! why) and exits 1.

use std::path::PathBuf;

use super::{CliError, OutputFormat};
use crate::formats::correction_report::{correction_csv, correction_json};
use crate::formats::drilling_cell::parse_cell;
use crate::formats::gains_csv::parse_gains;
use crate::pipeline::correction::PidGains;
use crate::workflows::correction_run::{
    prepare, run_correction, virtual_cell, CorrectionSettings, Mode,
};
use crate::workflows::job::JobContext;

/// The loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Full correction per move until within the tolerance (seed §4.4).
    Iterative,
    /// The 6-axis PID (seed §4.5).
    Pid,
}

/// Arguments of `poselab correction`.
#[derive(Debug, clap::Args)]
pub struct CorrectionArgs {
    /// The drilling cell file (RON).
    pub cell: PathBuf,
    /// Iterative or PID.
    #[arg(long, value_enum)]
    pub mode: ModeArg,
    /// PID gains per axis (CSV `axis,kp,ki,kd`); Table II when omitted.
    #[arg(long)]
    pub gains: Option<PathBuf>,
    /// Seed of the virtual cell (the cell file's when omitted).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
}

/// Runs the subcommand.
pub fn run(args: &CorrectionArgs) -> Result<(), CliError> {
    let name = args.cell.display().to_string();
    let text = super::read_text_or(&args.cell, |e| format!("cannot read {name}: {e}"))?;
    let spec = parse_cell(&text, &name).map_err(CliError::bad_input)?;
    let gains = match &args.gains {
        Some(path) => {
            let file = path.display().to_string();
            let text = super::read_text_or(path, |e| format!("cannot read {file}: {e}"))?;
            parse_gains(&text, &file).map_err(CliError::bad_input)?
        }
        None => PidGains::table_ii(),
    };
    let mode = match args.mode {
        ModeArg::Iterative => Mode::Iterative,
        ModeArg::Pid => Mode::Pid,
    };
    let cell = virtual_cell(&spec, args.seed).map_err(CliError::bad_input)?;
    let ctx = JobContext::foreground();
    let prepared = prepare(&ctx, &cell).map_err(CliError::failure)?;
    // The virtual cell needs no operator to confirm the first move.
    let run = run_correction(
        &ctx,
        &cell,
        &prepared,
        &CorrectionSettings { mode, gains },
        |_| {},
        |_| true,
    )
    .map_err(CliError::failure)?;
    match args.format {
        OutputFormat::Json => println!("{}", correction_json(&run)),
        OutputFormat::Csv => print!("{}", correction_csv(&run)),
    }
    match &run.stopped {
        Some(why) => Err(CliError::failure(why)),
        None => Ok(()),
    }
}
