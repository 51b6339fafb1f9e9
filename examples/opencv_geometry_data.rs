//! Writes independent, seeded synthetic data for comparing poselab's
//! geometry with OpenCV's (`scripts/compare_opencv_geometry.py`):
//!
//! ```text
//! cargo run --release --no-default-features --example opencv_geometry_data -- OUT_DIR [TRIALS]
//! ```
//!
//! Into `OUT_DIR` (created) go, for `TRIALS` (default 50) noise draws:
//! - `grid_tNN_camK.json`: the seed's non-planar 5x5x5 grid (400 mm cube at
//!   2 m) seen by camera K of the virtual rig, one view, and
//!   `board_tNN.json`: eight random views of a planar 12x9 board (40 mm
//!   pitch, 0.9–1.3 m, tilted up to 35°) seen by camera 0 — both in the
//!   FORMATS.md `calibrate-camera` input form, image points with Gaussian
//!   noise of σ = 0.05 px per axis, exact object points;
//! - `tri_tNN.json`: 200 random points of the volume seen by both cameras
//!   (σ = 0.05 px), FORMATS.md `triangulate` input, with `rig.json` (the
//!   true rig) and `tri_tNN_truth.json` (the points);
//! - `undistort.json`: raw pixels over the whole image of each camera (the
//!   distortion of a 41x31 grid of ideal points), the ideal normalised
//!   coordinates they came from, and poselab's undistortion of them (the
//!   library has no undistort subcommand);
//! - `manifest.json`: the true cameras, the noise, the files, and the
//!   triangulation's propagated noise floor (mm RMS) from poselab's own
//!   covariance at the true points.
//!
//! The seeds (1000 + trial) differ from every test's.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use poselab::formats::camera_file::write_rig;
use poselab::pipeline::geometry::camera::{CameraModel, PosedCamera};
use poselab::pipeline::geometry::triangulation::triangulate_point;
use poselab::sim::stereo_rig::{calibration_grid, true_cameras, StereoRigConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde_json::{json, Value};

const SIGMA_PX: f64 = 0.05;

fn noisy(p: Point2<f64>, noise: &Normal<f64>, rng: &mut ChaCha8Rng) -> [f64; 2] {
    [p.x + noise.sample(rng), p.y + noise.sample(rng)]
}

/// One view: board corners (mm) and their noisy image points (px).
type View = (Vec<Point3<f64>>, Vec<[f64; 2]>);

fn calibration_file(model: &CameraModel, views: &[View]) -> Value {
    json!({
        "format": 1,
        "width": model.width,
        "height": model.height,
        "views": views.iter().map(|(object, image)| json!({
            "object": object.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
            "image": image,
        })).collect::<Vec<_>>(),
    })
}

/// Eight random board poses whose 108 corners all project into the image.
fn board_views(camera: &CameraModel, noise: &Normal<f64>, rng: &mut ChaCha8Rng) -> Vec<View> {
    let board: Vec<Point3<f64>> = (0..108)
        .map(|i| Point3::new(f64::from(i % 12) * 40.0, f64::from(i / 12) * 40.0, 0.0))
        .collect();
    let centre = Vector3::new(220.0, 160.0, 0.0);
    let mut views = Vec::new();
    while views.len() < 8 {
        let tilt = 35f64.to_radians();
        let rotation = UnitQuaternion::from_euler_angles(
            rng.random_range(-tilt..tilt),
            rng.random_range(-tilt..tilt),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        );
        let at = Vector3::new(
            rng.random_range(-150.0..150.0),
            rng.random_range(-100.0..100.0),
            rng.random_range(900.0..1300.0),
        );
        let pose = Isometry3::from_parts(Translation3::from(at - rotation * centre), rotation);
        let pixels: Option<Vec<Point2<f64>>> = board
            .iter()
            .map(|p| {
                camera.project(&(pose * p)).ok().filter(|uv| {
                    uv.x > 10.0
                        && uv.y > 10.0
                        && uv.x < f64::from(camera.width) - 10.0
                        && uv.y < f64::from(camera.height) - 10.0
                })
            })
            .collect();
        if let Some(pixels) = pixels {
            let image = pixels.iter().map(|uv| noisy(*uv, noise, rng)).collect();
            views.push((board.clone(), image));
        }
    }
    views
}

fn write(dir: &Path, name: &str, value: &Value) {
    std::fs::write(dir.join(name), value.to_string()).expect("write output file");
}

fn camera_json(c: &PosedCamera) -> Value {
    let p = c.model.params();
    json!({"fx": p[0], "fy": p[1], "cx": p[2], "cy": p[3], "k1": p[4], "k2": p[5], "p1": p[6], "p2": p[7], "k3": p[8],
           "width": c.model.width, "height": c.model.height})
}

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(dir) = args.next().map(PathBuf::from) else {
        eprintln!("usage: opencv_geometry_data OUT_DIR [TRIALS]");
        std::process::exit(2);
    };
    let trials: usize = args
        .next()
        .map_or(50, |t| t.parse().expect("TRIALS is a count"));
    std::fs::create_dir_all(&dir).expect("create OUT_DIR");
    let config = StereoRigConfig::default();
    let cameras = true_cameras(&config);
    let centre = Point3::new(0.0, 0.0, config.distance_mm);
    let noise = Normal::new(0.0, SIGMA_PX).expect("positive sigma");
    std::fs::write(dir.join("rig.json"), write_rig(&cameras)).expect("write rig");

    let (mut grids, mut boards, mut tris) = (Vec::new(), Vec::new(), Vec::new());
    let mut floor_sum = 0.0;
    let mut floor_n = 0.0;
    for t in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + t as u64);
        let grid = calibration_grid(&centre, 400.0);
        for (k, cam) in cameras.iter().enumerate() {
            let image = grid
                .iter()
                .map(|p| noisy(cam.project(p).expect("grid in view"), &noise, &mut rng))
                .collect();
            let name = format!("grid_t{t:02}_cam{k}.json");
            write(
                &dir,
                &name,
                &calibration_file(&cam.model, &[(grid.clone(), image)]),
            );
            grids.push(json!({"file": name, "camera": k, "trial": t}));
        }
        let name = format!("board_t{t:02}.json");
        let views = board_views(&cameras[0].model, &noise, &mut rng);
        write(&dir, &name, &calibration_file(&cameras[0].model, &views));
        boards.push(json!({"file": name, "camera": 0, "trial": t}));

        let points: Vec<Point3<f64>> = (0..200)
            .map(|_| {
                centre
                    + Vector3::new(
                        rng.random_range(-200.0..200.0),
                        rng.random_range(-200.0..200.0),
                        rng.random_range(-200.0..200.0),
                    )
            })
            .collect();
        let obs: Vec<Value> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let uv: Vec<[f64; 2]> = cameras
                    .iter()
                    .map(|c| noisy(c.project(p).expect("volume in view"), &noise, &mut rng))
                    .collect();
                json!({"id": format!("p{i}"), "uv": uv})
            })
            .collect();
        for p in &points {
            let uv: Vec<Point2<f64>> = cameras.iter().map(|c| c.project(p).unwrap()).collect();
            let exact = triangulate_point(&cameras, &uv).expect("exact pixels triangulate");
            floor_sum += exact.covariance_per_px2.trace() * SIGMA_PX * SIGMA_PX;
            floor_n += 1.0;
        }
        let (obs_name, truth_name) = (
            format!("tri_t{t:02}.json"),
            format!("tri_t{t:02}_truth.json"),
        );
        write(&dir, &obs_name, &json!({"format": 1, "points": obs}));
        write(
            &dir,
            &truth_name,
            &json!({"points": points.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>()}),
        );
        tris.push(json!({"obs": obs_name, "truth": truth_name, "trial": t}));
    }

    let undistort: Vec<Value> = cameras
        .iter()
        .map(|cam| {
            let m = &cam.model;
            let i = &m.intrinsics;
            // Ideal points whose raw pixels cover the image to its corners.
            let (mut raw, mut ideal, mut ours) = (Vec::new(), Vec::new(), Vec::new());
            for row in 0..31 {
                for col in 0..41 {
                    let u = f64::from(col) / 40.0 * f64::from(m.width - 1);
                    let v = f64::from(row) / 30.0 * f64::from(m.height - 1);
                    let x = Vector2::new((u - i.cx) / i.fx, (v - i.cy) / i.fy);
                    let pixel = m.pixel_of_normalized(x);
                    let back = m
                        .undistort_to_normalized(&pixel)
                        .expect("inside the lens's fold");
                    raw.push([pixel.x, pixel.y]);
                    ideal.push([x.x, x.y]);
                    ours.push([back.x, back.y]);
                }
            }
            json!({"camera": camera_json(cam), "raw_px": raw, "ideal": ideal, "poselab": ours})
        })
        .collect();
    write(&dir, "undistort.json", &json!({"cameras": undistort}));

    write(
        &dir,
        "manifest.json",
        &json!({
            "sigma_px": SIGMA_PX,
            "trials": trials,
            "cameras": cameras.iter().map(camera_json).collect::<Vec<_>>(),
            "grid": grids,
            "board": boards,
            "triangulation": {"rig": "rig.json", "trials": tris,
                              "noise_floor_mm": (floor_sum / floor_n).sqrt()},
            "undistort": "undistort.json",
        }),
    );
    println!("wrote {trials} trials to {}", dir.display());
}
