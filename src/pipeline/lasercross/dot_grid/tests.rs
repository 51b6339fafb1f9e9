use nalgebra::Vector2;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::circle_image::circle_image_ellipse;
use super::ordering::DetectedDot;
use super::*;
use crate::pipeline::image::{BitDepth, GrayImage};
use crate::pipeline::lasercross::image_from_screen::{ImageFromScreen, LensDistortion};
use crate::sim::screen_dot_grid::{default_look, render_dot_grid};

const W: u32 = 1280;
const H: u32 = 960;

/// A 1280x960 camera at ~10 px/mm turned by `angle_deg`, optionally
/// mirrored (seen through a translucent screen), with a perspective
/// gradient `h20` (/mm) and a barrel lens.
fn camera(angle_deg: f64, mirrored: bool, h20: f64) -> ImageFromScreen {
    let mut m = ImageFromScreen::square_on(W, H, 10.0);
    let (s, c) = angle_deg.to_radians().sin_cos();
    let f = if mirrored { -1.0 } else { 1.0 };
    let k = 10.0;
    m.homography = [
        [k * c, -k * s * f, 640.0],
        [k * s, k * c * f, 478.0],
        [h20, 0.3 * h20, 1.0],
    ];
    m.distortion = LensDistortion {
        k1: -0.05,
        k2: 0.0,
        p1: 2e-4,
        p2: -1e-4,
        k3: 0.0,
    };
    m
}

/// The dots of `spec` whose whole image lies in the camera, as target
/// localisation would ideally report them (ellipse centre and area).
fn exact_dots(map: &ImageFromScreen, spec: &DotGridSpec) -> Vec<DetectedDot> {
    let mut out = Vec::new();
    for j in -40..=40 {
        for i in -40..=40 {
            let index = [i, j];
            let Some(e) = circle_image_ellipse(map, spec.screen_mm(index), spec.radius_mm(index))
            else {
                continue;
            };
            let m = e.semi_major + 4.0;
            if e.x > m && e.y > m && e.x < W as f64 - m && e.y < H as f64 - m {
                out.push(DetectedDot {
                    center_px: Vector2::new(e.x, e.y),
                    area_px: std::f64::consts::PI * e.semi_major * e.semi_minor,
                });
            }
        }
    }
    out
}

/// The largest difference (px) between the fitted and the true map over
/// the image, on a 40 px raster mapped back to the screen.
fn worst_map_error_px(fitted: &ImageFromScreen, truth: &ImageFromScreen) -> f64 {
    let mut worst = 0.0f64;
    for y in (0..H).step_by(40) {
        for x in (0..W).step_by(40) {
            let s = truth
                .screen_from_image(Vector2::new(x as f64, y as f64))
                .unwrap();
            let e =
                (fitted.image_from_screen(s).unwrap() - truth.image_from_screen(s).unwrap()).norm();
            worst = worst.max(e);
        }
    }
    worst
}

#[test]
fn exact_dots_in_any_orientation_give_the_exact_map() {
    let spec = DotGridSpec::with_pitch(5.0);
    for (angle, mirrored) in [
        (0.0, false),
        (90.0, false),
        (180.0, false),
        (-90.0, false),
        (37.0, false),
        (12.0, true),
        (200.0, true),
    ] {
        let truth = camera(angle, mirrored, 4e-4);
        let dots = exact_dots(&truth, &spec);
        let cal = calibrate_from_dots(&dots, W, H, &spec, &DotGridOptions::default())
            .unwrap_or_else(|e| panic!("{angle}° mirrored {mirrored}: {e}"));
        assert_eq!(cal.dots.len(), dots.len(), "{angle}°: every dot indexed");
        let err = worst_map_error_px(&cal.calibration.image_from_screen, &truth);
        assert!(err < 1e-6, "{angle}° mirrored {mirrored}: {err} px");
        assert!(cal.calibration.rms_px < 1e-7);
    }
}

