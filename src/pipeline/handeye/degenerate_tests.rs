//! Bad and degenerate input: identical stations, pure translations,
//! parallel rotation axes, small rotation pairs and a corrupted station.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::test_support::{exact_plan, pose_errors};
use super::*;
use crate::sim::handeye_stations::{simulate_stations, StationPlan};

#[test]
fn identical_stations_are_refused_naming_the_row() {
    let sim = simulate_stations(&exact_plan(3, 2)).unwrap();
    let same = vec![
        sim.stations[0],
        Station {
            row: 3,
            ..sim.stations[0]
        },
        Station {
            row: 4,
            ..sim.stations[0]
        },
    ];
    let err = calibrate(&same, Method::Li, &HandEyeOptions::default()).unwrap_err();
    assert_eq!(
        err,
        HandEyeError::DuplicateStation {
            row: 3,
            first_row: 1
        }
    );
    assert!(err.to_string().contains("row 3"), "{err}");
}

#[test]
fn pure_translations_are_refused() {
    let x = StationPlan::default().flange_from_target;
    let y = StationPlan::default().meas_from_base;
    let robot: Vec<_> = (0..5)
        .map(|k| Isometry3::translation(100.0 * k as f64, 20.0 * (k * k) as f64, 5.0))
        .collect();
    let meas: Vec<_> = robot.iter().map(|r| y * r * x).collect();
    let stations = stations_from_poses(&robot, &meas).unwrap();
    for method in Method::ALL {
        let err = calibrate(&stations, method, &HandEyeOptions::default()).unwrap_err();
        assert!(
            matches!(
                err,
                HandEyeError::NoRotation {
                    first_row: 1,
                    last_row: 5,
                    ..
                }
            ),
            "{err}"
        );
    }
}

fn about_one_axis(spread_deg: f64) -> Vec<Station> {
    // Rotations about z (plus a tilt of spread_deg about x on every other
    // station), exact data.
    let plan = StationPlan::default();
    let robot: Vec<_> = (0..8)
        .map(|k| {
            let tilt = if k % 2 == 0 {
                spread_deg.to_radians()
            } else {
                0.0
            };
            Isometry3::from_parts(
                Translation3::new(50.0 * k as f64, 10.0 * k as f64, 500.0),
                UnitQuaternion::from_scaled_axis(Vector3::new(tilt, 0.0, 0.3 * k as f64)),
            )
        })
        .collect();
    let meas: Vec<_> = robot
        .iter()
        .map(|r| plan.meas_from_base * r * plan.flange_from_target)
        .collect();
    stations_from_poses(&robot, &meas).unwrap()
}

#[test]
fn parallel_axes_are_refused_and_nearly_parallel_ones_warned() {
    let err = calibrate(
        &about_one_axis(0.0),
        Method::Park,
        &HandEyeOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, HandEyeError::ParallelAxes { .. }), "{err}");
    let s = calibrate(
        &about_one_axis(1.0),
        Method::Refined,
        &HandEyeOptions::default(),
    )
    .unwrap();
    let spread = s.diagnostics.axis_spread_deg;
    assert!(spread > 0.05 && spread < 5.0, "spread {spread}");
    assert!(
        s.warnings
            .iter()
            .any(|w| matches!(w, Warning::NearlyParallelAxes { .. })),
        "{:?}",
        s.warnings
    );
    // Exact data still gives the exact answer.
    let (t, r) = pose_errors(
        &s.flange_from_target,
        &StationPlan::default().flange_from_target,
    );
    assert!(t < 1e-6 && r < 1e-9, "{t} {r}");
}

#[test]
fn small_rotation_pairs_are_dropped_and_counted() {
    let mut sim = simulate_stations(&exact_plan(10, 3)).unwrap();
    // Station 5 becomes a copy of station 4 moved by 0.1 mm: the pair (4, 5)
    // does not rotate.
    let mut s5 = sim.stations[3];
    s5.row = 5;
    s5.base_from_flange.translation.vector.x += 0.1;
    s5.meas_from_target = sim.meas_from_base * s5.base_from_flange * sim.flange_from_target;
    sim.stations[4] = s5;
    let s = calibrate(&sim.stations, Method::Tsai, &HandEyeOptions::default()).unwrap();
    assert_eq!(s.diagnostics.motions, 8);
    assert!(s.warnings.contains(&Warning::PairsDropped {
        dropped: 1,
        kept: 8,
        min_rotation_deg: 1.0
    }));
}

#[test]
fn a_corrupted_station_is_flagged_by_row_and_refined_resists_it() {
    // 30 stations with 0.02 mm / 0.01° noise; station row 17 has its
    // measured position off by 3 mm (150 sigma).
    let mut sim = simulate_stations(&StationPlan {
        count: 30,
        seed: 5,
        ..StationPlan::default()
    })
    .unwrap();
    sim.stations[16].meas_from_target.translation.vector.y += 3.0;
    let li = calibrate(&sim.stations, Method::Li, &HandEyeOptions::default()).unwrap();
    let refined = calibrate(&sim.stations, Method::Refined, &HandEyeOptions::default()).unwrap();
    let flagged: Vec<u64> = refined
        .stations
        .iter()
        .filter(|r| r.outlier)
        .map(|r| r.row)
        .collect();
    assert_eq!(flagged, vec![17]);
    assert!(refined
        .warnings
        .iter()
        .any(|w| matches!(w, Warning::OutlierStation { row: 17, .. })));
    let (t_li, _) = pose_errors(&li.flange_from_target, &sim.flange_from_target);
    let (t_ref, _) = pose_errors(&refined.flange_from_target, &sim.flange_from_target);
    println!("corrupted station: X error li {t_li:.4} mm, refined {t_ref:.4} mm");
    assert!(t_ref < t_li, "refined {t_ref} vs li {t_li}");
    // Screw congruence names a motion touching row 17 (the 3 mm error
    // shows in d_B only through its component along the motion's axis,
    // so not necessarily in both).
    let incongruent: Vec<(u64, u64)> = refined
        .warnings
        .iter()
        .filter_map(|w| match w {
            Warning::ScrewIncongruence {
                from_row, to_row, ..
            } => Some((*from_row, *to_row)),
            _ => None,
        })
        .collect();
    assert!(
        incongruent.iter().any(|&(a, b)| a == 17 || b == 17),
        "{incongruent:?}"
    );
}
