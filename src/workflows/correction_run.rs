//! The online correction session (seed 001 §4.4–4.5; `poselab correction`
//! and the PID tuning panel): the spindle is brought to its desired pose in
//! the fixture by the iterative corrector or by the 6-axis PID, measured
//! by the IR stereo system at every step.
//!
//! # Session
//!
//! 1. [`prepare`]: each camera is calibrated from the seed's 5x5x5 grid
//!    (as `stereo_capture` does), and X = `flange_from_spindle` comes from
//!    a hand-eye capture on the same cell (`handeye_capture`, `refined`);
//!    the cell file may add a deliberate error to X.
//! 2. [`run_correction`]: step 0 measures; then per step a move and a
//!    measurement ([`measure`]: frames → targets → triangulation → rigid
//!    fit → relative error). The move is the spindle motion that removes
//!    the error — all of it (iterative) or the PID's output — turned into a
//!    flange command by eq. 15 (`pipeline::correction::flange_command`)
//!    and held to the safety limits. A real driver is asked to confirm the
//!    first move (`confirm_first_move`).
//! 3. Iterative: after a move the session waits `iterative_dwell_s` for
//!    the arm to settle, then measures; it stops when every component is
//!    within the tolerance, or "not converging" (`IterativeCorrector`).
//!    PID: it measures at the first frame after the move is reported done
//!    (the sample time dt is the time between the measurements) and runs
//!    `pid_steps` steps; it stops "not converging" if the error grows to
//!    1.5x its start in tolerance units (gains that run away).
//!
//! A frame pair in which a set is not found is skipped with a warning and
//! the next pair is measured (five in a row stop the run).
//!
//! The auto-tune of the tuning panel ([`autotune`]) runs a step test per
//! axis on the same cell, fits the plant and proposes SIMC gains, with
//! the predicted and simulated responses side by side.

pub mod autotune;
pub mod measure;

use nalgebra::{Isometry3, Vector3, Vector6};
use rand::SeedableRng;
use serde::Serialize;

use crate::devices::{CameraSource, Robot};
use crate::pipeline::correction::pid::PidOutput;
use crate::pipeline::correction::relative_error::RelativeError;
use crate::pipeline::correction::{
    flange_command, pose_from_error_vector, IterativeCorrector, IterativeDecision, Pid6, PidGains,
    SafetyLimits, Tolerance,
};
use crate::pipeline::geometry::calibration::{
    calibrate_camera, CalibrationOptions, CalibrationView,
};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::project::records::{
    CorrectionRunRecord, CorrectionStepRecord, MeasurementRun, RecordKind,
};
use crate::sim::rig::{CellTruth, DrillingCellSpec, VirtualDrillingCell, VirtualRig};
use crate::workflows::handeye_capture::{run_virtual_capture, CaptureSettings};
use crate::workflows::job::{JobContext, JobError};
use crate::workflows::stereo_capture::posed_in_object_frame;
use measure::{error_of, StereoPoseMeter};

/// Consecutive unusable frame pairs before the run stops.
pub const MAX_LOST_PAIRS: usize = 5;

/// Grid localisation noise of the camera calibration (px; `stereo_capture`'s default).
const GRID_SIGMA_PX: f64 = 0.02;

/// Iterative (seed §4.4) or PID (seed §4.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Full correction per move until within the tolerance.
    Iterative,
    /// The 6-axis PID, a fraction per step.
    Pid,
}

impl Mode {
    /// The FORMATS.md name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Iterative => "iterative",
            Mode::Pid => "pid",
        }
    }
}

/// What the session knows before the first move.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The calibrated stereo system and the layouts.
    pub meter: StereoPoseMeter,
    /// X used by the loop (calibrated, plus the cell file's offset).
    pub flange_from_spindle: Isometry3<f64>,
    /// Y from the same capture (predicts where the spindle is at first).
    pub meas_from_base: Isometry3<f64>,
    /// Stations of the hand-eye capture.
    pub handeye_stations: usize,
    /// |X used − true X| (mm, deg), where the truth is known.
    pub x_error: Option<(f64, f64)>,
}

