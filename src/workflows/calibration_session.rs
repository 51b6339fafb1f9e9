//! A guided calibration session (seed 000, "System Calibration"; issue 16):
//! a stage moves the laser-cross fixture through a plan of stops, and at
//! each stop the reference instrument (laser interferometer, theodolite)
//! and the fixture read the same attained position; the rows fill the
//! calibration table of FORMATS.md, which the compensation pipeline fits.
//!
//! # Plan
//!
//! Axis and kind (displacement with the interferometer, angle with the
//! theodolite), range and step around the home (the seed's 0–70 mm as
//! −35…+35 mm, ±5°), runs, forward and backward sweeps; the stage's travel
//! must leave one step beyond each end, so that a run's first stop can be
//! approached from below (FORMATS.md: it counts as forward). A run starts by
//! approaching the home from below and zeroing both instruments there
//! (FORMATS.md: readings relative to the run's zero). Backward sweeps start
//! one step below the top, so every stop's direction of travel also
//! follows from the order of the steps (as MEAS.csv requires). A held-out
//! plan ([`SessionPlan::held_out`]) puts its stops halfway between the
//! calibration steps and adds a run in random order.
//!
//! # Each stop
//!
//! Frames of the laser-cross fixture are averaged until the standard error
//! of their mean, s/√N with s their sample deviation, is at most the
//! target (0.2 µm, 0.1″), with at least 5 frames and at most 400; the
//! reference is read as many times. The stop records N. An interferometer's
//! raw reading (optical path) is corrected with the environment its
//! weather station reads at the stop: Edlén refractive index and thermal
//! expansion to 20 °C (`pipeline::compensation::air_refraction`).
//!
//! Progress and cancel go through [`JobContext`] (checked at every stop).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::job::{JobContext, JobError};
use crate::devices::{Reading, ReferenceInstrument, Stage};
use crate::pipeline::compensation::air_refraction::{corrected_displacement_mm, Environment};
use crate::pipeline::compensation::{
    apply_axis, fit_axis, max_abs, rms, Axis, AxisModel, AxisTable, CalibrationSample,
    CompensationError, Direction, MeasuredSample, ModelKind,
};
use crate::project::{
    CalibrationRecord, CalibrationResult, CompensationLine, CompensationResult, Project, RecordKind,
};

/// Fewest frames averaged at a stop.
pub const MIN_FRAMES: usize = 5;
/// Most frames averaged at a stop.
pub const MAX_FRAMES: usize = 400;

/// The order of the stops of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopOrder {
    /// Forward sweep (and backward, if asked).
    Sweep,
    /// The stops in a random order (seeded).
    Random(u64),
}

/// What a session does.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionPlan {
    /// The axis (x, y, z: displacement; a, b, c: angle).
    pub axis: Axis,
    /// The range is [−half_range, +half_range] around the home (mm or deg).
    pub half_range: f64,
    /// Step between stops.
    pub step: f64,
    /// Offset of the stops from the grid k·step (half a step for held-out
    /// positions).
    pub offset: f64,
    /// Runs, each with its order.
    pub runs: Vec<StopOrder>,
    /// A backward sweep after each forward one.
    pub backward: bool,
    /// Target standard error of a stop's mean (mm or deg).
    pub target_sigma: f64,
}

impl SessionPlan {
    /// The seed's session of an axis: ±35 mm in 5 mm steps (15 stops) or
    /// ±5° in 0.5° steps (21 stops), five runs forward and backward, stops
    /// averaged to 0.2 µm / 0.1″.
    pub fn seed(axis: Axis) -> Self {
        let (half_range, step, target_sigma) = if axis.is_angle() {
            (5.0, 0.5, 0.1 / 3600.0)
        } else {
            (35.0, 5.0, 0.2e-3)
        };
        Self {
            axis,
            half_range,
            step,
            offset: 0.0,
            runs: vec![StopOrder::Sweep; 5],
            backward: true,
            target_sigma,
        }
    }

    /// The held-out runs of a plan: two sweeps at positions halfway between
    /// its steps, and one run in random order over both sets of positions.
    pub fn held_out(&self, seed: u64) -> Self {
        Self {
            offset: 0.5 * self.step,
            runs: vec![StopOrder::Sweep, StopOrder::Sweep, StopOrder::Random(seed)],
            ..self.clone()
        }
    }

