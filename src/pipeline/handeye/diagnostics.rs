//! Diagnostics before and after solving: is the station set able to
//! determine X and Y, and which stations disagree with the solution.
//!
//! Before solving, from the relative motions (A, B):
//!
//! - **Rotation axes**: the rotation of X about an axis is observable only
//!   through motions about other axes. With the unit robot-motion axes n_i
//!   and the scatter matrix S = Σ n_i n_iᵀ (sign-free) with eigenvalues
//!   λ₁ ≥ λ₂ ≥ λ₃, the *axis spread* atan(√((λ₂+λ₃)/λ₁)) is the RMS angle of
//!   the axes from their principal axis. Zero means parallel axes: X is
//!   then undetermined (refused below 0.05°, warned below 5°).
//! - **Rotation size**: the axis of a motion of angle θ tilts by about σ/θ
//!   under a noise σ; a median motion below 5° is warned.
//! - **Screw congruence**: A and B are the same motion seen in two frames,
//!   so their rotation angles θ and their translations along the screw axis
//!   d = t·n must agree (Chen 1991; the seed's eq. 17 presumes it). A
//!   motion with |θ_A − θ_B| or |d_A − d_B| far above the set's median
//!   points to a wrong station (a swapped row, a lost target).
//!
//! After solving: per-station residuals normalised by robust noise scales
//! (MAD) flag outlier stations by row (normalised residual above
//! [`OUTLIER_THRESHOLD`]).
use std::fmt;

use nalgebra::Matrix3;
use serde::Serialize;

use super::motions::RelativeMotion;
use super::residuals::StationResidual;
use crate::pipeline::robust_stats;

/// Axis spread (deg) below which the axes count as parallel: refused.
pub const PARALLEL_AXES_ERROR_DEG: f64 = 0.05;
/// Axis spread (deg) below which a warning is given.
pub const PARALLEL_AXES_WARNING_DEG: f64 = 5.0;
/// Median motion angle (deg) below which a warning is given.
pub const SMALL_ROTATION_WARNING_DEG: f64 = 5.0;
/// Station count below which a warning is given (solvable, not averaged).
pub const FEW_STATIONS_WARNING: usize = 6;
/// Normalised station residual above which a station is an outlier.
pub const OUTLIER_THRESHOLD: f64 = 3.5;
/// Screw incongruence flagged above this many times the median …
const CONGRUENCE_FACTOR: f64 = 10.0;
/// … and above this absolute floor (deg or mm), so that rounding-level
/// differences of noise-free data are not flagged.
const CONGRUENCE_FLOOR: f64 = 1e-6;

/// Something the user should know about a solvable station set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Warning {
    /// Fewer stations than [`FEW_STATIONS_WARNING`].
    FewStations {
        /// Stations given.
        count: usize,
    },
    /// Pairs dropped for too small a rotation.
    PairsDropped {
        /// Pairs dropped.
        dropped: usize,
        /// Pairs kept.
        kept: usize,
        /// The minimum rotation (deg).
        min_rotation_deg: f64,
    },
    /// The rotation axes of the motions are nearly parallel.
    NearlyParallelAxes {
        /// Axis spread (deg).
        spread_deg: f64,
    },
    /// The motions rotate little.
    SmallRotations {
        /// Median robot motion angle (deg).
        median_deg: f64,
    },
    /// A motion whose robot and measured sides disagree.
    ScrewIncongruence {
        /// Row of the motion's first station.
        from_row: u64,
        /// Row of the motion's second station.
        to_row: u64,
        /// |θ_A − θ_B| (deg).
        angle_diff_deg: f64,
        /// |d_A − d_B| (mm).
        pitch_diff_mm: f64,
    },
    /// Noise components (`eiv`) the stations cannot tell apart; they
    /// share their estimated total equally.
    InseparableNoise {
        /// The components, "robot translation and measurement translation".
        components: String,
    },
    /// A station that does not fit the solution.
    OutlierStation {
        /// The station's row.
        row: u64,
        /// Its normalised residual (1 = typical).
        normalized_residual: f64,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::FewStations { count } => write!(
                f,
                "only {count} stations: the solution is determined but barely averaged (use at least {FEW_STATIONS_WARNING})"
            ),
            Warning::PairsDropped {
                dropped,
                kept,
                min_rotation_deg,
            } => write!(
                f,
                "{dropped} station pairs rotate less than {min_rotation_deg}° and were dropped ({kept} kept)"
            ),
            Warning::NearlyParallelAxes { spread_deg } => write!(
                f,
                "rotation axes nearly parallel (spread {spread_deg:.3}°): the rotation of X about them is poorly determined"
            ),
            Warning::SmallRotations { median_deg } => write!(
                f,
                "small rotations between stations (median {median_deg:.2}°): noise is amplified"
            ),
            Warning::ScrewIncongruence {
                from_row,
                to_row,
                angle_diff_deg,
                pitch_diff_mm,
            } => write!(
                f,
                "rows {from_row}-{to_row}: robot and measured motions disagree (|θA−θB| = {angle_diff_deg:.4}°, |dA−dB| = {pitch_diff_mm:.4} mm)"
            ),
            Warning::InseparableNoise { components } => write!(
                f,
                "eiv: the stations cannot separate the {components} noise (only their sum is determined); each is reported at the fixed ratio 1:1 of variances (give one with --robot-sigma-mm/--meas-sigma-mm etc. to split them)"
            ),
            Warning::OutlierStation {
                row,
                normalized_residual,
            } => write!(
                f,
                "row {row}: outlier station (residual {normalized_residual:.1} times the typical one)"
            ),
        }
    }
}

