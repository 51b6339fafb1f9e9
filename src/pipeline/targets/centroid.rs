//! The gray-weighted centroid (seed 001 §2.4, eq. 13) with the local
//! background subtracted.
//!
//! # Model
//!
//! x_c = Σ w_ij x_j / Σ w_ij, y_c likewise, with w_ij = I_ij − b and b the
//! median of the ROI's border ring (from detection), over the pixels of a
//! *window*: the blob's moment ellipse grown by a margin (below), clipped
//! to the ROI. Eq. (13) as printed uses the raw intensity; without the
//! subtraction the background's constant weight pulls the estimate towards
//! the ROI's centre by (b·N_roi/W)·(roi centre − target centre), which for a
//! 20-gray background is tenths of a pixel — the reason the seed's
//! "centroiding" must be read as background-corrected. The weights are not
//! clipped at zero: clipping turns zero-mean background noise into a
//! positive weight and biases the centre towards the ROI centre again.
//!
//! # Why a window
//!
//! Every background pixel adds its noise to Σw·x with the lever arm
//! x − x_c, and any error of b (a background gradient, a neighbour's
//! halo) with the same lever: var(x_c) grows with Σ(x − x_c)² over the
//! pixels used. The ROI's rectangle, at least 2(a + margin) wide, has
//! about 3.5x the Σ(x − x_c)² of an ellipse (a + 3 px) for a 12 px target;
//! on an independent set of dim targets (contrast 50, σ_n 8) the whole-ROI
//! centroid was at 0.124 px, OpenCV's moments of the contour's interior
//! at 0.073. The window is centred on the detection's centre, which is off
//! by the detection's error (tenths of a pixel on dim targets); with the
//! full margin (≥ 3 PSF sigmas) the edge signal it cuts is < 0.2 % of the
//! edge and the cut's asymmetry negligible: re-centring the window on a
//! first centroid changed no RMS of the accuracy tables at their fourth
//! digit.
//!
//! Semi-axes come from the weighted second moments, 2√λ (exact for a flat
//! ellipse without blur; the PSF adds σ² to each λ, saturation and rim
//! falloff change the profile, so they are indicative only, as FORMATS.md
//! says).
//!
//! # How wide a margin
//!
//! The margin trades two errors. Too narrow, and the window cuts the
//! blurred edge's tail, unevenly when its centre is off: a 3 px margin
//! (2 PSF sigmas at blur 1.5) left a noise-free RMS of 0.0014 px where
//! 5 px leaves 0.0009. Too wide, and background noise enters with a long
//! lever: σ(x_c) ∝ √Σ(x − x_c)² ∝ (a + m)² — at a contrast C of 6–12 noise
//! sigmas, 3 px instead of 5 took the dim numpy set from 0.093 to 0.071 px
//! (contrast 50, σ_n 8) and from 0.050 to 0.038 (contrast 100, σ_n 8).
//! So the margin follows the target's peak-to-noise ratio
//! s = (peak − b)/σ_n ([`window_margin_px`]; the brightest sample of a
//! noisy target lies 2–3 σ_n above its level, so s is the contrast-to-noise
//! ratio plus about 2.5): the full margin from s = 25 up (the truncation is
//! then the larger error), the narrow one at s ≤ 15, linear between. The
//! seed's comparison (contrast 180 at noise ≤ 8, s ≥ 25) uses the full
//! margin throughout.
//!
//! # Uncertainty
//!
//! With independent pixel noise σ_n (the ring's MAD·1.4826),
//! var(x_c) = σ_n² Σ (x_j − x_c)² / W², var(y_c) likewise: the exact
//! first-order propagation through the ratio, reported as
//! sqrt((var x + var y)/2).

use nalgebra::Matrix2;

use super::conic::{moment_axes, Ellipse};
use super::detection::Roi;
use super::lanes::wide_fn;
use super::ownership::Ownership;
use super::{EllipseFit, FitError};
use crate::pipeline::image::{BitDepth, GrayImage};

/// The window margin (px) for a target whose peak is `snr` =
/// (peak − background)/σ_n noise sigmas above its background: `narrow_px`
/// at 15 or less, `full_px` at 25 or more (and for an undefined ratio: no
/// noise measured means a clean image), linear between (module essay).
pub fn window_margin_px(snr: f64, narrow_px: f64, full_px: f64) -> f64 {
    if !snr.is_finite() {
        return full_px;
    }
    let t = ((snr - 15.0) / 10.0).clamp(0.0, 1.0);
    narrow_px + t * (full_px - narrow_px)
}

