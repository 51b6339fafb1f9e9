//! IGCF-fused, the default section-centre method: our improvement of the
//! seed's IGCF for the two error sources of a real laser stripe.
//!
//! # The estimators
//!
//! Every section gets three centres on one preparation of its profile
//! (background, seed saturation rule):
//!
//! - `a`: **IGCF-W** ([`super::igcf_wide`]), the seed's IGCF with the
//!   Gaussian fit extended over the whole usable flank: the efficient
//!   estimate when the additive sensor noise limits;
//! - `b`: **LP-S** ([`super::speckle_log`]), the unweighted log-domain
//!   parabola: the efficient estimate when multiplicative laser speckle
//!   limits;
//! - `g`: the **gray-gravity** centroid ([`super::section_baselines`]), in
//!   between.
//!
//! All three are unbiased for a symmetric profile (averaged over pixel
//! phases), so any combination `c_i = w_a a_i + w_b b_i + w_g g_i` with
//! `w_a + w_b + w_g = 1` is too; the weights only trade their variances,
//! and they are estimated from the image itself.
//!
//! # The weights
//!
//! What matters is the error of the *line*, not of a section. The line's
//! offset error is a weighted mean of ~1000 section errors that are
//! correlated along the stripe (speckle grains, the smoothing of a stripe
//! several pixels wide), and its variance is the *long-run* variance
//! `Σ_k γ(k)` of the error sequence, not the per-section `γ(0)`: an
//! estimator whose errors are mostly independent noise averages out along
//! the line, one whose errors follow the speckle grain does not. (On
//! rendered lines with 5 % speckle LP-S has a 60 % larger section scatter
//! than the centroid but a 4 % smaller line error.) So:
//!
//! 1. the bisquare line of the `a` centres gives residuals `r_a,i`;
//! 2. the others' residuals follow without another fit:
//!    `r_e,i = r_a,i + n_⊥ (e_i − a_i − t(i))`, `n_⊥` the line normal's
//!    section-axis component and `t` the least-squares line through
//!    `e_i − a_i` along the stripe (it absorbs the small offset and tilt
//!    difference between the estimators' lines), over the `a` inliers;
//! 3. the residual vectors `(r_a, r_b, r_g)` are averaged over blocks of
//!    [`BLOCK_SECTIONS`] consecutive sections, and the covariance `C` of
//!    the block means estimates the long-run covariance (the method of
//!    batch means: for blocks longer than the correlation length, the
//!    block means are nearly independent and their covariance is
//!    `Σ_k Γ(k) / B`);
//! 4. `w = argmin wᵀCw` over the simplex `w ≥ 0, Σw = 1` (the
//!    minimum-variance unbiased combination, `w ∝ C⁻¹1` on the best
//!    support; negative weights would extrapolate, amplifying the
//!    centroid's pixel-phase bias on untilted stripes, so they are not
//!    allowed);
//! 5. but first, an estimator whose line differs from IGCF-W's by more
//!    than [`BIAS_Z`] standard errors in offset or slope (the trend `t` of
//!    step 2, its standard errors from the same batch means) is taken to be
//!    biased and gets no weight. The trend is invisible to `C` (it is
//!    removed before), so without this test a small weight on a biased
//!    estimator passes its bias into the line unseen. The case it catches
//!    is the centroid's pixel-phase bias on an untilted stripe, a constant
//!    offset along the whole line: on 40 noisy crosses at 0° and phase
//!    0.25 px it takes the default's centre RMS from 0.00119 px to
//!    0.00112 px, IGCF-W's own. IGCF-W is the reference because it models
//!    the clipping (the seed's saturation rule) and the background.
//!
//! Below 0.005 px residual rms the image is practically noise-free and `C`
//! undetermined: IGCF-W (unbiased at every pixel phase) is kept. With
//! fewer than [`MIN_BLOCKS`] blocks likewise.
//!
//! On a noise-limited image `w → (1, 0, 0)`; under strong speckle the
//! weight moves to LP-S. The accuracy table in the `accuracy_tests` module
//! shows both.

use super::bisquare_line::{fit_line_bisquare, LineFitError};
use super::sections::{SectionAxis, SectionPoint};

/// Sections per block of the batch-means covariance: longer than the
/// residual correlation (a few px of speckle grain and stripe width),
/// short enough for ~100 blocks per stripe.
pub const BLOCK_SECTIONS: usize = 8;

/// Fewest blocks for a covariance estimate (3x3: 6 unknowns).
pub const MIN_BLOCKS: usize = 12;

