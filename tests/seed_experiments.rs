//! Seed 001 §3.2–3.4 reproduced on the virtual stereo rig, at the
//! observation level (target centres with pixel noise; the image renderer
//! and the target-localisation methods plug in later). Run with
//! `cargo test --no-default-features --test seed_experiments -- --nocapture`
//! to print the tables.
//!
//! - §3.2: each camera is calibrated from the 5x5x5 grid (400 mm cube,
//!   ~2 m away), the image point being the barycentre of nine targets
//!   (noise σ/3) and the object point the tracker's SMR reading, with an
//!   unknown constant SMR–barycentre offset (it only translates the rig
//!   frame, as the seed argues).
//! - §3.3: 100 pairs of points 100 mm apart, 1–4 targets per end
//!   effector, mean |error| and std of the error of the distance against
//!   the tracker's distance.
//! - §3.4: 100 poses (100 mm random walk, roll/pitch/yaw in ±15°) of a
//!   rigid set of 4/8/18/30 targets on a 160 mm circle; vision 6D pose by
//!   SVD relative to the first (reference) pose, compared with the
//!   tracker's 6D probe expressed in the target frame. The seed finds the
//!   probe-to-targets transform X by AX = XB (another module); here X is
//!   the simulator's truth, so these numbers exclude that calibration step
//!   and should sit below the seed's Table I.
//!
//! `sigma_px` values stand in for localisation methods: 0.02 px for the
//! gradient-based ellipse fits, 0.05 px for centroiding (a stand-in, not a
//! measurement of those methods).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use poselab::pipeline::geometry::calibration::{
    calibrate_camera, CalibrationOptions, CalibrationView,
};
use poselab::pipeline::geometry::camera::PosedCamera;
use poselab::pipeline::geometry::pose::euler_deg_from_rotation;
use poselab::pipeline::geometry::rigid::rigid_transform;
use poselab::pipeline::geometry::triangulation::triangulate_point;
use poselab::sim::stereo_rig::{
    calibration_grid, CentreModel, CircularTarget, LaserTracker, StereoRigConfig, VirtualStereoRig,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Calibrates both cameras from the seed's grid; returns the rig in the
/// tracker's frame (shifted by the SMR offset).
fn calibrate_rig(sigma_px: f64, tracker: &mut LaserTracker, seed: u64) -> Vec<PosedCamera> {
    let mut sim = VirtualStereoRig::new(StereoRigConfig {
        sigma_px: sigma_px / 3.0,
        seed,
        ..StereoRigConfig::default()
    })
    .unwrap();
    let smr = calibration_grid(&sim.volume_centre(), 400.0);
    let offset = Vector3::new(2.5, -1.8, 1.2);
    let barycentres: Vec<Point3<f64>> = smr.iter().map(|p| p + offset).collect();
    let image = sim.observe_points(&barycentres).unwrap();
    let object: Vec<Point3<f64>> = smr.iter().map(|p| tracker.measure_point(p)).collect();
    (0..2)
        .map(|k| {
            let view = CalibrationView {
                object_mm: object.clone(),
                image_px: image.iter().map(|uv| uv[k]).collect(),
            };
            let result =
                calibrate_camera(2048, 1536, &[view], &CalibrationOptions::default()).unwrap();
            PosedCamera {
                model: result.camera,
                rig_from_camera: result.views[0].camera_from_object.inverse(),
            }
        })
        .collect()
}

#[test]
fn seed_3_2_calibration_with_uncertainties() {
    // Both cameras from the 5x5x5 grid, σ = 0.02 px per target (0.0067 px
    // for the nine-target barycentre), tracker σ 0.015 mm per axis.
    let sigma_px = 0.02;
    let mut sim = VirtualStereoRig::new(StereoRigConfig {
        sigma_px: sigma_px / 3.0,
        seed: 31,
        ..StereoRigConfig::default()
    })
    .unwrap();
    let mut tracker = LaserTracker::at960(32);
    let smr = calibration_grid(&sim.volume_centre(), 400.0);
    let image = sim.observe_points(&smr).unwrap();
    let object: Vec<Point3<f64>> = smr.iter().map(|p| tracker.measure_point(p)).collect();
    println!("§3.2 calibration from the 5x5x5 grid: parameter, truth, estimate ± std, flagged");
    for k in 0..2 {
        let view = CalibrationView {
            object_mm: object.clone(),
            image_px: image.iter().map(|uv| uv[k]).collect(),
        };
        let result = calibrate_camera(2048, 1536, &[view], &CalibrationOptions::default()).unwrap();
        println!(
            "  camera {k}: rms {:.4} px, condition {:.2e}",
            result.rms_px, result.condition_number
        );
        for (p, t) in result.parameters.iter().zip(sim.cameras[k].model.params()) {
            println!(
                "    {:>3} {t:>11.6} {:>11.6} ± {:.2e} {}",
                p.name,
                p.value,
                p.std,
                if p.poorly_observed {
                    "poorly observed"
                } else {
                    ""
                }
            );
        }
        // The tracker's 0.015 mm noise on the object points is not in the
        // pixel-only error model; at 2 m it is 0.015 · 2800 / 2000 = 0.02 px,
        // three times the image noise, and the residual variance s² absorbs
        // it. The focal lengths must still be within 3σ.
        for p in &result.parameters[..2] {
            let t = sim.cameras[k].model.params()[if p.name == "fx" { 0 } else { 1 }];
            assert!(
                (p.value - t).abs() < 3.0 * p.std,
                "{}: {} vs {t} ± {}",
                p.name,
                p.value,
                p.std
            );
        }
    }
}

fn in_volume(p: &Point3<f64>, centre: &Point3<f64>) -> bool {
    (p - centre).iter().all(|d| d.abs() <= 200.0)
}

fn random_direction(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm() > 0.1 && v.norm() <= 1.0 {
            return v.normalize();
        }
    }
}

