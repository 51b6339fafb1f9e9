//! Accuracy tests of all methods together: exact data, OpenCV's own test
//! cases, bad input, outliers, uncertainty and the Fig. 13 study.
//! `cargo test --no-default-features --lib handeye -- --nocapture` prints
//! the tables.
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::*;
use crate::sim::handeye_stations::{simulate_stations, StationPlan};

fn exact_plan(count: usize, seed: u64) -> StationPlan {
    StationPlan {
        count,
        meas_noise_mm: 0.0,
        meas_noise_rad: 0.0,
        seed,
        ..StationPlan::default()
    }
}

fn pose_errors(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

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

// ---------------------------------------------------------------------------
// OpenCV's test suite (modules/calib3d/test/test_hand_eye_calibration.cpp).
// OpenCV: R_gripper2base = base_from_gripper (our robot), R_target2cam =
// cam_from_target, cam2gripper = gripper_from_cam (our X). Eye-in-hand:
// base_from_target = robot_i X cam_from_target_i, so our measured pose is
// meas_i = target_from_cam_i = inverse(target2cam_i) and Y = target_from_base.

fn pose_from_rows(r: [f64; 9], t: [f64; 3]) -> Isometry3<f64> {
    let m = Matrix3::from_row_slice(&r);
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}

#[test]
fn opencv_regression_24871_four_exact_poses_to_1e_12() {
    // The four poses of OpenCV's regression_24871, X = [0 0 -1 .1; 1 0 0 .2;
    // 0 -1 0 .3]. OpenCV asserts 1e-12 on the matrix entries; the same is
    // asserted here on rotation (rad) and translation.
    let target2cam = [
        pose_from_rows(
            [
                0.04964505493834381,
                0.5136826827431226,
                0.8565427426404346,
                -0.3923117691818854,
                0.7987004864191318,
                -0.4562554205214679,
                -0.9184916136152514,
                -0.3133809733274676,
                0.2411752915926112,
            ],
            [-1.588728904724121, 0.07843752950429916, -1.002813339233398],
        ),
        pose_from_rows(
            [
                -0.3048000068139332,
                0.6971848192711539,
                0.6488684640388026,
                -0.9377589344241749,
                -0.3387497187353627,
                -0.07652979135179161,
                0.1664486009369332,
                -0.6318084803439735,
                0.7570422097951847,
            ],
            [-1.906493663787842, -0.07281044125556946, 0.6088893413543701],
        ),
        pose_from_rows(
            [
                -0.590234879685801,
                -0.7051138289845309,
                -0.3929850823848928,
                0.6017371069678565,
                -0.7088332765096816,
                0.3680595606834615,
                -0.5380847896941907,
                -0.01923211603859842,
                0.8426712792141644,
            ],
            [
                -0.9809040427207947,
                -0.2707894444465637,
                -0.2577074766159058,
            ],
        ),
        pose_from_rows(
            [
                0.7643667483125168,
                -0.08523002870239212,
                0.63912386614923,
                -0.2583463792779588,
                0.8676987164647345,
                0.424683512464778,
                -0.5907627462764713,
                -0.489729292214425,
                0.6412211770980741,
            ],
            [-1.58987033367157, -1.924914002418518, -0.3109001517295837],
        ),
    ];
    let gripper2base = [
        pose_from_rows(
            [
                -0.4143743581399177,
                -0.6105088815982459,
                -0.6749613298595637,
                -0.1598851232573451,
                -0.6812625208693498,
                0.71436554019614,
                -0.895952364066927,
                0.4039310376145889,
                0.1846864320259794,
            ],
            [-1.249274406461827, -1.916570771580279, 2.005069553422765],
        ),
        pose_from_rows(
            [
                0.7262439860936567,
                -0.201662933718935,
                -0.6571923111439066,
                -0.4640017362244384,
                -0.8491808316335328,
                -0.2521791108852766,
                -0.5072199339965884,
                0.4880819361030014,
                -0.7102844234575628,
            ],
            [-0.7375172846804027, -2.579760910816792, 1.336561572270101],
        ),
        pose_from_rows(
            [
                0.2541996332132083,
                0.6186461729765909,
                0.7434106934499181,
                0.2194912986375709,
                0.711701808961156,
                -0.6673111005698995,
                -0.9419161938817396,
                0.3328024155303503,
                0.04512688689130734,
            ],
            [-1.040123533893404, -0.1303773962721222, 1.068029475621886],
        ),
        pose_from_rows(
            [
                0.116348305340805,
                -0.9917998080681939,
                0.0528792261688552,
                -0.2760629007224059,
                0.01884966191381591,
                0.9609547154213178,
                -0.9540714578526358,
                -0.1264034452126562,
                -0.2716060057313114,
            ],
            [-2.551899142554571, -2.986937398237611, 1.317613923218308],
        ),
    ];
    let meas: Vec<_> = target2cam.iter().map(|p| p.inverse()).collect();
    let stations = stations_from_poses(&gripper2base, &meas).unwrap();
    let truth = pose_from_rows(
        [0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0],
        [0.1, 0.2, 0.3],
    );
    println!("OpenCV regression_24871 (4 exact poses): error of X");
    println!("{:<12} {:>12} {:>12}", "method", "t", "rot (rad)");
    for method in Method::ALL {
        let s = calibrate(&stations, method, &HandEyeOptions::default()).unwrap();
        let (t, r) = pose_errors(&s.flange_from_target, &truth);
        let m = (s
            .flange_from_target
            .rotation
            .to_rotation_matrix()
            .into_inner()
            - truth.rotation.to_rotation_matrix().into_inner())
        .norm();
        println!("{:<12} {t:>12.3e} {r:>12.3e}", method.name());
        assert!(
            t < 1e-12 && r < 1e-12 && m < 1e-12,
            "{}: t {t:e}, rot {r:e}, |ΔR| {m:e}",
            method.name()
        );
        assert!(s
            .warnings
            .iter()
            .any(|w| matches!(w, Warning::FewStations { count: 4 })));
    }
}

/// OpenCV's generatePose: axis components uniform in (−1, 1) (not
/// normalised), angle uniform in [min, max], translation components uniform
/// in [min, max], all with random signs.
fn opencv_pose(rng: &mut ChaCha8Rng, theta: (f64, f64), t: (f64, f64)) -> Isometry3<f64> {
    let axis = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
    let sign = |rng: &mut ChaCha8Rng| if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let angle = rng.random_range(theta.0..theta.1) * sign(rng);
    let mut tv = Vector3::zeros();
    for k in 0..3 {
        tv[k] = rng.random_range(t.0..t.1) * sign(rng);
    }
    Isometry3::from_parts(
        Translation3::from(tv),
        UnitQuaternion::from_scaled_axis(axis * angle),
    )
}

fn opencv_noise(
    pose: &Isometry3<f64>,
    rng: &mut ChaCha8Rng,
    s_rot: f64,
    s_t: f64,
) -> Isometry3<f64> {
    let nr = Normal::new(0.0, s_rot).unwrap();
    let nt = Normal::new(0.0, s_t).unwrap();
    let rvec = pose.rotation.scaled_axis() + Vector3::from_fn(|_, _| nr.sample(rng));
    let t = pose.translation.vector + Vector3::from_fn(|_, _| nt.sample(rng));
    Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_scaled_axis(rvec),
    )
}

