//! Triangulation of one 3D point from its raw pixels in N ≥ 2 calibrated
//! cameras (seed 001 §4: "the 3D coordinate of each target is calculated
//! using triangulation").
//!
//! # Method
//!
//! 1. Each raw pixel is undistorted to ideal normalised coordinates
//!    (x_k, y_k) (`CameraModel::undistort_to_normalized`).
//! 2. Linear DLT (Hartley & Zisserman, "Multiple View Geometry", 2nd ed.,
//!    §12.2): with P_k = [R_k | t_k] = `camera_from_rig` of camera k, every
//!    view gives two rows x_k P_k³ − P_k¹, y_k P_k³ − P_k² of A X = 0 (X
//!    homogeneous); X is the right singular vector of A with the smallest
//!    singular value. Working in normalised coordinates (not pixels) keeps A
//!    well conditioned without Hartley's extra scaling.
//! 3. Nonlinear refinement: Levenberg–Marquardt over the three coordinates
//!    minimising Σ_k ‖project_k(X) − uv_k‖² in raw pixels, with the analytic
//!    Jacobian ∂uv_k/∂X = ∂uv_k/∂P_cam · R_k. This is the maximum-likelihood
//!    point for independent isotropic pixel noise, which the DLT is not.
//!
//! # Uncertainty
//!
//! At the optimum, for isotropic pixel noise of variance σ², the point's
//! covariance is σ² (JᵀJ)⁻¹. [`TriangulatedPoint::covariance_per_px2`] is
//! (JᵀJ)⁻¹, i.e. the covariance for σ = 1 px: scale it by the target
//! localisation variance. With two cameras there is one redundant
//! observation, so the reprojection RMS carries little information about σ;
//! the propagated covariance does.
//!
//! # Refusals
//!
//! Fewer than two cameras, counts that do not match, a point behind any
//! camera (depth ≤ 0 after the DLT or the refinement), rays so close to
//! parallel that the depth is undetermined, and a pixel that cannot be
//! undistorted are errors.

use nalgebra::{DMatrix, DVector, Matrix3, Point2, Point3, Vector2};
use thiserror::Error;

use super::camera::{CameraError, PosedCamera};
use crate::pipeline::levenberg_marquardt::{self, LeastSquaresProblem, LmError, LmOptions};

/// Errors of triangulation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TriangulationError {
    /// Fewer than two cameras observe the point.
    #[error("{0} camera(s) cannot triangulate a point (need at least 2)")]
    TooFewCameras(usize),
    /// The number of pixels differs from the number of cameras.
    #[error("{pixels} pixel(s) given for {cameras} camera(s)")]
    CountMismatch {
        /// Cameras in the rig.
        cameras: usize,
        /// Pixels given.
        pixels: usize,
    },
    /// A camera's model or pixel is unusable.
    #[error("camera {camera}: {source}")]
    Camera {
        /// Index of the camera.
        camera: usize,
        /// What is wrong.
        source: CameraError,
    },
    /// The point lies behind a camera.
    #[error("the triangulated point lies behind camera {camera} (depth {depth_mm:.3} mm)")]
    BehindCamera {
        /// Index of the camera.
        camera: usize,
        /// Depth of the point in that camera (mm).
        depth_mm: f64,
    },
    /// The rays are (nearly) parallel: the depth is not determined.
    #[error("the viewing rays are nearly parallel: the point's depth is undetermined")]
    ParallelRays,
    /// The nonlinear refinement failed.
    #[error("refinement failed: {0}")]
    Refinement(String),
}

/// A triangulated point and its quality.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangulatedPoint {
    /// The point in the rig frame (mm).
    pub point_mm: Point3<f64>,
    /// Reprojection error (projected − observed) in each camera (px).
    pub reprojection_errors_px: Vec<Vector2<f64>>,
    /// sqrt(mean over cameras of ‖error‖²) (px).
    pub reproj_rms_px: f64,
    /// (JᵀJ)⁻¹: the point's covariance (mm²) for 1 px isotropic pixel noise.
    pub covariance_per_px2: Matrix3<f64>,
}

/// The linear (DLT) triangulation from ideal normalised coordinates.
pub fn triangulate_linear(
    cameras: &[PosedCamera],
    normalized: &[Vector2<f64>],
) -> Result<Point3<f64>, TriangulationError> {
    check_counts(cameras.len(), normalized.len())?;
    let mut a = DMatrix::zeros(2 * cameras.len(), 4);
    for (k, (cam, x)) in cameras.iter().zip(normalized).enumerate() {
        let camera_from_rig = cam.rig_from_camera.inverse().to_homogeneous();
        for c in 0..4 {
            a[(2 * k, c)] = x.x * camera_from_rig[(2, c)] - camera_from_rig[(0, c)];
            a[(2 * k + 1, c)] = x.y * camera_from_rig[(2, c)] - camera_from_rig[(1, c)];
        }
    }
    // Scale the translation column to O(1) so that the singular values
    // compare rotations and positions on the same footing.
    let scale = cameras
        .iter()
        .map(|c| c.rig_from_camera.translation.vector.norm())
        .fold(1.0f64, f64::max);
    for r in 0..a.nrows() {
        a[(r, 3)] /= scale;
    }
    let ata = a.transpose() * &a;
    let eig = ata.symmetric_eigen();
    let mut order: Vec<usize> = (0..4).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let (smallest, second) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    // A second null direction means the rays do not pin the point down.
    if second <= 1e-14 * eig.eigenvalues[order[3]].abs() || smallest > 0.5 * second {
        return Err(TriangulationError::ParallelRays);
    }
    let v = eig.eigenvectors.column(order[0]);
    if v[3].abs() < 1e-15 {
        return Err(TriangulationError::ParallelRays);
    }
    let point = Point3::new(v[0] / v[3], v[1] / v[3], v[2] / v[3]) * scale;
    Ok(point)
}

