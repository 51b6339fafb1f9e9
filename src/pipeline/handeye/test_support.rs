//! Helpers shared by the hand-eye test files: noise-free station plans and
//! pose distances.

use nalgebra::Isometry3;

use crate::sim::handeye_stations::StationPlan;

/// A plan of `count` stations without measurement noise.
pub(super) fn exact_plan(count: usize, seed: u64) -> StationPlan {
    StationPlan {
        count,
        meas_noise_mm: 0.0,
        meas_noise_rad: 0.0,
        seed,
        ..StationPlan::default()
    }
}

/// Translation and rotation (rad) distances between two poses.
pub(super) fn pose_errors(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}
