//! Exact images of elliptical retro-reflective targets: the ground truth of
//! the target-localisation tests and the workbench's demo frames.
//!
//! # Model
//!
//! Each target is an ellipse (centre, semi-axes a ≥ b, major-axis angle φ)
//! of radiance `amplitude · (1 − falloff · ρ²)` above a uniform `background`,
//! where ρ² = (u/a)² + (v/b)² in the ellipse's own axes: `falloff = 0` is a
//! flat disc, a small positive value the slightly darker rim of a real
//! retro-reflector. A pixel records the *integral* of the radiance over its
//! unit square (FORMATS.md: pixel (row i, col j) covers
//! [j−0.5, j+0.5] x [i−0.5, i+0.5]), then the optics blur it with a Gaussian
//! PSF, the sensor adds Gaussian noise, rounds and clips at saturation.
//!
//! # Exact area sampling
//!
//! Every pixel row is cut into `supersample` horizontal strips. On the
//! centre line y of a strip the ellipse is the interval X1 ≤ x − x0 ≤ X2,
//! the roots of α X² + 2β dy X + γ dy² = 1 (dy = y − y0,
//! α = cos²φ/a² + sin²φ/b², β = sinφ cosφ (1/a² − 1/b²),
//! γ = sin²φ/a² + cos²φ/b²). Along the strip ρ² is that same quadratic, so
//! the radiance integrates *exactly* in x: its primitive is
//! P(X) = X − falloff·(αX³/3 + β dy X² + γ dy² X), and each pixel column gets
//! P(min(X2, right)) − P(max(X1, left)). Only the y direction is sampled
//! (midpoint rule): the error per pixel is O(1/supersample²) except in the
//! two pixels where the boundary is horizontal (O(supersample^−1.5)). With
//! the default 32 strips the pixel integral is exact to ~1e-4 of the
//! amplitude — far below the noise of any test, and, unlike a grid of point
//! samples, free of the aliasing that biases centres by ~0.005 px.
//!
//! # Blur, noise, quantisation
//!
//! Each target is rendered into its own floating-point patch with a margin
//! of ⌈4σ⌉ + 2 pixels, blurred there with a separable Gaussian kernel
//! (sampled at the pixel centres, normalised to unit sum, radius ⌈4σ⌉; it
//! is symmetric, so it moves no centre), and added to the frame. The
//! background needs no blur. Noise N(0, σ²) comes from a seeded ChaCha8 RNG;
//! values are rounded and clipped to [0, 2^bits − 1].

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use thiserror::Error;

use crate::pipeline::image::{BitDepth, GrayImage, ImageError};

/// One target's true image ellipse (pixels, degrees): the same type the
/// pipeline reports, so truth and measurement compare field by field.
pub type EllipseSpec = crate::pipeline::targets::Ellipse;

/// Sensor and optics of the renderer.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderParams {
    /// Background level (gray levels).
    pub background: f64,
    /// Target radiance above the background at its centre (gray levels).
    pub amplitude: f64,
    /// Relative drop of the radiance at the rim, in [0, 1).
    pub falloff: f64,
    /// Gaussian PSF sigma (px); 0 = no blur.
    pub blur_sigma_px: f64,
    /// Additive Gaussian noise sigma (gray levels).
    pub noise_sigma: f64,
    /// Output bit depth.
    pub depth: BitDepth,
    /// Strips per pixel row of the area sampling (≥ 1).
    pub supersample: u32,
}

impl Default for RenderParams {
    fn default() -> Self {
        Self {
            background: 20.0,
            amplitude: 180.0,
            falloff: 0.0,
            blur_sigma_px: 1.0,
            noise_sigma: 0.0,
            depth: BitDepth::Eight,
            supersample: 32,
        }
    }
}