fn failed(what: &str, e: impl std::fmt::Display) -> JobError {
    JobError::Failed(format!("{what}: {e}"))
}

/// The cameras calibrated from the cell's 5x5x5 grid, posed in the
/// measuring frame.
pub fn calibrated_cameras(cell: &VirtualDrillingCell) -> Result<Vec<PosedCamera>, JobError> {
    let system = cell.stereo_system();
    let grid = system
        .observe_grid(GRID_SIGMA_PX)
        .map_err(|e| failed("grid", e))?;
    system
        .truth
        .iter()
        .enumerate()
        .map(|(k, camera)| {
            let view = CalibrationView {
                object_mm: grid.object_mm.clone(),
                image_px: grid.image_px[k].clone(),
            };
            let cal = calibrate_camera(
                camera.model.width,
                camera.model.height,
                &[view],
                &CalibrationOptions::default(),
            )
            .map_err(|e| failed("camera calibration", e))?;
            posed_in_object_frame(&cal).ok_or_else(|| failed("camera calibration", "no view"))
        })
        .collect()
}

/// Calibrates the cameras and X on `cell` (module documentation, step 1).
pub fn prepare(ctx: &JobContext, cell: &VirtualDrillingCell) -> Result<Prepared, JobError> {
    ctx.progress(0.0, "calibrating the cameras from the grid");
    let cameras = calibrated_cameras(cell)?;
    ctx.checkpoint()?;
    ctx.progress(0.05, "hand-eye capture for X");
    let handeye = cell.handeye_cell();
    let captured = run_virtual_capture(
        &JobContext::foreground(),
        handeye,
        &cell.handeye_plan(),
        CaptureSettings {
            resolve_every: usize::MAX,
            pause_ms: 0,
        },
        |_| {},
    )?;
    let solution = captured
        .solution
        .ok_or_else(|| failed("hand-eye", "no solution"))?
        .map_err(|e| failed("hand-eye", e))?;
    let mut x = solution.flange_from_target;
    if let Some(offset) = cell.spec().handeye_offset {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cell.spec().seed ^ 0x0ff5e7);
        x *= crate::sim::rig::random_pose_offset(offset.mm, offset.deg, &mut rng);
    }
    let truth = handeye.flange_from_target();
    let x_error = Some((
        (x.translation.vector - truth.translation.vector).norm(),
        x.rotation.angle_to(&truth.rotation).to_degrees(),
    ));
    Ok(Prepared {
        meter: StereoPoseMeter::new(cameras, &cell.spindle_layout(), &cell.fixture_layout()),
        flange_from_spindle: x,
        meas_from_base: solution.meas_from_base,
        handeye_stations: captured.rows.len(),
        x_error,
    })
}

/// One step of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    /// Moves made before this measurement (0: the first measurement).
    pub step: usize,
    /// Time of the measurement since step 0 (s).
    pub t_s: f64,
    /// The measured error x, y, z (mm), a, b, c (deg).
    pub error: [f64; 6],
    /// Its translation norm (mm).
    pub norm_mm: f64,
    /// Its rotation angle (deg).
    pub norm_deg: f64,
    /// The spindle correction commanded after it (error coordinates), if any.
    pub command: Option<[f64; 6]>,
    /// The safety limits' scale on that command (1 = untouched).
    pub limit_scale: Option<f64>,
    /// The true error at the measurement (virtual cell only).
    pub true_error: Option<[f64; 6]>,
}

