//! The ISO 9283 pose test as a session: plan it for a robot, run it move by
//! move through `devices::Robot` and a pose-measuring instrument, stream
//! every sample to the caller's store as it arrives, and evaluate it.
//!
//! # Procedure (ISO 9283:1998 §7.2; seed 000, "End-Effector Pose
//! Repeatability Test")
//!
//! The plan ([`plan_for_robot`]): the largest cube of the seed's layout in
//! the robot's working range (ISO 9283 §6.2), its five points P1–P5, the
//! rated load and speed of the robot's data sheet, `cycles` visits of each
//! point. For each planned move (P1 → P5, n cycles, [`TestPlan::moves`]):
//! command the point's flange pose at the plan's speed, wait for arrival
//! and settling (the robot's `move_absolute` returns then), read the
//! attained pose from the measuring instrument, and hand the sample (with
//! the controller's clock) to the observer *before* the next move, so that
//! the caller can append it to the project file and a crash loses at most
//! the move in progress. Cancel is checked before every move; a cancelled
//! run keeps the samples already delivered.
//!
//! The executor knows neither which measuring system it reads (the
//! laser-cross fixture through its image chain, a laser tracker) nor the
//! threading: progress, cancel and sample storage go through a
//! [`RunObserver`] — [`JobObserver`] adapts a background job's
//! [`JobContext`].
//!
//! Samples are [`PoseSample`]s (the project's record): point number
//! (1 = P1), cycle, position (mm), ZYX angles a, b, c (deg) and the time
//! of the reading (s). [`evaluate_run`] turns them into the ISO statistics
//! against the plan's commanded poses.

use nalgebra::{Isometry3, Vector3};
use thiserror::Error;

use crate::devices::{InstrumentError, Reading, ReferenceInstrument, Robot, RobotError};
use crate::pipeline::geometry::pose::euler_deg_from_rotation;
use crate::pipeline::iso9283::{
    plan_test, point_accuracy, point_drift, repeatability, CubeSize, Iso9283Error, PlanError,
    PointAccuracy, PointDrift, ReachCheck, RepeatabilityReport, TestPlan, TestPlanRequest,
};
use crate::project::{
    CommandedPose, Iso9283Conditions, Iso9283PointResult, Iso9283Results, MeasurementRun,
    PoseSample, RecordKind,
};
use crate::workflows::job::{JobContext, JobError};

/// Upper bound of the cube edge when the largest cube is asked for (mm):
/// the seed's fixture travel and ISO 9283's "most used part" of the space.
pub const MAX_CUBE_EDGE_MM: f64 = 800.0;

/// Cycles of the drift windows of [`evaluate_run`] in a session.
pub const DRIFT_WINDOW_CYCLES: usize = 10;

/// The robot's reachability, as the cube fitting asks for it.
struct RobotReach<'a>(&'a dyn Robot);

impl ReachCheck for RobotReach<'_> {
    fn reachable(&self, base_from_flange: &Isometry3<f64>) -> bool {
        self.0.reachable(base_from_flange)
    }
}

/// Plans the ISO 9283 test on `robot` from its data sheet: the seed's
/// layout, `cycles` per point, a cube of `edge_mm` or (`None`) the largest
/// one up to [`MAX_CUBE_EDGE_MM`] in the working range.
pub fn plan_for_robot(
    robot: &dyn Robot,
    cycles: u32,
    edge_mm: Option<f64>,
) -> Result<TestPlan, PlanError> {
    let sheet = robot.data_sheet();
    let mut request = TestPlanRequest::seed_layout(
        sheet.working_centre_mm,
        sheet.test_orientation_abc_deg,
        sheet.max_speed_mm_s,
        sheet.rated_payload_kg,
        MAX_CUBE_EDGE_MM,
    );
    request.cycles = cycles;
    if let Some(edge) = edge_mm {
        request.size = CubeSize::EdgeMm(edge);
    }
    plan_test(&request, &RobotReach(robot))
}