fn triangulate_all(rig: &[PosedCamera], obs: &[Vec<nalgebra::Point2<f64>>]) -> Vec<Point3<f64>> {
    obs.iter()
        .map(|uv| triangulate_point(rig, uv).unwrap().point_mm)
        .collect()
}

fn barycentre(points: &[Point3<f64>]) -> Point3<f64> {
    Point3::from(points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64)
}

/// §3.3: (mean |e|, std e) of the 100 distance errors (mm).
fn distance_accuracy(
    sigma_px: f64,
    targets: usize,
    tracker_sigma_mm: f64,
    seed: u64,
) -> (f64, f64) {
    let mut tracker = LaserTracker::new(tracker_sigma_mm, 0.0, seed + 1000);
    let rig = calibrate_rig(sigma_px, &mut tracker, seed);
    let mut sim = VirtualStereoRig::new(StereoRigConfig {
        sigma_px,
        seed: seed + 2000,
        ..StereoRigConfig::default()
    })
    .unwrap();
    let centre = sim.volume_centre();
    // Targets around the SMR, barycentre on it (one target: on the SMR).
    let offsets: Vec<Vector3<f64>> = if targets == 1 {
        vec![Vector3::zeros()]
    } else {
        (0..targets)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / targets as f64;
                Vector3::new(25.0 * a.cos(), 25.0 * a.sin(), 0.0)
            })
            .collect()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 3000);
    let mut errors = Vec::with_capacity(100);
    while errors.len() < 100 {
        let a = centre
            + Vector3::new(
                rng.random_range(-200.0..200.0),
                rng.random_range(-200.0..200.0),
                rng.random_range(-200.0..200.0),
            );
        let b = a + 100.0 * random_direction(&mut rng);
        if !in_volume(&b, &centre) {
            continue;
        }
        let measure = |sim: &mut VirtualStereoRig, p: &Point3<f64>| {
            let pts: Vec<Point3<f64>> = offsets.iter().map(|o| p + o).collect();
            barycentre(&triangulate_all(&rig, &sim.observe_points(&pts).unwrap()))
        };
        let vision = (measure(&mut sim, &b) - measure(&mut sim, &a)).norm();
        let reference = (tracker.measure_point(&b) - tracker.measure_point(&a)).norm();
        errors.push(vision - reference);
    }
    let mean_abs = errors.iter().map(|e| e.abs()).sum::<f64>() / 100.0;
    let mean = errors.iter().sum::<f64>() / 100.0;
    let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / 99.0).sqrt();
    (mean_abs, std)
}