/// A finished run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorrectionRun {
    /// Iterative or PID.
    pub mode: Mode,
    /// The cell's seed.
    pub seed: u64,
    /// The stopping rule.
    pub tolerance: Tolerance,
    /// The PID gains (PID mode).
    pub gains: Option<PidGains>,
    /// Every measurement.
    pub steps: Vec<StepRecord>,
    /// Within the tolerance at the end (iterative) / from some step on (PID).
    pub converged: bool,
    /// Iterative: moves until within the tolerance; PID: the first step
    /// from which every later one is within it.
    pub steps_to_tolerance: Option<usize>,
    /// The last measured error.
    pub final_error: [f64; 6],
    /// Why the run stopped early ("not converging: …", a safety stop).
    pub stopped: Option<String>,
    /// Lost frames and limited steps.
    pub warnings: Vec<String>,
    /// |X used − true X| (mm, deg).
    pub x_error: Option<(f64, f64)>,
}

/// Settings of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectionSettings {
    /// Iterative or PID.
    pub mode: Mode,
    /// PID gains (ignored in iterative mode).
    pub gains: PidGains,
}

/// The loop's devices and state between measurements.
struct Session<'a> {
    robot: &'a mut dyn Robot,
    cameras: &'a mut [Box<dyn CameraSource>],
    meter: &'a mut StereoPoseMeter,
    x: Isometry3<f64>,
    desired: Isometry3<f64>,
    spindle: Isometry3<f64>,
    fixture: Isometry3<f64>,
    limits: SafetyLimits,
    speed_mm_s: f64,
    truth: Option<&'a CellTruth>,
    warnings: Vec<String>,
}

/// A measurement at a frame time.
struct Sample {
    t_s: f64,
    error: RelativeError,
    true_error: Option<[f64; 6]>,
}

impl Session<'_> {
    /// Grabs pairs until both sets are measured (lost pairs warned).
    fn measure(&mut self, ctx: &JobContext) -> Result<Sample, JobError> {
        for _ in 0..MAX_LOST_PAIRS {
            ctx.checkpoint()?;
            let mut frames = Vec::with_capacity(2);
            for camera in self.cameras.iter_mut() {
                frames.push(camera.grab().map_err(|e| failed("camera", e))?);
            }
            let t_s = frames[0].timestamp_s;
            let m = self.meter.measure(
                [&frames[0].image, &frames[1].image],
                &self.spindle,
                &self.fixture,
            );
            match m {
                Ok(m) => {
                    self.spindle = m.meas_from_spindle;
                    self.fixture = m.meas_from_fixture;
                    let error = error_of(&m, &self.desired).map_err(|e| failed("error", e))?;
                    let true_error = match self.truth {
                        Some(t) => Some(t.spindle_error().map_err(|e| failed("truth", e))?.into()),
                        None => None,
                    };
                    return Ok(Sample {
                        t_s,
                        error,
                        true_error,
                    });
                }
                Err(why) => self
                    .warnings
                    .push(format!("frame at {t_s:.3} s skipped: {why}")),
            }
        }
        Err(JobError::Failed(format!(
            "{MAX_LOST_PAIRS} frame pairs in a row without both target sets; stopped"
        )))
    }

    /// Waits (discarding camera 0's frames) until `dwell_s` after now.
    fn dwell(&mut self, dwell_s: f64) -> Result<(), JobError> {
        let until = self.robot.clock_s() + dwell_s;
        while self.robot.clock_s() < until {
            self.cameras[0].grab().map_err(|e| failed("camera", e))?;
        }
        Ok(())
    }

    /// Moves the spindle by `spindle_motion` (its current frame) within
    /// the limits; the limits' scale, or the reason the move was refused.
    fn correct(
        &mut self,
        spindle_motion: &Isometry3<f64>,
    ) -> Result<Result<f64, String>, JobError> {
        let command = flange_command(&self.x, spindle_motion).map_err(|e| failed("eq. 15", e))?;
        let limited = match self.limits.limit(&self.robot.flange_pose(), &command) {
            Ok(l) => l,
            Err(stop) => return Ok(Err(format!("safety stop: {stop}"))),
        };
        if limited.scale < 1.0 {
            self.warnings.push(format!(
                "step limited to {:.0} % by the safety limits",
                limited.scale * 100.0
            ));
        }
        if let Err(e) = self.robot.move_relative(&limited.command, self.speed_mm_s) {
            return Ok(Err(format!("robot: {e}")));
        }
        // Where the spindle should now be: the prediction for the next frame.
        self.spindle *= self.x.inverse() * limited.command * self.x;
        Ok(Ok(limited.scale))
    }
}

