//! Tests of `stereo_images.rs`.

use super::*;
use crate::pipeline::geometry::ellipse_bias::ellipse_centre_pixel;
use crate::pipeline::targets::{locate_targets, Method, Params};
use crate::sim::stereo_rig::{true_cameras, StereoRigConfig};

/// The rig's cameras at a quarter of the pixels per axis (512x384).
fn small_rig() -> Vec<PosedCamera> {
    true_cameras(&StereoRigConfig::default())
        .into_iter()
        .map(|mut c| {
            c.model = scaled_camera(&c.model, 0.25).unwrap();
            c
        })
        .collect()
}

/// Targets large enough to be ~8 px in radius in the 512x384 image
/// (the 2048 px camera's 12 mm stickers are ~8 px at 2 m too).
fn big_targets() -> Vec<CircularTarget> {
    demo_target_set(&Point3::new(0.0, 0.0, 2000.0))
        .into_iter()
        .map(|mut t| {
            t.radius_mm = 24.0;
            t
        })
        .collect()
}

#[test]
fn the_ellipse_centre_is_the_observation_models_biased_centre() {
    let cam = &true_cameras(&StereoRigConfig::default())[0];
    for (i, t) in demo_target_set(&Point3::new(0.0, 0.0, 2000.0))
        .iter()
        .enumerate()
    {
        let it = target_ellipse(cam, i, t).unwrap();
        let camera_from_rig = cam.rig_from_camera.inverse();
        let circle = CircleInCamera {
            centre_mm: camera_from_rig * t.centre_mm,
            normal: Unit::new_normalize(camera_from_rig * t.normal.into_inner()),
            radius_mm: t.radius_mm,
        };
        let biased = ellipse_centre_pixel(&cam.model, &circle).unwrap();
        assert!((it.ellipse_centre_px() - biased).norm() < 1e-9);
        // 12 mm at ~2 m: radius 2800 · 6 / 2000 ≈ 8.4 px, tilt ≤ ~30°.
        assert!(
            it.ellipse.semi_major > 7.5 && it.ellipse.semi_major < 9.5,
            "{it:?}"
        );
        assert!(it.ellipse.semi_minor / it.ellipse.semi_major > 0.8);
        // The bias is real but small (module docs of ellipse_bias).
        let bias = (it.ellipse_centre_px() - it.centre_px).norm();
        assert!(bias < 0.05, "bias {bias} px");
    }
}

#[test]
fn the_ellipse_matches_densely_projected_circle_points() {
    // Independent check of shape and orientation: project points of
    // the circle through the full (distorted) camera and evaluate them
    // in the drawn ellipse's own axes: ρ = 1 to the distortion's
    // curvature over the target (~1e-5).
    let cam = &true_cameras(&StereoRigConfig::default())[1];
    let t = demo_target_set(&Point3::new(0.0, 0.0, 2000.0))[3];
    let it = target_ellipse(cam, 3, &t).unwrap();
    let n = t.normal.into_inner();
    let a = n.cross(&Vector3::x()).normalize();
    let b = n.cross(&a);
    let e = &it.ellipse;
    let (s, c) = e.angle_deg.to_radians().sin_cos();
    let mut worst: f64 = 0.0;
    for k in 0..360 {
        let th = f64::from(k).to_radians();
        let p = t.centre_mm + t.radius_mm * (th.cos() * a + th.sin() * b);
        let px = cam.project(&p).unwrap();
        let (dx, dy) = (px.x - e.x, px.y - e.y);
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        let rho = ((u / e.semi_major).powi(2) + (v / e.semi_minor).powi(2)).sqrt();
        worst = worst.max((rho - 1.0).abs());
    }
    assert!(worst < 1e-4, "worst |ρ − 1| = {worst}");
}