    fn grid(&self, offset: f64) -> Vec<f64> {
        let mut out = Vec::new();
        let mut k = 0;
        loop {
            let p = -self.half_range + offset + k as f64 * self.step;
            if p > self.half_range + 1e-9 {
                break;
            }
            out.push(p);
            k += 1;
        }
        out
    }

    /// The stops of every run (relative to the home), in time order.
    pub fn stops(&self) -> Vec<Vec<f64>> {
        let positions = self.grid(self.offset);
        self.runs
            .iter()
            .map(|order| match order {
                StopOrder::Sweep => {
                    let mut v = positions.clone();
                    if self.backward && positions.len() > 1 {
                        v.extend(positions[..positions.len() - 1].iter().rev());
                    }
                    v
                }
                StopOrder::Random(seed) => {
                    let mut v = positions.clone();
                    if self.offset != 0.0 {
                        v.extend(
                            self.grid(0.0)
                                .into_iter()
                                .filter(|p| p.abs() < self.half_range),
                        );
                    }
                    let mut rng = ChaCha8Rng::seed_from_u64(*seed);
                    for k in (1..v.len()).rev() {
                        v.swap(k, rng.random_range(0..=k));
                    }
                    v
                }
            })
            .collect()
    }

    /// The number of stops of the whole session.
    pub fn stop_count(&self) -> usize {
        self.stops().iter().map(Vec::len).sum()
    }
}

/// The devices of a session.
pub struct SessionDevices<'a> {
    /// The stage (its home is the middle of its travel).
    pub stage: &'a mut dyn Stage,
    /// The reference instrument.
    pub reference: &'a mut dyn ReferenceInstrument,
    /// The laser-cross fixture's reading of the stage.
    pub laser_cross: &'a mut dyn ReferenceInstrument,
}

/// One stop as recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct StopRecord {
    /// The table row.
    pub sample: CalibrationSample,
    /// Frames averaged.
    pub frames: usize,
    /// Standard error of the laser-cross mean.
    pub sigma: f64,
    /// The environment the reference was corrected with (interferometer).
    pub environment: Option<Environment>,
}

/// A session's result.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionResult {
    /// The calibration table (one axis).
    pub table: AxisTable,
    /// Every stop.
    pub stops: Vec<StopRecord>,
}

impl SessionResult {
    /// Mean frames averaged per stop.
    pub fn mean_frames(&self) -> f64 {
        self.stops.iter().map(|s| s.frames as f64).sum::<f64>() / self.stops.len().max(1) as f64
    }
}

fn value(r: Reading) -> Result<(f64, f64), JobError> {
    match r {
        Reading::DisplacementMm { value_mm, sigma_mm } => Ok((value_mm, sigma_mm)),
        Reading::AngleDeg {
            value_deg,
            sigma_deg,
        } => Ok((value_deg, sigma_deg)),
        Reading::Pose { .. } => Err(JobError::Failed(
            "a stage session needs a one-number reading, not a pose".into(),
        )),
    }
}

/// The averaged readings at the stage's current stop: (reference,
/// measured, frames, standard error, environment).
fn read_stop(
    devices: &mut SessionDevices<'_>,
    target: f64,
) -> Result<(f64, f64, usize, f64, Option<Environment>), JobError> {
    let failed = |e: crate::devices::InstrumentError| JobError::Failed(e.to_string());
    let (mut sum, mut sum2) = (0.0, 0.0);
    let mut frames = 0;
    let mut se = f64::INFINITY;
    while frames < MAX_FRAMES {
        let (v, _) = value(devices.laser_cross.read().map_err(failed)?)?;
        sum += v;
        sum2 += v * v;
        frames += 1;
        if frames >= MIN_FRAMES {
            let n = frames as f64;
            let var = ((sum2 - sum * sum / n) / (n - 1.0)).max(0.0);
            se = (var / n).sqrt();
            if se <= target {
                break;
            }
        }
    }
    let environment = devices.reference.environment().map_err(failed)?;
    let mut reference = 0.0;
    for _ in 0..frames {
        let (raw, _) = value(devices.reference.read().map_err(failed)?)?;
        reference += match &environment {
            Some(env) => corrected_displacement_mm(raw, env.vacuum_wavelength_um, &env.environment),
            None => raw,
        };
    }
    Ok((
        reference / frames as f64,
        sum / frames as f64,
        frames,
        se,
        environment.map(|e| e.environment),
    ))
}

