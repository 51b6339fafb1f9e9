//! How well a solution (X, Y) explains the data: the seed's e_m over
//! relative motions and the per-station residuals of meas_i = Y robot_i X.
//!
//! **e_m** (seed 001 eq. 18–19): for every relative motion
//! E_i = A_i − X B_i X⁻¹, e_m = (1/N) Σ ‖e_i‖₂. The seed does not say how
//! the 4x4 difference becomes the vector e_i; FORMATS.md fixes it as
//! [x, y, z, rx, ry, rz] in (mm, deg). Here C_i = X B_i X⁻¹ and
//!
//! e_i = [t_A − t_C (mm); rotation vector of R_A R_Cᵀ (deg)],
//!
//! which is zero exactly when E_i is, and for small errors equals the
//! translation part of E_i and the skew part of E_i R_Aᵀ. Like the seed's,
//! it mixes mm and degrees in one norm, so it compares methods on the same
//! data, not calibrations of different rigs.
//!
//! **Per-station residual**: the predicted pose P_i = Y robot_i X against the
//! measured one, translation |t_meas − t_P| (mm, in the measurement frame)
//! and the angle of R_meas R_Pᵀ (deg). `rms_mm` and `rms_deg` are their root
//! mean squares. These use both X and Y, so they also show a poor Y that
//! e_m (which only involves X) cannot see.
use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

use super::motions::RelativeMotion;
use super::stations::Station;

/// The summary of FORMATS.md's `residual` object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ResidualSummary {
    /// Seed eq. 19: mean of ‖e_i‖ over relative motions (mm and deg mixed).
    pub e_m: f64,
    /// RMS of the per-station translation residuals (mm).
    pub rms_mm: f64,
    /// RMS of the per-station rotation residuals (deg).
    pub rms_deg: f64,
}

/// One station's residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StationResidual {
    /// The station's row.
    pub row: u64,
    /// Translation residual t_meas − t_pred in the measurement frame (mm).
    pub translation_mm: [f64; 3],
    /// Rotation residual: rotation vector of R_meas R_predᵀ (deg).
    pub rotation_deg: [f64; 3],
    /// |translation_mm|.
    pub distance_mm: f64,
    /// |rotation_deg|.
    pub angle_deg: f64,
    /// Whether the station is an outlier (see `diagnostics`).
    pub outlier: bool,
}

/// e_i of one motion (mm, deg).
pub fn motion_error(motion: &RelativeMotion, flange_from_target: &Isometry3<f64>) -> [f64; 6] {
    let c = flange_from_target * motion.target_j_from_target_i * flange_from_target.inverse();
    let dt = motion.flange_j_from_flange_i.translation.vector - c.translation.vector;
    let dr = (motion.flange_j_from_flange_i.rotation * c.rotation.inverse()).scaled_axis() * 180.0
        / std::f64::consts::PI;
    [dt.x, dt.y, dt.z, dr.x, dr.y, dr.z]
}

/// Seed eq. 19: the mean of ‖e_i‖ over `motions` (0 for none).
pub fn e_m(motions: &[RelativeMotion], flange_from_target: &Isometry3<f64>) -> f64 {
    if motions.is_empty() {
        return 0.0;
    }
    let sum: f64 = motions
        .iter()
        .map(|m| {
            motion_error(m, flange_from_target)
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
        })
        .sum();
    sum / motions.len() as f64
}

/// The residual of one station under (X, Y).
pub fn station_residual(
    station: &Station,
    flange_from_target: &Isometry3<f64>,
    meas_from_base: &Isometry3<f64>,
) -> StationResidual {
    let predicted = meas_from_base * station.base_from_flange * flange_from_target;
    let dt: Vector3<f64> =
        station.meas_from_target.translation.vector - predicted.translation.vector;
    let dr = (station.meas_from_target.rotation * predicted.rotation.inverse()).scaled_axis()
        * (180.0 / std::f64::consts::PI);
    StationResidual {
        row: station.row,
        translation_mm: [dt.x, dt.y, dt.z],
        rotation_deg: [dr.x, dr.y, dr.z],
        distance_mm: dt.norm(),
        angle_deg: dr.norm(),
        outlier: false,
    }
}

/// Per-station residuals and the summary.
pub fn evaluate(
    stations: &[Station],
    motions: &[RelativeMotion],
    flange_from_target: &Isometry3<f64>,
    meas_from_base: &Isometry3<f64>,
) -> (ResidualSummary, Vec<StationResidual>) {
    let per: Vec<StationResidual> = stations
        .iter()
        .map(|s| station_residual(s, flange_from_target, meas_from_base))
        .collect();
    let n = per.len().max(1) as f64;
    let rms_mm = (per.iter().map(|r| r.distance_mm.powi(2)).sum::<f64>() / n).sqrt();
    let rms_deg = (per.iter().map(|r| r.angle_deg.powi(2)).sum::<f64>() / n).sqrt();
    (
        ResidualSummary {
            e_m: e_m(motions, flange_from_target),
            rms_mm,
            rms_deg,
        },
        per,
    )
}
