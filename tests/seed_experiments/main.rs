//! Seed 001 §3.2–3.4 reproduced on the virtual stereo rig at the image
//! level: every target is rendered in both 2048x1536 cameras as the exact
//! perspective image of a 12 mm circle (blur σ 1 px, noise 1.5 gray levels
//! over 200, `sim::stereo_images`; only the patches around the targets are
//! rendered), located by each of the six target methods and triangulated.
//! Print the tables with
//! `cargo test --no-default-features --test seed_experiments -- --nocapture`;
//! the seed's full counts (100 pairs, 100 poses) run with
//! `cargo test --release --no-default-features --test seed_experiments -- --ignored --nocapture`.
//!
//! - §3.2: each camera is calibrated from the 5x5x5 grid (400 mm cube,
//!   ~2 m away) with the nine-target end effector, the tracker's SMR
//!   readings as object points (σ 15 µm), point-line centres, then the
//!   iterative refinement (`pipeline::geometry::iterative_refinement`).
//!   The SMR–barycentre offset is unknown to the calibration; it only
//!   translates the rig frame, as the seed argues.
//! - §3.3: pairs of points 100 mm apart, 1–4 targets per end effector
//!   (barycentre on the SMR), mean |error| and std of the error of the
//!   distance against the tracker's distance, per method.
//! - §3.4: poses (100 mm random walk, roll/pitch/yaw in ±15°) of a rigid
//!   set of 4/8/18/30 targets on a 160 mm circle; vision 6D pose by SVD
//!   relative to the first (reference) pose, compared with the tracker's
//!   6D probe expressed in the target frame. The seed finds the
//!   probe-to-targets transform X by AX = XB (another module); here X is
//!   the simulator's truth, so these numbers exclude that calibration step
//!   and should sit below the seed's Table I.

mod imaging;

