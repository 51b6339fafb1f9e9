//! Synthetic laser-stripe images with exact ground truth.
//!
//! # Model
//!
//! A crossed-line laser draws two thin light sheets on a screen; the camera
//! sees each as a straight stripe whose cross-section is Gaussian
//! (seed 000, "Image Processing and Centerline Extraction via IGCF
//! Algorithm": "the intensity profile of a laser stripe cross-section
//! approximates a Gaussian distribution"). A stripe is the line through a
//! point `p0` with unit direction `t` and unit normal `n`; at signed normal
//! distance `d = n · (p - p0)` its irradiance is
//!
//! ```text
//! I(d) = peak · exp(-d² / 2σ²)
//! ```
//!
//! The sensor integrates the irradiance over each square pixel, so the
//! rendered value is the pixel *average* of `I`. Across a unit pixel, `n · p`
//! is the sum of two independent uniform variables of widths `a = |n_x|` and
//! `b = |n_y|`, so the average is the Gaussian convolved with two boxes,
//! which has the closed form (Φ the normal CDF, φ its density,
//! `J(u) = u Φ(u) + φ(u)` the antiderivative of Φ):
//!
//! ```text
//! Ī(d) = peak σ² √(2π) / (a b) · [ J((d+a/2+b/2)/σ) − J((d+a/2−b/2)/σ)
//!                                  − J((d−a/2+b/2)/σ) + J((d−a/2−b/2)/σ) ]
//! ```
//!
//! and for `b → 0` the single-box limit `peak σ √(2π) / a · [Φ((d+a/2)/σ) −
//! Φ((d−a/2)/σ)]`. Both are even in `d`, so the centreline of every stripe
//! is *exactly* the line `n · (p − p0) = 0` whatever the pixel phase: the
//! truth is the scene description itself, with no rendering bias.
//!
//! The image is then
//!
//! ```text
//! v(p) = round(clip(bg + g_x x + g_y y + s(p) · Σ Ī_k(p) + ε, 0, max))
//! ```
//!
//! with a linear background gradient, a multiplicative speckle gain `s(p)`
//! (unit mean, relative rms `speckle_contrast` at its grid nodes, bilinearly
//! interpolated between nodes `speckle_grain_px` apart: laser speckle on a
//! rough screen is a multiplicative, spatially correlated pattern), additive
//! Gaussian noise `ε ~ N(0, noise_gray²)`, and clipping at the sensor's
//! maximum (255 or 65535). Peaks above the maximum produce saturated cores
//! several pixels wide, the case the seed's IGCF saturation rule addresses.
//! Where the two stripes overlap their irradiances add (two incoherent
//! fans).
//!
//! # Conventions
//!
//! Pixel coordinates as FORMATS.md: x = column, y = row, centre of the
//! top-left pixel at (0, 0). The horizontal stripe's direction is
//! `(cos h, sin h)` with `h = h_angle_deg` measured from +x towards +y; the
//! vertical stripe's direction is `(−sin v, cos v)` with `v = v_angle_deg`
//! measured from +y, positive in the same (+x towards +y) sense, so that a
//! rigid rotation of a perpendicular cross by θ gives `h = v = θ`. The two
//! lines need not be perpendicular (the laser-cross rig's fans are not
//! exactly, and the camera's homography shears them).
//!
//! All intensities (`peak_gray`, `background_gray`, `noise_gray`, gradients)
//! are in gray levels of the chosen bit depth.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use thiserror::Error;

use crate::pipeline::image::{BitDepth, GrayImage};

/// Errors of the stripe renderer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StripeRenderError {
    /// A parameter is NaN, infinite or outside its physical range.
    #[error("invalid scene parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        reason: &'static str,
    },
    /// The image size is zero or too large.
    #[error("invalid image size {width}x{height}")]
    InvalidSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
}

/// One laser stripe: a straight line with a Gaussian cross-section.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LaserStripe {
    /// A point of the centreline, x (px).
    pub point_x_px: f64,
    /// A point of the centreline, y (px).
    pub point_y_px: f64,
    /// Direction of the centreline from +x towards +y (deg).
    pub direction_deg: f64,
    /// Gaussian standard deviation of the cross-section, perpendicular to the line (px).
    pub sigma_px: f64,
    /// Peak irradiance before clipping (gray levels; may exceed the sensor maximum).
    pub peak_gray: f64,
}

