//! Seed 001 §3.2: the stereo rig's cameras calibrated from rendered images
//! of the non-planar 5x5x5 grid (400 mm cube, ~2 m away) measured by the
//! laser tracker (σ 15 µm on the SMR readings), with the nine-target end
//! effector and point-line centres, first in a single pass on the raw
//! ellipse centres, then with the iterative refinement (the seed's
//! ref. [55], `pipeline::geometry::iterative_refinement`). The SMR–
//! barycentre offset is unknown to the calibration; it only translates the
//! rig frame, as the seed argues.
//!
//! Besides each parameter ± 1σ against the simulator's truth, the report
//! gives the rig's 3D error as a measuring instrument: the RMS error of
//! triangulating the exact projections of a 9x9x9 grid over the volume
//! after removing the mean (the frame's unknown translation).

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use super::{report, volume_centre, Progress, SeedExperimentError, VOLUME_HALF_EDGE_MM};
use crate::pipeline::geometry::calibration::CameraCalibration;
use crate::pipeline::geometry::camera::{PosedCamera, PARAM_NAMES};
use crate::pipeline::geometry::iterative_refinement::{
    calibrate_iteratively, RefinedCalibration, RefinementOptions,
};
use crate::pipeline::geometry::triangulation::triangulate_point;
use crate::sim::rig::stereo::render_calibration_grid;
use crate::sim::rig::VirtualRig;
use crate::workflows::stereo_capture::posed_in_object_frame;

/// The virtual rig's true cameras and their calibrations.
#[derive(Debug, Clone)]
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

/// Calibrates both cameras of the default virtual rig from rendered
/// images (§3.2). `seed` drives the tracker, the end effector's
/// manufacturing errors and the sensor noise. Progress runs over [0, 1].
pub fn calibrate_rig(
    seed: u64,
    progress: &mut Progress<'_>,
) -> Result<CalibratedRig, SeedExperimentError> {
    let system = VirtualRig::new(seed).stereo_system();
    let truth = system.truth.clone();
    let smr = system.calibration_grid_mm(2.0 * VOLUME_HALF_EDGE_MM);
    let mut tracker = system.laser_tracker(seed);
    let measured: Vec<Point3<f64>> = smr.iter().map(|p| tracker.measure_point(p)).collect();
    let mut calibrations = Vec::new();
    for (k, camera) in truth.iter().enumerate() {
        report(
            progress,
            k as f32 / truth.len() as f32,
            &format!("§3.2 calibrating camera {k}"),
        )?;
        let data = render_calibration_grid(
            camera,
            &smr,
            &measured,
            seed.wrapping_add(1),
            seed.wrapping_add(10 + k as u64),
        )
        .map_err(|source| SeedExperimentError::Render { camera: k, source })?;
        let refined = calibrate_iteratively(
            camera.model.width,
            camera.model.height,
            &data.views,
            &data.images,
            &RefinementOptions::default(),
        )
        .map_err(|source| SeedExperimentError::Calibration { camera: k, source })?;
        if !(refined.calibration.rms_px.is_finite() && refined.single_pass.rms_px.is_finite()) {
            return Err(SeedExperimentError::NotFinite("the calibration's RMS"));
        }
        calibrations.push(refined);
    }
    report(progress, 1.0, "§3.2 calibrated")?;
    // The grid is given in the tracker's frame: each calibration poses
    // its camera in that (rig) frame.
    let pose_all = |pick: fn(&RefinedCalibration) -> &CameraCalibration| {
        calibrations
            .iter()
            .enumerate()
            .map(|(camera, c)| {
                posed_in_object_frame(pick(c)).ok_or(SeedExperimentError::NoView { camera })
            })
            .collect::<Result<Vec<_>, _>>()
    };
    Ok(CalibratedRig {
        single_pass: pose_all(|c| &c.single_pass)?,
        refined: pose_all(|c| &c.calibration)?,
        truth,
        calibrations,
    })
}

/// One camera parameter: truth, single pass and refined ± 1σ.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ParameterRow {
    /// fx, fy, cx, cy (px) or k1, k2, p1, p2, k3.
    pub name: &'static str,
    /// The simulator's value.
    pub truth: f64,
    /// The single-pass estimate.
    pub single_pass: f64,
    /// The refined estimate.
    pub refined: f64,
    /// The refined estimate's standard deviation (same unit).
    pub std: f64,
    /// The calibration flags the parameter as poorly observed.
    pub poorly_observed: bool,
}

