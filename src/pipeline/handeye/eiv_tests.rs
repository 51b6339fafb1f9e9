//! `eiv` on synthetic stations with known truth and noise on both sides:
//! the error against the Cramér–Rao bound, the predicted σ against the
//! spread of repetitions, the variance components, the robust mode, the
//! elimination against a dense solve, and bad input. `cargo test
//! --no-default-features --lib handeye::eiv_tests -- --nocapture` prints
//! the numbers.

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::eiv::{fit, EivOptions, NoiseFrame};
use super::eiv_blocks::{linearize, reduce, step, theta_covariance, StationBlocks};
use super::test_support::exact_plan;
use super::*;
use crate::sim::handeye_stations::{simulate_stations, StationPlan};

/// Robot 0.1 mm / 0.03°, measurement 0.05 mm / 0.01°: the robot dominates,
/// as on a UR5e with a tracker.
fn noisy_plan(count: usize, seed: u64) -> StationPlan {
    StationPlan {
        count,
        meas_noise_mm: 0.05,
        meas_noise_rad: 0.01f64.to_radians(),
        robot_noise_mm: 0.1,
        robot_noise_rad: 0.03f64.to_radians(),
        seed,
        ..StationPlan::default()
    }
}

fn true_sigmas(plan: &StationPlan) -> [f64; 4] {
    [
        plan.robot_noise_mm,
        plan.robot_noise_rad,
        plan.meas_noise_mm,
        plan.meas_noise_rad,
    ]
}

/// The Cramér–Rao bound of (X, Y): the inverse information at the truth
/// (the true robot poses from the noise-free twin of the plan).
fn crb(plan: &StationPlan) -> DMatrix<f64> {
    let sim = simulate_stations(plan).unwrap();
    let exact = simulate_stations(&StationPlan {
        robot_noise_mm: 0.0,
        robot_noise_rad: 0.0,
        meas_noise_mm: 0.0,
        meas_noise_rad: 0.0,
        ..*plan
    })
    .unwrap();
    let inv = true_sigmas(plan).map(|s| 1.0 / s);
    let blocks: Vec<StationBlocks> = exact
        .stations
        .iter()
        .map(|s| {
            linearize(
                s,
                &s.base_from_flange,
                &sim.flange_from_target,
                &sim.meas_from_base,
                NoiseFrame::Measurement,
                &inv,
                1.0,
            )
        })
        .collect();
    let c = theta_covariance(&reduce(&blocks, 0.0).unwrap()).unwrap();
    DMatrix::from_fn(12, 12, |i, j| c[(i, j)])
}

/// The 12 errors (δt mm, δφ rad) of X and Y in the step's convention.
fn error_vector(s: &HandEyeSolution, x: &Isometry3<f64>, y: &Isometry3<f64>) -> [f64; 12] {
    let mut e = [0.0; 12];
    for (o, est, truth) in [(0, &s.flange_from_target, x), (6, &s.meas_from_base, y)] {
        let dt = est.translation.vector - truth.translation.vector;
        let dr = (est.rotation * truth.rotation.inverse()).scaled_axis();
        for k in 0..3 {
            e[o + k] = dt[k];
            e[o + 3 + k] = dr[k];
        }
    }
    e
}

fn options(frame: NoiseFrame) -> HandEyeOptions {
    HandEyeOptions {
        noise_frame: frame,
        ..HandEyeOptions::default()
    }
}

