//! Camera calibration with iterative refinement of the targets' image
//! points by the calibrated model (seed 001 §3.2 and its ref. \[55\]:
//! "the camera parameters are recomputed and refined iteratively through
//! successive undistortion and unprojection of images from the calibration
//! artifact, which results in higher accuracy in center localization of
//! each individual target"; the procedure of Datta, Kim & Kanade, ICCV
//! Workshops 2009, for circular targets).
//!
//! # Data
//!
//! A calibration *point* is an object point X (mm, e.g. the laser
//! tracker's SMR reading) and the circular targets that mark it in the
//! image: the seed's end effector carries nine, whose image barycentre is
//! the point's image; a board has one per point. Each target has a nominal
//! offset from X and a normal (object frame), a radius, and an image that
//! shows it (a frame, or a patch of it: [`PlacedImage`]).
//!
//! # Algorithm
//!
//! 0. *Single pass* (what the seed does before refining): every target is
//!    located in its raw image with the chosen [`Method`], the point's
//!    image is the mean of its targets' ellipse centres, and
//!    `calibrate_camera` fits the model θ₀ and the view poses.
//! 1. Iteration k: with θₖ₋₁ and the poses, each target's centre
//!    C = T_v (X + offset) and normal are predicted in the camera frame; it
//!    is re-located in a distortion-free fronto-parallel view of its plane
//!    (`fronto_parallel.rs`), which gives its centre P* on the plane; the
//!    point's image is `project(θₖ₋₁, mean of its P*)`. Unprojection removes
//!    three biases of the single pass: the perspective bias of each ellipse
//!    centre, the distortion's bending of the ellipse, and the bias of a 2D
//!    barycentre: the mean of the projections of targets at different
//!    depths is not the projection of their mean (a second-order term
//!    f · mean(Δx Δz) / Z², ~0.08 px for the seed's 60 mm end effector
//!    tilted 11°, which varies over the volume as 1/Z²).
//! 2. Recalibrate from the refined points: θₖ.
//! 3. Stop when the calibrated projections of all calibration points
//!    moved by at most [`RefinementOptions::tolerance_px`] between θₖ₋₁
//!    and θₖ (poses included): this measures parameter stability in the
//!    unit of the data, and holds for noise-free data, where standard
//!    deviations vanish.
//!
//! The map θₖ₋₁ → θₖ is a contraction: the image points depend on the
//! model only through the (second-order) residual tilt of the views, so the
//! second recalibration moves the projections by a small fraction of the
//! first and two or three iterations converge. A step that moves them more
//! than the one before is divergence ([`RefinementError::Diverged`]); no
//! convergence within [`RefinementOptions::max_iterations`] is
//! [`RefinementError::NotConverged`].

use std::cmp::Ordering;

use nalgebra::{Point2, Point3, Unit, Vector3};
use thiserror::Error;

use super::calibration::{
    calibrate_camera, CalibrationError, CalibrationOptions, CalibrationView, CameraCalibration,
};
use super::ellipse_bias::CircleInCamera;
pub use super::fronto_parallel::PlacedImage;
use super::fronto_parallel::{relocate_target, RelocationError};
use crate::pipeline::targets::{
    locate_targets_with, Method, Params, TargetError, TargetReport, TargetWorkspace,
};