#[test]
fn the_circle_centre_correction_removes_the_perspective_bias() {
    // A strongly oblique camera (h20 = 1.5e-3 /mm, ~45° at 500 mm): the
    // ellipse centres are ~0.02 px from the dot centres' images.
    let spec = DotGridSpec::with_pitch(5.0);
    let truth = camera(8.0, false, 1.5e-3);
    let dots = exact_dots(&truth, &spec);
    let plain = DotGridOptions {
        bias_iterations: 0,
        ..DotGridOptions::default()
    };
    let uncorrected = calibrate_from_dots(&dots, W, H, &spec, &plain).unwrap();
    let corrected = calibrate_from_dots(&dots, W, H, &spec, &DotGridOptions::default()).unwrap();
    let e0 = worst_map_error_px(&uncorrected.calibration.image_from_screen, &truth);
    let e2 = worst_map_error_px(&corrected.calibration.image_from_screen, &truth);
    println!("oblique camera: map error {e0:.4} px without, {e2:.2e} px with the circle-centre correction");
    assert!(e0 > 0.01, "{e0}");
    assert!(e2 < 1e-6, "{e2}");
}

#[test]
fn missing_and_spurious_dots_are_tolerated() {
    let spec = DotGridSpec::with_pitch(5.0);
    let truth = camera(25.0, false, 6e-4);
    let mut dots = exact_dots(&truth, &spec);
    let markers: Vec<Vector2<f64>> = MARKERS
        .iter()
        .map(|&m| truth.image_from_screen(spec.screen_mm(m)).unwrap())
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    dots.shuffle(&mut rng);
    // A fifth of the ordinary dots lost anywhere, markers kept.
    let before = dots.len();
    let mut kept = Vec::new();
    for d in dots {
        let is_marker = markers.iter().any(|m| (m - d.center_px).norm() < 1.0);
        if is_marker || rng.random::<f64>() > 0.2 {
            kept.push(d);
        }
    }
    let lost = before - kept.len();
    // Two specks of dust between dots.
    let o = truth.image_from_screen(Vector2::new(2.5, 2.5)).unwrap();
    kept.push(DetectedDot {
        center_px: o,
        area_px: 40.0,
    });
    kept.push(DetectedDot {
        center_px: truth.image_from_screen(Vector2::new(-7.5, 12.5)).unwrap(),
        area_px: 60.0,
    });
    let cal = calibrate_from_dots(&kept, W, H, &spec, &DotGridOptions::default()).unwrap();
    println!(
        "{lost} of {before} dots lost: {} indexed, {} off the lattice",
        cal.dots.len(),
        cal.off_lattice
    );
    assert_eq!(cal.dots.len(), kept.len() - 2);
    assert_eq!(cal.off_lattice, 2);
    assert!(cal
        .warnings
        .iter()
        .any(|w| w.contains("off the grid lattice")));
    let err = worst_map_error_px(&cal.calibration.image_from_screen, &truth);
    assert!(err < 1e-6, "{err} px");
}

#[test]
fn a_displaced_dot_is_left_out_as_an_outlier() {
    let spec = DotGridSpec::with_pitch(5.0);
    let truth = camera(0.0, false, 2e-4);
    let mut dots = exact_dots(&truth, &spec);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for d in dots.iter_mut() {
        d.center_px += Vector2::new(rng.random_range(-0.02..0.02), rng.random_range(-0.02..0.02));
    }
    // Dot (3, 4), half occluded: its centre moved by 2 px.
    let target = truth.image_from_screen(spec.screen_mm([3, 4])).unwrap();
    let k = dots
        .iter()
        .position(|d| (d.center_px - target).norm() < 1.0)
        .unwrap();
    dots[k].center_px.x += 2.0;
    let cal = calibrate_from_dots(&dots, W, H, &spec, &DotGridOptions::default()).unwrap();
    let outliers: Vec<[i32; 2]> = cal
        .dots
        .iter()
        .filter(|d| d.outlier)
        .map(|d| d.index)
        .collect();
    assert_eq!(outliers, vec![[3, 4]]);
    assert!(
        cal.warnings.iter().any(|w| w.contains("(3, 4)")),
        "{:?}",
        cal.warnings
    );
    // The fit is that of the clean dots: RMS ≈ the 0.0115 px per axis of
    // the uniform jitter, √2 for the distance.
    assert!(cal.calibration.rms_px < 0.02, "{}", cal.calibration.rms_px);
}

