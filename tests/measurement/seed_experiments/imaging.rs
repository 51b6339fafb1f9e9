//! The rig every experiment uses, calibrated once per test process from
//! rendered images (`workflows::seed_experiments::calibrate_rig`, seed §3.2).

use std::sync::OnceLock;

use poselab::workflows::seed_experiments::{calibrate_rig, no_progress, CalibratedRig};

/// The 5x5x5 grid (400 mm cube at 2 m), the nine-target end effector,
/// point-line, tracker σ 15 µm, sensor noise 1.5 levels; seed 31 (the
/// default report's stream).
pub fn calibrated_rig() -> &'static CalibratedRig {
    static RIG: OnceLock<CalibratedRig> = OnceLock::new();
    RIG.get_or_init(|| calibrate_rig(31, &mut no_progress).expect("the rig calibrates"))
}