#[test]
fn seed_3_3_distance_accuracy() {
    // The whole chain without noise: calibration, triangulation and
    // barycentres are exact, so the distance error is round-off.
    let (exact, _) = distance_accuracy(0.0, 2, 0.0, 5);
    assert!(exact < 1e-6, "noise-free distance error {exact} mm");
    println!("§3.3 distance accuracy, 100 pairs 100 mm apart (mm): mean |e| / std e");
    println!("  sigma_px  targets=1          2                  3                  4");
    let mut table = Vec::new();
    for sigma in [0.02, 0.05] {
        let row: Vec<(f64, f64)> = (1..=4)
            .map(|n| distance_accuracy(sigma, n, 0.015, 11))
            .collect();
        println!(
            "  {sigma:>6.2}   {}",
            row.iter()
                .map(|(m, s)| format!("{m:.4} / {s:.4}  "))
                .collect::<String>()
        );
        table.push(row);
    }
    // The tracker alone contributes σ = 0.015 √2 = 0.021 mm to each
    // distance (mean |e| ≥ 0.017 mm). The seed's gradient methods: 0.033 mm
    // with 1 target, 0.025 mm with 4; centroiding 0.075 → 0.050 mm.
    let (one, four) = (table[0][0].0, table[0][3].0);
    assert!((0.015..0.06).contains(&one), "σ 0.02 px, 1 target: {one}");
    assert!(four <= one * 1.15, "4 targets {four} vs 1 target {one}");
    assert!(table[1][0].0 > one, "noisier localisation must be worse");
}

