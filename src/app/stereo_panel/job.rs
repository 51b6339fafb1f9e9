//! The Stereo panel's capture job (GUI-free, so tests can call it):
//! calibrate both cameras from the 5x5x5 grid, render and locate the demo
//! target set, match the detections between the cameras, triangulate, and
//! triangulate the identified targets again without the perspective bias.

use std::sync::Arc;

use nalgebra::{Point2, Point3};

use crate::pipeline::geometry::bias_corrected_targets::triangulate_bias_corrected;
use crate::pipeline::geometry::calibration::{
    calibrate_camera, CalibrationOptions, CalibrationView, CameraCalibration,
};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::pipeline::geometry::triangulation::{triangulate_point, TriangulatedPoint};
use crate::pipeline::image::GrayImage;
use crate::pipeline::targets::{locate_targets, Method, Params, TargetReport};
use crate::sim::stereo_images::{demo_target_set, ir_render_params, render_camera_image};
use crate::sim::stereo_rig::{calibration_grid, LaserTracker, StereoRigConfig, VirtualStereoRig};
use crate::workflows::job::{JobContext, JobError};

/// A pair is the same target when its triangulation reprojects within this
/// (px RMS): ~20x the localisation noise, far below the ~100 px spacing
/// of the targets' images, so no false match passes.
const MATCH_RMS_PX: f64 = 0.5;

/// A triangulated point is identified with a layout target within this
/// distance (mm); the targets are ≥ 100 mm apart.
const ID_TOLERANCE_MM: f64 = 5.0;

/// Settings of a capture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoSettings {
    /// Target localisation method.
    pub method: Method,
    /// Seed of the rig, the tracker and the sensor noise.
    pub seed: u64,
    /// Localisation noise of the calibration grid observations (px).
    pub grid_sigma_px: f64,
}

impl Default for StereoSettings {
    fn default() -> Self {
        Self {
            method: Method::PointLine,
            seed: 1,
            grid_sigma_px: 0.02,
        }
    }
}

/// A target triangulated from bias-corrected centres.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectedPoint {
    /// The pipeline's triangulation of the corrected centres.
    pub triangulated: TriangulatedPoint,
    /// Size of the correction of the ellipse centre in each camera (px).
    pub correction_px: [f64; 2],
    /// How far the correction moved the 3D point (µm).
    pub shift_um: f64,
    /// Distance to the true target centre (µm).
    pub error_um: f64,
}

/// One triangulated target.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoPoint {
    /// The layout target's id (1-based), if identified.
    pub id: Option<usize>,
    /// Index into each camera's [`TargetReport::targets`].
    pub detections: [usize; 2],
    /// The pipeline's triangulation (rig frame, mm; px errors).
    pub triangulated: TriangulatedPoint,
    /// 3D 1σ (µm): the triangulation's covariance per px² scaled by the
    /// two detections' mean centre variance.
    pub sigma_um: Option<f64>,
    /// Distance to the true target centre (µm), if identified.
    pub error_um: Option<f64>,
    /// The bias-corrected triangulation (identified targets).
    pub corrected: Option<CorrectedPoint>,
}

impl StereoPoint {
    /// The triangulation shown: corrected when asked for and available.
    pub fn shown(&self, corrected: bool) -> &TriangulatedPoint {
        match (&self.corrected, corrected) {
            (Some(c), true) => &c.triangulated,
            _ => &self.triangulated,
        }
    }
}

/// What a capture produces.
#[derive(Debug, Clone)]
pub struct StereoCapture {
    /// Settings used.
    pub settings: StereoSettings,
    /// Calibration of camera 0 and camera 1 from the grid.
    pub calibrations: Vec<CameraCalibration>,
    /// Both rendered frames.
    pub images: Vec<Arc<GrayImage>>,
    /// Located targets per camera.
    pub reports: Vec<TargetReport>,
    /// Matched and triangulated targets, by id.
    pub points: Vec<StereoPoint>,
    /// Targets of the layout (how many should be seen).
    pub layout_len: usize,
    /// The simulator's true camera parameters (fx … k3), per camera.
    pub true_params: Vec<[f64; 9]>,
    /// The targets' radius the bias correction used (mm).
    pub target_radius_mm: f64,
    /// Why the bias correction could not be applied, if it could not.
    pub correction_error: Option<String>,
}

