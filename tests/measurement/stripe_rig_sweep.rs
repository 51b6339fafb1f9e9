//! Segmentation robustness on the virtual laser-cross rig (issue #4): the
//! three camera images of many seeded random fixture poses over the
//! calibration range (±35 mm about the nominal pose, i.e. the stages'
//! 0–70 mm travel, and ±5° about every axis), every cross found by
//! [`find_cross`] and within a few of its own sigmas of the truth.
//!
//! The renderer draws the exact crosses the rig's geometry gives (centre
//! and both line angles per camera), so the truth is exact; the crosses
//! move over the whole sensor, towards its edges and corners, with the
//! stripes cut by the image border at every angle the rig produces.

use nalgebra::Vector3;
use poselab::pipeline::geometry::pose::pose_from_xyz_abc;
use poselab::pipeline::lasercross::ScreenId;
use poselab::pipeline::stripe::{find_cross, CrossParams};
use poselab::sim::lasercross_images::{render_rig_images, CrossLook, RigImageError};
use poselab::sim::lasercross_rig::VirtualLaserCrossRig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Poses with all three crosses on their screens, per run.
const POSES: usize = 60;

/// The accepted error: a few reported sigmas, plus a floor for the
/// renderer's own approximation (Φ to 1.2e-7) and the 8-bit rounding
/// that the line fits' sigma does not see.
fn within(err: f64, sigma: f64, floor: f64) -> bool {
    err.abs() <= 4.0 * sigma + floor
}

#[test]
#[ignore = "issue #15: the virtual rig now renders stripes through its lenses (curves); this sweep still compares the straight-line finder with the tangent truth (0.1 px off) and must compare the undistorting chain instead"]
fn every_cross_of_random_rig_poses_is_found() {
    let rig = VirtualLaserCrossRig::typical(5).unwrap();
    let look = CrossLook::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    // The pose that once left one stripe unfound on screen k, then random ones.
    let mut poses = vec![(Vector3::new(3.0, 12.0, -2.0), Vector3::new(0.0, 0.5, 0.0))];
    let (mut tested, mut off_screen, mut attempts) = (0, 0, 0);
    let mut worst = (0.0f64, String::new());
    while tested < POSES {
        attempts += 1;
        assert!(attempts < 20 * POSES, "too few poses on the screens");
        let (t, r) = poses.pop().unwrap_or_else(|| {
            (
                Vector3::from_fn(|_, _| rng.random_range(-35.0..35.0)),
                Vector3::from_fn(|_, _| rng.random_range(-5.0..5.0)),
            )
        });
        let pose = pose_from_xyz_abc(t, r);
        let images = match render_rig_images(&rig, &pose, &look, attempts as u64) {
            Ok(images) => images,
            // A cross off its screen or a grazing beam: the rig's geometry,
            // not the segmentation (the chain reports it as such).
            Err(RigImageError::Geometry(_)) => {
                off_screen += 1;
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        tested += 1;
        for id in ScreenId::ALL {
            let i = id.index();
            let truth = images.truth[i];
            let what = format!("pose t {t:?} mm, r {r:?} deg, screen {id}: truth {truth:?}");
            let found = find_cross(&images.images[i], &CrossParams::default())
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            let g = found.geometry;
            let (ex, ey) = (
                g.center_x_px - truth.center_px[0],
                g.center_y_px - truth.center_px[1],
            );
            let tilt = 0.5 * (truth.h_angle_deg + truth.v_angle_deg);
            let et = g.tilt_deg - tilt;
            assert!(
                within(ex, g.sigma_center_x_px, 0.005)
                    && within(ey, g.sigma_center_y_px, 0.005)
                    && within(et, g.sigma_tilt_deg, 0.001),
                "{what}: found {g:?}, error ({ex:+.4}, {ey:+.4}) px, {et:+.5}°"
            );
            let score = (ex / (g.sigma_center_x_px + 0.00125))
                .abs()
                .max((ey / (g.sigma_center_y_px + 0.00125)).abs());
            if score > worst.0 {
                worst = (score, format!("{what}: error ({ex:+.4}, {ey:+.4}) px"));
            }
        }
    }
    println!(
        "{tested} poses ({off_screen} off the screens skipped), {} crosses; worst centre error {:.2} (sigma + floor/4): {}",
        3 * tested,
        worst.0,
        worst.1
    );
}
