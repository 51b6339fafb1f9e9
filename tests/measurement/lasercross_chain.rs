//! The end-to-end laser-cross chain on rendered images (issue #7 item 7):
//! three camera images per pose → crosses → screen crosses → 6-DoF
//! deviation, on an error-free virtual rig, against the true deviation.

use nalgebra::Vector3;
use poselab::pipeline::geometry::pose::pose_from_xyz_abc;
use poselab::pipeline::image::{BitDepth, GrayImage};
use poselab::pipeline::lasercross::chain::{deviation_from_images, ChainError, ChainOptions};
use poselab::pipeline::lasercross::inverse::CrossNoise;
use poselab::pipeline::lasercross::rig::LaserCrossRig;
use poselab::pipeline::lasercross::ScreenId;
use poselab::sim::lasercross_images::{render_rig_images, CrossLook};
use poselab::sim::lasercross_rig::{RigErrors, VirtualLaserCrossRig};

fn error_free_rig() -> VirtualLaserCrossRig {
    VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &RigErrors::none(),
        CrossNoise::default(),
        1,
    )
    .unwrap()
}

#[test]
fn images_to_deviation_match_the_true_deviation_within_three_sigma() {
    let sim = error_free_rig();
    let look = CrossLook::default();
    let xyz = Vector3::new(12.0, -7.5, 4.0);
    let abc = Vector3::new(1.2, -0.8, 2.0);
    let reference = render_rig_images(
        &sim,
        &pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros()),
        &look,
        11,
    )
    .unwrap();
    let current = render_rig_images(&sim, &pose_from_xyz_abc(xyz, abc), &look, 12).unwrap();
    let r = reference.images.each_ref();
    let c = current.images.each_ref();
    let m = deviation_from_images(&sim.nominal, r, c, &ChainOptions::default()).unwrap();
    let d = &m.deviation;
    let (w, h) = (reference.images[0].width(), reference.images[0].height());
    println!(
        "images {w}x{h}; timing {:?}, total {:.2} ms",
        m.timing,
        m.timing.total_ms()
    );
    let mut worst = 0.0f64;
    for k in 0..3 {
        let err_um = (d.translation_mm[k] - xyz[k]) * 1e3;
        let sigma_um = d.translation_sigma_mm[k] * 1e3;
        let err_as = (d.rotation_deg[k] - abc[k]) * 3600.0;
        let sigma_as = d.rotation_sigma_deg[k] * 3600.0;
        println!("t[{k}]: error {err_um:+.3} µm, sigma {sigma_um:.3} µm; r[{k}]: error {err_as:+.3}″, sigma {sigma_as:.3}″");
        worst = worst
            .max((err_um / sigma_um).abs())
            .max((err_as / sigma_as).abs());
        // The noise floor: below 1 µm and 1″ (1 sigma).
        assert!(
            sigma_um < 1.0 && sigma_as < 1.0,
            "{sigma_um} µm, {sigma_as}″"
        );
    }
    println!("largest error: {worst:.2} sigma");
    assert!(worst <= 3.0, "an error exceeds 3 sigma: {worst}");
    // Every step is timed.
    assert!(m.timing.find_current_ms.iter().all(|&t| t > 0.0));
    assert!(m.timing.inverse_ms > 0.0);
}

#[test]
fn a_screen_without_a_cross_is_named() {
    let sim = error_free_rig();
    let look = CrossLook::default();
    let pose = pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros());
    let reference = render_rig_images(&sim, &pose, &look, 1).unwrap();
    let mut current = reference.images.clone();
    let (w, h) = (current[2].width(), current[2].height());
    current[2] = GrayImage::filled(w, h, BitDepth::Eight, 20).unwrap();
    let e = deviation_from_images(
        &sim.nominal,
        reference.images.each_ref(),
        current.each_ref(),
        &ChainOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ChainError::NoCross {
                screen: ScreenId::Q,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("q (Z beam)"), "{e}");
}