/// What the camera adds to the stripes: background, speckle, noise, sensor.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorLook {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Sample depth; saturation is its maximum value.
    pub depth: BitDepth,
    /// Background level at pixel (0, 0) (gray levels).
    pub background_gray: f64,
    /// Background gradient along x (gray levels per px).
    pub gradient_x_gray_per_px: f64,
    /// Background gradient along y (gray levels per px).
    pub gradient_y_gray_per_px: f64,
    /// Relative rms of the multiplicative speckle gain (0 = none).
    pub speckle_contrast: f64,
    /// Speckle grain spacing (px).
    pub speckle_grain_px: f64,
    /// Standard deviation of the additive Gaussian noise (gray levels).
    pub noise_gray: f64,
    /// Seed of the noise and speckle generator.
    pub seed: u64,
}

/// A laser cross described in image pixels: the input of [`render_cross`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CrossScene {
    /// Intersection of the two centrelines, x (px).
    pub center_x_px: f64,
    /// Intersection of the two centrelines, y (px).
    pub center_y_px: f64,
    /// Direction of the horizontal stripe from +x towards +y (deg).
    pub h_angle_deg: f64,
    /// Direction of the vertical stripe from +y, positive from +x towards +y (deg).
    pub v_angle_deg: f64,
    /// Cross-section sigma of the horizontal stripe (px).
    pub h_sigma_px: f64,
    /// Cross-section sigma of the vertical stripe (px).
    pub v_sigma_px: f64,
    /// Peak of the horizontal stripe before clipping (gray levels).
    pub h_peak_gray: f64,
    /// Peak of the vertical stripe before clipping (gray levels).
    pub v_peak_gray: f64,
    /// Background, speckle, noise and sensor.
    pub sensor: SensorLook,
}

/// The exact geometry of a rendered cross.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CrossTruth {
    /// Centre x (px).
    pub center_x_px: f64,
    /// Centre y (px).
    pub center_y_px: f64,
    /// Horizontal line direction from +x (deg).
    pub h_angle_deg: f64,
    /// Vertical line direction from +y (deg).
    pub v_angle_deg: f64,
    /// Mean of the two (the FORMATS.md `angle_deg`).
    pub tilt_deg: f64,
    /// `v_angle_deg − h_angle_deg`: 0 for perpendicular lines.
    pub perpendicularity_deg: f64,
}

impl CrossScene {
    /// A typical saturated 8-bit 1280x960 cross: centre near the image
    /// centre, σ = 3 px, peak 400 (clipped at 255), background 20 with a
    /// gentle gradient, noise σ = 3, no speckle.
    pub fn typical(seed: u64) -> Self {
        Self {
            center_x_px: 640.3,
            center_y_px: 479.6,
            h_angle_deg: 0.8,
            v_angle_deg: 0.8,
            h_sigma_px: 3.0,
            v_sigma_px: 3.0,
            h_peak_gray: 400.0,
            v_peak_gray: 400.0,
            sensor: SensorLook {
                width: 1280,
                height: 960,
                depth: BitDepth::Eight,
                background_gray: 20.0,
                gradient_x_gray_per_px: 0.01,
                gradient_y_gray_per_px: -0.005,
                speckle_contrast: 0.0,
                speckle_grain_px: 4.0,
                noise_gray: 3.0,
                seed,
            },
        }
    }

    /// The two stripes of the cross.
    pub fn stripes(&self) -> [LaserStripe; 2] {
        [
            LaserStripe {
                point_x_px: self.center_x_px,
                point_y_px: self.center_y_px,
                direction_deg: self.h_angle_deg,
                sigma_px: self.h_sigma_px,
                peak_gray: self.h_peak_gray,
            },
            LaserStripe {
                point_x_px: self.center_x_px,
                point_y_px: self.center_y_px,
                direction_deg: 90.0 + self.v_angle_deg,
                sigma_px: self.v_sigma_px,
                peak_gray: self.v_peak_gray,
            },
        ]
    }

