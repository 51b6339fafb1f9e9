//! Triangulation of a rigid set of circular targets with the perspective
//! bias of their ellipse centres removed, by fixed-point iteration.
//!
//! An ellipse fit returns the centre of the target's image, which is not
//! the image of the target's centre (`ellipse_bias.rs`). The bias depends
//! on the target's centre and normal in each camera, which are what we
//! are measuring, so the correction iterates (in the spirit of the seed's
//! ref. \[55\], where calibration and target localisation are refined in
//! turn until stable):
//!
//! 1. triangulate every target from its (corrected) pixels;
//! 2. fit the known layout to the points (`target_set_pose.rs`): this gives
//!    every target's normal in the rig frame, R · n_layout;
//! 3. in every camera, recompute the bias from the current centre and
//!    normal and subtract it from the *measured* pixel;
//! 4. repeat until no corrected pixel moves by more than
//!    [`CONVERGENCE_PX`].
//!
//! The bias is ~0.01 px and varies slowly with the pose, so step 3 changes
//! by a tiny fraction of itself between iterations: two or three
//! iterations converge.

use nalgebra::{Point2, Point3, Unit, Vector3};
use thiserror::Error;

use super::camera::PosedCamera;
use super::ellipse_bias::{correct_ellipse_centre, CircleInCamera, EllipseBiasError};
use super::rigid::RigidError;
use super::target_set_pose::target_set_pose;
use super::triangulation::{triangulate_point, TriangulatedPoint, TriangulationError};

/// Stop when no corrected pixel changes by more than this (px).
pub const CONVERGENCE_PX: f64 = 1e-7;

/// Iteration limit.
pub const MAX_ITERATIONS: usize = 20;

/// Errors of the bias-corrected triangulation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BiasCorrectionError {
    /// Layout, normals and observations differ in length.
    #[error("{layout} layout points, {normals} normals and {observed} observed targets")]
    CountMismatch {
        /// Layout points.
        layout: usize,
        /// Normals.
        normals: usize,
        /// Observed targets.
        observed: usize,
    },
    /// A target could not be triangulated.
    #[error("target {target}: {source}")]
    Triangulation {
        /// The target's index.
        target: usize,
        /// Why.
        source: TriangulationError,
    },
    /// The layout could not be fitted.
    #[error(transparent)]
    Layout(#[from] RigidError),
    /// The bias could not be computed (edge-on target, bad radius).
    #[error("target {target}, camera {camera}: {source}")]
    Bias {
        /// The target's index.
        target: usize,
        /// The camera's index.
        camera: usize,
        /// Why.
        source: EllipseBiasError,
    },
    /// The iteration did not settle.
    #[error("the bias correction did not converge in {MAX_ITERATIONS} iterations")]
    NotConverged,
}

/// The corrected targets.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasCorrectedTargets {
    /// Triangulated targets from the corrected pixels.
    pub targets: Vec<TriangulatedPoint>,
    /// The corrected pixels (target, camera).
    pub corrected_px: Vec<Vec<Point2<f64>>>,
    /// Largest correction applied to any pixel (px).
    pub max_correction_px: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// Triangulates a rigid target set from measured ellipse centres, removing
