//! Tests of `calibration.rs`: synthetic views from a known camera.

use super::*;
use crate::pipeline::geometry::camera::tests::rig_camera;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The seed's calibration artefact: a 5x5x5 grid, 100 mm pitch (400 mm
/// cube), centred 2 m in front of the camera.
fn grid_view(camera: &CameraModel, noise_px: f64, rng: &mut ChaCha8Rng) -> CalibrationView {
    let camera_from_object = Isometry3::from_parts(
        Translation3::new(30.0, -20.0, 2000.0),
        UnitQuaternion::from_euler_angles(0.3, -0.4, 0.1),
    );
    let object_mm: Vec<Point3<f64>> = (0..125)
        .map(|i| {
            Point3::new(
                (i % 5) as f64 * 100.0 - 200.0,
                ((i / 5) % 5) as f64 * 100.0 - 200.0,
                (i / 25) as f64 * 100.0 - 200.0,
            )
        })
        .collect();
    project_view(camera, &camera_from_object, object_mm, noise_px, rng)
}

fn project_view(
    camera: &CameraModel,
    camera_from_object: &Isometry3<f64>,
    object_mm: Vec<Point3<f64>>,
    noise_px: f64,
    rng: &mut ChaCha8Rng,
) -> CalibrationView {
    let normal = Normal::new(0.0, noise_px.max(1e-300)).unwrap();
    let image_px = object_mm
        .iter()
        .map(|x| {
            let uv = camera.project(&(camera_from_object * x)).unwrap();
            if noise_px > 0.0 {
                uv + Vector2::new(normal.sample(rng), normal.sample(rng))
            } else {
                uv
            }
        })
        .collect();
    CalibrationView {
        object_mm,
        image_px,
    }
}

/// Eight views of a 12x9 board (40 mm squares) at 0.8–1.2 m, tilted ±35°.
fn board_views(camera: &CameraModel, noise_px: f64, rng: &mut ChaCha8Rng) -> Vec<CalibrationView> {
    let board: Vec<Point3<f64>> = (0..108)
        .map(|i| Point3::new((i % 12) as f64 * 40.0, (i / 12) as f64 * 40.0, 0.0))
        .collect();
    let tilts = [
        (0.5, 0.1, 0.0),
        (-0.5, 0.2, 0.3),
        (0.1, 0.6, -0.2),
        (0.2, -0.55, 0.1),
        (0.4, 0.4, 1.2),
        (-0.3, -0.4, -0.6),
        (0.6, -0.1, 0.5),
        (-0.1, 0.3, 2.0),
    ];
    tilts
        .iter()
        .enumerate()
        .map(|(k, &(a, b, c))| {
            let rotation = UnitQuaternion::from_euler_angles(a, b, c);
            // Put the board's centre on the optical axis at depth 800–1200 mm.
            let centre = Vector3::new(220.0, 160.0, 0.0);
            let t = Vector3::new(30.0 * k as f64 - 100.0, 20.0, 800.0 + 50.0 * k as f64)
                - rotation * centre;
            project_view(
                camera,
                &Isometry3::from_parts(Translation3::from(t), rotation),
                board.clone(),
                noise_px,
                rng,
            )
        })
        .collect()
}

fn assert_recovers_exactly(result: &CameraCalibration, truth: &CameraModel) {
    for (p, t) in result.parameters.iter().zip(truth.params()) {
        let rel = (p.value - t).abs() / t.abs();
        assert!(
            rel < 1e-6,
            "{}: {} vs {} (relative {rel:e})",
            p.name,
            p.value,
            t
        );
    }
    assert!(result.rms_px < 1e-8, "rms {}", result.rms_px);
}

#[test]
fn noise_free_grid_recovers_every_parameter_to_1e_6() {
    let truth = rig_camera();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let views = [grid_view(&truth, 0.0, &mut rng)];
    let result = calibrate_camera(2048, 1536, &views, &CalibrationOptions::default()).unwrap();
    assert_recovers_exactly(&result, &truth);
}