/// One camera's calibration summary.
#[derive(Debug, Clone, Serialize)]
pub struct CameraReport {
    /// RMS reprojection error after the refinement (px).
    pub rms_px: f64,
    /// RMS reprojection error of the single pass (px).
    pub single_pass_rms_px: f64,
    /// Recalibrations after the single pass.
    pub refinement_iterations: usize,
    /// Condition number of JᵀJ at the refined optimum.
    pub condition_number: f64,
    /// The nine parameters in [`PARAM_NAMES`] order.
    pub parameters: Vec<ParameterRow>,
}

/// The §3.2 summary.
#[derive(Debug, Clone, Serialize)]
pub struct CalibrationReport {
    /// Per camera.
    pub cameras: Vec<CameraReport>,
    /// The single-pass rig's 3D error over the volume (RMS, mean removed, mm).
    pub volume_rms_single_pass_mm: f64,
    /// The refined rig's 3D error over the volume (RMS, mean removed, mm).
    pub volume_rms_refined_mm: f64,
}

/// RMS 3D error (mm) of `cameras` triangulating the true projections of
/// a 9x9x9 grid over the volume, the mean error (a frame translation)
/// removed; points a calibrated rig cannot triangulate are an error.
fn volume_rms_mm(
    truth: &[PosedCamera],
    cameras: &[PosedCamera],
) -> Result<f64, SeedExperimentError> {
    let step = VOLUME_HALF_EDGE_MM / 4.0;
    let mut errors = Vec::with_capacity(729);
    for i in 0..729u32 {
        let p = volume_centre()
            + Vector3::new(
                step * f64::from(i % 9) - VOLUME_HALF_EDGE_MM,
                step * f64::from((i / 9) % 9) - VOLUME_HALF_EDGE_MM,
                step * f64::from(i / 81) - VOLUME_HALF_EDGE_MM,
            );
        let uv = truth
            .iter()
            .map(|c| c.project(&p))
            .collect::<Result<Vec<_>, _>>()?;
        let t = triangulate_point(cameras, &uv)
            .map_err(|_| SeedExperimentError::NotFinite("a triangulated volume point"))?;
        errors.push(t.point_mm - p);
    }
    let mean = errors.iter().sum::<Vector3<f64>>() / errors.len() as f64;
    let rms = (errors
        .iter()
        .map(|d| (d - mean).norm_squared())
        .sum::<f64>()
        / errors.len() as f64)
        .sqrt();
    if rms.is_finite() {
        Ok(rms)
    } else {
        Err(SeedExperimentError::NotFinite("the volume's 3D error"))
    }
}

/// The §3.2 summary of a calibrated rig.
pub fn calibration_report(rig: &CalibratedRig) -> Result<CalibrationReport, SeedExperimentError> {
    let cameras = rig
        .calibrations
        .iter()
        .zip(&rig.truth)
        .map(|(cal, truth)| {
            let truth = truth.model.params();
            let single = cal.single_pass.camera.params();
            CameraReport {
                rms_px: cal.calibration.rms_px,
                single_pass_rms_px: cal.single_pass.rms_px,
                refinement_iterations: cal.history.len(),
                condition_number: cal.calibration.condition_number,
                parameters: cal
                    .calibration
                    .parameters
                    .iter()
                    .enumerate()
                    .map(|(j, p)| ParameterRow {
                        name: PARAM_NAMES[j],
                        truth: truth[j],
                        single_pass: single[j],
                        refined: p.value,
                        std: p.std,
                        poorly_observed: p.poorly_observed,
                    })
                    .collect(),
            }
        })
        .collect();
    Ok(CalibrationReport {
        cameras,
        volume_rms_single_pass_mm: volume_rms_mm(&rig.truth, &rig.single_pass)?,
        volume_rms_refined_mm: volume_rms_mm(&rig.truth, &rig.refined)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_true_rig_has_no_volume_error() {
        let truth = VirtualRig::new(0).stereo_system().truth;
        // Exact pixels through the exact cameras: round-off only.
        assert!(volume_rms_mm(&truth, &truth).unwrap() < 1e-9);
    }

    #[test]
    fn a_cancelled_calibration_stops_before_rendering() {
        let mut calls = 0;
        let result = calibrate_rig(1, &mut |_, _| {
            calls += 1;
            false
        });
        assert!(matches!(result, Err(SeedExperimentError::Cancelled)));
        assert_eq!(calls, 1);
    }
}
