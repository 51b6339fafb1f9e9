//! The hand-eye capture session (seed 001 §4.1, §4.3): station by station,
//! the robot moves to the planned flange pose through `devices::Robot`, the
//! measuring system reads the target frame's pose, and the station — the
//! flange pose the controller reports and the measured target pose — is
//! streamed to the caller with a re-solve of `refined` (nonlinear least
//! squares over X and Y) every few stations, so the residuals of every
//! station can be watched as they come. A station the robot cannot reach
//! or the measuring system cannot see is reported as skipped, with the
//! reason, and never turned into a station.
//!
//! The stations may also come from a station table (FORMATS.md `handeye`
//! CSV, read by `formats`): then the same loop streams them.

use nalgebra::Isometry3;

use crate::devices::{InstrumentError, Reading, ReferenceInstrument, Robot};
use crate::pipeline::handeye::convergence::{convergence_study, ConvergencePoint};
use crate::pipeline::handeye::{
    calibrate, calibrate_all, HandEyeOptions, HandEyeSolution, Method, MethodResults, Station,
};
use crate::sim::rig::{HandEyePlan, VirtualHandEyeCell};
use crate::workflows::job::{JobContext, JobError};

/// A planned station: its row and the flange command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedMove {
    /// The station's row (1-based plan index).
    pub row: u64,
    /// The commanded flange pose `base_from_flange`.
    pub base_from_flange: Isometry3<f64>,
}

/// One captured station with its residual under the latest solution.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureRow {
    /// The station.
    pub station: Station,
    /// Targets the stereo system used (`None` for a tracker or a CSV).
    pub visible_targets: Option<usize>,
    /// Translation residual (mm) under the latest solution.
    pub distance_mm: Option<f64>,
    /// Rotation residual (deg) under the latest solution.
    pub angle_deg: Option<f64>,
    /// Flagged as an outlier.
    pub outlier: bool,
}

impl CaptureRow {
    fn new(station: Station, visible_targets: Option<usize>) -> Self {
        Self {
            station,
            visible_targets,
            distance_mm: None,
            angle_deg: None,
            outlier: false,
        }
    }
}

/// A planned station that gave no measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct SkippedStation {
    /// The planned station's row.
    pub row: u64,
    /// Why (unreachable, too few targets seen, …).
    pub reason: String,
}

/// One station of the capture: measured or skipped.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Measured.
    Captured(CaptureRow),
    /// Skipped, with the reason.
    Skipped(SkippedStation),
}

/// What the session streams after each station.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureUpdate {
    /// The station's outcome.
    pub outcome: Outcome,
    /// Stations in the whole capture.
    pub total: usize,
    /// The re-solve after this station, if one was due.
    pub solution: Option<Result<HandEyeSolution, String>>,
}

/// The whole capture.
#[derive(Debug, Clone, PartialEq)]
pub struct Captured {
    /// Measured stations, in capture order.
    pub rows: Vec<CaptureRow>,
    /// Skipped stations.
    pub skipped: Vec<SkippedStation>,
    /// `refined` on all measured stations.
    pub solution: Option<Result<HandEyeSolution, String>>,
}

/// Where the stations come from.
pub enum StationSource<'a> {
    /// A robot and a measuring system, moved through `planned`.
    Devices {
        /// The robot.
        robot: &'a mut dyn Robot,
        /// The measuring system (pose readings of the target frame).
        meter: &'a mut dyn ReferenceInstrument,
        /// The stations to visit.
        planned: &'a [PlannedMove],
        /// Path speed of the moves (mm/s).
        speed_mm_s: f64,
    },
    /// Stations read from a station table.
    Table(Vec<Station>),
}

/// How the session runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureSettings {
    /// Re-solve after this many new stations (at least 1).
    pub resolve_every: usize,
    /// Wall-clock pause per station so that a capture can be watched (ms).
    pub pause_ms: u64,
}

/// Moves to one planned station and measures it.
fn visit(
    robot: &mut dyn Robot,
    meter: &mut dyn ReferenceInstrument,
    planned: &PlannedMove,
    speed_mm_s: f64,
) -> Outcome {
    let skipped = |reason: String| {
        Outcome::Skipped(SkippedStation {
            row: planned.row,
            reason,
        })
    };
    if let Err(e) = robot.move_absolute(&planned.base_from_flange, speed_mm_s) {
        return skipped(format!("unreachable: {e}"));
    }
    let reported = robot.flange_pose();
    match meter.read() {
        Ok(Reading::Pose {
            meas_from_probe,
            targets_used,
            ..
        }) => Outcome::Captured(CaptureRow::new(
            Station {
                row: planned.row,
                base_from_flange: reported,
                meas_from_target: meas_from_probe,
            },
            targets_used,
        )),
        Ok(_) => skipped(format!("{} does not measure poses", meter.info().name)),
        // The instrument's own words for why it saw nothing.
        Err(InstrumentError::NoReading { message, .. }) => skipped(message),
        Err(e) => skipped(e.to_string()),
    }
}