#[test]
fn rendered_centres_are_located_back_within_the_noise() {
    let rig = small_rig();
    let targets = big_targets();
    let params = ir_render_params();
    let locate = Params::default();
    for (k, cam) in rig.iter().enumerate() {
        let frame = render_camera_image(cam, &targets, &params, 7 + k as u64).unwrap();
        assert_eq!((frame.image.width(), frame.image.height()), (512, 384));
        assert_eq!(frame.targets.len(), 12, "hidden: {:?}", frame.hidden);
        let report = locate_targets(&frame.image, Method::PointLine, &locate).unwrap();
        assert_eq!(report.targets.len(), 12, "{:?}", report.warnings);
        let mut sum2 = 0.0;
        for truth in &frame.targets {
            let c = truth.ellipse_centre_px();
            let found = report
                .targets
                .iter()
                .min_by(|p, q| {
                    let d = |t: &&crate::pipeline::targets::Target| (t.x - c.x).hypot(t.y - c.y);
                    d(p).total_cmp(&d(q))
                })
                .unwrap();
            let err = (found.x - c.x).hypot(found.y - c.y);
            // Point-line on an 8 px target with 1.5 gray levels of noise
            // over 200 of contrast: a few hundredths of a pixel (the
            // targets module's accuracy table); 4σ of its own estimate
            // plus 0.01 px of method bias.
            let sigma = found.sigma_px.unwrap();
            assert!(
                err < 4.0 * sigma * std::f64::consts::SQRT_2 + 0.01,
                "camera {k} target {}: error {err} px, σ {sigma}",
                truth.index
            );
            sum2 += err * err;
        }
        let rms = (sum2 / 12.0).sqrt();
        assert!(rms < 0.05, "camera {k}: rms {rms} px");
    }
}

#[test]
fn noise_free_centres_are_located_to_a_hundredth_of_a_pixel() {
    let rig = small_rig();
    let params = RenderParams {
        noise_sigma: 0.0,
        ..ir_render_params()
    };
    let frame = render_camera_image(&rig[0], &big_targets(), &params, 1).unwrap();
    let report = locate_targets(&frame.image, Method::PointLine, &Params::default()).unwrap();
    for truth in &frame.targets {
        let c = truth.ellipse_centre_px();
        let err = report
            .targets
            .iter()
            .map(|t| (t.x - c.x).hypot(t.y - c.y))
            .fold(f64::MAX, f64::min);
        assert!(err < 0.01, "target {}: {err} px", truth.index);
    }
}

#[test]
fn hidden_targets_and_bad_scales_are_reported() {
    let cam = &small_rig()[0];
    let centre = Point3::new(0.0, 0.0, 2000.0);
    let away = CircularTarget {
        centre_mm: centre,
        normal: Vector3::z_axis(),
        radius_mm: 6.0,
    };
    let outside = CircularTarget {
        centre_mm: Point3::new(1500.0, 0.0, 2000.0),
        normal: -Vector3::z_axis(),
        radius_mm: 6.0,
    };
    let behind = CircularTarget {
        centre_mm: Point3::new(0.0, 0.0, -500.0),
        normal: Vector3::z_axis(),
        radius_mm: 6.0,
    };
    let frame = render_camera_image(cam, &[away, outside, behind], &ir_render_params(), 3).unwrap();
    assert!(frame.targets.is_empty());
    assert_eq!(
        frame.hidden,
        vec![
            (0, Hidden::FacingAway),
            (1, Hidden::OutsideImage),
            (2, Hidden::NotAnEllipse)
        ]
    );
    assert!(matches!(
        scaled_camera(&cam.model, 0.0),
        Err(StereoImageError::BadScale(_))
    ));
    // Scaling keeps the principal point's place on the sensor.
    let full = &true_cameras(&StereoRigConfig::default())[0].model;
    let half = scaled_camera(full, 0.5).unwrap();
    assert_eq!((half.width, half.height), (1024, 768));
    let rel = |m: &CameraModel| (m.intrinsics.cx + 0.5) / f64::from(m.width);
    assert!((rel(full) - rel(&half)).abs() < 1e-12);
}

