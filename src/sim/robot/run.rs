//! Executes an ISO 9283 test plan on a [`Robot`] and evaluates it.
//!
//! # Procedure (ISO 9283:1998 §7.2; seed 000, "End-Effector Pose
//! Repeatability Test")
//!
//! For each planned move (P1 → P5, n cycles, [`TestPlan::moves`]): command
//! the point's flange pose at the plan's speed, wait for arrival and
//! settling (the robot's `move_absolute` returns then), measure the
//! attained pose, and hand the sample to the observer *before* the next
//! move, so that the caller can append it to the project file and a crash
//! loses at most the move in progress. Cancel is checked before every
//! move; a cancelled run keeps the samples already delivered.
//!
//! The executor knows neither the measuring system nor the threading: the
//! measurement is a closure over the robot (the virtual rig measures
//! [`super::virtual_robot::VirtualRobot::actual_flange_pose`] through
//! [`crate::sim::pose_meter::VirtualPoseMeter`]; the laser-cross chain will
//! measure camera frames), and progress, cancel and sample storage go
//! through a [`RunObserver`] — [`JobObserver`] adapts a background job's
//! [`JobContext`].
//!
//! Samples are [`PoseSample`]s (the project's record): point number
//! (1 = P1), cycle, position (mm) and ZYX angles a, b, c (deg).
//! [`evaluate_run`] turns them into the ISO statistics against the plan's
//! commanded poses.

use nalgebra::{Isometry3, Vector3};
use thiserror::Error;

use super::{Robot, RobotError};
use crate::jobs::{JobContext, JobError};
use crate::pipeline::geometry::pose::euler_deg_from_rotation;
use crate::pipeline::iso9283::{
    point_accuracy, point_drift, repeatability, Attained, Iso9283Error, PointAccuracy, PointDrift,
    PointSamples, RepeatabilityReport, TestPlan,
};
use crate::project::PoseSample;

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
    #[error("measurement of move {move_number}: {message}")]
    Measure {
        /// 1-based move number.
        move_number: usize,
        /// What failed.
        message: String,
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

/// The sample record of a measured pose.
pub fn sample_from_pose(point: u32, cycle: u32, meas_from_flange: &Isometry3<f64>) -> PoseSample {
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
    }
}

/// Executes `plan` on `robot`, measuring every attained pose with
/// `measure`; returns all samples in measurement order.
pub fn execute_run<R: Robot + ?Sized>(
    plan: &TestPlan,
    robot: &mut R,
    measure: &mut dyn FnMut(&R) -> Result<Isometry3<f64>, String>,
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
        let pose = measure(robot).map_err(|message| RunError::Measure {
            move_number,
            message,
        })?;
        let sample = sample_from_pose(point, m.cycle, &pose);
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

/// [`execute_run`] inside a background job: a cancel becomes
/// [`JobError::Cancelled`], any other stop [`JobError::Failed`].
pub fn execute_run_in_job<R: Robot + ?Sized>(
    ctx: &JobContext,
    plan: &TestPlan,
    robot: &mut R,
    measure: &mut dyn FnMut(&R) -> Result<Isometry3<f64>, String>,
    store: impl FnMut(&PoseSample) -> Result<(), String>,
) -> Result<Vec<PoseSample>, JobError> {
    let mut observer = JobObserver { ctx, store };
    execute_run(plan, robot, measure, &mut observer).map_err(|e| match e {
        RunError::Cancelled { .. } => JobError::Cancelled,
        other => JobError::Failed(other.to_string()),
    })
}

/// Groups samples by point ("P1".."Pk", in point order) for the statistics.
pub fn samples_by_point(samples: &[PoseSample]) -> Vec<PointSamples> {
    let mut numbers: Vec<u32> = samples.iter().map(|s| s.point).collect();
    numbers.sort_unstable();
    numbers.dedup();
    numbers
        .into_iter()
        .map(|n| PointSamples {
            point: format!("P{n}"),
            samples: samples
                .iter()
                .filter(|s| s.point == n)
                .map(|s| Attained {
                    cycle: s.cycle,
                    position_mm: Vector3::new(s.x_mm, s.y_mm, s.z_mm),
                    abc_deg: Vector3::new(s.a_deg, s.b_deg, s.c_deg),
                })
                .collect(),
        })
        .collect()
}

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
    let points = samples_by_point(samples);
    let report = repeatability(&points)?;
    let mut accuracy = Vec::with_capacity(points.len());
    let mut drift = Vec::with_capacity(points.len());
    for (p, r) in points.iter().zip(&report.points) {
        let planned = plan
            .points
            .iter()
            .find(|q| q.label == p.point)
            .ok_or_else(|| {
                Iso9283Error::BadParameter(format!("{} is not a point of the plan", p.point))
            })?;
        accuracy.push(point_accuracy(r, &planned.position_mm, &planned.abc_deg)?);
        drift.push(point_drift(
            &p.point,
            &p.samples,
            drift_window_cycles,
            Some((&planned.position_mm, &planned.abc_deg)),
        )?);
    }
    Ok(RunResults {
        repeatability: report,
        accuracy,
        drift,
    })
}

#[cfg(test)]
mod tests;