use imaging::{barycentre, calibrated_rig, observe, triangulate};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use poselab::pipeline::geometry::camera::{PosedCamera, PARAM_NAMES};
use poselab::pipeline::geometry::pose::euler_deg_from_rotation;
use poselab::pipeline::geometry::rigid::rigid_transform;
use poselab::pipeline::geometry::triangulation::triangulate_point;
use poselab::pipeline::targets::Method;
use poselab::sim::stereo_rig::{CircularTarget, LaserTracker, StereoRigConfig, VirtualStereoRig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The measurement volume's centre (rig frame, mm).
fn centre() -> Point3<f64> {
    Point3::new(0.0, 0.0, StereoRigConfig::default().distance_mm)
}

#[test]
fn seed_3_2_calibration_with_uncertainties() {
    let rig = calibrated_rig();
    println!("§3.2 calibration from rendered images of the 5x5x5 grid (point-line):");
    println!("  parameter, truth, single pass, refined ± 1σ, flag");
    for (k, cal) in rig.calibrations.iter().enumerate() {
        let truth = rig.truth[k].model.params();
        println!(
            "  camera {k}: rms {:.4} px (single pass {:.4}), {} refinement iterations, condition {:.2e}",
            cal.calibration.rms_px,
            cal.single_pass.rms_px,
            cal.history.len(),
            cal.calibration.condition_number
        );
        for (j, p) in cal.calibration.parameters.iter().enumerate() {
            println!(
                "    {:>3} {:>11.6} {:>11.6} {:>11.6} ± {:.2e} {}",
                PARAM_NAMES[j],
                truth[j],
                cal.single_pass.camera.params()[j],
                p.value,
                p.std,
                if p.poorly_observed {
                    "poorly observed"
                } else {
                    ""
                }
            );
        }
        // The tracker's 0.015 mm on the object points is not in the
        // pixel-only error model; at 2 m it is 0.021 px per point, larger
        // than the nine-target barycentre's localisation noise, and the
        // residual variance s² absorbs it. The focal lengths are within 3σ.
        for p in &cal.calibration.parameters[..2] {
            let t = truth[if p.name == "fx" { 0 } else { 1 }];
            assert!(
                (p.value - t).abs() < 3.0 * p.std,
                "camera {k} {}: {} vs {t} ± {}",
                p.name,
                p.value,
                p.std
            );
        }
        assert!(cal.history.len() <= 4, "{:?}", cal.history);
    }
    // The rigs as measuring instruments: RMS 3D error of triangulating
    // the projections of a 9x9x9 grid over the volume (true pixels, no
    // noise), after removing the frame's unknown translation (the mean).
    let grid: Vec<Point3<f64>> = (0..729)
        .map(|i| {
            centre()
                + Vector3::new(
                    50.0 * f64::from(i % 9) - 200.0,
                    50.0 * f64::from((i / 9) % 9) - 200.0,
                    50.0 * f64::from(i / 81) - 200.0,
                )
        })
        .collect();
    let error = |cameras: &[PosedCamera]| {
        let points: Vec<Vector3<f64>> = grid
            .iter()
            .map(|p| {
                let uv: Vec<_> = rig.truth.iter().map(|c| c.project(p).unwrap()).collect();
                triangulate_point(cameras, &uv).unwrap().point_mm - p
            })
            .collect();
        let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
        (points
            .iter()
            .map(|d| (d - mean).norm_squared())
            .sum::<f64>()
            / points.len() as f64)
            .sqrt()
    };
    let (single, refined) = (error(&rig.single_pass), error(&rig.refined));
    println!("  3D error over the volume (RMS, mean removed): single pass {single:.4} mm, refined {refined:.4} mm");
    assert!(
        refined < single,
        "refined {refined} mm vs single pass {single} mm"
    );
}

#[test]
fn the_noise_free_chain_is_exact() {
    // Calibration, triangulation and barycentres at the observation level
    // without noise: the distance error is round-off (the image-level
    // experiments below cannot show this, their renderer has noise).
    let mut sim = VirtualStereoRig::new(StereoRigConfig {
        sigma_px: 0.0,
        ..StereoRigConfig::default()
    })
    .unwrap();
    let smr = poselab::sim::stereo_rig::calibration_grid(&sim.volume_centre(), 400.0);
    let image = sim.observe_points(&smr).unwrap();
    let rig: Vec<PosedCamera> = (0..2)
        .map(|k| {
            let view = poselab::pipeline::geometry::calibration::CalibrationView {
                object_mm: smr.clone(),
                image_px: image.iter().map(|uv| uv[k]).collect(),
            };
            let cal = poselab::pipeline::geometry::calibration::calibrate_camera(
                2048,
                1536,
                &[view],
                &Default::default(),
            )
            .unwrap();
            PosedCamera {
                model: cal.camera,
                rig_from_camera: cal.views[0].camera_from_object.inverse(),
            }
        })
        .collect();
    let a = Point3::new(-50.0, 30.0, 1950.0);
    let b = a + Vector3::new(60.0, 0.0, 80.0);
    let uv = sim.observe_points(&[a, b]).unwrap();
    let ta = triangulate_point(&rig, &uv[0]).unwrap().point_mm;
    let tb = triangulate_point(&rig, &uv[1]).unwrap().point_mm;
    assert!(((tb - ta).norm() - 100.0).abs() < 1e-6);
}

fn in_volume(p: &Point3<f64>) -> bool {
    (p - centre()).iter().all(|d| d.abs() <= 200.0)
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

/// Mean |e| and std of e.
fn stats(errors: &[f64]) -> (f64, f64) {
    let n = errors.len() as f64;
    let mean_abs = errors.iter().map(|e| e.abs()).sum::<f64>() / n;
    let mean = errors.iter().sum::<f64>() / n;
    let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean_abs, std)
}

/// Distance errors (mm) for 1–4 targets per end effector.
type ErrorsPerCount = [Vec<f64>; 4];

/// §3.3 distance errors (mm) against the tracker's distance and against
/// the true 100 mm: `[row][targets − 1]` with one row per method (the
/// refined rig) and a last row for point-line measured with the
/// single-pass rig.
fn distance_errors(pairs: usize, seed: u64) -> (Vec<ErrorsPerCount>, Vec<ErrorsPerCount>) {
    let rig = calibrated_rig();
    let mut tracker = LaserTracker::at960(seed + 1000);
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 3000);
    let rows = Method::ALL.len() + 1;
    let mut errors: Vec<[Vec<f64>; 4]> = (0..rows).map(|_| Default::default()).collect();
    let mut own_errors = errors.clone();
    let mut render_seed = seed << 32;
    let mut done = 0;
    while done < pairs {
        let a = centre()
            + Vector3::new(
                rng.random_range(-200.0..200.0),
                rng.random_range(-200.0..200.0),
                rng.random_range(-200.0..200.0),
            );
        let b = a + 100.0 * random_direction(&mut rng);
        if !in_volume(&b) {
            continue;
        }
        done += 1;
        for n in 1..=4 {
            // Targets around the SMR facing the rig, barycentre on it (one
            // target: on the SMR), 25 mm from it.
            let at = |p: &Point3<f64>| -> Vec<CircularTarget> {
                (0..n)
                    .map(|k| {
                        let angle = std::f64::consts::TAU * k as f64 / n as f64;
                        let r = if n == 1 { 0.0 } else { 25.0 };
                        CircularTarget {
                            centre_mm: p + Vector3::new(r * angle.cos(), r * angle.sin(), 0.0),
                            normal: -Vector3::z_axis(),
                            radius_mm: 6.0,
                        }
                    })
                    .collect()
            };
            render_seed += 2;
            let seen_a = observe(&rig.truth, &at(&a), render_seed);
            let seen_b = observe(&rig.truth, &at(&b), render_seed + 1);
            let reference = (tracker.measure_point(&b) - tracker.measure_point(&a)).norm();
            for row in 0..rows {
                let (m, cameras) = if row < Method::ALL.len() {
                    (row, &rig.refined)
                } else {
                    (Method::ALL.len() - 1, &rig.single_pass)
                };
                let pa = barycentre(&triangulate(cameras, &seen_a[m]));
                let pb = barycentre(&triangulate(cameras, &seen_b[m]));
                if let (Some(pa), Some(pb)) = (pa, pb) {
                    errors[row][n - 1].push((pb - pa).norm() - reference);
                    own_errors[row][n - 1].push((pb - pa).norm() - (b - a).norm());
                }
            }
        }
    }
    (errors, own_errors)
}

