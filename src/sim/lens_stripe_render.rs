//! A laser stripe as a lens images it: the exact image of a straight line
//! through the Brown–Conrady distortion, a curve.
//!
//! # Model
//!
//! A straight line on a flat screen is straight in the ideal (pinhole)
//! image: `q(t) = q₀ + t u` (px, u a unit direction), the homography's
//! image of the screen line. The lens moves every ideal pixel to
//!
//! ```text
//! C(t) = c + f · D((q(t) − c) / f)
//! ```
//!
//! with `D` the distortion of `pipeline::lasercross::image_from_screen`
//! (c the distortion centre, f its normalising length), so the stripe's
//! centreline is the curve `C`. The stripe is drawn with the Gaussian
//! cross-section of [`super::stripe_render`] about that curve: a pixel at
//! `p` gets the box-integrated profile of its signed distance from `C`,
//! measured along the curve's normal at the foot point `t*` (the nearest
//! point of the curve, `T(t*) · (p − C(t*)) = 0`, `T = C' = J_D u`), with
//! the box widths of the local normal. The foot point is found by
//! Gauss–Newton from the projection onto the tangent at `q₀`,
//! `t ← t + T · (p − C) / |T|²`, which converges in two or three steps on a
//! curve whose radius (≥ 10⁵ px for |k1| ≤ 0.01) is far larger than the
//! stripe. Over the ±6.5σ of a stripe the curvature changes the profile's
//! symmetry by d²/2R < 10⁻³ px: the centreline of every rendered section
//! is the curve.
//!
//! Pixels farther from the tangent at `q₀` than the stripe's reach plus the
//! curve's largest departure from that tangent inside the image are
//! skipped without the foot-point search.

use super::stripe_render::{
    box_profile, render_profiles, validate, CrossScene, LaserStripe, StripeGeometry,
    StripeRenderError,
};
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::image_from_screen::{ImageFromScreen, LensDistortion};
use nalgebra::Vector2;

/// The lens of a camera: distortion centre, normalising length and the
/// Brown–Conrady coefficients (as `ImageFromScreen` holds them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderLens {
    /// Distortion centre c (px).
    pub center_px: [f64; 2],
    /// Normalising length f (px).
    pub scale_px: f64,
    /// The coefficients.
    pub distortion: LensDistortion,
}

impl RenderLens {
    /// The lens of a screen's camera.
    pub fn of(camera: &ImageFromScreen) -> Self {
        Self {
            center_px: camera.distortion_center_px,
            scale_px: camera.distortion_scale_px,
            distortion: camera.distortion,
        }
    }

    /// Whether the lens bends lines at all.
    pub fn is_identity(&self) -> bool {
        self.distortion == LensDistortion::default()
    }

    /// The distorted pixel of an ideal pixel and ∂distorted/∂ideal.
    pub fn distort_px(&self, ideal: Vector2<f64>) -> (Vector2<f64>, nalgebra::Matrix2<f64>) {
        let c = Vector2::from(self.center_px);
        let (nd, jd) = self.distortion.distort((ideal - c) / self.scale_px);
        (c + nd * self.scale_px, jd)
    }

    pub(super) fn validate(&self) -> Result<(), StripeRenderError> {
        let d = self.distortion;
        let numbers = [
            self.center_px[0],
            self.center_px[1],
            self.scale_px,
            d.k1,
            d.k2,
            d.p1,
            d.p2,
            d.k3,
        ];
        if let Some(&value) = numbers.iter().find(|v| !v.is_finite()) {
            return Err(StripeRenderError::InvalidParameter {
                name: "lens",
                value,
                reason: "must be finite",
            });
        }
        if self.scale_px <= 0.0 {
            return Err(StripeRenderError::InvalidParameter {
                name: "lens scale_px",
                value: self.scale_px,
                reason: "must be positive",
            });
        }
        Ok(())
    }
}

/// One stripe along the lens image of its ideal line (see the module doc).
pub(super) struct CurvedStripe {
    lens: RenderLens,
    q0: Vector2<f64>,
    u: Vector2<f64>,
    c0: Vector2<f64>,
    t0: Vector2<f64>,
    n0: Vector2<f64>,
    sigma: f64,
    peak: f64,
    reach: f64,
    /// Largest distance of the curve from its tangent at q₀ inside the
    /// image (px).
    bow: f64,
}

