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
use crate::pipeline::handeye::Station;
use crate::sim::handeye_capture::{
    check_planned, plan_stations, HandEyeCapture, HandEyeCell, MeasuringSystem, Meter,
    ToolTargets,
};
use crate::sim::lasercross_meter::LaserCrossPoseMeter;
use crate::sim::pose_meter::VirtualPoseMeter;
use crate::sim::robot::models;
use crate::sim::robot::virtual_robot::{VirtualRobot, VirtualRobotConfig};
use crate::sim::stereo_rig::{CentreModel, StereoRigConfig};

pub mod stereo;

pub use stereo::StereoSystem;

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
        let config = if model == models::ur5e().name {
            VirtualRobotConfig::ur5e(self.seed)
        } else if model == models::irb2600().name {
            VirtualRobotConfig::irb2600(self.seed)
        } else {
            return Err(RigError::UnknownRobot(model.to_string()));
        };
        Ok(VirtualArm::new(VirtualRobot::new(config)?))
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
                        name: "virtual pose meter (σ 0.75 µm, 1″)".into(),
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
                        name: "virtual laser-cross fixture (three cameras, image chain)".into(),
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

// ---------------------------------------------------------------------
// The hand-eye cell (seed 001 §4.1, §4.3): a robot carrying a target set
// or a 6D probe, seen by the IR stereo system or a laser tracker.
// ---------------------------------------------------------------------

pub use crate::sim::handeye_capture::{CapturePlan as HandEyePlan, PlannedStation};

/// The target the hand-eye cell's robot carries on its flange (the X to
/// find).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandEyeTool {
    /// Spindle with retro-reflective targets 180 mm down, on its side.
    SpindleTarget,
    /// A short target plate 60 mm from the flange.
    TargetPlate,
}

impl HandEyeTool {
    /// Its name in the wizard and the record.
    pub fn name(self) -> &'static str {
        match self {
            HandEyeTool::SpindleTarget => "spindle target (≈180 mm)",
            HandEyeTool::TargetPlate => "target plate (≈60 mm)",
        }
    }

    fn targets(self) -> ToolTargets {
        match self {
            HandEyeTool::SpindleTarget => ToolTargets::spindle(),
            HandEyeTool::TargetPlate => ToolTargets::short_plate(),
        }
    }
}

/// The measuring system of the hand-eye cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandEyeInstrument {
    /// The virtual IR stereo system (the rig's default).
    VirtualStereo,
    /// A virtual laser tracker with a 6-DoF probe.
    VirtualTracker,
}

impl HandEyeInstrument {
    /// Its name in the wizard and the record.
    pub fn name(self) -> &'static str {
        match self {
            HandEyeInstrument::VirtualStereo => "virtual IR stereo system",
            HandEyeInstrument::VirtualTracker => "virtual laser tracker (6-DoF probe)",
        }
    }

    /// Half extents of its measurement volume (mm): what the stereo
    /// cameras' common field of view and a tracker's probe range allow.
    pub fn volume_half_extent_mm(self) -> Vector3<f64> {
        match self {
            HandEyeInstrument::VirtualStereo => Vector3::new(200.0, 200.0, 150.0),
            HandEyeInstrument::VirtualTracker => Vector3::new(400.0, 400.0, 300.0),
        }
    }

    /// The simulated instrument, seeded apart from the robot and the plan.
    fn system(self, seed: u64) -> MeasuringSystem {
        let seed = seed ^ 0x6d65_6173_7572_6500;
        match self {
            HandEyeInstrument::VirtualStereo => MeasuringSystem::Stereo {
                config: StereoRigConfig {
                    seed,
                    ..StereoRigConfig::default()
                },
                centre_model: CentreModel::EllipseCentre,
            },
            // The AT960 class of seed 001 §3.1 (see `LaserTracker::at960`).
            HandEyeInstrument::VirtualTracker => MeasuringSystem::Tracker {
                sigma_mm: 0.015,
                sigma_deg: 0.003,
                distance_mm: 4000.0,
                seed,
            },
        }
    }
}

