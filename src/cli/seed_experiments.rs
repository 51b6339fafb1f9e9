//! `poselab seed-experiments [--pairs N] [--poses N] [--seed S]
//! [--methods m1,m2,..] [--format text|json]`: seed 001 §3.2–3.4 on the
//! virtual stereo rig (`workflows::seed_experiments`), printed as the seed's
//! tables. The defaults are the seed's counts (100 pairs, 100 poses) and
//! every target method. Options the experiments refuse (fewer than 2
//! pairs, no pose) exit 2 with the reason; an unknown method is refused by
//! the argument parser (exit 2).

use std::fmt::Write as _;

use clap::Args;
use serde::Serialize;

use super::CliError;
use crate::pipeline::targets::Method;
use crate::workflows::seed_experiments::calibration::CalibrationReport;
use crate::workflows::seed_experiments::distance::{DistanceReport, ErrorStats};
use crate::workflows::seed_experiments::six_d::SixDReport;
use crate::workflows::seed_experiments::{
    no_progress, run_seed_experiments, SeedExperimentError, SeedExperimentOptions,
    SeedExperimentReport,
};

/// Output format of the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReportFormat {
    /// The seed's tables as text.
    Text,
    /// One JSON document (`"format": 1`).
    Json,
}

fn parse_method(s: &str) -> Result<Method, String> {
    s.parse::<Method>().map_err(|_| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        format!("unknown target method {s:?}; one of {}", names.join(", "))
    })
}

/// Arguments of `poselab seed-experiments`.
#[derive(Debug, Clone, Args)]
pub struct SeedExperimentsArgs {
    /// §3.3 point pairs 100 mm apart (the seed: 100; at least 2).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub pairs: usize,
    /// §3.4 poses after the reference pose (the seed: 100; at least 1).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub poses: usize,
    /// Base seed of the simulation (0 gives the integration tests' streams).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Target methods, comma-separated (default: all six).
    #[arg(long, value_name = "M1,M2,..", value_delimiter = ',', value_parser = parse_method)]
    pub methods: Option<Vec<Method>>,
    /// Output format.
    #[arg(long, value_enum, default_value = "text")]
    pub format: ReportFormat,
}

impl SeedExperimentsArgs {
    /// The library options these arguments select.
    pub fn options(&self) -> SeedExperimentOptions {
        SeedExperimentOptions {
            pairs: self.pairs,
            poses: self.poses,
            seed: self.seed,
            methods: self.methods.clone().unwrap_or_else(|| Method::ALL.to_vec()),
            ..SeedExperimentOptions::default()
        }
    }
}

#[derive(Serialize)]
struct Output<'a> {
    format: u32,
    seed: u64,
    #[serde(flatten)]
    report: &'a SeedExperimentReport,
}

/// The report for `args` as text or JSON. Refused options are bad input.
pub fn seed_experiments_output(args: &SeedExperimentsArgs) -> Result<String, CliError> {
    let report = run_seed_experiments(&args.options(), &mut no_progress).map_err(|e| match e {
        SeedExperimentError::BadOption { .. } => CliError::bad_input(e),
        _ => CliError::failure(e),
    })?;
    match args.format {
        ReportFormat::Json => serde_json::to_string(&Output {
            format: 1,
            seed: args.seed,
            report: &report,
        })
        .map_err(CliError::failure),
        ReportFormat::Text => Ok(format!(
            "{}\n{}\n{}",
            calibration_text(&report.calibration),
            distance_text(&report.distance),
            six_d_text(&report.six_d)
        )),
    }
}

/// Runs the subcommand.
pub fn run(args: &SeedExperimentsArgs) -> Result<(), CliError> {
    let out = seed_experiments_output(args)?;
    println!("{}", out.trim_end());
    Ok(())
}

