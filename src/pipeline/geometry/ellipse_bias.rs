//! Perspective bias of ellipse centres: the centre of the image of a circle
//! is not the image of the circle's centre (DESIGN.md "Known problems in
//! the seeds"; seed 001 §2 fits ellipses and triangulates their centres as
//! if they were the targets' centres).
//!
//! # Model
//!
//! A circular target of radius r with centre C and unit normal n (camera
//! frame). With an orthonormal basis (a, b) of its plane, the points
//! C + s a + t b with s² + t² = r² are the circle, and the pinhole map
//! (normalised coordinates) of its plane is the homography H = [a b C]:
//! x ~ H (s, t, 1)ᵀ. The circle's conic Q = diag(1, 1, −r²) maps to the
//! image conic Q' = H⁻ᵀ Q H⁻¹, whose centre solves
//! [Q'₁₁ Q'₁₂; Q'₁₂ Q'₂₂] x = −[Q'₁₃; Q'₂₃] (Hartley & Zisserman, §2.2 and
//! §8.3). The pixel centre follows by K (an affine map, which preserves
//! conic centres). The bias is that centre minus the projection of C; to
//! first order it is f (r/Z)² times a factor of the tilt and the offset
//! from the optical axis, so it grows with the target size and the angle.
//!
//! Lens distortion is applied to the point, not to the curve: the bias is
//! computed in ideal coordinates, where the image of a circle is exactly an
//! ellipse, and a measured (distorted) ellipse centre is corrected by
//! undistorting it, subtracting the bias and distorting again. The error of
//! this order of operations is the distortion's curvature over the ellipse
//! (second order in the target's ~20 px image size), negligible here.
//!
//! # What is observable
//!
//! The correction needs the target's radius (known: a 12 mm sticker) and its
//! centre and normal in the camera frame: in practice the triangulated
//! centre and the normal of the rigid target set's pose, so the correction
//! is applied once with the uncorrected estimate and the triangulation is
//! repeated (the bias changes by far less than its own size between the two).

use nalgebra::{Matrix2, Matrix3, Point2, Point3, Unit, Vector2, Vector3};
use thiserror::Error;

use super::camera::{CameraError, CameraModel};

/// Errors of the bias computation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EllipseBiasError {
    /// The radius is not positive and finite.
    #[error("target radius {0} mm is not a positive number")]
    BadRadius(f64),
    /// The circle is seen edge-on or crosses the camera's plane: its image
    /// is not an ellipse.
    #[error("the target is seen edge-on or crosses the image plane: its image is not an ellipse")]
    NotAnEllipse,
    /// A camera-model failure (a point behind the camera, undistortion).
    #[error(transparent)]
    Camera(#[from] CameraError),
}

/// A circular target in the camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleInCamera {
    /// Centre (mm).
    pub centre_mm: Point3<f64>,
    /// Unit normal of the target's plane.
    pub normal: Unit<Vector3<f64>>,
    /// Radius (mm).
    pub radius_mm: f64,
}

/// The image conic of a circle in ideal (undistorted) normalised
/// coordinates: the symmetric Q' = H⁻ᵀ diag(1, 1, −r²) H⁻¹ of the module
/// documentation, with xᵀ Q' x = 0 for the homogeneous normalised points
/// x = (X/Z, Y/Z, 1) of the circle. The renderer of the virtual stereo
/// images draws this exact ellipse; [`ellipse_centre_normalized`] takes its
/// centre.
pub fn projected_circle_conic(circle: &CircleInCamera) -> Result<Matrix3<f64>, EllipseBiasError> {
    let r = circle.radius_mm;
    if !(r.is_finite() && r > 0.0) {
        return Err(EllipseBiasError::BadRadius(r));
    }
    let n = circle.normal.into_inner();
    // A plane through the camera centre images as a line, whatever the
    // rounding of the conic says.
    let c = circle.centre_mm.coords;
    if n.dot(&c).abs() <= 1e-9 * c.norm() {
        return Err(EllipseBiasError::NotAnEllipse);
    }
    // Any unit vector not parallel to n seeds the in-plane basis.
    let seed = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = n.cross(&seed).normalize();
    let b = n.cross(&a);
    let h = Matrix3::from_columns(&[a, b, circle.centre_mm.coords]);
    let h_inv = h.try_inverse().ok_or(EllipseBiasError::NotAnEllipse)?;
    let q = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -r * r));
    let conic = h_inv.transpose() * q * h_inv;
    let m = Matrix2::new(conic[(0, 0)], conic[(0, 1)], conic[(1, 0)], conic[(1, 1)]);
    // An ellipse has a definite upper-left block; a hyperbola or parabola
    // means the circle crosses the plane Z = 0 through the camera centre.
    if m.determinant() <= 0.0 {
        return Err(EllipseBiasError::NotAnEllipse);
    }
    Ok(conic)
}