fn record(step: usize, t0: f64, s: &Sample) -> StepRecord {
    StepRecord {
        step,
        t_s: s.t_s - t0,
        error: s.error.vector.into(),
        norm_mm: s.error.norm_mm(),
        norm_deg: s.error.norm_deg(),
        command: None,
        limit_scale: None,
        true_error: s.true_error,
    }
}

/// Runs the loop on `cell` with `prepared` (module documentation);
/// `on_step` sees every step as it is measured (for a live plot or a
/// project record), `confirm_first_move` is asked before the first move
/// (a real driver asks the operator; `false` stops the run unmoved).
pub fn run_correction(
    ctx: &JobContext,
    cell: &VirtualDrillingCell,
    prepared: &Prepared,
    settings: &CorrectionSettings,
    mut on_step: impl FnMut(&StepRecord),
    mut confirm_first_move: impl FnMut(&Isometry3<f64>) -> bool,
) -> Result<CorrectionRun, JobError> {
    let spec = cell.spec().clone();
    let mut devices = cell.devices().map_err(|e| failed("virtual cell", e))?;
    let start = devices.robot.flange_pose();
    let mut meter = prepared.meter.clone();
    let mut session = Session {
        spindle: prepared.meas_from_base * start * prepared.flange_from_spindle,
        fixture: cell.fixture_design_pose(),
        robot: &mut *devices.robot,
        cameras: &mut devices.cameras,
        meter: &mut meter,
        x: prepared.flange_from_spindle,
        desired: devices.fixture_from_spindle_desired,
        limits: SafetyLimits::around(
            start.translation.vector,
            Vector3::from(spec.workspace_half_extent_mm),
            spec.max_step_mm,
            spec.max_step_deg,
        ),
        speed_mm_s: spec.speed_mm_s,
        truth: Some(&devices.truth),
        warnings: Vec::new(),
    };
    let tolerance = spec.tolerance;
    let first = session.measure(ctx)?;
    let t0 = first.t_s;
    let mut steps = vec![record(0, t0, &first)];
    on_step(&steps[0]);
    let mut stopped = None;
    let mut last = first;
    let total = match settings.mode {
        Mode::Iterative => spec.iterative_max_moves,
        Mode::Pid => spec.pid_steps,
    }
    .max(1);
    match settings.mode {
        Mode::Iterative => {
            let mut corrector =
                IterativeCorrector::new(tolerance).map_err(|e| failed("tolerance", e))?;
            corrector.max_moves = spec.iterative_max_moves;
            loop {
                match corrector
                    .decide(&last.error.vector)
                    .map_err(|e| failed("corrector", e))?
                {
                    IterativeDecision::Converged => break,
                    IterativeDecision::Stop(why) => {
                        stopped = Some(why.to_string());
                        break;
                    }
                    IterativeDecision::Move => {}
                }
                let motion = last.error.measured_from_desired();
                if steps.len() == 1 && !confirm_first_move(&motion) {
                    stopped = Some("the first move was not confirmed".into());
                    break;
                }
                let n = steps.len();
                match session.correct(&motion)? {
                    Ok(scale) => {
                        let s = &mut steps[n - 1];
                        s.command = Some(last.error.vector.into());
                        s.limit_scale = Some(scale);
                    }
                    Err(why) => {
                        stopped = Some(why);
                        break;
                    }
                }
                session.dwell(spec.iterative_dwell_s)?;
                last = session.measure(ctx)?;
                steps.push(record(n, t0, &last));
                on_step(&steps[n]);
                ctx.progress(n as f32 / total as f32, format!("move {n}"));
            }
        }
        Mode::Pid => {
            let mut pid = Pid6::new(settings.gains).map_err(|e| failed("gains", e))?;
            let ratio = |e: &Vector6<f64>| {
                (0..6)
                    .map(|i| e[i].abs() / tolerance.of_axis(i))
                    .fold(0.0, f64::max)
            };
            let first_ratio = ratio(&last.error.vector);
            let mut t_prev = last.t_s;
            for n in 1..=spec.pid_steps {
                let PidOutput { output, .. } = pid
                    .update(&last.error.vector, last.t_s - t_prev)
                    .map_err(|e| failed("PID", e))?;
                t_prev = last.t_s;
                let motion = pose_from_error_vector(&output)
                    .map_err(|e| failed("PID output", e))?
                    .inverse();
                if n == 1 && !confirm_first_move(&motion) {
                    stopped = Some("the first move was not confirmed".into());
                    break;
                }
                match session.correct(&motion)? {
                    Ok(scale) => {
                        let s = &mut steps[n - 1];
                        s.command = Some(output.into());
                        s.limit_scale = Some(scale);
                    }
                    Err(why) => {
                        stopped = Some(why);
                        break;
                    }
                }
                last = session.measure(ctx)?;
                steps.push(record(n, t0, &last));
                on_step(&steps[n]);
                ctx.progress(n as f32 / total as f32, format!("step {n}"));
                let r = ratio(&last.error.vector);
                if r > 1.5 * first_ratio && r > 1.0 {
                    stopped = Some(format!(
                        "not converging: the error grew to {r:.2}x the tolerance from {first_ratio:.2}x; stopped before the next move"
                    ));
                    break;
                }
            }
        }
    }
    let within = |s: &StepRecord| tolerance.holds(&Vector6::from(s.error));
    let steps_to_tolerance = match settings.mode {
        Mode::Iterative => steps.last().filter(|s| within(s)).map(|s| s.step),
        Mode::Pid => {
            let k = steps.iter().rposition(|s| !within(s)).map_or(0, |k| k + 1);
            (k < steps.len() && stopped.is_none()).then_some(k)
        }
    };
    Ok(CorrectionRun {
        mode: settings.mode,
        seed: cell.spec().seed,
        tolerance,
        gains: (settings.mode == Mode::Pid).then_some(settings.gains),
        final_error: steps.last().map_or([0.0; 6], |s| s.error),
        converged: steps_to_tolerance.is_some(),
        steps_to_tolerance,
        steps,
        stopped,
        warnings: session.warnings,
        x_error: prepared.x_error,
    })
}