/// The output of [`fused_points`].
#[derive(Debug, Clone, PartialEq)]
pub struct FusedPoints {
    /// The fused section centres (x, y px), in section order.
    pub points: Vec<(f64, f64)>,
    /// The IGCF-W fit's bisquare weights (a warm start for the final fit).
    pub start_weights: Vec<f64>,
    /// The weights of IGCF-W, LP-S and gray gravity (sum 1, each ≥ 0).
    pub weights: [f64; 3],
}

/// The fused section centres of IGCF-fused (see the module doc).
pub fn fused_points(
    points: &[SectionPoint],
    axis: SectionAxis,
    c: f64,
) -> Result<FusedPoints, LineFitError> {
    let across = |p: &SectionPoint| match axis {
        SectionAxis::Column => p.y_px,
        SectionAxis::Row => p.x_px,
    };
    let along = |p: &SectionPoint| match axis {
        SectionAxis::Column => p.x_px,
        SectionAxis::Row => p.y_px,
    };
    let compose = |p: &SectionPoint, v: f64| match axis {
        SectionAxis::Column => (p.x_px, v),
        SectionAxis::Row => (v, p.y_px),
    };
    let a: Vec<(f64, f64)> = points.iter().map(|p| (p.x_px, p.y_px)).collect();
    let fa = fit_line_bisquare(&a, c)?;
    let n_across = match axis {
        SectionAxis::Column => fa.normal().1,
        SectionAxis::Row => fa.normal().0,
    };
    // Sections with all three centres, inliers of the IGCF-W line.
    let used: Vec<usize> = (0..points.len())
        .filter(|&i| {
            fa.weights[i] > 0.0
                && points[i].gray_gravity_px.is_some()
                && points[i].speckle_px.is_some()
        })
        .collect();
    let other = |p: &SectionPoint, k: usize| {
        let v = if k == 0 {
            p.speckle_px
        } else {
            p.gray_gravity_px
        };
        v.unwrap_or(across(p))
    };
    let mut residuals: Vec<[f64; 3]> = used
        .iter()
        .map(|&i| [fa.residuals_px[i], 0.0, 0.0])
        .collect();
    let mut allowed = [true; 3];
    for k in 0..2 {
        let d: Vec<(f64, f64)> = used
            .iter()
            .map(|&i| (along(&points[i]), other(&points[i], k) - across(&points[i])))
            .collect();
        let tr = trend(&d);
        for (r, &(t, di)) in residuals.iter_mut().zip(&d) {
            r[k + 1] = r[0] + n_across * (di - (tr.offset + tr.slope * (t - tr.mean_along)));
        }
        allowed[k + 1] = !tr.significant();
    }
    let weights = simplex_weights(&block_covariance(&residuals), allowed);
    let fused = points
        .iter()
        .map(|p| {
            let v = weights[0] * across(p) + weights[1] * other(p, 0) + weights[2] * other(p, 1);
            compose(p, v)
        })
        .collect();
    Ok(FusedPoints {
        points: fused,
        start_weights: fa.weights,
        weights,
    })
}

/// Significance (in standard errors) above which an estimator's line is
/// taken to differ from IGCF-W's by a bias, not by noise: 3.5, so that an
/// unbiased estimator is dropped by chance in 0.05 % of the lines per test.
pub const BIAS_Z: f64 = 3.5;

/// The least-squares line `d ≈ offset + slope (t − mean t)` through the
/// differences `d` of one estimator's centres from IGCF-W's, with the
/// standard errors of its two coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Trend {
    offset: f64,
    slope: f64,
    mean_along: f64,
    sigma_offset: f64,
    sigma_slope: f64,
}

impl Trend {
    /// Whether the two estimators' lines differ by more than their noise
    /// explains ([`BIAS_Z`] standard errors in offset or slope).
    fn significant(&self) -> bool {
        self.offset.abs() > BIAS_Z * self.sigma_offset
            || self.slope.abs() > BIAS_Z * self.sigma_slope
    }
}