/// Errors of the renderer.
#[derive(Debug, Error)]
pub enum RenderError {
    /// A render parameter or target is out of its domain.
    #[error("invalid render parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The image could not be created.
    #[error(transparent)]
    Image(#[from] ImageError),
}

fn check(name: &'static str, ok: bool, reason: &str) -> Result<(), RenderError> {
    if ok {
        Ok(())
    } else {
        Err(RenderError::InvalidParameter {
            name,
            reason: reason.to_string(),
        })
    }
}

/// Renders the targets into a `width` x `height` image (see the module
/// essay); `seed` seeds the noise.
pub fn render_targets(
    width: u32,
    height: u32,
    targets: &[EllipseSpec],
    params: &RenderParams,
    seed: u64,
) -> Result<GrayImage, RenderError> {
    let finite = |v: f64| v.is_finite();
    check("background", finite(params.background), "must be finite")?;
    check("amplitude", finite(params.amplitude), "must be finite")?;
    check(
        "falloff",
        (0.0..1.0).contains(&params.falloff),
        "must be in [0, 1)",
    )?;
    check(
        "blur_sigma_px",
        finite(params.blur_sigma_px) && (0.0..=20.0).contains(&params.blur_sigma_px),
        "must be in [0, 20]",
    )?;
    check(
        "noise_sigma",
        finite(params.noise_sigma) && params.noise_sigma >= 0.0,
        "must be finite and >= 0",
    )?;
    check(
        "supersample",
        (1..=1024).contains(&params.supersample),
        "must be 1..=1024",
    )?;
    for t in targets {
        let ok = [t.x, t.y, t.semi_major, t.semi_minor, t.angle_deg]
            .iter()
            .all(|v| v.is_finite())
            && t.semi_minor > 0.0
            && t.semi_major >= t.semi_minor
            && t.semi_major < 1e5;
        check(
            "target",
            ok,
            "needs finite values and semi_major >= semi_minor > 0",
        )?;
    }
    let mut frame = GrayImage::filled(width, height, params.depth, 0)?;
    let mut acc = vec![params.background as f32; width as usize * height as usize];
    let mut patch = Vec::new();
    let mut tmp = Vec::new();
    let kernel = gaussian_kernel(params.blur_sigma_px);
    let radius = (kernel.len() / 2) as i64;
    for t in targets {
        let margin = radius + 2;
        let extent = t.semi_major.ceil() as i64 + margin;
        let (cx, cy) = (t.x.round() as i64, t.y.round() as i64);
        // The patch is clipped to the image plus the blur margin: pixels
        // farther out cannot reach the image through the kernel, and a huge
        // or far-away target costs no more than the image.
        let px0 = (cx - extent).max(-margin);
        let py0 = (cy - extent).max(-margin);
        let px1 = (cx + extent).min(width as i64 - 1 + margin);
        let py1 = (cy + extent).min(height as i64 - 1 + margin);
        if px1 < px0 || py1 < py0 {
            continue;
        }
        let (nw, nh) = ((px1 - px0 + 1) as usize, (py1 - py0 + 1) as usize);
        patch.clear();
        patch.resize(nw * nh, 0.0f64);
        rasterise(t, params, px0, py0, nw, nh, &mut patch);
        blur_separable(&mut patch, &mut tmp, nw, nh, &kernel);
        for py in 0..nh {
            let y = py0 + py as i64;
            if y < 0 || y >= height as i64 {
                continue;
            }
            for px in 0..nw {
                let x = px0 + px as i64;
                if x < 0 || x >= width as i64 {
                    continue;
                }
                acc[y as usize * width as usize + x as usize] += patch[py * nw + px] as f32;
            }
        }
    }
    let max = params.depth.max_value() as f32;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0f32, params.noise_sigma as f32).map_err(|e| {
        RenderError::InvalidParameter {
            name: "noise_sigma",
            reason: e.to_string(),
        }
    })?;
    for (out, &v) in frame.data_mut().iter_mut().zip(acc.iter()) {
        let noisy = if params.noise_sigma > 0.0 {
            v + noise.sample(&mut rng)
        } else {
            v
        };
        *out = noisy.round().clamp(0.0, max) as u16;
    }
    Ok(frame)
}