/// The virtual hand-eye cell: its truth, its plan and its devices.
pub struct VirtualHandEyeCell {
    cell: HandEyeCell,
    instrument: HandEyeInstrument,
}

/// The devices of a hand-eye capture on the virtual rig.
pub struct HandEyeDevices {
    /// The robot.
    pub robot: Box<dyn Robot>,
    /// The measuring system (a pose reading of the target frame).
    pub meter: Box<dyn ReferenceInstrument>,
}

impl VirtualRig {
    /// The hand-eye cell of robot `model` carrying `tool`, seen by
    /// `instrument`, set up facing the tool (`HandEyeCell::facing_tool`).
    pub fn handeye_cell(
        &self,
        model: &str,
        tool: HandEyeTool,
        instrument: HandEyeInstrument,
    ) -> Result<VirtualHandEyeCell, RigError> {
        let robot = if model == models::ur5e().name {
            VirtualRobotConfig::ur5e(self.seed)
        } else if model == models::irb2600().name {
            VirtualRobotConfig::irb2600(self.seed)
        } else {
            return Err(RigError::UnknownRobot(model.to_string()));
        };
        Ok(VirtualHandEyeCell {
            cell: HandEyeCell::facing_tool(robot, tool.targets(), instrument.system(self.seed)),
            instrument,
        })
    }
}

impl VirtualHandEyeCell {
    /// The true X = `flange_from_target`.
    pub fn flange_from_target(&self) -> Isometry3<f64> {
        self.cell.tool.flange_from_target
    }

    /// The true Y = `meas_from_base`.
    pub fn meas_from_base(&self) -> Isometry3<f64> {
        self.cell.meas_from_base
    }

    /// The virtual robot in one line: data sheet and the actual twin's
    /// errors.
    pub fn robot_description(&self) -> String {
        let robot = &self.cell.robot;
        let scatter_arcsec = robot.joint_scatter_covariance_rad2[(0, 0)]
            .sqrt()
            .to_degrees()
            * 3600.0;
        format!(
            "data-sheet RP {:.0} µm, payload {} kg; actual twin: joint zeros σ {:.2}°, links {:.1} mm, twists {:.2}° (accuracy 0.1–3 mm), joint scatter {:.1}″ per move",
            robot.spec.datasheet_rp_mm * 1000.0,
            robot.spec.rated_payload_kg,
            robot.twin.joint_offset_sigma_rad.to_degrees(),
            robot.twin.link_sigma_mm,
            robot.twin.twist_sigma_rad.to_degrees(),
            scatter_arcsec
        )
    }

    /// The measuring system in one line: sensor, noise, targets, volume.
    pub fn sensor_description(&self) -> String {
        let cell = &self.cell;
        let sensor = match cell.system {
            MeasuringSystem::Stereo { config, .. } => format!(
                "two 2048x1536 cameras {:.0} mm apart, target centres σ {} px, {} targets Ø{:.0} mm on the tool ({} visible needed)",
                config.baseline_mm,
                config.sigma_px,
                cell.tool.layout.len(),
                2.0 * cell.tool.layout.first().map_or(0.0, |t| t.radius_mm),
                cell.min_targets
            ),
            MeasuringSystem::Tracker {
                sigma_mm, sigma_deg, ..
            } => format!(
                "probe pose σ {:.0} µm, {:.0}″ per axis",
                sigma_mm * 1000.0,
                sigma_deg * 3600.0
            ),
        };
        let half = self.instrument.volume_half_extent_mm();
        format!(
            "{sensor}; measurement volume {:.0} x {:.0} x {:.0} mm at {:.1} m",
            2.0 * half.x,
            2.0 * half.y,
            2.0 * half.z,
            cell.system.distance_mm() / 1000.0
        )
    }

    /// Targets on the tool (`None` for the tracker's probe).
    pub fn tool_targets(&self) -> Option<usize> {
        matches!(self.cell.system, MeasuringSystem::Stereo { .. }).then(|| self.cell.tool.layout.len())
    }

