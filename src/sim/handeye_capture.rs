//! Hand-eye capture on the virtual rig: the DH robot moves to each planned
//! station and the virtual measuring system measures the tool's target
//! frame, as a real capture would (seed 001 §4.1, §4.3).
//!
//! # The cell
//!
//! A [`HandEyeCell`] holds the truth a real cell hides: X =
//! `flange_from_target` (where the target set sits on the flange), Y =
//! `meas_from_base` (where the robot stands in the measuring frame), the
//! robot's actual kinematics ([`VirtualRobot`]: joint zero, link and twist
//! errors of the "actual twin", a fresh joint scatter per move, thermal
//! growth) and the measuring system ([`MeasuringSystem`]).
//! [`HandEyeCell::facing_tool`] sets the measuring system up the way one
//! would in a cell: looking at the tool's targets along their normal, with
//! the target set at the centre of the measurement volume when the robot
//! is at its working centre, image "down" as close to gravity as the line
//! of sight allows.
//!
//! # One station
//!
//! 1. The plan gives the target pose meas_i wanted in the measuring
//!    frame (uniform in the volume, ±spread about the facing orientation:
//!    [`crate::sim::handeye_stations`], noise-free). The commanded flange
//!    pose is Y⁻¹ meas_i X⁻¹.
//! 2. The robot solves it by IK on its *nominal* model
//!    ([`crate::sim::robot::dh::DhModel::inverse`]), moves, and attains the
//!    commanded joints plus its scatter on its *actual* model. The
//!    controller reports the nominal forward kinematics of the commanded
//!    joints — that is the station's `base_from_flange`, which differs from
//!    the true flange pose by the robot's accuracy and repeatability errors.
//! 3. The target frame truly sits at Y · actual_flange · X. With the stereo
//!    system, each target of the known layout (centre, normal, radius in
//!    the target frame) is observed by both cameras
//!    ([`VirtualStereoRig::observe`]: the circle's image centre, or its
//!    projected centre, plus Gaussian pixel noise), triangulated
//!    ([`triangulate_point`]) and the set's pose fitted to the layout by
//!    the SVD rigid transform ([`target_set_pose`]) — the measured
//!    `meas_from_target`. With the tracker, the 6-DoF probe's pose is
//!    measured with the tracker's noise ([`LaserTracker::measure_pose`]).
//!
//! # What is not seen
//!
//! A target counts as visible when it is inside both images, faces both
//! cameras, and its normal is within `max_view_angle_deg` of both lines
//! of sight (a retro-reflector's return collapses at grazing angles). A
//! station with fewer than `min_targets` visible targets, an unreachable
//! command, visible targets that do not fix a pose (collinear) or a probe
//! turned away from the tracker is *skipped*: reported with its
//! [`SkipReason`] and never turned into a station.
//!
//! Everything is seeded (ChaCha8 in the robot, the stereo system, the
//! tracker and the plan) and deterministic.

mod cell;

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use thiserror::Error;

pub use cell::{plate_layout, HandEyeCell, MeasuringSystem, ToolTargets};

use crate::devices::{Robot, RobotError};
use crate::pipeline::geometry::target_set_pose::target_set_pose;
use crate::pipeline::geometry::triangulation::triangulate_point;
use crate::pipeline::handeye::Station;
use crate::sim::handeye_stations::{simulate_stations, StationPlan};
use crate::sim::robot::virtual_robot::{
    ThermalDrift, TwinErrors, VirtualRobot, VirtualRobotConfig,
};
use crate::sim::stereo_rig::{
    CentreModel, CircularTarget, LaserTracker, SimError, StereoRigConfig, VirtualStereoRig,
};

/// Errors that stop a capture before it starts.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CaptureError {
    /// A negative or non-finite setting (or a speed or distance of 0).
    #[error("{0} must be a finite, non-negative number (positive for a speed or distance)")]
    BadParameter(&'static str),
    /// The tool carries too few targets to define a pose.
    #[error("the tool carries {found} targets and needs {needed} visible per station; at least 3 are needed for a pose")]
    TooFewToolTargets {
        /// Targets on the tool.
        found: usize,
        /// Visible targets required per station.
        needed: usize,
    },
    /// The virtual robot refused its configuration.
    #[error("virtual robot: {0}")]
    Robot(RobotError),
    /// The virtual stereo system refused its configuration.
    #[error("virtual stereo system: {0}")]
    Stereo(SimError),
}

