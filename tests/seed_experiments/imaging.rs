//! The image-level pieces of the seed experiments: the stereo rig
//! calibrated from rendered images of the calibration end effector
//! (§3.2, with and without the iterative refinement), and targets rendered
//! in both cameras, located by every method and triangulated.

use std::sync::OnceLock;

use nalgebra::{Point2, Point3, Vector3};
use poselab::pipeline::geometry::camera::PosedCamera;
use poselab::pipeline::geometry::iterative_refinement::{
    calibrate_iteratively, RefinedCalibration, RefinementOptions,
};
use poselab::pipeline::geometry::triangulation::triangulate_point;
use poselab::pipeline::targets::{locate_all_methods, Method, Params};
use poselab::sim::stereo_images::{
    ir_render_params, render_calibration_grid, render_target_patches, PATCH_MARGIN_PX,
};
use poselab::sim::stereo_rig::{
    calibration_end_effector, calibration_grid, true_cameras, CircularTarget, LaserTracker,
    StereoRigConfig,
};

/// The virtual rig's true cameras and their calibrations.
pub struct CalibratedRig {
    /// The simulator's cameras (rig frame).
    pub truth: Vec<PosedCamera>,
    /// Calibrated from raw ellipse centres (tracker frame + SMR offset).
    pub single_pass: Vec<PosedCamera>,
    /// Calibrated with the iterative refinement.
    pub refined: Vec<PosedCamera>,
    /// The refinement's results, per camera.
    pub calibrations: Vec<RefinedCalibration>,
}

/// The rig every experiment uses, calibrated once per test process: the
/// 5x5x5 grid (400 mm cube at 2 m), the nine-target end effector,
/// point-line (seed §3.2), tracker σ 15 µm, sensor noise 1.5 levels.
pub fn calibrated_rig() -> &'static CalibratedRig {
    static RIG: OnceLock<CalibratedRig> = OnceLock::new();
    RIG.get_or_init(|| calibrate(31))
}

fn calibrate(seed: u64) -> CalibratedRig {
    let config = StereoRigConfig::default();
    let truth = true_cameras(&config);
    let smr = calibration_grid(&Point3::new(0.0, 0.0, config.distance_mm), 400.0);
    let mut tracker = LaserTracker::at960(seed);
    let measured: Vec<Point3<f64>> = smr.iter().map(|p| tracker.measure_point(p)).collect();
    let effector = calibration_end_effector(seed + 1);
    let posed = |cal: &poselab::pipeline::geometry::calibration::CameraCalibration| PosedCamera {
        model: cal.camera,
        rig_from_camera: cal.views[0].camera_from_object.inverse(),
    };
    let mut calibrations = Vec::new();
    for (k, camera) in truth.iter().enumerate() {
        let data = render_calibration_grid(
            camera,
            &smr,
            &measured,
            &effector,
            &ir_render_params(),
            seed + 10 + k as u64,
        )
        .expect("the grid is seen by both cameras");
        let refined = calibrate_iteratively(
            camera.model.width,
            camera.model.height,
            &data.views,
            &data.images,
            &RefinementOptions::default(),
        )
        .expect("the refinement converges");
        calibrations.push(refined);
    }
    CalibratedRig {
        single_pass: calibrations.iter().map(|c| posed(&c.single_pass)).collect(),
        refined: calibrations.iter().map(|c| posed(&c.calibration)).collect(),
        truth,
        calibrations,
    }
}

/// Each target's pixels in both cameras, per method in [`Method::ALL`]
/// order: `None` where the method found no whole target at its place.
pub type Observations = Vec<Vec<Option<[Point2<f64>; 2]>>>;

/// Renders `targets` in both true cameras (patches around each target,
/// sensor noise seeded by `seed`) and locates them with every method.
pub fn observe(truth: &[PosedCamera], targets: &[CircularTarget], seed: u64) -> Observations {
    let mut out: Observations = vec![vec![None; targets.len()]; Method::ALL.len()];
    let mut found: Vec<Vec<[Option<Point2<f64>>; 2]>> =
        vec![vec![[None, None]; targets.len()]; Method::ALL.len()];
    for (k, camera) in truth.iter().enumerate() {
        let drawn = render_target_patches(
            camera,
            targets,
            &ir_render_params(),
            seed.wrapping_mul(2).wrapping_add(k as u64),
            PATCH_MARGIN_PX,
        )
        .expect("valid render parameters");
        assert!(drawn.hidden.is_empty(), "camera {k}: {:?}", drawn.hidden);
        for patch in &drawn.patches {
            let reports = locate_all_methods(&patch.patch.image, &Params::default())
                .expect("valid target parameters");
            let (ox, oy) = (
                f64::from(patch.patch.origin_px.0),
                f64::from(patch.patch.origin_px.1),
            );
            let hint = patch.truth.ellipse_centre_px();
            for (m, report) in reports.iter().enumerate() {
                found[m][patch.truth.index][k] = report
                    .targets
                    .iter()
                    .filter(|t| t.partial.is_none())
                    .map(|t| Point2::new(t.x + ox, t.y + oy))
                    .filter(|p| (p - hint).norm() < 0.5 * patch.truth.ellipse.semi_minor)
                    .min_by(|a, b| (a - hint).norm().total_cmp(&(b - hint).norm()));
            }
        }
    }
    for (m, per_target) in found.iter().enumerate() {
        for (t, pair) in per_target.iter().enumerate() {
            if let [Some(a), Some(b)] = pair {
                out[m][t] = Some([*a, *b]);
            }
        }
    }
    out
}

/// Triangulates each observed target with `rig`.
pub fn triangulate(
    rig: &[PosedCamera],
    pixels: &[Option<[Point2<f64>; 2]>],
) -> Vec<Option<Point3<f64>>> {
    pixels
        .iter()
        .map(|p| p.and_then(|uv| triangulate_point(rig, &uv).ok().map(|t| t.point_mm)))
        .collect()
}

/// The barycentre of points, `None` if any is missing.
pub fn barycentre(points: &[Option<Point3<f64>>]) -> Option<Point3<f64>> {
    let all: Option<Vec<Point3<f64>>> = points.iter().copied().collect();
    let all = all?;
    Some(Point3::from(
        all.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / all.len() as f64,
    ))
}
