//! Calibration stations: one robot pose and one measured pose each, and the
//! checks every solver relies on.
//!
//! A station i pairs `base_from_flange_i` (what the robot controller
//! reports) with `meas_from_target_i` (what the tracker or stereo system
//! measures). With the unknowns X = `flange_from_target` and
//! Y = `meas_from_base` the model is (FORMATS.md, seed 001 §4.1)
//!
//! meas_from_target_i = Y · base_from_flange_i · X.
//!
//! Checked here, each failure naming the station's row: finite numbers,
//! unit quaternions (a norm off by more than 1e-6 is an error, as in
//! FORMATS.md), translations below 1e9 mm, at least three stations, and no station repeated exactly
//! (the same robot and measured pose twice adds no information and usually
//! means a copied row). Duplicates are found by sorting, O(n log n).
use nalgebra::Isometry3;

use super::HandEyeError;
use crate::pipeline::geometry::pose::QUATERNION_NORM_TOLERANCE;

/// Fewest stations that can determine X and Y (two independent relative
/// motions need three stations).
pub const MIN_STATIONS: usize = 3;

/// Largest accepted translation length (mm).
pub const MAX_TRANSLATION_MM: f64 = 1e9;

/// One calibration station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Station {
    /// The row that names this station in messages: the 1-based CSV line
    /// (header = line 1) for file input, or the 1-based index otherwise.
    pub row: u64,
    /// `T_base<-flange`, the robot's reported flange pose (mm).
    pub base_from_flange: Isometry3<f64>,
    /// `T_meas<-target`, the measured target pose (mm).
    pub meas_from_target: Isometry3<f64>,
}

/// Pairs robot and measured poses by index (rows numbered 1, 2, …);
/// refuses lists of different lengths.
pub fn stations_from_poses(
    base_from_flange: &[Isometry3<f64>],
    meas_from_target: &[Isometry3<f64>],
) -> Result<Vec<Station>, HandEyeError> {
    if base_from_flange.len() != meas_from_target.len() {
        return Err(HandEyeError::LengthMismatch {
            robot: base_from_flange.len(),
            meas: meas_from_target.len(),
        });
    }
    Ok(base_from_flange
        .iter()
        .zip(meas_from_target)
        .enumerate()
        .map(|(i, (r, m))| Station {
            row: i as u64 + 1,
            base_from_flange: *r,
            meas_from_target: *m,
        })
        .collect())
}

fn check_pose(pose: &Isometry3<f64>, row: u64, which: &'static str) -> Result<(), HandEyeError> {
    let q = pose.rotation.quaternion();
    let t = pose.translation.vector;
    let finite = t.iter().chain(q.coords.iter()).all(|v| v.is_finite());
    if !finite {
        return Err(HandEyeError::NotFinitePose { row, which });
    }
    let norm = q.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(HandEyeError::NotUnitQuaternion { row, which, norm });
    }
    // Products of such numbers would overflow to infinity inside the
    // solvers; no robot cell is a million kilometres wide.
    let norm_mm = t.norm();
    if norm_mm > MAX_TRANSLATION_MM {
        return Err(HandEyeError::ImplausibleTranslation {
            row,
            which,
            norm_mm,
        });
    }
    Ok(())
}

fn bits(pose: &Isometry3<f64>) -> [u64; 7] {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    // +0.0 and −0.0 are the same number.
    let b = |v: f64| (v + 0.0).to_bits();
    [b(t.x), b(t.y), b(t.z), b(q.w), b(q.i), b(q.j), b(q.k)]
}

/// Checks a station set before solving (see the module documentation).
pub fn validate_stations(stations: &[Station]) -> Result<(), HandEyeError> {
    for s in stations {
        check_pose(&s.base_from_flange, s.row, "robot")?;
        check_pose(&s.meas_from_target, s.row, "meas")?;
    }
    if stations.len() < MIN_STATIONS {
        return Err(HandEyeError::TooFewStations {
            found: stations.len(),
        });
    }
    let mut keys: Vec<([u64; 7], [u64; 7], usize)> = stations
        .iter()
        .enumerate()
        .map(|(i, s)| (bits(&s.base_from_flange), bits(&s.meas_from_target), i))
        .collect();
    keys.sort_unstable();
    let mut duplicate: Option<(u64, u64)> = None;
    for w in keys.windows(2) {
        if w[0].0 == w[1].0 && w[0].1 == w[1].1 {
            // Report the later row as the repeat of the earlier one; keep
            // the first such pair in file order.
            let (first, again) = (w[0].2.min(w[1].2), w[0].2.max(w[1].2));
            let pair = (stations[again].row, stations[first].row);
            if duplicate.is_none_or(|d| pair.0 < d.0) {
                duplicate = Some(pair);
            }
        }
    }
    if let Some((row, first_row)) = duplicate {
        return Err(HandEyeError::DuplicateStation { row, first_row });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3};

    fn pose(x: f64, angle: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, 0.0, 0.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(angle, 0.2, 0.0)),
        )
    }

    fn three() -> Vec<Station> {
        stations_from_poses(
            &[pose(0.0, 0.1), pose(1.0, 0.2), pose(2.0, 0.3)],
            &[pose(5.0, 0.1), pose(6.0, 0.2), pose(7.0, 0.3)],
        )
        .unwrap()
    }

    #[test]
    fn a_valid_set_passes_and_rows_are_numbered_from_one() {
        let s = three();
        assert_eq!(s.iter().map(|s| s.row).collect::<Vec<_>>(), vec![1, 2, 3]);
        assert_eq!(validate_stations(&s), Ok(()));
    }

    #[test]
    fn fewer_than_three_stations_are_refused() {
        let s = three();
        assert_eq!(
            validate_stations(&s[..2]),
            Err(HandEyeError::TooFewStations { found: 2 })
        );
    }

    #[test]
    fn mismatched_lists_are_refused() {
        let r = [pose(0.0, 0.1); 3];
        let m = [pose(0.0, 0.1); 2];
        assert_eq!(
            stations_from_poses(&r, &m),
            Err(HandEyeError::LengthMismatch { robot: 3, meas: 2 })
        );
    }

    #[test]
    fn an_absurd_translation_is_named_by_row() {
        let mut s = three();
        s[0].meas_from_target.translation.vector.x = 1e300;
        assert!(matches!(
            validate_stations(&s),
            Err(HandEyeError::ImplausibleTranslation {
                row: 1,
                which: "meas",
                ..
            })
        ));
    }

    #[test]
    fn a_repeated_station_is_named_by_row() {
        let mut s = three();
        s.push(Station { row: 4, ..s[1] });
        assert_eq!(
            validate_stations(&s),
            Err(HandEyeError::DuplicateStation {
                row: 4,
                first_row: 2
            })
        );
    }

    #[test]
    fn nan_and_non_unit_quaternions_are_named_by_row() {
        let mut s = three();
        s[1].meas_from_target.translation.vector.y = f64::NAN;
        assert_eq!(
            validate_stations(&s),
            Err(HandEyeError::NotFinitePose {
                row: 2,
                which: "meas"
            })
        );
        let mut s = three();
        s[2].base_from_flange.rotation =
            UnitQuaternion::new_unchecked(Quaternion::new(1.0, 0.1, 0.0, 0.0));
        match validate_stations(&s) {
            Err(HandEyeError::NotUnitQuaternion { row, which, norm }) => {
                assert_eq!((row, which), (3, "robot"));
                assert!((norm - 1.01f64.sqrt()).abs() < 1e-12);
            }
            other => panic!("expected a non-unit quaternion error, got {other:?}"),
        }
    }
}