/// Integrates the target radiance over each pixel of the nw x nh patch
/// whose top-left pixel centre is (px0, py0).
fn rasterise(
    t: &EllipseSpec,
    params: &RenderParams,
    px0: i64,
    py0: i64,
    nw: usize,
    nh: usize,
    out: &mut [f64],
) {
    let (s, c) = t.angle_deg.to_radians().sin_cos();
    let (ia2, ib2) = (
        1.0 / (t.semi_major * t.semi_major),
        1.0 / (t.semi_minor * t.semi_minor),
    );
    let alpha = c * c * ia2 + s * s * ib2;
    let beta = s * c * (ia2 - ib2);
    let gamma = s * s * ia2 + c * c * ib2;
    let k = params.falloff;
    // Vertical extent of the ellipse: the rows holding its top and bottom
    // tangents get 32x more strips (the midpoint rule's sqrt singularity).
    let half_height =
        (t.semi_major * t.semi_major * s * s + t.semi_minor * t.semi_minor * c * c).sqrt();
    let (top, bottom) = (t.y - half_height, t.y + half_height);
    for row in 0..nh {
        let yc = (py0 + row as i64) as f64;
        let near_end = (yc - top).abs() < 1.0 || (yc - bottom).abs() < 1.0;
        let strips = params.supersample as usize * if near_end { 32 } else { 1 };
        let h = 1.0 / strips as f64;
        let weight = params.amplitude * h;
        for strip in 0..strips {
            let dy = yc - 0.5 + (strip as f64 + 0.5) * h - t.y;
            let disc = beta * beta * dy * dy - alpha * (gamma * dy * dy - 1.0);
            if disc <= 0.0 {
                continue;
            }
            let root = disc.sqrt();
            let (x1, x2) = ((-beta * dy - root) / alpha, (-beta * dy + root) / alpha);
            let prim = |x: f64| {
                x - k * (alpha * x * x * x / 3.0 + beta * dy * x * x + gamma * dy * dy * x)
            };
            let first = ((t.x + x1 - px0 as f64) + 0.5).floor().max(0.0) as usize;
            let last = ((t.x + x2 - px0 as f64) + 0.5)
                .floor()
                .min(nw as f64 - 1.0)
                .max(0.0) as usize;
            for col in first..=last {
                let left = (px0 + col as i64) as f64 - 0.5 - t.x;
                let lo = left.max(x1);
                let hi = (left + 1.0).min(x2);
                if hi > lo {
                    out[row * nw + col] += weight * (prim(hi) - prim(lo));
                }
            }
        }
    }
}

/// A normalised Gaussian kernel of radius ⌈4σ⌉ (length 1 for σ = 0).
fn gaussian_kernel(sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let r = (4.0 * sigma).ceil() as i64;
    let mut k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f64 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    k
}

/// Separable convolution of an nw x nh patch with zero outside (the patch
/// margin holds the whole kernel support inside the image, so nothing that
/// reaches the image is lost).
fn blur_separable(patch: &mut [f64], tmp: &mut Vec<f64>, nw: usize, nh: usize, kernel: &[f64]) {
    if kernel.len() == 1 {
        return;
    }
    let r = (kernel.len() / 2) as i64;
    tmp.clear();
    tmp.resize(nw * nh, 0.0);
    for y in 0..nh {
        for x in 0..nw {
            let mut acc = 0.0;
            for (i, &w) in kernel.iter().enumerate() {
                let xs = x as i64 + i as i64 - r;
                if xs >= 0 && xs < nw as i64 {
                    acc += w * patch[y * nw + xs as usize];
                }
            }
            tmp[y * nw + x] = acc;
        }
    }
    for y in 0..nh {
        for x in 0..nw {
            let mut acc = 0.0;
            for (i, &w) in kernel.iter().enumerate() {
                let ys = y as i64 + i as i64 - r;
                if ys >= 0 && ys < nh as i64 {
                    acc += w * tmp[ys as usize * nw + x];
                }
            }
            patch[y * nw + x] = acc;
        }
    }
}