/// The ideal (undistorted) normalised centre of the image ellipse of a
/// circle (see the module documentation).
pub fn ellipse_centre_normalized(
    circle: &CircleInCamera,
) -> Result<Vector2<f64>, EllipseBiasError> {
    let conic = projected_circle_conic(circle)?;
    let m = Matrix2::new(conic[(0, 0)], conic[(0, 1)], conic[(1, 0)], conic[(1, 1)]);
    let centre = m.try_inverse().ok_or(EllipseBiasError::NotAnEllipse)?
        * -Vector2::new(conic[(0, 2)], conic[(1, 2)]);
    Ok(centre)
}

/// The perspective bias in ideal pixels: ellipse centre − projection of the
/// circle's centre (pinhole part of `camera`).
pub fn perspective_bias_px(
    camera: &CameraModel,
    circle: &CircleInCamera,
) -> Result<Vector2<f64>, EllipseBiasError> {
    let c = circle.centre_mm;
    if c.z <= 0.0 {
        return Err(CameraError::BehindCamera { depth_mm: c.z }.into());
    }
    let e = ellipse_centre_normalized(circle)?;
    let i = &camera.intrinsics;
    Ok(Vector2::new(
        i.fx * (e.x - c.x / c.z),
        i.fy * (e.y - c.y / c.z),
    ))
}

/// The raw pixel where an ellipse fit finds the target's centre: the ideal
/// ellipse centre, distorted (what a simulator should report).
pub fn ellipse_centre_pixel(
    camera: &CameraModel,
    circle: &CircleInCamera,
) -> Result<Point2<f64>, EllipseBiasError> {
    if circle.centre_mm.z <= 0.0 {
        return Err(CameraError::BehindCamera {
            depth_mm: circle.centre_mm.z,
        }
        .into());
    }
    Ok(camera.pixel_of_normalized(ellipse_centre_normalized(circle)?))
}

