//! The rig factory: the one place that builds the virtual devices.
//!
//! The workbench and every subcommand get their robots, measuring systems
//! and cameras from here (or, on a real cell, from a driver) as
//! `crate::devices` trait objects; nothing outside `sim/` names a concrete
//! sim type but this module's. A [`VirtualRig`] is built from the plain
//! parts of a project's rig description (the seed of every random process,
//! the robot model by name), so that `sim/` needs nothing of the project
//! module.
//!
//! The virtual devices of one cell share one physical state: the robot's
//! actual flange pose (its twin kinematics, scatter and drift) is what the
//! virtual measuring systems observe, as a tracker observes a real arm.
//! They share it through an `Arc<Mutex<_>>` so that a session can run on a
//! worker thread.
//!
//! The IR stereo system of seed 001 (its cameras as `CameraSource`s, the
//! laser tracker, the calibration grid and the renderings the stereo
//! sessions need) is [`VirtualRig::stereo_system`], in [`stereo`].
//!
//! The drilling cell of the online correction (seed 001 §4.2–4.5) is
//! [`VirtualRig::drilling_cell`], in `drilling`.
//!
//! Also here: the hand-eye cell ([`VirtualRig::handeye_cell`]), the image
//! sources of the image panels and the laser-cross rig (its three cameras
//! as `CameraSource`s), and the calibration bench — translation and rotary
//! stages (`devices::Stage`) read by an interferometer and a theodolite
//! (`devices::ReferenceInstrument`): [`VirtualRig::translation_stage`].
//!
//! Seeds: the robot draws from the rig seed, its measuring system from
//! seed + 1000, the true-repeatability reference of point k from
//! seed + 10 + k — the streams the workbench has always used, so a run's
//! numbers do not depend on who started it.

use std::sync::{Arc, Mutex, MutexGuard};

use nalgebra::{Isometry3, Vector3};
use thiserror::Error;

use crate::devices::{
    InstrumentError, InstrumentInfo, InstrumentKind, Reading, ReferenceInstrument, Robot,
    RobotDataSheet, RobotError,
};
use crate::pipeline::geometry::pose::euler_deg_from_rotation;
use crate::pipeline::iso9283::{point_repeatability, Attained, PointRepeatability, TestPlan};
use crate::sim::lasercross_meter::LaserCrossPoseMeter;
use crate::sim::pose_meter::VirtualPoseMeter;
use crate::sim::robot::models;
use crate::sim::robot::virtual_robot::{VirtualRobot, VirtualRobotConfig};

mod drilling;
mod handeye;
mod image_sources;
mod stage;
mod stage_errors;
mod stage_reader;
pub mod stereo;

pub use drilling::{DrillingDevices, VirtualDrillingCell};
pub use handeye::{
    HandEyeDevices, HandEyeInstrument, HandEyePlan, HandEyeTool, PlannedStation, VirtualHandEyeCell,
};
pub use image_sources::*;
pub use stage::VirtualStage;
pub use stereo::StereoSystem;

pub use crate::sim::drilling_cell::{
    random_offset as random_pose_offset, CellTruth, DrillingCellSpec, HandEyeOffset,
};

/// Offset of the measuring system's seed from the rig seed.
const METER_SEED_OFFSET: u64 = 1000;

/// Offset of the true-repeatability reference seeds (point k adds k).
const REFERENCE_SEED_OFFSET: u64 = 10;

/// Why a virtual device could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RigError {
    /// No virtual robot of that model.
    #[error("no virtual robot \"{0}\" (known: {known})", known = robot_models().join(", "))]
    UnknownRobot(String),
    /// The robot refused its configuration or a pose.
    #[error("virtual robot: {0}")]
    Robot(#[from] RobotError),
    /// The measuring system could not be set up.
    #[error("virtual measuring system: {0}")]
    Meter(String),
    /// An ISO statistic of the reference failed.
    #[error("reference repeatability: {0}")]
    Reference(String),
}

/// The virtual robots the rig has, by model name.
pub fn robot_models() -> Vec<String> {
    models::all().into_iter().map(|s| s.name).collect()
}

/// The virtual robot a project or a user names: its full model name, or a
/// part of it that names one model only ("UR5e", "ABB IRB 2600"),
/// compared without regard to case.
pub fn resolve_robot_model(name: &str) -> Result<String, RigError> {
    let all = robot_models();
    if let Some(exact) = all.iter().find(|m| m.as_str() == name) {
        return Ok(exact.clone());
    }
    let wanted = name.trim().to_lowercase();
    let matching: Vec<&String> = all
        .iter()
        .filter(|m| !wanted.is_empty() && m.to_lowercase().contains(&wanted))
        .collect();
    match matching.as_slice() {
        [one] => Ok((*one).clone()),
        _ => Err(RigError::UnknownRobot(name.to_string())),
    }
}