    /// The exact geometry (the scene itself: the renderer has no bias).
    pub fn truth(&self) -> CrossTruth {
        CrossTruth {
            center_x_px: self.center_x_px,
            center_y_px: self.center_y_px,
            h_angle_deg: self.h_angle_deg,
            v_angle_deg: self.v_angle_deg,
            tilt_deg: 0.5 * (self.h_angle_deg + self.v_angle_deg),
            perpendicularity_deg: self.v_angle_deg - self.h_angle_deg,
        }
    }
}

/// Renders the laser cross (see the module docs for the model).
pub fn render_cross(scene: &CrossScene) -> Result<GrayImage, StripeRenderError> {
    render_stripes(&scene.stripes(), &scene.sensor)
}

/// Renders any number of stripes (parallel ones, a single one, none) on the
/// same sensor model; [`render_cross`] is the two-stripe case.
pub fn render_stripes(
    stripes: &[LaserStripe],
    sensor: &SensorLook,
) -> Result<GrayImage, StripeRenderError> {
    validate(stripes, sensor)?;
    let geo: Vec<StripeGeometry> = stripes.iter().map(StripeGeometry::new).collect();
    render_profiles(&geo, sensor, |g, x, y| g.pixel_average(x, y))
}

/// The sensor model over any stripe light: `light(stripe, x, y)` is one
/// stripe's pixel average at the pixel centre (x, y).
pub(super) fn render_profiles<G>(
    geo: &[G],
    sensor: &SensorLook,
    light_of: impl Fn(&G, f64, f64) -> f64,
) -> Result<GrayImage, StripeRenderError> {
    let (w, h) = (sensor.width as usize, sensor.height as usize);
    let max = sensor.depth.max_value() as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(sensor.seed);
    let speckle = SpeckleField::new(sensor, &mut rng);
    let noise = Normal::new(0.0, sensor.noise_gray.max(0.0)).map_err(|_| {
        StripeRenderError::InvalidParameter {
            name: "noise_gray",
            value: sensor.noise_gray,
            reason: "must be finite and >= 0",
        }
    })?;
    let mut data = vec![0u16; w * h];
    for (y, row) in data.chunks_exact_mut(w).enumerate() {
        let yf = y as f64;
        for (x, out) in row.iter_mut().enumerate() {
            let xf = x as f64;
            let light: f64 = geo.iter().map(|g| light_of(g, xf, yf)).sum();
            let gain = if light > 0.0 {
                speckle.gain(xf, yf)
            } else {
                1.0
            };
            let bg = sensor.background_gray
                + sensor.gradient_x_gray_per_px * xf
                + sensor.gradient_y_gray_per_px * yf;
            let eps = if sensor.noise_gray > 0.0 {
                noise.sample(&mut rng)
            } else {
                0.0
            };
            *out = (bg + gain * light + eps).round().clamp(0.0, max) as u16;
        }
    }
    GrayImage::from_vec(sensor.width, sensor.height, sensor.depth, data).map_err(|_| {
        StripeRenderError::InvalidSize {
            width: sensor.width,
            height: sensor.height,
        }
    })
}