/// Runs the capture: station by station, each handed to `on_update` with
/// a re-solve every `settings.resolve_every` measured stations (from the
/// third on); the result is solved on all stations.
pub fn run_capture(
    ctx: &JobContext,
    source: StationSource<'_>,
    settings: CaptureSettings,
    mut on_update: impl FnMut(CaptureUpdate),
) -> Result<Captured, JobError> {
    ctx.progress(0.0, "preparing");
    let every = settings.resolve_every.max(1);
    let options = HandEyeOptions::default();
    let solve = |rows: &[CaptureRow]| {
        let stations: Vec<Station> = rows.iter().map(|r| r.station).collect();
        calibrate(&stations, Method::Refined, &options).map_err(|e| e.to_string())
    };
    let (total, mut next): (usize, Box<dyn FnMut(usize) -> Option<Outcome> + '_>) = match source {
        StationSource::Devices {
            robot,
            meter,
            planned,
            speed_mm_s,
        } => (
            planned.len(),
            Box::new(move |i| planned.get(i).map(|p| visit(robot, meter, p, speed_mm_s))),
        ),
        StationSource::Table(stations) => (
            stations.len(),
            Box::new(move |i| {
                stations
                    .get(i)
                    .map(|s| Outcome::Captured(CaptureRow::new(*s, None)))
            }),
        ),
    };
    let mut rows: Vec<CaptureRow> = Vec::with_capacity(total);
    let mut skipped = Vec::new();
    let mut last: Option<Result<HandEyeSolution, String>> = None;
    let mut solved_on = 0;
    for i in 0..total {
        ctx.checkpoint()?;
        ctx.progress(
            i as f32 / total.max(1) as f32,
            format!("station {}/{total}: robot moving, measuring", i + 1),
        );
        if settings.pause_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(settings.pause_ms));
        }
        let Some(outcome) = next(i) else {
            break;
        };
        let solution = match &outcome {
            Outcome::Captured(row) => {
                rows.push(row.clone());
                let n = rows.len();
                (n >= 3 && n.is_multiple_of(every)).then(|| solve(&rows))
            }
            Outcome::Skipped(s) => {
                skipped.push(s.clone());
                None
            }
        };
        if solution.is_some() {
            solved_on = rows.len();
            last.clone_from(&solution);
        }
        on_update(CaptureUpdate {
            outcome,
            total,
            solution,
        });
    }
    if solved_on != rows.len() || last.is_none() {
        ctx.progress(1.0, "solving on all stations");
        last = Some(solve(&rows));
    }
    ctx.progress(1.0, "done");
    Ok(Captured {
        rows,
        skipped,
        solution: last,
    })
}

/// The capture on the virtual hand-eye cell: the cell's planned stations
/// visited by its robot and measured by its measuring system, through the
/// device traits ([`run_capture`]). The wizard and `poselab
/// handeye-capture` both run this.
pub fn run_virtual_capture(
    ctx: &JobContext,
    cell: &VirtualHandEyeCell,
    plan: &HandEyePlan,
    settings: CaptureSettings,
    on_update: impl FnMut(CaptureUpdate),
) -> Result<Captured, JobError> {
    let failed = |e: crate::sim::rig::RigError| JobError::Failed(e.to_string());
    let planned: Vec<PlannedMove> = cell
        .plan(plan)
        .map_err(failed)?
        .iter()
        .map(|p| PlannedMove {
            row: p.row,
            base_from_flange: p.base_from_flange,
        })
        .collect();
    let mut devices = cell.devices().map_err(failed)?;
    let source = StationSource::Devices {
        robot: &mut *devices.robot,
        meter: &mut *devices.meter,
        planned: &planned,
        speed_mm_s: cell.speed_mm_s(),
    };
    run_capture(ctx, source, settings, on_update)
}

/// Every method on the captured stations and the seed's e_m against the
/// number of stations (Fig. 13).
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Every method's solution or error.
    pub methods: MethodResults,
    /// e_m against station count for every method (the first 5, 10, …
    /// stations).
    pub convergence: Vec<ConvergencePoint>,
}

/// The wizard's method comparison: every solver on all stations, then the
/// convergence study on the first 5, 10, … stations.
pub fn compare_methods(ctx: &JobContext, stations: &[Station]) -> Result<Comparison, JobError> {
    let options = HandEyeOptions::default();
    ctx.progress(0.05, "all methods on all stations");
    let methods = calibrate_all(stations, &options)
        .map_err(|e| JobError::Failed(format!("the station set cannot be solved: {e}")))?;
    let counts: Vec<usize> = (1..)
        .map(|k| 5 * k)
        .take_while(|&k| k <= stations.len())
        .collect();
    let mut convergence = Vec::with_capacity(counts.len());
    for (i, &k) in counts.iter().enumerate() {
        ctx.checkpoint()?;
        ctx.progress(
            0.1 + 0.9 * i as f32 / counts.len() as f32,
            format!("convergence study: first {k} stations"),
        );
        convergence.extend(convergence_study(stations, &[k], &options));
    }
    Ok(Comparison {
        methods,
        convergence,
    })
}

/// How far an estimated pose is from the truth: |Δt| (mm) and the angle
/// of the rotation between them (deg). The wizard's virtual-rig check of
/// X and Y.
pub fn pose_error(estimate: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    (
        (estimate.translation.vector - truth.translation.vector).norm(),
        estimate.rotation.angle_to(&truth.rotation).to_degrees(),
    )
}

#[cfg(test)]
mod tests;
