//! Stereo extrinsic calibration: the pose of camera 1 relative to camera 0
//! from views of a common target, the intrinsics of both cameras held at
//! their own calibrations (the usual second stage after calibrating each
//! camera, OpenCV `stereoCalibrate` with `CALIB_FIX_INTRINSIC`).
//!
//! # Model
//!
//! Unknowns: `camera0_from_object` (R_v, t_v) for every view v and
//! `camera1_from_camera0` (R_s, t_s). Residuals, in pixels, for every
//! object point X of view v:
//!
//! r₀ = project₀(R_v X + t_v) − uv₀,   r₁ = project₁(R_s (R_v X + t_v) + t_s) − uv₁.
//!
//! Rotations are updated on SO(3) (R ← exp(\[δ\]×) R), so with P₀ = R_v X + t_v
//! and P₁ = R_s P₀ + t_s the analytic Jacobian is
//! ∂r₀/∂δ_v = −J₀ [R_v X]×, ∂r₀/∂t_v = J₀, ∂r₁/∂δ_v = −J₁ R_s [R_v X]×,
//! ∂r₁/∂t_v = J₁ R_s, ∂r₁/∂δ_s = −J₁ [R_s P₀]×, ∂r₁/∂t_s = J₁.
//!
//! Start: each camera's pose per view by homography/DLT on undistorted
//! pixels (`calibration_init.rs`), and the mean over views (`mean_pose`)
//! of camera1_from_object · camera0_from_object⁻¹.
//!
//! # Uncertainty
//!
//! As in `calibration.rs`: Σ = s² (JᵀJ)⁻¹ with column equilibration. The
//! reported standard deviations are those of R_s's rotation vector
//! (tangent space, degrees) and of t_s (mm).
//!
//! The rig frame of the result is camera 0's frame.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point2, Point3, Vector2, Vector3};

use super::calibration::CalibrationError;
use super::calibration_init::initial_pose;
use super::camera::{CameraModel, PosedCamera};
use super::equilibrated_covariance::scaled_inverse_normal_matrix;
use super::pose::mean_pose;
use super::pose_parameters::{pose_from_params, retract_rotation};
use crate::pipeline::levenberg_marquardt::{self, LeastSquaresProblem, LmError, LmOptions};

/// One view of a target seen by both cameras.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoView {
    /// Object points (mm, the view's object frame).
    pub object_mm: Vec<Point3<f64>>,
    /// Raw pixels in camera 0, one per object point.
    pub image0_px: Vec<Point2<f64>>,
    /// Raw pixels in camera 1, one per object point.
    pub image1_px: Vec<Point2<f64>>,
}

/// The result of a stereo extrinsic calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoCalibration {
    /// `T_camera1<-camera0`.
    pub camera1_from_camera0: Isometry3<f64>,
    /// Std of the rotation (tangent space, about camera 0's x, y, z) (deg).
    pub rotation_std_deg: Vector3<f64>,
    /// Std of the translation (mm).
    pub translation_std_mm: Vector3<f64>,
    /// Per-view `T_camera0<-object`.
    pub camera0_from_object: Vec<Isometry3<f64>>,
    /// RMS reprojection error of camera 0 and camera 1 (px).
    pub rms_px: [f64; 2],
    /// The rig (frame: camera 0) ready for triangulation.
    pub rig: Vec<PosedCamera>,
}

struct Problem<'a> {
    cameras: [&'a CameraModel; 2],
    views: &'a [StereoView],
}

impl Problem<'_> {
    fn pose(p: &DVector<f64>, o: usize) -> Isometry3<f64> {
        pose_from_params(p, o)
    }

    fn eval(
        &self,
        p: &DVector<f64>,
        mut r: Option<&mut DVector<f64>>,
        mut jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), LmError> {
        let s = Self::pose(p, 0);
        let r_s = s.rotation.to_rotation_matrix().into_inner();
        let mut row = 0;
        for (v, view) in self.views.iter().enumerate() {
            let o = 6 + 6 * v;
            let pose = Self::pose(p, o);
            for (k, x) in view.object_mm.iter().enumerate() {
                let rotated = pose.rotation * x.coords;
                let p0 = rotated + pose.translation.vector;
                let p1 = s.rotation * p0 + s.translation.vector;
                let model_error = |e: super::camera::CameraError| LmError::Model(e.to_string());
                let pr0 = self.cameras[0]
                    .project_with_jacobians(&Point3::from(p0))
                    .map_err(model_error)?;
                let pr1 = self.cameras[1]
                    .project_with_jacobians(&Point3::from(p1))
                    .map_err(model_error)?;
                if let Some(r) = r.as_deref_mut() {
                    let (e0, e1) = (pr0.pixel - view.image0_px[k], pr1.pixel - view.image1_px[k]);
                    r.fixed_rows_mut::<2>(row).copy_from(&e0);
                    r.fixed_rows_mut::<2>(row + 2).copy_from(&e1);
                }
                if let Some(j) = jac.as_deref_mut() {
                    let (j0, j1) = (pr0.d_pixel_d_point, pr1.d_pixel_d_point);
                    let skew = rotated.cross_matrix();
                    j.view_mut((row, o), (2, 3)).copy_from(&(-j0 * skew));
                    j.view_mut((row, o + 3), (2, 3)).copy_from(&j0);
                    j.view_mut((row + 2, o), (2, 3))
                        .copy_from(&(-j1 * r_s * skew));
                    j.view_mut((row + 2, o + 3), (2, 3)).copy_from(&(j1 * r_s));
                    j.view_mut((row + 2, 0), (2, 3))
                        .copy_from(&(-j1 * (s.rotation * p0).cross_matrix()));
                    j.view_mut((row + 2, 3), (2, 3)).copy_from(&j1);
                }
                row += 4;
            }
        }
        Ok(())
    }
}

