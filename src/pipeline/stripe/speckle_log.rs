//! LP-S, the speckle-limited log-parabola: the second estimator of the
//! default method ([`super::igcf_fused`]).
//!
//! # Why a second estimator
//!
//! Laser speckle multiplies the stripe by a random gain `s(p) = 1 + ζ(p)`
//! of relative rms `c` (tens of percent on a rough screen), correlated over
//! the speckle grain. Multiplicative noise is additive in the log domain:
//!
//! ```text
//! ln z(u) = ln A − (u − μ)²/2σ² + ln s(u),    var(ln z) ≈ c² + σ_n²/z²
//! ```
//!
//! so where the speckle dominates (`z ≫ σ_n/c`) every bright sample of the
//! profile has the *same* log-domain variance, and the efficient fit of the
//! parabola `a + b u + c₂ u²` is unweighted in the log domain. A
//! least-squares Gaussian fit (IGCF, LM) weights by `z²` instead, i.e. it
//! trusts the bright part near the core, which has the least leverage on
//! the centre; the centroid weights by `z·u`. Both are far from efficient
//! under speckle; the log-domain fit weights the centre's signature
//! `∂ ln z/∂μ = (u − μ)/σ²` uniformly out into the tails.
//!
//! # The estimator
//!
//! Over the contiguous samples around the peak above 5 % of it (as gray
//! gravity uses; below that the log of the additive noise is meaningless),
//! minus those the seed's saturation rule excludes, the unweighted
//! least-squares parabola of `ln z` gives `μ = −b/2c₂` (`c₂ < 0` required,
//! the vertex within the fitted samples). One 3x3 solve, no iteration, no
//! start value. Its weakness is the additive noise: `ln` amplifies it on
//! the dim tail samples, so on a noise-limited image it is worse than
//! IGCF-W (the fusion then gives it no weight), while on a speckled one it
//! beats both IGCF-W and the centroid. Measured on rendered lines (σ = 3,
//! peak 400, 25 % speckle of 3 px grain, line-offset rms): 0.0116 px
//! against 0.0140 (gray gravity) and 0.0166 (IGCF-W); the bound for this
//! speckle model (the line offset from a log-domain shift, with the
//! speckle nodes as noise) is about 0.009 px.

use super::gauss_fit::GaussFit;
use super::igcf::excluded_by_saturation_rule;
use super::profile::{with_signal, Prepared, Profile, SectionCenter, SectionReject};
use super::section_baselines::{contiguous_above, CUT_FRACTION};

/// Fewest samples for the three-parameter fit (one degree of freedom left).
const MIN_SAMPLES: usize = 4;

/// The LP-S centre of one section.
pub fn speckle_log_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| speckle_log_prepared(profile, prep, z))
}

/// Normal equations of a (weighted) least-squares parabola
/// `ln z ≈ a + b u + c₂ u²`.
#[derive(Debug, Clone, Copy, Default)]
struct ParabolaSums {
    /// Σw, Σw u, Σw u², Σw u³, Σw u⁴.
    s: [f64; 5],
    /// Σw l, Σw l u, Σw l u² (l = ln z).
    t: [f64; 3],
}

impl ParabolaSums {
    #[inline(always)]
    fn add(&mut self, w: f64, u: f64, u2: f64, l: f64) {
        let (wu, wu2) = (w * u, w * u2);
        self.s[0] += w;
        self.s[1] += wu;
        self.s[2] += wu2;
        self.s[3] += wu2 * u;
        self.s[4] += wu2 * u2;
        self.t[0] += w * l;
        self.t[1] += wu * l;
        self.t[2] += wu2 * l;
    }

