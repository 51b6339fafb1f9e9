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
//! (the observation model of [`super::stereo_rig::CentreModel::EllipseCentre`]),
//! and the neglected curvature of the distortion over a ~20 px target is of
//! the order of k₁ (r/f)² · r ≈ 1e-6 px here.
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
use super::stereo_rig::CircularTarget;
use crate::pipeline::geometry::camera::{CameraModel, PosedCamera};
use crate::pipeline::geometry::ellipse_bias::{projected_circle_conic, CircleInCamera};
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

/// Renders `camera`'s frame of `targets` (its model's image size); `seed`
/// seeds the sensor noise.
pub fn render_camera_image(
    camera: &PosedCamera,
    targets: &[CircularTarget],
    params: &RenderParams,
    seed: u64,
) -> Result<CameraImage, StereoImageError> {
    let mut imaged = Vec::with_capacity(targets.len());
    let mut hidden = Vec::new();
    for (i, t) in targets.iter().enumerate() {
        match target_ellipse(camera, i, t) {
            Ok(it) => imaged.push(it),
            Err(why) => hidden.push((i, why)),
        }
    }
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
mod tests {
    use super::*;
    use crate::pipeline::geometry::ellipse_bias::ellipse_centre_pixel;
    use crate::pipeline::targets::{locate_targets, Method, Params};
    use crate::sim::stereo_rig::{true_cameras, StereoRigConfig};

    /// The rig's cameras at a quarter of the pixels per axis (512x384).
    fn small_rig() -> Vec<PosedCamera> {
        true_cameras(&StereoRigConfig::default())
            .into_iter()
            .map(|mut c| {
                c.model = scaled_camera(&c.model, 0.25).unwrap();
                c
            })
            .collect()
    }

    /// Targets large enough to be ~8 px in radius in the 512x384 image
    /// (the 2048 px camera's 12 mm stickers are ~8 px at 2 m too).
    fn big_targets() -> Vec<CircularTarget> {
        demo_target_set(&Point3::new(0.0, 0.0, 2000.0))
            .into_iter()
            .map(|mut t| {
                t.radius_mm = 24.0;
                t
            })
            .collect()
    }

    #[test]
    fn the_ellipse_centre_is_the_observation_models_biased_centre() {
        let cam = &true_cameras(&StereoRigConfig::default())[0];
        for (i, t) in demo_target_set(&Point3::new(0.0, 0.0, 2000.0))
            .iter()
            .enumerate()
        {
            let it = target_ellipse(cam, i, t).unwrap();
            let camera_from_rig = cam.rig_from_camera.inverse();
            let circle = CircleInCamera {
                centre_mm: camera_from_rig * t.centre_mm,
                normal: Unit::new_normalize(camera_from_rig * t.normal.into_inner()),
                radius_mm: t.radius_mm,
            };
            let biased = ellipse_centre_pixel(&cam.model, &circle).unwrap();
            assert!((it.ellipse_centre_px() - biased).norm() < 1e-9);
            // 12 mm at ~2 m: radius 2800 · 6 / 2000 ≈ 8.4 px, tilt ≤ ~30°.
            assert!(
                it.ellipse.semi_major > 7.5 && it.ellipse.semi_major < 9.5,
                "{it:?}"
            );
            assert!(it.ellipse.semi_minor / it.ellipse.semi_major > 0.8);
            // The bias is real but small (module docs of ellipse_bias).
            let bias = (it.ellipse_centre_px() - it.centre_px).norm();
            assert!(bias < 0.05, "bias {bias} px");
        }
    }

    #[test]
    fn the_ellipse_matches_densely_projected_circle_points() {
        // Independent check of shape and orientation: project points of
        // the circle through the full (distorted) camera and evaluate them
        // in the drawn ellipse's own axes: ρ = 1 to the distortion's
        // curvature over the target (~1e-5).
        let cam = &true_cameras(&StereoRigConfig::default())[1];
        let t = demo_target_set(&Point3::new(0.0, 0.0, 2000.0))[3];
        let it = target_ellipse(cam, 3, &t).unwrap();
        let n = t.normal.into_inner();
        let a = n.cross(&Vector3::x()).normalize();
        let b = n.cross(&a);
        let e = &it.ellipse;
        let (s, c) = e.angle_deg.to_radians().sin_cos();
        let mut worst: f64 = 0.0;
        for k in 0..360 {
            let th = f64::from(k).to_radians();
            let p = t.centre_mm + t.radius_mm * (th.cos() * a + th.sin() * b);
            let px = cam.project(&p).unwrap();
            let (dx, dy) = (px.x - e.x, px.y - e.y);
            let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
            let rho = ((u / e.semi_major).powi(2) + (v / e.semi_minor).powi(2)).sqrt();
            worst = worst.max((rho - 1.0).abs());
        }
        assert!(worst < 1e-4, "worst |ρ − 1| = {worst}");
    }

    #[test]
    fn rendered_centres_are_located_back_within_the_noise() {
        let rig = small_rig();
        let targets = big_targets();
        let params = ir_render_params();
        let locate = Params::default();
        for (k, cam) in rig.iter().enumerate() {
            let frame = render_camera_image(cam, &targets, &params, 7 + k as u64).unwrap();
            assert_eq!((frame.image.width(), frame.image.height()), (512, 384));
            assert_eq!(frame.targets.len(), 12, "hidden: {:?}", frame.hidden);
            let report = locate_targets(&frame.image, Method::PointLine, &locate).unwrap();
            assert_eq!(report.targets.len(), 12, "{:?}", report.warnings);
            let mut sum2 = 0.0;
            for truth in &frame.targets {
                let c = truth.ellipse_centre_px();
                let found = report
                    .targets
                    .iter()
                    .min_by(|p, q| {
                        let d =
                            |t: &&crate::pipeline::targets::Target| (t.x - c.x).hypot(t.y - c.y);
                        d(p).total_cmp(&d(q))
                    })
                    .unwrap();
                let err = (found.x - c.x).hypot(found.y - c.y);
                // Point-line on an 8 px target with 1.5 gray levels of noise
                // over 200 of contrast: a few hundredths of a pixel (the
                // targets module's accuracy table); 4σ of its own estimate
                // plus 0.01 px of method bias.
                let sigma = found.sigma_px.unwrap();
                assert!(
                    err < 4.0 * sigma * std::f64::consts::SQRT_2 + 0.01,
                    "camera {k} target {}: error {err} px, σ {sigma}",
                    truth.index
                );
                sum2 += err * err;
            }
            let rms = (sum2 / 12.0).sqrt();
            assert!(rms < 0.05, "camera {k}: rms {rms} px");
        }
    }

    #[test]
    fn noise_free_centres_are_located_to_a_hundredth_of_a_pixel() {
        let rig = small_rig();
        let params = RenderParams {
            noise_sigma: 0.0,
            ..ir_render_params()
        };
        let frame = render_camera_image(&rig[0], &big_targets(), &params, 1).unwrap();
        let report = locate_targets(&frame.image, Method::PointLine, &Params::default()).unwrap();
        for truth in &frame.targets {
            let c = truth.ellipse_centre_px();
            let err = report
                .targets
                .iter()
                .map(|t| (t.x - c.x).hypot(t.y - c.y))
                .fold(f64::MAX, f64::min);
            assert!(err < 0.01, "target {}: {err} px", truth.index);
        }
    }

    #[test]
    fn hidden_targets_and_bad_scales_are_reported() {
        let cam = &small_rig()[0];
        let centre = Point3::new(0.0, 0.0, 2000.0);
        let away = CircularTarget {
            centre_mm: centre,
            normal: Vector3::z_axis(),
            radius_mm: 6.0,
        };
        let outside = CircularTarget {
            centre_mm: Point3::new(1500.0, 0.0, 2000.0),
            normal: -Vector3::z_axis(),
            radius_mm: 6.0,
        };
        let behind = CircularTarget {
            centre_mm: Point3::new(0.0, 0.0, -500.0),
            normal: Vector3::z_axis(),
            radius_mm: 6.0,
        };
        let frame =
            render_camera_image(cam, &[away, outside, behind], &ir_render_params(), 3).unwrap();
        assert!(frame.targets.is_empty());
        assert_eq!(
            frame.hidden,
            vec![
                (0, Hidden::FacingAway),
                (1, Hidden::OutsideImage),
                (2, Hidden::NotAnEllipse)
            ]
        );
        assert!(matches!(
            scaled_camera(&cam.model, 0.0),
            Err(StereoImageError::BadScale(_))
        ));
        // Scaling keeps the principal point's place on the sensor.
        let full = &true_cameras(&StereoRigConfig::default())[0].model;
        let half = scaled_camera(full, 0.5).unwrap();
        assert_eq!((half.width, half.height), (1024, 768));
        let rel = |m: &CameraModel| (m.intrinsics.cx + 0.5) / f64::from(m.width);
        assert!((rel(full) - rel(&half)).abs() < 1e-12);
    }
}
