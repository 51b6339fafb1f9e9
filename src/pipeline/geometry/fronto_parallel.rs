//! Re-localisation of a circular target in a fronto-parallel view of its
//! own plane: the image step of the iterative calibration refinement of
//! seed 001 §3.2 ("successive undistortion and unprojection of images from
//! the calibration artifact", its ref. \[55\]; the seed prints no reference
//! list, the procedure is that of Datta, Kim & Kanade, "Accurate camera
//! calibration using iterative refinement of control points", ICCV
//! Workshops 2009).
//!
//! # Why
//!
//! An ellipse fit in the raw image finds the centre of the target's image,
//! which is not the image of the target's centre: perspective moves it
//! (`ellipse_bias.rs`) and so does the lens distortion, which bends the
//! ellipse. In a view in which the target's plane is parallel to the image
//! and the distortion is removed, the target is a circle again, and a
//! circle's centre *is* the image of its centre.
//!
//! # Model
//!
//! The target is a circle of radius r with centre C and unit normal n in
//! the camera frame (from the current calibration), n turned to face the
//! camera (n · C < 0). Its plane gets the orthonormal basis (a, b): a is
//! the camera's x axis projected into the plane, b = a × n (≈ the camera's
//! y axis, so the view is not mirrored). Rectified pixel (column j, row i)
//! of an N x N view, N = 2H + 1, is the plane point
//!
//! P(i, j) = C + s (j − H) a + s (i − H) b,  s = C_z / f̄  (mm per pixel,
//! f̄ = (fx + fy)/2: the circle keeps about its image size),
//!
//! and its value is the raw image sampled at the distorted pixel
//! `project(P)` by cubic B-spline interpolation (the spline through the
//! samples, Unser et al. 1991). The interpolator matters: where the view
//! is a plain sub-pixel shift of the raw image (a target parallel to the
//! image), every view pixel has the same fractional phase, and a short
//! convolution kernel's phase error becomes a shift of the whole target:
//! Keys' cubic convolution moved a 1 px-blurred target by 0.01 px, the
//! size of the perspective bias being removed; the interpolating spline's
//! error is about ten times smaller. H = ⌈r / s + margin⌉ leaves room for the blurred edge and the
//! detector's ROI margin. The view is a 16-bit image (8-bit samples scaled
//! by 256) so that the interpolated values keep their sub-gray-level part.
//!
//! The targets module locates the circle (any [`Method`]); its centre
//! (x*, y*) is the plane point P* = C + s (x* − H) a + s (y* − H) b, and
//! `project(P*)` is the raw pixel of the target's centre. Because the view
//! was sampled through the same model, that pixel is where the centre
//! *appears in the raw image* whatever the model's error: an error δ of
//! the assumed plane's normal only tilts the view by δ, which leaves the
//! perspective bias of a circle tilted by δ: about f (r/Z)² δ, 4e-4 px
//! for the seed's 12 mm targets at 2 m and δ = 1° (errors of the focal
//! length, principal point, distortion and plane position cancel to
//! below 0.001 px in the tests).
//!
//! # Refusals
//!
//! A bad radius, a target behind the camera or seen within 10° of edge-on,
//! a view whose target disc (plus 4 px of blurred edge) needs pixels
//! outside the given image, and a view in which no whole target is found
//! near its centre are errors.

use nalgebra::{Point2, Point3, Unit, Vector3};
use thiserror::Error;

use super::camera::{CameraError, CameraModel};
use super::ellipse_bias::CircleInCamera;
use crate::pipeline::image::{BitDepth, GrayImage, ImageError};
use crate::pipeline::targets::{
    locate_targets_with, Method, Params, Target, TargetError, TargetWorkspace,
};

/// Targets seen more obliquely than this (deg) are refused.
pub const MAX_TILT_DEG: f64 = 80.0;

/// Errors of the re-localisation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RelocationError {
    /// The radius or the margin is not a positive number.
    #[error("invalid {name} {value}: must be a positive number")]
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The camera model cannot project the plane (behind the camera).
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The target is seen (nearly) edge-on.
    #[error("the target is seen {tilt_deg:.1}° from face-on (limit {MAX_TILT_DEG}°)")]
    TooOblique {
        /// Angle between the normal and the line of sight (deg).
        tilt_deg: f64,
    },
    /// The target's disc maps outside the given image.
    #[error("the image does not cover the target: its disc needs pixel ({x:.1}, {y:.1})")]
    OutsideImage {
        /// Frame column needed.
        x: f64,
        /// Frame row needed.
        y: f64,
    },
    /// The view could not be built.
    #[error("fronto-parallel view: {0}")]
    Image(String),
    /// The targets module refused its parameters.
    #[error(transparent)]
    Targets(#[from] TargetError),
    /// No whole target near the view's centre.
    #[error("no target found in the fronto-parallel view{}", if .0.is_empty() { String::new() } else { format!(": {}", .0.join("; ")) })]
    NotFound(Vec<String>),
}

impl From<ImageError> for RelocationError {
    fn from(e: ImageError) -> Self {
        RelocationError::Image(e.to_string())
    }
}