/// The [`Trend`] of `d` = (along px, difference px). The standard errors
/// use the long-run variance of the residuals about the line (batch means
/// over [`BLOCK_SECTIONS`], as for the weights): `σ²_lr / n` for the
/// offset and `σ²_lr / Σ(t − t̄)²` for the slope. Infinite without enough
/// blocks (then nothing is called significant).
fn trend(d: &[(f64, f64)]) -> Trend {
    let mut tr = Trend {
        offset: 0.0,
        slope: 0.0,
        mean_along: 0.0,
        sigma_offset: f64::INFINITY,
        sigma_slope: f64::INFINITY,
    };
    if d.is_empty() {
        return tr;
    }
    let n = d.len() as f64;
    tr.mean_along = d.iter().map(|p| p.0).sum::<f64>() / n;
    tr.offset = d.iter().map(|p| p.1).sum::<f64>() / n;
    let (mut stt, mut std) = (0.0, 0.0);
    for &(t, v) in d {
        stt += (t - tr.mean_along) * (t - tr.mean_along);
        std += (t - tr.mean_along) * (v - tr.offset);
    }
    tr.slope = if stt > 0.0 { std / stt } else { 0.0 };
    let blocks = d.len() / BLOCK_SECTIONS;
    if blocks >= MIN_BLOCKS && stt > 0.0 {
        let long_run_var = d
            .chunks_exact(BLOCK_SECTIONS)
            .map(|block| {
                let s: f64 = block
                    .iter()
                    .map(|&(t, v)| v - tr.offset - tr.slope * (t - tr.mean_along))
                    .sum();
                s * s
            })
            .sum::<f64>()
            / (blocks * BLOCK_SECTIONS) as f64;
        tr.sigma_offset = (long_run_var / n).sqrt();
        tr.sigma_slope = (long_run_var / stt).sqrt();
    }
    tr
}

/// The covariance of the block means of the residual vectors; `None` if
/// too few blocks or the residuals are practically zero.
fn block_covariance(residuals: &[[f64; 3]]) -> Option<[[f64; 3]; 3]> {
    let blocks = residuals.len() / BLOCK_SECTIONS;
    if blocks < MIN_BLOCKS {
        return None;
    }
    let mut cov = [[0.0f64; 3]; 3];
    let mut sum_a2 = 0.0;
    for block in residuals.chunks_exact(BLOCK_SECTIONS) {
        let mut m = [0.0f64; 3];
        for r in block {
            for k in 0..3 {
                m[k] += r[k];
            }
            sum_a2 += r[0] * r[0];
        }
        for row in 0..3 {
            for col in 0..3 {
                cov[row][col] += m[row] * m[col];
            }
        }
    }
    let rms_a = (sum_a2 / (blocks * BLOCK_SECTIONS) as f64).sqrt();
    // Practically noise-free: the covariance says nothing.
    (rms_a > 5e-3).then_some(cov)
}