/// The run as a project record (kind `CorrectionRun`) with id `id`,
/// started at `started` (ISO 8601), `cell_text` the cell file it ran on.
pub fn run_record(run: &CorrectionRun, cell_text: &str, id: &str, started: &str) -> MeasurementRun {
    let mut record = MeasurementRun::new(id, id, started);
    record.kind = RecordKind::CorrectionRun;
    record.description = format!(
        "online pose correction ({}), virtual drilling cell",
        run.mode.name()
    );
    record.correction = Some(CorrectionRunRecord {
        mode: run.mode.name().to_string(),
        cell: cell_text.to_string(),
        seed: run.seed,
        gains: run.gains.map(|g| g.axes.map(|a| [a.kp, a.ki, a.kd])),
        steps: run
            .steps
            .iter()
            .map(|s| CorrectionStepRecord {
                step: s.step,
                t_s: s.t_s,
                error: s.error,
                command: s.command,
            })
            .collect(),
        converged: run.converged,
        steps_to_tolerance: run.steps_to_tolerance,
        stopped: run.stopped.clone(),
    });
    record
}

/// The cell of `spec` with `seed` (the spec's own when `None`).
pub fn virtual_cell(
    spec: &DrillingCellSpec,
    seed: Option<u64>,
) -> Result<VirtualDrillingCell, JobError> {
    let mut spec = spec.clone();
    if let Some(seed) = seed {
        spec.seed = seed;
    }
    VirtualRig::new(spec.seed)
        .drilling_cell(&spec)
        .map_err(|e| failed("virtual cell", e))
}

#[cfg(test)]
mod tests;