fn print_distance_rows(errors: &[[Vec<f64>; 4]], pairs: usize) -> Vec<[(f64, f64); 4]> {
    println!("  method                  1 target        2              3              4");
    let mut table = Vec::new();
    for (row, per_n) in errors.iter().enumerate() {
        let name = Method::ALL
            .get(row)
            .map_or("point-line, single pass".to_string(), |m| {
                m.name().to_string()
            });
        let cells: [(f64, f64); 4] = std::array::from_fn(|n| stats(&per_n[n]));
        let missed: usize = per_n.iter().map(|e| pairs - e.len()).sum();
        println!(
            "  {name:<24}{}{}",
            cells
                .iter()
                .map(|(m, s)| format!("{m:.4}/{s:.4}  "))
                .collect::<String>(),
            if missed > 0 {
                format!("({missed} missed)")
            } else {
                String::new()
            }
        );
        assert!(
            missed <= per_n.len() * pairs / 20,
            "{name}: {missed} samples missed"
        );
        table.push(cells);
    }
    table
}

/// Per method row: (mean |e|, std e) for 1–4 targets.
type DistanceRows = Vec<[(f64, f64); 4]>;

/// The §3.3 tables against the tracker and against the truth.
type DistanceTables = (DistanceRows, DistanceRows);

/// The §3.3 tables (against the tracker, against the truth).
fn distance_table(pairs: usize) -> DistanceTables {
    let (errors, own) = distance_errors(pairs, 11);
    println!("§3.3 distance accuracy, {pairs} pairs 100 mm apart (mm): mean |e| / std e");
    println!(" against the tracker's distance (the seed's measure):");
    let tracker = print_distance_rows(&errors, pairs);
    println!(" against the true distance (the vision system alone):");
    let truth = print_distance_rows(&own, pairs);
    (tracker, truth)
}

fn check_distance_table((tracker, truth): &DistanceTables) {
    // The tracker alone contributes σ = 0.015 √2 = 0.021 mm to each
    // distance (mean |e| ≥ 0.017 mm). The seed: line and point-line
    // 0.033 mm with 1 target, 0.025 mm with 4; the others 0.075 → 0.050.
    let point_line = tracker[5];
    assert!(
        (0.012..0.06).contains(&point_line[0].0),
        "point-line, 1 target: {:?}",
        point_line[0]
    );
    for (row, cells) in tracker.iter().enumerate() {
        assert!(cells.iter().all(|(m, _)| *m < 0.2), "row {row}: {cells:?}");
    }
    // The vision system alone: the gradient methods beat the binary
    // centroid by far, and more targets do not make it worse.
    let (line, binary) = (truth[4], truth[1]);
    assert!(
        line[0].0 < 0.5 * binary[0].0,
        "line {line:?} vs binary {binary:?}"
    );
    assert!(
        truth[5][3].0 < 1.2 * truth[5][0].0,
        "point-line 4 vs 1 target: {:?}",
        truth[5]
    );
}

