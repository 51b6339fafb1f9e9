//! ISO 9283 pose characteristics: repeatability, accuracy, drift, and the
//! test-cube planner.
//!
//! Seed 000 ("End-Effector Pose Repeatability Test") measures an ABB
//! IRB 2600 at five points P1–P5, 30 cycles each, and reports per point the
//! position repeatability RPl and the angle repeatabilities RPa, RPb, RPc.
//! The seed describes its numbers as "the radius of the sphere … containing
//! all measured points with a 95 % confidence level"; ISO 9283:1998 §7.2.2
//! defines RP differently (l̄ + 3 S_l). poselab reports the ISO quantity
//! everywhere and the seed's 95 % sphere only as a separately named,
//! clearly labelled alternative ([`repeatability::PointRepeatability::sphere95_mm`]).
//!
//! Files:
//! - [`repeatability`]: barycentre, l_j, l̄, S_l, RP, RPa/RPb/RPc
//!   (ISO 9283 §7.2.2), with wrap-safe angle means;
//! - [`accuracy`]: pose accuracy AP, APa/APb/APc against commanded poses
//!   (ISO 9283 §7.2.1);
//! - [`drift`]: change of the pose characteristics over the run
//!   (after ISO 9283, "drift of pose characteristics");
//! - [`cube`]: the ISO 9283 test cube (clause 6, test conditions) and the P1–P5 cycle plan.
//!
//! Inputs are plain data ([`Attained`]): position in mm and ZYX Euler angles
//! a, b, c in degrees (R = Rz(c) Ry(b) Rx(a), FORMATS.md).

pub mod accuracy;
pub mod cube;
pub mod drift;
pub mod repeatability;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use accuracy::{point_accuracy, PointAccuracy};
pub use cube::{
    plan_test, CubeSize, PlanError, PlannedMove, ReachCheck, TestPlan, TestPlanRequest,
};
pub use drift::{point_drift, DriftWindow, PointDrift};
pub use repeatability::{
    point_repeatability, repeatability, PointRepeatability, RepeatabilityReport,
};

/// One attained pose of a pose point: what the measuring system reported
/// after the robot's `cycle`-th arrival at that point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Attained {
    /// Cycle number, from 1.
    pub cycle: u32,
    /// Attained position x, y, z (mm).
    pub position_mm: Vector3<f64>,
    /// Attained orientation a, b, c (deg), ZYX about fixed X, Y, Z.
    pub abc_deg: Vector3<f64>,
}

/// The attained poses of one pose point, with its label ("P1").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointSamples {
    /// The point's label.
    pub point: String,
    /// Its attained poses in measurement order.
    pub samples: Vec<Attained>,
}

/// Errors of the ISO 9283 statistics.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Iso9283Error {
    /// No pose point at all.
    #[error("no pose points to evaluate")]
    NoPoints,
    /// A point with fewer than two attained poses: S (n − 1 in the
    /// denominator) is undefined.
    #[error("point {point}: {n} cycle(s), at least 2 are needed for a standard deviation")]
    TooFewCycles {
        /// The point's label.
        point: String,
        /// The number of cycles found.
        n: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {point}, cycle {cycle}: {quantity} is not a finite number")]
    NotFinite {
        /// The point's label.
        point: String,
        /// The cycle.
        cycle: u32,
        /// Which coordinate (x, y, z, a, b, c).
        quantity: &'static str,
    },
    /// The same cycle number twice at one point.
    #[error("point {point}: cycle {cycle} appears twice")]
    DuplicateCycle {
        /// The point's label.
        point: String,
        /// The repeated cycle.
        cycle: u32,
    },
    /// Attained angles spread over more than ±90° around their circular
    /// mean: no meaningful mean or repeatability exists (usually a gimbal
    /// lock at b = ±90° or mixed-up columns).
    #[error("point {point}: angle {axis} spreads over more than ±90° around its mean")]
    AngleSpread {
        /// The point's label.
        point: String,
        /// Which angle (a, b, c).
        axis: &'static str,
    },
    /// A parameter outside its range (window size, commanded pose).
    #[error("bad parameter: {0}")]
    BadParameter(String),
}

/// Wraps an angle in degrees to (−180, 180].
pub fn wrap_deg(angle_deg: f64) -> f64 {
    let r = angle_deg.rem_euclid(360.0);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

/// The angle congruent to `angle_deg` (mod 360°) that lies in
/// (reference − 180°, reference + 180°].
pub(crate) fn unwrap_about_deg(angle_deg: f64, reference_deg: f64) -> f64 {
    reference_deg + wrap_deg(angle_deg - reference_deg)
}

/// Checks that every coordinate of every sample is finite, and that no cycle
/// repeats.
pub(crate) fn check_samples(point: &str, samples: &[Attained]) -> Result<(), Iso9283Error> {
    let mut cycles: Vec<u32> = Vec::with_capacity(samples.len());
    for s in samples {
        let values = [
            ("x", s.position_mm.x),
            ("y", s.position_mm.y),
            ("z", s.position_mm.z),
            ("a", s.abc_deg.x),
            ("b", s.abc_deg.y),
            ("c", s.abc_deg.z),
        ];
        if let Some((quantity, _)) = values.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Iso9283Error::NotFinite {
                point: point.to_string(),
                cycle: s.cycle,
                quantity,
            });
        }
        cycles.push(s.cycle);
    }
    cycles.sort_unstable();
    if let Some(w) = cycles.windows(2).find(|w| w[0] == w[1]) {
        return Err(Iso9283Error::DuplicateCycle {
            point: point.to_string(),
            cycle: w[0],
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_keeps_the_half_open_interval() {
        assert_eq!(wrap_deg(180.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-190.0), 170.0);
        assert_eq!(wrap_deg(720.5), 0.5);
        assert_eq!(unwrap_about_deg(-179.0, 179.0), 181.0);
        assert_eq!(unwrap_about_deg(179.0, -179.0), -181.0);
        assert_eq!(unwrap_about_deg(10.0, 0.0), 10.0);
    }
}