/// Errors of the iterative calibration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RefinementError {
    /// An option is out of its domain.
    #[error("invalid refinement option {name}: {reason}")]
    BadOption {
        /// The option.
        name: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// A calibration point has no targets.
    #[error("view {view}, point {point}: no targets")]
    NoTargets {
        /// The view.
        view: usize,
        /// The point.
        point: usize,
    },
    /// A target names an image that was not given.
    #[error(
        "view {view}, point {point}, target {target}: image {image} of {images} does not exist"
    )]
    NoSuchImage {
        /// The view.
        view: usize,
        /// The point.
        point: usize,
        /// The target.
        target: usize,
        /// The index given.
        image: usize,
        /// Images given.
        images: usize,
    },
    /// The targets module refused an image or its parameters.
    #[error("image {image}: {source}")]
    Targets {
        /// The image.
        image: usize,
        /// Why.
        source: TargetError,
    },
    /// No whole target at a target's hint in its raw image.
    #[error("view {view}, point {point}, target {target}: no target found at ({x:.1}, {y:.1})")]
    NotFound {
        /// The view.
        view: usize,
        /// The point.
        point: usize,
        /// The target.
        target: usize,
        /// Hint column.
        x: f64,
        /// Hint row.
        y: f64,
    },
    /// A target could not be re-located in its fronto-parallel view.
    #[error("iteration {iteration}, view {view}, point {point}, target {target}: {source}")]
    Relocation {
        /// The iteration (1-based).
        iteration: usize,
        /// The view.
        view: usize,
        /// The point.
        point: usize,
        /// The target.
        target: usize,
        /// Why.
        source: RelocationError,
    },
    /// A calibration failed.
    #[error("iteration {iteration}: {source}")]
    Calibration {
        /// The iteration (0 = the single pass).
        iteration: usize,
        /// Why.
        source: CalibrationError,
    },
    /// An iteration moved the calibrated projections more than the one
    /// before.
    #[error("diverged at iteration {iteration}: the projections moved {change_px:.2e} px after {previous_px:.2e} px")]
    Diverged {
        /// The iteration.
        iteration: usize,
        /// Its change (px).
        change_px: f64,
        /// The previous iteration's change (px).
        previous_px: f64,
    },
    /// The iteration limit was reached.
    #[error("not converged after {iterations} iterations: the last moved the projections {change_px:.2e} px")]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// The last change (px).
        change_px: f64,
    },
}

/// One circular target marking a calibration point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefinementTarget {
    /// Index of the image that shows it.
    pub image: usize,
    /// A frame pixel inside the target's raw image (e.g. the detection's
    /// centre): picks the target among those located in its image.
    pub hint_px: Point2<f64>,
    /// Nominal centre − object point (object frame, mm).
    pub offset_mm: Vector3<f64>,
    /// Unit normal of the reflective face (object frame).
    pub normal: Unit<Vector3<f64>>,
    /// Radius (mm).
    pub radius_mm: f64,
}

/// A calibration point and the targets that mark it.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinementPoint {
    /// The object point (mm).
    pub object_mm: Point3<f64>,
    /// Its targets (≥ 1); the point's image is their barycentre.
    pub targets: Vec<RefinementTarget>,
}

/// One calibration view (one pose of the calibration object).
#[derive(Debug, Clone, PartialEq)]
pub struct RefinementView {
    /// The points of the view.
    pub points: Vec<RefinementPoint>,
}

/// Settings of the iterative calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinementOptions {
    /// Target localisation method (the seed uses point-line).
    pub method: Method,
    /// Target localisation parameters.
    pub params: Params,
    /// Calibration settings.
    pub calibration: CalibrationOptions,
    /// Convergence: largest move of a calibrated projection (px).
    pub tolerance_px: f64,
    /// Iteration limit (recalibrations after the single pass).
    pub max_iterations: usize,
    /// Margin of the fronto-parallel views around the disc (view px).
    pub margin_px: f64,
}

impl Default for RefinementOptions {
    fn default() -> Self {
        Self {
            method: Method::PointLine,
            params: Params::default(),
            calibration: CalibrationOptions::default(),
            tolerance_px: 1e-3,
            max_iterations: 10,
            margin_px: 12.0,
        }
    }
}

/// What one recalibration changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefinementStep {
    /// RMS reprojection error of the new calibration (px).
    pub rms_px: f64,
    /// Largest move of a calibrated projection from the previous
    /// calibration (px): the convergence measure.
    pub change_px: f64,
    /// Largest move of a point's image from the previous iteration (px).
    pub max_shift_px: f64,
    /// Largest |Δθⱼ| / σⱼ over the free camera parameters.
    pub max_change_sigma: f64,
}

/// The result of the iterative calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinedCalibration {
    /// The single-pass calibration (raw ellipse centres).
    pub single_pass: CameraCalibration,
    /// The refined calibration.
    pub calibration: CameraCalibration,
    /// The single pass's image points.
    pub raw_views: Vec<CalibrationView>,
    /// The refined image points.
    pub views: Vec<CalibrationView>,
    /// One entry per recalibration after the single pass.
    pub history: Vec<RefinementStep>,
}

fn check_options(options: &RefinementOptions) -> Result<(), RefinementError> {
    let bad = |name, reason| Err(RefinementError::BadOption { name, reason });
    if !(options.tolerance_px.is_finite() && options.tolerance_px > 0.0) {
        return bad("tolerance_px", "must be a positive number");
    }
    if options.max_iterations == 0 {
        return bad("max_iterations", "must be at least 1");
    }
    if !(options.margin_px.is_finite() && options.margin_px > 0.0) {
        return bad("margin_px", "must be a positive number");
    }
    Ok(())
}