/// An image of the frame: the whole frame (origin (0, 0)) or a rectangular
/// cut-out whose top-left pixel is frame pixel `origin_px` (column, row).
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedImage {
    /// The samples.
    pub image: GrayImage,
    /// Frame column and row of the image's pixel (0, 0).
    pub origin_px: (u32, u32),
}

/// A fronto-parallel view of a target's plane.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontoParallelView {
    /// The rectified samples (16 bit).
    pub image: GrayImage,
    /// The plane point of pixel (H, H) (camera frame, mm): the assumed
    /// target centre.
    pub centre_mm: Point3<f64>,
    /// The plane's axes along the view's columns and rows (camera frame).
    pub axes: [Vector3<f64>; 2],
    /// Plane millimetres per view pixel.
    pub mm_per_px: f64,
    /// H: the view's centre pixel index.
    pub half_size: u32,
}

impl FrontoParallelView {
    /// The plane point (camera frame, mm) of a view pixel position.
    pub fn plane_point(&self, px: &Point2<f64>) -> Point3<f64> {
        let h = f64::from(self.half_size);
        self.centre_mm + self.mm_per_px * ((px.x - h) * self.axes[0] + (px.y - h) * self.axes[1])
    }
}

/// A target located again in its fronto-parallel view.
#[derive(Debug, Clone, PartialEq)]
pub struct RelocatedTarget {
    /// The located centre on the plane (camera frame, mm).
    pub centre_mm: Point3<f64>,
    /// Its raw (distorted) frame pixel: the image of the target's centre.
    pub pixel: Point2<f64>,
    /// The targets module's result in view pixels.
    pub located: Target,
}

/// The cubic B-spline interpolation coefficients of an image (Unser,
/// Aldroubi & Eden, "Fast B-spline transforms for continuous image
/// representation and interpolation", IEEE PAMI 13(3), 1991): per row, then
/// per column, a causal and an anticausal recursive filter with the pole
/// z = √3 − 2 and mirror boundaries, so that the spline through the
/// coefficients interpolates the samples exactly.
fn spline_coefficients(image: &GrayImage) -> Vec<f64> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let mut c: Vec<f64> = image.data().iter().map(|&v| f64::from(v)).collect();
    let mut line = Vec::new();
    for y in 0..h {
        line.clear();
        line.extend_from_slice(&c[y * w..(y + 1) * w]);
        prefilter_line(&mut line);
        c[y * w..(y + 1) * w].copy_from_slice(&line);
    }
    for x in 0..w {
        line.clear();
        line.extend((0..h).map(|y| c[y * w + x]));
        prefilter_line(&mut line);
        for (y, v) in line.iter().enumerate() {
            c[y * w + x] = *v;
        }
    }
    c
}

/// One line of the cubic B-spline prefilter, in place.
fn prefilter_line(s: &mut [f64]) {
    let n = s.len();
    if n < 2 {
        return;
    }
    let z = 3f64.sqrt() - 2.0;
    let gain = (1.0 - z) * (1.0 - 1.0 / z);
    for v in s.iter_mut() {
        *v *= gain;
    }
    // Causal initialisation for mirror boundaries, truncated where z^k is
    // below 1e-16 (|z| = 0.268: 28 terms).
    let horizon = n.min(28);
    let mut sum = s[0];
    let mut zk = z;
    for v in s.iter().take(horizon).skip(1) {
        sum += zk * v;
        zk *= z;
    }
    s[0] = sum;
    for k in 1..n {
        s[k] += z * s[k - 1];
    }
    s[n - 1] = (z / (z * z - 1.0)) * (s[n - 1] + z * s[n - 2]);
    for k in (0..n - 1).rev() {
        s[k] = z * (s[k + 1] - s[k]);
    }
}

/// Cubic B-spline weights of the four taps around `t` ∈ [0, 1).
fn spline_weights(t: f64) -> [f64; 4] {
    let u = 1.0 - t;
    [
        u * u * u / 6.0,
        (4.0 - 6.0 * t * t + 3.0 * t * t * t) / 6.0,
        (4.0 - 6.0 * u * u + 3.0 * u * u * u) / 6.0,
        t * t * t / 6.0,
    ]
}

/// The spline through `coefficients` (a w x h image's) at (x, y) (image
/// pixel coordinates) with clamped taps, and whether every tap was inside.
fn sample_spline(coefficients: &[f64], w: usize, h: usize, x: f64, y: f64) -> (f64, bool) {
    let (w, h) = (w as i64, h as i64);
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let (wx, wy) = (spline_weights(x - x0 as f64), spline_weights(y - y0 as f64));
    let inside = x0 >= 1 && y0 >= 1 && x0 + 2 < w && y0 + 2 < h;
    let mut value = 0.0;
    for (dy, wyk) in wy.iter().enumerate() {
        let row = (y0 - 1 + dy as i64).clamp(0, h - 1) as usize * w as usize;
        let mut acc = 0.0;
        for (dx, wxk) in wx.iter().enumerate() {
            let col = (x0 - 1 + dx as i64).clamp(0, w - 1) as usize;
            acc += wxk * coefficients[row + col];
        }
        value += wyk * acc;
    }
    (value, inside)
}