/// Why a run stopped.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RunError {
    /// The observer asked to cancel; `completed` samples were delivered.
    #[error("cancelled after {completed} of {total} moves")]
    Cancelled {
        /// Samples delivered before the cancel.
        completed: usize,
        /// Moves planned.
        total: usize,
    },
    /// The robot refused or failed a move.
    #[error("move {move_number} (P{point}, cycle {cycle}): {source}")]
    Robot {
        /// 1-based move number.
        move_number: usize,
        /// Point number (1 = P1).
        point: u32,
        /// Cycle.
        cycle: u32,
        /// The robot's error.
        source: RobotError,
    },
    /// The measuring system failed.
    #[error("measurement of move {move_number}: {source}")]
    Measure {
        /// 1-based move number.
        move_number: usize,
        /// What failed.
        source: InstrumentError,
    },
    /// The measuring instrument does not report poses.
    #[error("{instrument} does not measure poses; an ISO 9283 pose test needs one that does")]
    NotAPoseInstrument {
        /// The instrument.
        instrument: String,
    },
    /// The observer could not store a sample (e.g. saving the project).
    #[error("storing sample {move_number}: {message}")]
    Store {
        /// 1-based move number.
        move_number: usize,
        /// What failed.
        message: String,
    },
    /// The plan refers to a point it does not have.
    #[error("the plan is inconsistent: {0}")]
    BadPlan(String),
}

/// What the executor reports to and asks of its caller.
pub trait RunObserver {
    /// A sample was measured; store it (an error stops the run).
    fn sample(&mut self, sample: &PoseSample) -> Result<(), String>;
    /// `done` of `total` moves are complete.
    fn progress(&mut self, done: usize, total: usize);
    /// Whether the caller wants the run to stop.
    fn cancelled(&self) -> bool;
}

/// The sample record of a pose measured at `t_s`.
pub fn sample_from_pose(
    point: u32,
    cycle: u32,
    meas_from_flange: &Isometry3<f64>,
    t_s: f64,
) -> PoseSample {
    let t = meas_from_flange.translation.vector;
    let (a_deg, b_deg, c_deg) = euler_deg_from_rotation(&meas_from_flange.rotation);
    PoseSample {
        point,
        cycle,
        x_mm: t.x,
        y_mm: t.y,
        z_mm: t.z,
        a_deg,
        b_deg,
        c_deg,
        t_s,
    }
}

/// Executes `plan` on `robot`, reading every attained pose from `meter`;
/// returns all samples in measurement order.
pub fn execute_run(
    plan: &TestPlan,
    robot: &mut dyn Robot,
    meter: &mut dyn ReferenceInstrument,
    observer: &mut dyn RunObserver,
) -> Result<Vec<PoseSample>, RunError> {
    let total = plan.moves.len();
    let commanded: Vec<Isometry3<f64>> = plan.points.iter().map(|p| p.base_from_flange()).collect();
    let mut samples = Vec::with_capacity(total);
    observer.progress(0, total);
    for (i, m) in plan.moves.iter().enumerate() {
        if observer.cancelled() {
            return Err(RunError::Cancelled {
                completed: i,
                total,
            });
        }
        let move_number = i + 1;
        let target = commanded.get(m.point_index).ok_or_else(|| {
            RunError::BadPlan(format!(
                "move {move_number} names point index {}",
                m.point_index
            ))
        })?;
        let point = m.point_index as u32 + 1;
        robot
            .move_absolute(target, plan.speed_mm_s)
            .map_err(|source| RunError::Robot {
                move_number,
                point,
                cycle: m.cycle,
                source,
            })?;
        let reading = meter.read().map_err(|source| RunError::Measure {
            move_number,
            source,
        })?;
        let Reading::Pose {
            meas_from_probe, ..
        } = reading
        else {
            return Err(RunError::NotAPoseInstrument {
                instrument: meter.info().name,
            });
        };
        let sample = sample_from_pose(point, m.cycle, &meas_from_probe, robot.clock_s());
        observer
            .sample(&sample)
            .map_err(|message| RunError::Store {
                move_number,
                message,
            })?;
        samples.push(sample);
        observer.progress(move_number, total);
    }
    Ok(samples)
}