#[test]
fn garbled_grids_and_missing_markers_give_clear_errors() {
    let spec = DotGridSpec::with_pitch(5.0);
    let truth = camera(10.0, false, 3e-4);
    let dots = exact_dots(&truth, &spec);

    // Every dot the same size: no markers.
    let uniform: Vec<DetectedDot> = dots
        .iter()
        .map(|d| DetectedDot {
            area_px: 300.0,
            ..*d
        })
        .collect();
    let e = calibrate_from_dots(&uniform, W, H, &spec, &Default::default()).unwrap_err();
    assert_eq!(e, DotGridError::MarkerCount { found: 0 });
    assert!(e.to_string().contains("(0,2)"), "{e}");

    // Row j = 3 shifted along itself by half a pitch: the lattice breaks.
    let shifted: Vec<DetectedDot> = dots
        .iter()
        .map(|d| {
            let mut d = *d;
            let s = truth.screen_from_image(d.center_px).unwrap();
            if (s.y - 15.0).abs() < 1.0 {
                d.center_px = truth.image_from_screen(s + Vector2::new(2.5, 0.0)).unwrap();
            }
            d
        })
        .collect();
    let e = calibrate_from_dots(&shifted, W, H, &spec, &Default::default()).unwrap_err();
    assert!(matches!(e, DotGridError::GarbledGrid(_)), "{e}");
    println!("shifted row: {e}");

    // Random blobs with three big ones.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let random: Vec<DetectedDot> = (0..300)
        .map(|k| DetectedDot {
            center_px: Vector2::new(
                rng.random_range(20.0..1260.0),
                rng.random_range(20.0..940.0),
            ),
            area_px: if k < 3 { 700.0 } else { 300.0 },
        })
        .collect();
    let e = calibrate_from_dots(&random, W, H, &spec, &Default::default()).unwrap_err();
    println!("random blobs: {e}");
    assert!(
        matches!(
            e,
            DotGridError::GarbledGrid(_)
                | DotGridError::MarkerLayout(_)
                | DotGridError::MarkerCount { .. }
                | DotGridError::TooFewDots { .. }
        ),
        "{e}"
    );

    // A 3 x 3 patch around the origin: too few dots.
    let patch: Vec<DetectedDot> = dots
        .iter()
        .filter(|d| {
            let s = truth.screen_from_image(d.center_px).unwrap() / 5.0;
            s.x.abs() < 1.5 && (-0.5..2.5).contains(&s.y)
        })
        .copied()
        .collect();
    let e = calibrate_from_dots(&patch, W, H, &spec, &Default::default()).unwrap_err();
    assert!(matches!(e, DotGridError::TooFewDots { .. }), "{e}");

    // A bad description.
    let bad = DotGridSpec {
        pitch_mm: -1.0,
        ..spec
    };
    assert!(matches!(
        calibrate_from_dots(&dots, W, H, &bad, &Default::default()),
        Err(DotGridError::InvalidSpec(_))
    ));
}