/// Why a planned station gives no measured pose.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SkipReason {
    /// The robot cannot reach the commanded flange pose.
    #[error("unreachable: {0}")]
    Unreachable(RobotError),
    /// Too few targets visible to both cameras.
    #[error("only {visible} of {total} targets visible to both cameras ({needed} needed)")]
    TooFewTargets {
        /// Targets visible to both cameras.
        visible: usize,
        /// Targets on the tool.
        total: usize,
        /// Targets needed.
        needed: usize,
    },
    /// The visible targets do not determine a pose.
    #[error("the visible targets do not determine a pose: {0}")]
    NoPose(String),
    /// The 6-DoF probe faces away from the tracker.
    #[error("the 6-DoF probe is {angle_deg:.1}° off the tracker's line of sight (limit {limit_deg:.0}°)")]
    ProbeTurnedAway {
        /// Angle between the probe's axis and the line of sight (deg).
        angle_deg: f64,
        /// The limit (deg).
        limit_deg: f64,
    },
}

/// What to capture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CapturePlan {
    /// Number of stations.
    pub count: usize,
    /// Each Euler angle uniform in ±this about the facing orientation (deg).
    pub orientation_spread_deg: f64,
    /// Half extents of the measurement volume box (mm, measuring frame).
    pub volume_half_extent_mm: Vector3<f64>,
    /// Seed of the plan.
    pub seed: u64,
}

/// A planned station: where the target should be and the flange command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStation {
    /// The station's row (1-based plan index).
    pub row: u64,
    /// Planned target pose in the measuring frame.
    pub meas_from_target: Isometry3<f64>,
    /// Commanded flange pose Y⁻¹ · meas · X⁻¹.
    pub base_from_flange: Isometry3<f64>,
}

impl PlannedStation {
    /// The noise-free station the plan stands for (what an exact robot and
    /// measuring system would give).
    pub fn as_station(&self) -> Station {
        Station {
            row: self.row,
            base_from_flange: self.base_from_flange,
            meas_from_target: self.meas_from_target,
        }
    }
}

/// The plan's stations (noise-free, from the cell's X and Y).
pub fn plan_stations(
    cell: &HandEyeCell,
    plan: &CapturePlan,
) -> Result<Vec<PlannedStation>, CaptureError> {
    let d = cell.system.distance_mm();
    if !(d.is_finite() && d > 0.0) {
        return Err(CaptureError::BadParameter("measuring distance"));
    }
    let sim = simulate_stations(&StationPlan {
        count: plan.count,
        orientation_spread_deg: plan.orientation_spread_deg,
        volume_center_mm: Vector3::new(0.0, 0.0, d),
        volume_half_extent_mm: plan.volume_half_extent_mm,
        nominal_meas_from_target: cell.nominal_meas_from_target(),
        flange_from_target: cell.tool.flange_from_target,
        meas_from_base: cell.meas_from_base,
        meas_noise_mm: 0.0,
        meas_noise_rad: 0.0,
        robot_noise_mm: 0.0,
        robot_noise_rad: 0.0,
        seed: plan.seed,
    })
    .map_err(|e| match e {
        crate::sim::handeye_stations::SimStationsError::BadParameter(name) => {
            CaptureError::BadParameter(name)
        }
    })?;
    Ok(sim
        .stations
        .iter()
        .map(|s| PlannedStation {
            row: s.row,
            meas_from_target: s.meas_from_target,
            base_from_flange: s.base_from_flange,
        })
        .collect())
}

/// One captured station with what only the simulator knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CapturedStation {
    /// Reported flange pose and measured target pose.
    pub station: Station,
    /// Targets used for the pose (`None` for the tracker's probe).
    pub visible_targets: Option<usize>,
    /// RMS of the rigid fit of the layout (mm; `None` for the tracker).
    pub fit_rms_mm: Option<f64>,
    /// Where the flange really was.
    pub true_base_from_flange: Isometry3<f64>,
    /// Where the target frame really was in the measuring frame.
    pub true_meas_from_target: Isometry3<f64>,
}

/// The outcome of one planned station.
#[derive(Debug, Clone, PartialEq)]
pub struct StationOutcome {
    /// The planned station's row.
    pub row: u64,
    /// The captured station, or why it was skipped.
    pub result: Result<CapturedStation, SkipReason>,
}

/// What one measurement of the target frame gives: the measured pose, the
/// targets used (`None` for the tracker's probe) and the fit RMS (mm).
pub(crate) type TargetMeasurement = (Isometry3<f64>, Option<usize>, Option<f64>);

/// The cell's measuring system, switched on.
pub(crate) enum Meter {
    Stereo(VirtualStereoRig, CentreModel),
    Tracker(LaserTracker),
}

impl Meter {
    /// Switches the cell's measuring system on.
    pub(crate) fn new(cell: &HandEyeCell) -> Result<Self, CaptureError> {
        Ok(match cell.system {
            MeasuringSystem::Stereo {
                config,
                centre_model,
            } => Meter::Stereo(
                VirtualStereoRig::new(config).map_err(CaptureError::Stereo)?,
                centre_model,
            ),
            MeasuringSystem::Tracker {
                sigma_mm,
                sigma_deg,
                seed,
                ..
            } => {
                if !(sigma_mm.is_finite()
                    && sigma_mm >= 0.0
                    && sigma_deg.is_finite()
                    && sigma_deg >= 0.0)
                {
                    return Err(CaptureError::BadParameter("tracker noise"));
                }
                Meter::Tracker(LaserTracker::new(sigma_mm, sigma_deg, seed))
            }
        })
    }