/// The background-subtracted gray-weighted centroid over the pixels of
/// `roi` inside `window` (see the module essay) that `owner` assigns to the
/// target.
pub fn gray_centroid(
    image: &GrayImage,
    roi: Roi,
    window: &Ellipse,
    background: f64,
    noise_sigma: f64,
    owner: &Ownership,
) -> Result<EllipseFit, FitError> {
    let axes_ok = |v: f64| v.is_finite() && v > 0.0;
    if !(axes_ok(window.semi_major)
        && axes_ok(window.semi_minor)
        && window.x.is_finite()
        && window.y.is_finite()
        && window.angle_deg.is_finite())
    {
        return Err(FitError::Degenerate("centroid window is not an ellipse"));
    }
    let m = window_moments(image, roi, window, background, owner);
    let Moments {
        w,
        sx,
        sy,
        sxx,
        sxy,
        syy,
        n,
        px,
        px2,
        py,
        py2,
    } = m;
    if w.is_nan() || w <= 0.0 || !w.is_finite() {
        return Err(FitError::Degenerate("no signal above the background"));
    }
    let (xl, yl) = (sx / w, sy / w);
    let cxx = sxx / w - xl * xl;
    let cyy = syy / w - yl * yl;
    let cxy = sxy / w - xl * yl;
    let (xc, yc) = (xl + roi.x0 as f64, yl + roi.y0 as f64);
    let (semi_major, semi_minor, angle_deg) = moment_axes(cxx.max(0.0), cxy, cyy.max(0.0));
    // Σ(x_j − x_c)² = Σx² − 2x_cΣx + n x_c² over the pixels used.
    let var_x = noise_sigma * noise_sigma * (px2 - 2.0 * xl * px + n * xl * xl) / (w * w);
    let var_y = noise_sigma * noise_sigma * (py2 - 2.0 * yl * py + n * yl * yl) / (w * w);
    let cov = Matrix2::new(var_x, 0.0, 0.0, var_y);
    Ok(EllipseFit {
        ellipse: Ellipse {
            x: xc,
            y: yc,
            semi_major,
            semi_minor,
            angle_deg,
        },
        centre_cov_px2: (noise_sigma.is_finite() && noise_sigma >= 0.0).then_some(cov),
        points_used: n as usize,
    })
}

/// Background-subtracted moments in ROI-local coordinates, and the plain
/// coordinate sums of the pixels used (for Σ(x − c)²).
struct Moments {
    w: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
    /// Pixels used, Σx, Σx², Σy, Σy² over them.
    n: f64,
    px: f64,
    px2: f64,
    py: f64,
    py2: f64,
}

/// Σv, Σv·c, Σv·c² over one row span whose first sample is at local
/// column `c0`, in u32: exact for 8-bit samples of a ROI at most 256 wide
/// (Σv·c² ≤ 255·Σc² < 255·256³/3 < 2³²), and twice as many lanes per
/// vector.
#[inline(always)]
fn row_sums_u32(row: &[u16], c0: u32) -> (u64, u64, u64) {
    let (mut r0, mut r1, mut r2) = (0u32, 0u32, 0u32);
    for (j, &v) in row.iter().enumerate() {
        let (v, c) = (v as u32, c0 + j as u32);
        r0 += v;
        r1 += v * c;
        r2 += v * c * c;
    }
    (r0 as u64, r1 as u64, r2 as u64)
}

/// Σv, Σv·c, Σv·c² as [`row_sums_u32`] in u64 (any depth and width).
#[inline(always)]
fn row_sums_u64(row: &[u16], c0: u32) -> (u64, u64, u64) {
    let (mut r0, mut r1, mut r2) = (0u64, 0u64, 0u64);
    for (j, &v) in row.iter().enumerate() {
        let (v, c) = (v as u64, c0 as u64 + j as u64);
        r0 += v;
        r1 += v * c;
        r2 += v * c * c;
    }
    (r0, r1, r2)
}

/// Σ c over c = 0..n−1.
#[inline(always)]
fn power_sum_1(n: u32) -> u64 {
    let n = n as u64;
    n * n.saturating_sub(1) / 2
}

/// Σ c² over c = 0..n−1.
#[inline(always)]
fn power_sum_2(n: u32) -> u64 {
    let n = n as u64;
    n * n.saturating_sub(1) * (2 * n).saturating_sub(1) / 6
}

