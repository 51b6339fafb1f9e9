//! The PID tuning panel's auto-tune (`pipeline::correction::plant_fit`):
//! a step test per axis on the cell, the fitted plant, SIMC gains, and
//! for both the given and the proposed gains the predicted step response
//! and the stability verdict on the model — all before a tuned run moves
//! the robot. The panel shows the predicted response beside the one
//! simulated on the cell ([`super::run_correction`] with the gains).
//!
//! # Step test
//!
//! On a fresh cell (the spindle at its start error), per axis i: two
//! measurements at rest, then one correction move of `step` along axis i
//! (error coordinates, through eq. 15 like any loop move), then
//! `samples` frame pairs at the camera's rate from when the controller
//! reports the move done. The axis's motion is its error before minus its
//! error at each frame, the time the frame's since the command. The loop's
//! sample time dt is the time to the first of those frames: what a PID
//! step takes.

use nalgebra::{Isometry3, Vector6};
use serde::Serialize;

use super::measure::error_of;
use super::{failed, Prepared};
use crate::pipeline::correction::plant_fit::{fit_plant, simc_gains, PlantModel, StepTest};
use crate::pipeline::correction::stability::{closed_loop_spectral_radius, Stability};
use crate::pipeline::correction::{flange_command, pose_from_error_vector, PidGains, AXES};
use crate::sim::rig::VirtualDrillingCell;
use crate::workflows::job::{JobContext, JobError};

/// One axis of the auto-tune.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisTune {
    /// x, y, z, a, b, c.
    pub axis: &'static str,
    /// The step test's samples.
    pub test: StepTest,
    /// The fitted plant.
    pub model: PlantModel,
    /// The given gains' verdict on the model.
    pub given_stability: Stability,
    /// The proposed gains' verdict.
    pub tuned_stability: Stability,
    /// Predicted error samples (start 1) with the given gains.
    pub predicted_given: Vec<f64>,
    /// Predicted error samples (start 1) with the proposed gains.
    pub predicted_tuned: Vec<f64>,
}

/// The auto-tune's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AutoTune {
    /// The loop's sample time seen in the step tests (s).
    pub dt_s: f64,
    /// Per axis.
    pub axes: Vec<AxisTune>,
    /// The proposed gains (limits and filters of the given ones kept).
    pub gains: PidGains,
}

/// Settings of the auto-tune.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoTuneSettings {
    /// Translation step (mm).
    pub step_mm: f64,
    /// Rotation step (deg).
    pub step_deg: f64,
    /// Frame pairs after each step.
    pub samples: usize,
    /// Samples of the predicted responses.
    pub predicted_steps: usize,
}

impl Default for AutoTuneSettings {
    /// 1 mm and 1° (the seed's start errors), 8 frame pairs, 25 predicted samples.
    fn default() -> Self {
        Self {
            step_mm: 1.0,
            step_deg: 1.0,
            samples: 8,
            predicted_steps: 25,
        }
    }
}

/// Whether `gains` are stable on the fitted `models` at `dt_s`, per axis.
pub fn predict_stability(
    models: &[PlantModel],
    gains: &PidGains,
    dt_s: f64,
) -> Result<Vec<Stability>, JobError> {
    models
        .iter()
        .zip(&gains.axes)
        .map(|(m, g)| closed_loop_spectral_radius(m, g, dt_s).map_err(|e| failed("stability", e)))
        .collect()
}