/// The §3.2 summary: per camera the RMS, the refinement iterations and
/// every parameter (truth, single pass, refined ± 1σ).
pub fn calibration_text(report: &CalibrationReport) -> String {
    let mut s = String::from(
        "§3.2 calibration from rendered images of the 5x5x5 grid (point-line, iterative refinement)\n",
    );
    for (k, cam) in report.cameras.iter().enumerate() {
        let _ = writeln!(
            s,
            "  camera {k}: rms {:.4} px (single pass {:.4} px), {} refinement iterations, condition {:.2e}",
            cam.rms_px, cam.single_pass_rms_px, cam.refinement_iterations, cam.condition_number
        );
        let _ = writeln!(s, "    param       truth  single pass      refined ± 1σ");
        for p in &cam.parameters {
            let _ = writeln!(
                s,
                "    {:>5} {:>11.6} {:>12.6} {:>12.6} ± {:.2e}{}",
                p.name,
                p.truth,
                p.single_pass,
                p.refined,
                p.std,
                if p.poorly_observed {
                    "  poorly observed"
                } else {
                    ""
                }
            );
        }
    }
    let _ = writeln!(
        s,
        "  3D error over the volume (RMS, mean removed): single pass {:.4} mm, refined {:.4} mm",
        report.volume_rms_single_pass_mm, report.volume_rms_refined_mm
    );
    s
}

fn stats_cell(stats: &Option<ErrorStats>) -> String {
    match stats {
        Some(e) => format!("{:.4}/{:.4}", e.mean_abs_mm, e.std_mm),
        None => "-".to_string(),
    }
}

/// The §3.3 tables (against the tracker, against the truth): mean |e| /
/// std e (mm) per method and target count.
pub fn distance_text(report: &DistanceReport) -> String {
    let mut s = format!(
        "§3.3 distance accuracy, {} pairs 100 mm apart: mean |e| / std e (mm)\n",
        report.pairs
    );
    let header: String = report.rows.first().map_or(String::new(), |r| {
        r.cells
            .iter()
            .map(|c| {
                format!(
                    "{:<15}",
                    format!(
                        "{} target{}",
                        c.targets,
                        if c.targets == 1 { "" } else { "s" }
                    )
                )
            })
            .collect()
    });
    for (title, tracker) in [
        ("against the tracker's distance (the seed's measure)", true),
        ("against the true distance (the vision system alone)", false),
    ] {
        let _ = writeln!(s, " {title}:");
        let _ = writeln!(s, "  {:<24}{}", "method", header.trim_end());
        for row in &report.rows {
            let cells: String = row
                .cells
                .iter()
                .map(|c| {
                    format!(
                        "{:<15}",
                        stats_cell(if tracker { &c.tracker } else { &c.truth })
                    )
                })
                .collect();
            let missed: usize = row.cells.iter().map(|c| c.missed).sum();
            let _ = writeln!(
                s,
                "  {:<24}{}{}",
                row.label(),
                cells.trim_end(),
                if missed > 0 {
                    format!("  ({missed} missed)")
                } else {
                    String::new()
                }
            );
        }
    }
    s
}

fn rms_cell(rms: &Option<[f64; 6]>) -> String {
    match rms {
        Some(v) => format!(
            "{:.4} {:.4} {:.4} | {:.4} {:.4} {:.4}",
            v[0], v[1], v[2], v[3], v[4], v[5]
        ),
        None => format!("{:^41}", "-"),
    }
}

/// The §3.4 table: RMS x, y, z (mm) and Rx, Ry, Rz (deg) per target count
/// and method, against the tracker and against the truth.
pub fn six_d_text(report: &SixDReport) -> String {
    let mut s = format!(
        "§3.4 6D accuracy, RMS over {} poses: x y z (mm) | Rx Ry Rz (deg)\n",
        report.poses
    );
    let _ = writeln!(
        s,
        "  targets method           {:<41}  ||  against the truth",
        "against the tracker"
    );
    for block in &report.blocks {
        for r in &block.methods {
            let _ = writeln!(
                s,
                "  {:>7} {:<16} {}  ||  {}{}",
                block.targets,
                r.method.name(),
                rms_cell(&r.tracker),
                rms_cell(&r.truth),
                if r.missed > 0 {
                    format!("  ({} poses missed)", r.missed)
                } else {
                    String::new()
                }
            );
        }
    }
    s
}