#[test]
fn noise_free_grid_seen_from_two_stations_recovers_every_parameter() {
    // Two non-planar views: K from the DLT of the larger one, the other's
    // pose from the DLT with K known.
    let truth = rig_camera();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let first = grid_view(&truth, 0.0, &mut rng);
    let moved = Isometry3::from_parts(
        Translation3::new(-150.0, 80.0, 1800.0),
        UnitQuaternion::from_euler_angles(-0.2, 0.5, -0.3),
    );
    let second = project_view(
        &truth,
        &moved,
        first.object_mm[..100].to_vec(),
        0.0,
        &mut rng,
    );
    let result =
        calibrate_camera(2048, 1536, &[first, second], &CalibrationOptions::default()).unwrap();
    assert_recovers_exactly(&result, &truth);
    let pose = result.views[1].camera_from_object;
    assert!((pose.translation.vector - moved.translation.vector).norm() < 1e-6);
}

#[test]
fn noise_free_boards_recover_every_parameter_to_1e_6() {
    let truth = rig_camera();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let views = board_views(&truth, 0.0, &mut rng);
    let result = calibrate_camera(2048, 1536, &views, &CalibrationOptions::default()).unwrap();
    assert_recovers_exactly(&result, &truth);
}

/// Runs `trials` noisy calibrations and returns the z-scores
/// (estimate − truth)/σ of every parameter and the Mahalanobis distance²
/// eᵀΣ⁻¹e of each trial, printing a table.
fn z_scores(
    label: &str,
    trials: u64,
    make: impl Fn(&mut ChaCha8Rng) -> Vec<CalibrationView>,
) -> (Vec<f64>, Vec<f64>) {
    let truth = rig_camera();
    let (mut z, mut d2s) = (Vec::new(), Vec::new());
    println!(
        "{label}: parameter, truth, estimate, std, z, poorly observed (trial 0 and |z| > 2.5)"
    );
    for seed in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let views = make(&mut rng);
        let result = calibrate_camera(2048, 1536, &views, &CalibrationOptions::default()).unwrap();
        let e = DVector::from_iterator(
            9,
            result
                .parameters
                .iter()
                .zip(truth.params())
                .map(|(p, t)| p.value - t),
        );
        let d2 = (e.transpose() * result.covariance.clone().try_inverse().unwrap() * &e)[0];
        println!(
            "  trial {seed}: rms {:.4} px, {} iterations, Mahalanobis² {d2:.1} (χ²₉)",
            result.rms_px, result.iterations
        );
        d2s.push(d2);
        for (p, t) in result.parameters.iter().zip(truth.params()) {
            let score = (p.value - t) / p.std;
            if seed == 0 || score.abs() > 2.5 {
                println!(
                    "  {:>3} {t:>12.6} {:>12.6} {:>10.3e} {score:>6.2} {}",
                    p.name, p.value, p.std, p.poorly_observed
                );
            }
            z.push(score);
        }
    }
    (z, d2s)
}