fn check_views(views: &[RefinementView], images: usize) -> Result<(), RefinementError> {
    for (v, view) in views.iter().enumerate() {
        for (p, point) in view.points.iter().enumerate() {
            if point.targets.is_empty() {
                return Err(RefinementError::NoTargets { view: v, point: p });
            }
            for (t, target) in point.targets.iter().enumerate() {
                if target.image >= images {
                    return Err(RefinementError::NoSuchImage {
                        view: v,
                        point: p,
                        target: t,
                        image: target.image,
                        images,
                    });
                }
            }
        }
    }
    Ok(())
}

/// The single pass's image points: every target located in its raw image
/// (each image once), each point's image the mean of its targets' ellipse
/// centres (seed §3.2).
pub fn raw_image_points(
    views: &[RefinementView],
    images: &[PlacedImage],
    method: Method,
    params: &Params,
) -> Result<Vec<CalibrationView>, RefinementError> {
    check_views(views, images.len())?;
    let mut reports: Vec<Option<TargetReport>> = vec![None; images.len()];
    let mut workspace = TargetWorkspace::default();
    let mut out = Vec::with_capacity(views.len());
    for (v, view) in views.iter().enumerate() {
        let mut image_px = Vec::with_capacity(view.points.len());
        for (p, point) in view.points.iter().enumerate() {
            let mut sum = Vector3::zeros();
            for (t, target) in point.targets.iter().enumerate() {
                let placed = &images[target.image];
                if reports[target.image].is_none() {
                    let report = locate_targets_with(&placed.image, method, params, &mut workspace)
                        .map_err(|source| RefinementError::Targets {
                            image: target.image,
                            source,
                        })?;
                    reports[target.image] = Some(report);
                }
                let (ox, oy) = (f64::from(placed.origin_px.0), f64::from(placed.origin_px.1));
                let hint = target.hint_px;
                let found = reports[target.image]
                    .iter()
                    .flat_map(|r| &r.targets)
                    .filter(|c| c.partial.is_none())
                    .map(|c| (Point2::new(c.x + ox, c.y + oy), c.semi_major))
                    .filter(|(c, a)| (c - hint).norm() <= *a)
                    .min_by(|x, y| (x.0 - hint).norm().total_cmp(&(y.0 - hint).norm()))
                    .ok_or(RefinementError::NotFound {
                        view: v,
                        point: p,
                        target: t,
                        x: hint.x,
                        y: hint.y,
                    })?;
                sum += Vector3::new(found.0.x, found.0.y, 1.0);
            }
            image_px.push(Point2::new(sum.x / sum.z, sum.y / sum.z));
        }
        out.push(CalibrationView {
            object_mm: view.points.iter().map(|p| p.object_mm).collect(),
            image_px,
        });
    }
    Ok(out)
}

/// The image points of `iteration`, re-located with `current`.
fn relocated_points(
    views: &[RefinementView],
    images: &[PlacedImage],
    current: &CameraCalibration,
    options: &RefinementOptions,
    iteration: usize,
    workspace: &mut TargetWorkspace,
) -> Result<Vec<CalibrationView>, RefinementError> {
    let model = &current.camera;
    let mut out = Vec::with_capacity(views.len());
    for (v, (view, pose)) in views.iter().zip(&current.views).enumerate() {
        let camera_from_object = pose.camera_from_object;
        let mut image_px = Vec::with_capacity(view.points.len());
        for (p, point) in view.points.iter().enumerate() {
            let mut sum = Vector3::zeros();
            for (t, target) in point.targets.iter().enumerate() {
                let circle = CircleInCamera {
                    centre_mm: camera_from_object * (point.object_mm + target.offset_mm),
                    normal: camera_from_object.rotation * target.normal,
                    radius_mm: target.radius_mm,
                };
                let found = relocate_target(
                    &images[target.image],
                    model,
                    &circle,
                    options.method,
                    &options.params,
                    options.margin_px,
                    workspace,
                )
                .map_err(|source| RefinementError::Relocation {
                    iteration,
                    view: v,
                    point: p,
                    target: t,
                    source,
                })?;
                sum += found.centre_mm.coords;
            }
            let centre = Point3::from(sum / point.targets.len() as f64);
            let pixel = model
                .project(&centre)
                .map_err(|e| RefinementError::Relocation {
                    iteration,
                    view: v,
                    point: p,
                    target: 0,
                    source: e.into(),
                })?;
            image_px.push(pixel);
        }
        out.push(CalibrationView {
            object_mm: view.points.iter().map(|p| p.object_mm).collect(),
            image_px,
        });
    }
    Ok(out)
}

