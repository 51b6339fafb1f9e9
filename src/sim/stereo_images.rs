//! Camera images of the virtual IR stereo system: the circular targets of
//! [`super::stereo_rig`] rendered through the exact area-sampled ellipse
//! renderer of [`super::ellipse_render`], so that the pipeline's detectors
//! and target-localisation methods can replace the observation-level noise
//! model of [`super::stereo_rig::VirtualStereoRig::observe`].
//!
//! # Model
//!
//! A circle's perspective image in ideal normalised coordinates is exactly
//! the conic Q' of `pipeline::geometry::ellipse_bias::projected_circle_conic`.
//! The lens distortion is not projective, so the distorted image of the
//! circle is not exactly an ellipse; it is drawn as the ellipse obtained by
//! mapping Q' through the distortion's first-order (affine) expansion about
//! the ellipse's ideal centre e: pixel = p₀ + K₂ J (x − e), where
//! p₀ = `pixel_of_normalized(e)` is the distorted centre, J = ∂x_d/∂x at e
//! and K₂ = diag(fx, fy). Its centre is therefore exactly the biased
//! ellipse centre that `ellipse_centre_pixel` reports for the same target
//! (the observation model of [`super::stereo_rig::CentreModel::EllipseCentre`]).
//! What the expansion leaves out is the distortion's curvature over the
//! target: averaged over a circle of normalised radius ρ = a/f about a
//! point x, the second-order term shifts the centre by ¼ ρ² ∇²x_d,
//! ≈ 2 k₁ ρ² x in normalised units, i.e. 2 |k₁| (a/f)² |x| f ≈ 4e-4 px for
//! an 8 px target 0.1 off axis (the seed's 12 mm stickers at 2 m), 0.01 px
//! for a 22 px target 0.22 off axis. The rendered images therefore carry
//! the perspective bias of ellipse centres exactly and the distortion's
//! centre bias only to that level.
//!
//! # Visibility
//!
//! A retro-reflective target is drawn only when its face points towards the
//! camera and its ellipse lies wholly inside the image (a clipped target
//! would be flagged partial by the detector anyway); the others are listed
//! with the reason so that a test or the GUI can say why a target is
//! missing.
//!
//! # Size
//!
//! The image size is the camera model's; [`scaled_camera`] makes a smaller
//! camera with the same field of view, so tests render 512x384 frames in a
//! few milliseconds instead of 2048x1536.

use nalgebra::{Matrix2, Matrix3, Point2, Point3, Unit, Vector2, Vector3};
use thiserror::Error;

use super::ellipse_render::{render_targets, EllipseSpec, RenderError, RenderParams};
use super::stereo_rig::{CalibrationEndEffector, CircularTarget};
use crate::pipeline::geometry::camera::{CameraModel, PosedCamera};
use crate::pipeline::geometry::ellipse_bias::{projected_circle_conic, CircleInCamera};
use crate::pipeline::geometry::fronto_parallel::PlacedImage;
use crate::pipeline::geometry::iterative_refinement::{
    RefinementPoint, RefinementTarget, RefinementView,
};
use crate::pipeline::image::{BitDepth, GrayImage};
use crate::pipeline::targets::conic::Conic;

/// Errors of the stereo image renderer.
#[derive(Debug, Error)]
pub enum StereoImageError {
    /// The renderer refused its input.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The scale of [`scaled_camera`] is not a positive number.
    #[error("image scale {0} is not a positive number")]
    BadScale(f64),
    /// The margin of [`render_target_patches`] is not in 1..=1000 px.
    #[error("patch margin {0} px is not in 1..=1000")]
    BadMargin(f64),
    /// True and measured grid points differ in number.
    #[error("{truth} true grid points but {measured} measured")]
    CountMismatch {
        /// True points.
        truth: usize,
        /// Measured points.
        measured: usize,
    },
    /// A calibration target is not seen.
    #[error("grid point {point}: target {target} is not seen ({why:?})")]
    NotVisible {
        /// The grid point.
        point: usize,
        /// The target.
        target: usize,
        /// Why.
        why: Hidden,
    },
}

/// Why a target is not in a camera's image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hidden {
    /// Its reflective face points away from the camera (or is edge-on).
    FacingAway,
    /// It is behind the camera or its image is not an ellipse.
    NotAnEllipse,
    /// Its ellipse is not wholly inside the image.
    OutsideImage,
}

/// One target's image in one camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagedTarget {
    /// The target's index in the list given to the renderer.
    pub index: usize,
    /// The ellipse drawn (pixels, FORMATS.md convention).
    pub ellipse: EllipseSpec,
    /// The projection of the circle's centre (raw pixel): what the
    /// perspective-bias correction aims at.
    pub centre_px: Point2<f64>,
}