    /// The path speed of the capture's moves (mm/s).
    pub fn speed_mm_s(&self) -> f64 {
        self.cell.speed_mm_s
    }

    /// The plan's stations (noise-free, from the true X and Y).
    pub fn plan(&self, plan: &HandEyePlan) -> Result<Vec<PlannedStation>, RigError> {
        plan_stations(&self.cell, plan).map_err(|e| RigError::Meter(e.to_string()))
    }

    /// Whether the nominal robot reaches a planned station and how many
    /// targets the measuring system would see there (`None` for a tracker).
    pub fn check(&self, planned: &PlannedStation) -> Result<Option<usize>, String> {
        check_planned(&self.cell, planned).map_err(|e| e.to_string())
    }

    /// The simulator's own capture loop on this cell (robot and meter
    /// driven directly, not through the device traits): per planned
    /// station the measured station or the reason it was skipped. For
    /// cross-checking a session that drives [`Self::devices`].
    pub fn reference_capture(
        &self,
        plan: &HandEyePlan,
    ) -> Result<Vec<Result<Station, String>>, RigError> {
        let capture = HandEyeCapture::new(self.cell.clone(), plan)
            .map_err(|e| RigError::Meter(e.to_string()))?;
        Ok(capture
            .map(|o| o.result.map(|c| c.station).map_err(|e| e.to_string()))
            .collect())
    }

    /// Switches the cell's robot and measuring system on.
    pub fn devices(&self) -> Result<HandEyeDevices, RigError> {
        let arm = VirtualArm::new(VirtualRobot::new(self.cell.robot.clone())?);
        let meter = Meter::new(&self.cell).map_err(|e| RigError::Meter(e.to_string()))?;
        Ok(HandEyeDevices {
            robot: Box::new(arm.clone()),
            meter: Box::new(HandEyeMeter {
                arm,
                cell: self.cell.clone(),
                meter,
                name: self.instrument.name(),
                kind: match self.instrument {
                    HandEyeInstrument::VirtualStereo => InstrumentKind::StereoSystem,
                    HandEyeInstrument::VirtualTracker => InstrumentKind::LaserTracker,
                },
            }),
        })
    }
}

/// The cell's measuring system observing the target frame at
/// Y · actual flange · X.
struct HandEyeMeter {
    arm: VirtualArm,
    cell: HandEyeCell,
    meter: Meter,
    name: &'static str,
    kind: InstrumentKind,
}

impl ReferenceInstrument for HandEyeMeter {
    fn info(&self) -> InstrumentInfo {
        InstrumentInfo {
            kind: self.kind,
            name: self.name.to_string(),
        }
    }

    fn read(&mut self) -> Result<Reading, InstrumentError> {
        let actual = self.arm.lock().actual_flange_pose();
        let truth = self.cell.meas_from_base * actual * self.cell.tool.flange_from_target;
        let (pose, targets, _) =
            self.meter
                .measure(&self.cell, &truth)
                .map_err(|reason| InstrumentError::NoReading {
                    instrument: self.name.to_string(),
                    message: reason.to_string(),
                })?;
        let (sigma_mm, sigma_deg) = match self.cell.system {
            MeasuringSystem::Tracker {
                sigma_mm,
                sigma_deg,
                ..
            } => (Some(sigma_mm), Some(sigma_deg)),
            // The stereo fit's σ depends on the pose and the targets seen;
            // the hand-eye solver weighs the stations by their scatter.
            MeasuringSystem::Stereo { .. } => (None, None),
        };
        Ok(Reading::Pose {
            meas_from_probe: pose,
            sigma_mm,
            sigma_deg,
            targets_used: targets,
        })
    }
}

#[cfg(test)]
mod tests;

