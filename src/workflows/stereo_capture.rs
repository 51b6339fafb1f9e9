//! The stereo capture session (the Stereo panel's Capture and
//! `poselab stereo-capture`): the IR stereo system measures a fixture's
//! circular targets end to end.
//!
//! 1. Each camera is calibrated from the seed's 5x5x5 grid (seed 001
//!    §3.2: a 400 mm cube at 2 m, the object points the laser tracker's
//!    readings, the image points observed with `grid_sigma_px` of noise):
//!    DLT + RQ, then Levenberg–Marquardt
//!    (`pipeline::geometry::calibration`). The grid is given in the
//!    tracker's frame, so the one view's `camera_from_object` inverted
//!    poses each camera in that (rig) frame ([`posed_in_object_frame`],
//!    the step the seed experiments share).
//! 2. One frame per camera is grabbed from its [`CameraSource`] and the
//!    targets are located with the chosen method (`pipeline::targets`).
//! 3. The detections are matched between the cameras by the reprojection
//!    RMS of their triangulation and identified with the fixture's design
//!    layout (`pipeline::geometry::stereo_matching`); each point's 3D σ is
//!    the triangulation's covariance scaled by its detections' centre
//!    variances.
//! 4. With the targets' radius and the layout known, the identified
//!    targets are triangulated again with the perspective bias of their
//!    ellipse centres removed
//!    (`pipeline::geometry::bias_corrected_targets`).
//!
//! The devices come from the rig factory ([`StereoCaptureDevices::virtual_rig`]:
//! the virtual cameras render their frames through `CameraSource`; the grid
//! observation and the layout are plain data of `sim::rig::stereo`).

use std::sync::Arc;

use nalgebra::{Point2, Point3};

use crate::devices::CameraSource;
use crate::pipeline::geometry::bias_corrected_targets::triangulate_bias_corrected;
use crate::pipeline::geometry::calibration::{
    calibrate_camera, CalibrationOptions, CalibrationView, CameraCalibration,
};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::pipeline::geometry::stereo_matching::{identify, match_detections, point_sigma_mm};
use crate::pipeline::geometry::triangulation::TriangulatedPoint;
use crate::pipeline::image::GrayImage;
use crate::pipeline::targets::{locate_targets, Method, Params, TargetReport};
use crate::sim::rig::stereo::{CircularTarget, GridObservation};
use crate::sim::rig::VirtualRig;
use crate::workflows::job::{JobContext, JobError};

/// A pair is the same target when its triangulation reprojects within this
/// (px RMS): ~20x the localisation noise, far below the ~100 px spacing
/// of the targets' images, so no false match passes.
pub const MATCH_RMS_PX: f64 = 0.5;

/// A triangulated point is identified with a layout target within this
/// distance (mm); the targets are ≥ 100 mm apart.
pub const ID_TOLERANCE_MM: f64 = 5.0;

/// The targets' radius when the layout is empty (the seed's 12 mm stickers).
const DEFAULT_RADIUS_MM: f64 = 6.0;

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

/// What a capture talks to.
pub struct StereoCaptureDevices {
    /// Camera 0 and camera 1.
    pub cameras: Vec<Box<dyn CameraSource>>,
    /// The calibration grid as the tracker and the cameras saw it.
    pub grid: GridObservation,
    /// The fixture's design layout (rig frame).
    pub layout: Vec<CircularTarget>,
    /// The true camera parameters (fx … k3) per camera, where known (the
    /// virtual rig), for the report's truth column.
    pub true_params: Vec<[f64; 9]>,
}

