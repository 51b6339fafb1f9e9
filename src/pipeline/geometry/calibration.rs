//! Camera calibration by bundle adjustment over all parameters, with the
//! standard deviation of every parameter (seed 001 §3.2).
//!
//! # Model
//!
//! Unknowns: the nine camera parameters θ = (fx, fy, cx, cy, k1, k2, p1, p2,
//! k3) (some may be held fixed, e.g. k3 for a short lens) and one pose
//! `camera_from_object` per view. Residuals: for every point i of view v,
//! r = project(θ, R_v X_i + t_v) − uv_i in pixels (the model of
//! `camera.rs`). Levenberg–Marquardt (`levenberg_marquardt.rs`) minimises
//! Σ‖r‖² from the closed-form start of `calibration_init.rs` (DLT + RQ for a
//! non-planar point set such as the seed's 5x5x5 tracker grid, Zhang for
//! planar boards). Rotations are updated on SO(3): R ← exp(\[δ\]×) R, so the
//! analytic Jacobian ∂r/∂δ = −J_point [R X]× needs no Euler angles.
//!
//! # Uncertainty
//!
//! Σ = s² (JᵀJ)⁻¹ at the optimum with s² = Σ r²/(m − n), the usual
//! first-order estimate for independent pixel errors of equal variance. Its
//! diagonal gives the standard deviation of every parameter. A parameter is
//! flagged *poorly observed* when its 1σ uncertainty alone moves the
//! projection of the worst image corner by more than
//! [`CalibrationOptions::flag_effect_px`], or its variance is unbounded
//! (an unobservable direction of JᵀJ): this measures "poorly observed" in
//! the unit that matters (pixels) and is independent of the parameter's
//! scale. Those flags are what the GUI shows next to a value.
//!
//! # Refusals
//!
//! Mismatched counts, non-finite numbers, a view with fewer than 4 points
//! or all its points on one line, a single planar view (it cannot determine
//! a full camera model: Zhang needs two boards in general position), planar
//! views that do not constrain K (repeated or parallel boards), fewer
//! residuals than unknowns, and a point behind the camera at the solution.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point2, Point3, Vector2};

pub use super::calibration_error::CalibrationError;
use super::calibration_init::{
    decompose_projection, homography, pose_from_dlt, pose_from_homography, projection_dlt,
    view_shape, zhang_intrinsics, ViewShape,
};
use super::camera::{CameraModel, Distortion, Intrinsics, PARAM_COUNT, PARAM_NAMES};
use super::equilibrated_covariance::scaled_inverse_normal_matrix;
use super::pose_parameters::{pose_from_params, retract_rotation};
use crate::pipeline::levenberg_marquardt::{
    self, LeastSquaresProblem, LmError, LmOptions, Termination,
};

/// One calibration view: object points (mm, in the view's object frame) and
/// their measured raw pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationView {
    /// Object points (mm).
    pub object_mm: Vec<Point3<f64>>,
    /// Measured pixels, one per object point.
    pub image_px: Vec<Point2<f64>>,
}

/// Calibration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Hold k3 at zero (short lenses, few views).
    pub fix_k3: bool,
    /// Hold p1, p2 at zero.
    pub fix_tangential: bool,
    /// Flag a parameter whose 1σ effect at the worst image corner exceeds
    /// this (px).
    pub flag_effect_px: f64,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            fix_k3: false,
            fix_tangential: false,
            flag_effect_px: 0.5,
        }
    }
}

/// One estimated camera parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterEstimate {
    /// Name (fx, fy, cx, cy, k1, k2, p1, p2, k3).
    pub name: &'static str,
    /// Estimated value (px for fx..cy, dimensionless for distortion).
    pub value: f64,
    /// Standard deviation (same unit; 0 when held fixed, ∞ if unobservable).
    pub std: f64,
    /// Held fixed, not estimated.
    pub fixed: bool,
    /// Pixel displacement at the worst image corner caused by 1σ (px).
    pub effect_px: f64,
    /// The data determine this parameter poorly (see the module docs).
    pub poorly_observed: bool,
}

