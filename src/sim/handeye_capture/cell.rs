//! The hand-eye cell of the virtual rig: the tool with its target layout,
//! the measuring system and where it stands (see [`super`] for the model).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::CaptureError;
use crate::pipeline::geometry::pose::{pose_from_xyz_abc, rotation_from_euler_deg};
use crate::sim::robot::virtual_robot::VirtualRobotConfig;
use crate::sim::stereo_rig::{CentreModel, CircularTarget, StereoRigConfig};

/// The instrument that measures the target frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeasuringSystem {
    /// The virtual IR stereo system observing the tool's circular targets.
    Stereo {
        /// Cameras, distance to the volume centre, pixel noise, seed.
        config: StereoRigConfig,
        /// Which image point the cameras report.
        centre_model: CentreModel,
    },
    /// A laser tracker measuring a 6-DoF probe (the target frame itself).
    Tracker {
        /// Position noise per axis (mm).
        sigma_mm: f64,
        /// Orientation noise per axis (deg).
        sigma_deg: f64,
        /// Distance from the tracker to the volume centre (mm).
        distance_mm: f64,
        /// RNG seed.
        seed: u64,
    },
}

impl MeasuringSystem {
    /// Distance from the measuring frame's origin to the volume centre
    /// (the volume centre is (0, 0, distance) in the measuring frame).
    pub fn distance_mm(&self) -> f64 {
        match self {
            MeasuringSystem::Stereo { config, .. } => config.distance_mm,
            MeasuringSystem::Tracker { distance_mm, .. } => *distance_mm,
        }
    }
}

/// The tool: the true X and the target layout in the target frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolTargets {
    /// True X = `flange_from_target`.
    pub flange_from_target: Isometry3<f64>,
    /// The targets in the target frame (centres, normals, radii); the
    /// layout is known (measured once on a CMM), as the seed assumes.
    pub layout: Vec<CircularTarget>,
}

impl ToolTargets {
    /// The virtual rig's spindle: a plate of [`plate_layout`] targets
    /// 180 mm down the tool and 60 mm to its side, its normal (target z)
    /// along flange y, a couple of degrees off square and turned 25° about
    /// the tool axis, so that a measuring system beside the robot sees it.
    pub fn spindle() -> Self {
        Self {
            flange_from_target: Isometry3::from_parts(
                Translation3::new(12.0, 60.0, 180.0),
                rotation_from_euler_deg(-88.0, 2.0, 25.0),
            ),
            layout: plate_layout(),
        }
    }

    /// A short target plate 60 mm from the flange, facing sideways.
    pub fn short_plate() -> Self {
        Self {
            flange_from_target: Isometry3::from_parts(
                Translation3::new(-5.0, 75.0, 60.0),
                rotation_from_euler_deg(-91.0, -1.0, -60.0),
            ),
            layout: plate_layout(),
        }
    }
}

/// Eight 12 mm targets on a 120 mm plate around the target origin, facing
/// +z of the target frame, alternately raised by 15 mm so that the set is
/// not planar and the ellipses differ slightly in tilt.
pub fn plate_layout() -> Vec<CircularTarget> {
    (0..8)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 8.0 + 0.2;
            let r = if k % 2 == 0 { 60.0 } else { 42.0 };
            let tilt = UnitQuaternion::from_euler_angles(0.12 * a.sin(), 0.12 * a.cos(), 0.0);
            CircularTarget {
                centre_mm: Point3::new(
                    r * a.cos(),
                    r * a.sin(),
                    if k % 2 == 0 { 0.0 } else { 15.0 },
                ),
                normal: tilt * Vector3::z_axis(),
                radius_mm: 6.0,
            }
        })
        .collect()
}

/// Everything a capture needs, with the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct HandEyeCell {
    /// The robot (nominal model, actual twin, scatter, drift, seed).
    pub robot: VirtualRobotConfig,
    /// The tool (true X and target layout).
    pub tool: ToolTargets,
    /// The measuring system.
    pub system: MeasuringSystem,
    /// True Y = `meas_from_base`.
    pub meas_from_base: Isometry3<f64>,
    /// Visible targets needed for a station (at least 3).
    pub min_targets: usize,
    /// Largest angle between a target's normal (or the probe's axis) and
    /// the line of sight at which it is still seen (deg).
    pub max_view_angle_deg: f64,
    /// Path speed of the moves (mm/s).
    pub speed_mm_s: f64,
}

impl HandEyeCell {
    /// A cell with the measuring system set up facing the tool at the
    /// robot's working centre (module documentation), 4 visible targets
    /// needed, 60° view limit, a quarter of the robot's top speed.
    pub fn facing_tool(
        robot: VirtualRobotConfig,
        tool: ToolTargets,
        system: MeasuringSystem,
    ) -> Self {
        let spec = &robot.spec;
        let flange = pose_from_xyz_abc(spec.working_centre_mm, spec.test_orientation_abc_deg);
        let target = flange * tool.flange_from_target;
        let normal = target.rotation * Vector3::z();
        // The measuring frame looks against the target normal; its y axis
        // (image down) is gravity (−z of the base) made perpendicular.
        let z = -normal;
        let down = -Vector3::z() - z * (-z.z);
        let y = if down.norm() > 1e-6 {
            down.normalize()
        } else {
            (Vector3::x() - z * z.x).normalize()
        };
        let x = y.cross(&z);
        let rotation = UnitQuaternion::from_basis_unchecked(&[x, y, z]);
        let origin = target.translation.vector + system.distance_mm() * normal;
        let base_from_meas = Isometry3::from_parts(Translation3::from(origin), rotation);
        let speed_mm_s = 0.25 * spec.max_speed_mm_s;
        Self {
            robot,
            tool,
            system,
            meas_from_base: base_from_meas.inverse(),
            min_targets: 4,
            max_view_angle_deg: 60.0,
            speed_mm_s,
        }
    }

    /// The target's orientation in the measuring frame with the robot at
    /// its working centre: the plan's nominal orientation.
    pub fn nominal_meas_from_target(&self) -> UnitQuaternion<f64> {
        let spec = &self.robot.spec;
        let flange = pose_from_xyz_abc(spec.working_centre_mm, spec.test_orientation_abc_deg);
        (self.meas_from_base * flange * self.tool.flange_from_target).rotation
    }

    pub(super) fn check(&self) -> Result<(), CaptureError> {
        if !(self.max_view_angle_deg.is_finite() && self.max_view_angle_deg >= 0.0) {
            return Err(CaptureError::BadParameter("view angle limit"));
        }
        if !(self.speed_mm_s.is_finite() && self.speed_mm_s > 0.0) {
            return Err(CaptureError::BadParameter("speed"));
        }
        if let MeasuringSystem::Stereo { .. } = self.system {
            if self.min_targets < 3 || self.tool.layout.len() < self.min_targets {
                return Err(CaptureError::TooFewToolTargets {
                    found: self.tool.layout.len(),
                    needed: self.min_targets,
                });
            }
        }
        Ok(())
    }
}
