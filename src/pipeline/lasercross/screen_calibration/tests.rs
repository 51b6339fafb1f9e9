use super::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A camera that looks a little obliquely through a lens with visible
/// barrel distortion.
fn truth() -> ImageFromScreen {
    let mut m = ImageFromScreen::square_on(2448, 2048, 20.0);
    m.homography = [
        [20.1, 0.15, 1230.0],
        [-0.1, 19.9, 1020.0],
        [3e-5, -2e-5, 1.0],
    ];
    m.distortion = LensDistortion {
        k1: -0.12,
        k2: 0.05,
        p1: 4e-4,
        p2: -3e-4,
        k3: 0.0,
    };
    m
}

/// A 15 x 13 grid of 8 mm pitch (±56 mm x ±48 mm) with dot-centre noise.
fn grid(camera: &ImageFromScreen, sigma_px: f64, seed: u64) -> Vec<DotCorrespondence> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = Normal::new(0.0, sigma_px.max(1e-300)).unwrap();
    let mut dots = Vec::new();
    for i in -7..=7 {
        for j in -6..=6 {
            let s = Vector2::new(8.0 * i as f64, 8.0 * j as f64);
            let x = camera.image_from_screen(s).unwrap();
            let noise = if sigma_px > 0.0 {
                Vector2::new(n.sample(&mut rng), n.sample(&mut rng))
            } else {
                Vector2::zeros()
            };
            dots.push(DotCorrespondence {
                screen_mm: [s.x, s.y],
                image_px: [x.x + noise.x, x.y + noise.y],
            });
        }
    }
    dots
}

#[test]
fn exact_dots_give_the_exact_map() {
    let camera = truth();
    let cal = calibrate_screen(
        &grid(&camera, 0.0, 0),
        2448,
        2048,
        &ScreenCalibrationOptions::default(),
    )
    .unwrap();
    assert!(cal.rms_px < 1e-8, "{}", cal.rms_px);
    for &(u, v) in &[(0.0, 0.0), (50.0, 40.0), (-53.0, 21.0)] {
        let s = Vector2::new(u, v);
        let e = (cal.image_from_screen.image_from_screen(s).unwrap()
            - camera.image_from_screen(s).unwrap())
        .norm();
        assert!(e < 1e-6, "{e} px at {s:?}");
    }
}

#[test]
fn noisy_dots_give_the_map_to_the_expected_accuracy() {
    // Dot noise 0.05 px on 195 dots, 12 parameters: the fitted map's
    // error is about σ sqrt(p / N) = 0.05 · 0.25 ≈ 0.012 px (0.6 µm at
    // 20 px/mm) on average, a few times that at the field edge; 0.05 px
    // (2.5 µm) bounds it everywhere in the grid. The RMS residual
    // estimates σ · sqrt(1 − p/(2N)) per coordinate.
    let camera = truth();
    let cal = calibrate_screen(
        &grid(&camera, 0.05, 4),
        2448,
        2048,
        &ScreenCalibrationOptions::default(),
    )
    .unwrap();
    println!(
        "screen calibration, 195 dots at 0.05 px: RMS {:.4} px = {:.2} µm on the screen, max {:.2} µm",
        cal.rms_px, cal.rms_um, cal.max_residual_um
    );
    // Per-dot distance: σ √2.
    assert!(
        (cal.rms_px / (0.05 * std::f64::consts::SQRT_2) - 1.0).abs() < 0.15,
        "{}",
        cal.rms_px
    );
    let mut worst = 0.0f64;
    for i in -14..=14 {
        for j in -12..=12 {
            let s = Vector2::new(4.0 * i as f64, 4.0 * j as f64);
            let e = (cal.image_from_screen.image_from_screen(s).unwrap()
                - camera.image_from_screen(s).unwrap())
            .norm();
            worst = worst.max(e);
        }
    }
    println!("  worst map error over the grid: {worst:.4} px");
    assert!(worst < 0.05, "{worst} px");
}

#[test]
fn the_propagated_map_uncertainty_matches_the_scatter() {
    // 60 grids with independent 0.05 px dot noise: the spread of the
    // fitted map's error at a few screen points against the 1σ that
    // the first fit's covariance predicts there. With 60 samples the
    // ratio of an RMS to its sigma is within ±0.2 at 2σ.
    let camera = truth();
    let points = [
        Vector2::new(0.0, 0.0),
        Vector2::new(50.0, 40.0),
        Vector2::new(-60.0, 10.0),
    ];
    let mut sum2 = [0.0f64; 3];
    let mut predicted = [0.0f64; 3];
    let n = 60;
    for seed in 0..n {
        let cal = calibrate_screen(
            &grid(&camera, 0.05, 100 + seed),
            2448,
            2048,
            &ScreenCalibrationOptions::default(),
        )
        .unwrap();
        for (k, s) in points.iter().enumerate() {
            let e = cal.image_from_screen.image_from_screen(*s).unwrap()
                - camera.image_from_screen(*s).unwrap();
            sum2[k] += e.norm_squared() / 2.0;
            if seed == 0 {
                let c = cal.image_covariance_px2(*s).unwrap();
                predicted[k] = ((c[(0, 0)] + c[(1, 1)]) / 2.0).sqrt();
            }
        }
    }
    for k in 0..3 {
        let rms = (sum2[k] / n as f64).sqrt();
        println!(
            "map at {:?}: scatter {:.5} px, propagated {:.5} px",
            points[k], rms, predicted[k]
        );
        assert!(
            (rms / predicted[k] - 1.0).abs() < 0.25,
            "{rms} vs {}",
            predicted[k]
        );
    }
}

#[test]
fn a_homography_alone_leaves_the_distortion_in_the_residuals() {
    let camera = truth();
    let dots = grid(&camera, 0.0, 0);
    let options = ScreenCalibrationOptions {
        homography_only: true,
        ..Default::default()
    };
    let cal = calibrate_screen(&dots, 2448, 2048, &options).unwrap();
    println!(
        "homography only on a k1 = -0.12 lens: RMS {:.1} µm",
        cal.rms_um
    );
    assert!(cal.rms_um > 50.0);
}

#[test]
fn too_few_or_collinear_dots_are_refused() {
    let camera = truth();
    let dots = grid(&camera, 0.0, 0);
    assert!(matches!(
        calibrate_screen(&dots[..5], 2448, 2048, &Default::default()),
        Err(LaserCrossError::Calibration(m)) if m.contains("too few")
    ));
    let line: Vec<DotCorrespondence> = dots
        .iter()
        .filter(|d| d.screen_mm[1] == 0.0)
        .copied()
        .collect();
    let err = calibrate_screen(&line, 2448, 2048, &Default::default()).unwrap_err();
    assert!(err.to_string().contains("collinear"), "{err}");
    let mut bad = dots.clone();
    bad[3].image_px[0] = f64::NAN;
    assert!(calibrate_screen(&bad, 2448, 2048, &Default::default())
        .unwrap_err()
        .to_string()
        .contains("dot 3"));
}