impl ImagedTarget {
    /// The ellipse's centre (raw pixel): what an ideal ellipse fit finds.
    pub fn ellipse_centre_px(&self) -> Point2<f64> {
        Point2::new(self.ellipse.x, self.ellipse.y)
    }
}

/// One camera's rendered frame and the truth behind it.
#[derive(Debug, Clone)]
pub struct CameraImage {
    /// The frame (the camera model's size).
    pub image: GrayImage,
    /// The targets drawn, in target order.
    pub targets: Vec<ImagedTarget>,
    /// The targets not drawn, with the reason.
    pub hidden: Vec<(usize, Hidden)>,
}

/// Sensor settings of the IR cameras: 8 bit, dark background, bright
/// retro-reflective targets with a slight rim falloff, 1 px blur and 1.5
/// gray levels of noise (a well-exposed flash image).
pub fn ir_render_params() -> RenderParams {
    RenderParams {
        background: 12.0,
        amplitude: 200.0,
        falloff: 0.05,
        blur_sigma_px: 1.0,
        noise_sigma: 1.5,
        depth: BitDepth::Eight,
        supersample: 16,
    }
}

/// A camera with the same field of view and distortion but `scale` times
/// the pixels per axis (focal lengths scale, the principal point keeps its
/// place on the sensor: pixel j covers [j − ½, j + ½], so
/// c' = (c + ½) s − ½).
pub fn scaled_camera(model: &CameraModel, scale: f64) -> Result<CameraModel, StereoImageError> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(StereoImageError::BadScale(scale));
    }
    let mut out = *model;
    out.width = ((f64::from(model.width) * scale).round() as u32).max(1);
    out.height = ((f64::from(model.height) * scale).round() as u32).max(1);
    out.intrinsics.fx *= scale;
    out.intrinsics.fy *= scale;
    out.intrinsics.cx = (model.intrinsics.cx + 0.5) * scale - 0.5;
    out.intrinsics.cy = (model.intrinsics.cy + 0.5) * scale - 0.5;
    Ok(out)
}

/// The image ellipse of `target` in `camera` (see the module docs), or why
/// the target is not seen.
pub fn target_ellipse(
    camera: &PosedCamera,
    index: usize,
    target: &CircularTarget,
) -> Result<ImagedTarget, Hidden> {
    let camera_from_rig = camera.rig_from_camera.inverse();
    let centre = camera_from_rig * target.centre_mm;
    let normal = camera_from_rig * target.normal.into_inner();
    if centre.z <= 0.0 {
        return Err(Hidden::NotAnEllipse);
    }
    if normal.dot(&centre.coords) >= 0.0 {
        return Err(Hidden::FacingAway);
    }
    let circle = CircleInCamera {
        centre_mm: centre,
        normal: Unit::new_normalize(normal),
        radius_mm: target.radius_mm,
    };
    let q = projected_circle_conic(&circle).map_err(|_| Hidden::NotAnEllipse)?;
    // Scale to unit size: Q' of a small target has entries ~ (f/r)².
    let q = q / q.abs().max();
    let m = Matrix2::new(q[(0, 0)], q[(0, 1)], q[(1, 0)], q[(1, 1)]);
    let e = m.try_inverse().ok_or(Hidden::NotAnEllipse)? * -Vector2::new(q[(0, 2)], q[(1, 2)]);
    let model = &camera.model;
    let (distorted, j) = model.distort_normalized(e);
    let p0 = model.pixel_of_distorted(distorted);
    let a = Matrix2::new(model.intrinsics.fx, 0.0, 0.0, model.intrinsics.fy) * j;
    let a_inv = a.try_inverse().ok_or(Hidden::NotAnEllipse)?;
    // Homogeneous pixel → ideal normalised map x = e + A⁻¹ (p − p₀).
    let offset = e - a_inv * p0.coords;
    let h = Matrix3::new(
        a_inv[(0, 0)],
        a_inv[(0, 1)],
        offset.x,
        a_inv[(1, 0)],
        a_inv[(1, 1)],
        offset.y,
        0.0,
        0.0,
        1.0,
    );
    let pixel_conic = h.transpose() * q * h;
    let ellipse = Conic::from_matrix(&pixel_conic)
        .to_ellipse()
        .map_err(|_| Hidden::NotAnEllipse)?;
    let centre_px = model.project(&centre).map_err(|_| Hidden::NotAnEllipse)?;
    // The conic's centre is p₀ up to rounding; p₀ is the exact value.
    let spec = EllipseSpec {
        x: p0.x,
        y: p0.y,
        semi_major: ellipse.semi_major,
        semi_minor: ellipse.semi_minor,
        angle_deg: ellipse.angle_deg,
    };
    // The blurred edge reaches ~3σ beyond the ellipse; keep 3 px spare.
    let reach = spec.semi_major + 3.0;
    let inside = spec.x - reach >= -0.5
        && spec.y - reach >= -0.5
        && spec.x + reach <= f64::from(model.width) - 0.5
        && spec.y + reach <= f64::from(model.height) - 0.5;
    if !inside {
        return Err(Hidden::OutsideImage);
    }
    Ok(ImagedTarget {
        index,
        ellipse: spec,
        centre_px,
    })
}