fn failed(what: &str) -> impl Fn(String) -> JobError + '_ {
    move |e| JobError::Failed(format!("{what}: {e}"))
}

/// The capture itself (the panel's job; GUI-free so tests can call it).
pub fn run_capture(settings: StereoSettings, ctx: &JobContext) -> Result<StereoCapture, JobError> {
    ctx.progress(0.0, "calibrating from the 5x5x5 grid");
    let mut sim = VirtualStereoRig::new(StereoRigConfig {
        sigma_px: settings.grid_sigma_px,
        seed: settings.seed,
        ..StereoRigConfig::default()
    })
    .map_err(|e| failed("virtual rig")(e.to_string()))?;
    let mut tracker = LaserTracker::at960(settings.seed ^ 0x7ac);
    let grid = calibration_grid(&sim.volume_centre(), 400.0);
    let observed = sim
        .observe_points(&grid)
        .map_err(|e| failed("grid observation")(e.to_string()))?;
    let measured: Vec<Point3<f64>> = grid.iter().map(|p| tracker.measure_point(p)).collect();
    let mut calibrations = Vec::with_capacity(2);
    let mut cameras = Vec::with_capacity(2);
    for k in 0..2 {
        ctx.checkpoint()?;
        let view = CalibrationView {
            object_mm: measured.clone(),
            image_px: observed.iter().map(|uv| uv[k]).collect(),
        };
        let model = &sim.cameras[k].model;
        let cal = calibrate_camera(
            model.width,
            model.height,
            &[view],
            &CalibrationOptions::default(),
        )
        .map_err(|e| failed("calibration")(e.to_string()))?;
        // The grid is given in the tracker's frame, so the calibrated pose
        // puts the camera in that (rig) frame.
        cameras.push(PosedCamera {
            model: cal.camera,
            rig_from_camera: cal.views[0].camera_from_object.inverse(),
        });
        calibrations.push(cal);
        ctx.progress(0.1 + 0.1 * k as f32, format!("camera {k} calibrated"));
    }

    let layout = demo_target_set(&sim.volume_centre());
    let mut images = Vec::with_capacity(2);
    let mut reports = Vec::with_capacity(2);
    for k in 0..2 {
        ctx.checkpoint()?;
        ctx.progress(0.3 + 0.3 * k as f32, format!("rendering camera {k}"));
        let frame = render_camera_image(
            &sim.cameras[k],
            &layout,
            &ir_render_params(),
            settings.seed.wrapping_mul(31).wrapping_add(k as u64),
        )
        .map_err(|e| failed("rendering")(e.to_string()))?;
        ctx.checkpoint()?;
        ctx.progress(
            0.45 + 0.3 * k as f32,
            format!("locating targets in camera {k}"),
        );
        let report = locate_targets(&frame.image, settings.method, &Params::default())
            .map_err(|e| failed("target localisation")(e.to_string()))?;
        images.push(Arc::new(frame.image));
        reports.push(report);
    }

    ctx.checkpoint()?;
    ctx.progress(0.9, "matching and triangulating");
    let mut candidates = Vec::new();
    for (i, a) in reports[0].targets.iter().enumerate() {
        for (j, b) in reports[1].targets.iter().enumerate() {
            if a.partial.is_some() || b.partial.is_some() {
                continue;
            }
            let pixels = [
                nalgebra::Point2::new(a.x, a.y),
                nalgebra::Point2::new(b.x, b.y),
            ];
            if let Ok(t) = triangulate_point(&cameras, &pixels) {
                if t.reproj_rms_px <= MATCH_RMS_PX {
                    candidates.push((i, j, t));
                }
            }
        }
    }
    candidates.sort_by(|x, y| x.2.reproj_rms_px.total_cmp(&y.2.reproj_rms_px));
    let (mut used0, mut used1) = (
        vec![false; reports[0].targets.len()],
        vec![false; reports[1].targets.len()],
    );
    let mut points = Vec::new();
    for (i, j, t) in candidates {
        if used0[i] || used1[j] {
            continue;
        }
        used0[i] = true;
        used1[j] = true;
        let nearest = layout
            .iter()
            .enumerate()
            .map(|(n, l)| (n, (l.centre_mm - t.point_mm).norm()))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .filter(|(_, d)| *d <= ID_TOLERANCE_MM);
        let variances: Option<Vec<f64>> = [&reports[0].targets[i], &reports[1].targets[j]]
            .iter()
            .map(|d| d.sigma_px.map(|s| s * s))
            .collect();
        let sigma_um = variances.map(|v| {
            let var_px2 = v.iter().sum::<f64>() / v.len() as f64;
            (t.covariance_per_px2.trace() * var_px2).sqrt() * 1000.0
        });
        points.push(StereoPoint {
            id: nearest.map(|(n, _)| n + 1),
            detections: [i, j],
            sigma_um,
            error_um: nearest.map(|(_, d)| d * 1000.0),
            triangulated: t,
            corrected: None,
        });
    }
    points.sort_by_key(|p| p.id.unwrap_or(usize::MAX));
    ctx.checkpoint()?;
    ctx.progress(0.95, "removing the perspective bias");
    let radius_mm = layout.first().map_or(6.0, |t| t.radius_mm);
    let correction_error = correct_bias(&mut points, &reports, &cameras, &layout, radius_mm).err();
    ctx.progress(1.0, "done");
    Ok(StereoCapture {
        settings,
        calibrations,
        images,
        reports,
        points,
        layout_len: layout.len(),
        true_params: sim.cameras.iter().map(|c| c.model.params()).collect(),
        target_radius_mm: radius_mm,
        correction_error,
    })
}

