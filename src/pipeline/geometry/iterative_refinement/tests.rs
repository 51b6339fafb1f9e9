//! Tests of `iterative_refinement.rs` on rendered images of the seed's
//! calibration end effector with known truth.

use super::*;
use crate::pipeline::geometry::camera::{PosedCamera, PARAM_NAMES};
use crate::sim::ellipse_render::RenderParams;
use crate::sim::stereo_images::{ir_render_params, render_calibration_grid, CalibrationImages};
use crate::sim::stereo_rig::{
    calibration_end_effector, calibration_grid, true_cameras, CalibrationEndEffector, LaserTracker,
    StereoRigConfig,
};

fn noise_free() -> RenderParams {
    RenderParams {
        noise_sigma: 0.0,
        ..ir_render_params()
    }
}

/// The refinement with the default options.
fn refine(scene: &Scene) -> RefinedCalibration {
    calibrate_iteratively(
        2048,
        1536,
        &scene.data.views,
        &scene.data.images,
        &RefinementOptions::default(),
    )
    .unwrap()
}

struct Scene {
    camera: PosedCamera,
    effector: CalibrationEndEffector,
    data: CalibrationImages,
}

/// Camera `k` of the virtual rig looking at the end effector on the
/// 5x5x5 grid (400 mm cube at 2 m), read by a tracker of `tracker_mm`.
fn scene(k: usize, params: &RenderParams, tracker_mm: f64, seed: u64) -> Scene {
    let config = StereoRigConfig::default();
    let camera = true_cameras(&config)[k];
    let smr = calibration_grid(&nalgebra::Point3::new(0.0, 0.0, config.distance_mm), 400.0);
    let mut tracker = LaserTracker::new(tracker_mm, 0.0, seed + 1);
    let measured: Vec<_> = smr.iter().map(|p| tracker.measure_point(p)).collect();
    let effector = calibration_end_effector(seed + 2);
    let data =
        render_calibration_grid(&camera, &smr, &measured, &effector, params, seed + 3).unwrap();
    Scene {
        camera,
        effector,
        data,
    }
}

/// RMS over a 9x9x9 grid spanning the volume of |calibrated − true
/// projection| (px): the calibration's error as a measuring instrument.
/// The calibration's object frame is the SMR's, the camera sees the
/// targets' barycentre, so the truth projects Y + barycentre offset.
fn projection_error_px(scene: &Scene, cal: &CameraCalibration) -> f64 {
    let offset = scene.effector.barycentre_offset_mm();
    let camera_from_rig = scene.camera.rig_from_camera.inverse();
    let pose = cal.views[0].camera_from_object;
    let mut sum = 0.0;
    let mut n = 0.0;
    for i in 0..729 {
        let y = nalgebra::Point3::new(
            50.0 * f64::from(i % 9) - 200.0,
            50.0 * f64::from((i / 9) % 9) - 200.0,
            2000.0 + 50.0 * f64::from(i / 81) - 200.0,
        );
        let truth = scene
            .camera
            .model
            .project(&(camera_from_rig * (y + offset)))
            .unwrap();
        let est = cal.camera.project(&(pose * y)).unwrap();
        sum += (est - truth).norm_squared();
        n += 1.0;
    }
    (sum / n).sqrt()
}

fn print_comparison(scene: &Scene, refined: &RefinedCalibration) {
    let truth = scene.camera.model.params();
    println!("  parameter       truth   single-pass error   refined error   refined 1σ");
    for j in 0..9 {
        println!(
            "  {:>3} {:>15.6} {:>15.2e} {:>15.2e} {:>12.2e}",
            PARAM_NAMES[j],
            truth[j],
            refined.single_pass.camera.params()[j] - truth[j],
            refined.calibration.camera.params()[j] - truth[j],
            refined.calibration.parameters[j].std,
        );
    }
    println!(
        "  projection error over the volume (px RMS): single pass {:.4}, refined {:.4}",
        projection_error_px(scene, &refined.single_pass),
        projection_error_px(scene, &refined.calibration)
    );
    println!(
        "  RMS reprojection: single pass {:.4} px, refined {:.4} px",
        refined.single_pass.rms_px, refined.calibration.rms_px
    );
    for (k, s) in refined.history.iter().enumerate() {
        println!(
            "  iteration {}: rms {:.4} px, projections moved {:.2e} px, points moved {:.2e} px, max |Δθ|/σ {:.2}",
            k + 1,
            s.rms_px,
            s.change_px,
            s.max_shift_px,
            s.max_change_sigma
        );
    }
}