/// A view's result.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewResult {
    /// `T_camera<-object`: the object frame's pose in the camera frame.
    pub camera_from_object: Isometry3<f64>,
    /// Reprojection error (projected − observed) per point (px).
    pub residuals_px: Vec<Vector2<f64>>,
    /// RMS of the residual lengths (px).
    pub rms_px: f64,
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraCalibration {
    /// The calibrated camera.
    pub camera: CameraModel,
    /// Every parameter with its standard deviation and flag.
    pub parameters: Vec<ParameterEstimate>,
    /// Covariance of the nine parameters (fixed ones: zero rows).
    pub covariance: DMatrix<f64>,
    /// Per-view poses and residuals.
    pub views: Vec<ViewResult>,
    /// RMS of all residual lengths (px).
    pub rms_px: f64,
    /// Condition number of JᵀJ.
    pub condition_number: f64,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// Non-fatal remarks (iteration limit, poorly observed parameters).
    pub warnings: Vec<String>,
}

struct Bundle<'a> {
    width: u32,
    height: u32,
    views: &'a [CalibrationView],
    free: Vec<usize>,
    fixed_values: [f64; PARAM_COUNT],
}

impl Bundle<'_> {
    fn camera(&self, p: &DVector<f64>) -> CameraModel {
        let mut all = self.fixed_values;
        for (k, &j) in self.free.iter().enumerate() {
            all[j] = p[k];
        }
        CameraModel::from_params(self.width, self.height, &all)
    }

    fn pose(&self, p: &DVector<f64>, v: usize) -> Isometry3<f64> {
        pose_from_params(p, self.free.len() + 6 * v)
    }

    fn eval(
        &self,
        p: &DVector<f64>,
        mut r: Option<&mut DVector<f64>>,
        mut jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), LmError> {
        let camera = self.camera(p);
        let mut row = 0;
        for (v, view) in self.views.iter().enumerate() {
            let pose = self.pose(p, v);
            let col = self.free.len() + 6 * v;
            for (x, uv) in view.object_mm.iter().zip(&view.image_px) {
                let rotated = pose.rotation * x.coords;
                let pc = Point3::from(rotated + pose.translation.vector);
                let proj = camera
                    .project_with_jacobians(&pc)
                    .map_err(|e| LmError::Model(e.to_string()))?;
                if let Some(r) = r.as_deref_mut() {
                    r[row] = proj.pixel.x - uv.x;
                    r[row + 1] = proj.pixel.y - uv.y;
                }
                if let Some(j) = jac.as_deref_mut() {
                    for (k, &pj) in self.free.iter().enumerate() {
                        j[(row, k)] = proj.d_pixel_d_params[(0, pj)];
                        j[(row + 1, k)] = proj.d_pixel_d_params[(1, pj)];
                    }
                    let d_rot = -proj.d_pixel_d_point * rotated.cross_matrix();
                    j.view_mut((row, col), (2, 3)).copy_from(&d_rot);
                    j.view_mut((row, col + 3), (2, 3))
                        .copy_from(&proj.d_pixel_d_point);
                }
                row += 2;
            }
        }
        Ok(())
    }
}

impl LeastSquaresProblem for Bundle<'_> {
    fn parameter_count(&self) -> usize {
        self.free.len() + 6 * self.views.len()
    }
    fn residual_count(&self) -> usize {
        2 * self.views.iter().map(|v| v.object_mm.len()).sum::<usize>()
    }
    fn residuals(&self, p: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        self.eval(p, Some(out), None)
    }
    fn jacobian(&self, p: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), LmError> {
        self.eval(p, None, Some(out))
    }
    fn retract(&self, p: &DVector<f64>, delta: &DVector<f64>) -> DVector<f64> {
        let mut out = p + delta;
        for v in 0..self.views.len() {
            retract_rotation(&mut out, p, delta, self.free.len() + 6 * v);
        }
        out
    }
}

fn check_views(
    width: u32,
    height: u32,
    views: &[CalibrationView],
) -> Result<Vec<ViewShape>, CalibrationError> {
    if width == 0 || height == 0 {
        return Err(CalibrationError::BadImageSize { width, height });
    }
    if views.is_empty() {
        return Err(CalibrationError::NoViews);
    }
    let mut shapes = Vec::with_capacity(views.len());
    for (v, view) in views.iter().enumerate() {
        if view.object_mm.len() != view.image_px.len() {
            return Err(CalibrationError::CountMismatch {
                view: v,
                object: view.object_mm.len(),
                image: view.image_px.len(),
            });
        }
        for (i, (x, u)) in view.object_mm.iter().zip(&view.image_px).enumerate() {
            if !x
                .coords
                .iter()
                .chain(u.coords.iter())
                .all(|c| c.is_finite())
            {
                return Err(CalibrationError::NotFinite { view: v, point: i });
            }
        }
        let shape = view_shape(v, &view.object_mm)?;
        if shape == ViewShape::NonPlanar && view.object_mm.len() < 6 {
            return Err(CalibrationError::TooFewPoints {
                view: v,
                points: view.object_mm.len(),
                needed: 6,
            });
        }
        shapes.push(shape);
    }
    Ok(shapes)
}