/// The implicit form P·dx² + 2Q·dx·dy + R·dy² ≤ 1 of the window ellipse
/// (dx, dy from its centre), in ROI-local coordinates.
struct WindowRows {
    x: f64,
    y: f64,
    p: f64,
    inv_p: f64,
    q: f64,
    r: f64,
    width: f64,
}

impl WindowRows {
    fn new(roi: Roi, window: &Ellipse) -> Self {
        let (s, c) = window.angle_deg.to_radians().sin_cos();
        let (ia2, ib2) = (
            1.0 / (window.semi_major * window.semi_major),
            1.0 / (window.semi_minor * window.semi_minor),
        );
        let p = c * c * ia2 + s * s * ib2;
        Self {
            x: window.x - roi.x0 as f64,
            y: window.y - roi.y0 as f64,
            p,
            inv_p: 1.0 / p,
            q: c * s * (ia2 - ib2),
            r: s * s * ia2 + c * c * ib2,
            width: roi.width as f64,
        }
    }

    /// The columns [c0, c1) of local row `row` whose pixel centres lie
    /// inside the window, clipped to the ROI.
    #[inline(always)]
    fn span(&self, row: u32) -> (u32, u32) {
        let dy = row as f64 - self.y;
        let disc = self.q * self.q * dy * dy - self.p * (self.r * dy * dy - 1.0);
        // NaN (a degenerate window) and a row that misses the window alike.
        if disc.is_nan() || disc < 0.0 {
            return (0, 0);
        }
        let half = disc.sqrt() * self.inv_p;
        let mid = self.x - self.q * dy * self.inv_p;
        let c0 = (mid - half).ceil().max(0.0);
        let c1 = ((mid + half).floor() + 1.0).min(self.width);
        if c1 <= c0 {
            (0, 0)
        } else {
            (c0 as u32, c1 as u32)
        }
    }
}

fn window_moments(
    image: &GrayImage,
    roi: Roi,
    window: &Ellipse,
    background: f64,
    owner: &Ownership,
) -> Moments {
    if owner.is_alone() {
        moments_alone(image, roi, window, background)
    } else {
        moments_owned(image, roi, window, background, owner)
    }
}

wide_fn! {
    /// The moments over the window's row spans, in exact integer row sums
    /// (compiled for AVX2 as well, where u32 products vectorise).
    fn moments_alone(image: &GrayImage, roi: Roi, window: &Ellipse, background: f64) -> Moments {
        let rows = WindowRows::new(roi, window);
        let narrow = image.depth() == BitDepth::Eight && roi.width <= 256;
        // Raw sums in exact integer arithmetic (vectorisable) per row span, the
        // background subtracted afterwards: Σ(I − b)·f = ΣI·f − b·Σf.
        let (mut s0, mut s1, mut s2) = (0u64, 0u64, 0u64);
        let (mut sy, mut sxy, mut syy) = (0u64, 0u64, 0u64);
        // Σ1, Σx, Σx², Σy, Σy², Σxy over the pixels used.
        let (mut n, mut px, mut px2, mut py, mut py2) = (0u64, 0u64, 0u64, 0u64, 0u64);
        let mut pxy = 0u64;
        // The spans first (a loop of square roots the CPU overlaps), then
        // the sums; in chunks, so the span buffer stays on the stack.
        const CHUNK: u32 = 64;
        let mut spans = [(0u32, 0u32); CHUNK as usize];
        for chunk_start in (0..roi.height).step_by(CHUNK as usize) {
            let chunk_end = (chunk_start + CHUNK).min(roi.height);
            for r in chunk_start..chunk_end {
                spans[(r - chunk_start) as usize] = rows.span(r);
            }
            for r in chunk_start..chunk_end {
                let (c0, c1) = spans[(r - chunk_start) as usize];
                if c1 == c0 {
                    continue;
                }
                let y = r as u64;
                let x0 = roi.x0 as usize;
                let row = &image.row(roi.y0 + r)[x0 + c0 as usize..x0 + c1 as usize];
                let (r0, r1, r2) = if narrow {
                    row_sums_u32(row, c0)
                } else {
                    row_sums_u64(row, c0)
                };
                s0 += r0;
                s1 += r1;
                s2 += r2;
                sy += r0 * y;
                sxy += r1 * y;
                syy += r0 * y * y;
                // Σ over c0..c1 of 1, c, c² from the sums over 0..c.
                let (k, cx, cx2) = (
                    (c1 - c0) as u64,
                    power_sum_1(c1) - power_sum_1(c0),
                    power_sum_2(c1) - power_sum_2(c0),
                );
                n += k;
                px += cx;
                px2 += cx2;
                py += k * y;
                py2 += k * y * y;
                pxy += cx * y;
            }
        }
        let [s0, s1, s2, sy, sxy, syy] = [s0, s1, s2, sy, sxy, syy].map(|v| v as f64);
        let [n, px, px2, py, py2, pxy] = [n, px, px2, py, py2, pxy].map(|v| v as f64);
        let b = background;
        Moments {
            w: s0 - b * n,
            sx: s1 - b * px,
            sy: sy - b * py,
            sxx: s2 - b * px2,
            sxy: sxy - b * pxy,
            syy: syy - b * py2,
            n,
            px,
            px2,
            py,
            py2,
        }
    }
}

