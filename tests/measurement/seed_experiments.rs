//! Seed 001 §3.2–3.4 reproduced on the virtual stereo rig at the image
//! level: every target is rendered in both 2048x1536 cameras as the exact
//! perspective image of a 12 mm circle (blur σ 1 px, noise 1.5 gray levels
//! over 200, `sim::stereo_images`; only the patches around the targets are
//! rendered), located by each of the six target methods and triangulated.
//! The experiments themselves are `poselab::workflows::seed_experiments` (also
//! `poselab seed-experiments`); these tests run them and check the
//! numbers. Print the tables with
//! `cargo test --no-default-features --test measurement seed_experiments -- --nocapture`;
//! the seed's full counts (100 pairs, 100 poses) run with
//! `cargo test --release --no-default-features --test measurement seed_experiments -- --ignored --nocapture`.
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

use imaging::calibrated_rig;
use nalgebra::{Point3, Vector3};
use poselab::cli::seed_experiments::{calibration_text, distance_text, six_d_text};
use poselab::pipeline::geometry::camera::PosedCamera;
use poselab::pipeline::geometry::triangulation::triangulate_point;
use poselab::pipeline::targets::Method;
use poselab::sim::stereo_rig::{StereoRigConfig, VirtualStereoRig};
use poselab::workflows::seed_experiments::calibration::calibration_report;
use poselab::workflows::seed_experiments::distance::{DistanceReport, ErrorStats};
use poselab::workflows::seed_experiments::six_d::SixDReport;
use poselab::workflows::seed_experiments::{
    distance_accuracy, no_progress, six_d_accuracy, DistanceOptions, SeedExperimentError,
    SixDOptions,
};

#[test]
fn seed_3_2_calibration_with_uncertainties() {
    let rig = calibrated_rig();
    let report = calibration_report(rig).unwrap();
    print!("{}", calibration_text(&report));
    for (k, cam) in report.cameras.iter().enumerate() {
        // The tracker's 0.015 mm on the object points is not in the
        // pixel-only error model; at 2 m it is 0.021 px per point, larger
        // than the nine-target barycentre's localisation noise, and the
        // residual variance s² absorbs it. The focal lengths are within 3σ.
        for p in &cam.parameters[..2] {
            assert!(
                (p.refined - p.truth).abs() < 3.0 * p.std,
                "camera {k} {}: {} vs {} ± {}",
                p.name,
                p.refined,
                p.truth,
                p.std
            );
        }
        assert!(cam.refinement_iterations <= 4, "{cam:?}");
    }
    // The rigs as measuring instruments: RMS 3D error of triangulating
    // the projections of a 9x9x9 grid over the volume (true pixels, no
    // noise), after removing the frame's unknown translation (the mean).
    let (single, refined) = (
        report.volume_rms_single_pass_mm,
        report.volume_rms_refined_mm,
    );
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

/// The §3.3 report over `pairs` pairs, every method, 1–4 targets, with
/// the single-pass point-line row; printed, with the missed-sample check.
fn distance_table(pairs: usize) -> DistanceReport {
    let options = DistanceOptions {
        pairs,
        ..DistanceOptions::default()
    };
    let report = distance_accuracy(calibrated_rig(), &options, &mut no_progress).unwrap();
    print!("{}", distance_text(&report));
    for row in &report.rows {
        let missed: usize = row.cells.iter().map(|c| c.missed).sum();
        assert!(
            missed <= row.cells.len() * pairs / 20,
            "{}: {missed} samples missed",
            row.label()
        );
    }
    report
}

/// The cells of `method`'s refined row: (against the tracker, against the
/// truth) for 1–4 targets.
fn cells(report: &DistanceReport, method: Method) -> (Vec<ErrorStats>, Vec<ErrorStats>) {
    let row = report.row(method).expect("every method has a row");
    row.cells
        .iter()
        .map(|c| (c.tracker.expect("measured"), c.truth.expect("measured")))
        .unzip()
}

fn check_distance_table(report: &DistanceReport) {
    // The tracker alone contributes σ = 0.015 √2 = 0.021 mm to each
    // distance (mean |e| ≥ 0.017 mm). The seed: line and point-line
    // 0.033 mm with 1 target, 0.025 mm with 4; the others 0.075 → 0.050.
    let (point_line, point_line_truth) = cells(report, Method::PointLine);
    assert!(
        (0.012..0.06).contains(&point_line[0].mean_abs_mm),
        "point-line, 1 target: {:?}",
        point_line[0]
    );
    for row in &report.rows {
        assert!(
            row.cells
                .iter()
                .all(|c| c.tracker.is_some_and(|e| e.mean_abs_mm < 0.2)),
            "{}: {:?}",
            row.label(),
            row.cells
        );
    }
    // The vision system alone: the gradient methods beat the binary
    // centroid by far, and more targets do not make it worse.
    let (line, binary) = (
        cells(report, Method::Line).1,
        cells(report, Method::BinaryCentroid).1,
    );
    assert!(
        line[0].mean_abs_mm < 0.5 * binary[0].mean_abs_mm,
        "line {line:?} vs binary {binary:?}"
    );
    assert!(
        point_line_truth[3].mean_abs_mm < 1.2 * point_line_truth[0].mean_abs_mm,
        "point-line 4 vs 1 target: {point_line_truth:?}"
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

/// The §3.4 report over `poses` poses, every method, 4/8/18/30 targets;
/// printed, with the missed-pose check.
fn six_d_table(poses: usize) -> SixDReport {
    let options = SixDOptions {
        poses,
        ..SixDOptions::default()
    };
    let report = six_d_accuracy(calibrated_rig(), &options, &mut no_progress).unwrap();
    print!("{}", six_d_text(&report));
    for block in &report.blocks {
        for r in &block.methods {
            assert!(
                r.missed <= poses / 20,
                "{} targets, {}: {} missed",
                block.targets,
                r.method,
                r.missed
            );
        }
    }
    report
}

fn check_six_d_table(report: &SixDReport) {
    let get = |n, m| *report.get(n, m).expect("every count and method");
    let tracker = |n, m| get(n, m).tracker.expect("measured");
    let truth = |n, m| get(n, m).truth.expect("measured");
    // Seed Table I (30 targets, point-line ellipse, with the AX = XB
    // step): 0.039 0.052 0.049 mm, 0.011 0.013 0.004 deg. Without that
    // step the point-line positions come out at or below the seed's.
    let best = tracker(30, Method::PointLine);
    assert!(best[..3].iter().all(|&e| e < 0.06), "{best:?}");
    assert!(best[3..].iter().all(|&e| e < 0.03), "{best:?}");
    // The vision system alone: more targets average the noise down, and
    // the gradient methods beat the binary centroid.
    let pos = |r: [f64; 6]| r[0] + r[1] + r[2];
    assert!(
        pos(truth(30, Method::PointLine)) < pos(truth(4, Method::PointLine)),
        "30 vs 4 targets"
    );
    assert!(
        pos(truth(30, Method::PointLine)) < 0.5 * pos(truth(30, Method::BinaryCentroid)),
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

#[test]
fn cancelling_stops_the_experiment() {
    let mut calls = 0;
    let result = six_d_accuracy(calibrated_rig(), &SixDOptions::default(), &mut |f, _| {
        calls += 1;
        assert!((0.0..=1.0).contains(&f));
        calls < 3
    });
    assert!(matches!(result, Err(SeedExperimentError::Cancelled)));
    assert_eq!(calls, 3);
}