/// Closed-form K and per-view poses (see `calibration_init.rs`).
fn initial_guess(
    width: u32,
    height: u32,
    views: &[CalibrationView],
    shapes: &[ViewShape],
) -> Result<(Matrix3<f64>, Vec<Isometry3<f64>>), CalibrationError> {
    let undetermined = |s: &str| CalibrationError::Undetermined(s.to_string());
    let largest_3d = (0..views.len())
        .filter(|&v| shapes[v] == ViewShape::NonPlanar)
        .max_by_key(|&v| views[v].object_mm.len());
    let plane_points = |v: usize, t: &Isometry3<f64>| -> Vec<Point2<f64>> {
        views[v].object_mm.iter().map(|x| (t * x).xy()).collect()
    };
    let k = if let Some(v) = largest_3d {
        let p = projection_dlt(&views[v].object_mm, &views[v].image_px);
        decompose_projection(&p)
            .ok_or_else(|| undetermined("the DLT projection matrix is singular or reflected"))?
            .0
    } else {
        if views.len() < 2 {
            return Err(undetermined("one planar view cannot determine a full camera model (need two or more boards in different orientations)"));
        }
        let hs: Vec<Matrix3<f64>> = shapes
            .iter()
            .enumerate()
            .filter_map(|(v, s)| match s {
                ViewShape::Planar { plane_from_object } => Some(homography(
                    &plane_points(v, plane_from_object),
                    &views[v].image_px,
                )),
                ViewShape::NonPlanar => None,
            })
            .collect();
        zhang_intrinsics(&hs, width, height).ok_or_else(|| {
            undetermined(
                "the planar views do not constrain the intrinsics (repeated or parallel boards)",
            )
        })?
    };
    let mut poses = Vec::with_capacity(views.len());
    for (v, shape) in shapes.iter().enumerate() {
        let pose = match shape {
            ViewShape::Planar { plane_from_object } => {
                let h = homography(&plane_points(v, plane_from_object), &views[v].image_px);
                pose_from_homography(&k, &h).map(|c| c * plane_from_object)
            }
            ViewShape::NonPlanar => pose_from_dlt(&k, &views[v].object_mm, &views[v].image_px),
        };
        poses.push(pose.ok_or_else(|| undetermined("a view's pose could not be initialised"))?);
    }
    Ok((k, poses))
}

