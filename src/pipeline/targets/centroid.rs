//! The gray-weighted centroid (seed 001 §2.4, eq. 13) with the local
//! background subtracted.
//!
//! # Model
//!
//! x_c = Σ w_ij x_j / Σ w_ij, y_c likewise, over the target's ROI, with
//! w_ij = I_ij − b and b the median of the ROI's border ring (from
//! detection). Eq. (13) as printed uses the raw intensity; without the
//! subtraction the background's constant weight pulls the estimate towards
//! the ROI's centre by (b·N_roi/W)·(roi centre − target centre), which for a
//! 20-gray background is tenths of a pixel — the reason the seed's
//! "centroiding" must be read as background-corrected. The weights are not
//! clipped at zero: clipping turns zero-mean background noise into a
//! positive weight and biases the centre towards the ROI centre again.
//!
//! Semi-axes come from the weighted second moments, 2√λ (exact for a flat
//! ellipse without blur; the PSF adds σ² to each λ, saturation and rim
//! falloff change the profile, so they are indicative only, as FORMATS.md
//! says).
//!
//! # Uncertainty
//!
//! With independent pixel noise σ_n (the ring's MAD·1.4826),
//! var(x_c) = σ_n² Σ (x_j − x_c)² / W², var(y_c) likewise: the exact
//! first-order propagation through the ratio, reported as
//! sqrt((var x + var y)/2).

use nalgebra::Matrix2;

use super::conic::Ellipse;
use super::detection::{moment_axes, Roi};
use super::ownership::Ownership;
use super::{EllipseFit, FitError};
use crate::pipeline::image::{BitDepth, GrayImage};

/// The background-subtracted gray-weighted centroid of `roi`, over the
/// pixels that `owner` assigns to the target.
pub fn gray_centroid(
    image: &GrayImage,
    roi: Roi,
    background: f64,
    noise_sigma: f64,
    owner: &Ownership,
) -> Result<EllipseFit, FitError> {
    let m = if owner.is_alone() {
        moments_whole_roi(image, roi, background)
    } else {
        moments_owned(image, roi, background, owner)
    };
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

/// Σ of 1, j, j² over j = 0..n−1.
fn power_sums(n: f64) -> (f64, f64, f64) {
    (
        n,
        n * (n - 1.0) / 2.0,
        n * (n - 1.0) * (2.0 * n - 1.0) / 6.0,
    )
}

/// Σv, Σv·c, Σv·c² of one row in u32: exact for 8-bit rows of at most 256
/// samples (Σv·c² ≤ 255·256³/3 < 2³²), and twice as many lanes per vector.
fn row_sums_u32(row: &[u16]) -> (u64, u64, u64) {
    let (mut r0, mut r1, mut r2) = (0u32, 0u32, 0u32);
    for (c, &v) in row.iter().enumerate() {
        let (v, c) = (v as u32, c as u32);
        r0 += v;
        r1 += v * c;
        r2 += v * c * c;
    }
    (r0 as u64, r1 as u64, r2 as u64)
}

/// Σv, Σv·c, Σv·c² of one row in u64 (any depth and width).
fn row_sums_u64(row: &[u16]) -> (u64, u64, u64) {
    let (mut r0, mut r1, mut r2) = (0u64, 0u64, 0u64);
    for (c, &v) in row.iter().enumerate() {
        let (v, c) = (v as u64, c as u64);
        r0 += v;
        r1 += v * c;
        r2 += v * c * c;
    }
    (r0, r1, r2)
}

fn moments_whole_roi(image: &GrayImage, roi: Roi, background: f64) -> Moments {
    let narrow = image.depth() == BitDepth::Eight && roi.width <= 256;
    // Raw sums in exact integer arithmetic (vectorisable), the background
    // subtracted afterwards: Σ(I − b)·f = ΣI·f − b·Σf.
    let (mut s0, mut s1, mut s2) = (0u64, 0u64, 0u64);
    let (mut sy, mut sxy, mut syy) = (0.0f64, 0.0f64, 0.0f64);
    for r in 0..roi.height {
        let y = r as f64;
        let row = &image.row(roi.y0 + r)[roi.x0 as usize..(roi.x0 + roi.width) as usize];
        let (r0, r1, r2) = if narrow {
            row_sums_u32(row)
        } else {
            row_sums_u64(row)
        };
        s0 += r0;
        s1 += r1;
        s2 += r2;
        sy += r0 as f64 * y;
        sxy += r1 as f64 * y;
        syy += r0 as f64 * y * y;
    }
    let (nx, jx, jx2) = power_sums(roi.width as f64);
    let (ny, jy, jy2) = power_sums(roi.height as f64);
    let b = background;
    Moments {
        w: s0 as f64 - b * nx * ny,
        sx: s1 as f64 - b * jx * ny,
        sy: sy - b * nx * jy,
        sxx: s2 as f64 - b * jx2 * ny,
        sxy: sxy - b * jx * jy,
        syy: syy - b * nx * jy2,
        n: nx * ny,
        px: jx * ny,
        px2: jx2 * ny,
        py: jy * nx,
        py2: jy2 * nx,
    }
}

fn moments_owned(image: &GrayImage, roi: Roi, background: f64, owner: &Ownership) -> Moments {
    let (mut w, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut n, mut px, mut px2, mut py, mut py2) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for r in 0..roi.height {
        let y = r as f64;
        let row = &image.row(roi.y0 + r)[roi.x0 as usize..(roi.x0 + roi.width) as usize];
        for (c, &v) in row.iter().enumerate() {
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
        let fit = gray_centroid(&img, roi, 1000.0, 0.0, &alone()).unwrap();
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
    fn narrow_and_wide_row_sums_agree_at_the_limits() {
        // The worst case of the u32 path: 256 saturated 8-bit samples.
        let row = vec![255u16; 256];
        assert_eq!(row_sums_u32(&row), row_sums_u64(&row));
        let ramp: Vec<u16> = (0..256).map(|i| (i * 7 % 256) as u16).collect();
        assert_eq!(row_sums_u32(&ramp), row_sums_u64(&ramp));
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
        assert!(matches!(
            gray_centroid(&img, roi, 20.0, 1.0, &alone()),
            Err(FitError::Degenerate(_))
        ));
    }
}
