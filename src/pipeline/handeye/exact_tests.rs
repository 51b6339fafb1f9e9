//! Every method on noise-free stations (recovered to 1e-9) and the
//! all-pairs motion selection.

use super::test_support::{exact_plan, pose_errors};
use super::*;
use crate::sim::handeye_stations::simulate_stations;

#[test]
fn every_method_recovers_exact_x_and_y_to_1e_9() {
    // Exact data at the scale of a real cell (Y ~ 3.4 m): the linear
    // methods are exact up to rounding, ~1e-16 x 3000 mm x condition.
    for seed in 1..=5 {
        let sim = simulate_stations(&exact_plan(20, seed)).unwrap();
        for method in Method::ALL {
            let s = calibrate(&sim.stations, method, &HandEyeOptions::default())
                .unwrap_or_else(|e| panic!("{} failed: {e}", method.name()));
            let (tx, rx) = pose_errors(&s.flange_from_target, &sim.flange_from_target);
            let (ty, ry) = pose_errors(&s.meas_from_base, &sim.meas_from_base);
            assert!(
                tx < 1e-9 && rx < 1e-9 && ty < 1e-9 && ry < 1e-9,
                "{} seed {seed}: X {tx:e} mm {rx:e} rad, Y {ty:e} mm {ry:e} rad",
                method.name()
            );
            assert!(
                s.residual.e_m < 1e-9,
                "{}: e_m {}",
                method.name(),
                s.residual.e_m
            );
            assert!(s.stations.iter().all(|r| !r.outlier));
        }
    }
}

#[test]
fn all_pairs_of_too_many_stations_are_refused() {
    let sim = simulate_stations(&exact_plan(501, 4)).unwrap();
    let options = HandEyeOptions {
        pairs: PairSelection::AllPairs,
        ..HandEyeOptions::default()
    };
    let err = calibrate(&sim.stations, Method::Tsai, &options).unwrap_err();
    assert_eq!(
        err,
        HandEyeError::TooManyPairs {
            stations: 501,
            pairs: 125_250,
            max: 500
        }
    );
}

#[test]
fn all_pairs_selection_is_exact_too() {
    let sim = simulate_stations(&exact_plan(8, 9)).unwrap();
    let options = HandEyeOptions {
        pairs: PairSelection::AllPairs,
        ..HandEyeOptions::default()
    };
    for method in Method::ALL {
        let s = calibrate(&sim.stations, method, &options).unwrap();
        let (tx, rx) = pose_errors(&s.flange_from_target, &sim.flange_from_target);
        assert!(
            tx < 1e-9 && rx < 1e-9,
            "{}: {tx:e} mm {rx:e} rad",
            method.name()
        );
    }
}
