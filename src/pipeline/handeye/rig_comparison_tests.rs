//! `refined` against every other method on independent captures of the
//! virtual rig — the CI side of `scripts/compare_opencv_handeye.py`
//! (poselab's tsai, park, andreff and daniilidis give OpenCV's
//! calibrateHandEye results to the printed digits there, so beating them
//! here is beating OpenCV on the same kind of data).
//! `cargo test --no-default-features --lib rig_comparison -- --nocapture`
//! prints the table.
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::*;
use crate::sim::handeye_capture::{capture_stations, spindle_stereo_cell, CapturePlan};

/// Set `k` of `examples/handeye_station_sets.rs` with 15 stations (±15°
/// in 400 x 400 x 300 mm): the repeatable IRB 2600, the stereo system 2 m
/// away with 0.02 px ellipse centres, the spindle's eight targets. Returns
/// the stations and the true X and Y.
fn captured_set(k: u64) -> (Vec<Station>, Isometry3<f64>, Isometry3<f64>) {
    let cell = spindle_stereo_cell(1_000_003 + k, false);
    let (x, y) = (cell.tool.flange_from_target, cell.meas_from_base);
    let plan = CapturePlan {
        count: 15,
        orientation_spread_deg: 15.0,
        volume_half_extent_mm: Vector3::new(200.0, 200.0, 150.0),
        seed: 7919 + k,
    };
    let (stations, _) = capture_stations(cell, &plan).unwrap();
    assert!(stations.len() >= 12, "set {k}: {} stations", stations.len());
    (stations, x, y)
}

fn errors(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> [f64; 2] {
    [
        est.rotation.angle_to(&truth.rotation).to_degrees(),
        (est.translation.vector - truth.translation.vector).norm(),
    ]
}

#[test]
fn refined_has_the_smallest_x_and_y_errors_on_virtual_rig_captures() {
    // 20 sets of 15 stations (±15° in 400 x 400 x 300 mm), every method
    // on all pairs as OpenCV does. The script's 50 sets give refined's
    // paired lead over the runner-up as 4–12 standard errors per column;
    // on these 20 fixed seeds it must hold in every column.
    let sets = 20;
    let options = HandEyeOptions {
        pairs: PairSelection::AllPairs,
        ..HandEyeOptions::default()
    };
    let mut sums = vec![[0.0; 4]; Method::ALL.len()];
    for k in 0..sets {
        let (stations, x, y) = captured_set(k);
        for (i, (method, result)) in calibrate_all(&stations, &options)
            .unwrap()
            .into_iter()
            .enumerate()
        {
            let s = result.unwrap_or_else(|e| panic!("set {k} {}: {e}", method.name()));
            let [xr, xt] = errors(&s.flange_from_target, &x);
            let [yr, yt] = errors(&s.meas_from_base, &y);
            for (sum, e) in sums[i].iter_mut().zip([xr, xt, yr, yt]) {
                *sum += e / sets as f64;
            }
        }
    }
    println!("virtual rig, {sets} sets x 15 stations: mean error");
    println!(
        "{:<12} {:>10} {:>10} {:>10} {:>10}",
        "method", "X deg", "X mm", "Y deg", "Y mm"
    );
    for (m, s) in Method::ALL.iter().zip(&sums) {
        println!(
            "{:<12} {:>10.5} {:>10.4} {:>10.5} {:>10.4}",
            m.name(),
            s[0],
            s[1],
            s[2],
            s[3]
        );
    }
    // refined against the classic methods (eiv is compared with refined
    // in eiv_tests.rs and the README).
    let ri = Method::ALL
        .iter()
        .position(|m| *m == Method::Refined)
        .unwrap();
    let refined = sums[ri];
    for (m, s) in Method::ALL
        .iter()
        .zip(&sums)
        .filter(|(m, _)| !matches!(m, Method::Refined | Method::Eiv))
    {
        for (c, name) in ["X rotation", "X translation", "Y rotation", "Y translation"]
            .iter()
            .enumerate()
        {
            assert!(
                refined[c] < s[c],
                "{name}: refined {} is not below {} {}",
                refined[c],
                m.name(),
                s[c]
            );
        }
    }
}

#[test]
fn every_method_is_stable_under_rounding_level_changes() {
    // A CSV round trip changes the poses by ~1e-17; every method's X must
    // move by rounding only. nalgebra's SVD with a 1 ε threshold once
    // moved Andreff's X by 1.4 mm on set 0 here (tall_system::SVD_EPS).
    let options = HandEyeOptions {
        pairs: PairSelection::AllPairs,
        ..HandEyeOptions::default()
    };
    let nudge = UnitQuaternion::from_scaled_axis(Vector3::new(1e-14, -2e-14, 1e-14));
    for k in 0..20 {
        let (stations, _, _) = captured_set(k);
        let mut nudged = stations.clone();
        for s in &mut nudged {
            s.meas_from_target.rotation = nudge * s.meas_from_target.rotation;
            s.meas_from_target.translation.vector.x += 1e-12;
        }
        let a = calibrate_all(&stations, &options).unwrap();
        let b = calibrate_all(&nudged, &options).unwrap();
        for ((m, ra), (_, rb)) in a.iter().zip(&b) {
            let (sa, sb) = (ra.as_ref().unwrap(), rb.as_ref().unwrap());
            let [dr, dt] = errors(&sa.flange_from_target, &sb.flange_from_target);
            // eiv estimates its noise levels iteratively to 1e-6 relative
            // (eiv.rs, VARIANCE_TOLERANCE), which moves X by up to ~1e-7
            // of its σ (0.01°, 0.04 mm here).
            let max_dr = if *m == Method::Eiv { 1e-7 } else { 1e-8 };
            assert!(
                dt < 1e-6 && dr < max_dr,
                "set {k} {}: X moved {dt:e} mm, {dr:e} deg",
                m.name()
            );
        }
    }
}