/// RMS over the grid points of the single pass's image-point error with
/// perfect ellipse fits, and of the part due to the 2D barycentre alone
/// (the mean of the targets' centre projections vs the projection of
/// their 3D barycentre) (px).
fn single_pass_biases_px(scene: &Scene) -> (f64, f64) {
    let (mut total, mut barycentre) = (0.0, 0.0);
    let camera_from_rig = scene.camera.rig_from_camera.inverse();
    let model = &scene.camera.model;
    for (point, truth) in scene.data.views[0].points.iter().zip(&scene.data.truth) {
        let n = truth.len() as f64;
        let mean = |f: &dyn Fn(&crate::sim::stereo_images::ImagedTarget) -> Point2<f64>| {
            truth
                .iter()
                .fold(nalgebra::Vector2::zeros(), |a, t| a + f(t).coords)
                / n
        };
        let ellipses = mean(&|t| t.ellipse_centre_px());
        let centres = mean(&|t| t.centre_px);
        // The targets' true 3D barycentre: the SMR truth is the measured
        // point here (a noise-free tracker), plus the as-built offset.
        let bary = point.object_mm + scene.effector.barycentre_offset_mm();
        let exact = model.project(&(camera_from_rig * bary)).unwrap().coords;
        total += (ellipses - exact).norm_squared();
        barycentre += (centres - exact).norm_squared();
    }
    let n = scene.data.truth.len() as f64;
    ((total / n).sqrt(), (barycentre / n).sqrt())
}

#[test]
fn noise_free_refinement_removes_the_single_pass_bias_in_a_few_iterations() {
    // Noise-free images and tracker: the single pass's error is the bias
    // of its image points (ellipse centres and 2D barycentres), the
    // refined one the localisation method's own noise-free error.
    let scene = scene(0, &noise_free(), 0.0, 10);
    let refined = refine(&scene);
    println!("noise-free images, camera 0, point-line:");
    print_comparison(&scene, &refined);
    let (bias, barycentre) = single_pass_biases_px(&scene);
    println!(
        "  single-pass image points with perfect ellipse fits: {bias:.4} px RMS off, {barycentre:.4} px of it from the 2D barycentre"
    );
    let single = projection_error_px(&scene, &refined.single_pass);
    let better = projection_error_px(&scene, &refined.calibration);
    assert!(single > 0.01, "single pass {single} px");
    assert!(
        better < 0.25 * single,
        "refined {better} px vs single pass {single} px"
    );
    assert!(refined.history.len() <= 4, "{:?}", refined.history);
    let h = &refined.history;
    assert!(
        h.windows(2).all(|w| w[1].change_px < 0.2 * w[0].change_px),
        "{h:?}"
    );
}

