//! Uncertainty and the seed's study: the refined covariance against the
//! spread of repetitions, the Fig. 13 convergence study and the choice of
//! the noise frame. `cargo test --no-default-features --lib
//! handeye::uncertainty_tests -- --nocapture` prints the tables.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::opencv_tests::opencv_trial;
use super::*;
use crate::sim::handeye_stations::{simulate_stations, StationPlan};

#[test]
fn refined_covariance_matches_the_spread_of_200_repetitions() {
    // 200 seeded repetitions of 20 stations with 0.05 mm / 0.02° noise.
    // The empirical standard deviation of 200 samples is itself uncertain
    // by 1/sqrt(2·199) = 5 % (1 sigma), so a 30 % band is > 5 sigma wide.
    let reps = 200;
    let mut predicted = [0.0; 12];
    let mut errors: Vec<[f64; 12]> = Vec::new();
    for seed in 0..reps {
        let plan = StationPlan {
            count: 20,
            meas_noise_mm: 0.05,
            meas_noise_rad: 0.02f64.to_radians(),
            seed: 1000 + seed,
            ..StationPlan::default()
        };
        let sim = simulate_stations(&plan).unwrap();
        let s = calibrate(&sim.stations, Method::Refined, &HandEyeOptions::default()).unwrap();
        let u = s.uncertainty.expect("refined has a covariance");
        let mut e = [0.0; 12];
        for (o, est, truth, pu) in [
            (
                0,
                &s.flange_from_target,
                &sim.flange_from_target,
                &u.flange_from_target,
            ),
            (6, &s.meas_from_base, &sim.meas_from_base, &u.meas_from_base),
        ] {
            let dt = est.translation.vector - truth.translation.vector;
            let dr = (est.rotation * truth.rotation.inverse()).scaled_axis();
            for k in 0..3 {
                e[o + k] = dt[k];
                e[o + 3 + k] = dr[k].to_degrees();
                predicted[o + k] += pu.sigma_mm[k] / reps as f64;
                predicted[o + 3 + k] += pu.sigma_deg[k] / reps as f64;
            }
        }
        errors.push(e);
    }
    let names = [
        "X x mm", "X y mm", "X z mm", "X rx deg", "X ry deg", "X rz deg", "Y x mm", "Y y mm",
        "Y z mm", "Y rx deg", "Y ry deg", "Y rz deg",
    ];
    println!("refined: predicted 1-sigma vs spread of {reps} repetitions");
    println!(
        "{:<10} {:>12} {:>12} {:>8}",
        "axis", "predicted", "observed", "ratio"
    );
    for k in 0..12 {
        let mean = errors.iter().map(|e| e[k]).sum::<f64>() / reps as f64;
        let observed =
            (errors.iter().map(|e| (e[k] - mean).powi(2)).sum::<f64>() / (reps - 1) as f64).sqrt();
        let ratio = predicted[k] / observed;
        println!(
            "{:<10} {:>12.6} {:>12.6} {:>8.3}",
            names[k], predicted[k], observed, ratio
        );
        assert!(
            (ratio - 1.0).abs() < 0.3,
            "{}: predicted {} observed {observed}",
            names[k],
            predicted[k]
        );
    }
}

#[test]
fn fig13_convergence_study_e_m_against_station_count() {
    // Seed Fig. 13: e_m for 5 … 100 stations. With the evaluation set
    // fixed (all 100 stations), e_m must fall from 5 to 100 stations for
    // every method, and refined must end at or below every other method
    // within 1 % (it fits the absolute residuals, not e_m itself).
    let sim = simulate_stations(&StationPlan {
        count: 100,
        seed: 13,
        ..StationPlan::default()
    })
    .unwrap();
    let counts = [5, 8, 12, 20, 40, 70, 100];
    let study = convergence::convergence_study(&sim.stations, &counts, &HandEyeOptions::default());
    assert_eq!(study.len(), counts.len());
    print!("{:<8}", "n");
    for m in Method::ALL {
        print!(" {:>10}", m.name());
    }
    println!();
    for p in &study {
        print!("{:<8}", p.stations);
        for (_, e) in &p.e_m {
            match e {
                Some(e) => print!(" {e:>10.5}"),
                None => print!(" {:>10}", "-"),
            }
        }
        println!();
    }
    let first = &study[0];
    let last = &study[study.len() - 1];
    for k in 0..Method::ALL.len() {
        let (Some(a), Some(b)) = (first.e_m[k].1, last.e_m[k].1) else {
            panic!("{} failed", Method::ALL[k].name());
        };
        assert!(
            b < a,
            "{}: e_m {a} at 5 stations, {b} at 100",
            Method::ALL[k].name()
        );
    }
    let ri = Method::ALL
        .iter()
        .position(|m| *m == Method::Refined)
        .unwrap();
    let refined = last.e_m[ri].1.unwrap_or(f64::INFINITY);
    // Among the methods fitting the measured side only (eiv spreads the
    // residual over both sides, so its e_m is not the quantity it minimises).
    let best = last
        .e_m
        .iter()
        .filter(|(m, _)| *m != Method::Eiv)
        .filter_map(|(_, e)| *e)
        .fold(f64::INFINITY, f64::min);
    assert!(
        refined <= 1.01 * best,
        "refined e_m {refined} vs best {best}"
    );
}

#[test]
fn refined_picks_the_noise_frame_of_the_data() {
    // The simulator's noise is isotropic in the measurement frame; OpenCV's
    // is on cam_from_target, the inverse of our measured pose, i.e.
    // isotropic in the target frame. Over 20 data sets each the
    // likelihood comparison must pick the right frame at least 18 times for
    // the simulator (measured: 20) and 14 times for OpenCV's data
    // (measured: 16), where robot noise through the lever arm of X and only
    // 10 stations blur the difference.
    let mut measurement = 0;
    let mut target = 0;
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for seed in 0..20 {
        let sim = simulate_stations(&StationPlan {
            count: 20,
            seed: 500 + seed,
            ..StationPlan::default()
        })
        .unwrap();
        let s = calibrate(&sim.stations, Method::Refined, &HandEyeOptions::default()).unwrap();
        measurement += usize::from(s.noise_frame == Some(refined::NoiseFrame::Measurement));
        let (stations, _, _) = opencv_trial(&mut rng, 10, true);
        let s = calibrate(&stations, Method::Refined, &HandEyeOptions::default()).unwrap();
        target += usize::from(s.noise_frame == Some(refined::NoiseFrame::Target));
    }
    assert!(
        measurement >= 18 && target >= 14,
        "measurement {measurement}/20, target {target}/20"
    );
}
