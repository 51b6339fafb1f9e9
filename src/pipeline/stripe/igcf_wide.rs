//! IGCF-W: IGCF with the fit extended over the whole usable flank, the
//! first estimator of the default method ([`super::igcf_fused`]).
//!
//! The seed's IGCF ([`super::igcf`]) fits the Gaussian to the 5–9 samples
//! nearest the coarse centre. That is the whole stripe at σ = 1.5 px, but a
//! σ = 5 px stripe, or an unsaturated one whose 9 samples cover only its
//! top, has much more flank with information on the centre: a sample at
//! offset `d` adds `(A d/σ² · e^{−d²/2σ²})² / σ_n²` to the centre's Fisher
//! information, which is still a third of its maximum at `d = 2σ`. IGCF-W
//! therefore
//!
//! 1. starts exactly like IGCF (the seed's saturation rule, the reduced
//!    window, the weighted log-parabola of [`super::gauss_fit`]), giving
//!    `(A₀, μ₀, σ₀)`;
//! 2. takes every sample the saturation rule keeps within
//!    `|i − c − μ₀| ≤ 3.5 σ₀ + ½` (a window symmetric about the stripe, so
//!    that a profile that is not quite Gaussian biases both sides alike;
//!    beyond 3.5σ a sample carries less than 0.1 % of the information of
//!    the steepest one);
//! 3. refines `(A, μ, σ)` on them by Levenberg–Marquardt, the maximum
//!    likelihood estimate for the additive sensor noise.
//!
//! Measured on rendered sections (phase-averaged noise variance of the
//! centre relative to IGCF): equal at σ = 1.5 px, −2 % at σ = 3 px, −15 %
//! at σ = 5 px and −22 % on the unsaturated σ = 3 px stripe. It keeps
//! IGCF's unbiasedness at every pixel phase (the untilted study in the
//! `accuracy` test module).

use super::gauss_fit::refine_lm;
use super::igcf::{check_fit, excluded_by_saturation_rule, log_parabola_start, seed_window};
use super::profile::{with_signal, Prepared, Profile, SectionCenter, SectionReject, STACK_SAMPLES};

/// Half-width of the extended window in units of the start's σ.
pub const REACH_SIGMAS: f64 = 3.5;

/// Levenberg–Marquardt iterations on the extended window: the start is the
/// log-parabola of the seed window, within a few hundredths of a pixel, so
/// two Gauss–Newton steps reach the minimum to far below the noise.
const LM_ITERATIONS: u32 = 2;

/// The IGCF-W centre of one section.
pub fn igcf_wide_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| igcf_wide_prepared(profile, prep, z))
}

/// The IGCF-W centre of a section already prepared (`z` its
/// background-free samples).
pub fn igcf_wide_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
) -> Result<SectionCenter, SectionReject> {
    let mut u = [0.0f64; STACK_SAMPLES];
    let mut zs = [0.0f64; STACK_SAMPLES];
    let m = seed_window(profile, prep, z, &mut u, &mut zs);
    if m < 5 {
        return Err(SectionReject::TooFewUsable);
    }
    let start = log_parabola_start(&u[..m], &zs[..m]);
    let c = prep.center;
    let v = profile.values;
    let n = v.len();
    let (mu, sigma) = if start.sigma.is_finite() && start.center.abs() < n as f64 {
        (start.center, start.sigma.clamp(0.3, n as f64))
    } else {
        return Err(SectionReject::BadFit);
    };
    let reach = REACH_SIGMAS * sigma + 0.5;
    let first = (c + mu - reach).ceil().max(0.0) as usize;
    let last = ((c + mu + reach).floor() as usize).min(n - 1);
    let mut m = 0;
    let mut heap_u = Vec::new();
    let mut heap_z = Vec::new();
    let span = last.saturating_sub(first) + 1;
    let (u, zs): (&mut [f64], &mut [f64]) = if span <= STACK_SAMPLES {
        (&mut u[..], &mut zs[..])
    } else {
        heap_u.resize(span, 0.0);
        heap_z.resize(span, 0.0);
        (&mut heap_u[..], &mut heap_z[..])
    };
    for (i, &zi) in z.iter().enumerate().take(last + 1).skip(first) {
        if !excluded_by_saturation_rule(v, i, profile.saturation) {
            u[m] = i as f64 - c;
            zs[m] = zi;
            m += 1;
        }
    }
    if m < 5 {
        return Err(SectionReject::TooFewUsable);
    }
    let fit = refine_lm(&u[..m], &zs[..m], start, LM_ITERATIONS).ok_or(SectionReject::BadFit)?;
    check_fit(&fit, &u[..m])?;
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + c + fit.center,
        width_px: fit.sigma,
        amplitude_gray: fit.amplitude,
        used: m as u32,
        saturated_excluded: prep.excluded,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(center: f64, sigma: f64, peak: f64, n: usize) -> Vec<u16> {
        (0..n)
            .map(|i| {
                let d = i as f64 - center;
                let v = 20.0 + 0.4 * i as f64 + peak * (-d * d / (2.0 * sigma * sigma)).exp();
                v.round().clamp(0.0, 255.0) as u16
            })
            .collect()
    }

    #[test]
    fn wide_and_unsaturated_stripes_use_the_whole_flank() {
        // σ = 5 clipped: 3.5σ each side minus the saturated core; the seed
        // would use 8 samples. Rounding noise only: < 0.01 px.
        for &(c, sigma, peak) in &[(40.3, 5.0, 400.0), (40.5, 3.0, 200.0), (40.0, 1.5, 300.0)] {
            let v = profile(c, sigma, peak, 81);
            let p = Profile {
                values: &v,
                start_px: 10,
                saturation: 255,
            };
            let r = igcf_wide_center(&p).unwrap();
            assert!((r.center_px - 10.0 - c).abs() < 0.01, "{c} {sigma}: {r:?}");
            assert!((r.width_px - sigma).abs() < 0.05 * sigma, "{r:?}");
            let expect = (2.0 * REACH_SIGMAS * sigma) as u32 - r.saturated_excluded;
            assert!(r.used + 2 >= expect && r.used <= expect + 2, "{r:?}");
        }
    }

    #[test]
    fn flat_profile_is_rejected() {
        let v = vec![40u16; 25];
        let p = Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        };
        assert!(igcf_wide_center(&p).is_err());
    }
}