#[test]
fn patches_are_the_frame_cut_out() {
    // Noise-free, a patch equals the same square of the whole frame
    // (targets close enough that a neighbour reaches into a patch).
    let cam = &small_rig()[0];
    let targets = big_targets();
    let params = RenderParams {
        noise_sigma: 0.0,
        ..ir_render_params()
    };
    let frame = render_camera_image(cam, &targets, &params, 1).unwrap();
    let patches = render_target_patches(cam, &targets, &params, 1, 40.0).unwrap();
    assert_eq!(patches.patches.len(), frame.targets.len());
    assert_eq!(patches.hidden, frame.hidden);
    let mut overlapping = 0;
    for (p, truth) in patches.patches.iter().zip(&frame.targets) {
        assert_eq!(p.truth, *truth);
        let img = &p.patch.image;
        let (x0, y0) = p.patch.origin_px;
        let mut worst = 0i32;
        for y in 0..img.height() {
            for x in 0..img.width() {
                let a = i32::from(img.get(x, y).unwrap());
                let b = i32::from(frame.image.get(x0 + x, y0 + y).unwrap());
                worst = worst.max((a - b).abs());
            }
        }
        // Rounding of the same sums in a different order: ≤ 1 level.
        assert!(worst <= 1, "target {}: {worst}", truth.index);
        // Neighbours whose ellipse reaches into this patch.
        let (x1, y1) = (x0 + img.width(), y0 + img.height());
        let neighbours = frame
            .targets
            .iter()
            .filter(|o| o.index != truth.index)
            .filter(|o| {
                let r = o.ellipse.semi_major;
                o.ellipse.x + r > f64::from(x0)
                    && o.ellipse.x - r < f64::from(x1)
                    && o.ellipse.y + r > f64::from(y0)
                    && o.ellipse.y - r < f64::from(y1)
            })
            .count();
        overlapping += neighbours;
    }
    assert!(overlapping > 0, "the test needs a neighbour inside a patch");
    assert!(matches!(
        render_target_patches(cam, &targets, &params, 1, 0.0),
        Err(StereoImageError::BadMargin(_))
    ));
}

#[test]
fn the_calibration_grid_is_rendered_with_every_target() {
    use crate::sim::stereo_rig::{calibration_end_effector, calibration_grid};
    let cam = &true_cameras(&StereoRigConfig::default())[1];
    let smr = calibration_grid(&Point3::new(0.0, 0.0, 2000.0), 400.0);
    let effector = calibration_end_effector(3);
    let data = render_calibration_grid(
        cam,
        &smr[..10],
        &smr[..10],
        &effector,
        &ir_render_params(),
        5,
    )
    .unwrap();
    let points = &data.views[0].points;
    assert_eq!(points.len(), 10);
    assert_eq!(data.images.len(), 90);
    for (point, truth) in points.iter().zip(&data.truth) {
        assert_eq!(point.targets.len(), 9);
        for (t, it) in point.targets.iter().zip(truth) {
            // The hint is the target's pixel, rounded, inside its patch.
            assert!((t.hint_px - it.ellipse_centre_px()).norm() <= 0.71);
            let (x0, y0) = data.images[t.image].origin_px;
            assert!(t.hint_px.x > f64::from(x0) + 20.0 && t.hint_px.y > f64::from(y0) + 20.0);
        }
    }
    assert!(matches!(
        render_calibration_grid(cam, &smr[..3], &smr[..2], &effector, &ir_render_params(), 5),
        Err(StereoImageError::CountMismatch {
            truth: 3,
            measured: 2
        })
    ));
    let far = [Point3::new(2500.0, 0.0, 2000.0)];
    assert!(matches!(
        render_calibration_grid(cam, &far, &far, &effector, &ir_render_params(), 5),
        Err(StereoImageError::NotVisible { point: 0, .. })
    ));
}