    /// The parabola's vertex as a Gaussian `(A, μ, σ)` (Cramer's rule on
    /// the 3x3 system); `None` if singular or not a maximum.
    fn gaussian(&self) -> Option<GaussFit> {
        let [s0, s1, s2, s3, s4] = self.s;
        let [t0, t1, t2] = self.t;
        let det = s0 * (s2 * s4 - s3 * s3) - s1 * (s1 * s4 - s3 * s2) + s2 * (s1 * s3 - s2 * s2);
        if det.is_nan() || det.abs() <= 1e-12 * s0 * s2 * s4 {
            return None;
        }
        let a =
            (t0 * (s2 * s4 - s3 * s3) - s1 * (t1 * s4 - s3 * t2) + s2 * (t1 * s3 - s2 * t2)) / det;
        let b =
            (s0 * (t1 * s4 - s3 * t2) - t0 * (s1 * s4 - s3 * s2) + s2 * (s1 * t2 - t1 * s2)) / det;
        let c2 =
            (s0 * (s2 * t2 - t1 * s3) - s1 * (s1 * t2 - t1 * s2) + t0 * (s1 * s3 - s2 * s2)) / det;
        if c2.is_nan() || c2 >= 0.0 {
            return None;
        }
        let fit = GaussFit {
            amplitude: (a - b * b / (4.0 * c2)).exp(),
            center: -b / (2.0 * c2),
            sigma: (-0.5 / c2).sqrt(),
            sigma_center: f64::INFINITY,
            rms: f64::INFINITY,
            converged: false,
        };
        (fit.amplitude.is_finite() && fit.center.is_finite()).then_some(fit)
    }
}

/// LP-S with what the fused default reuses from its pass over the flank.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeckleFit {
    /// LP-S, or why it failed.
    pub speckle: Result<SectionCenter, SectionReject>,
    /// The same parabola as a Gaussian, centre relative to the coarse
    /// centre (a start for IGCF-W), if it is a maximum.
    pub fit: Option<GaussFit>,
    /// The region `lo..=hi` above the 5 % cut, its centroid sums
    /// `(Σ z_i, Σ z_i (i − lo + 1))` over all its samples (saturated ones
    /// included) and the peak: the first pass of gray gravity
    /// ([`super::section_baselines::gray_gravity_in`]).
    pub centroid: Option<CentroidPass>,
}

/// Gray gravity's first pass: the region `(lo, hi)`, the sums
/// `(Σ z_i, Σ z_i (i − lo + 1))` and the peak.
pub type CentroidPass = ((usize, usize), (f64, f64), f64);

/// The LP-S centre of a section already prepared (`z` its background-free
/// samples).
pub fn speckle_log_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
) -> Result<SectionCenter, SectionReject> {
    speckle_fit(profile, prep, z).speckle
}

/// LP-S of a prepared section, with the centroid sums of the same pass.
pub fn speckle_fit(profile: &Profile, prep: &Prepared, z: &[f64]) -> SpeckleFit {
    let fail = |e| SpeckleFit {
        speckle: Err(e),
        fit: None,
        centroid: None,
    };
    // The peak and region of gray gravity, so that the fused default can
    // finish gray gravity from this pass's sums.
    let (p, zp) = match prep.peak(z) {
        Ok(peak) => peak,
        Err(e) => return fail(e),
    };
    let Some((lo, hi)) = contiguous_above(z, p, CUT_FRACTION * zp) else {
        return fail(SectionReject::BadFit);
    };
    let v = profile.values;
    let c = prep.center;
    // Integer-to-float conversions are avoided (running offsets): they
    // cost more than the sums.
    let mut uniform = ParabolaSums::default();
    let (mut g0, mut g1, mut x) = (0.0, 0.0, 0.0);
    let mut u = lo as f64 - c;
    let mut count = 0usize;
    for (i, &zi) in z.iter().enumerate().take(hi + 1).skip(lo) {
        x += 1.0;
        g0 += zi;
        g1 += zi * x;
        if !excluded_by_saturation_rule(v, i, profile.saturation) {
            let (u2, l) = (u * u, fast_ln(zi));
            uniform.add(1.0, u, u2, l);
            count += 1;
        }
        u += 1.0;
    }
    // The vertex must lie within the fitted region (its end samples are
    // above the cut, so never saturated runs).
    let (u_min, u_max) = (lo as f64 - c, hi as f64 - c);
    let centroid = Some(((lo, hi), (g0, g1), zp));
    if count < MIN_SAMPLES {
        return SpeckleFit {
            centroid,
            ..fail(SectionReject::TooFewUsable)
        };
    }
    let fit = uniform
        .gaussian()
        .filter(|g| g.center >= u_min && g.center <= u_max);
    let speckle = fit
        .map(|g| SectionCenter {
            center_px: profile.start_px as f64 + c + g.center,
            width_px: g.sigma,
            amplitude_gray: g.amplitude,
            used: count as u32,
            saturated_excluded: prep.excluded,
        })
        .ok_or(SectionReject::BadFit);
    SpeckleFit {
        speckle,
        fit,
        centroid,
    }
}