/// The targets `camera` sees (their image ellipses) and the others with
/// the reason.
fn imaged_targets(
    camera: &PosedCamera,
    targets: &[CircularTarget],
) -> (Vec<ImagedTarget>, Vec<(usize, Hidden)>) {
    let mut imaged = Vec::with_capacity(targets.len());
    let mut hidden = Vec::new();
    for (i, t) in targets.iter().enumerate() {
        match target_ellipse(camera, i, t) {
            Ok(it) => imaged.push(it),
            Err(why) => hidden.push((i, why)),
        }
    }
    (imaged, hidden)
}

/// Renders `camera`'s frame of `targets` (its model's image size); `seed`
/// seeds the sensor noise.
pub fn render_camera_image(
    camera: &PosedCamera,
    targets: &[CircularTarget],
    params: &RenderParams,
    seed: u64,
) -> Result<CameraImage, StereoImageError> {
    let (imaged, hidden) = imaged_targets(camera, targets);
    let specs: Vec<EllipseSpec> = imaged.iter().map(|t| t.ellipse).collect();
    let image = render_targets(
        camera.model.width,
        camera.model.height,
        &specs,
        params,
        seed,
    )?;
    Ok(CameraImage {
        image,
        targets: imaged,
        hidden,
    })
}

/// Default margin of [`render_target_patches`] around a target's ellipse
/// (px): room for the blurred edge, the detector's ROI margin and the
/// fronto-parallel view of `pipeline::geometry::fronto_parallel`.
pub const PATCH_MARGIN_PX: f64 = 20.0;

/// One target's cut-out of a camera frame and the truth behind it.
#[derive(Debug, Clone)]
pub struct TargetPatch {
    /// The target's image ellipse and centre (frame pixels).
    pub truth: ImagedTarget,
    /// The patch and its place in the frame.
    pub patch: PlacedImage,
}

/// A camera's target patches.
#[derive(Debug, Clone)]
pub struct CameraPatches {
    /// One patch per drawn target, in target order.
    pub patches: Vec<TargetPatch>,
    /// The targets not drawn, with the reason.
    pub hidden: Vec<(usize, Hidden)>,
}