    /// Measures the target frame at its true pose `truth` (measuring
    /// frame): (measured pose, targets used, fit RMS mm).
    pub(crate) fn measure(
        &mut self,
        cell: &HandEyeCell,
        truth: &Isometry3<f64>,
    ) -> Result<TargetMeasurement, SkipReason> {
        match self {
            Meter::Stereo(rig, model) => {
                let (pose, n, rms) = measure_target_set(cell, rig, *model, truth)?;
                Ok((pose, Some(n), Some(rms)))
            }
            Meter::Tracker(tracker) => {
                let to_tracker = -truth.translation.vector;
                let axis = truth.rotation * Vector3::z();
                let angle_deg = axis.angle(&to_tracker).to_degrees();
                if angle_deg > cell.max_view_angle_deg {
                    return Err(SkipReason::ProbeTurnedAway {
                        angle_deg,
                        limit_deg: cell.max_view_angle_deg,
                    });
                }
                Ok((tracker.measure_pose(truth), None, None))
            }
        }
    }
}

/// A capture in progress: an iterator over the planned stations' outcomes.
pub struct HandEyeCapture {
    cell: HandEyeCell,
    robot: VirtualRobot,
    meter: Meter,
    planned: Vec<PlannedStation>,
    next: usize,
}

impl HandEyeCapture {
    /// Plans the stations and switches the robot and measuring system on.
    pub fn new(cell: HandEyeCell, plan: &CapturePlan) -> Result<Self, CaptureError> {
        cell.check()?;
        let planned = plan_stations(&cell, plan)?;
        let robot = VirtualRobot::new(cell.robot.clone()).map_err(CaptureError::Robot)?;
        let meter = Meter::new(&cell)?;
        Ok(Self {
            cell,
            robot,
            meter,
            planned,
            next: 0,
        })
    }

    /// The planned stations.
    pub fn planned(&self) -> &[PlannedStation] {
        &self.planned
    }

    /// The cell (with its truth).
    pub fn cell(&self) -> &HandEyeCell {
        &self.cell
    }

    fn capture(&mut self, planned: &PlannedStation) -> Result<CapturedStation, SkipReason> {
        self.robot
            .move_absolute(&planned.base_from_flange, self.cell.speed_mm_s)
            .map_err(SkipReason::Unreachable)?;
        let reported = self.robot.flange_pose();
        let actual = self.robot.actual_flange_pose();
        let truth = self.cell.meas_from_base * actual * self.cell.tool.flange_from_target;
        let (measured, visible, rms) = self.meter.measure(&self.cell, &truth)?;
        Ok(CapturedStation {
            station: Station {
                row: planned.row,
                base_from_flange: reported,
                meas_from_target: measured,
            },
            visible_targets: visible,
            fit_rms_mm: rms,
            true_base_from_flange: actual,
            true_meas_from_target: truth,
        })
    }
}

impl Iterator for HandEyeCapture {
    type Item = StationOutcome;

    /// Moves to the next planned station and measures it.
    fn next(&mut self) -> Option<StationOutcome> {
        let planned = *self.planned.get(self.next)?;
        self.next += 1;
        Some(StationOutcome {
            row: planned.row,
            result: self.capture(&planned),
        })
    }
}

/// The targets of the layout placed at `meas_from_target` (measuring frame).
fn placed(layout: &[CircularTarget], meas_from_target: &Isometry3<f64>) -> Vec<CircularTarget> {
    layout
        .iter()
        .map(|t| CircularTarget {
            centre_mm: meas_from_target * t.centre_mm,
            normal: Unit::new_unchecked(meas_from_target.rotation * t.normal.into_inner()),
            radius_mm: t.radius_mm,
        })
        .collect()
}

/// Whether both cameras see the target within the view-angle limit.
fn visible(
    rig: &VirtualStereoRig,
    target: &CircularTarget,
    model: CentreModel,
    max_angle_deg: f64,
) -> bool {
    let cos_limit = max_angle_deg.to_radians().cos();
    (0..rig.cameras.len()).all(|k| {
        let to_camera = rig.cameras[k].rig_from_camera.translation.vector - target.centre_mm.coords;
        rig.image_point(k, target, model).is_some()
            && target.normal.dot(&to_camera) >= cos_limit * to_camera.norm()
    })
}