/// Builds the fronto-parallel view of `circle` (camera frame) from `placed`
/// through `model`, with `margin_px` view pixels around the disc.
pub fn fronto_parallel_view(
    placed: &PlacedImage,
    model: &CameraModel,
    circle: &CircleInCamera,
    margin_px: f64,
) -> Result<FrontoParallelView, RelocationError> {
    let r = circle.radius_mm;
    if !(r.is_finite() && r > 0.0) {
        return Err(RelocationError::BadParameter {
            name: "radius_mm",
            value: r,
        });
    }
    if !(margin_px.is_finite() && margin_px > 0.0 && margin_px < 1000.0) {
        return Err(RelocationError::BadParameter {
            name: "margin_px",
            value: margin_px,
        });
    }
    model.validate()?;
    let c = circle.centre_mm;
    if !(c.coords.iter().all(|v| v.is_finite()) && c.z > 0.0) {
        return Err(CameraError::BehindCamera { depth_mm: c.z }.into());
    }
    let mut n = circle.normal.into_inner();
    if n.dot(&c.coords) > 0.0 {
        n = -n;
    }
    let cos_tilt = -n.dot(&c.coords) / c.coords.norm();
    let tilt_deg = cos_tilt.clamp(-1.0, 1.0).acos().to_degrees();
    if tilt_deg > MAX_TILT_DEG {
        return Err(RelocationError::TooOblique { tilt_deg });
    }
    // A visible target is at most 80° from face-on, so the camera's x axis
    // has a component in the plane unless the plane is nearly vertical to
    // it; the y axis then serves.
    let in_plane = |v: Vector3<f64>| v - v.dot(&n) * n;
    let a = if in_plane(Vector3::x()).norm() > 0.2 {
        in_plane(Vector3::x()).normalize()
    } else {
        Unit::new_normalize(in_plane(Vector3::y())).cross(&n)
    };
    let b = a.cross(&n);
    let f = 0.5 * (model.intrinsics.fx + model.intrinsics.fy);
    let s = c.z / f;
    let radius_view = r / s;
    let half = (radius_view + margin_px).ceil();
    if half > 2000.0 {
        return Err(RelocationError::BadParameter {
            name: "radius_mm",
            value: r,
        });
    }
    let half_size = half as u32;
    let size = 2 * half_size + 1;
    let scale = match placed.image.depth() {
        BitDepth::Eight => 256.0,
        BitDepth::Sixteen => 1.0,
    };
    let (ox, oy) = (f64::from(placed.origin_px.0), f64::from(placed.origin_px.1));
    // The disc and its blurred edge must be inside the image.
    let needed = (radius_view + 4.0).powi(2);
    let coefficients = spline_coefficients(&placed.image);
    let (w, h) = (
        placed.image.width() as usize,
        placed.image.height() as usize,
    );
    let mut data = Vec::with_capacity(size as usize * size as usize);
    for i in 0..size {
        for j in 0..size {
            let (du, dv) = (f64::from(j) - half, f64::from(i) - half);
            let p = c + s * (du * a + dv * b);
            let raw = model.project(&p)?;
            let (value, inside) = sample_spline(&coefficients, w, h, raw.x - ox, raw.y - oy);
            if !inside && du * du + dv * dv <= needed {
                return Err(RelocationError::OutsideImage { x: raw.x, y: raw.y });
            }
            data.push((value * scale).round().clamp(0.0, 65535.0) as u16);
        }
    }
    Ok(FrontoParallelView {
        image: GrayImage::from_vec(size, size, BitDepth::Sixteen, data)?,
        centre_mm: c,
        axes: [a, b],
        mm_per_px: s,
        half_size,
    })
}

/// Locates `circle`'s target again in its fronto-parallel view (see the
/// module documentation) with `method`.
pub fn relocate_target(
    placed: &PlacedImage,
    model: &CameraModel,
    circle: &CircleInCamera,
    method: Method,
    params: &Params,
    margin_px: f64,
    workspace: &mut TargetWorkspace,
) -> Result<RelocatedTarget, RelocationError> {
    let view = fronto_parallel_view(placed, model, circle, margin_px)?;
    let report = locate_targets_with(&view.image, method, params, workspace)?;
    let h = f64::from(view.half_size);
    // The target is the whole blob nearest to the view's centre, within
    // half its radius (the prediction is good to a small fraction of it).
    let reach = 0.5 * circle.radius_mm / view.mm_per_px;
    let located = report
        .targets
        .into_iter()
        .filter(|t| t.partial.is_none())
        .map(|t| ((t.x - h).hypot(t.y - h), t))
        .filter(|(d, _)| *d <= reach)
        .min_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(_, t)| t)
        .ok_or(RelocationError::NotFound(report.warnings))?;
    let centre_mm = view.plane_point(&Point2::new(located.x, located.y));
    let pixel = model.project(&centre_mm)?;
    Ok(RelocatedTarget {
        centre_mm,
        pixel,
        located,
    })
}

#[cfg(test)]
mod tests;