/// Renders, for every target `camera` sees, only the square of the frame
/// within `margin_px` of its ellipse (clipped to the frame), with every
/// target that reaches into that square: the pixels a detector's ROI uses,
/// without the cost of a whole 2048x1536 frame. The renderer is exact
/// under integer shifts (area sampling on the pixel grid), so a patch
/// equals the same square of [`render_camera_image`]'s frame up to the
/// noise, which is seeded per patch from `seed` and the target's index.
pub fn render_target_patches(
    camera: &PosedCamera,
    targets: &[CircularTarget],
    params: &RenderParams,
    seed: u64,
    margin_px: f64,
) -> Result<CameraPatches, StereoImageError> {
    if !(margin_px.is_finite() && (1.0..=1000.0).contains(&margin_px)) {
        return Err(StereoImageError::BadMargin(margin_px));
    }
    let (imaged, hidden) = imaged_targets(camera, targets);
    let (width, height) = (camera.model.width as i64, camera.model.height as i64);
    // Blur reach of a neighbour into the patch.
    let reach = 4.0 * params.blur_sigma_px + 2.0;
    let mut patches = Vec::with_capacity(imaged.len());
    for it in &imaged {
        let e = &it.ellipse;
        let h = (e.semi_major + margin_px).ceil() as i64;
        let (cx, cy) = (e.x.round() as i64, e.y.round() as i64);
        let (x0, y0) = ((cx - h).max(0), (cy - h).max(0));
        let (x1, y1) = ((cx + h).min(width - 1), (cy + h).min(height - 1));
        let specs: Vec<EllipseSpec> = imaged
            .iter()
            .map(|o| o.ellipse)
            .filter(|o| {
                let r = o.semi_major + reach;
                o.x + r >= x0 as f64
                    && o.x - r <= x1 as f64
                    && o.y + r >= y0 as f64
                    && o.y - r <= y1 as f64
            })
            .map(|o| EllipseSpec {
                x: o.x - x0 as f64,
                y: o.y - y0 as f64,
                ..o
            })
            .collect();
        let patch_seed = seed ^ (it.index as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let image = render_targets(
            (x1 - x0 + 1) as u32,
            (y1 - y0 + 1) as u32,
            &specs,
            params,
            patch_seed,
        )?;
        patches.push(TargetPatch {
            truth: *it,
            patch: PlacedImage {
                image,
                origin_px: (x0 as u32, y0 as u32),
            },
        });
    }
    Ok(CameraPatches { patches, hidden })
}

/// One camera's rendered calibration data: the seed's end effector at
/// every grid point, one patch per target (§3.2), in the form
/// `pipeline::geometry::iterative_refinement` calibrates from.
#[derive(Debug, Clone)]
pub struct CalibrationImages {
    /// One view: the tracker's SMR readings, each marked by the end
    /// effector's targets (nominal offsets from their barycentre).
    pub views: Vec<RefinementView>,
    /// The patches the targets refer to.
    pub images: Vec<PlacedImage>,
    /// The drawn targets' truth, per grid point.
    pub truth: Vec<Vec<ImagedTarget>>,
}

/// Renders `camera`'s images of `effector` with its SMR at each of
/// `smr_mm` (truth); `measured_mm` are the tracker's readings, the object
/// points. Every target must be seen.
pub fn render_calibration_grid(
    camera: &PosedCamera,
    smr_mm: &[Point3<f64>],
    measured_mm: &[Point3<f64>],
    effector: &CalibrationEndEffector,
    params: &RenderParams,
    seed: u64,
) -> Result<CalibrationImages, StereoImageError> {
    if smr_mm.len() != measured_mm.len() {
        return Err(StereoImageError::CountMismatch {
            truth: smr_mm.len(),
            measured: measured_mm.len(),
        });
    }
    let mut points = Vec::with_capacity(smr_mm.len());
    let mut images = Vec::with_capacity(smr_mm.len() * effector.nominal_mm.len());
    let mut truth = Vec::with_capacity(smr_mm.len());
    for (p, (smr, measured)) in smr_mm.iter().zip(measured_mm).enumerate() {
        let point_seed = seed.wrapping_add((p as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
        let drawn = render_target_patches(
            camera,
            &effector.targets_at(smr),
            params,
            point_seed,
            PATCH_MARGIN_PX,
        )?;
        if let Some(&(target, why)) = drawn.hidden.first() {
            return Err(StereoImageError::NotVisible {
                point: p,
                target,
                why,
            });
        }
        let mut targets = Vec::with_capacity(drawn.patches.len());
        let mut point_truth = Vec::with_capacity(drawn.patches.len());
        for patch in drawn.patches {
            let c = patch.truth.ellipse_centre_px();
            targets.push(RefinementTarget {
                image: images.len(),
                hint_px: Point2::new(c.x.round(), c.y.round()),
                offset_mm: effector.nominal_mm[patch.truth.index],
                normal: effector.normal,
                radius_mm: effector.radius_mm,
            });
            point_truth.push(patch.truth);
            images.push(patch.patch);
        }
        points.push(RefinementPoint {
            object_mm: *measured,
            targets,
        });
        truth.push(point_truth);
    }
    Ok(CalibrationImages {
        views: vec![RefinementView { points }],
        images,
        truth,
    })
}

/// The workbench's demo target set around `centre` (rig frame, mm): twelve
/// 12 mm retro-reflective stickers on a 3D fixture about 300 x 200 x 150 mm,
/// each facing the rig origin but tilted by up to ~25° so that the
/// ellipses and their perspective bias differ from target to target.
pub fn demo_target_set(centre: &Point3<f64>) -> Vec<CircularTarget> {
    // (x, y, z) offsets (mm) and tilt (deg) about the x / y axes.
    const LAYOUT: [(f64, f64, f64, f64, f64); 12] = [
        (-150.0, -100.0, 0.0, 10.0, -15.0),
        (-50.0, -100.0, 40.0, 0.0, 20.0),
        (50.0, -100.0, -30.0, -10.0, 5.0),
        (150.0, -100.0, 60.0, 15.0, 25.0),
        (-150.0, 0.0, -60.0, -20.0, 0.0),
        (-50.0, 0.0, 80.0, 5.0, -25.0),
        (50.0, 0.0, 0.0, 20.0, 10.0),
        (150.0, 0.0, -75.0, -5.0, -10.0),
        (-150.0, 100.0, 75.0, 0.0, 15.0),
        (-50.0, 100.0, -45.0, 25.0, -5.0),
        (50.0, 100.0, 30.0, -15.0, -20.0),
        (150.0, 100.0, -15.0, 10.0, 0.0),
    ];
    LAYOUT
        .iter()
        .map(|&(x, y, z, tilt_x, tilt_y)| {
            let c = centre + Vector3::new(x, y, z);
            let towards_rig = Unit::new_normalize(-c.coords);
            let tilt = nalgebra::UnitQuaternion::from_euler_angles(
                tilt_x.to_radians(),
                tilt_y.to_radians(),
                0.0,
            );
            CircularTarget {
                centre_mm: c,
                normal: tilt * towards_rig,
                radius_mm: 6.0,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