/// `ln x` for finite `x > 0` to ~1e-10 relative: `x = 2^k m` with
/// `m ∈ [√½, √2)` from the bits, `ln m = 2 atanh t = 2 (t + t³/3 + … + t⁹/9)`
/// with `t = (m − 1)/(m + 1)`, `|t| ≤ 0.172` (the next term, `2t¹¹/11`, is
/// below 3e-10). A quarter of the library `ln`'s cost, for the LP-S sums
/// (noise on `ln z` is ~1e-2 there). Non-positive or non-finite input
/// gives the library's answer.
#[inline]
pub fn fast_ln(x: f64) -> f64 {
    if !(x > 0.0 && x.is_finite() && x >= f64::MIN_POSITIVE) {
        return x.ln();
    }
    let bits = x.to_bits();
    let mut k = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        k += 1;
    }
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let series = t * (2.0 + t2 * (2.0 / 3.0 + t2 * (0.4 + t2 * (2.0 / 7.0 + t2 * (2.0 / 9.0)))));
    k as f64 * std::f64::consts::LN_2 + series
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_ln_matches_the_library() {
        let mut x = 1e-3;
        while x < 1e6 {
            let (f, l) = (fast_ln(x), x.ln());
            assert!((f - l).abs() < 1e-9 * l.abs().max(1.0), "{x}: {f} vs {l}");
            x *= 1.0137;
        }
        for x in [0.0, -1.0, f64::INFINITY, 1e-310] {
            let (f, l) = (fast_ln(x), x.ln());
            assert!(f == l || (f.is_nan() && l.is_nan()), "{x}");
        }
    }

    fn profile(center: f64, sigma: f64, peak: f64, gain: impl Fn(usize) -> f64) -> Vec<u16> {
        (0..61)
            .map(|i| {
                let d = i as f64 - center;
                let v =
                    20.0 + 0.3 * i as f64 + gain(i) * peak * (-d * d / (2.0 * sigma * sigma)).exp();
                v.round().clamp(0.0, 255.0) as u16
            })
            .collect()
    }

    #[test]
    fn sampled_gaussian_vertex() {
        // Rounding only: the dim samples near the 5 % cut (≈ 12 gray) have
        // a log error of up to 0.29/12; the centre moves < 0.02 px.
        for &(c, sigma, peak) in &[(30.2, 3.0, 400.0), (30.5, 2.0, 200.0), (29.9, 5.0, 300.0)] {
            let v = profile(c, sigma, peak, |_| 1.0);
            let r = speckle_log_center(&Profile {
                values: &v,
                start_px: 3,
                saturation: 255,
            })
            .unwrap();
            assert!((r.center_px - 3.0 - c).abs() < 0.02, "{c} {sigma}: {r:?}");
            assert!((r.width_px - sigma).abs() < 0.1 * sigma, "{r:?}");
        }
    }

    #[test]
    fn a_multiplicative_ramp_only_shifts_the_log_parabola_by_its_slope() {
        // A gain exp(κ u) multiplies the Gaussian: in the log domain it adds
        // κ u, which moves the vertex by exactly κ σ² (the estimator's
        // defining property: multiplicative = additive in ln).
        let (c, sigma, kappa) = (30.3, 3.0, 0.01);
        let v = profile(c, sigma, 150.0, |i| (kappa * (i as f64 - c)).exp());
        let r = speckle_log_center(&Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        })
        .unwrap();
        assert!(
            (r.center_px - (c + kappa * sigma * sigma)).abs() < 0.02,
            "{r:?}"
        );
    }

    #[test]
    fn flat_profile_is_rejected() {
        let v = vec![40u16; 25];
        let p = Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        };
        assert!(matches!(
            speckle_log_center(&p),
            Err(SectionReject::NoSignal)
        ));
    }
}