struct PointProblem<'a> {
    cameras: &'a [PosedCamera],
    pixels: &'a [Point2<f64>],
}

impl PointProblem<'_> {
    fn eval(
        &self,
        x: &DVector<f64>,
        residuals: Option<&mut DVector<f64>>,
        jacobian: Option<&mut DMatrix<f64>>,
    ) -> Result<(), LmError> {
        let p = Point3::new(x[0], x[1], x[2]);
        let mut residuals = residuals;
        let mut jacobian = jacobian;
        for (k, (cam, uv)) in self.cameras.iter().zip(self.pixels).enumerate() {
            let pc = cam.rig_from_camera.inverse_transform_point(&p);
            let proj = cam
                .model
                .project_with_jacobians(&pc)
                .map_err(|e| LmError::Model(format!("camera {k}: {e}")))?;
            if let Some(r) = residuals.as_deref_mut() {
                r[2 * k] = proj.pixel.x - uv.x;
                r[2 * k + 1] = proj.pixel.y - uv.y;
            }
            if let Some(j) = jacobian.as_deref_mut() {
                let r_cam_from_rig = cam.rig_from_camera.rotation.inverse().to_rotation_matrix();
                let d = proj.d_pixel_d_point * r_cam_from_rig.matrix();
                j.view_mut((2 * k, 0), (2, 3)).copy_from(&d);
            }
        }
        Ok(())
    }
}

impl LeastSquaresProblem for PointProblem<'_> {
    fn parameter_count(&self) -> usize {
        3
    }
    fn residual_count(&self) -> usize {
        2 * self.cameras.len()
    }
    fn residuals(&self, x: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        self.eval(x, Some(out), None)
    }
    fn jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), LmError> {
        self.eval(x, None, Some(out))
    }
}

fn check_counts(cameras: usize, pixels: usize) -> Result<(), TriangulationError> {
    if cameras != pixels {
        return Err(TriangulationError::CountMismatch { cameras, pixels });
    }
    if cameras < 2 {
        return Err(TriangulationError::TooFewCameras(cameras));
    }
    Ok(())
}

fn check_in_front(cameras: &[PosedCamera], p: &Point3<f64>) -> Result<(), TriangulationError> {
    for (camera, cam) in cameras.iter().enumerate() {
        let depth_mm = cam.rig_from_camera.inverse_transform_point(p).z;
        if depth_mm <= 0.0 {
            return Err(TriangulationError::BehindCamera { camera, depth_mm });
        }
    }
    Ok(())
}

