//! Steger's sub-pixel line point, the state-of-the-art baseline.
//!
//! C. Steger, "An Unbiased Detector of Curvilinear Structures", IEEE PAMI
//! 20(2), 1998. The image is convolved with the derivatives of a Gaussian
//! of scale `σ_s`, giving the gradient `(r_x, r_y)` and Hessian
//! `H = [[r_xx, r_xy], [r_xy, r_yy]]` at every pixel. For a bright line the
//! eigenvector `n` of `H` with the most negative eigenvalue `λ` is the line
//! normal, and the second-order Taylor model along `n` peaks at
//!
//! ```text
//! p = p_0 + t n,   t = −(r_x n_x + r_y n_y) / λ     (λ = nᵀ H n)
//! ```
//!
//! The pixel is a line point if `|t n_x| ≤ ½` and `|t n_y| ≤ ½` (the peak
//! lies inside the pixel). Per section we keep the line point with the
//! strongest `|λ|`. The scale follows Steger's condition for a bar of
//! half-width `w`, `σ_s ≥ w/√3` (his eq. 13), with `w` half the
//! above-threshold width; a saturated (flat-topped) profile needs it to have
//! a single maximum of `−r''`.
//!
//! Only the pixels of the section window are filtered (separably: along the
//! stripe first, on the `2R + 1` rows the across pass needs, `R = ⌈3.5 σ_s⌉`),
//! so no full-image convolution is ever made. The kernels are the sampled
//! Gaussian derivatives, normalised so that they are exact on constant,
//! linear and quadratic images (Σg = 1, Σ i g'_i = 1, Σ i² g''_i / 2 = 1,
//! Σ g'' = 0).
//!
//! Steger does not remove the background: a background gradient `b` along
//! `n` shifts the point by `b/|λ|`, an inherent bias of the method that the
//! comparison table shows.

use super::profile::{SectionAxis, SectionCenter, SectionReject};
use crate::pipeline::image::GrayImage;

/// Sampled and normalised Gaussian derivative kernels of radius `r`
/// (built once per stripe).
#[derive(Debug, Clone)]
pub struct StegerKernels {
    sigma: f64,
    r: i64,
    g0: Vec<f64>,
    g1: Vec<f64>,
    g2: Vec<f64>,
}

impl StegerKernels {
    /// The kernels for smoothing scale `sigma` (px).
    pub fn new(sigma: f64) -> Self {
        let r = (3.5 * sigma).ceil() as i64;
        let s2 = sigma * sigma;
        let base: Vec<f64> = (-r..=r)
            .map(|i| (-(i * i) as f64 / (2.0 * s2)).exp())
            .collect();
        let sum0: f64 = base.iter().sum();
        let g0: Vec<f64> = base.iter().map(|v| v / sum0).collect();
        let mut g1: Vec<f64> = (-r..=r).zip(&g0).map(|(i, g)| i as f64 / s2 * g).collect();
        let m1: f64 = (-r..=r).zip(&g1).map(|(i, g)| i as f64 * g).sum();
        g1.iter_mut().for_each(|v| *v /= m1);
        let mut g2: Vec<f64> = (-r..=r)
            .zip(&g0)
            .map(|(i, g)| ((i * i) as f64 / (s2 * s2) - 1.0 / s2) * g)
            .collect();
        // Remove the constant response (Σ g2 = 0) with a multiple of g0,
        // then scale so that a quadratic i²/2 gives 1.
        let c: f64 = g2.iter().sum();
        g2.iter_mut().zip(&g0).for_each(|(v, g)| *v -= c * g);
        let m2: f64 = (-r..=r)
            .zip(&g2)
            .map(|(i, g)| 0.5 * (i * i) as f64 * g)
            .sum();
        g2.iter_mut().for_each(|v| *v /= m2);
        Self {
            sigma,
            r,
            g0,
            g1,
            g2,
        }
    }
}

