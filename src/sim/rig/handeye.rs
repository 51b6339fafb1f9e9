//! The hand-eye cell of the rig factory (seed 001 §4.1, §4.3): a robot
//! carrying a target set or a 6D probe, seen by the IR stereo system or a
//! laser tracker, with its truth (X, Y), its plan and its devices.

use super::*;
use crate::pipeline::handeye::Station;
use crate::sim::handeye_capture::{
    check_planned, plan_stations, HandEyeCapture, HandEyeCell, MeasuringSystem, Meter, ToolTargets,
};
use crate::sim::stereo_rig::{CentreModel, StereoRigConfig};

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
        let robot = robot_config(model, self.seed)?;
        Ok(VirtualHandEyeCell {
            cell: HandEyeCell::facing_tool(robot, tool.targets(), instrument.system(self.seed)),
            instrument,
        })
    }
}

impl VirtualHandEyeCell {
    /// The cell itself (the drilling cell is built on it).
    pub(super) fn cell(&self) -> &HandEyeCell {
        &self.cell
    }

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
        matches!(self.cell.system, MeasuringSystem::Stereo { .. })
            .then(|| self.cell.tool.layout.len())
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
        let (pose, targets, _) = self.meter.measure(&self.cell, &truth).map_err(|reason| {
            InstrumentError::NoReading {
                instrument: self.name.to_string(),
                message: reason.to_string(),
            }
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