pub(super) fn validate(
    stripes: &[LaserStripe],
    sensor: &SensorLook,
) -> Result<(), StripeRenderError> {
    if sensor.width == 0
        || sensor.height == 0
        || sensor.width as u64 * sensor.height as u64 > crate::pipeline::image::MAX_PIXELS
    {
        return Err(StripeRenderError::InvalidSize {
            width: sensor.width,
            height: sensor.height,
        });
    }
    let check = |name: &'static str, value: f64, ok: bool, reason: &'static str| {
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(StripeRenderError::InvalidParameter {
                name,
                value,
                reason,
            })
        }
    };
    check(
        "background_gray",
        sensor.background_gray,
        true,
        "must be finite",
    )?;
    check(
        "gradient_x_gray_per_px",
        sensor.gradient_x_gray_per_px,
        true,
        "must be finite",
    )?;
    check(
        "gradient_y_gray_per_px",
        sensor.gradient_y_gray_per_px,
        true,
        "must be finite",
    )?;
    let c = sensor.speckle_contrast;
    check(
        "speckle_contrast",
        c,
        (0.0..=1.0).contains(&c),
        "must be in [0, 1]",
    )?;
    let g = sensor.speckle_grain_px;
    check("speckle_grain_px", g, g >= 1.0, "must be >= 1 px")?;
    check(
        "noise_gray",
        sensor.noise_gray,
        sensor.noise_gray >= 0.0,
        "must be >= 0",
    )?;
    for s in stripes {
        check("point_x_px", s.point_x_px, true, "must be finite")?;
        check("point_y_px", s.point_y_px, true, "must be finite")?;
        check("direction_deg", s.direction_deg, true, "must be finite")?;
        check(
            "sigma_px",
            s.sigma_px,
            (0.3..=100.0).contains(&s.sigma_px),
            "must be in [0.3, 100] px",
        )?;
        check("peak_gray", s.peak_gray, s.peak_gray >= 0.0, "must be >= 0")?;
    }
    Ok(())
}

/// A stripe prepared for per-pixel evaluation.
pub(super) struct StripeGeometry {
    nx: f64,
    ny: f64,
    offset: f64,
    sigma: f64,
    peak: f64,
    a: f64,
    b: f64,
    /// Beyond this normal distance the stripe contributes nothing visible.
    pub(super) reach: f64,
}

impl StripeGeometry {
    pub(super) fn new(s: &LaserStripe) -> Self {
        let phi = s.direction_deg.to_radians();
        let (nx, ny) = (-phi.sin(), phi.cos());
        let (a, b) = if nx.abs() >= ny.abs() {
            (nx.abs(), ny.abs())
        } else {
            (ny.abs(), nx.abs())
        };
        Self {
            nx,
            ny,
            offset: nx * s.point_x_px + ny * s.point_y_px,
            sigma: s.sigma_px,
            peak: s.peak_gray,
            a,
            b,
            // exp(-d²/2σ²) < 1e-9 beyond 6.5σ; plus the pixel's half-diagonal.
            reach: 6.5 * s.sigma_px + 1.0,
        }
    }

    /// The pixel average of the stripe's irradiance at pixel centre (x, y).
    fn pixel_average(&self, x: f64, y: f64) -> f64 {
        let d = self.nx * x + self.ny * y - self.offset;
        if d.abs() > self.reach || self.peak == 0.0 {
            return 0.0;
        }
        box_profile(d, self.a, self.b, self.sigma, self.peak)
    }
}

/// The pixel average at normal distance `d` of a Gaussian stripe (σ,
/// peak) whose normal has the components `a ≥ b ≥ 0` (see the module doc).
pub(super) fn box_profile(d: f64, a: f64, b: f64, s: f64, peak: f64) -> f64 {
    {
        let root_two_pi = (2.0 * std::f64::consts::PI).sqrt();
        if b < 0.05 {
            // Single-box limit; the neglected box of width b < 0.05 changes
            // the profile's variance by b²/12 < 2e-4 px², symmetrically.
            return peak * s * root_two_pi / a
                * (normal_cdf((d + 0.5 * a) / s) - normal_cdf((d - 0.5 * a) / s));
        }
        let (p, m) = (0.5 * (a + b), 0.5 * (a - b));
        let sum = j_fn((d + p) / s) - j_fn((d + m) / s) - j_fn((d - m) / s) + j_fn((d - p) / s);
        peak * s * s * root_two_pi / (a * b) * sum
    }
}

/// `J(u) = u Φ(u) + φ(u)`, the antiderivative of the normal CDF. Computed
/// for `u < 0` through `J(u) = J(−u) + u` so that the stripe profile is
/// exactly even in `d` even with an approximate Φ.
fn j_fn(u: f64) -> f64 {
    let phi = (-0.5 * u * u).exp() / (2.0 * std::f64::consts::PI).sqrt();
    if u >= 0.0 {
        u * normal_cdf(u) + phi
    } else {
        let v = -u;
        v * normal_cdf(v) + phi + u
    }
}