/// The workbench's demo frame: 2048x1536, 8 bit, 30 targets with semi-axes
/// 6–18 px, axis ratios 0.8–1 (eccentricity ≤ 0.6), blur σ 1 px, noise σ 2,
/// a slight rim falloff; targets on a jittered 6x5 grid so none overlap.
/// Returns the image and the true ellipses, in row-major grid order.
pub fn demo_target_frame(seed: u64) -> Result<(GrayImage, Vec<EllipseSpec>), RenderError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let unit = Uniform::new(0.0f64, 1.0).map_err(|e| RenderError::InvalidParameter {
        name: "seed",
        reason: e.to_string(),
    })?;
    let (width, height) = (2048u32, 1536u32);
    let (cols, rows) = (6, 5);
    let (cell_w, cell_h) = (width as f64 / cols as f64, height as f64 / rows as f64);
    let mut targets = Vec::with_capacity(cols * rows);
    for r in 0..rows {
        for c in 0..cols {
            let semi_major = 6.0 + 12.0 * unit.sample(&mut rng);
            let ratio = 0.8 + 0.2 * unit.sample(&mut rng);
            targets.push(EllipseSpec {
                x: (c as f64 + 0.5) * cell_w + (unit.sample(&mut rng) - 0.5) * 0.5 * cell_w,
                y: (r as f64 + 0.5) * cell_h + (unit.sample(&mut rng) - 0.5) * 0.5 * cell_h,
                semi_major,
                semi_minor: semi_major * ratio,
                angle_deg: 180.0 * unit.sample(&mut rng) - 90.0,
            });
        }
    }
    let params = RenderParams {
        background: 18.0,
        amplitude: 190.0,
        falloff: 0.05,
        blur_sigma_px: 1.0,
        noise_sigma: 2.0,
        depth: BitDepth::Eight,
        supersample: 16,
    };
    let image = render_targets(width, height, &targets, &params, seed ^ 0x5eed)?;
    Ok((image, targets))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn sum_above_background(img: &GrayImage, bg: f64) -> f64 {
        img.data().iter().map(|&v| v as f64 - bg).sum()
    }

    #[test]
    fn flux_is_the_exact_ellipse_area() {
        // Noise-free 16-bit render: total flux = amplitude · π a b up to the
        // rounding of each pixel (±0.5 gray, ~n·0.29 rms); amplitude 60000
        // makes that relative error < 1e-4.
        let params = RenderParams {
            background: 100.0,
            amplitude: 60000.0,
            depth: BitDepth::Sixteen,
            blur_sigma_px: 0.8,
            ..RenderParams::default()
        };
        let t = EllipseSpec {
            x: 30.3,
            y: 25.8,
            semi_major: 9.0,
            semi_minor: 5.5,
            angle_deg: 33.0,
        };
        let img = render_targets(64, 52, &[t], &params, 0).unwrap();
        let flux = sum_above_background(&img, 100.0);
        let expected = 60000.0 * std::f64::consts::PI * 9.0 * 5.5;
        assert_relative_eq!(flux, expected, max_relative = 1e-4);
        // (The pixel-centre first moment of an area-sampled image is *not*
        // the centre exactly — edge pixels' coverage is not centred on the
        // pixel, a ~1e-3 px digitisation effect that the estimators face
        // too — so the centre is checked through symmetry below.)
    }

    #[test]
    fn pixel_coverage_matches_brute_force_and_symmetry() {
        let params = RenderParams {
            background: 0.0,
            amplitude: 60000.0,
            depth: BitDepth::Sixteen,
            blur_sigma_px: 0.0,
            ..RenderParams::default()
        };
        let t = EllipseSpec {
            x: 12.3,
            y: 11.6,
            semi_major: 7.0,
            semi_minor: 4.0,
            angle_deg: 28.0,
        };
        let img = render_targets(25, 25, &[t], &params, 0).unwrap();
        // Brute-force coverage of a few edge pixels on a 600x600 grid of
        // point samples: error < 2/600 of a pixel.
        let (s, c) = 28f64.to_radians().sin_cos();
        for (px, py) in [(18u32, 14u32), (12, 7), (6, 8), (15, 15)] {
            let n = 600;
            let mut inside = 0u32;
            for i in 0..n {
                for j in 0..n {
                    let x = px as f64 - 0.5 + (j as f64 + 0.5) / n as f64 - t.x;
                    let y = py as f64 - 0.5 + (i as f64 + 0.5) / n as f64 - t.y;
                    let (u, v) = (x * c + y * s, -x * s + y * c);
                    if (u / 7.0).powi(2) + (v / 4.0).powi(2) <= 1.0 {
                        inside += 1;
                    }
                }
            }
            let brute = inside as f64 / (n * n) as f64;
            let rendered = img.get(px, py).unwrap() as f64 / 60000.0;
            assert!(
                (brute - rendered).abs() < 2.0 / n as f64,
                "pixel ({px},{py}): {brute} vs {rendered}"
            );
        }
        // A circle centred on a pixel centre renders point-symmetrically.
        let circle = EllipseSpec {
            x: 12.0,
            y: 12.0,
            semi_major: 6.3,
            semi_minor: 6.3,
            angle_deg: 0.0,
        };
        let img = render_targets(
            25,
            25,
            &[circle],
            &RenderParams {
                blur_sigma_px: 1.2,
                ..params
            },
            0,
        )
        .unwrap();
        for y in 0..25 {
            for x in 0..25 {
                // Rows integrate x exactly and y by strips, so the mirror
                // images agree to the last gray level of 60000, not bitwise.
                let v = img.get(x, y).unwrap() as i32;
                assert!((v - img.get(24 - x, 24 - y).unwrap() as i32).abs() <= 1);
                assert!((v - img.get(y, x).unwrap() as i32).abs() <= 1);
            }
        }
    }

    #[test]
    fn falloff_reduces_flux_by_the_analytic_amount() {
        // ∫(1 − kρ²) over the ellipse = πab(1 − k/2).
        let params = RenderParams {
            background: 0.0,
            amplitude: 60000.0,
            falloff: 0.2,
            depth: BitDepth::Sixteen,
            blur_sigma_px: 0.0,
            ..RenderParams::default()
        };
        let t = EllipseSpec {
            x: 20.0,
            y: 20.0,
            semi_major: 8.0,
            semi_minor: 8.0,
            angle_deg: 0.0,
        };
        let img = render_targets(41, 41, &[t], &params, 0).unwrap();
        let flux = sum_above_background(&img, 0.0);
        assert_relative_eq!(
            flux,
            60000.0 * std::f64::consts::PI * 64.0 * 0.9,
            max_relative = 1e-4
        );
    }

    #[test]
    fn saturation_noise_and_seed() {
        let params = RenderParams {
            amplitude: 400.0,
            noise_sigma: 3.0,
            ..RenderParams::default()
        };
        let t = EllipseSpec {
            x: 16.0,
            y: 16.0,
            semi_major: 6.0,
            semi_minor: 6.0,
            angle_deg: 0.0,
        };
        let a = render_targets(32, 32, &[t], &params, 5).unwrap();
        let b = render_targets(32, 32, &[t], &params, 5).unwrap();
        let c = render_targets(32, 32, &[t], &params, 6).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.get(16, 16), Some(255));
        // Background noise: sample std of the corner 8x8 block near 3.
        let corner: Vec<f64> = (0..8)
            .flat_map(|y| (0..8).map(move |x| (x, y)))
            .map(|(x, y)| a.get(x, y).unwrap() as f64)
            .collect();
        let m = corner.iter().sum::<f64>() / 64.0;
        let sd = (corner.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 63.0).sqrt();
        assert!((m - 20.0).abs() < 1.5 && sd > 2.0 && sd < 4.2, "{m} {sd}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        let t = EllipseSpec {
            x: 5.0,
            y: 5.0,
            semi_major: 2.0,
            semi_minor: 3.0,
            angle_deg: 0.0,
        };
        assert!(matches!(
            render_targets(10, 10, &[t], &RenderParams::default(), 0),
            Err(RenderError::InvalidParameter { name: "target", .. })
        ));
        let bad = RenderParams {
            falloff: 1.5,
            ..RenderParams::default()
        };
        assert!(matches!(
            render_targets(10, 10, &[], &bad, 0),
            Err(RenderError::InvalidParameter {
                name: "falloff",
                ..
            })
        ));
        let bad = RenderParams {
            noise_sigma: f64::NAN,
            ..RenderParams::default()
        };
        assert!(matches!(
            render_targets(10, 10, &[], &bad, 0),
            Err(RenderError::InvalidParameter {
                name: "noise_sigma",
                ..
            })
        ));
        assert!(matches!(
            render_targets(0, 10, &[], &RenderParams::default(), 0),
            Err(RenderError::Image(ImageError::Empty { .. }))
        ));
        // A huge, far-away target costs no more than the image (the patch
        // is clipped) and leaves it at the background.
        let far = EllipseSpec {
            x: 3e4,
            y: -2e4,
            semi_major: 5e4,
            semi_minor: 100.0,
            angle_deg: 10.0,
        };
        let img = render_targets(16, 12, &[far], &RenderParams::default(), 0).unwrap();
        assert!(img.data().iter().all(|&v| v == 20));
    }

    #[test]
    fn demo_frame_has_thirty_targets_inside() {
        let (img, truth) = demo_target_frame(1).unwrap();
        assert_eq!((img.width(), img.height()), (2048, 1536));
        assert_eq!(truth.len(), 30);
        for t in &truth {
            assert!(t.x > 30.0 && t.x < 2018.0 && t.y > 30.0 && t.y < 1506.0);
            assert!((6.0..=18.0).contains(&t.semi_major));
        }
    }
}