#[test]
fn with_noise_the_refined_calibration_is_closer_to_the_truth() {
    // The IR cameras' sensor noise (1.5 gray levels over 200) and the
    // AT960's 15 µm per axis: both cameras of the rig.
    for k in 0..2 {
        let scene = scene(k, &ir_render_params(), 0.015, 20 + 10 * k as u64);
        let refined = refine(&scene);
        println!("camera {k}, sensor noise 1.5, tracker 15 µm, point-line:");
        print_comparison(&scene, &refined);
        let single = projection_error_px(&scene, &refined.single_pass);
        let better = projection_error_px(&scene, &refined.calibration);
        // The single pass's bias (~0.09 px, the noise-free test) dwarfs the
        // noise's effect on the fit (tracker 0.021 px and localisation
        // ~0.005 px per point, spread over 125 points and 15 unknowns:
        // ~0.01 px).
        assert!(
            better < 0.3 * single,
            "camera {k}: refined {better} px, single {single} px"
        );
        assert!(refined.history.len() <= 4, "{:?}", refined.history);
        // The refined focal lengths are honest to their 1σ; the single
        // pass's are not.
        let truth = scene.camera.model.params();
        for (p, t) in refined.calibration.parameters.iter().zip(truth).take(2) {
            assert!(
                (p.value - t).abs() < 3.0 * p.std,
                "camera {k} {}: {p:?} vs {t}",
                p.name
            );
        }
    }
}

#[test]
fn bad_inputs_and_the_stopping_rule() {
    let scene = scene(1, &noise_free(), 0.0, 40);
    let (views, images) = (&scene.data.views, &scene.data.images);
    let run = |views: &[RefinementView], options: &RefinementOptions| {
        calibrate_iteratively(2048, 1536, views, images, options)
    };
    let defaults = RefinementOptions::default();
    for bad in [
        RefinementOptions {
            tolerance_px: 0.0,
            ..defaults.clone()
        },
        RefinementOptions {
            max_iterations: 0,
            ..defaults.clone()
        },
        RefinementOptions {
            margin_px: f64::NAN,
            ..defaults.clone()
        },
    ] {
        assert!(matches!(
            run(views, &bad),
            Err(RefinementError::BadOption { .. })
        ));
    }
    let mut no_targets = views.clone();
    no_targets[0].points[3].targets.clear();
    assert_eq!(
        run(&no_targets, &defaults),
        Err(RefinementError::NoTargets { view: 0, point: 3 })
    );
    let mut no_image = views.clone();
    no_image[0].points[2].targets[1].image = images.len();
    assert!(matches!(
        run(&no_image, &defaults),
        Err(RefinementError::NoSuchImage {
            view: 0,
            point: 2,
            target: 1,
            ..
        })
    ));
    let mut lost = views.clone();
    lost[0].points[5].targets[0].hint_px.x += 40.0;
    assert!(matches!(
        run(&lost, &defaults),
        Err(RefinementError::NotFound {
            view: 0,
            point: 5,
            target: 0,
            ..
        })
    ));
    let mut too_few = views.clone();
    too_few[0].points.truncate(5);
    assert!(matches!(
        run(&too_few, &defaults),
        Err(RefinementError::Calibration { iteration: 0, .. })
    ));
    // One iteration cannot reach a tolerance below the noise-free floor.
    let strict = RefinementOptions {
        tolerance_px: 1e-9,
        max_iterations: 1,
        ..defaults.clone()
    };
    assert!(matches!(
        run(views, &strict),
        Err(RefinementError::NotConverged { iterations: 1, .. })
    ));
    // The stopping rule itself: converged, still shrinking, growing.
    let s = |change_px| RefinementStep {
        rms_px: 0.0,
        change_px,
        max_shift_px: 0.0,
        max_change_sigma: 0.0,
    };
    assert_eq!(progress(None, &s(5e-4), 1, 1e-3), Ok(true));
    assert_eq!(progress(None, &s(0.1), 1, 1e-3), Ok(false));
    assert_eq!(progress(Some(&s(0.1)), &s(0.01), 2, 1e-3), Ok(false));
    assert_eq!(
        progress(Some(&s(0.01)), &s(0.02), 3, 1e-3),
        Err(RefinementError::Diverged {
            iteration: 3,
            change_px: 0.02,
            previous_px: 0.01
        })
    );
    assert!(matches!(
        progress(Some(&s(0.01)), &s(f64::NAN), 3, 1e-3),
        Err(RefinementError::Diverged { .. })
    ));
}