/// Runs a session plan on the devices.
pub fn run_session(
    ctx: &JobContext,
    plan: &SessionPlan,
    devices: &mut SessionDevices<'_>,
) -> Result<SessionResult, JobError> {
    let info = devices.stage.info();
    let home = 0.5 * (info.min + info.max);
    if plan.half_range > 0.5 * (info.max - info.min) + 1e-9
        || plan.step <= 0.0
        || plan.step.is_nan()
    {
        return Err(JobError::Failed(format!(
            "the plan's ±{} {} does not fit the stage's travel [{}, {}] (or its step is not positive)",
            plan.half_range,
            info.kind.unit(),
            info.min,
            info.max
        )));
    }
    let runs = plan.stops();
    let total = plan.stop_count().max(1);
    let mut done = 0;
    let mut stops = Vec::with_capacity(total);
    let moved = |e: crate::devices::StageError| JobError::Failed(e.to_string());
    for (r, positions) in runs.iter().enumerate() {
        let run = r as u32 + 1;
        // Approach the home from below and zero both instruments there.
        ctx.checkpoint()?;
        devices
            .stage
            .move_to((home - plan.step).max(info.min))
            .map_err(moved)?;
        devices.stage.move_to(home).map_err(moved)?;
        let (ref0, meas0, _, _, _) = read_stop(devices, plan.target_sigma)?;
        let mut previous = f64::NEG_INFINITY;
        for (k, &p) in positions.iter().enumerate() {
            ctx.checkpoint()?;
            if k == 0 {
                // A run's first stop is approached forward, from below.
                devices.stage.move_to(home + p - plan.step).map_err(moved)?;
            }
            devices.stage.move_to(home + p).map_err(moved)?;
            let (reference, measured, frames, sigma, environment) =
                read_stop(devices, plan.target_sigma)?;
            let direction = if p >= previous {
                Direction::Forward
            } else {
                Direction::Backward
            };
            previous = p;
            stops.push(StopRecord {
                sample: CalibrationSample {
                    run,
                    step: k as u32 + 1,
                    direction,
                    reference: reference - ref0,
                    measured: measured - meas0,
                },
                frames,
                sigma,
                environment,
            });
            done += 1;
            ctx.progress(
                done as f32 / total as f32,
                format!(
                    "run {run}, stop {}/{}: {frames} frames",
                    k + 1,
                    positions.len()
                ),
            );
        }
    }
    Ok(SessionResult {
        table: AxisTable {
            axis: plan.axis,
            samples: stops.iter().map(|s| s.sample).collect(),
        },
        stops,
    })
}

/// A session on the virtual bench of `rig` (the stage of the axis' kind,
/// its reference instrument and the fixture's reading along the axis).
pub fn run_virtual_session(
    ctx: &JobContext,
    rig: &crate::sim::rig::VirtualRig,
    plan: &SessionPlan,
    seed: u64,
) -> Result<SessionResult, JobError> {
    let mut stage = if plan.axis.is_angle() {
        rig.rotary_stage()
    } else {
        rig.translation_stage()
    };
    let index = Axis::ALL.iter().position(|a| *a == plan.axis).unwrap_or(0) % 3;
    let mut reference = stage.reference(seed);
    let mut laser_cross = stage.laser_cross(index, seed.wrapping_add(1));
    let mut devices = SessionDevices {
        stage: &mut stage,
        reference: &mut *reference,
        laser_cross: &mut *laser_cross,
    };
    run_session(ctx, plan, &mut devices)
}

/// A fitted axis of a session with its held-out check, for the record.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedSession {
    /// The model.
    pub model: AxisModel,
    /// The calibrated range relative to home.
    pub range: [f64; 2],
    /// Held-out errors after compensation (compensated − reference).
    pub held_out_errors: Vec<f64>,
    /// Frames per stop (mean).
    pub frames_per_stop: f64,
}