/// Steger's line point in one section: the section runs across the stripe
/// at `along` (x for a column, y for a row), over `lo..=hi` across. Returns
/// the point's along coordinate and its across coordinate as a
/// [`SectionCenter`].
pub fn steger_center(
    image: &GrayImage,
    axis: SectionAxis,
    along: u32,
    lo: i64,
    hi: i64,
    k: &StegerKernels,
) -> Result<(f64, SectionCenter), SectionReject> {
    let r = k.r;
    let (w, h) = (image.width() as i64, image.height() as i64);
    let (along_len, across_len) = match axis {
        SectionAxis::Column => (w, h),
        SectionAxis::Row => (h, w),
    };
    let a = along as i64;
    if a - r < 0 || a + r >= along_len || lo - r < 0 || hi + r >= across_len || hi < lo {
        return Err(SectionReject::TooShort);
    }
    let data = image.data();
    let stride = w as usize;
    let pix = |al: i64, ac: i64| -> f64 {
        match axis {
            SectionAxis::Column => data[ac as usize * stride + al as usize] as f64,
            SectionAxis::Row => data[al as usize * stride + ac as usize] as f64,
        }
    };
    // Along pass on the across range the across pass needs.
    let m = (hi - lo + 1 + 2 * r) as usize;
    let mut h0 = vec![0.0; m];
    let mut h1 = vec![0.0; m];
    let mut h2 = vec![0.0; m];
    for (idx, c) in (lo - r..=hi + r).enumerate() {
        let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
        for (t, i) in (-r..=r).enumerate() {
            let v = pix(a + i, c);
            s0 += k.g0[t] * v;
            s1 += k.g1[t] * v;
            s2 += k.g2[t] * v;
        }
        h0[idx] = s0;
        h1[idx] = s1;
        h2[idx] = s2;
    }
    // (along, across, λ, |t|) of every pixel with λ < 0.
    let mut cands: Vec<(f64, f64, f64, f64)> = Vec::with_capacity((hi - lo + 1) as usize);
    for (ci, c) in (lo..=hi).enumerate() {
        let (mut ra, mut raa, mut rc, mut rcc, mut rac) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for t in 0..(2 * r + 1) as usize {
            let j = ci + t;
            ra += k.g0[t] * h1[j];
            raa += k.g0[t] * h2[j];
            rc += k.g1[t] * h0[j];
            rcc += k.g2[t] * h0[j];
            rac += k.g1[t] * h1[j];
        }
        let mean = 0.5 * (raa + rcc);
        let lambda = mean - (0.25 * (raa - rcc) * (raa - rcc) + rac * rac).sqrt();
        if lambda >= 0.0 {
            continue;
        }
        // Eigenvector of λ: the better conditioned of the two forms.
        let (na, nc) = if (lambda - raa).abs() >= (lambda - rcc).abs() {
            (rac, lambda - raa)
        } else {
            (lambda - rcc, rac)
        };
        let norm = (na * na + nc * nc).sqrt();
        let (na, nc) = if norm > 0.0 {
            (na / norm, nc / norm)
        } else {
            (0.0, 1.0)
        };
        let t = -(ra * na + rc * nc) / lambda;
        let reach = (t * na).abs().max((t * nc).abs());
        cands.push((a as f64 + t * na, c as f64 + t * nc, lambda, reach));
    }
    // Line points need a strong response (Steger thresholds the second
    // derivative): at least half the window's strongest, so that the flat
    // background, where λ and the gradient are both ~0 and t is arbitrary,
    // never qualifies. Among those, the strongest with the peak inside its
    // pixel (|t n| ≤ ½). A stripe centred exactly between two pixels puts
    // the Taylor peak of both neighbours just outside (the Newton step
    // overshoots: |t| = ½ σ²/(σ² − ¼)); then the strongest pixel with
    // |t n| ≤ 1 is taken, which is what a ½ test with a tie rule would give.
    let strongest = cands.iter().fold(0.0f64, |m, c| m.min(c.2));
    let strong = cands.iter().filter(|c| c.2 <= 0.5 * strongest);
    let pick = |limit: f64| {
        strong
            .clone()
            .filter(|c| c.3 <= limit)
            .min_by(|x, y| x.2.total_cmp(&y.2))
            .copied()
    };
    let best = pick(0.5).or_else(|| pick(1.0)).map(|c| (c.0, c.1, c.2));
    let (pa, pc, lambda) = best.ok_or(SectionReject::NoSignal)?;
    Ok((
        pa,
        SectionCenter {
            center_px: pc,
            width_px: k.sigma,
            amplitude_gray: -lambda,
            used: (hi - lo + 1) as u32,
            saturated_excluded: 0,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;

    #[test]
    fn kernels_are_exact_on_polynomials() {
        let k = StegerKernels::new(1.7);
        let r = k.r;
        let on = |g: &[f64], f: &dyn Fn(f64) -> f64| -> f64 {
            (-r..=r).zip(g).map(|(i, w)| w * f(i as f64)).sum()
        };
        assert!((on(&k.g0, &|_| 1.0) - 1.0).abs() < 1e-12);
        assert!((on(&k.g1, &|x| 3.0 + 2.0 * x) - 2.0).abs() < 1e-12);
        assert!((on(&k.g2, &|x| 5.0 + x + 1.5 * x * x) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn line_point_of_a_sampled_gaussian_stripe() {
        // A noise-free horizontal stripe at y = 20.3 (no background slope):
        // Steger is unbiased for a symmetric profile; the sampled-kernel
        // error is far below 0.01 px.
        let (w, h) = (40u32, 41u32);
        let data = (0..h)
            .flat_map(|y| {
                (0..w).map(move |_| {
                    let d = y as f64 - 20.3;
                    (20.0 + 200.0 * (-d * d / 8.0).exp()).round() as u16
                })
            })
            .collect();
        let img = GrayImage::from_vec(w, h, BitDepth::Eight, data).unwrap();
        let (along, s) = steger_center(
            &img,
            SectionAxis::Column,
            20,
            10,
            30,
            &StegerKernels::new(1.5),
        )
        .unwrap();
        assert!((s.center_px - 20.3).abs() < 0.01, "{s:?}");
        assert!((along - 20.0).abs() < 1e-9);
        assert!(matches!(
            steger_center(
                &img,
                SectionAxis::Column,
                1,
                10,
                30,
                &StegerKernels::new(1.5)
            ),
            Err(SectionReject::TooShort)
        ));
    }
}