/// The configuration of the virtual robot `name` (see
/// [`resolve_robot_model`]) with the rig's `seed`.
fn robot_config(name: &str, seed: u64) -> Result<VirtualRobotConfig, RigError> {
    let model = resolve_robot_model(name)?;
    if model == models::ur5e().name {
        Ok(VirtualRobotConfig::ur5e(seed))
    } else if model == models::irb2600().name {
        Ok(VirtualRobotConfig::irb2600(seed))
    } else {
        Err(RigError::UnknownRobot(name.to_string()))
    }
}

/// Which virtual measuring system observes the robot in an ISO 9283 run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseMeterKind {
    /// The laser-cross fixture: three rendered camera images, the cross
    /// finder and the exact inverse per pose (`lasercross_meter`).
    LaserCross,
    /// A pose meter with seed 000's stated noise (0.75 µm, 1″) on the truth,
    /// as a laser tracker with a 6D probe would report (`pose_meter`).
    PoseMeter,
}

impl PoseMeterKind {
    /// The instrument's name, as its readings and the run records give it.
    pub fn name(self) -> &'static str {
        match self {
            PoseMeterKind::LaserCross => "virtual laser-cross fixture (three cameras, image chain)",
            PoseMeterKind::PoseMeter => "virtual pose meter (σ 0.75 µm, 1″)",
        }
    }
}

/// The virtual rig of a project: builds its devices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VirtualRig {
    /// Seed of every random process of the rig.
    pub seed: u64,
}

/// The devices of an ISO 9283 run on the virtual rig.
pub struct Iso9283Devices {
    /// The robot under test.
    pub robot: Box<dyn Robot>,
    /// The measuring system (a pose reading per call, in the base frame).
    pub meter: Box<dyn ReferenceInstrument>,
    /// The simulator's truth about the robot, for the reference columns.
    pub truth: RobotTruth,
}

impl VirtualRig {
    /// The rig with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { seed }
    }

    /// A virtual robot of `model` (a name of [`robot_models`]).
    pub fn robot(&self, model: &str) -> Result<Box<dyn Robot>, RigError> {
        Ok(Box::new(self.shared_robot(model)?))
    }

    fn shared_robot(&self, model: &str) -> Result<VirtualArm, RigError> {
        Ok(VirtualArm::new(VirtualRobot::new(robot_config(
            model, self.seed,
        )?)?))
    }

    /// The robot `model` with the measuring system `meter` for an ISO 9283
    /// run at the `commanded` test poses (the laser-cross fixture sets up a
    /// station and takes its reference images at each: slow, seconds).
    pub fn iso9283_devices(
        &self,
        model: &str,
        meter: PoseMeterKind,
        commanded: &[Isometry3<f64>],
    ) -> Result<Iso9283Devices, RigError> {
        let arm = self.shared_robot(model)?;
        let meter_seed = self.seed.wrapping_add(METER_SEED_OFFSET);
        let meter: Box<dyn ReferenceInstrument> = match meter {
            PoseMeterKind::PoseMeter => {
                let mut tracker = VirtualPoseMeter::seed_000(meter_seed);
                Box::new(arm.observer(
                    InstrumentInfo {
                        kind: InstrumentKind::LaserTracker,
                        name: PoseMeterKind::PoseMeter.name().into(),
                    },
                    tracker.sigma_position_mm,
                    tracker.sigma_rotation_rad.to_degrees(),
                    move |r| Ok(tracker.measure(&r.actual_flange_pose())),
                ))
            }
            PoseMeterKind::LaserCross => {
                let mut fixture = LaserCrossPoseMeter::typical(commanded, meter_seed)
                    .map_err(|e| RigError::Meter(e.to_string()))?;
                Box::new(arm.observer(
                    InstrumentInfo {
                        kind: InstrumentKind::LaserCrossFixture,
                        name: PoseMeterKind::LaserCross.name().into(),
                    },
                    LASER_CROSS_SIGMA_MM,
                    LASER_CROSS_SIGMA_DEG,
                    move |r| {
                        fixture
                            .measure(&r.actual_flange_pose())
                            .map_err(|e| e.to_string())
                    },
                ))
            }
        };
        Ok(Iso9283Devices {
            truth: RobotTruth {
                arm: arm.clone(),
                seed: self.seed,
            },
            robot: Box::new(arm),
            meter,
        })
    }
}

/// The laser-cross chain's noise floor on the default rig (1σ per
/// component, measured by the lasercross inverse tests: 0.85–0.89 µm,
/// 0.57–0.61″).
const LASER_CROSS_SIGMA_MM: f64 = 0.9e-3;
const LASER_CROSS_SIGMA_DEG: f64 = 0.61 / 3600.0;

