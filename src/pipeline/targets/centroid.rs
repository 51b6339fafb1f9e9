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
use super::{EllipseFit, FitError};
use crate::pipeline::image::GrayImage;

/// The background-subtracted gray-weighted centroid of `roi`.
pub fn gray_centroid(
    image: &GrayImage,
    roi: Roi,
    background: f64,
    noise_sigma: f64,
) -> Result<EllipseFit, FitError> {
    // Raw sums in exact integer arithmetic (vectorisable), the background
    // subtracted afterwards: Σ(I − b)·f = ΣI·f − b·Σf.
    let (mut s0, mut s1, mut s2) = (0u64, 0u64, 0u64);
    let (mut sy, mut sxy, mut syy) = (0.0f64, 0.0f64, 0.0f64);
    for r in 0..roi.height {
        let y = r as f64;
        let row = &image.row(roi.y0 + r)[roi.x0 as usize..(roi.x0 + roi.width) as usize];
        let (mut r0, mut r1, mut r2) = (0u64, 0u64, 0u64);
        for (c, &v) in row.iter().enumerate() {
            let (v, c) = (v as u64, c as u64);
            r0 += v;
            r1 += v * c;
            r2 += v * c * c;
        }
        s0 += r0;
        s1 += r1;
        s2 += r2;
        sy += r0 as f64 * y;
        sxy += r1 as f64 * y;
        syy += r0 as f64 * y * y;
    }
    // Σ over the ROI of 1, x, x², y, xy, y² (local coordinates).
    let (nw, nh) = (roi.width as f64, roi.height as f64);
    let sum_j = |n: f64| n * (n - 1.0) / 2.0;
    let sum_j2 = |n: f64| n * (n - 1.0) * (2.0 * n - 1.0) / 6.0;
    let b = background;
    let w = s0 as f64 - b * nw * nh;
    let sx = s1 as f64 - b * sum_j(nw) * nh;
    let sxx = s2 as f64 - b * sum_j2(nw) * nh;
    let sy = sy - b * nw * sum_j(nh);
    let sxy = sxy - b * sum_j(nw) * sum_j(nh);
    let syy = syy - b * nw * sum_j2(nh);
    if w.is_nan() || w <= 0.0 || !w.is_finite() {
        return Err(FitError::Degenerate("no signal above the background"));
    }
    let (xl, yl) = (sx / w, sy / w);
    let cxx = sxx / w - xl * xl;
    let cyy = syy / w - yl * yl;
    let cxy = sxy / w - xl * yl;
    let (xc, yc) = (xl + roi.x0 as f64, yl + roi.y0 as f64);
    let (semi_major, semi_minor, angle_deg) = moment_axes(cxx.max(0.0), cxy, cyy.max(0.0));
    // Σ (x_j − x_c)² over the ROI in closed form for the columns and rows.
    let spread = |n: u32, c: f64| -> f64 {
        let n = n as f64;
        // Σ_{j=0}^{n−1} (j − c)² = n(n−1)(2n−1)/6 − 2c·n(n−1)/2 + n c².
        n * (n - 1.0) * (2.0 * n - 1.0) / 6.0 - c * n * (n - 1.0) + n * c * c
    };
    let var_x = noise_sigma * noise_sigma * spread(roi.width, xl) * roi.height as f64 / (w * w);
    let var_y =
        noise_sigma * noise_sigma * spread(roi.height, yc - roi.y0 as f64) * roi.width as f64
            / (w * w);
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
        points_used: (roi.width * roi.height) as usize,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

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
        let fit = gray_centroid(&img, roi, 1000.0, 0.0).unwrap();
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
    fn a_roi_without_signal_is_an_error() {
        let img = GrayImage::filled(10, 10, crate::pipeline::image::BitDepth::Eight, 20).unwrap();
        let roi = Roi {
            x0: 0,
            y0: 0,
            width: 10,
            height: 10,
        };
        assert!(matches!(
            gray_centroid(&img, roi, 20.0, 1.0),
            Err(FitError::Degenerate(_))
        ));
    }
}