fn moments_owned(
    image: &GrayImage,
    roi: Roi,
    window: &Ellipse,
    background: f64,
    owner: &Ownership,
) -> Moments {
    let (mut w, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut n, mut px, mut px2, mut py, mut py2) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    let rows = WindowRows::new(roi, window);
    for r in 0..roi.height {
        let (c0, c1) = rows.span(r);
        let y = r as f64;
        let row = &image.row(roi.y0 + r)[roi.x0 as usize..(roi.x0 + roi.width) as usize];
        for (c, &v) in row.iter().enumerate().take(c1 as usize).skip(c0 as usize) {
            let x = c as f64;
            if !owner.owns(x + roi.x0 as f64, y + roi.y0 as f64) {
                continue;
            }
            let wt = v as f64 - background;
            w += wt;
            sx += wt * x;
            sy += wt * y;
            sxx += wt * x * x;
            sxy += wt * x * y;
            syy += wt * y * y;
            n += 1.0;
            px += x;
            px2 += x * x;
            py += y;
            py2 += y * y;
        }
    }
    Moments {
        w,
        sx,
        sy,
        sxx,
        sxy,
        syy,
        n,
        px,
        px2,
        py,
        py2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::ownership::Disc;
    use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

    fn alone() -> Ownership<'static> {
        Ownership {
            own: Disc {
                x: 0.0,
                y: 0.0,
                radius: 1.0,
            },
            others: &[],
        }
    }

    #[test]
    fn noise_free_centroid_is_exact_and_axes_follow_the_blur() {
        // The renderer's flux is exact, so the centroid of a noise-free
        // 16-bit render is exact to the rounding (< 1e-3 px).
        let t = EllipseSpec {
            x: 20.37,
            y: 18.81,
            semi_major: 8.0,
            semi_minor: 6.0,
            angle_deg: 30.0,
        };
        let params = RenderParams {
            depth: crate::pipeline::image::BitDepth::Sixteen,
            background: 1000.0,
            amplitude: 40000.0,
            blur_sigma_px: 0.0,
            ..RenderParams::default()
        };
        let img = render_targets(40, 38, &[t], &params, 0).unwrap();
        let roi = Roi {
            x0: 5,
            y0: 5,
            width: 31,
            height: 29,
        };
        let window = Ellipse {
            semi_major: 13.0,
            semi_minor: 11.0,
            ..t
        };
        let fit = gray_centroid(&img, roi, &window, 1000.0, 0.0, &alone()).unwrap();
        assert!((fit.ellipse.x - 20.37).abs() < 1e-3 && (fit.ellipse.y - 18.81).abs() < 1e-3);
        // Unblurred flat ellipse: moment axes are the true ones, except that
        // the pixel integration adds 1/12 px² to the variances (a/2)²:
        // 2·sqrt(16 + 1/12) − 8 = 0.021 px; allow 0.03.
        assert!(
            (fit.ellipse.semi_major - 8.0).abs() < 0.03,
            "{:?}",
            fit.ellipse
        );
        assert!((fit.ellipse.semi_minor - 6.0).abs() < 0.03);
        assert!((fit.ellipse.angle_deg - 30.0).abs() < 0.5);
    }

    #[test]
    fn the_window_leaves_out_background_noise() {
        // A 10 px disc in a 36x36 ROI, noise 8: the window (radius 15) has
        // Σ(x − x_c)² = π·15⁴/4 ≈ 39.8k against the ROI's 36²·(18²/3)
        // ≈ 140k, so its error is √(39.8/140) ≈ 0.53 of the ROI's.
        let t = EllipseSpec {
            x: 24.3,
            y: 23.8,
            semi_major: 10.0,
            semi_minor: 10.0,
            angle_deg: 0.0,
        };
        let params = RenderParams {
            background: 40.0,
            amplitude: 100.0,
            noise_sigma: 8.0,
            ..RenderParams::default()
        };
        let roi = Roi {
            x0: 6,
            y0: 6,
            width: 36,
            height: 36,
        };
        let window = Ellipse {
            semi_major: 15.0,
            semi_minor: 15.0,
            ..t
        };
        let whole = Ellipse {
            semi_major: 1000.0,
            semi_minor: 1000.0,
            ..t
        };
        let (mut sq_window, mut sq_whole, mut sq_sigma) = (0.0, 0.0, 0.0);
        let trials = 200;
        for seed in 0..trials {
            let img = render_targets(48, 48, &[t], &params, seed).unwrap();
            let a = gray_centroid(&img, roi, &window, 40.0, 8.0, &alone()).unwrap();
            let b = gray_centroid(&img, roi, &whole, 40.0, 8.0, &alone()).unwrap();
            sq_window += (a.ellipse.x - t.x).powi(2) + (a.ellipse.y - t.y).powi(2);
            sq_whole += (b.ellipse.x - t.x).powi(2) + (b.ellipse.y - t.y).powi(2);
            sq_sigma += 2.0
                * crate::pipeline::targets::uncertainty::sigma_of(&a.centre_cov_px2.unwrap())
                    .powi(2);
        }
        let ratio = (sq_window / sq_whole).sqrt();
        let predicted = (sq_sigma / sq_window).sqrt();
        println!("window / whole-ROI error {ratio:.2}, predicted / real {predicted:.2}");
        // 400 axis samples: each RMS ratio is known to ~±7 % (1σ); the
        // bounds are ±2.3σ about the prediction.
        assert!((0.45..0.62).contains(&ratio), "{ratio}");
        assert!((0.85..1.17).contains(&predicted), "{predicted}");
    }

    #[test]
    fn the_margin_narrows_with_the_contrast_to_noise_ratio() {
        assert_eq!(window_margin_px(30.0, 3.0, 5.0), 5.0);
        assert_eq!(window_margin_px(25.0, 3.0, 5.0), 5.0);
        assert_eq!(window_margin_px(20.0, 3.0, 5.0), 4.0);
        assert_eq!(window_margin_px(15.0, 3.0, 5.0), 3.0);
        assert_eq!(window_margin_px(6.0, 3.0, 5.0), 3.0);
        // No noise measured (a synthetic clean image): σ_n = 0 gives ∞.
        assert_eq!(window_margin_px(f64::INFINITY, 3.0, 5.0), 5.0);
        assert_eq!(window_margin_px(f64::NAN, 3.0, 5.0), 5.0);
    }

    #[test]
    fn narrow_and_wide_row_sums_agree_at_the_limits() {
        // The worst case of the u32 path: 256 saturated 8-bit samples.
        let row = vec![255u16; 256];
        assert_eq!(row_sums_u32(&row, 0), row_sums_u64(&row, 0));
        assert_eq!(
            row_sums_u32(&row[200..], 200),
            row_sums_u64(&row[200..], 200)
        );
        let ramp: Vec<u16> = (0..256).map(|i| (i * 7 % 256) as u16).collect();
        assert_eq!(row_sums_u32(&ramp, 0), row_sums_u64(&ramp, 0));
        for n in 0..300u32 {
            let (s1, s2) = (0..n as u64).fold((0, 0), |(a, b), c| (a + c, b + c * c));
            assert_eq!((power_sum_1(n), power_sum_2(n)), (s1, s2), "{n}");
        }
    }

    #[test]
    fn a_roi_without_signal_is_an_error() {
        let img = GrayImage::filled(10, 10, crate::pipeline::image::BitDepth::Eight, 20).unwrap();
        let roi = Roi {
            x0: 0,
            y0: 0,
            width: 10,
            height: 10,
        };
        let window = Ellipse {
            x: 5.0,
            y: 5.0,
            semi_major: 4.0,
            semi_minor: 4.0,
            angle_deg: 0.0,
        };
        assert!(matches!(
            gray_centroid(&img, roi, &window, 20.0, 1.0, &alone()),
            Err(FitError::Degenerate(_))
        ));
        for bad in [0.0, f64::NAN, -1.0] {
            let w = Ellipse {
                semi_minor: bad,
                ..window
            };
            assert!(matches!(
                gray_centroid(&img, roi, &w, 0.0, 1.0, &alone()),
                Err(FitError::Degenerate(_))
            ));
        }
    }
}