#[test]
fn seed_3_3_distance_accuracy() {
    // 30 pairs keep the debug-build CI run short; the ignored test below
    // runs the seed's 100.
    check_distance_table(&distance_table(30));
}

#[test]
#[ignore = "the seed's full 100 pairs: run in release with --ignored"]
fn seed_3_3_distance_accuracy_full() {
    check_distance_table(&distance_table(100));
}

/// The §3.4 target layout: `n` targets on a 160 mm circle, half on the
/// probe's top panel (upper half circle, 10 mm nearer the cameras), half
/// on its bottom panel (10 mm farther), 10° clear of the panels' joints.
/// With 30 targets neighbours are 16 mm apart on the circle, ~20 px in
/// the image at ±15°, so no two 17 px images touch.
fn six_d_layout(n: usize) -> Vec<Point3<f64>> {
    let half = n / 2;
    (0..n)
        .map(|k| {
            let (panel, i) = (k / half, k % half);
            let span = 160.0f64;
            let step = if half > 1 {
                span / (half - 1) as f64
            } else {
                0.0
            };
            let angle = (190.0 + 180.0 * panel as f64 + step * i as f64).to_radians();
            let z = if panel == 0 { -10.0 } else { 10.0 };
            Point3::new(80.0 * angle.cos(), 80.0 * angle.sin(), z)
        })
        .collect()
}

/// §3.4 RMS of (x, y, z, Rx, Ry, Rz) errors (mm, deg) of one method.
#[derive(Debug, Clone, Copy)]
struct PoseRms {
    /// Against the tracker's 6D probe (the seed's measure).
    tracker: [f64; 6],
    /// Against the true motion (the vision system alone).
    truth: [f64; 6],
    /// Poses the method could not measure.
    missed: usize,
}

/// §3.4: per method, the RMS errors over `poses` poses.
fn pose_accuracy(targets: usize, poses: usize, seed: u64) -> Vec<PoseRms> {
    let rig = calibrated_rig();
    let cameras = &rig.refined;
    let mut tracker = LaserTracker::at960(seed + 1000);
    let body = six_d_layout(targets);
    let tmac_from_body = Isometry3::from_parts(
        Translation3::new(12.0, -7.0, 95.0),
        UnitQuaternion::from_euler_angles(0.02, -0.01, 0.5),
    );
    let render = |rig_from_body: &Isometry3<f64>, seed: u64| {
        let normal: Unit<Vector3<f64>> = rig_from_body.rotation * -Vector3::z_axis();
        let t: Vec<CircularTarget> = body
            .iter()
            .map(|p| CircularTarget {
                centre_mm: rig_from_body * p,
                normal,
                radius_mm: 6.0,
            })
            .collect();
        observe(&rig.truth, &t, seed)
    };
    let c = centre();
    let reference = Isometry3::translation(c.x, c.y, c.z);
    let seen0 = render(&reference, seed << 32);
    let q0: Vec<Vec<Option<Point3<f64>>>> = seen0.iter().map(|s| triangulate(cameras, s)).collect();
    // The target frame s: at the body's barycentre, parallel to the rig
    // at the reference pose; X = tmac_from_s.
    let body_centre = body.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / body.len() as f64;
    let body_from_s = Isometry3::translation(body_centre.x, body_centre.y, body_centre.z);
    let tmac_from_s = tmac_from_body * body_from_s;
    let tmac0 = tracker.measure_pose(&(reference * tmac_from_body.inverse()));
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 3000);
    let mut position = c;
    let mut sums = vec![[0.0; 6]; Method::ALL.len()];
    let mut own_sums = sums.clone();
    let mut counts = vec![0usize; Method::ALL.len()];
    for i in 0..poses {
        position = loop {
            let p = position + 100.0 * random_direction(&mut rng);
            if in_volume(&p) {
                break p;
            }
        };
        let (a, b, g) = (
            rng.random_range(-15.0f64..15.0),
            rng.random_range(-15.0f64..15.0),
            rng.random_range(-15.0f64..15.0),
        );
        let rig_from_body = Isometry3::from_parts(
            Translation3::from(position.coords),
            UnitQuaternion::from_euler_angles(a.to_radians(), b.to_radians(), g.to_radians()),
        );
        let seen = render(&rig_from_body, (seed << 32) + 1 + i as u64);
        let tmac_i = tracker.measure_pose(&(rig_from_body * tmac_from_body.inverse()));
        let tracker_motion = tmac_from_s.inverse() * tmac0.inverse() * tmac_i * tmac_from_s;
        let true_motion = (reference * body_from_s).inverse() * rig_from_body * body_from_s;
        for m in 0..Method::ALL.len() {
            let qi = triangulate(cameras, &seen[m]);
            let (from, to): (Vec<Point3<f64>>, Vec<Point3<f64>>) = q0[m]
                .iter()
                .zip(&qi)
                .filter_map(|(p, q)| Some((*p.as_ref()?, *q.as_ref()?)))
                .unzip();
            if from.len() < 3 || from.len() + 1 < body.len() {
                continue;
            }
            // Relative motion of s from the reference, in the s0 frame
            // (s0 at the reference's triangulated barycentre).
            let s0 =
                from.iter().fold(Vector3::zeros(), |acc, p| acc + p.coords) / from.len() as f64;
            let rig_from_s0 = Isometry3::translation(s0.x, s0.y, s0.z);
            let motion = rigid_transform(&from, &to, None).unwrap().to_from_from;
            let vision = rig_from_s0.inverse() * motion * rig_from_s0;
            for (reference, sums) in [
                (&tracker_motion, &mut sums[m]),
                (&true_motion, &mut own_sums[m]),
            ] {
                let dt = vision.translation.vector - reference.translation.vector;
                let (rx, ry, rz) =
                    euler_deg_from_rotation(&(reference.rotation.inverse() * vision.rotation));
                for (s, e) in sums.iter_mut().zip([dt.x, dt.y, dt.z, rx, ry, rz]) {
                    *s += e * e;
                }
            }
            counts[m] += 1;
        }
    }
    let rms = |s: &[f64; 6], n: usize| s.map(|v| (v / n.max(1) as f64).sqrt());
    (0..Method::ALL.len())
        .map(|m| PoseRms {
            tracker: rms(&sums[m], counts[m]),
            truth: rms(&own_sums[m], counts[m]),
            missed: poses - counts[m],
        })
        .collect()
}