/// The standard normal CDF, odd-symmetric about 0.5 by construction.
fn normal_cdf(u: f64) -> f64 {
    let half_erfc = 0.5 * erfc(u.abs() / std::f64::consts::SQRT_2);
    if u >= 0.0 {
        1.0 - half_erfc
    } else {
        half_erfc
    }
}

/// Complementary error function for `x >= 0`, Chebyshev fit with fractional
/// error below 1.2e-7 (Press et al., Numerical Recipes, §6.2 `erfcc`).
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.5 * x);
    let poly = -x * x - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    t * poly.exp()
}

/// A multiplicative speckle gain on a coarse grid, bilinearly interpolated.
struct SpeckleField {
    contrast: f64,
    grain: f64,
    cols: usize,
    nodes: Vec<f64>,
}

impl SpeckleField {
    fn new(sensor: &SensorLook, rng: &mut ChaCha8Rng) -> Self {
        let grain = sensor.speckle_grain_px.max(1.0);
        let cols = (sensor.width as f64 / grain).ceil() as usize + 2;
        let rows = (sensor.height as f64 / grain).ceil() as usize + 2;
        let nodes = if sensor.speckle_contrast > 0.0 {
            (0..cols * rows)
                .map(|_| {
                    // A unit-variance symmetric variable: the sum of three
                    // uniforms, rescaled (cheap and bounded, so the gain
                    // 1 + c·z stays positive for c <= 0.5).
                    let z: f64 = (0..3).map(|_| rng.random::<f64>() - 0.5).sum();
                    z * 2.0
                })
                .collect()
        } else {
            Vec::new()
        };
        Self {
            contrast: sensor.speckle_contrast,
            grain,
            cols,
            nodes,
        }
    }