impl CurvedStripe {
    /// The curve of `stripe` (its point and direction in ideal pixels)
    /// through `lens`, on an image of `size` px; `reach` as the straight
    /// stripe's.
    pub(super) fn new(
        stripe: &LaserStripe,
        lens: &RenderLens,
        size: (f64, f64),
        reach: f64,
    ) -> Result<Self, StripeRenderError> {
        let phi = stripe.direction_deg.to_radians();
        let u = Vector2::new(phi.cos(), phi.sin());
        let q0 = Vector2::new(stripe.point_x_px, stripe.point_y_px);
        let (c0, j0) = lens.distort_px(q0);
        let t0 = j0 * u;
        if !(t0.norm() > 0.0 && c0.iter().chain(t0.iter()).all(|v| v.is_finite())) {
            return Err(StripeRenderError::InvalidParameter {
                name: "lens",
                value: t0.norm(),
                reason: "folds the stripe's line at its point",
            });
        }
        let n0 = Vector2::new(-t0.y, t0.x) / t0.norm();
        // The departure from the tangent, sampled every 4 px of the ideal
        // line over a range that covers the image from any point on it.
        let (w, h) = size;
        let span = 2.0 * (w + h);
        let mut bow = 0.0f64;
        let steps = (span / 4.0).ceil() as i64;
        for k in -steps..=steps {
            let (c, _) = lens.distort_px(q0 + u * (4.0 * k as f64));
            let inside =
                c.x >= -reach - 1.0 && c.y >= -reach - 1.0 && c.x <= w + reach && c.y <= h + reach;
            if inside {
                bow = bow.max(n0.dot(&(c - c0)).abs());
            }
        }
        Ok(Self {
            lens: *lens,
            q0,
            u,
            c0,
            t0,
            n0,
            sigma: stripe.sigma_px,
            peak: stripe.peak_gray,
            reach,
            bow: bow + 1.0,
        })
    }

    /// The signed distance of `p` from the curve along the local normal,
    /// and that normal (unit).
    fn distance(&self, p: Vector2<f64>) -> Option<(f64, Vector2<f64>)> {
        let mut t = self.t0.dot(&(p - self.c0)) / self.t0.norm_squared();
        for _ in 0..8 {
            let (c, j) = self.lens.distort_px(self.q0 + self.u * t);
            let tangent = j * self.u;
            let dt = tangent.dot(&(p - c)) / tangent.norm_squared();
            t += dt;
            if dt.abs() < 1e-10 {
                break;
            }
        }
        let (c, j) = self.lens.distort_px(self.q0 + self.u * t);
        let tangent = j * self.u;
        let norm = tangent.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        let n = Vector2::new(-tangent.y, tangent.x) / norm;
        Some((n.dot(&(p - c)), n))
    }

    /// The pixel average of the stripe at pixel centre (x, y).
    pub(super) fn pixel_average(&self, x: f64, y: f64) -> f64 {
        let p = Vector2::new(x, y);
        if self.peak == 0.0 || self.n0.dot(&(p - self.c0)).abs() > self.reach + self.bow {
            return 0.0;
        }
        let Some((d, n)) = self.distance(p) else {
            return 0.0;
        };
        if d.abs() > self.reach {
            return 0.0;
        }
        let (a, b) = if n.x.abs() >= n.y.abs() {
            (n.x.abs(), n.y.abs())
        } else {
            (n.y.abs(), n.x.abs())
        };
        box_profile(d, a, b, self.sigma, self.peak)
    }
}

