//! The laser cross where the lines are straight: the stripe centres mapped
//! through the camera's inverse lens model before the line fit.
//!
//! # Why
//!
//! A straight laser line on a flat screen is a straight line in the
//! *ideal* (distortion-free, pinhole) image, but lens distortion bends its
//! image into a curve. [`super::find_cross`] fits straight lines to the
//! distorted section centres; the best straight line through a curve is
//! neither its tangent at the cross nor through the cross: on an oblique
//! camera with k1 ≈ −0.007 the centre was 0.42 px and the angle 278″ off
//! (issue 15), and passing only the centre and the tangent through the lens
//! model cannot repair that.
//!
//! # Method
//!
//! Every section centre `x_i` that entered a line fit (the fused centre
//! for IGCF-fused) is mapped to the ideal image, `x'_i = U(x_i)`, with the
//! Jacobian `J_i = ∂U/∂x` ([`Undistortion`]). There the centres of one
//! stripe lie on a straight line up to noise, and the same bisquare
//! orthogonal fit ([`super::bisquare_line`]) gives it; the cross and its
//! tilt are the intersection and mean angle of the two ideal lines
//! ([`super::cross_geometry`]), exact for any lens the model describes.
//!
//! # Covariance through the map
//!
//! A section centre is measured along its section axis `a` (a column, `a
//! = (0, 1)`, for the horizontal stripe, a row, `a = (1, 0)`, for the
//! vertical one) with an error `ε_i`; in the ideal image it becomes
//! `J_i a ε_i`, of which the line fit sees the normal part `n'·J_i a ε_i`.
//! Relative to the distorted fit, where it was `n·a ε_i`, the point's
//! 1-sigma is scaled by
//!
//! ```text
//! s_i = |n' · J_i a| / |n · a|
//! ```
//!
//! (`n'` the ideal line's normal, taken from the distorted fit's direction
//! mapped through the Jacobian at its centroid: `s_i` varies by a few
//! percent over an image and is insensitive to `n'`). The fit weights the
//! points by `1/s_i²` and reports the line's uncertainty in ideal pixels
//! ([`super::bisquare_line::fit_line_bisquare_scaled`]).

use nalgebra::{Matrix2, Point2, Vector2};

use super::bisquare_line::{fit_line_bisquare_scaled, LineFit};
use super::cross_geometry::{cross_from_lines, CrossGeometry};
use super::{CrossResult, LineResult, StripeError};
use crate::pipeline::geometry::camera::CameraModel;

/// A camera's inverse lens model: image pixel → ideal pixel.
pub trait Undistortion {
    /// The ideal (distortion-free) pixel of an image pixel and the Jacobian
    /// ∂ideal/∂image; `None` where the inverse does not converge.
    fn ideal_from_image(&self, image_px: Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)>;
}

/// A FORMATS.md camera (pinhole K, OpenCV distortion): the ideal pixel is
/// K applied to the undistorted normalised point, and ∂ideal/∂px =
/// K J_d⁻¹ K⁻¹ (J_d the distortion's Jacobian there).
impl Undistortion for CameraModel {
    fn ideal_from_image(&self, image_px: Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let n = self
            .undistort_to_normalized(&Point2::new(image_px.x, image_px.y))
            .ok()?;
        let i = &self.intrinsics;
        let (_, jd) = self.distort_normalized(n);
        let k = Matrix2::new(i.fx, 0.0, 0.0, i.fy);
        let k_inv = Matrix2::new(1.0 / i.fx, 0.0, 0.0, 1.0 / i.fy);
        let jac = k * jd.try_inverse()? * k_inv;
        Some((Vector2::new(i.fx * n.x + i.cx, i.fy * n.y + i.cy), jac))
    }
}

/// Checks that `lens` can be undistorted over a `width` x `height` image:
/// at every node of a 33 x 33 grid spanning it to the corners. Returns the
/// first pixel where the inverse fails.
pub fn check_undistortion_over_image(
    lens: &dyn Undistortion,
    width: u32,
    height: u32,
) -> Result<(), (f64, f64)> {
    const NODES: u32 = 33;
    for j in 0..NODES {
        for i in 0..NODES {
            let x = -0.5 + width as f64 * i as f64 / (NODES - 1) as f64;
            let y = -0.5 + height as f64 * j as f64 / (NODES - 1) as f64;
            if lens.ideal_from_image(Vector2::new(x, y)).is_none() {
                return Err((x, y));
            }
        }
    }
    Ok(())
}