/// A [`RunObserver`] for a background job: progress and cancel through the
/// job's context, samples to `store`.
pub struct JobObserver<'a, F: FnMut(&PoseSample) -> Result<(), String>> {
    /// The job's context.
    pub ctx: &'a JobContext,
    /// Where samples go (the app appends them to the project and saves).
    pub store: F,
}

impl<F: FnMut(&PoseSample) -> Result<(), String>> RunObserver for JobObserver<'_, F> {
    fn sample(&mut self, sample: &PoseSample) -> Result<(), String> {
        (self.store)(sample)
    }

    fn progress(&mut self, done: usize, total: usize) {
        let fraction = if total == 0 {
            1.0
        } else {
            done as f32 / total as f32
        };
        self.ctx
            .progress(fraction, format!("move {done} of {total}"));
    }

    fn cancelled(&self) -> bool {
        self.ctx.is_cancelled()
    }
}

/// The whole session inside a background job: [`execute_run`] with every
/// sample handed to `store` as it arrives, then [`evaluate_run`] with
/// drift windows of [`DRIFT_WINDOW_CYCLES`]. A cancel becomes
/// [`JobError::Cancelled`] (the samples stored so far stay stored), any
/// other stop [`JobError::Failed`].
pub fn run_iso9283(
    ctx: &JobContext,
    plan: &TestPlan,
    robot: &mut dyn Robot,
    meter: &mut dyn ReferenceInstrument,
    store: impl FnMut(&PoseSample) -> Result<(), String>,
) -> Result<RunResults, JobError> {
    let mut observer = JobObserver { ctx, store };
    let samples = execute_run(plan, robot, meter, &mut observer).map_err(|e| match e {
        RunError::Cancelled { .. } => JobError::Cancelled,
        other => JobError::Failed(other.to_string()),
    })?;
    ctx.progress(1.0, "evaluating");
    evaluate_run(plan, &samples, DRIFT_WINDOW_CYCLES).map_err(|e| JobError::Failed(e.to_string()))
}

/// Groups samples by point (the project record's own grouping).
pub use crate::project::records::samples_by_point;

/// The ISO 9283 results of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResults {
    /// RP, RPa, RPb, RPc per point.
    pub repeatability: RepeatabilityReport,
    /// AP, APa, APb, APc per point against the plan's commands (valid when
    /// the measuring frame is the robot base frame).
    pub accuracy: Vec<PointAccuracy>,
    /// Drift per point over windows of `drift_window_cycles`.
    pub drift: Vec<PointDrift>,
}

/// Evaluates a run's samples against its plan.
pub fn evaluate_run(
    plan: &TestPlan,
    samples: &[PoseSample],
    drift_window_cycles: usize,
) -> Result<RunResults, Iso9283Error> {
    evaluate_against(samples, drift_window_cycles, |label| {
        plan.points
            .iter()
            .find(|q| q.label == label)
            .map(|q| (q.position_mm, q.abc_deg))
    })
}

/// The results of a stored run, recomputed from its samples and the
/// commanded poses its record keeps (with the session's drift windows), so
/// that a run reopened next week shows what it showed when it ended. A
/// record without commanded poses (an imported table) gets repeatability
/// only, as [`imported_run`] gives it.
pub fn stored_run_results(run: &MeasurementRun) -> Result<RunResults, Iso9283Error> {
    if run.commanded.is_empty() {
        return Ok(RunResults {
            repeatability: repeatability(&samples_by_point(&run.samples))?,
            accuracy: Vec::new(),
            drift: Vec::new(),
        });
    }
    evaluate_against(&run.samples, DRIFT_WINDOW_CYCLES, |label| {
        run.commanded.iter().find(|c| c.label == label).map(|c| {
            (
                Vector3::new(c.x_mm, c.y_mm, c.z_mm),
                Vector3::new(c.a_deg, c.b_deg, c.c_deg),
            )
        })
    })
}