/// One trial of OpenCV's simulateData: (stations, true X, true Y).
fn opencv_trial(
    rng: &mut ChaCha8Rng,
    poses: usize,
    noise: bool,
) -> (Vec<Station>, Isometry3<f64>, Isometry3<f64>) {
    let deg = std::f64::consts::PI / 180.0;
    let cam2gripper = opencv_pose(rng, (10.0 * deg, 50.0 * deg), (0.05, 0.5));
    let target2base = opencv_pose(rng, (5.0 * deg, 85.0 * deg), (0.5, 3.5));
    let mut robot = Vec::new();
    let mut meas = Vec::new();
    for _ in 0..poses {
        let gripper2base = opencv_pose(rng, (5.0 * deg, 45.0 * deg), (0.5, 1.5));
        let target2cam = cam2gripper.inverse() * gripper2base.inverse() * target2base;
        let (target2cam, gripper2base) = if noise {
            (
                opencv_noise(&target2cam, rng, 0.002, 0.005),
                opencv_noise(&gripper2base, rng, 0.001, 0.001),
            )
        } else {
            (target2cam, gripper2base)
        };
        robot.push(gripper2base);
        meas.push(target2cam.inverse());
    }
    (
        stations_from_poses(&robot, &meas).unwrap(),
        cam2gripper,
        target2base.inverse(),
    )
}

/// OpenCV's error measures: |rvec_true − rvec_est| and |t_true − t_est|.
fn opencv_errors(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    (
        (est.rotation.scaled_axis() - truth.rotation.scaled_axis()).norm(),
        (est.translation.vector - truth.translation.vector).norm(),
    )
}