// ---------------------------------------------------------------------------
// Image sources of the image panels and the laser-cross rig panel: the
// virtual laser-cross rig with its three cameras (as `devices::CameraSource`s
// rendering the screens at the fixture's current pose, and the dot-grid
// plates of the screen calibration), the demo laser-cross image and the
// demo target frame, each with the truth the renderer drew, as plain data.
// ---------------------------------------------------------------------------

use crate::devices::{CameraError, CameraInfo, CameraSource, Frame};
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::dot_grid::DotGridSpec;
use crate::pipeline::lasercross::image_from_screen::ImageFromScreen;
use crate::pipeline::lasercross::rig::LaserCrossRig;
use crate::pipeline::lasercross::ScreenId;
use crate::sim::ellipse_render::demo_target_frame;
use crate::sim::lasercross_images::{cross_scene, CrossLook, PoseScatter};
use crate::sim::lasercross_rig::VirtualLaserCrossRig;
use crate::sim::screen_dot_grid::{default_look, render_screen_dot_grid};
use crate::sim::stripe_render::{render_cross, CrossScene};

/// Why a virtual image source could not be built or render.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum VirtualSourceError {
    /// The renderer refused its scene.
    #[error("virtual image: {0}")]
    Render(String),
    /// The virtual laser-cross rig could not be set up.
    #[error("virtual laser-cross rig: {0}")]
    Rig(String),
}

/// The virtual clock of the laser-cross fixture: one visit of the taught
/// pose per second (s).
const VISIT_PERIOD_S: f64 = 1.0;

/// The exact geometry of a rendered laser cross (what the renderer drew).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueCross {
    /// Centre x (px).
    pub center_x_px: f64,
    /// Centre y (px).
    pub center_y_px: f64,
    /// Horizontal line direction from +x (deg).
    pub h_angle_deg: f64,
    /// Vertical line direction from +y (deg).
    pub v_angle_deg: f64,
    /// Mean of the two (the FORMATS.md `angle_deg`).
    pub tilt_deg: f64,
}

/// A rendered laser-cross image with its truth.
#[derive(Debug, Clone)]
pub struct CrossImage {
    /// The camera image.
    pub image: GrayImage,
    /// The cross drawn.
    pub truth: TrueCross,
}

/// One target as the renderer drew it (the exact ellipse of its image).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueTarget {
    /// Ellipse centre x (px).
    pub center_x_px: f64,
    /// Ellipse centre y (px).
    pub center_y_px: f64,
    /// Semi-major axis (px).
    pub semi_major_px: f64,
    /// Semi-minor axis (px).
    pub semi_minor_px: f64,
    /// Major-axis direction from +x (deg).
    pub angle_deg: f64,
}

/// A rendered frame of circular targets with its truth.
#[derive(Debug, Clone)]
pub struct TargetFrame {
    /// The camera image (2048x1536, 8 bit).
    pub image: GrayImage,
    /// Every target drawn.
    pub targets: Vec<TrueTarget>,
}

impl VirtualRig {
    /// The demo laser-cross image of the rig's seed: a saturated 8-bit
    /// 1280x960 cross near the image centre; `speckle_contrast` replaces
    /// the scene's laser speckle (relative rms gain) where given.
    pub fn cross_image(
        &self,
        speckle_contrast: Option<f64>,
    ) -> Result<CrossImage, VirtualSourceError> {
        let mut scene = CrossScene::typical(self.seed);
        if let Some(c) = speckle_contrast {
            scene.sensor.speckle_contrast = c;
        }
        let image = render_cross(&scene).map_err(|e| VirtualSourceError::Render(e.to_string()))?;
        let t = scene.truth();
        Ok(CrossImage {
            image,
            truth: TrueCross {
                center_x_px: t.center_x_px,
                center_y_px: t.center_y_px,
                h_angle_deg: t.h_angle_deg,
                v_angle_deg: t.v_angle_deg,
                tilt_deg: t.tilt_deg,
            },
        })
    }

