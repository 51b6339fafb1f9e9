//! IGCF: the seed's Improved Gaussian Curve Fitting centre of one section.
//!
//! Seed 000, "Image Processing and Centerline Extraction via IGCF
//! Algorithm", step by step, as implemented here:
//!
//! 1. **Background.** Removed first (linear along the section, from both
//!    window ends, see [`super::profile`]); the seed's model
//!    `f(y) = A e^{−(y−y0)²/2σ²}` has no offset term, so it must be removed.
//! 2. **Saturation rule** (exactly as the seed states it): "if two or more
//!    consecutive saturated pixels are detected, all are excluded from the
//!    fit; if only one saturated pixel is found, it is included." A sample is
//!    excluded iff it equals the sensor maximum *and* a neighbour does too.
//!    A lone saturated sample is kept at its clipped value: the seed's choice
//!    (it is at most a little above the maximum, so the clipping error is
//!    small, and dropping it would leave a hole at the very top).
//! 3. **Coarse centre.** The middle of the longest saturated run if there is
//!    one (the clipped core is symmetric about the true centre), otherwise
//!    the brightest sample.
//! 4. **Window reduction to 5–9 samples.** Walking outwards from the coarse
//!    centre on both sides and skipping excluded samples, the nearest `k`
//!    usable samples per side are kept, `k = min(4, available left,
//!    available right)`, plus the centre sample if usable: 9 samples on an
//!    unsaturated stripe (centre ± 4), 8 flank samples on a saturated one.
//!    The same count on both sides keeps the selection balanced about the
//!    centre, so a model error (a profile that is not quite Gaussian) biases
//!    both sides alike. Fewer than 5 samples: the section is rejected.
//! 5. **Gaussian fit** of the selected samples: weighted log-parabola,
//!    refined by Levenberg–Marquardt ([`super::gauss_fit`] says why).
//! 6. **Quality flag**: the fitted centre must lie within the selected span
//!    and σ between 0.3 px and the window length, else the section is
//!    rejected (and never reaches the line fit).

use super::gauss_fit::{log_parabola, refine_lm, GaussFit};
use super::profile::{with_signal, Prepared, Profile, SectionCenter, SectionReject};

/// Largest number of samples per side in the reduced window (seed: 5–9 in all).
const MAX_PER_SIDE: usize = 4;

/// Whether sample `i` falls under the saturation rule (saturated, with a
/// saturated neighbour).
#[inline]
pub fn excluded_by_saturation_rule(values: &[u16], i: usize, saturation: u16) -> bool {
    values[i] == saturation
        && ((i > 0 && values[i - 1] == saturation)
            || (i + 1 < values.len() && values[i + 1] == saturation))
}

/// The seed's reduced window (step 4): the offsets `u_i = i − c` from the
/// coarse centre `c` and the background-free values `z_i` of the selected
/// samples, in `u` and `z` (at least 9 long); returns how many.
pub fn seed_window(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
    u_out: &mut [f64],
    z_out: &mut [f64],
) -> usize {
    let v = profile.values;
    let n = v.len();
    let c = prep.center;
    let usable = |i: usize| !excluded_by_saturation_rule(v, i, profile.saturation);
    // Nearest usable samples on each side of the coarse centre.
    let mut left = [0usize; MAX_PER_SIDE];
    let mut right = [0usize; MAX_PER_SIDE];
    let (mut nl, mut nr) = (0, 0);
    let centre_index = (c.fract() == 0.0).then_some(c as usize);
    let mut i = c.ceil() as i64 - 1;
    if centre_index.is_none() {
        i = c.floor() as i64;
    }
    while i >= 0 && nl < MAX_PER_SIDE {
        if usable(i as usize) {
            left[nl] = i as usize;
            nl += 1;
        }
        i -= 1;
    }
    let mut i = c.floor() as usize + 1;
    while i < n && nr < MAX_PER_SIDE {
        if usable(i) {
            right[nr] = i;
            nr += 1;
        }
        i += 1;
    }
    let k = nl.min(nr);
    let mut m = 0;
    let mut push = |idx: usize| {
        u_out[m] = idx as f64 - c;
        z_out[m] = z[idx];
        m += 1;
    };
    for &idx in left[..k].iter().rev() {
        push(idx);
    }
    if let Some(ci) = centre_index.filter(|&ci| usable(ci)) {
        push(ci);
    }
    for &idx in &right[..k] {
        push(idx);
    }
    m
}

/// The IGCF centre of one cross-section.
pub fn igcf_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| igcf_center_prepared(profile, prep, z))
}

/// The IGCF centre of a section already prepared (`z` its background-free
/// samples, see [`super::profile::prepare`]).
pub fn igcf_center_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
) -> Result<SectionCenter, SectionReject> {
    let mut u = [0.0f64; 2 * MAX_PER_SIDE + 1];
    let mut zs = [0.0f64; 2 * MAX_PER_SIDE + 1];
    let m = seed_window(profile, prep, z, &mut u, &mut zs);
    if m < 5 {
        return Err(SectionReject::TooFewUsable);
    }
    let fit = fit_selected(&u[..m], &zs[..m])?;
    check_fit(&fit, &u[..m])?;
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + prep.center + fit.center,
        width_px: fit.sigma,
        amplitude_gray: fit.amplitude,
        used: m as u32,
        saturated_excluded: prep.excluded,
    })
}