impl LeastSquaresProblem for Problem<'_> {
    fn parameter_count(&self) -> usize {
        6 + 6 * self.views.len()
    }
    fn residual_count(&self) -> usize {
        4 * self.views.iter().map(|v| v.object_mm.len()).sum::<usize>()
    }
    fn residuals(&self, p: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        self.eval(p, Some(out), None)
    }
    fn jacobian(&self, p: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), LmError> {
        self.eval(p, None, Some(out))
    }
    fn retract(&self, p: &DVector<f64>, delta: &DVector<f64>) -> DVector<f64> {
        let mut out = p + delta;
        for v in 0..=self.views.len() {
            retract_rotation(&mut out, p, delta, 6 * v);
        }
        out
    }
}

fn intrinsic_matrix(c: &CameraModel) -> Matrix3<f64> {
    let i = &c.intrinsics;
    Matrix3::new(i.fx, 0.0, i.cx, 0.0, i.fy, i.cy, 0.0, 0.0, 1.0)
}

fn ideal_pixels(
    camera: &CameraModel,
    view: usize,
    pixels: &[Point2<f64>],
) -> Result<Vec<Point2<f64>>, CalibrationError> {
    pixels
        .iter()
        .enumerate()
        .map(|(point, p)| {
            camera
                .undistort_pixel(p)
                .map_err(|_| CalibrationError::NotFinite { view, point })
        })
        .collect()
}