#[test]
fn errors_reach_the_cramer_rao_bound_and_sigma_matches_the_spread() {
    // 120 repetitions of 20 stations. Per block (X t, X r, Y t, Y r) the
    // mean squared error over the trace of the bound is a mean of 120
    // values with a relative sd of about √(2/(3·120)) ≈ 7.5 % (each a sum
    // of three squares), so 1.25 is 3 sd above an efficient estimator;
    // the bound is an inverse information, so no unbiased estimator is
    // below it by more than the sampling: 0.8.
    let reps = 120;
    let mut mse = [0.0; 4];
    let mut predicted = [0.0; 12];
    let mut errors: Vec<[f64; 12]> = Vec::new();
    for seed in 0..reps {
        let plan = noisy_plan(20, 500 + seed);
        let sim = simulate_stations(&plan).unwrap();
        let s = calibrate(
            &sim.stations,
            Method::Eiv,
            &options(NoiseFrame::Measurement),
        )
        .unwrap();
        let e = error_vector(&s, &sim.flange_from_target, &sim.meas_from_base);
        let bound = crb(&plan);
        for b in 0..4 {
            let trace: f64 = (0..3).map(|k| bound[(3 * b + k, 3 * b + k)]).sum();
            mse[b] += (0..3).map(|k| e[3 * b + k].powi(2)).sum::<f64>() / trace / reps as f64;
        }
        let u = s.uncertainty.expect("eiv has a covariance");
        for (o, pu) in [(0, &u.flange_from_target), (6, &u.meas_from_base)] {
            for k in 0..3 {
                predicted[o + k] += pu.sigma_mm[k] / reps as f64;
                predicted[o + 3 + k] += pu.sigma_deg[k].to_radians() / reps as f64;
            }
        }
        errors.push(e);
    }
    // Each set's squared error is divided by its own bound's trace.
    let names = ["X t", "X r", "Y t", "Y r"];
    for b in 0..4 {
        let ratio = mse[b].sqrt();
        println!("{}: RMS error / CRB = {ratio:.3}", names[b]);
        assert!((0.8..1.25).contains(&ratio), "{}: {ratio}", names[b]);
    }
    // Predicted σ vs the spread: the sd of 120 samples is uncertain by
    // 1/√238 = 6.5 %; 0.8–1.25 is more than 3 sd on either side.
    for k in 0..12 {
        let mean = errors.iter().map(|e| e[k]).sum::<f64>() / reps as f64;
        let observed =
            (errors.iter().map(|e| (e[k] - mean).powi(2)).sum::<f64>() / (reps - 1) as f64).sqrt();
        let ratio = predicted[k] / observed;
        println!("axis {k}: predicted / observed σ = {ratio:.3}");
        assert!(
            (0.8..1.25).contains(&ratio),
            "axis {k}: predicted {} observed {observed}",
            predicted[k]
        );
    }
}

#[test]
fn given_variances_are_used_and_estimated_ones_are_recovered() {
    // 200 stations: the rotation components are estimated within 3 of
    // their reported σ; the translation sum (the only identifiable part)
    // within 3 σ of the truth; the given ones are kept exactly.
    let plan = noisy_plan(200, 3);
    let sim = simulate_stations(&plan).unwrap();
    let s = calibrate(
        &sim.stations,
        Method::Eiv,
        &options(NoiseFrame::Measurement),
    )
    .unwrap();
    let n = s.noise.clone().unwrap();
    let truth = [0.1, 0.03, 0.05, 0.01];
    for k in [1, 3] {
        let c = &n.components[k];
        let sd = c.sigma_of_sigma.expect("estimated with a σ");
        println!("{}: {} ± {} (true {})", c.name, c.sigma, sd, truth[k]);
        assert!(!c.given && (c.sigma - truth[k]).abs() < 3.0 * sd, "{c:?}");
    }
    // The robot's rotation is seen through the lever arm, well; the
    // measuring system's smaller one only as the rest of the total.
    let sd_robot = n.components[1].sigma_of_sigma.unwrap();
    assert!(sd_robot < 0.1 * truth[1], "{sd_robot}");
    let sum = n.components[0].sigma.powi(2) + n.components[2].sigma.powi(2);
    let true_sum: f64 = 0.1f64.powi(2) + 0.05f64.powi(2);
    // The sum of 2·3·200 squares less the 12 unknowns: relative sd
    // √(2/1188) = 4 %.
    assert!((sum / true_sum - 1.0).abs() < 0.12, "{sum} vs {true_sum}");
    assert_eq!(
        n.inseparable,
        vec![vec!["robot translation", "measurement translation"]]
    );
    assert!(s
        .warnings
        .iter()
        .any(|w| matches!(w, Warning::InseparableNoise { .. })));
    let given = HandEyeOptions {
        eiv: EivOptions {
            robot_sigma_mm: Some(0.1),
            robot_sigma_deg: Some(0.03),
            meas_sigma_mm: Some(0.05),
            meas_sigma_deg: None,
        },
        ..options(NoiseFrame::Measurement)
    };
    let g = calibrate(&sim.stations, Method::Eiv, &given).unwrap();
    let gn = g.noise.unwrap();
    for (k, value) in [(0, 0.1), (1, 0.03), (2, 0.05)] {
        assert!(gn.components[k].given && (gn.components[k].sigma - value).abs() < 1e-12);
        assert!(gn.components[k].sigma_of_sigma.is_none());
    }
    let c3 = gn.components[3];
    assert!(
        !c3.given && (c3.sigma - 0.01).abs() < 3.0 * c3.sigma_of_sigma.unwrap(),
        "{c3:?}"
    );
    assert!(gn.inseparable.is_empty());
    // With the truth given, X moves by a fraction of its σ.
    let ux = s.uncertainty.unwrap().flange_from_target.sigma_mm[0];
    let dx =
        (g.flange_from_target.translation.vector - s.flange_from_target.translation.vector).norm();
    assert!(dx < 0.5 * ux, "{dx} vs σ {ux}");
}