    /// The demo frame of circular targets of the rig's seed: 30 ellipses
    /// of 6–18 px semi-major axis on a 6 x 5 jittered grid, blur σ 1 px,
    /// noise σ 2 gray levels.
    pub fn target_frame(&self) -> Result<TargetFrame, VirtualSourceError> {
        let (image, ellipses) =
            demo_target_frame(self.seed).map_err(|e| VirtualSourceError::Render(e.to_string()))?;
        Ok(TargetFrame {
            image,
            targets: ellipses
                .iter()
                .map(|e| TrueTarget {
                    center_x_px: e.x,
                    center_y_px: e.y,
                    semi_major_px: e.semi_major,
                    semi_minor_px: e.semi_minor,
                    angle_deg: e.angle_deg,
                })
                .collect(),
        })
    }

    /// The virtual laser-cross rig of the rig's seed: the default rig with
    /// typical systematic errors, its fixture returning to a taught pose
    /// again and again (2 µm, 1″ scatter and a slow drift), three 8-bit
    /// cameras with a saturated stripe.
    pub fn laser_cross(&self) -> Result<VirtualLaserCross, VirtualSourceError> {
        let rig = VirtualLaserCrossRig::typical(self.seed)
            .map_err(|e| VirtualSourceError::Rig(e.to_string()))?;
        let scatter = PoseScatter::typical(self.seed);
        let visit = FixtureVisit {
            index: 0,
            meas_from_fixture: scatter.pose(0),
        };
        Ok(VirtualLaserCross {
            rig,
            look: CrossLook::default(),
            scatter,
            seed: self.seed,
            visit: Arc::new(Mutex::new(visit)),
        })
    }
}

/// Where the fixture is: the visit number along its trajectory and the
/// actual pose of that visit.
#[derive(Debug, Clone, Copy)]
struct FixtureVisit {
    index: u64,
    meas_from_fixture: Isometry3<f64>,
}

