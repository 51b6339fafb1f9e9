//! Relative motions between stations: the A and B of AX = XB.
//!
//! From meas_i = Y · robot_i · X (robot_i = `base_from_flange_i`,
//! meas_i = `meas_from_target_i`) Y cancels between two stations i, j:
//!
//! A = robot_j⁻¹ · robot_i  (a flange motion, in flange frame j),
//! B = meas_j⁻¹ · meas_i    (the same motion of the target, in target frame j),
//! A · X = X · B            (seed 001 eq. 16),
//!
//! and in rotation and translation parts (eq. 17)
//!
//! R_A R_X = R_X R_B,  (R_A − I) t_X = R_X t_B − t_A.
//!
//! The seed writes eq. 16 with A the stereo measurement and B the tracker;
//! here A is always the robot side so that X comes out as
//! `flange_from_target`, the FORMATS.md unknown.
//!
//! Pair selection: consecutive pairs (i, i+1) are the default, n − 1 motions
//! for n stations, linear in n as FORMATS.md requires for 10,000 stations.
//! All pairs (i < j) give n(n−1)/2 motions; they use each station in many
//! equations (better conditioned for few stations) but are quadratic, so
//! they are only used when asked for.
//!
//! A motion whose rotation is small has an ill-defined axis: a noise of σ
//! rad on an angle θ tilts the axis by about σ/θ, and Tsai-type equations
//! divide by sin(θ/2). Such pairs are dropped and counted (OpenCV issue
//! #24871 came from exactly such near-identity pairs). The robot side's
//! angle decides, because it is the commanded one.
use nalgebra::Isometry3;

use super::stations::Station;

/// Most stations accepted with [`PairSelection::AllPairs`] (124,750 pairs):
/// beyond it the quadratic pair count would take minutes and gigabytes.
pub const MAX_ALL_PAIRS_STATIONS: usize = 500;

/// Which station pairs become relative motions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PairSelection {
    /// (i, i+1): n − 1 motions, linear in the number of stations.
    #[default]
    Consecutive,
    /// Every (i, j) with i < j: n(n−1)/2 motions, quadratic — only on request.
    AllPairs,
}

/// One relative motion A X = X B between two stations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeMotion {
    /// A = robot_j⁻¹ robot_i = flange_j_from_base · base_from_flange_i: the
    /// flange motion, from its frame at station i (from) to station j (to).
    pub flange_j_from_flange_i: Isometry3<f64>,
    /// B = meas_j⁻¹ meas_i = target_j_from_meas · meas_from_target_i: the
    /// target motion between the same stations.
    pub target_j_from_target_i: Isometry3<f64>,
    /// Row of station i.
    pub from_row: u64,
    /// Row of station j.
    pub to_row: u64,
}

impl RelativeMotion {
    /// The motion between stations `i` (from) and `j` (to).
    pub fn between(i: &Station, j: &Station) -> Self {
        Self {
            flange_j_from_flange_i: j.base_from_flange.inverse() * i.base_from_flange,
            target_j_from_target_i: j.meas_from_target.inverse() * i.meas_from_target,
            from_row: i.row,
            to_row: j.row,
        }
    }
}

/// The motions kept and how many were dropped for too small a rotation.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionSet {
    /// Motions whose robot rotation is at least the minimum.
    pub motions: Vec<RelativeMotion>,
    /// Pairs dropped for a rotation below the minimum.
    pub dropped: usize,
}

/// Builds the relative motions of `stations` by `selection`, dropping pairs
/// whose robot rotation is below `min_rotation_rad`.
pub fn relative_motions(
    stations: &[Station],
    selection: PairSelection,
    min_rotation_rad: f64,
) -> MotionSet {
    let mut motions = Vec::new();
    let mut dropped = 0;
    let mut add = |i: &Station, j: &Station| {
        let m = RelativeMotion::between(i, j);
        if m.flange_j_from_flange_i.rotation.angle() >= min_rotation_rad {
            motions.push(m);
        } else {
            dropped += 1;
        }
    };
    match selection {
        PairSelection::Consecutive => {
            for w in stations.windows(2) {
                add(&w[0], &w[1]);
            }
        }
        PairSelection::AllPairs => {
            for (k, i) in stations.iter().enumerate() {
                for j in &stations[k + 1..] {
                    add(i, j);
                }
            }
        }
    }
    MotionSet { motions, dropped }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn station(row: u64, angle: f64) -> Station {
        let r = Isometry3::from_parts(
            Translation3::new(row as f64, 0.0, 0.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(angle, 0.0, 0.0)),
        );
        Station {
            row,
            base_from_flange: r,
            meas_from_target: r,
        }
    }

    #[test]
    fn consecutive_and_all_pairs_counts() {
        let s: Vec<_> = (1..=5).map(|k| station(k, 0.1 * k as f64)).collect();
        let c = relative_motions(&s, PairSelection::Consecutive, 0.0);
        assert_eq!((c.motions.len(), c.dropped), (4, 0));
        assert_eq!((c.motions[0].from_row, c.motions[0].to_row), (1, 2));
        let a = relative_motions(&s, PairSelection::AllPairs, 0.0);
        assert_eq!(a.motions.len(), 10);
    }

    #[test]
    fn small_rotations_are_dropped_and_counted() {
        // Angles 0.1, 0.1001, 0.3: the first step rotates 1e-4 rad.
        let s = vec![station(1, 0.1), station(2, 0.1001), station(3, 0.3)];
        let c = relative_motions(&s, PairSelection::Consecutive, 1e-3);
        assert_eq!((c.motions.len(), c.dropped), (1, 1));
    }

    #[test]
    fn the_motion_satisfies_ax_equals_xb() {
        let x = Isometry3::from_parts(
            Translation3::new(10.0, -5.0, 80.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.3, 1.0, -0.2)),
        );
        let y = Isometry3::from_parts(
            Translation3::new(1000.0, 200.0, -300.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(-0.5, 0.1, 2.0)),
        );
        let r1 = Isometry3::from_parts(
            Translation3::new(500.0, 0.0, 400.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 0.2, 0.3)),
        );
        let r2 = Isometry3::from_parts(
            Translation3::new(400.0, 100.0, 450.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(-0.2, 0.4, 0.1)),
        );
        let s = |row, r: Isometry3<f64>| Station {
            row,
            base_from_flange: r,
            meas_from_target: y * r * x,
        };
        let m = RelativeMotion::between(&s(1, r1), &s(2, r2));
        let lhs = (m.flange_j_from_flange_i * x).to_homogeneous();
        let rhs = (x * m.target_j_from_target_i).to_homogeneous();
        assert!((lhs - rhs).norm() < 1e-10, "A X = {lhs}, X B = {rhs}");
    }
}