/// The quality flag (step 6): the centre within the fitted span, σ between
/// 0.3 px and four times the span.
pub fn check_fit(fit: &GaussFit, u: &[f64]) -> Result<(), SectionReject> {
    let (first, last) = (u[0], u[u.len() - 1]);
    let span = last - first;
    if fit.center < first || fit.center > last || fit.sigma < 0.3 || fit.sigma > span.max(1.0) * 4.0
    {
        return Err(SectionReject::BadFit);
    }
    Ok(())
}

/// The weighted log-parabola, or a crude start if it fails.
pub fn log_parabola_start(u: &[f64], z: &[f64]) -> GaussFit {
    log_parabola(u, z).unwrap_or_else(|| {
        let amp = z.iter().fold(1.0f64, |a, &b| a.max(b));
        GaussFit {
            amplitude: amp,
            center: 0.0,
            sigma: 0.5 * (u[u.len() - 1] - u[0]).max(1.0),
            sigma_center: f64::INFINITY,
            rms: f64::INFINITY,
            converged: false,
        }
    })
}

/// Log-parabola start, LM refinement.
fn fit_selected(u: &[f64], z: &[f64]) -> Result<GaussFit, SectionReject> {
    refine_lm(u, z, log_parabola_start(u, z), 2).ok_or(SectionReject::BadFit)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pixel-sampled Gaussian profile on a sloped background, clipped.
    fn profile(center: f64, sigma: f64, peak: f64, n: usize, sat: u16) -> Vec<u16> {
        (0..n)
            .map(|i| {
                let d = i as f64 - center;
                let v = 20.0 + 0.5 * i as f64 + peak * (-d * d / (2.0 * sigma * sigma)).exp();
                v.round().clamp(0.0, sat as f64) as u16
            })
            .collect()
    }

    #[test]
    fn saturation_rule_is_the_seeds() {
        let v = [10, 255, 20, 255, 255, 30, 255, 255, 255];
        let ex: Vec<bool> = (0..v.len())
            .map(|i| excluded_by_saturation_rule(&v, i, 255))
            .collect();
        // A lone saturated sample is kept; runs of 2 and 3 are excluded.
        assert_eq!(
            ex,
            [false, false, false, true, true, false, true, true, true]
        );
    }

    #[test]
    fn saturated_profile_centre_is_recovered() {
        // Peak 400 clipped at 255, σ = 3: |d| <= 2.85 saturated (6 samples),
        // the 8 flank samples fitted. Rounding to integers is noise of
        // 0.29 gray rms; the sub-pixel error it causes is below 0.01 px.
        for &c in &[20.0, 20.25, 20.5, 20.83] {
            let v = profile(c, 3.0, 400.0, 41, 255);
            let p = Profile {
                values: &v,
                start_px: 100,
                saturation: 255,
            };
            let r = igcf_center(&p).unwrap();
            assert!((r.center_px - 100.0 - c).abs() < 0.01, "{c}: {r:?}");
            assert!(r.saturated_excluded >= 5);
            assert_eq!(r.used, 8);
            assert!((r.width_px - 3.0).abs() < 0.05, "{r:?}");
        }
    }

    #[test]
    fn unsaturated_profile_uses_nine_samples() {
        let v = profile(15.4, 2.0, 150.0, 31, 255);
        let r = igcf_center(&Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        })
        .unwrap();
        assert_eq!(r.used, 9);
        assert!((r.center_px - 15.4).abs() < 0.01, "{r:?}");
    }

    proptest::proptest! {
        #[test]
        fn excluded_count_matches_a_naive_reference(v in proptest::collection::vec(proptest::sample::select(vec![0u16, 100, 254, 255]), 7..40)) {
            // Naive: mark every sample of a saturated run of length >= 2.
            let naive = (0..v.len()).filter(|&i| excluded_by_saturation_rule(&v, i, 255)).count() as u32;
            let z: Vec<f64> = v.iter().map(|&x| x as f64).collect();
            let (c, excluded, _) = crate::pipeline::stripe::profile::coarse_center(&v, &z, 255);
            proptest::prop_assert_eq!(excluded, naive);
            proptest::prop_assert!(c >= 0.0 && c <= (v.len() - 1) as f64);
        }

        #[test]
        fn random_clipped_gaussians_are_centred(center in 29.0f64..31.0, sigma in 1.5f64..5.0, peak in 120.0f64..400.0) {
            // Noise-free apart from rounding (0.29 gray rms), in a window of
            // ±30 px (≥ 6σ, as the sections use). The worst case is a wide,
            // dim, unsaturated stripe: 9 samples then cover only the top
            // (±0.85σ at σ = 4.7), where the centre's sensitivity is
            // 0.29/sqrt(A² Σu²/σ⁴) ≈ 0.006 px, ~0.01 px with the amplitude
            // and width correlated: 0.03 px is 3 of those.
            let v = profile(center, sigma, peak, 61, 255);
            let r = igcf_center(&Profile { values: &v, start_px: 0, saturation: 255 }).unwrap();
            proptest::prop_assert!((r.center_px - center).abs() < 0.03, "{:?}", r);
        }
    }

    #[test]
    fn empty_and_flat_profiles_are_rejected() {
        let flat = vec![30u16; 21];
        let p = Profile {
            values: &flat,
            start_px: 0,
            saturation: 255,
        };
        assert!(matches!(igcf_center(&p), Err(SectionReject::NoSignal)));
        let white = vec![255u16; 21];
        let p = Profile {
            values: &white,
            start_px: 0,
            saturation: 255,
        };
        assert_eq!(igcf_center(&p), Err(SectionReject::NoSignal));
        let short = [1u16, 2, 3];
        let p = Profile {
            values: &short,
            start_px: 0,
            saturation: 255,
        };
        assert_eq!(igcf_center(&p), Err(SectionReject::TooShort));
    }
}
