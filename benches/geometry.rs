//! Speed of the geometry core: undistortion, triangulation, the rigid fit,
//! camera calibration, and the iterative calibration from images (one
//! target's fronto-parallel re-localisation, the whole refinement) (release build:
//! `cargo bench --no-default-features --bench geometry`).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::{Point2, Point3, Vector3};
use poselab::pipeline::geometry::calibration::{
    calibrate_camera, CalibrationOptions, CalibrationView,
};
use poselab::pipeline::geometry::ellipse_bias::CircleInCamera;
use poselab::pipeline::geometry::fronto_parallel::relocate_target;
use poselab::pipeline::geometry::iterative_refinement::{calibrate_iteratively, RefinementOptions};
use poselab::pipeline::geometry::rigid::rigid_transform;
use poselab::pipeline::geometry::triangulation::triangulate_point;
use poselab::pipeline::targets::{Method, Params, TargetWorkspace};
use poselab::sim::stereo_images::{ir_render_params, render_calibration_grid};
use poselab::sim::stereo_rig::{
    calibration_end_effector, calibration_grid, StereoRigConfig, VirtualStereoRig,
};
use std::hint::black_box;

fn rig(sigma_px: f64) -> VirtualStereoRig {
    VirtualStereoRig::new(StereoRigConfig {
        sigma_px,
        ..StereoRigConfig::default()
    })
    .expect("valid config")
}

fn bench_undistort(c: &mut Criterion) {
    let cam = rig(0.0).cameras[0].model;
    let pixels: Vec<Point2<f64>> = (0..1000)
        .map(|i| Point2::new((i * 37 % 2048) as f64, (i * 53 % 1536) as f64))
        .collect();
    let mut g = c.benchmark_group("undistort");
    g.throughput(Throughput::Elements(pixels.len() as u64));
    g.bench_function("1000 pixels", |b| {
        b.iter(|| {
            pixels
                .iter()
                .map(|p| {
                    cam.undistort_to_normalized(black_box(p))
                        .map(|x| x.x)
                        .unwrap_or(0.0)
                })
                .sum::<f64>()
        })
    });
    g.finish();
}

fn bench_triangulate(c: &mut Criterion) {
    let mut sim = rig(0.02);
    let points = calibration_grid(&sim.volume_centre(), 400.0);
    let obs = sim.observe_points(&points).expect("visible");
    let mut g = c.benchmark_group("triangulate");
    g.throughput(Throughput::Elements(obs.len() as u64));
    g.bench_function("125 points, 2 cameras", |b| {
        b.iter(|| {
            obs.iter()
                .map(|uv| {
                    triangulate_point(&sim.cameras, black_box(uv))
                        .map(|t| t.point_mm.x)
                        .unwrap_or(0.0)
                })
                .sum::<f64>()
        })
    });
    g.finish();
}

fn bench_rigid(c: &mut Criterion) {
    let mut g = c.benchmark_group("rigid_transform");
    for n in [4usize, 30, 1000] {
        let p: Vec<Point3<f64>> = (0..n)
            .map(|i| {
                Point3::new(
                    (i as f64 * 1.3).sin() * 80.0,
                    (i as f64 * 0.7).cos() * 80.0,
                    (i % 2) as f64 * 40.0,
                )
            })
            .collect();
        let q: Vec<Point3<f64>> = p.iter().map(|x| x + Vector3::new(1.0, 2.0, 3.0)).collect();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                rigid_transform(black_box(&p), black_box(&q), None)
                    .map(|f| f.rms_mm)
                    .unwrap_or(0.0)
            })
        });
    }
    g.finish();
}

fn bench_calibrate(c: &mut Criterion) {
    let mut sim = rig(0.02);
    let grid = calibration_grid(&sim.volume_centre(), 400.0);
    let uv = sim.observe_points(&grid).expect("visible");
    let view = CalibrationView {
        object_mm: grid,
        image_px: uv.iter().map(|u| u[0]).collect(),
    };
    let mut g = c.benchmark_group("calibrate_camera");
    g.sample_size(20);
    g.bench_function("5x5x5 grid, 1 view", |b| {
        b.iter(|| {
            calibrate_camera(
                2048,
                1536,
                black_box(std::slice::from_ref(&view)),
                &CalibrationOptions::default(),
            )
            .map(|r| r.rms_px)
            .unwrap_or(0.0)
        })
    });
    g.finish();
}

fn bench_refinement(c: &mut Criterion) {
    let sim = rig(0.0);
    let camera = sim.cameras[0];
    let grid = calibration_grid(&sim.volume_centre(), 400.0);
    let effector = calibration_end_effector(2);
    let data = render_calibration_grid(&camera, &grid, &grid, &effector, &ir_render_params(), 3)
        .expect("the grid is seen");
    let mut g = c.benchmark_group("iterative_refinement");
    // One seed-sized target (12 mm at 2 m, ~8 px), re-located with the
    // true model: the unit of work of an iteration (1125 per camera).
    let target = effector.targets_at(&grid[62])[4];
    let camera_from_rig = camera.rig_from_camera.inverse();
    let circle = CircleInCamera {
        centre_mm: camera_from_rig * target.centre_mm,
        normal: camera_from_rig.rotation * target.normal,
        radius_mm: target.radius_mm,
    };
    let placed = &data.images[data.views[0].points[62].targets[4].image];
    let mut workspace = TargetWorkspace::default();
    g.bench_function("relocate one target (point-line)", |b| {
        b.iter(|| {
            relocate_target(
                black_box(placed),
                &camera.model,
                &circle,
                Method::PointLine,
                &Params::default(),
                12.0,
                &mut workspace,
            )
            .map(|r| r.pixel.x)
            .unwrap_or(0.0)
        })
    });
    g.sample_size(10);
    g.bench_function("calibrate_iteratively, 5x5x5 grid x 9 targets", |b| {
        b.iter(|| {
            calibrate_iteratively(
                2048,
                1536,
                black_box(&data.views),
                &data.images,
                &RefinementOptions::default(),
            )
            .map(|r| r.calibration.rms_px)
            .unwrap_or(0.0)
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    bench_undistort,
    bench_triangulate,
    bench_rigid,
    bench_calibrate,
    bench_refinement
);
criterion_main!(benches);