/// Triangulates the identified points again from bias-corrected centres:
/// the fixture's design layout (the demo set's positions and normals)
/// gives the rigid set whose pose supplies each target's normal.
fn correct_bias(
    points: &mut [StereoPoint],
    reports: &[TargetReport],
    cameras: &[PosedCamera],
    layout: &[crate::sim::stereo_rig::CircularTarget],
    radius_mm: f64,
) -> Result<(), String> {
    let identified: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].id.is_some())
        .collect();
    let pixels: Vec<Vec<Point2<f64>>> = identified
        .iter()
        .map(|&i| {
            let p = &points[i];
            (0..2)
                .map(|k| {
                    let t = &reports[k].targets[p.detections[k]];
                    Point2::new(t.x, t.y)
                })
                .collect()
        })
        .collect();
    let design = |i: &usize| &layout[points[*i].id.unwrap_or(1) - 1];
    let layout_mm: Vec<Point3<f64>> = identified.iter().map(|i| design(i).centre_mm).collect();
    let normals: Vec<_> = identified.iter().map(|i| design(i).normal).collect();
    let fixed = triangulate_bias_corrected(cameras, &pixels, &layout_mm, &normals, radius_mm)
        .map_err(|e| format!("bias correction: {e}"))?;
    for (n, (&i, t)) in identified.iter().zip(fixed.targets).enumerate() {
        let p = &mut points[i];
        p.corrected = Some(CorrectedPoint {
            correction_px: [0, 1].map(|k| (fixed.corrected_px[n][k] - pixels[n][k]).norm()),
            shift_um: (t.point_mm - p.triangulated.point_mm).norm() * 1000.0,
            error_um: (t.point_mm - layout_mm[n]).norm() * 1000.0,
            triangulated: t,
        });
    }
    Ok(())
}