/// Runs the step tests and proposes gains (module documentation).
pub fn autotune(
    ctx: &JobContext,
    cell: &VirtualDrillingCell,
    prepared: &Prepared,
    given: &PidGains,
    settings: &AutoTuneSettings,
) -> Result<AutoTune, JobError> {
    let mut tests = Vec::with_capacity(6);
    let mut dts = Vec::with_capacity(6);
    for (i, axis) in AXES.iter().enumerate() {
        ctx.checkpoint()?;
        ctx.progress(i as f32 / 6.0, format!("step test on {axis}"));
        let step = if i < 3 {
            settings.step_mm
        } else {
            settings.step_deg
        };
        let (test, dt) = step_test(cell, prepared, i, step, settings.samples)?;
        tests.push(test);
        dts.push(dt);
    }
    let dt_s = dts.iter().sum::<f64>() / dts.len() as f64;
    let mut axes = Vec::with_capacity(6);
    let mut gains = *given;
    for (i, test) in tests.into_iter().enumerate() {
        let model = fit_plant(&test).map_err(|e| failed(AXES[i], e))?;
        let tuned = simc_gains(&model, dt_s, &given.axes[i]).map_err(|e| failed(AXES[i], e))?;
        gains.axes[i] = tuned;
        let stability =
            |g| closed_loop_spectral_radius(&model, g, dt_s).map_err(|e| failed(AXES[i], e));
        let predict = |g| {
            model
                .predict(g, dt_s, 1.0, settings.predicted_steps)
                .map_err(|e| failed(AXES[i], e))
        };
        axes.push(AxisTune {
            axis: AXES[i],
            given_stability: stability(&given.axes[i])?,
            tuned_stability: stability(&tuned)?,
            predicted_given: predict(&given.axes[i])?,
            predicted_tuned: predict(&tuned)?,
            test,
            model,
        });
    }
    ctx.progress(1.0, "done");
    Ok(AutoTune { dt_s, axes, gains })
}

/// One axis's step test on a fresh cell: the samples and the time from
/// the command to the first frame after the move.
fn step_test(
    cell: &VirtualDrillingCell,
    prepared: &Prepared,
    axis: usize,
    step: f64,
    samples: usize,
) -> Result<(StepTest, f64), JobError> {
    let mut devices = cell.devices().map_err(|e| failed("virtual cell", e))?;
    let mut meter = prepared.meter.clone();
    let x = prepared.flange_from_spindle;
    let mut spindle = prepared.meas_from_base * devices.robot.flange_pose() * x;
    let mut fixture = cell.fixture_design_pose();
    let desired = devices.fixture_from_spindle_desired;
    let mut measure = |devices: &mut crate::sim::rig::DrillingDevices,
                       spindle: &mut Isometry3<f64>,
                       fixture: &mut Isometry3<f64>|
     -> Result<(f64, f64), JobError> {
        for _ in 0..super::MAX_LOST_PAIRS {
            let mut frames = Vec::with_capacity(2);
            for camera in devices.cameras.iter_mut() {
                frames.push(camera.grab().map_err(|e| failed("camera", e))?);
            }
            if let Ok(m) = meter.measure([&frames[0].image, &frames[1].image], spindle, fixture) {
                *spindle = m.meas_from_spindle;
                *fixture = m.meas_from_fixture;
                let e = error_of(&m, &desired).map_err(|e| failed("error", e))?;
                return Ok((frames[0].timestamp_s, e.vector[axis]));
            }
        }
        Err(failed("step test", "the targets are not seen"))
    };
    let before = (measure(&mut devices, &mut spindle, &mut fixture)?.1
        + measure(&mut devices, &mut spindle, &mut fixture)?.1)
        / 2.0;
    let mut u = Vector6::zeros();
    u[axis] = step;
    let motion = pose_from_error_vector(&u)
        .map_err(|e| failed("step", e))?
        .inverse();
    let command = flange_command(&x, &motion).map_err(|e| failed("eq. 15", e))?;
    let t_command = devices.robot.clock_s();
    devices
        .robot
        .move_relative(&command, cell.spec().speed_mm_s)
        .map_err(|e| failed("robot", e))?;
    spindle *= x.inverse() * command * x;
    let mut out = Vec::with_capacity(samples);
    for _ in 0..samples {
        let (t, e) = measure(&mut devices, &mut spindle, &mut fixture)?;
        out.push((t - t_command, before - e));
    }
    let dt = out.first().map_or(0.0, |s| s.0);
    Ok((StepTest { step, samples: out }, dt))
}