/// Corrects a measured raw ellipse-centre pixel to the (raw) pixel of the
/// circle's centre, given the circle's estimated geometry.
pub fn correct_ellipse_centre(
    camera: &CameraModel,
    measured_px: &Point2<f64>,
    circle: &CircleInCamera,
) -> Result<Point2<f64>, EllipseBiasError> {
    let bias = perspective_bias_px(camera, circle)?;
    let i = &camera.intrinsics;
    let ideal = camera.undistort_to_normalized(measured_px)?;
    let corrected = ideal - Vector2::new(bias.x / i.fx, bias.y / i.fy);
    Ok(camera.pixel_of_normalized(corrected))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::camera::tests::rig_camera;
    use approx::assert_relative_eq;

    fn circle(x: f64, y: f64, z: f64, tilt_deg: f64, radius_mm: f64) -> CircleInCamera {
        // Normal towards the camera, tilted about the y axis.
        let t = tilt_deg.to_radians();
        CircleInCamera {
            centre_mm: Point3::new(x, y, z),
            normal: Unit::new_normalize(Vector3::new(t.sin(), 0.0, -t.cos())),
            radius_mm,
        }
    }

    #[test]
    fn fronto_parallel_on_axis_has_no_bias_and_the_conic_is_the_right_size() {
        let cam = rig_camera();
        let c = circle(0.0, 0.0, 2000.0, 0.0, 6.0);
        assert!(perspective_bias_px(&cam, &c).unwrap().norm() < 1e-12);
        // Any circle parallel to the image plane projects to a circle
        // centred on the image of its centre, even off axis.
        let off = circle(300.0, -200.0, 2000.0, 0.0, 6.0);
        assert!(perspective_bias_px(&cam, &off).unwrap().norm() < 1e-10);
    }

    #[test]
    fn bias_matches_a_densely_sampled_ellipse() {
        // Independent check: sample the circle, project, and take the
        // centre of the projected curve as the midpoint of its extreme
        // points along x and y (exact for an ellipse).
        let c = circle(250.0, 120.0, 1900.0, 40.0, 6.0);
        let n = c.normal.into_inner();
        let a = n.cross(&Vector3::x()).normalize();
        let b = n.cross(&a);
        let (mut min_x, mut max_x, mut min_y, mut max_y) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for k in 0..200_000 {
            let th = k as f64 / 200_000.0 * std::f64::consts::TAU;
            let p = c.centre_mm + c.radius_mm * (th.cos() * a + th.sin() * b);
            let (x, y) = (p.x / p.z, p.y / p.z);
            min_x = min_x.min(x);
            max_x = max_x.max(x);
            min_y = min_y.min(y);
            max_y = max_y.max(y);
        }
        let sampled = Vector2::new(0.5 * (min_x + max_x), 0.5 * (min_y + max_y));
        let exact = ellipse_centre_normalized(&c).unwrap();
        // Sampling error of the extremes: (Δθ)² r / Z / 8 ≈ 1e-15.
        assert_relative_eq!(exact, sampled, epsilon = 1e-11);
    }

    #[test]
    fn twelve_mm_targets_at_2_m_bias_and_its_correction() {
        // Seed 001 §3.1: 12 mm stickers, ~2 m. Bias in px for tilts 0–60°
        // at the centre and at the edge of a 400 mm volume.
        let cam = rig_camera();
        println!("12 mm target at 2 m: perspective bias |ellipse centre − centre image| (px)");
        println!("  tilt   on axis   200 mm off axis");
        let mut worst: f64 = 0.0;
        for tilt in [0.0, 15.0, 30.0, 45.0, 60.0] {
            let on = perspective_bias_px(&cam, &circle(0.0, 0.0, 2000.0, tilt, 6.0))
                .unwrap()
                .norm();
            let off = perspective_bias_px(&cam, &circle(200.0, 0.0, 2000.0, tilt, 6.0))
                .unwrap()
                .norm();
            println!("  {tilt:>4.0}°  {on:>8.5}  {off:>8.5}");
            worst = worst.max(on.max(off));
        }
        // First-order size: f (r/Z)² sin θ cos θ ≈ 2800 · 9e-6 · 0.43 = 0.011 px
        // at 60°; it is comparable to the 0.02 px localisation noise of the
        // gradient methods, so it matters at the seed's accuracy.
        assert!(worst > 0.005 && worst < 0.05, "worst bias {worst} px");
        // Correction with the exact geometry removes it to round-off.
        let c = circle(200.0, -50.0, 2000.0, 45.0, 6.0);
        let measured = ellipse_centre_pixel(&cam, &c).unwrap();
        let truth = cam.project(&c.centre_mm).unwrap();
        let corrected = correct_ellipse_centre(&cam, &measured, &c).unwrap();
        assert!((measured - truth).norm() > 0.005);
        assert!(
            (corrected - truth).norm() < 1e-9,
            "corrected off by {}",
            (corrected - truth).norm()
        );
    }

    #[test]
    fn bad_inputs_are_refused() {
        let cam = rig_camera();
        assert_eq!(
            ellipse_centre_normalized(&circle(0.0, 0.0, 2000.0, 0.0, 0.0)),
            Err(EllipseBiasError::BadRadius(0.0))
        );
        // Edge-on through the optical axis: the image is a line segment.
        assert_eq!(
            ellipse_centre_normalized(&circle(0.0, 0.0, 2000.0, 90.0, 6.0)),
            Err(EllipseBiasError::NotAnEllipse)
        );
        assert!(matches!(
            perspective_bias_px(&cam, &circle(0.0, 0.0, -5.0, 0.0, 6.0)),
            Err(EllipseBiasError::Camera(CameraError::BehindCamera { .. }))
        ));
    }
}
