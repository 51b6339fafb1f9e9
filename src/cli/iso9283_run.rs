//! `poselab iso9283-run PROJECT.ron [--meter laser-cross|pose-meter]
//! [--robot R] [--cycles N] [--edge-mm E] [--seed S] [--save]
//! [--format json|csv]` (FORMATS.md): plans and runs an ISO 9283 pose test
//! on the project's virtual rig — the same session as the workbench's
//! Repeatability tab (`workflows::repeatability_run`) — and prints the
//! results. With `--save` the run is stored as a record of PROJECT.ron,
//! saved atomically after every move, and its id printed as `record`.

use std::path::PathBuf;
use std::time::Instant;

use super::{CliError, OutputFormat};
use crate::formats::iso9283_run_report::{self, RunHeader};
use crate::project::{now_iso8601, Project, RigConnection};
use crate::sim::rig::{resolve_robot_model, PoseMeterKind, VirtualRig};
use crate::workflows::job::{JobContext, JobError};
use crate::workflows::project_store::RunStore;
use crate::workflows::repeatability_run::{
    new_run_record, plan_for_robot, results_record, run_iso9283,
};

/// The measuring system of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MeterArg {
    /// The laser-cross fixture: three camera images per move through the
    /// image chain (seconds per move).
    LaserCross,
    /// The virtual pose meter (σ 0.75 µm, 1″ on the truth): fast.
    PoseMeter,
}

/// Arguments of `poselab iso9283-run`.
#[derive(Debug, clap::Args)]
pub struct Iso9283RunArgs {
    /// The project whose rig runs the test.
    pub project: PathBuf,
    /// The measuring system.
    #[arg(long, value_enum, default_value = "laser-cross")]
    pub meter: MeterArg,
    /// The robot model (default: the project's first robot).
    #[arg(long)]
    pub robot: Option<String>,
    /// Cycles per point (ISO 9283: 30).
    #[arg(long, default_value_t = 30)]
    pub cycles: u32,
    /// Cube edge (mm); default: the largest cube in the working range.
    #[arg(long)]
    pub edge_mm: Option<f64>,
    /// Seed of the virtual rig (default: the project's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Store the run as a record of the project, move by move.
    #[arg(long)]
    pub save: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
}

/// Runs the subcommand.
pub fn run(args: &Iso9283RunArgs) -> Result<(), CliError> {
    let project = Project::load(&args.project).map_err(CliError::bad_input)?;
    let RigConnection::Virtual { seed: project_seed } = project.rig.connection;
    let seed = args.seed.unwrap_or(project_seed);
    let model = match (&args.robot, project.rig.robots.first()) {
        (Some(r), _) => r.clone(),
        (None, Some(r)) => r.clone(),
        (None, None) => {
            return Err(CliError::bad_input(format!(
                "{}: the rig has no robot; name one with --robot",
                args.project.display()
            )))
        }
    };
    let model = resolve_robot_model(&model).map_err(CliError::bad_input)?;
    if let Some(edge) = args.edge_mm {
        if !(edge.is_finite() && edge > 0.0) {
            return Err(CliError::bad_input(format!(
                "--edge-mm {edge}: the cube edge must be a positive length"
            )));
        }
    }
    let rig = VirtualRig::new(seed);
    let planning_robot = rig.robot(&model).map_err(CliError::bad_input)?;
    let plan = plan_for_robot(&*planning_robot, args.cycles, args.edge_mm)
        .map_err(|e| CliError::bad_input(format!("cannot plan the test: {e}")))?;
    let meter_kind = match args.meter {
        MeterArg::LaserCross => PoseMeterKind::LaserCross,
        MeterArg::PoseMeter => PoseMeterKind::PoseMeter,
    };
    let start = Instant::now();
    let commanded: Vec<_> = plan.points.iter().map(|p| p.base_from_flange()).collect();
    let mut devices = rig
        .iso9283_devices(&model, meter_kind, &commanded)
        .map_err(CliError::failure)?;
    let meter_name = devices.meter.info().name;
    let mut store = if args.save {
        let mut record = new_run_record(&plan, &model, &meter_name, Some(seed), &now_iso8601());
        record.name = format!("ISO 9283 {model}");
        Some(RunStore::create(&args.project, project, record).map_err(CliError::failure)?)
    } else {
        None
    };
    let ctx = JobContext::foreground();
    let results = run_iso9283(
        &ctx,
        &plan,
        &mut *devices.robot,
        &mut *devices.meter,
        |sample| match store.as_mut() {
            Some(s) => s.append(sample).map_err(|e| e.to_string()),
            None => Ok(()),
        },
    )
    .map_err(|e| match e {
        JobError::Failed(m) => CliError::failure(m),
        other => CliError::failure(other),
    })?;
    if let Some(s) = store.as_mut() {
        s.finish(results_record(&results))
            .map_err(CliError::failure)?;
    }
    for w in ctx.take_warnings() {
        eprintln!("poselab: warning: {w}");
    }
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    let header = RunHeader {
        robot: &model,
        meter: &meter_name,
        seed,
        cycles: plan.cycles,
        cube_edge_mm: plan.cube_edge_mm,
        record: store.as_ref().map(|s| s.run_id()),
        elapsed_ms,
    };
    let text = match args.format {
        OutputFormat::Json => iso9283_run_report::to_json(
            &header,
            &results.repeatability,
            &results.accuracy,
            &results.drift,
        )
        .map_err(CliError::failure)?,
        OutputFormat::Csv => {
            iso9283_run_report::to_csv(&results.repeatability, &results.accuracy, &results.drift)
        }
    };
    println!("{}", text.trim_end());
    Ok(())
}