/// One centreline fitted in the ideal image.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct UndistortedLine {
    /// Direction angle (deg): from +x for the horizontal line, from +y for the vertical.
    pub angle_deg: f64,
    /// 1-sigma of `angle_deg` (deg).
    pub sigma_angle_deg: f64,
    /// Centres with non-zero weight.
    pub points_used: usize,
    /// Centres rejected by the bisquare weights.
    pub outliers: usize,
    /// The fit in ideal pixels (residuals and weights kept).
    pub fit: LineFit,
}

/// The cross in the ideal image.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct UndistortedCross {
    /// Centre, angles and 1-sigmas in ideal pixels.
    pub geometry: CrossGeometry,
    /// The horizontal line.
    pub h_line: UndistortedLine,
    /// The vertical line.
    pub v_line: UndistortedLine,
}

/// Refits both lines of a found cross in the ideal image of `lens` (see
/// the module doc); `c` is the bisquare constant of the first fit.
pub fn undistort_cross(
    result: &CrossResult,
    lens: &dyn Undistortion,
    c: f64,
) -> Result<UndistortedCross, StripeError> {
    let h_line = undistort_line(&result.h_line, lens, c, true)?;
    let v_line = undistort_line(&result.v_line, lens, c, false)?;
    let geometry = cross_from_lines(&h_line.fit, &v_line.fit).ok_or(StripeError::NotACross {
        reason: "the undistorted centrelines are parallel".into(),
    })?;
    Ok(UndistortedCross {
        geometry,
        h_line,
        v_line,
    })
}

fn undistort_line(
    line: &LineResult,
    lens: &dyn Undistortion,
    c: f64,
    horizontal: bool,
) -> Result<UndistortedLine, StripeError> {
    let name = if horizontal { "horizontal" } else { "vertical" };
    let refuse = |x: f64, y: f64| StripeError::Undistortion {
        line: name,
        x_px: x,
        y_px: y,
    };
    let mut ideal = Vec::with_capacity(line.points.len());
    let mut jacobians = Vec::with_capacity(line.points.len());
    for p in &line.points {
        let (x, y) = p.fit_xy_px;
        let (q, j) = lens
            .ideal_from_image(Vector2::new(x, y))
            .filter(|(q, j)| q.iter().chain(j.iter()).all(|v| v.is_finite()))
            .ok_or(refuse(x, y))?;
        ideal.push((q.x, q.y));
        jacobians.push(j);
    }
    let axis = if horizontal {
        Vector2::new(0.0, 1.0)
    } else {
        Vector2::new(1.0, 0.0)
    };
    let (cx, cy) = (line.fit.point_x_px, line.fit.point_y_px);
    let (_, j_mid) = lens
        .ideal_from_image(Vector2::new(cx, cy))
        .ok_or(refuse(cx, cy))?;
    let d = j_mid * Vector2::new(line.fit.dir_x, line.fit.dir_y);
    let n_ideal = Vector2::new(-d.y, d.x).normalize();
    let n_raw = Vector2::new(-line.fit.dir_y, line.fit.dir_x);
    let raw = n_raw.dot(&axis).abs();
    let scales: Vec<f64> = jacobians
        .iter()
        .map(|j| n_ideal.dot(&(j * axis)).abs() / raw)
        .collect();
    if !n_ideal.iter().all(|v| v.is_finite()) || !scales.iter().all(|s| *s > 0.0) {
        return Err(refuse(cx, cy));
    }
    let start: Vec<f64> = line.points.iter().map(|p| p.weight).collect();
    let fit = fit_line_bisquare_scaled(&ideal, Some(&scales), c, Some(&start))
        .map_err(|source| StripeError::LineFit { line: name, source })?;
    let fit = if horizontal {
        fit.oriented(1.0, 0.0)
    } else {
        fit.oriented(0.0, 1.0)
    };
    let angle_deg = if horizontal {
        fit.dir_y.atan2(fit.dir_x).to_degrees()
    } else {
        (-fit.dir_x).atan2(fit.dir_y).to_degrees()
    };
    let points_used = fit.inliers;
    Ok(UndistortedLine {
        angle_deg,
        sigma_angle_deg: fit.sigma_angle_rad.to_degrees(),
        points_used,
        outliers: line.points.len() - points_used,
        fit,
    })
}