/// Renders the laser cross as a lens images it: `scene`'s centre and
/// angles describe the two straight lines in the *ideal* (distortion-free)
/// image, and each stripe is drawn along the exact image of its line
/// through `lens`, a curve .
pub fn render_cross_through_lens(
    scene: &CrossScene,
    lens: &RenderLens,
) -> Result<GrayImage, StripeRenderError> {
    let stripes = scene.stripes();
    validate(&stripes, &scene.sensor)?;
    lens.validate()?;
    let (w, h) = (scene.sensor.width as f64, scene.sensor.height as f64);
    let curves: Vec<CurvedStripe> = stripes
        .iter()
        .map(|s| {
            let straight = StripeGeometry::new(s);
            CurvedStripe::new(s, lens, (w, h), straight.reach)
        })
        .collect::<Result<_, _>>()?;
    render_profiles(&curves, &scene.sensor, |c, x, y| c.pixel_average(x, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lens(k1: f64) -> RenderLens {
        RenderLens {
            center_px: [600.0, 500.0],
            scale_px: 1200.0,
            distortion: LensDistortion {
                k1,
                k2: 0.0,
                p1: 1e-4,
                p2: -5e-5,
                k3: 0.0,
            },
        }
    }

    fn stripe(deg: f64) -> LaserStripe {
        LaserStripe {
            point_x_px: 700.0,
            point_y_px: 200.0,
            direction_deg: deg,
            sigma_px: 2.5,
            peak_gray: 200.0,
        }
    }

    #[test]
    fn the_curve_is_the_image_of_the_line_and_the_profile_peaks_on_it() {
        let l = lens(0.01);
        let s = stripe(3.0);
        let curve = CurvedStripe::new(&s, &l, (1200.0, 1000.0), 6.5 * 2.5 + 1.0).unwrap();
        // The bow of the curve over the image is visible (a straight
        // renderer would be px off) ...
        assert!(curve.bow > 1.5, "bow {}", curve.bow);
        // ... and each distorted image of a point of the ideal line is at
        // distance 0 from the curve, where the profile is the peak of the
        // box-integrated Gaussian, symmetric across the curve.
        for t in [-600.0, -250.0, 0.0, 180.0, 450.0] {
            let u = Vector2::new(3f64.to_radians().cos(), 3f64.to_radians().sin());
            let (c, _) = l.distort_px(Vector2::new(700.0, 200.0) + u * t);
            let (d, n) = curve.distance(c).unwrap();
            assert!(d.abs() < 1e-9, "t {t}: d {d}");
            for off in [0.7, 2.3] {
                let (dp, _) = curve.distance(c + n * off).unwrap();
                let (dm, _) = curve.distance(c - n * off).unwrap();
                assert!(
                    (dp - off).abs() < 1e-6 && (dm + off).abs() < 1e-6,
                    "{dp} {dm}"
                );
            }
        }
    }

    #[test]
    fn without_distortion_the_curve_is_the_straight_stripe() {
        let l = RenderLens {
            distortion: LensDistortion::default(),
            ..lens(0.0)
        };
        let s = stripe(-2.0);
        let reach = 6.5 * 2.5 + 1.0;
        let curve = CurvedStripe::new(&s, &l, (1200.0, 1000.0), reach).unwrap();
        let straight = super::super::stripe_render::render_stripes(
            &[s],
            &super::super::stripe_render::SensorLook {
                width: 60,
                height: 60,
                depth: crate::pipeline::image::BitDepth::Sixteen,
                background_gray: 0.0,
                gradient_x_gray_per_px: 0.0,
                gradient_y_gray_per_px: 0.0,
                speckle_contrast: 0.0,
                speckle_grain_px: 4.0,
                noise_gray: 0.0,
                seed: 1,
            },
        );
        assert!(straight.is_ok());
        for (x, y) in [(700.0, 200.0), (690.0, 203.0), (720.0, 197.5)] {
            let phi = (-2f64).to_radians();
            let d = -phi.sin() * (x - 700.0) + phi.cos() * (y - 200.0);
            let (dc, _) = curve.distance(Vector2::new(x, y)).unwrap();
            assert!((dc - d).abs() < 1e-9, "{dc} vs {d}");
        }
    }

    #[test]
    fn a_bad_lens_is_refused() {
        let mut l = lens(0.0);
        l.scale_px = 0.0;
        assert!(l.validate().is_err());
        l.scale_px = f64::NAN;
        assert!(l.validate().is_err());
    }
}