/// Observes, triangulates and fits the target set at its true pose:
/// (measured pose, targets used, fit RMS mm).
fn measure_target_set(
    cell: &HandEyeCell,
    rig: &mut VirtualStereoRig,
    model: CentreModel,
    truth: &Isometry3<f64>,
) -> Result<(Isometry3<f64>, usize, f64), SkipReason> {
    let layout = &cell.tool.layout;
    let (seen_layout, seen): (Vec<Point3<f64>>, Vec<CircularTarget>) = layout
        .iter()
        .zip(placed(layout, truth))
        .filter(|(_, t)| visible(rig, t, model, cell.max_view_angle_deg))
        .map(|(l, t)| (l.centre_mm, t))
        .unzip();
    if seen.len() < cell.min_targets {
        return Err(SkipReason::TooFewTargets {
            visible: seen.len(),
            total: layout.len(),
            needed: cell.min_targets,
        });
    }
    let pixels = rig
        .observe(&seen, model)
        .map_err(|e| SkipReason::NoPose(e.to_string()))?;
    let points = pixels
        .iter()
        .map(|uv| {
            triangulate_point(&rig.cameras, uv)
                .map(|t| t.point_mm)
                .map_err(|e| SkipReason::NoPose(e.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let fit = target_set_pose(&seen_layout, &points, None)
        .map_err(|e| SkipReason::NoPose(e.to_string()))?;
    Ok((fit.rig_from_target, seen.len(), fit.fit.rms_mm))
}

/// The cell of the comparison station sets (`examples/handeye_station_sets.rs`,
/// the pipeline's rig comparison tests): the virtual IRB 2600 with seed
/// `seed`, with its actual twin's geometric errors and thermal drift if
/// `robot_errors`, otherwise with its repeatability scatter only (as a
/// kinematically calibrated arm); the stereo system (seeded from `seed`)
/// with ellipse-centre targets; the spindle's eight targets.
pub fn spindle_stereo_cell(seed: u64, robot_errors: bool) -> HandEyeCell {
    let mut robot = VirtualRobotConfig::irb2600(seed);
    if !robot_errors {
        robot.twin = TwinErrors {
            joint_offset_sigma_rad: 0.0,
            link_sigma_mm: 0.0,
            twist_sigma_rad: 0.0,
        };
        robot.thermal = ThermalDrift::none();
    }
    HandEyeCell::facing_tool(
        robot,
        ToolTargets::spindle(),
        MeasuringSystem::Stereo {
            config: StereoRigConfig {
                seed: seed ^ 0x5354_4552_454f,
                ..StereoRigConfig::default()
            },
            centre_model: CentreModel::EllipseCentre,
        },
    )
}

/// Runs a whole capture: the measured stations and how many planned ones
/// were skipped.
pub fn capture_stations(
    cell: HandEyeCell,
    plan: &CapturePlan,
) -> Result<(Vec<Station>, usize), CaptureError> {
    let mut stations = Vec::new();
    let mut skipped = 0;
    for outcome in HandEyeCapture::new(cell, plan)? {
        match outcome.result {
            Ok(c) => stations.push(c.station),
            Err(_) => skipped += 1,
        }
    }
    Ok((stations, skipped))
}

/// The nominal outcome of a planned station, before any move: whether the
/// nominal robot reaches it from its home joints and how many targets the
/// measuring system would see there (for the plan's diagnostics).
pub fn check_planned(
    cell: &HandEyeCell,
    planned: &PlannedStation,
) -> Result<Option<usize>, SkipReason> {
    let spec = &cell.robot.spec;
    spec.model
        .inverse(&planned.base_from_flange, &spec.home_joints_rad)
        .map_err(SkipReason::Unreachable)?;
    match cell.system {
        MeasuringSystem::Stereo {
            config,
            centre_model,
        } => {
            let rig =
                VirtualStereoRig::new(config).map_err(|e| SkipReason::NoPose(e.to_string()))?;
            let n = placed(&cell.tool.layout, &planned.meas_from_target)
                .iter()
                .filter(|t| visible(&rig, t, centre_model, cell.max_view_angle_deg))
                .count();
            if n < cell.min_targets {
                return Err(SkipReason::TooFewTargets {
                    visible: n,
                    total: cell.tool.layout.len(),
                    needed: cell.min_targets,
                });
            }
            Ok(Some(n))
        }
        MeasuringSystem::Tracker { .. } => {
            let axis = planned.meas_from_target.rotation * Vector3::z();
            let angle_deg = axis
                .angle(&(-planned.meas_from_target.translation.vector))
                .to_degrees();
            if angle_deg > cell.max_view_angle_deg {
                return Err(SkipReason::ProbeTurnedAway {
                    angle_deg,
                    limit_deg: cell.max_view_angle_deg,
                });
            }
            Ok(None)
        }
    }
}

#[cfg(test)]
mod tests;