/// Calibrates `camera1_from_camera0` from common views, intrinsics fixed.
pub fn calibrate_stereo(
    camera0: &CameraModel,
    camera1: &CameraModel,
    views: &[StereoView],
) -> Result<StereoCalibration, CalibrationError> {
    if views.is_empty() {
        return Err(CalibrationError::NoViews);
    }
    for camera in [camera0, camera1] {
        camera
            .validate()
            .map_err(|e| CalibrationError::Undetermined(e.to_string()))?;
    }
    let mut start = DVector::zeros(6 + 6 * views.len());
    let mut relative = Vec::with_capacity(views.len());
    for (v, view) in views.iter().enumerate() {
        for image in [&view.image0_px, &view.image1_px] {
            if image.len() != view.object_mm.len() {
                return Err(CalibrationError::CountMismatch {
                    view: v,
                    object: view.object_mm.len(),
                    image: image.len(),
                });
            }
        }
        let pose0 = initial_pose(
            &intrinsic_matrix(camera0),
            v,
            &view.object_mm,
            &ideal_pixels(camera0, v, &view.image0_px)?,
        )?;
        let pose1 = initial_pose(
            &intrinsic_matrix(camera1),
            v,
            &view.object_mm,
            &ideal_pixels(camera1, v, &view.image1_px)?,
        )?;
        relative.push(pose1 * pose0.inverse());
        start
            .fixed_rows_mut::<3>(6 + 6 * v)
            .copy_from(&pose0.rotation.scaled_axis());
        start
            .fixed_rows_mut::<3>(9 + 6 * v)
            .copy_from(&pose0.translation.vector);
    }
    let s0 =
        mean_pose(&relative, None).map_err(|e| CalibrationError::Undetermined(e.to_string()))?;
    start
        .fixed_rows_mut::<3>(0)
        .copy_from(&s0.rotation.scaled_axis());
    start
        .fixed_rows_mut::<3>(3)
        .copy_from(&s0.translation.vector);
    let problem = Problem {
        cameras: [camera0, camera1],
        views,
    };
    let report = levenberg_marquardt::minimize(&problem, &start, &LmOptions::default())
        .map_err(|e| CalibrationError::Undetermined(e.to_string()))?;
    let (inverse, _) = scaled_inverse_normal_matrix(&report.jacobian);
    let s2 = report.residual_variance().unwrap_or(0.0);
    let std = |i: usize| (s2 * inverse[(i, i)]).max(0.0).sqrt();
    let camera1_from_camera0 = Problem::pose(&report.params, 0);
    let camera0_from_object: Vec<Isometry3<f64>> = (0..views.len())
        .map(|v| Problem::pose(&report.params, 6 + 6 * v))
        .collect();
    let (mut sum0, mut sum1, mut n) = (0.0, 0.0, 0usize);
    for chunk in report.residuals.as_slice().chunks(4) {
        sum0 += Vector2::new(chunk[0], chunk[1]).norm_squared();
        sum1 += Vector2::new(chunk[2], chunk[3]).norm_squared();
        n += 1;
    }
    let rig = vec![
        PosedCamera {
            model: *camera0,
            rig_from_camera: Isometry3::identity(),
        },
        PosedCamera {
            model: *camera1,
            rig_from_camera: camera1_from_camera0.inverse(),
        },
    ];
    Ok(StereoCalibration {
        camera1_from_camera0,
        rotation_std_deg: Vector3::new(std(0), std(1), std(2)).map(f64::to_degrees),
        translation_std_mm: Vector3::new(std(3), std(4), std(5)),
        camera0_from_object,
        rms_px: [(sum0 / n as f64).sqrt(), (sum1 / n as f64).sqrt()],
        rig,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::stereo_rig::{StereoRigConfig, VirtualStereoRig};
    use nalgebra::{Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Views of a 9x7 board (30 mm pitch) at random poses in the volume.
    fn views(sigma_px: f64, seed: u64) -> (VirtualStereoRig, Vec<StereoView>) {
        let mut sim = VirtualStereoRig::new(StereoRigConfig {
            sigma_px,
            seed,
            ..StereoRigConfig::default()
        })
        .unwrap();
        let board: Vec<Point3<f64>> = (0..63)
            .map(|i| {
                Point3::new(
                    (i % 9) as f64 * 30.0 - 120.0,
                    (i / 9) as f64 * 30.0 - 90.0,
                    0.0,
                )
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        for _ in 0..6 {
            let rig_from_object = Isometry3::from_parts(
                Translation3::new(
                    rng.random_range(-100.0..100.0),
                    rng.random_range(-100.0..100.0),
                    2000.0 + rng.random_range(-150.0..150.0),
                ),
                UnitQuaternion::from_euler_angles(
                    rng.random_range(-0.4..0.4),
                    rng.random_range(-0.4..0.4),
                    rng.random_range(-1.0..1.0),
                ),
            );
            let pts: Vec<Point3<f64>> = board.iter().map(|p| rig_from_object * p).collect();
            let uv = sim.observe_points(&pts).unwrap();
            out.push(StereoView {
                object_mm: board.clone(),
                image0_px: uv.iter().map(|u| u[0]).collect(),
                image1_px: uv.iter().map(|u| u[1]).collect(),
            });
        }
        (sim, out)
    }

    fn truth(sim: &VirtualStereoRig) -> Isometry3<f64> {
        sim.cameras[1].rig_from_camera.inverse() * sim.cameras[0].rig_from_camera
    }

    #[test]
    fn noise_free_views_give_the_exact_relative_pose() {
        let (sim, v) = views(0.0, 1);
        let r = calibrate_stereo(&sim.cameras[0].model, &sim.cameras[1].model, &v).unwrap();
        let t = truth(&sim);
        assert!((r.camera1_from_camera0.translation.vector - t.translation.vector).norm() < 1e-8);
        assert!(r.camera1_from_camera0.rotation.angle_to(&t.rotation) < 1e-11);
        assert!(r.rms_px[0] < 1e-9 && r.rms_px[1] < 1e-9);
    }

    #[test]
    fn noisy_views_are_within_their_standard_deviations() {
        let (sim, v) = views(0.05, 2);
        let r = calibrate_stereo(&sim.cameras[0].model, &sim.cameras[1].model, &v).unwrap();
        let t = truth(&sim);
        let dt = r.camera1_from_camera0.translation.vector - t.translation.vector;
        println!("stereo extrinsics, σ = 0.05 px, 6 boards: Δt = {dt:.4?} mm, std {:.4?} mm, rotation std {:.5?} deg", r.translation_std_mm, r.rotation_std_deg);
        for k in 0..3 {
            assert!(
                dt[k].abs() < 3.0 * r.translation_std_mm[k],
                "axis {k}: {} vs σ {}",
                dt[k],
                r.translation_std_mm[k]
            );
        }
        let dr = (r.camera1_from_camera0.rotation * t.rotation.inverse())
            .scaled_axis()
            .map(f64::to_degrees);
        for k in 0..3 {
            assert!(
                dr[k].abs() < 3.0 * r.rotation_std_deg[k],
                "rotation axis {k}: {} vs σ {}",
                dr[k],
                r.rotation_std_deg[k]
            );
        }
    }

    #[test]
    fn bad_inputs_are_refused() {
        let (sim, mut v) = views(0.0, 3);
        let (c0, c1) = (&sim.cameras[0].model, &sim.cameras[1].model);
        assert_eq!(
            calibrate_stereo(c0, c1, &[]),
            Err(CalibrationError::NoViews)
        );
        v[1].image1_px.pop();
        assert_eq!(
            calibrate_stereo(c0, c1, &v),
            Err(CalibrationError::CountMismatch {
                view: 1,
                object: 63,
                image: 62
            })
        );
        v[1].image1_px.push(Point2::new(0.0, 0.0));
        v[2].object_mm = (0..63).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert_eq!(
            calibrate_stereo(c0, c1, &v),
            Err(CalibrationError::Collinear { view: 2 })
        );
    }
}