    fn gain(&self, x: f64, y: f64) -> f64 {
        if self.nodes.is_empty() {
            return 1.0;
        }
        let (gx, gy) = (x / self.grain, y / self.grain);
        let (ix, iy) = (gx.floor() as usize, gy.floor() as usize);
        let (fx, fy) = (gx - ix as f64, gy - iy as f64);
        let at = |i: usize, j: usize| self.nodes.get(j * self.cols + i).copied().unwrap_or(0.0);
        let z = (1.0 - fy) * ((1.0 - fx) * at(ix, iy) + fx * at(ix + 1, iy))
            + fy * ((1.0 - fx) * at(ix, iy + 1) + fx * at(ix + 1, iy + 1));
        (1.0 + self.contrast * z).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet(mut scene: CrossScene) -> CrossScene {
        scene.sensor.noise_gray = 0.0;
        scene.sensor.gradient_x_gray_per_px = 0.0;
        scene.sensor.gradient_y_gray_per_px = 0.0;
        scene
    }

    #[test]
    fn erfc_matches_reference_values() {
        // Reference values of erfc (Abramowitz & Stegun table 7.1); the
        // approximation's fractional error is below 1.2e-7.
        for (x, r) in [
            (0.0, 1.0),
            (0.5, 0.479_500_122),
            (1.0, 0.157_299_207),
            (2.0, 0.004_677_735),
        ] {
            assert!(
                (erfc(x) - r).abs() < 2e-7 * r.max(1e-3),
                "erfc({x}) = {}",
                erfc(x)
            );
        }
    }

    #[test]
    fn profile_integral_equals_peak_times_sigma_root_two_pi() {
        // The pixel average integrates to the same total light as the
        // continuous Gaussian, ∫ peak·exp(-d²/2σ²) dd = peak σ √(2π), for
        // every tilt (sum over one column of a near-horizontal stripe,
        // times cos(tilt) to turn column length into normal distance).
        for tilt_deg in [0.0, 1.0, 7.0, 30.0] {
            let g = StripeGeometry::new(&LaserStripe {
                point_x_px: 0.0,
                point_y_px: 50.3,
                direction_deg: tilt_deg,
                sigma_px: 2.0,
                peak_gray: 100.0,
            });
            let sum: f64 = (0..100).map(|y| g.pixel_average(0.0, y as f64)).sum();
            let expect = 100.0 * 2.0 * (2.0 * std::f64::consts::PI).sqrt();
            let got = sum * tilt_deg.to_radians().cos();
            assert!(
                (got - expect).abs() < 1e-4 * expect,
                "tilt {tilt_deg}: {got} vs {expect}"
            );
        }
    }

    #[test]
    fn profile_is_even_about_the_line() {
        let g = StripeGeometry::new(&LaserStripe {
            point_x_px: 0.0,
            point_y_px: 0.0,
            direction_deg: 3.0,
            sigma_px: 1.5,
            peak_gray: 300.0,
        });
        for d in [0.1, 0.7, 1.9, 4.2] {
            // Points at normal distance ±d from the line.
            let (px, py) = (-d * g.nx, -d * g.ny);
            let plus = g.pixel_average(-px, -py);
            let minus = g.pixel_average(px, py);
            // Exact in real arithmetic; the float rounding of the J differences
            // (≈ 1e-15 each, divided by the box area a·b ≈ 0.05) stays below 1e-9.
            assert!((plus - minus).abs() < 1e-9, "d = {d}: {plus} vs {minus}");
        }
    }

    #[test]
    fn saturated_core_is_several_pixels_wide() {
        let scene = quiet(CrossScene::typical(1));
        let img = render_cross(&scene).unwrap();
        // Column 200 crosses the horizontal stripe near y = 479.6 + tan(0.8°)(200-640.3).
        // 400·exp(-d²/18) >= 255 for |d| <= 2.85 px: 5 or 6 saturated pixels.
        let sat = (0..img.height())
            .filter(|&y| img.get(200, y) == Some(255))
            .count();
        assert!((5..=6).contains(&sat), "{sat} saturated pixels");
        // Far from both stripes: the background (no gradient in `quiet`).
        assert_eq!(img.get(200, 200), Some(20));
        let mut with_gradient = CrossScene::typical(1);
        with_gradient.sensor.noise_gray = 0.0;
        let with_gradient = render_cross(&with_gradient).unwrap();
        // 20 + 0.01·200 − 0.005·200 = 21.
        assert_eq!(with_gradient.get(200, 200), Some(21));
    }

    #[test]
    fn sixteen_bit_and_speckle_and_seed() {
        let mut scene = CrossScene::typical(7);
        scene.sensor.depth = BitDepth::Sixteen;
        scene.h_peak_gray = 100_000.0;
        scene.v_peak_gray = 100_000.0;
        scene.sensor.speckle_contrast = 0.2;
        scene.sensor.width = 200;
        scene.sensor.height = 150;
        scene.center_x_px = 100.0;
        scene.center_y_px = 75.0;
        let a = render_cross(&scene).unwrap();
        assert_eq!(a.depth(), BitDepth::Sixteen);
        assert_eq!(a.data().iter().copied().max(), Some(65535));
        assert_eq!(a, render_cross(&scene).unwrap(), "same seed, same image");
        scene.sensor.seed = 8;
        assert_ne!(a, render_cross(&scene).unwrap());
    }

    #[test]
    fn bad_scene_is_an_error() {
        let mut scene = CrossScene::typical(1);
        scene.h_sigma_px = f64::NAN;
        assert!(matches!(
            render_cross(&scene),
            Err(StripeRenderError::InvalidParameter {
                name: "sigma_px",
                ..
            })
        ));
        let mut scene = CrossScene::typical(1);
        scene.sensor.width = 0;
        assert!(matches!(
            render_cross(&scene),
            Err(StripeRenderError::InvalidSize { .. })
        ));
        let mut scene = CrossScene::typical(1);
        scene.sensor.noise_gray = -1.0;
        assert!(matches!(
            render_cross(&scene),
            Err(StripeRenderError::InvalidParameter {
                name: "noise_gray",
                ..
            })
        ));
    }

    #[test]
    fn truth_is_the_scene() {
        let mut scene = CrossScene::typical(1);
        scene.h_angle_deg = 1.0;
        scene.v_angle_deg = 1.5;
        let t = scene.truth();
        assert_eq!((t.tilt_deg, t.perpendicularity_deg), (1.25, 0.5));
    }
}
