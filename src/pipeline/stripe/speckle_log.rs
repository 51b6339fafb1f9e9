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

use super::igcf::excluded_by_saturation_rule;
use super::profile::{with_signal, Prepared, Profile, SectionCenter, SectionReject};
use super::section_baselines::{contiguous_above, CUT_FRACTION};

/// Fewest samples for the three-parameter fit (one degree of freedom left).
const MIN_SAMPLES: usize = 4;

/// The LP-S centre of one section.
pub fn speckle_log_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| speckle_log_prepared(profile, prep, z))
}

/// The LP-S centre of a section already prepared (`z` its background-free
/// samples).
pub fn speckle_log_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
) -> Result<SectionCenter, SectionReject> {
    let p = prep.center.round() as usize;
    let zp = z[p].max(prep.zmax);
    if zp <= 0.0 {
        return Err(SectionReject::NoSignal);
    }
    let (lo, hi) = contiguous_above(z, p, CUT_FRACTION * zp).ok_or(SectionReject::BadFit)?;
    let v = profile.values;
    let c = prep.center;
    // Normal equations of Σ (ln z − a − b u − c₂ u²)², u = i − c.
    let (mut s0, mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut t0, mut t1, mut t2) = (0.0, 0.0, 0.0);
    let (mut count, mut u_min, mut u_max) = (0usize, f64::INFINITY, f64::NEG_INFINITY);
    for (i, &zi) in z.iter().enumerate().take(hi + 1).skip(lo) {
        if excluded_by_saturation_rule(v, i, profile.saturation) {
            continue;
        }
        let u = i as f64 - c;
        let (u2, l) = (u * u, zi.ln());
        s0 += 1.0;
        s1 += u;
        s2 += u2;
        s3 += u2 * u;
        s4 += u2 * u2;
        t0 += l;
        t1 += l * u;
        t2 += l * u2;
        count += 1;
        u_min = u_min.min(u);
        u_max = u_max.max(u);
    }
    if count < MIN_SAMPLES {
        return Err(SectionReject::TooFewUsable);
    }
    // Cramer's rule on [[s0 s1 s2] [s1 s2 s3] [s2 s3 s4]] (a, b, c₂) = (t0, t1, t2).
    let det = s0 * (s2 * s4 - s3 * s3) - s1 * (s1 * s4 - s3 * s2) + s2 * (s1 * s3 - s2 * s2);
    if det.is_nan() || det.abs() <= 1e-12 * s0 * s2 * s4 {
        return Err(SectionReject::BadFit);
    }
    let b = (s0 * (t1 * s4 - s3 * t2) - t0 * (s1 * s4 - s3 * s2) + s2 * (s1 * t2 - t1 * s2)) / det;
    let c2 = (s0 * (s2 * t2 - t1 * s3) - s1 * (s1 * t2 - t1 * s2) + t0 * (s1 * s3 - s2 * s2)) / det;
    if c2.is_nan() || c2 >= 0.0 {
        return Err(SectionReject::BadFit);
    }
    let mu = -b / (2.0 * c2);
    if !(mu >= u_min && mu <= u_max) {
        return Err(SectionReject::BadFit);
    }
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + c + mu,
        width_px: (-0.5 / c2).sqrt(),
        amplitude_gray: prep.zmax,
        used: count as u32,
        saturated_excluded: prep.excluded,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(speckle_log_center(&p).is_err());
    }
}