#[test]
fn without_a_lever_arm_the_rotation_components_are_inseparable() {
    // t_X = 0: robot rotation noise no longer moves the target, so it
    // is indistinguishable from the measuring system's (module docs).
    let plan = StationPlan {
        flange_from_target: Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.5),
        ),
        ..noisy_plan(60, 9)
    };
    let sim = simulate_stations(&plan).unwrap();
    let s = calibrate(
        &sim.stations,
        Method::Eiv,
        &options(NoiseFrame::Measurement),
    )
    .unwrap();
    let n = s.noise.unwrap();
    assert!(
        n.inseparable
            .contains(&vec!["robot rotation", "measurement rotation"]),
        "{:?}",
        n.inseparable
    );
    // The 1:1 ratio: both carry half the total.
    assert_eq!(n.components[1].sigma, n.components[3].sigma);
    let total = 2.0 * n.components[1].sigma.powi(2);
    let truth = 0.03f64.powi(2) + 0.01f64.powi(2);
    assert!((total / truth - 1.0).abs() < 0.25, "{total} vs {truth}");
    let (dt, _) = super::test_support::pose_errors(&s.flange_from_target, &sim.flange_from_target);
    assert!(dt < 0.2, "X off by {dt} mm");
}

#[test]
fn robust_mode_leaves_out_corrupted_stations() {
    let plan = noisy_plan(30, 21);
    let mut sim = simulate_stations(&plan).unwrap();
    let clean = calibrate(
        &sim.stations,
        Method::Eiv,
        &options(NoiseFrame::Measurement),
    )
    .unwrap();
    for (i, offset) in [
        (4, Vector3::new(5.0, -3.0, 2.0)),
        (17, Vector3::new(-4.0, 0.0, 6.0)),
    ] {
        sim.stations[i].meas_from_target.translation.vector += offset;
    }
    let eiv = super::eiv::fit(
        &sim.stations,
        &sim.flange_from_target,
        &sim.meas_from_base,
        true,
        NoiseFrame::Measurement,
        &EivOptions::default(),
    )
    .unwrap();
    for (i, w) in eiv.weights.iter().enumerate() {
        if i == 4 || i == 17 {
            assert!(*w < 0.2, "station {i}: weight {w}");
        } else {
            assert!(*w > 0.99, "station {i}: weight {w}");
        }
    }
    let s = calibrate(
        &sim.stations,
        Method::Eiv,
        &options(NoiseFrame::Measurement),
    )
    .unwrap();
    let ux = clean.uncertainty.unwrap().flange_from_target;
    let (dt, _) =
        super::test_support::pose_errors(&s.flange_from_target, &clean.flange_from_target);
    // Two stations of 30 at Huber weight ~0.05: X moves by well under its σ.
    let sx = ux.sigma_mm.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(dt < sx, "X moved {dt} mm with σ {sx}");
    assert!(s.stations[4].outlier && s.stations[17].outlier);
    // The noise is estimated without them.
    let n = s.noise.unwrap();
    assert!(n.components[3].sigma < 0.02, "{:?}", n.components[3]);
}

#[test]
fn exact_data_and_the_target_frame_are_recovered() {
    let sim = simulate_stations(&exact_plan(12, 4)).unwrap();
    for frame in [
        NoiseFrame::Measurement,
        NoiseFrame::Target,
        NoiseFrame::Auto,
    ] {
        let s = calibrate(&sim.stations, Method::Eiv, &options(frame)).unwrap();
        let (dt, dr) = super::test_support::pose_errors(&s.meas_from_base, &sim.meas_from_base);
        assert!(dt < 1e-8 && dr < 1e-11, "{frame:?}: {dt} {dr}");
    }
}

