//! The two robots of the virtual rig, from published parameters.
//!
//! # Universal Robots UR5e
//!
//! Standard DH parameters as published by Universal Robots ("DH parameters
//! for calculations of kinematics and dynamics", universal-robots.com):
//! a = (0, −425, −392.2, 0, 0, 0) mm, d = (162.5, 0, 0, 133.3, 99.7, 99.6) mm,
//! α = (π/2, 0, 0, π/2, −π/2, 0). Joint range ±360° on every joint, payload
//! 5 kg, TCP speed 1 m/s, pose repeatability ±0.03 mm (UR5e data sheet,
//! ISO 9283).
//!
//! # ABB IRB 2600-12/1.65
//!
//! ABB publishes dimensions, not DH tables (product specification
//! 3HAC035960-001). From its drawing: base to axis 2 height 445 mm, axis 2
//! offset 150 mm, upper arm 700 mm, axis 3 to forearm offset 115 mm,
//! forearm 795 mm, axis 5 to flange 85 mm. The standard DH table here
//! reproduces that geometry (checked in `dh.rs`: at zero the flange is at
//! (1030, 0, 1260) mm pointing +x). Axis ranges: 1 ±180°, 2 −95°..+155°,
//! 3 −180°..+75°, 4 ±400°, 5 ±120°, 6 ±400°; payload 12 kg; pose
//! repeatability RP = 0.04 mm (data sheet). The maximum TCP speed is not a
//! data-sheet value; 2000 mm/s is this rig's assumption.
//!
//! The working centre and home joints are the virtual rig's choices for the
//! "part of the workspace with the greatest anticipated use": in front of
//! the robot, at about 60 % of the reach, tool pointing down.

use std::f64::consts::FRAC_PI_2;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::dh::{DhJoint, DhModel, Joints};

/// A robot model with its data-sheet figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSpec {
    /// Maker and model.
    pub name: String,
    /// Nominal kinematics.
    pub model: DhModel,
    /// Joints near the working centre with the tool down (the start of IK).
    pub home_joints_rad: Joints,
    /// Centre of the frequently used part of the workspace (mm, base frame).
    pub working_centre_mm: Vector3<f64>,
    /// Test tool orientation a, b, c (deg): tool z pointing down.
    pub test_orientation_abc_deg: Vector3<f64>,
    /// Rated payload (kg).
    pub rated_payload_kg: f64,
    /// Maximum TCP speed (mm/s).
    pub max_speed_mm_s: f64,
    /// Data-sheet pose repeatability RP (mm).
    pub datasheet_rp_mm: f64,
}

fn joint(theta0_deg: f64, d_mm: f64, a_mm: f64, alpha: f64, min_deg: f64, max_deg: f64) -> DhJoint {
    DhJoint {
        theta_offset_rad: theta0_deg.to_radians(),
        d_mm,
        a_mm,
        alpha_rad: alpha,
        min_rad: min_deg.to_radians(),
        max_rad: max_deg.to_radians(),
    }
}

/// Universal Robots UR5e.
pub fn ur5e() -> RobotSpec {
    let r = 360.0;
    RobotSpec {
        name: "Universal Robots UR5e".into(),
        model: DhModel {
            joints: [
                joint(0.0, 162.5, 0.0, FRAC_PI_2, -r, r),
                joint(0.0, 0.0, -425.0, 0.0, -r, r),
                joint(0.0, 0.0, -392.2, 0.0, -r, r),
                joint(0.0, 133.3, 0.0, FRAC_PI_2, -r, r),
                joint(0.0, 99.7, 0.0, -FRAC_PI_2, -r, r),
                joint(0.0, 99.6, 0.0, 0.0, -r, r),
            ],
        },
        home_joints_rad: [0.0, -90f64, 90.0, -90.0, -90.0, 0.0].map(f64::to_radians),
        working_centre_mm: Vector3::new(-450.0, -150.0, 350.0),
        test_orientation_abc_deg: Vector3::new(180.0, 0.0, 0.0),
        rated_payload_kg: 5.0,
        max_speed_mm_s: 1000.0,
        datasheet_rp_mm: 0.03,
    }
}

/// ABB IRB 2600-12/1.65.
pub fn irb2600() -> RobotSpec {
    RobotSpec {
        name: "ABB IRB 2600-12/1.65".into(),
        model: DhModel {
            joints: [
                joint(0.0, 445.0, 150.0, -FRAC_PI_2, -180.0, 180.0),
                joint(-90.0, 0.0, 700.0, 0.0, -95.0, 155.0),
                joint(0.0, 0.0, 115.0, -FRAC_PI_2, -180.0, 75.0),
                joint(0.0, 795.0, 0.0, FRAC_PI_2, -400.0, 400.0),
                joint(0.0, 0.0, 0.0, -FRAC_PI_2, -120.0, 120.0),
                joint(0.0, 85.0, 0.0, 0.0, -400.0, 400.0),
            ],
        },
        home_joints_rad: [0.0, 0.0, 0.0, 0.0, FRAC_PI_2, 0.0],
        working_centre_mm: Vector3::new(950.0, 0.0, 850.0),
        test_orientation_abc_deg: Vector3::new(180.0, 0.0, 0.0),
        rated_payload_kg: 12.0,
        max_speed_mm_s: 2000.0,
        datasheet_rp_mm: 0.04,
    }
}

/// Both models, for pickers.
pub fn all() -> Vec<RobotSpec> {
    vec![irb2600(), ur5e()]
}