/// A virtual robot shared between its controller face ([`Robot`]) and the
/// measuring systems that observe its actual pose ([`VirtualArm::observer`]).
#[derive(Clone)]
pub struct VirtualArm {
    name: String,
    robot: Arc<Mutex<VirtualRobot>>,
}

impl VirtualArm {
    /// Shares `robot`.
    pub fn new(robot: VirtualRobot) -> Self {
        Self {
            name: robot.config().spec.name.clone(),
            robot: Arc::new(Mutex::new(robot)),
        }
    }

    /// Runs `f` on the robot itself (its truth: actual pose, clock, model).
    pub fn with<T>(&self, f: impl FnOnce(&mut VirtualRobot) -> T) -> T {
        f(&mut self.lock())
    }

    fn lock(&self) -> MutexGuard<'_, VirtualRobot> {
        // A panic on another thread while holding the robot leaves its
        // state as consistent as after any completed call: keep using it.
        self.robot
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// A pose-measuring instrument that observes this robot with `observe`
    /// (the truth in, the instrument's reading out), reporting standard
    /// uncertainties `sigma_mm` and `sigma_deg` per component.
    pub fn observer<F>(
        &self,
        info: InstrumentInfo,
        sigma_mm: f64,
        sigma_deg: f64,
        observe: F,
    ) -> ArmObserver<F>
    where
        F: FnMut(&VirtualRobot) -> Result<Isometry3<f64>, String> + Send,
    {
        ArmObserver {
            arm: self.clone(),
            info,
            sigma_mm,
            sigma_deg,
            observe,
        }
    }
}

impl Robot for VirtualArm {
    fn model_name(&self) -> &str {
        &self.name
    }

    fn data_sheet(&self) -> RobotDataSheet {
        self.lock().data_sheet()
    }

    fn reachable(&self, base_from_flange: &Isometry3<f64>) -> bool {
        Robot::reachable(&*self.lock(), base_from_flange)
    }

    fn move_absolute(
        &mut self,
        base_from_flange: &Isometry3<f64>,
        speed_mm_s: f64,
    ) -> Result<(), RobotError> {
        self.lock().move_absolute(base_from_flange, speed_mm_s)
    }

    fn flange_pose(&self) -> Isometry3<f64> {
        self.lock().flange_pose()
    }

    fn joint_positions_rad(&self) -> Vec<f64> {
        self.lock().joint_positions_rad()
    }

    fn last_motion_time_s(&self) -> f64 {
        self.lock().last_motion_time_s()
    }

    fn clock_s(&self) -> f64 {
        Robot::clock_s(&*self.lock())
    }
}

/// A pose-measuring instrument observing a [`VirtualArm`].
pub struct ArmObserver<F> {
    arm: VirtualArm,
    info: InstrumentInfo,
    sigma_mm: f64,
    sigma_deg: f64,
    observe: F,
}

impl<F> ReferenceInstrument for ArmObserver<F>
where
    F: FnMut(&VirtualRobot) -> Result<Isometry3<f64>, String> + Send,
{
    fn info(&self) -> InstrumentInfo {
        self.info.clone()
    }

    fn read(&mut self) -> Result<Reading, InstrumentError> {
        let robot = self.arm.lock();
        let meas_from_probe =
            (self.observe)(&robot).map_err(|message| InstrumentError::NoReading {
                instrument: self.info.name.clone(),
                message,
            })?;
        Ok(Reading::Pose {
            meas_from_probe,
            sigma_mm: Some(self.sigma_mm),
            sigma_deg: Some(self.sigma_deg),
            targets_used: None,
        })
    }
}

/// What the simulator knows of its robot that no measurement can: the
/// repeatability of its scatter model itself.
pub struct RobotTruth {
    arm: VirtualArm,
    seed: u64,
}

impl RobotTruth {
    /// RP, RPa, RPb, RPc of the scatter model at every point of `plan`,
    /// from `arrivals` independent draws per point at the robot's current
    /// time (their own standard error is about 1/sqrt(2·arrivals) of RP).
    pub fn repeatability(
        &self,
        plan: &TestPlan,
        arrivals: usize,
    ) -> Result<Vec<PointRepeatability>, RigError> {
        let robot = self.arm.lock();
        plan.points
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let seed = self.seed + REFERENCE_SEED_OFFSET + k as u64;
                let poses = robot.scatter_samples(&p.base_from_flange(), arrivals, seed)?;
                let attained: Vec<Attained> = poses
                    .iter()
                    .enumerate()
                    .map(|(i, pose)| {
                        let (a, b, c) = euler_deg_from_rotation(&pose.rotation);
                        Attained {
                            cycle: i as u32 + 1,
                            position_mm: pose.translation.vector,
                            abc_deg: Vector3::new(a, b, c),
                        }
                    })
                    .collect();
                point_repeatability(&p.label, &attained)
                    .map_err(|e| RigError::Reference(e.to_string()))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