impl StereoCaptureDevices {
    /// The virtual rig's stereo system with `settings`' seed and grid
    /// noise, looking at the demo fixture.
    pub fn virtual_rig(settings: &StereoSettings) -> Result<Self, JobError> {
        let system = VirtualRig::new(settings.seed).stereo_system();
        let grid = system
            .observe_grid(settings.grid_sigma_px)
            .map_err(|e| failed("virtual rig", e))?;
        let layout = system.demo_target_set();
        Ok(Self {
            cameras: system.cameras(&layout),
            grid,
            layout,
            true_params: system.truth.iter().map(|c| c.model.params()).collect(),
        })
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
    /// Distance to the layout's target centre (µm).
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
    /// Distance to the layout's target centre (µm), if identified.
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
    /// Both frames.
    pub images: Vec<Arc<GrayImage>>,
    /// Located targets per camera.
    pub reports: Vec<TargetReport>,
    /// Matched and triangulated targets, by id (unidentified last).
    pub points: Vec<StereoPoint>,
    /// Targets of the layout (how many should be seen).
    pub layout_len: usize,
    /// The true camera parameters (fx … k3), per camera, where known.
    pub true_params: Vec<[f64; 9]>,
    /// The targets' radius the bias correction used (mm).
    pub target_radius_mm: f64,
    /// Why the bias correction could not be applied, if it could not.
    pub correction_error: Option<String>,
}

fn failed(what: &str, e: impl std::fmt::Display) -> JobError {
    JobError::Failed(format!("{what}: {e}"))
}

/// A camera calibrated from one view of a point set given in the rig
/// frame, posed in that frame: `rig_from_camera` is the view's
/// `camera_from_object` inverted. `None` for a calibration without a view.
pub fn posed_in_object_frame(calibration: &CameraCalibration) -> Option<PosedCamera> {
    calibration.views.first().map(|view| PosedCamera {
        model: calibration.camera,
        rig_from_camera: view.camera_from_object.inverse(),
    })
}

/// The capture on the virtual rig (the panel's job and the subcommand).
pub fn run_capture(settings: StereoSettings, ctx: &JobContext) -> Result<StereoCapture, JobError> {
    ctx.progress(0.0, "setting up the virtual stereo system");
    let mut devices = StereoCaptureDevices::virtual_rig(&settings)?;
    capture(settings, &mut devices, ctx)
}

/// The capture with `devices`: calibrate, grab, locate, match,
/// triangulate, correct the bias.
pub fn capture(
    settings: StereoSettings,
    devices: &mut StereoCaptureDevices,
    ctx: &JobContext,
) -> Result<StereoCapture, JobError> {
    if devices.cameras.len() != 2 || devices.grid.image_px.len() != 2 {
        return Err(JobError::Failed(format!(
            "a stereo capture needs 2 cameras and their grid observations, got {} and {}",
            devices.cameras.len(),
            devices.grid.image_px.len()
        )));
    }
    ctx.progress(0.05, "calibrating from the 5x5x5 grid");
    let mut calibrations = Vec::with_capacity(2);
    let mut cameras = Vec::with_capacity(2);
    for (k, source) in devices.cameras.iter().enumerate() {
        ctx.checkpoint()?;
        let info = source.info();
        let view = CalibrationView {
            object_mm: devices.grid.object_mm.clone(),
            image_px: devices.grid.image_px[k].clone(),
        };
        let cal = calibrate_camera(
            info.width,
            info.height,
            &[view],
            &CalibrationOptions::default(),
        )
        .map_err(|e| failed("calibration", e))?;
        cameras.push(
            posed_in_object_frame(&cal)
                .ok_or_else(|| failed("calibration", "no view to pose the camera"))?,
        );
        calibrations.push(cal);
        ctx.progress(0.1 + 0.1 * k as f32, format!("camera {k} calibrated"));
    }

    let mut images = Vec::with_capacity(2);
    let mut reports = Vec::with_capacity(2);
    for (k, source) in devices.cameras.iter_mut().enumerate() {
        ctx.checkpoint()?;
        ctx.progress(0.3 + 0.3 * k as f32, format!("grabbing camera {k}"));
        let frame = source.grab().map_err(|e| failed("grabbing a frame", e))?;
        ctx.checkpoint()?;
        ctx.progress(
            0.45 + 0.3 * k as f32,
            format!("locating targets in camera {k}"),
        );
        let report = locate_targets(&frame.image, settings.method, &Params::default())
            .map_err(|e| failed("target localisation", e))?;
        images.push(Arc::new(frame.image));
        reports.push(report);
    }

    ctx.checkpoint()?;
    ctx.progress(0.9, "matching and triangulating");
    let points = match_and_identify(&cameras, &reports, &devices.layout)?;
    ctx.checkpoint()?;
    ctx.progress(0.95, "removing the perspective bias");
    let mut points = points;
    let radius_mm = devices
        .layout
        .first()
        .map_or(DEFAULT_RADIUS_MM, |t| t.radius_mm);
    let correction_error =
        correct_bias(&mut points, &reports, &cameras, &devices.layout, radius_mm).err();
    ctx.progress(1.0, "done");
    Ok(StereoCapture {
        settings,
        calibrations,
        images,
        reports,
        points,
        layout_len: devices.layout.len(),
        true_params: devices.true_params.clone(),
        target_radius_mm: radius_mm,
        correction_error,
    })
}

/// Matches the whole detections of both cameras, identifies the points
/// with the layout and gives each its σ; sorted by id.
fn match_and_identify(
    cameras: &[PosedCamera],
    reports: &[TargetReport],
    layout: &[CircularTarget],
) -> Result<Vec<StereoPoint>, JobError> {
    let usable: Vec<Vec<Option<Point2<f64>>>> = reports
        .iter()
        .map(|r| {
            r.targets
                .iter()
                .map(|t| t.partial.is_none().then(|| Point2::new(t.x, t.y)))
                .collect()
        })
        .collect();
    let matches = match_detections(cameras, [&usable[0], &usable[1]], MATCH_RMS_PX)
        .map_err(|e| failed("matching", e))?;
    let layout_mm: Vec<Point3<f64>> = layout.iter().map(|t| t.centre_mm).collect();
    let mut points = Vec::with_capacity(matches.len());
    for m in matches {
        let [i, j] = m.detections;
        let t = m.triangulated;
        let nearest = identify(&t.point_mm, &layout_mm, ID_TOLERANCE_MM)
            .map_err(|e| failed("identification", e))?;
        let sigmas: Option<Vec<f64>> = [&reports[0].targets[i], &reports[1].targets[j]]
            .iter()
            .map(|d| d.sigma_px)
            .collect();
        points.push(StereoPoint {
            id: nearest.map(|n| n.layout_index + 1),
            detections: [i, j],
            sigma_um: sigmas
                .and_then(|s| point_sigma_mm(&t, &s))
                .map(|s| s * 1000.0),
            error_um: nearest.map(|n| n.distance_mm * 1000.0),
            triangulated: t,
            corrected: None,
        });
    }
    points.sort_by_key(|p| p.id.unwrap_or(usize::MAX));
    Ok(points)
}

/// Triangulates the identified points again from bias-corrected centres:
/// the fixture's design layout (positions and normals) gives the rigid
/// set whose pose supplies each target's normal.
fn correct_bias(
    points: &mut [StereoPoint],
    reports: &[TargetReport],
    cameras: &[PosedCamera],
    layout: &[CircularTarget],
    radius_mm: f64,
) -> Result<(), String> {
    let identified: Vec<(usize, &CircularTarget)> = points
        .iter()
        .enumerate()
        .filter_map(|(i, p)| Some((i, layout.get(p.id? - 1)?)))
        .collect();
    let pixels: Vec<Vec<Point2<f64>>> = identified
        .iter()
        .map(|&(i, _)| {
            (0..2)
                .map(|k| {
                    let t = &reports[k].targets[points[i].detections[k]];
                    Point2::new(t.x, t.y)
                })
                .collect()
        })
        .collect();
    let layout_mm: Vec<Point3<f64>> = identified.iter().map(|(_, d)| d.centre_mm).collect();
    let normals: Vec<_> = identified.iter().map(|(_, d)| d.normal).collect();
    let fixed = triangulate_bias_corrected(cameras, &pixels, &layout_mm, &normals, radius_mm)
        .map_err(|e| format!("bias correction: {e}"))?;
    for (n, (&(i, _), t)) in identified.iter().zip(fixed.targets).enumerate() {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_capture_needs_two_cameras() {
        let settings = StereoSettings::default();
        let mut devices = StereoCaptureDevices::virtual_rig(&settings).unwrap();
        devices.cameras.pop();
        let e = capture(settings, &mut devices, &JobContext::foreground()).unwrap_err();
        assert!(matches!(e, JobError::Failed(m) if m.contains("2 cameras")));
    }

    #[test]
    fn the_virtual_capture_finds_every_target_near_the_layout() {
        let settings = StereoSettings::default();
        let capture = run_capture(settings, &JobContext::foreground()).unwrap();
        assert_eq!(capture.calibrations.len(), 2);
        assert_eq!(capture.points.len(), 12, "every target matched");
        assert!(capture.correction_error.is_none());
        for (n, p) in capture.points.iter().enumerate() {
            assert_eq!(p.id, Some(n + 1));
            // Tens of µm: ~0.03 px localisation at 2 m plus the calibration.
            assert!(p.error_um.unwrap() < 150.0, "{p:?}");
            let sigma = p.sigma_um.unwrap();
            assert!(sigma > 1.0 && sigma < 100.0, "{sigma} µm");
            assert!(p.corrected.as_ref().unwrap().error_um < 150.0);
        }
        // The calibrated cameras sit where the true ones are, to well
        // under a millimetre over 2 m (the grid's tracker σ is 15 µm).
        let truth = VirtualRig::new(settings.seed).stereo_system().truth;
        for (cal, true_camera) in capture.calibrations.iter().zip(&truth) {
            let posed = posed_in_object_frame(cal).unwrap();
            let d = (posed.rig_from_camera.translation.vector
                - true_camera.rig_from_camera.translation.vector)
                .norm();
            assert!(d < 1.0, "camera {d} mm from the truth");
        }
    }

    #[test]
    fn bad_grid_noise_is_refused() {
        let settings = StereoSettings {
            grid_sigma_px: f64::NAN,
            ..StereoSettings::default()
        };
        assert!(matches!(
            StereoCaptureDevices::virtual_rig(&settings),
            Err(JobError::Failed(m)) if m.starts_with("virtual rig")
        ));
    }
}