/// Triangulates one point from raw (distorted) pixels, one per camera: DLT,
/// then reprojection-error minimisation.
pub fn triangulate_point(
    cameras: &[PosedCamera],
    pixels: &[Point2<f64>],
) -> Result<TriangulatedPoint, TriangulationError> {
    check_counts(cameras.len(), pixels.len())?;
    let mut normalized = Vec::with_capacity(cameras.len());
    for (camera, (cam, uv)) in cameras.iter().zip(pixels).enumerate() {
        let camera_error = |source| TriangulationError::Camera { camera, source };
        cam.model.validate().map_err(camera_error)?;
        normalized.push(
            cam.model
                .undistort_to_normalized(uv)
                .map_err(camera_error)?,
        );
    }
    let start = triangulate_linear(cameras, &normalized)?;
    check_in_front(cameras, &start)?;
    let problem = PointProblem { cameras, pixels };
    let options = LmOptions {
        max_iterations: 50,
        ..LmOptions::default()
    };
    let report = levenberg_marquardt::minimize(
        &problem,
        &DVector::from_column_slice(start.coords.as_slice()),
        &options,
    )
    .map_err(|e| TriangulationError::Refinement(e.to_string()))?;
    let point_mm = Point3::new(report.params[0], report.params[1], report.params[2]);
    check_in_front(cameras, &point_mm)?;
    let reprojection_errors_px: Vec<Vector2<f64>> = (0..cameras.len())
        .map(|k| Vector2::new(report.residuals[2 * k], report.residuals[2 * k + 1]))
        .collect();
    let reproj_rms_px = (report.residuals.norm_squared() / cameras.len() as f64).sqrt();
    let (inverse, _) = report.inverse_normal_matrix();
    let covariance_per_px2 = Matrix3::from_fn(|i, j| inverse[(i, j)]);
    Ok(TriangulatedPoint {
        point_mm,
        reprojection_errors_px,
        reproj_rms_px,
        covariance_per_px2,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::pipeline::geometry::camera::tests::rig_camera;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// Two cameras 800 mm apart, 2 m from the origin, toed in by ±11.3°.
    pub(crate) fn stereo_pair() -> Vec<PosedCamera> {
        let make = |x: f64, yaw: f64| PosedCamera {
            model: rig_camera(),
            rig_from_camera: Isometry3::from_parts(
                Translation3::new(x, 0.0, -2000.0),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw),
            ),
        };
        vec![make(-400.0, 0.2_f64.atan()), make(400.0, -(0.2_f64.atan()))]
    }

    fn random_point(rng: &mut ChaCha8Rng) -> Point3<f64> {
        Point3::new(
            rng.random_range(-200.0..200.0),
            rng.random_range(-200.0..200.0),
            rng.random_range(-200.0..200.0),
        )
    }

    #[test]
    fn noise_free_points_are_recovered_to_1e_9_mm() {
        let cams = stereo_pair();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            let p = random_point(&mut rng);
            let uv: Vec<_> = cams.iter().map(|c| c.project(&p).unwrap()).collect();
            let t = triangulate_point(&cams, &uv).unwrap();
            worst = worst.max((t.point_mm - p).norm());
            assert!(t.reproj_rms_px < 1e-9);
        }
        println!("noise-free triangulation, worst of 500: {worst:.2e} mm");
        assert!(worst < 1e-9, "worst {worst:e} mm");
    }

    #[test]
    fn noisy_rms_matches_the_propagated_noise_floor() {
        let cams = stereo_pair();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let sigma_px = 0.05;
        let noise = Normal::new(0.0, sigma_px).unwrap();
        let n = 2000;
        let (mut sum_err2, mut sum_pred2) = (0.0, 0.0);
        for _ in 0..n {
            let p = random_point(&mut rng);
            let uv: Vec<_> = cams
                .iter()
                .map(|c| {
                    c.project(&p).unwrap()
                        + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng))
                })
                .collect();
            let t = triangulate_point(&cams, &uv).unwrap();
            sum_err2 += (t.point_mm - p).norm_squared();
            sum_pred2 += sigma_px * sigma_px * t.covariance_per_px2.trace();
        }
        let (rms, predicted) = ((sum_err2 / n as f64).sqrt(), (sum_pred2 / n as f64).sqrt());
        println!("σ = {sigma_px} px: 3D RMS {rms:.5} mm, propagated floor {predicted:.5} mm");
        // The squared error is a sum of 3 n (correlated) chi-square terms;
        // for n = 2000 the sample RMS is within ~2 % (1σ) of the prediction,
        // so 10 % is a > 4σ bound.
        assert!(
            (rms / predicted - 1.0).abs() < 0.10,
            "rms {rms} vs {predicted}"
        );
    }

    #[test]
    fn three_cameras_work_and_bad_inputs_are_refused() {
        let mut cams = stereo_pair();
        let mut third = cams[0];
        third.rig_from_camera = Isometry3::from_parts(
            Translation3::new(0.0, -500.0, -2000.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -0.25),
        );
        cams.push(third);
        let p = Point3::new(10.0, 20.0, 30.0);
        let uv: Vec<_> = cams.iter().map(|c| c.project(&p).unwrap()).collect();
        assert!((triangulate_point(&cams, &uv).unwrap().point_mm - p).norm() < 1e-9);
        assert_eq!(
            triangulate_point(&cams, &uv[..2]),
            Err(TriangulationError::CountMismatch {
                cameras: 3,
                pixels: 2
            })
        );
        assert_eq!(
            triangulate_point(&cams[..1], &uv[..1]),
            Err(TriangulationError::TooFewCameras(1))
        );
        // A point behind both cameras projects to valid pixels under the
        // pinhole sign flip; triangulation must notice.
        let cams2 = &cams[..2];
        let behind = Point3::new(0.0, 0.0, -4000.0);
        let uv_behind: Vec<_> = cams2
            .iter()
            .map(|c| {
                let pc = c.rig_from_camera.inverse_transform_point(&behind);
                c.model.project(&Point3::new(-pc.x, -pc.y, -pc.z)).unwrap()
            })
            .collect();
        assert!(matches!(
            triangulate_point(cams2, &uv_behind),
            Err(TriangulationError::BehindCamera { .. })
        ));
        // Identical cameras: parallel rays.
        let same = [cams[0], cams[0]];
        let uv_same = [uv[0], uv[0]];
        assert_eq!(
            triangulate_point(&same, &uv_same),
            Err(TriangulationError::ParallelRays)
        );
        let nan = [Point2::new(f64::NAN, 0.0), uv[1]];
        assert!(matches!(
            triangulate_point(cams2, &nan),
            Err(TriangulationError::Camera {
                camera: 0,
                source: CameraError::NotFinite
            })
        ));
    }
}