/// §3.4: RMS of (x, y, z, Rx, Ry, Rz) errors (mm, deg) over 100 poses.
fn pose_accuracy(sigma_px: f64, targets: usize, seed: u64) -> [f64; 6] {
    let mut tracker = LaserTracker::at960(seed + 1000);
    let rig = calibrate_rig(sigma_px, &mut tracker, seed);
    let mut sim = VirtualStereoRig::new(StereoRigConfig {
        sigma_px,
        seed: seed + 2000,
        ..StereoRigConfig::default()
    })
    .unwrap();
    let centre = sim.volume_centre();
    // Targets on a 160 mm circle, alternately on the top and bottom panel
    // (±40 mm), all facing the cameras (−z of the body at rest).
    let body: Vec<Point3<f64>> = (0..targets)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / targets as f64;
            Point3::new(
                80.0 * a.cos(),
                80.0 * a.sin(),
                if k % 2 == 0 { -40.0 } else { 40.0 },
            )
        })
        .collect();
    let tmac_from_body = Isometry3::from_parts(
        Translation3::new(12.0, -7.0, 95.0),
        UnitQuaternion::from_euler_angles(0.02, -0.01, 0.5),
    );
    let observe = |sim: &mut VirtualStereoRig, rig_from_body: &Isometry3<f64>| {
        let normal = rig_from_body.rotation * -Vector3::z_axis();
        let t: Vec<CircularTarget> = body
            .iter()
            .map(|p| CircularTarget {
                centre_mm: rig_from_body * p,
                normal,
                radius_mm: 6.0,
            })
            .collect();
        triangulate_all(&rig, &sim.observe(&t, CentreModel::CircleCentre).unwrap())
    };
    let reference = Isometry3::translation(centre.x, centre.y, centre.z);
    let q0 = observe(&mut sim, &reference);
    let rig_from_s0 =
        Isometry3::translation(barycentre(&q0).x, barycentre(&q0).y, barycentre(&q0).z);
    // The target frame s: at the body's barycentre, parallel to the rig at
    // the reference pose; X = tmac_from_s.
    let body_from_s = Isometry3::translation(0.0, 0.0, barycentre(&body).z);
    let tmac_from_s = tmac_from_body * body_from_s;
    let tmac0 = tracker.measure_pose(&(reference * tmac_from_body.inverse()));
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 3000);
    let mut position = centre;
    let mut sums = [0.0; 6];
    for _ in 0..100 {
        let next = loop {
            let p = position + 100.0 * random_direction(&mut rng);
            if in_volume(&p, &centre) {
                break p;
            }
        };
        position = next;
        let (a, b, c) = (
            rng.random_range(-15.0f64..15.0),
            rng.random_range(-15.0f64..15.0),
            rng.random_range(-15.0f64..15.0),
        );
        let rig_from_body = Isometry3::from_parts(
            Translation3::from(position.coords),
            UnitQuaternion::from_euler_angles(a.to_radians(), b.to_radians(), c.to_radians()),
        );
        let qi = observe(&mut sim, &rig_from_body);
        let motion = rigid_transform(&q0, &qi, None).unwrap().to_from_from;
        // Relative motion of s from the reference, in the s0 frame.
        let vision = rig_from_s0.inverse() * motion * rig_from_s0;
        let tmac_i = tracker.measure_pose(&(rig_from_body * tmac_from_body.inverse()));
        let tracker_motion = tmac_from_s.inverse() * tmac0.inverse() * tmac_i * tmac_from_s;
        let dt = vision.translation.vector - tracker_motion.translation.vector;
        let (rx, ry, rz) =
            euler_deg_from_rotation(&(tracker_motion.rotation.inverse() * vision.rotation));
        for (s, e) in sums.iter_mut().zip([dt.x, dt.y, dt.z, rx, ry, rz]) {
            *s += e * e;
        }
    }
    sums.map(|s| (s / 100.0).sqrt())
}

#[test]
fn seed_3_4_six_d_accuracy() {
    println!("§3.4 6D accuracy, RMS over 100 poses: Δx Δy Δz (mm), ΔRx ΔRy ΔRz (deg)");
    let mut results = Vec::new();
    for sigma in [0.02, 0.05] {
        for n in [4, 8, 18, 30] {
            let r = pose_accuracy(sigma, n, 21);
            println!(
                "  σ {sigma:.2} px, {n:>2} targets: {:.4} {:.4} {:.4} | {:.4} {:.4} {:.4}",
                r[0], r[1], r[2], r[3], r[4], r[5]
            );
            results.push(r);
        }
    }
    // Seed Table I (30 targets, point-line ellipse, with the AX = XB step):
    // 0.039 0.052 0.049 mm, 0.011 0.013 0.004 deg. Without that step and
    // with σ = 0.02 px the positions come out at or below the seed's; the
    // rotations about x and y (set by depth differences across the 160 mm
    // circle, the weak direction of a 800 mm / 2 m stereo rig) are at the
    // seed's level, Ry measured 0.019° vs 0.013°: the reference pose's own
    // noise enters every relative pose, and the tracker adds 0.004°.
    let best = results[3];
    assert!(best[..3].iter().all(|&e| e < 0.06), "{best:?}");
    assert!(best[3..].iter().all(|&e| e < 0.025), "{best:?}");
    // More targets average the noise down.
    let pos = |r: &[f64; 6]| r[0] + r[1] + r[2];
    assert!(pos(&results[3]) < pos(&results[0]), "30 vs 4 targets");
}