#[test]
fn images_without_dots_give_clear_errors() {
    let spec = DotGridSpec::default();
    let blank = GrayImage::filled(320, 240, BitDepth::Eight, 20).unwrap();
    let e = calibrate_screen_from_image(&blank, &spec, &Default::default()).unwrap_err();
    assert_eq!(e, DotGridError::NoDots);
    // A camera that sees only a few dots (25 mm pitch on 64 x 48 mm).
    let few = render_dot_grid(
        &ImageFromScreen::square_on(640, 480, 10.0),
        &DotGridSpec::with_pitch(25.0),
        &default_look(),
        2,
    )
    .unwrap();
    let e = calibrate_screen_from_image(
        &few.image,
        &DotGridSpec::with_pitch(25.0),
        &Default::default(),
    )
    .unwrap_err();
    assert!(matches!(e, DotGridError::TooFewDots { .. }), "{e}");
    assert!(e.to_string().contains("too few"), "{e}");
}

#[test]
fn a_rendered_oblique_grid_calibrates_within_the_propagated_uncertainty() {
    // The whole chain on an image: render (blur 1 px, noise 2 gray
    // levels), locate, order, fit. The localisation noise (~0.004 px per
    // axis for point-line on 10 px dots) propagates to a map uncertainty
    // σ_x(s) at every screen point; the true error must stay within a few
    // of it over the whole field, corners (extrapolated) included.
    let spec = DotGridSpec::with_pitch(5.0);
    let truth = camera(-20.0, true, 8e-4);
    let rendered = render_dot_grid(&truth, &spec, &default_look(), 17).unwrap();
    let cal =
        calibrate_screen_from_image(&rendered.image, &spec, &DotGridOptions::default()).unwrap();
    let c = &cal.calibration;
    println!(
        "rendered oblique grid: {} dots ({} partial, {} off lattice), RMS {:.4} px = {:.3} µm, max {:.3} µm; {:?}",
        c.dots, cal.partial, cal.off_lattice, c.rms_px, c.rms_um, c.max_residual_um, cal.timing
    );
    assert!(cal.warnings.is_empty(), "{:?}", cal.warnings);
    let whole = rendered
        .dots
        .iter()
        .filter(|d| {
            let m = d.ellipse.semi_major + 8.0;
            d.ellipse.x > m
                && d.ellipse.y > m
                && d.ellipse.x < W as f64 - m
                && d.ellipse.y < H as f64 - m
        })
        .count();
    assert!(c.dots >= whole, "{} of {whole} whole dots used", c.dots);
    let (mut worst_ratio, mut worst_px) = (0.0f64, 0.0f64);
    let mut worst_excess_px = f64::NEG_INFINITY;
    for y in (0..H).step_by(40) {
        for x in (0..W).step_by(40) {
            let s = truth
                .screen_from_image(Vector2::new(x as f64, y as f64))
                .unwrap();
            let e = c.image_from_screen.image_from_screen(s).unwrap()
                - truth.image_from_screen(s).unwrap();
            let cov = c.image_covariance_px2(s).unwrap();
            let sigma = ((cov[(0, 0)] + cov[(1, 1)]) / 2.0).sqrt();
            worst_ratio = worst_ratio.max(e.norm() / sigma);
            worst_px = worst_px.max(e.norm());
            worst_excess_px = worst_excess_px.max(e.norm() - 4.0 * sigma - 0.002);
        }
    }
    println!("  worst map error {worst_px:.4} px, {worst_ratio:.2} propagated sigmas");
    // A 2D error over ~800 correlated raster points exceeds 4 σ with a
    // probability of 3e-4 per independent point; the localiser's own
    // noise-free error (0.002 px for point-line, whose dependence on the
    // sub-pixel phase does not average like noise) comes on top.
    assert!(
        worst_excess_px <= 0.0,
        "{worst_excess_px} px over the tolerance"
    );
    assert!(worst_px < 0.02, "{worst_px}");
    // Per-dot residuals are reported for every dot.
    assert_eq!(cal.dots.len(), c.dots);
    let rms = (cal
        .dots
        .iter()
        .map(|d| d.residual_px[0].powi(2) + d.residual_px[1].powi(2))
        .sum::<f64>()
        / cal.dots.len() as f64)
        .sqrt();
    assert!((rms - c.rms_px).abs() < 1e-9, "{rms} vs {}", c.rms_px);
}