#[test]
fn noisy_calibrations_report_honest_standard_deviations() {
    let sigma_px = 0.1;
    let (mut z, mut d2) = z_scores("5x5x5 grid, σ = 0.1 px", 6, |rng| {
        vec![grid_view(&rig_camera(), sigma_px, rng)]
    });
    let (zb, d2b) = z_scores("8 boards, σ = 0.1 px", 6, |rng| {
        board_views(&rig_camera(), sigma_px, rng)
    });
    z.extend(zb);
    d2.extend(d2b);
    let beyond_3 = z.iter().filter(|v| v.abs() > 3.0).count();
    let worst = z.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
    let mean_d2 = d2.iter().sum::<f64>() / d2.len() as f64;
    println!("{} z-scores: RMS {rms:.3}, worst {worst:.3}, beyond 3σ: {beyond_3}; mean Mahalanobis² {mean_d2:.2} (expect 9)", z.len());
    // Honest uncertainty. An honest σ puts 0.27 % of errors beyond 3σ, so
    // with 108 correlated scores "all within 3σ" is asserted as "at most
    // one beyond 3σ, none beyond 4.5σ" (one board trial has its cy/p1/fy
    // group at −4.0/−2.9/−2.6σ, a joint 1 % event: Mahalanobis² 21.9 of
    // χ²₉). The z RMS must be near 1, and the mean of 12 χ²₉ values is
    // 9 ± 1.2 (1σ): 6.5–12 catches a covariance off by 25 % in σ.
    assert!(
        beyond_3 <= 1 && worst < 4.5,
        "{beyond_3} beyond 3σ, worst {worst}"
    );
    assert!((0.75..1.3).contains(&rms), "z RMS {rms}");
    assert!(
        (6.5..12.0).contains(&mean_d2),
        "mean Mahalanobis² {mean_d2}"
    );
}

#[test]
fn seed_grid_at_2_m_flags_poorly_observed_distortion() {
    // 400 mm at 2 m covers only ~560 px of the 2048 px sensor: the higher
    // radial terms are weakly observed and must be flagged, not trusted.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let views = [grid_view(&rig_camera(), 0.1, &mut rng)];
    let result = calibrate_camera(2048, 1536, &views, &CalibrationOptions::default()).unwrap();
    let k3 = &result.parameters[8];
    assert!(k3.poorly_observed, "k3 effect {} px", k3.effect_px);
    assert!(result.warnings.iter().any(|w| w.starts_with("k3")));
    let fixed = calibrate_camera(
        2048,
        1536,
        &views,
        &CalibrationOptions {
            fix_k3: true,
            ..CalibrationOptions::default()
        },
    )
    .unwrap();
    assert!(fixed.parameters[8].fixed && fixed.parameters[8].value == 0.0);
}

#[test]
fn bad_inputs_are_refused() {
    let truth = rig_camera();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let opts = CalibrationOptions::default();
    let boards = board_views(&truth, 0.0, &mut rng);
    assert_eq!(
        calibrate_camera(2048, 1536, &[], &opts),
        Err(CalibrationError::NoViews)
    );
    assert!(matches!(
        calibrate_camera(2048, 1536, &boards[..1], &opts),
        Err(CalibrationError::Undetermined(_))
    ));
    let repeated = vec![boards[0].clone(), boards[0].clone(), boards[0].clone()];
    assert!(matches!(
        calibrate_camera(2048, 1536, &repeated, &opts),
        Err(CalibrationError::Undetermined(_))
    ));
    let mut short = boards.clone();
    short[1].image_px.pop();
    assert_eq!(
        calibrate_camera(2048, 1536, &short, &opts),
        Err(CalibrationError::CountMismatch {
            view: 1,
            object: 108,
            image: 107
        })
    );
    let mut line = boards.clone();
    line[2].object_mm = (0..108)
        .map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.0))
        .collect();
    assert_eq!(
        calibrate_camera(2048, 1536, &line, &opts),
        Err(CalibrationError::Collinear { view: 2 })
    );
    let mut few = boards.clone();
    few[0].object_mm.truncate(3);
    few[0].image_px.truncate(3);
    assert_eq!(
        calibrate_camera(2048, 1536, &few, &opts),
        Err(CalibrationError::TooFewPoints {
            view: 0,
            points: 3,
            needed: 4
        })
    );
    let mut nan = boards.clone();
    nan[3].image_px[5].x = f64::NAN;
    assert_eq!(
        calibrate_camera(2048, 1536, &nan, &opts),
        Err(CalibrationError::NotFinite { view: 3, point: 5 })
    );
    assert_eq!(
        calibrate_camera(0, 1536, &boards, &opts),
        Err(CalibrationError::BadImageSize {
            width: 0,
            height: 1536
        })
    );
}