#[test]
fn opencv_noisy_test_passes_with_opencv_tolerances_and_refined_is_best() {
    // OpenCV: 100 trials, 10 poses, noise 0.002 rad / 0.005 on the camera
    // side and 0.001 / 0.001 on the robot; tolerances per trial rvec 2e-2
    // (Tsai, Park, Horaud) or 1e-2 (Andreff, Daniilidis) and tvec 5e-2.
    // The noise-free half of OpenCV's test (tolerance 1e-8) is checked too.
    let mut rng = ChaCha8Rng::seed_from_u64(24871);
    let opencv = [
        (Method::Tsai, 2e-2),
        (Method::Park, 2e-2),
        (Method::Horaud, 2e-2),
        (Method::Andreff, 1e-2),
        (Method::Daniilidis, 1e-2),
    ];
    // OpenCV builds its motions from all pairs i < j; so does this test.
    let options = HandEyeOptions {
        pairs: PairSelection::AllPairs,
        ..HandEyeOptions::default()
    };
    let mut sums = vec![(0.0, 0.0); Method::ALL.len()];
    let mut worst = vec![(0.0f64, 0.0f64); Method::ALL.len()];
    // Y = target_from_base: OpenCV's calibrateHandEye does not give it;
    // its calibrateRobotWorldHandEye (Shah, Li) does.
    let mut y_sums = vec![(0.0, 0.0); Method::ALL.len()];
    let trials = 100;
    for trial in 0..trials {
        let (exact, truth, _) = opencv_trial(&mut rng, 10, false);
        for (method, _) in opencv {
            let s = calibrate(&exact, method, &options).unwrap();
            let (r, t) = opencv_errors(&s.flange_from_target, &truth);
            assert!(
                r < 1e-9 && t < 1e-9,
                "trial {trial} exact {}: {r:e} {t:e}",
                method.name()
            );
        }
        let (stations, truth, truth_y) = opencv_trial(&mut rng, 10, true);
        for (k, method) in Method::ALL.into_iter().enumerate() {
            let s = calibrate(&stations, method, &options)
                .unwrap_or_else(|e| panic!("trial {trial} {}: {e}", method.name()));
            let (r, t) = opencv_errors(&s.flange_from_target, &truth);
            let (ry, ty) = opencv_errors(&s.meas_from_base, &truth_y);
            y_sums[k].0 += ry;
            y_sums[k].1 += ty;
            sums[k].0 += r;
            sums[k].1 += t;
            worst[k].0 = worst[k].0.max(r);
            worst[k].1 = worst[k].1.max(t);
            if let Some((_, tol)) = opencv.iter().find(|(m, _)| *m == method) {
                assert!(
                    r < *tol && t < 5e-2,
                    "trial {trial} {}: rvec {r} (tol {tol}), tvec {t} (tol 0.05)",
                    method.name()
                );
            }
        }
    }
    println!("OpenCV noisy test, {trials} trials x 10 poses: error of X");
    println!(
        "{:<12} {:>12} {:>12} {:>12} {:>12}",
        "method", "mean rvec", "max rvec", "mean tvec", "max tvec"
    );
    for (k, method) in Method::ALL.into_iter().enumerate() {
        println!(
            "{:<12} {:>12.5} {:>12.5} {:>12.5} {:>12.5}",
            method.name(),
            sums[k].0 / trials as f64,
            worst[k].0,
            sums[k].1 / trials as f64,
            worst[k].1
        );
    }
    println!("error of Y (target_from_base)");
    println!("{:<12} {:>12} {:>12}", "method", "mean rvec", "mean tvec");
    for (k, method) in Method::ALL.into_iter().enumerate() {
        println!(
            "{:<12} {:>12.5} {:>12.5}",
            method.name(),
            y_sums[k].0 / trials as f64,
            y_sums[k].1 / trials as f64
        );
    }
    let refined_y = y_sums[Method::ALL.len() - 1];
    for (k, method) in Method::ALL
        .into_iter()
        .enumerate()
        .take(Method::ALL.len() - 1)
    {
        assert!(
            refined_y.0 < y_sums[k].0 && refined_y.1 < y_sums[k].1,
            "refined Y ({refined_y:?}) must beat {} ({:?}) on average",
            method.name(),
            y_sums[k]
        );
    }
    let refined = sums[Method::ALL.len() - 1];
    for (k, method) in Method::ALL
        .into_iter()
        .enumerate()
        .take(Method::ALL.len() - 1)
    {
        assert!(
            refined.0 < sums[k].0 && refined.1 < sums[k].1,
            "refined ({:?}) must beat {} ({:?}) on average",
            refined,
            method.name(),
            sums[k]
        );
    }
}

// ---------------------------------------------------------------------------
// Bad and degenerate input.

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

// ---------------------------------------------------------------------------
// Uncertainty and the seed's study.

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
    let refined = last.e_m[Method::ALL.len() - 1].1.unwrap_or(f64::INFINITY);
    let best = last
        .e_m
        .iter()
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