/// Fits `kind` to a session's table and checks it on the held-out session.
pub fn fit_and_check(
    calibration: &SessionResult,
    held_out: &SessionResult,
    plan: &SessionPlan,
    kind: ModelKind,
    seed: u64,
) -> Result<FittedSession, CompensationError> {
    let model = fit_axis(&calibration.table, kind, seed)?;
    let meas: Vec<MeasuredSample> = held_out
        .table
        .samples
        .iter()
        .map(|s| MeasuredSample {
            run: s.run,
            step: s.step,
            measured: s.measured,
        })
        .collect();
    let compensated = apply_axis(&model, &meas)?;
    let held_out_errors = compensated
        .iter()
        .zip(&held_out.table.samples)
        .map(|(c, s)| c - s.reference)
        .collect();
    Ok(FittedSession {
        model,
        range: [-plan.half_range, plan.half_range],
        held_out_errors,
        frames_per_stop: calibration.mean_frames(),
    })
}

/// The project's calibration record of fitted sessions: the models, the
/// seed's ± table (before, after, held out) and the reference instruments
/// by serial (`project.certificate.reference_instruments`). Its id is the
/// next free `cal-N`.
pub fn compensation_record(
    project: &Project,
    fitted: &[FittedSession],
    instrument_serials: Vec<String>,
    date: &str,
) -> CalibrationRecord {
    let lines = fitted
        .iter()
        .map(|f| CompensationLine {
            axis: f.model.axis.name().to_string(),
            unit: f.model.axis.unit().to_string(),
            range: f.range,
            before_max_abs: f.model.summary.raw_max_abs,
            after_max_abs: f.model.summary.fit_max_abs,
            held_out_max_abs: (!f.held_out_errors.is_empty()).then(|| max_abs(&f.held_out_errors)),
            held_out_rms: (!f.held_out_errors.is_empty()).then(|| rms(&f.held_out_errors)),
        })
        .collect::<Vec<_>>();
    let frames = fitted.iter().map(|f| f.frames_per_stop).sum::<f64>() / fitted.len().max(1) as f64;
    let mut n = project.calibrations.len() + 1;
    while project
        .calibrations
        .iter()
        .any(|c| c.id == format!("cal-{n}"))
    {
        n += 1;
    }
    let axes: Vec<&str> = fitted.iter().map(|f| f.model.axis.name()).collect();
    let kind = fitted.first().map_or("none", |f| f.model.kind.name());
    let summary = lines
        .iter()
        .map(|l| {
            let scale = if l.unit == "deg" { 3600.0 } else { 1000.0 };
            let unit = if l.unit == "deg" { "″" } else { " µm" };
            (
                format!("axis {}", l.axis),
                format!(
                    "±{:.1}{unit} before, ±{:.2}{unit} after, ±{:.2}{unit} held out",
                    l.before_max_abs * scale,
                    l.after_max_abs * scale,
                    l.held_out_max_abs.unwrap_or(f64::NAN) * scale
                ),
            )
        })
        .collect();
    let mut names: Vec<String> = Vec::new();
    let mut unique = format!("compensation {}", axes.join(""));
    let mut k = 2;
    names.extend(project.calibrations.iter().map(|c| c.name.clone()));
    while names.contains(&unique) {
        unique = format!("compensation {} ({k})", axes.join(""));
        k += 1;
    }
    CalibrationRecord {
        id: format!("cal-{n}"),
        name: unique,
        kind: RecordKind::CompensationCalibration,
        date: date.to_string(),
        settings: vec![
            ("model".into(), kind.into()),
            ("axes".into(), axes.join(",")),
            (
                "reference instruments".into(),
                instrument_serials.join(", "),
            ),
        ],
        result: Some(CalibrationResult::Compensation(CompensationResult {
            models: fitted.iter().map(|f| f.model.clone()).collect(),
            lines,
            instrument_serials,
            frames_per_stop: frames,
        })),
        summary,
        notes: String::new(),
    }
}

#[cfg(test)]
mod tests;