/// Calibrates one camera from planar boards and/or non-planar point sets.
pub fn calibrate_camera(
    width: u32,
    height: u32,
    views: &[CalibrationView],
    options: &CalibrationOptions,
) -> Result<CameraCalibration, CalibrationError> {
    let shapes = check_views(width, height, views)?;
    let (k, poses) = initial_guess(width, height, views, &shapes)?;
    let mut free: Vec<usize> = (0..PARAM_COUNT).collect();
    free.retain(|&j| {
        !(options.fix_k3 && j == 8) && !(options.fix_tangential && (j == 6 || j == 7))
    });
    let start_camera = CameraModel {
        width,
        height,
        intrinsics: Intrinsics {
            fx: k[(0, 0)],
            fy: k[(1, 1)],
            cx: k[(0, 2)],
            cy: k[(1, 2)],
        },
        distortion: Distortion::default(),
    };
    let bundle = Bundle {
        width,
        height,
        views,
        free: free.clone(),
        fixed_values: start_camera.params(),
    };
    let mut start = DVector::zeros(bundle.parameter_count());
    for (i, &j) in free.iter().enumerate() {
        start[i] = start_camera.params()[j];
    }
    for (v, pose) in poses.iter().enumerate() {
        let o = free.len() + 6 * v;
        start
            .fixed_rows_mut::<3>(o)
            .copy_from(&pose.rotation.scaled_axis());
        start
            .fixed_rows_mut::<3>(o + 3)
            .copy_from(&pose.translation.vector);
    }
    let m = bundle.residual_count();
    if m <= bundle.parameter_count() {
        return Err(CalibrationError::Undetermined(format!(
            "{m} residuals for {} unknowns",
            bundle.parameter_count()
        )));
    }
    let report = levenberg_marquardt::minimize(
        &bundle,
        &start,
        &LmOptions {
            max_iterations: 300,
            ..LmOptions::default()
        },
    )
    .map_err(|e| CalibrationError::Undetermined(e.to_string()))?;
    let camera = bundle.camera(&report.params);
    let (inverse, condition_number) = scaled_inverse_normal_matrix(&report.jacobian);
    let s2 = report.residual_variance().unwrap_or(0.0);
    let mut covariance = DMatrix::zeros(PARAM_COUNT, PARAM_COUNT);
    for (a, &ja) in free.iter().enumerate() {
        for (b, &jb) in free.iter().enumerate() {
            covariance[(ja, jb)] = s2 * inverse[(a, b)];
        }
    }
    let mut warnings = Vec::new();
    if report.termination == Termination::MaxIterations {
        warnings.push("the bundle adjustment reached its iteration limit".to_string());
    }
    let parameters = parameter_estimates(&camera, &covariance, &free, options, &mut warnings);
    let mut view_results = Vec::with_capacity(views.len());
    let mut offset = 0;
    for (v, view) in views.iter().enumerate() {
        let pose = bundle.pose(&report.params, v);
        for (i, x) in view.object_mm.iter().enumerate() {
            if (pose * x).z <= 0.0 {
                return Err(CalibrationError::BehindCamera { view: v, point: i });
            }
        }
        let residuals_px: Vec<Vector2<f64>> = (0..view.object_mm.len())
            .map(|i| {
                Vector2::new(
                    report.residuals[offset + 2 * i],
                    report.residuals[offset + 2 * i + 1],
                )
            })
            .collect();
        offset += 2 * view.object_mm.len();
        let rms_px = (residuals_px.iter().map(|r| r.norm_squared()).sum::<f64>()
            / residuals_px.len() as f64)
            .sqrt();
        view_results.push(ViewResult {
            camera_from_object: pose,
            residuals_px,
            rms_px,
        });
    }
    let rms_px = (report.residuals.norm_squared() / (m / 2) as f64).sqrt();
    Ok(CameraCalibration {
        camera,
        parameters,
        covariance,
        views: view_results,
        rms_px,
        condition_number,
        iterations: report.iterations,
        warnings,
    })
}

/// Standard deviations, corner effects and flags of the nine parameters.
fn parameter_estimates(
    camera: &CameraModel,
    covariance: &DMatrix<f64>,
    free: &[usize],
    options: &CalibrationOptions,
    warnings: &mut Vec<String>,
) -> Vec<ParameterEstimate> {
    let i = &camera.intrinsics;
    let corners = [
        (0.0, 0.0),
        (f64::from(camera.width) - 1.0, 0.0),
        (0.0, f64::from(camera.height) - 1.0),
        (
            f64::from(camera.width) - 1.0,
            f64::from(camera.height) - 1.0,
        ),
    ];
    // ∂uv/∂θ at each corner's ray (found by undistortion, or the distorted
    // normalised coordinates if the corner lies beyond the lens's fold).
    let jacobians: Vec<_> = corners
        .iter()
        .map(|&(u, v)| {
            let pixel = Point2::new(u, v);
            let x = camera
                .undistort_to_normalized(&pixel)
                .unwrap_or(Vector2::new((u - i.cx) / i.fx, (v - i.cy) / i.fy));
            camera
                .project_with_jacobians(&Point3::new(x.x, x.y, 1.0))
                .map(|p| p.d_pixel_d_params)
                .ok()
        })
        .collect();
    let values = camera.params();
    (0..PARAM_COUNT)
        .map(|j| {
            let fixed = !free.contains(&j);
            let std = covariance[(j, j)].max(0.0).sqrt();
            let effect_px = jacobians
                .iter()
                .flatten()
                .map(|d| std * d.column(j).norm())
                .fold(0.0, f64::max);
            let poorly_observed = !fixed && (!std.is_finite() || effect_px > options.flag_effect_px);
            if poorly_observed {
                warnings.push(format!("{} is poorly observed: 1σ = {std:.3e} moves the image corners by {effect_px:.3} px", PARAM_NAMES[j]));
            }
            ParameterEstimate { name: PARAM_NAMES[j], value: values[j], std, fixed, effect_px, poorly_observed }
        })
        .collect()
}

#[cfg(test)]
mod tests;