/// Largest move of a calibrated projection of the calibration points
/// between two calibrations of the same views (px).
fn projection_change_px(
    a: &CameraCalibration,
    b: &CameraCalibration,
    views: &[CalibrationView],
) -> f64 {
    let mut worst: f64 = 0.0;
    for ((view, va), vb) in views.iter().zip(&a.views).zip(&b.views) {
        for x in &view.object_mm {
            let pa = a.camera.project(&(va.camera_from_object * x));
            let pb = b.camera.project(&(vb.camera_from_object * x));
            worst = match (pa, pb) {
                (Ok(pa), Ok(pb)) => worst.max((pa - pb).norm()),
                _ => f64::INFINITY,
            };
        }
    }
    worst
}

fn step(
    previous: &CameraCalibration,
    next: &CameraCalibration,
    previous_views: &[CalibrationView],
    next_views: &[CalibrationView],
) -> RefinementStep {
    let max_shift_px = previous_views
        .iter()
        .zip(next_views)
        .flat_map(|(a, b)| a.image_px.iter().zip(&b.image_px))
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    let max_change_sigma = previous
        .parameters
        .iter()
        .zip(&next.parameters)
        .filter(|(_, q)| !q.fixed && q.std.is_finite() && q.std > 0.0)
        .map(|(p, q)| (q.value - p.value).abs() / q.std)
        .fold(0.0, f64::max);
    RefinementStep {
        rms_px: next.rms_px,
        change_px: projection_change_px(previous, next, next_views),
        max_shift_px,
        max_change_sigma,
    }
}

/// The stopping rule: `Ok(true)` when `step` moved the projections by at
/// most `tolerance_px`, an error when it moved them more than the step
/// before (and more than the tolerance).
fn progress(
    previous: Option<&RefinementStep>,
    step: &RefinementStep,
    iteration: usize,
    tolerance_px: f64,
) -> Result<bool, RefinementError> {
    if step.change_px <= tolerance_px {
        return Ok(true);
    }
    // A NaN change is no progress either.
    let grew = |p: &RefinementStep| {
        matches!(
            step.change_px.partial_cmp(&p.change_px),
            Some(Ordering::Greater) | None
        )
    };
    match previous {
        Some(p) if grew(p) => Err(RefinementError::Diverged {
            iteration,
            change_px: step.change_px,
            previous_px: p.change_px,
        }),
        _ => Ok(false),
    }
}

/// Calibrates a camera from images of circular targets: the single pass,
/// then re-localisation and recalibration until the calibration is stable
/// (see the module documentation).
pub fn calibrate_iteratively(
    width: u32,
    height: u32,
    views: &[RefinementView],
    images: &[PlacedImage],
    options: &RefinementOptions,
) -> Result<RefinedCalibration, RefinementError> {
    check_options(options)?;
    let raw_views = raw_image_points(views, images, options.method, &options.params)?;
    let calibrate = |iteration: usize, v: &[CalibrationView]| {
        calibrate_camera(width, height, v, &options.calibration)
            .map_err(|source| RefinementError::Calibration { iteration, source })
    };
    let single_pass = calibrate(0, &raw_views)?;
    let mut current = single_pass.clone();
    let mut current_views = raw_views.clone();
    let mut history: Vec<RefinementStep> = Vec::new();
    let mut workspace = TargetWorkspace::default();
    for iteration in 1..=options.max_iterations {
        let next_views =
            relocated_points(views, images, &current, options, iteration, &mut workspace)?;
        let next = calibrate(iteration, &next_views)?;
        let s = step(&current, &next, &current_views, &next_views);
        let converged = progress(history.last(), &s, iteration, options.tolerance_px)?;
        history.push(s);
        current = next;
        current_views = next_views;
        if converged {
            return Ok(RefinedCalibration {
                single_pass,
                calibration: current,
                raw_views,
                views: current_views,
                history,
            });
        }
    }
    Err(RefinementError::NotConverged {
        iterations: options.max_iterations,
        change_px: history.last().map_or(f64::INFINITY, |s| s.change_px),
    })
}

#[cfg(test)]
mod tests;