/// the perspective bias. `layout_mm` and `normals` describe the targets in
/// their own frame; `pixels[t][k]` is target t's ellipse centre in camera k.
pub fn triangulate_bias_corrected(
    cameras: &[PosedCamera],
    pixels: &[Vec<Point2<f64>>],
    layout_mm: &[Point3<f64>],
    normals: &[Unit<Vector3<f64>>],
    radius_mm: f64,
) -> Result<BiasCorrectedTargets, BiasCorrectionError> {
    if layout_mm.len() != normals.len() || layout_mm.len() != pixels.len() {
        return Err(BiasCorrectionError::CountMismatch {
            layout: layout_mm.len(),
            normals: normals.len(),
            observed: pixels.len(),
        });
    }
    let triangulate =
        |px: &[Vec<Point2<f64>>]| -> Result<Vec<TriangulatedPoint>, BiasCorrectionError> {
            px.iter()
                .enumerate()
                .map(|(target, uv)| {
                    triangulate_point(cameras, uv)
                        .map_err(|source| BiasCorrectionError::Triangulation { target, source })
                })
                .collect()
        };
    let mut corrected = pixels.to_vec();
    let mut targets = triangulate(&corrected)?;
    for iteration in 1..=MAX_ITERATIONS {
        let points: Vec<Point3<f64>> = targets.iter().map(|t| t.point_mm).collect();
        let pose = target_set_pose(layout_mm, &points, None)?;
        let mut change: f64 = 0.0;
        for (t, point) in points.iter().enumerate() {
            let normal_rig = pose.rig_from_target.rotation * normals[t];
            for (k, cam) in cameras.iter().enumerate() {
                let camera_from_rig = cam.rig_from_camera.inverse();
                let circle = CircleInCamera {
                    centre_mm: camera_from_rig * point,
                    normal: camera_from_rig.rotation * normal_rig,
                    radius_mm,
                };
                let fixed = correct_ellipse_centre(&cam.model, &pixels[t][k], &circle).map_err(
                    |source| BiasCorrectionError::Bias {
                        target: t,
                        camera: k,
                        source,
                    },
                )?;
                change = change.max((fixed - corrected[t][k]).norm());
                corrected[t][k] = fixed;
            }
        }
        targets = triangulate(&corrected)?;
        if change <= CONVERGENCE_PX {
            let max_correction_px = corrected
                .iter()
                .zip(pixels)
                .flat_map(|(c, p)| c.iter().zip(p).map(|(a, b)| (a - b).norm()))
                .fold(0.0, f64::max);
            return Ok(BiasCorrectedTargets {
                targets,
                corrected_px: corrected,
                max_correction_px,
                iterations: iteration,
            });
        }
    }
    Err(BiasCorrectionError::NotConverged)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::stereo_rig::{CentreModel, CircularTarget, StereoRigConfig, VirtualStereoRig};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    #[test]
    fn tilted_twelve_mm_targets_at_2_m_are_corrected_to_round_off() {
        let mut sim = VirtualStereoRig::new(StereoRigConfig {
            sigma_px: 0.0,
            ..StereoRigConfig::default()
        })
        .unwrap();
        let layout: Vec<Point3<f64>> = (0..8)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 8.0;
                Point3::new(80.0 * a.cos(), 80.0 * a.sin(), 0.0)
            })
            .collect();
        let normals = vec![-Vector3::z_axis(); 8];
        // The set tilted by 35° and 150 mm off the volume centre.
        let rig_from_body = Isometry3::from_parts(
            Translation3::new(150.0, -100.0, 2050.0),
            UnitQuaternion::from_euler_angles(35f64.to_radians(), 0.2, 0.1),
        );
        let targets: Vec<CircularTarget> = layout
            .iter()
            .map(|p| CircularTarget {
                centre_mm: rig_from_body * p,
                normal: rig_from_body.rotation * normals[0],
                radius_mm: 6.0,
            })
            .collect();
        let pixels = sim.observe(&targets, CentreModel::EllipseCentre).unwrap();
        let plain: Vec<f64> = pixels
            .iter()
            .zip(&targets)
            .map(|(uv, t)| {
                (triangulate_point(&sim.cameras, uv).unwrap().point_mm - t.centre_mm).norm()
            })
            .collect();
        let fixed =
            triangulate_bias_corrected(&sim.cameras, &pixels, &layout, &normals, 6.0).unwrap();
        let worst_plain = plain.iter().cloned().fold(0.0, f64::max);
        let worst_fixed = fixed
            .targets
            .iter()
            .zip(&targets)
            .map(|(t, g)| (t.point_mm - g.centre_mm).norm())
            .fold(0.0, f64::max);
        println!(
            "12 mm targets at ~2 m tilted 35°: 3D error from ellipse centres {:.2} µm, after correction {:.2e} µm ({} iterations, largest correction {:.4} px)",
            worst_plain * 1e3, worst_fixed * 1e3, fixed.iterations, fixed.max_correction_px
        );
        assert!(
            worst_plain > 1e-3,
            "the bias must be visible: {worst_plain} mm"
        );
        assert!(worst_fixed < 1e-7, "corrected error {worst_fixed} mm");
        assert!(fixed.iterations <= 5);
    }

    #[test]
    fn mismatched_counts_are_refused() {
        let sim = VirtualStereoRig::new(StereoRigConfig::default()).unwrap();
        let e = triangulate_bias_corrected(&sim.cameras, &[], &[Point3::origin()], &[], 6.0);
        assert_eq!(
            e,
            Err(BiasCorrectionError::CountMismatch {
                layout: 1,
                normals: 0,
                observed: 0
            })
        );
    }
}