#[test]
fn the_eliminated_step_equals_the_dense_normal_equations() {
    // The Schur-complement step against (JᵀJ + λ D) δ = −Jᵀr built densely
    // over all 12 + 6n unknowns.
    let plan = noisy_plan(6, 2);
    let sim = simulate_stations(&plan).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let x = Isometry3::from_parts(
        Translation3::from(
            sim.flange_from_target.translation.vector + Vector3::new(1.0, -2.0, 0.5),
        ),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.01, 0.0, -0.02))
            * sim.flange_from_target.rotation,
    );
    let y = sim.meas_from_base;
    let inv = [10.0, 2000.0, 20.0, 5000.0];
    let blocks: Vec<StationBlocks> = sim
        .stations
        .iter()
        .map(|s| {
            let mut d = Vector6::zeros();
            for k in 0..6 {
                d[k] = rng.random_range(-0.01..0.01);
            }
            let pose = super::eiv_blocks::retract(&s.base_from_flange, &d);
            linearize(s, &pose, &x, &y, NoiseFrame::Target, &inv, 0.9)
        })
        .collect();
    let n = blocks.len();
    let dim = 12 + 6 * n;
    let mut j = DMatrix::zeros(12 * n, dim);
    let mut r = DVector::zeros(12 * n);
    for (i, b) in blocks.iter().enumerate() {
        j.view_mut((12 * i + 6, 0), (6, 12)).copy_from(&b.jac_theta);
        j.view_mut((12 * i, 12 + 6 * i), (12, 6))
            .copy_from(&b.jac_pose);
        r.rows_mut(12 * i, 12).copy_from(&b.residual);
    }
    let lambda = 0.01;
    let mut h = j.transpose() * &j;
    for k in 0..dim {
        h[(k, k)] += lambda * h[(k, k)].max(1e-12);
    }
    let dense = -h.cholesky().unwrap().solve(&(j.transpose() * &r));
    let (d_theta, d_pose) = step(&reduce(&blocks, lambda).unwrap()).unwrap();
    let scale = dense.amax();
    for k in 0..12 {
        assert!((d_theta[k] - dense[k]).abs() < 1e-9 * scale, "θ {k}");
    }
    for (i, d) in d_pose.iter().enumerate() {
        for k in 0..6 {
            assert!(
                (d[k] - dense[12 + 6 * i + k]).abs() < 1e-9 * scale,
                "pose {i} {k}"
            );
        }
    }
}

#[test]
fn pose_jacobian_equals_central_differences() {
    let plan = noisy_plan(5, 8);
    let sim = simulate_stations(&plan).unwrap();
    let inv = [1.0; 4];
    for frame in [NoiseFrame::Measurement, NoiseFrame::Target] {
        for s in &sim.stations {
            let pose = s.base_from_flange;
            let (x, y) = (sim.flange_from_target, sim.meas_from_base);
            let b = linearize(s, &pose, &x, &y, frame, &inv, 1.0);
            for c in 0..6 {
                let h = if c < 3 { 1e-4 } else { 1e-7 };
                let mut d = Vector6::zeros();
                d[c] = h;
                let plus = linearize(
                    s,
                    &super::eiv_blocks::retract(&pose, &d),
                    &x,
                    &y,
                    frame,
                    &inv,
                    1.0,
                );
                d[c] = -h;
                let minus = linearize(
                    s,
                    &super::eiv_blocks::retract(&pose, &d),
                    &x,
                    &y,
                    frame,
                    &inv,
                    1.0,
                );
                let numeric = (plus.residual - minus.residual) / (2.0 * h);
                let analytic = b.jac_pose.column(c);
                let err = (numeric - analytic).amax() / analytic.amax().max(1.0);
                assert!(err < 1e-6, "{frame:?} row {} column {c}: {err:e}", s.row);
            }
        }
    }
}

#[test]
fn bad_noise_sigmas_are_refused() {
    let sim = simulate_stations(&noisy_plan(10, 1)).unwrap();
    for bad in [-0.1, 0.0, f64::NAN, f64::INFINITY] {
        let o = HandEyeOptions {
            eiv: EivOptions {
                meas_sigma_deg: Some(bad),
                ..EivOptions::default()
            },
            ..HandEyeOptions::default()
        };
        let err = calibrate(&sim.stations, Method::Eiv, &o).unwrap_err();
        assert!(
            matches!(
                err,
                HandEyeError::BadNoiseSigma {
                    which: "measurement rotation",
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("measurement rotation"));
    }
    let direct = fit(
        &sim.stations,
        &sim.flange_from_target,
        &sim.meas_from_base,
        true,
        NoiseFrame::Auto,
        &EivOptions {
            robot_sigma_mm: Some(-1.0),
            ..EivOptions::default()
        },
    );
    assert!(matches!(direct, Err(HandEyeError::BadNoiseSigma { .. })));
}