fn six_d_table(poses: usize) -> Vec<Vec<PoseRms>> {
    println!("§3.4 6D accuracy, RMS over {poses} poses: Δx Δy Δz (mm) | ΔRx ΔRy ΔRz (deg)");
    println!("  targets method            against the tracker                        | against the truth");
    let mut table = Vec::new();
    for n in [4, 8, 18, 30] {
        let rows = pose_accuracy(n, poses, 21);
        for (m, r) in rows.iter().enumerate() {
            let f = |v: &[f64; 6]| {
                format!(
                    "{:.4} {:.4} {:.4} | {:.4} {:.4} {:.4}",
                    v[0], v[1], v[2], v[3], v[4], v[5]
                )
            };
            println!(
                "  {:>2}      {:<16}  {}  ||  {}{}",
                n,
                Method::ALL[m].name(),
                f(&r.tracker),
                f(&r.truth),
                if r.missed > 0 {
                    format!("  ({} poses missed)", r.missed)
                } else {
                    String::new()
                }
            );
            assert!(
                r.missed <= poses / 20,
                "{n} targets, {}: {} missed",
                Method::ALL[m],
                r.missed
            );
        }
        table.push(rows);
    }
    table
}

fn check_six_d_table(table: &[Vec<PoseRms>]) {
    // Seed Table I (30 targets, point-line ellipse, with the AX = XB
    // step): 0.039 0.052 0.049 mm, 0.011 0.013 0.004 deg. Without that
    // step the point-line positions come out at or below the seed's.
    let best = table[3][5].tracker;
    assert!(best[..3].iter().all(|&e| e < 0.06), "{best:?}");
    assert!(best[3..].iter().all(|&e| e < 0.03), "{best:?}");
    // The vision system alone: more targets average the noise down, and
    // the gradient methods beat the binary centroid.
    let pos = |r: &[f64; 6]| r[0] + r[1] + r[2];
    assert!(
        pos(&table[3][5].truth) < pos(&table[0][5].truth),
        "30 vs 4 targets"
    );
    assert!(
        pos(&table[3][5].truth) < 0.5 * pos(&table[3][1].truth),
        "point-line vs binary centroid"
    );
}

#[test]
fn seed_3_4_six_d_accuracy() {
    // 25 poses in the debug-build CI run; the ignored test runs 100.
    check_six_d_table(&six_d_table(25));
}

#[test]
#[ignore = "the seed's full 100 poses: run in release with --ignored"]
fn seed_3_4_six_d_accuracy_full() {
    check_six_d_table(&six_d_table(100));
}