/// What the motions say about observability, before solving.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotionDiagnostics {
    /// Motions used.
    pub motions: usize,
    /// Axis spread (deg), see the module documentation.
    pub axis_spread_deg: f64,
    /// Median robot rotation angle of the motions (deg).
    pub median_rotation_deg: f64,
    /// Largest |θ_A − θ_B| (deg).
    pub max_angle_diff_deg: f64,
    /// Largest |d_A − d_B| (mm).
    pub max_pitch_diff_mm: f64,
}

/// The median of `v` (`robust_stats.rs`); 0 for no values or a NaN one,
/// which the thresholds below treat as no spread.
fn median_or_zero(mut v: Vec<f64>) -> f64 {
    robust_stats::median(&mut v).unwrap_or(0.0)
}

/// The axis spread (deg) of a set of motions.
pub fn axis_spread_deg(motions: &[RelativeMotion]) -> f64 {
    let s = motions.iter().fold(Matrix3::zeros(), |acc, m| {
        match m.flange_j_from_flange_i.rotation.axis() {
            Some(n) => acc + n.into_inner() * n.into_inner().transpose(),
            None => acc,
        }
    });
    let mut e: Vec<f64> = s.symmetric_eigenvalues().iter().copied().collect();
    e.sort_unstable_by(|a, b| b.total_cmp(a));
    if e[0] <= 0.0 {
        return 0.0;
    }
    ((e[1].max(0.0) + e[2].max(0.0)) / e[0])
        .sqrt()
        .atan()
        .to_degrees()
}

/// The angle (deg) and screw pitch translation d = t·n (mm) of a motion.
fn screw(m: &nalgebra::Isometry3<f64>) -> (f64, f64) {
    let angle = m.rotation.angle();
    let d = m
        .rotation
        .axis()
        .map_or(0.0, |n| m.translation.vector.dot(&n));
    (angle.to_degrees(), d)
}

/// Diagnoses motions; returns the numbers and the warnings about them.
pub fn diagnose_motions(motions: &[RelativeMotion]) -> (MotionDiagnostics, Vec<Warning>) {
    let mut warnings = Vec::new();
    let spread = axis_spread_deg(motions);
    let angles: Vec<f64> = motions
        .iter()
        .map(|m| m.flange_j_from_flange_i.rotation.angle().to_degrees())
        .collect();
    let median_rotation_deg = median_or_zero(angles);
    // Screw congruence. d changes sign with the axis; the axes of A and B
    // are both taken with the quaternion's w ≥ 0 convention of nalgebra's
    // `axis()` (angle in [0, π]), so the signs match.
    let diffs: Vec<(f64, f64)> = motions
        .iter()
        .map(|m| {
            let (ta, da) = screw(&m.flange_j_from_flange_i);
            let (tb, db) = screw(&m.target_j_from_target_i);
            ((ta - tb).abs(), (da - db).abs())
        })
        .collect();
    let med_angle = median_or_zero(diffs.iter().map(|d| d.0).collect());
    let med_pitch = median_or_zero(diffs.iter().map(|d| d.1).collect());
    for (m, (da, dp)) in motions.iter().zip(&diffs) {
        let bad_angle = *da > CONGRUENCE_FACTOR * med_angle && *da > CONGRUENCE_FLOOR;
        let bad_pitch = *dp > CONGRUENCE_FACTOR * med_pitch && *dp > CONGRUENCE_FLOOR;
        if bad_angle || bad_pitch {
            warnings.push(Warning::ScrewIncongruence {
                from_row: m.from_row,
                to_row: m.to_row,
                angle_diff_deg: *da,
                pitch_diff_mm: *dp,
            });
        }
    }
    if spread < PARALLEL_AXES_WARNING_DEG {
        warnings.push(Warning::NearlyParallelAxes { spread_deg: spread });
    }
    if median_rotation_deg < SMALL_ROTATION_WARNING_DEG {
        warnings.push(Warning::SmallRotations {
            median_deg: median_rotation_deg,
        });
    }
    let max_of = |f: fn(&(f64, f64)) -> f64| diffs.iter().map(f).fold(0.0, f64::max);
    (
        MotionDiagnostics {
            motions: motions.len(),
            axis_spread_deg: spread,
            median_rotation_deg,
            max_angle_diff_deg: max_of(|d| d.0),
            max_pitch_diff_mm: max_of(|d| d.1),
        },
        warnings,
    )
}

/// Normalised residual of every station (robust scales, floors 1e-6 mm and
/// 1e-6 deg so that noise-free data has no outliers), flags the outliers in
/// place and returns their warnings.
pub fn flag_outliers(residuals: &mut [StationResidual]) -> Vec<Warning> {
    let t: Vec<f64> = residuals.iter().flat_map(|r| r.translation_mm).collect();
    let a: Vec<f64> = residuals.iter().flat_map(|r| r.rotation_deg).collect();
    // About zero (residuals of a solution); none or a NaN: the floor.
    let mut scratch = Vec::with_capacity(t.len());
    let sigma_mm = robust_stats::mad_sigma_about_zero(&t, &mut scratch)
        .unwrap_or(0.0)
        .max(CONGRUENCE_FLOOR);
    let sigma_deg = robust_stats::mad_sigma_about_zero(&a, &mut scratch)
        .unwrap_or(0.0)
        .max(CONGRUENCE_FLOOR);
    let mut warnings = Vec::new();
    for r in residuals.iter_mut() {
        let u = ((r.distance_mm / sigma_mm).powi(2) + (r.angle_deg / sigma_deg).powi(2)).sqrt()
            / 6f64.sqrt();
        if u > OUTLIER_THRESHOLD {
            r.outlier = true;
            warnings.push(Warning::OutlierStation {
                row: r.row,
                normalized_residual: u,
            });
        }
    }
    warnings
}
