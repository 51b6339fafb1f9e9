//! OpenCV's test suite (modules/calib3d/test/test_hand_eye_calibration.cpp):
//! its regression case of four exact poses and its noisy simulation with
//! its own tolerances.
//!
//! OpenCV: R_gripper2base = base_from_gripper (our robot), R_target2cam =
//! cam_from_target, cam2gripper = gripper_from_cam (our X). Eye-in-hand:
//! base_from_target = robot_i X cam_from_target_i, so our measured pose is
//! meas_i = target_from_cam_i = inverse(target2cam_i) and Y = target_from_base.
//! `cargo test --no-default-features --lib handeye::opencv_tests -- --nocapture`
//! prints the tables.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::test_support::pose_errors;
use super::*;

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
pub(super) fn opencv_trial(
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
pub(super) fn opencv_errors(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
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
    // refined against the classic methods (eiv, the errors-in-variables
    // fit, is compared with refined in eiv_tests.rs and the README).
    let ri = Method::ALL
        .iter()
        .position(|m| *m == Method::Refined)
        .unwrap();
    let classic = || {
        Method::ALL
            .into_iter()
            .enumerate()
            .filter(|(_, m)| !matches!(m, Method::Refined | Method::Eiv))
    };
    let refined_y = y_sums[ri];
    for (k, method) in classic() {
        assert!(
            refined_y.0 < y_sums[k].0 && refined_y.1 < y_sums[k].1,
            "refined Y ({refined_y:?}) must beat {} ({:?}) on average",
            method.name(),
            y_sums[k]
        );
    }
    let refined = sums[ri];
    for (k, method) in classic() {
        assert!(
            refined.0 < sums[k].0 && refined.1 < sums[k].1,
            "refined ({:?}) must beat {} ({:?}) on average",
            refined,
            method.name(),
            sums[k]
        );
    }
}