/// ISO 9283 statistics of `samples`, with accuracy and drift against the
/// commanded position (mm) and orientation (deg) that `commanded` gives
/// for each point label.
fn evaluate_against(
    samples: &[PoseSample],
    drift_window_cycles: usize,
    commanded: impl Fn(&str) -> Option<(Vector3<f64>, Vector3<f64>)>,
) -> Result<RunResults, Iso9283Error> {
    let points = samples_by_point(samples);
    let report = repeatability(&points)?;
    let mut accuracy = Vec::with_capacity(points.len());
    let mut drift = Vec::with_capacity(points.len());
    for (p, r) in points.iter().zip(&report.points) {
        let (position_mm, abc_deg) = commanded(&p.point).ok_or_else(|| {
            Iso9283Error::BadParameter(format!("{} is not a point of the plan", p.point))
        })?;
        accuracy.push(point_accuracy(r, &position_mm, &abc_deg)?);
        drift.push(point_drift(
            &p.point,
            &p.samples,
            drift_window_cycles,
            Some((&position_mm, &abc_deg)),
        )?);
    }
    Ok(RunResults {
        repeatability: report,
        accuracy,
        drift,
    })
}

/// A new, empty run record for `plan` (its id and name are the caller's to
/// set): the test conditions and commanded poses beside the samples to
/// come, so that the record alone documents the test.
pub fn new_run_record(
    plan: &TestPlan,
    robot_model: &str,
    measuring_system: &str,
    virtual_rig_seed: Option<u64>,
    started: &str,
) -> MeasurementRun {
    MeasurementRun {
        id: String::new(),
        name: String::new(),
        kind: RecordKind::Iso9283PoseTest,
        description: format!("ISO 9283 pose test, {robot_model}, {measuring_system}"),
        started: started.to_string(),
        conditions: Some(Iso9283Conditions {
            robot: robot_model.to_string(),
            measuring_system: measuring_system.to_string(),
            cycles: plan.cycles,
            cube_edge_mm: plan.cube_edge_mm,
            speed_mm_s: plan.speed_mm_s,
            load_kg: plan.load_kg,
            virtual_rig_seed,
            // The virtual robot stands on a rigid, ideal base: the only
            // mounting it has. A real rig's mounting is the operator's to
            // enter; the session cannot know it.
            mounting: virtual_rig_seed
                .map(|_| "virtual rig: robot on a rigid base, measuring frame fixed".to_string()),
            // The session moves to P1 at once: no warm-up cycles.
            warm_up: Some("none (the first measured move is the first move)".to_string()),
        }),
        commanded: plan
            .points
            .iter()
            .map(|p| CommandedPose {
                label: p.label.clone(),
                x_mm: p.position_mm.x,
                y_mm: p.position_mm.y,
                z_mm: p.position_mm.z,
                a_deg: p.abc_deg.x,
                b_deg: p.abc_deg.y,
                c_deg: p.abc_deg.z,
            })
            .collect(),
        samples: Vec::new(),
        results: None,
        correction: None,
    }
}

/// A measurement table imported from another measuring system as a run
/// record, with its repeatability. Such a table has no commanded poses, so
/// no accuracy (AP) and no drift against a command are evaluated.
pub fn imported_run(
    samples: Vec<PoseSample>,
    file: &str,
    started: &str,
) -> Result<(MeasurementRun, RunResults), Iso9283Error> {
    let report = repeatability(&samples_by_point(&samples))?;
    let results = RunResults {
        repeatability: report,
        accuracy: Vec::new(),
        drift: Vec::new(),
    };
    let mut record = MeasurementRun::new("", "", started);
    record.description = format!("ISO 9283 pose test, imported from {file}");
    record.samples = samples;
    record.results = Some(results_record(&results));
    Ok((record, results))
}

/// The results of a run as its record keeps them.
pub fn results_record(results: &RunResults) -> Iso9283Results {
    let report = &results.repeatability;
    Iso9283Results {
        points: report
            .points
            .iter()
            .map(|p| Iso9283PointResult {
                point: p.point.clone(),
                n: p.n,
                rp_mm: p.rp_mm,
                rpa_deg: p.rp_abc_deg.x,
                rpb_deg: p.rp_abc_deg.y,
                rpc_deg: p.rp_abc_deg.z,
                ap_mm: results
                    .accuracy
                    .iter()
                    .find(|a| a.point == p.point)
                    .map(|a| a.ap_mm),
            })
            .collect(),
        rp_max_mm: report.rp_max_mm,
    }
}

#[cfg(test)]
mod tests;