/// `argmin wᵀCw` over `w ≥ 0, Σw = 1` with `w_k = 0` where `!allowed[k]`,
/// by trying every support (7 for three estimators); `(1, 0, 0)` without
/// a covariance (IGCF-W, index 0, is always allowed).
pub fn simplex_weights(cov: &Option<[[f64; 3]; 3]>, allowed: [bool; 3]) -> [f64; 3] {
    let Some(c) = cov else {
        return [1.0, 0.0, 0.0];
    };
    let quad = |w: &[f64; 3]| {
        let mut q = 0.0;
        for r in 0..3 {
            for k in 0..3 {
                q += w[r] * c[r][k] * w[k];
            }
        }
        q
    };
    let mut best = ([1.0, 0.0, 0.0], c[0][0]);
    let mut consider = |w: [f64; 3]| {
        let permitted = w.iter().zip(allowed).all(|(&x, ok)| ok || x == 0.0);
        if permitted && w.iter().all(|&x| x.is_finite() && x >= 0.0) {
            let q = quad(&w);
            if q < best.1 {
                best = (w, q);
            }
        }
    };
    for j in 0..3 {
        let mut w = [0.0; 3];
        w[j] = 1.0;
        consider(w);
    }
    for (j, k) in [(0, 1), (0, 2), (1, 2)] {
        let denom = c[j][j] + c[k][k] - 2.0 * c[j][k];
        if denom > 0.0 {
            let wj = (c[k][k] - c[j][k]) / denom;
            let mut w = [0.0; 3];
            w[j] = wj;
            w[k] = 1.0 - wj;
            consider(w);
        }
    }
    // Interior: w ∝ C⁻¹ 1, the row sums of the adjugate (cyclic cofactors).
    let cof = |r: usize, k: usize| {
        let (r1, r2, k1, k2) = ((r + 1) % 3, (r + 2) % 3, (k + 1) % 3, (k + 2) % 3);
        c[r1][k1] * c[r2][k2] - c[r1][k2] * c[r2][k1]
    };
    let sums = [0, 1, 2].map(|i| (0..3).map(|j| cof(j, i)).sum::<f64>());
    let total: f64 = sums.iter().sum();
    if total != 0.0 {
        consider(sums.map(|x| x / total));
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simplex_weights_of_known_covariances() {
        // Independent estimators with variances 1, 2, 4: w ∝ (1, ½, ¼).
        let c = Some([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 4.0]]);
        let w = simplex_weights(&c, [true; 3]);
        let s = 1.0 + 0.5 + 0.25;
        for (got, want) in w.iter().zip([1.0 / s, 0.5 / s, 0.25 / s]) {
            assert!((got - want).abs() < 1e-12, "{w:?}");
        }
        // A much worse, strongly correlated third estimator would get a
        // negative unconstrained weight; on the simplex it gets none.
        let c = Some([[1.0, 0.0, 1.5], [0.0, 1.0, 0.0], [1.5, 0.0, 4.0]]);
        let w = simplex_weights(&c, [true; 3]);
        assert_eq!(w[2], 0.0, "{w:?}");
        assert!(
            (w[0] - 0.5).abs() < 1e-12 && (w[1] - 0.5).abs() < 1e-12,
            "{w:?}"
        );
        assert_eq!(simplex_weights(&None, [true; 3]), [1.0, 0.0, 0.0]);
        // An estimator found biased gets no weight: with variances 1, 2, 4
        // and the second one excluded, w ∝ (1, 0, ¼).
        let c = Some([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 4.0]]);
        let w = simplex_weights(&c, [true, false, true]);
        assert!(
            (w[0] - 0.8).abs() < 1e-12 && w[1] == 0.0 && (w[2] - 0.2).abs() < 1e-12,
            "{w:?}"
        );
    }

    fn section(x: f64, a: f64, b: f64, g: f64) -> SectionPoint {
        SectionPoint {
            x_px: x,
            y_px: a,
            width_px: 3.0,
            used: 9,
            saturated_excluded: 0,
            gray_gravity_px: Some(g),
            speckle_px: Some(b),
        }
    }

    #[test]
    fn weights_follow_the_long_run_variance() {
        // A horizontal line y = 100 + 0.01 x. IGCF-W: white noise 0.05 px
        // (variance 0.0025); LP-S: white 0.02 plus a slow wave of amplitude
        // 0.1 (variance 0.0054); gray gravity: white 0.2. Per section LP-S
        // is only twice as bad as IGCF-W (a per-section rule would give it
        // a third of the weight), but along the line its wave does not
        // average out: block means of 8 have variances 0.0003 against
        // 0.005, so it gets ~0.06 and IGCF-W the rest.
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let n = Normal::new(0.0, 1.0).unwrap();
        let pts: Vec<SectionPoint> = (0..1200)
            .map(|i| {
                let x = i as f64;
                let y = 100.0 + 0.01 * x;
                let e = 0.05 * n.sample(&mut rng);
                let wave = 0.1 * (x / 40.0).sin();
                let b = 0.02 * n.sample(&mut rng) + wave;
                section(x, y + e, y + b, y + 0.2 * n.sample(&mut rng))
            })
            .collect();
        let f = fused_points(&pts, SectionAxis::Column, 4.685).unwrap();
        assert!(f.weights[1] < 0.1, "{:?}", f.weights);
        assert!(f.weights[0] > 0.8, "{:?}", f.weights);
        assert!((f.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Noise-free sections: IGCF-W alone.
        let exact: Vec<SectionPoint> = (0..400)
            .map(|i| {
                let y = 50.0 - 0.02 * i as f64;
                section(i as f64, y, y + 0.001, y - 0.001)
            })
            .collect();
        let f = fused_points(&exact, SectionAxis::Column, 4.685).unwrap();
        assert_eq!(f.weights, [1.0, 0.0, 0.0]);
    }

    #[test]
    fn an_estimator_whose_line_is_tilted_gets_no_weight() {
        // IGCF-W and gray gravity with independent white noise 0.05 px:
        // equally good, about half the weight each. Give gray gravity a
        // bias growing along the line, 0.1 px over 1200 sections: its
        // slope differs from IGCF-W's by 8e-5 against a standard error of
        // 0.07 px / √(Σ(t − t̄)²) = 2e-7 · 10 ≈ 2e-6, so it is dropped.
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let n = Normal::new(0.0, 1.0).unwrap();
        for biased in [false, true] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            let pts: Vec<SectionPoint> = (0..1200)
                .map(|i| {
                    let x = i as f64;
                    let y = 300.0 - 0.03 * x;
                    let bias = if biased { 0.1 * x / 1200.0 } else { 0.0 };
                    let a = y + 0.05 * n.sample(&mut rng);
                    let b = y + 0.5 * n.sample(&mut rng);
                    let g = y + 0.05 * n.sample(&mut rng) + bias;
                    section(x, a, b, g)
                })
                .collect();
            let f = fused_points(&pts, SectionAxis::Column, 4.685).unwrap();
            if biased {
                assert_eq!(f.weights[2], 0.0, "{:?}", f.weights);
            } else {
                // Block-mean covariance of ~150 blocks: ±0.15 on the weight.
                assert!((f.weights[2] - 0.5).abs() < 0.15, "{:?}", f.weights);
            }
        }
    }
}