fn lock_visit(visit: &Mutex<FixtureVisit>) -> FixtureVisit {
    // The state is one plain value, consistent after any completed write.
    *visit
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The virtual laser-cross rig: the fixture (moved visit by visit), the
/// rig the measurement believes (calibrations replace its screen maps),
/// the truth it is rendered from, and its cameras.
///
/// A clone is a separate fixture (its own current visit), with cameras of
/// its own.
#[derive(Debug)]
pub struct VirtualLaserCross {
    rig: VirtualLaserCrossRig,
    look: CrossLook,
    scatter: PoseScatter,
    seed: u64,
    visit: Arc<Mutex<FixtureVisit>>,
}

impl Clone for VirtualLaserCross {
    fn clone(&self) -> Self {
        Self {
            rig: self.rig.clone(),
            look: self.look,
            scatter: self.scatter,
            seed: self.seed,
            visit: Arc::new(Mutex::new(lock_visit(&self.visit))),
        }
    }
}

impl VirtualLaserCross {
    /// The rig the measurement believes (nominal geometry, the screen maps
    /// of the last calibration).
    pub fn believed(&self) -> &LaserCrossRig {
        &self.rig.nominal
    }

    /// Stores a calibrated `image_from_screen` of `screen` in the believed rig.
    pub fn set_believed_map(&mut self, screen: ScreenId, map: ImageFromScreen) {
        self.rig.nominal.screens[screen.index()].image_from_screen = map;
    }

    /// The true `image_from_screen` of `screen`'s camera and the screen's
    /// active half extent (mm): what only the simulator knows.
    pub fn true_map(&self, screen: ScreenId) -> (&ImageFromScreen, [f64; 2]) {
        let s = &self.rig.truth.screens[screen.index()];
        (&s.image_from_screen, s.half_extent_mm)
    }

    /// Moves the fixture to visit `index` of its trajectory (the same pose
    /// for the same seed and index) and returns the actual pose
    /// `meas_from_fixture` there (the truth).
    pub fn move_to_visit(&self, index: u64) -> Isometry3<f64> {
        let meas_from_fixture = self.scatter.pose(index);
        let mut visit = self
            .visit
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        *visit = FixtureVisit {
            index,
            meas_from_fixture,
        };
        meas_from_fixture
    }

    /// The cameras of screens k, p, q: each grab renders its screen's
    /// image of the laser cross at the fixture's current visit (the noise
    /// seeded by the rig seed and the visit, so a visit's frames are the
    /// same however often they are taken).
    pub fn cameras(&self) -> [Box<dyn CameraSource>; 3] {
        ScreenId::ALL.map(|screen| {
            Box::new(LaserCrossCamera {
                rig: self.rig.clone(),
                look: self.look,
                seed: self.seed,
                screen,
                visit: self.visit.clone(),
            }) as Box<dyn CameraSource>
        })
    }

    /// The camera of `screen` looking at a back-lit dot-grid plate of
    /// `spec` on the screen's surface (through the true lens; blur σ 1 px,
    /// noise σ 2 gray levels, 8 bit), for the screen calibration.
    pub fn dot_grid_camera(&self, screen: ScreenId, spec: &DotGridSpec) -> Box<dyn CameraSource> {
        Box::new(DotGridCamera {
            rig: self.rig.clone(),
            spec: *spec,
            seed: self.seed,
            screen,
        })
    }
}

/// The true deviation of `current` from `reference` in the laser-cross
/// measurement's convention (ΔR = R₁R₀ᵀ as Euler angles (α, θ, γ) in deg,
/// Δt = t₁ − t₀ in mm): what a perfect rig would report.
pub fn true_deviation(
    reference: &Isometry3<f64>,
    current: &Isometry3<f64>,
) -> ([f64; 3], [f64; 3]) {
    crate::sim::lasercross_images::true_deviation(reference, current)
}

fn camera_name(screen: ScreenId) -> String {
    format!("virtual camera {screen}")
}

fn camera_info(rig: &VirtualLaserCrossRig, screen: ScreenId, look: &CrossLook) -> CameraInfo {
    let camera = &rig.truth.screens[screen.index()].image_from_screen;
    CameraInfo {
        name: camera_name(screen),
        width: camera.width_px,
        height: camera.height_px,
        bit_depth: look.depth,
    }
}

/// A camera of the virtual laser-cross rig (see [`VirtualLaserCross::cameras`]).
struct LaserCrossCamera {
    rig: VirtualLaserCrossRig,
    look: CrossLook,
    seed: u64,
    screen: ScreenId,
    visit: Arc<Mutex<FixtureVisit>>,
}

impl CameraSource for LaserCrossCamera {
    fn info(&self) -> CameraInfo {
        camera_info(&self.rig, self.screen, &self.look)
    }

    fn grab(&mut self) -> Result<Frame, CameraError> {
        let visit = lock_visit(&self.visit);
        let failed = |message: String| CameraError::Acquisition {
            camera: camera_name(self.screen),
            message,
        };
        let crosses = self
            .rig
            .image_crosses_exact(&visit.meas_from_fixture)
            .map_err(|e| failed(e.to_string()))?;
        // The frame seed of the workbench's laser-cross panel since it
        // began: rig seed × 1000 + visit.
        let frame_seed = self.seed.wrapping_mul(1000).wrapping_add(visit.index);
        let scene = cross_scene(
            &self.rig,
            self.screen,
            &crosses[self.screen.index()],
            &self.look,
            frame_seed,
        );
        let image = render_cross(&scene).map_err(|e| failed(e.to_string()))?;
        Ok(Frame {
            image,
            timestamp_s: visit.index as f64 * VISIT_PERIOD_S,
            exposure_us: None,
            gain_db: None,
        })
    }
}

/// A camera of the virtual rig looking at a dot-grid plate (see
/// [`VirtualLaserCross::dot_grid_camera`]).
struct DotGridCamera {
    rig: VirtualLaserCrossRig,
    spec: DotGridSpec,
    seed: u64,
    screen: ScreenId,
}

impl CameraSource for DotGridCamera {
    fn info(&self) -> CameraInfo {
        let camera = &self.rig.truth.screens[self.screen.index()].image_from_screen;
        CameraInfo {
            name: camera_name(self.screen),
            width: camera.width_px,
            height: camera.height_px,
            bit_depth: default_look().depth,
        }
    }

    fn grab(&mut self) -> Result<Frame, CameraError> {
        let grid = render_screen_dot_grid(
            &self.rig,
            self.screen,
            &self.spec,
            &default_look(),
            self.seed,
        )
        .map_err(|e| CameraError::Acquisition {
            camera: camera_name(self.screen),
            message: e.to_string(),
        })?;
        Ok(Frame {
            image: grid.image,
            timestamp_s: 0.0,
            exposure_us: None,
            gain_db: None,
        })
    }
}

#[cfg(test)]
mod image_source_tests {
    use super::*;
    use crate::sim::lasercross_images::render_rig_images;

    #[test]
    fn the_cameras_render_the_images_the_workbench_always_rendered() {
        let fixture = VirtualRig::new(7).laser_cross().unwrap();
        let pose = fixture.move_to_visit(3);
        assert_eq!(pose, PoseScatter::typical(7).pose(3));
        let mut cameras = fixture.cameras();
        let frames: Vec<Frame> = cameras.iter_mut().map(|c| c.grab().unwrap()).collect();
        let rig = VirtualLaserCrossRig::typical(7).unwrap();
        let before = render_rig_images(&rig, &pose, &CrossLook::default(), 7 * 1000 + 3).unwrap();
        for (frame, image) in frames.iter().zip(&before.images) {
            assert_eq!(&frame.image, image);
            assert_eq!(frame.timestamp_s, 3.0);
        }
        let info = cameras[1].info();
        assert_eq!((info.width, info.height), (image_size(&before.images[1])));
        assert_eq!(info.name, "virtual camera p (Y beam)");
        // A clone is a separate fixture: moving it leaves the original.
        let other = fixture.clone();
        other.move_to_visit(9);
        assert_eq!(cameras[0].grab().unwrap().image, before.images[0]);
    }

    fn image_size(image: &GrayImage) -> (u32, u32) {
        (image.width(), image.height())
    }

    #[test]
    fn the_dot_grid_camera_and_the_demo_frames_are_the_renderers_own() {
        let fixture = VirtualRig::new(7).laser_cross().unwrap();
        let spec = DotGridSpec::default();
        let grabbed = fixture
            .dot_grid_camera(ScreenId::Q, &spec)
            .grab()
            .unwrap()
            .image;
        let rig = VirtualLaserCrossRig::typical(7).unwrap();
        let direct = render_screen_dot_grid(&rig, ScreenId::Q, &spec, &default_look(), 7).unwrap();
        assert_eq!(grabbed, direct.image);
        let frame = VirtualRig::new(1).target_frame().unwrap();
        let (image, ellipses) = demo_target_frame(1).unwrap();
        assert_eq!(frame.image, image);
        assert_eq!(frame.targets.len(), ellipses.len());
        assert_eq!(frame.targets[4].center_x_px, ellipses[4].x);
        let cross = VirtualRig::new(1).cross_image(None).unwrap();
        let scene = CrossScene::typical(1);
        assert_eq!(cross.image, render_cross(&scene).unwrap());
        assert_eq!(cross.truth.center_y_px, scene.truth().center_y_px);
    }

    #[test]
    fn bad_render_settings_are_errors() {
        let e = VirtualRig::new(1).cross_image(Some(-1.0)).unwrap_err();
        assert!(matches!(e, VirtualSourceError::Render(_)), "{e}");
        let fixture = VirtualRig::new(7).laser_cross().unwrap();
        let bad = DotGridSpec {
            pitch_mm: f64::NAN,
            ..DotGridSpec::default()
        };
        let e = fixture
            .dot_grid_camera(ScreenId::K, &bad)
            .grab()
            .unwrap_err();
        assert!(e.to_string().contains("virtual camera k"), "{e}");
    }
}
