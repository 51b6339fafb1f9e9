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
//! 1. starts like IGCF, from the weighted log-parabola (Guo's `z²`
//!    weights, see [`super::gauss_fit`]) of the seed's reduced window and
//!    saturation rule, or from a start the caller has (the fused default
//!    passes the previous section's fit), giving `(A₀, μ₀, σ₀)`;
//! 2. takes every sample the saturation rule keeps within
//!    `|i − c − μ₀| ≤ 2.5 σ₀ + ½` (a window symmetric about the stripe, so
//!    that a profile that is not quite Gaussian biases both sides alike;
//!    beyond 2.5σ a sample carries less than 1 % of the centre information
//!    of the steepest one, all of them together 0.6 %);
//! 3. refines `(A, μ, σ)` on them by Levenberg–Marquardt, the maximum
//!    likelihood estimate for the additive sensor noise.
//!
//! Measured on rendered sections (phase-averaged noise variance of the
//! centre relative to IGCF): equal at σ = 1.5 px, −2 % at σ = 3 px, −15 %
//! at σ = 5 px and −22 % on the unsaturated σ = 3 px stripe. It keeps
//! IGCF's unbiasedness at every pixel phase (the untilted study in the
//! `accuracy_tests` module).

use super::gauss_fit::GaussFit;
use super::grid_lm::refine_lm_grid;
use super::igcf::{check_fit, excluded_by_saturation_rule, log_parabola_start, seed_window};
use super::profile::{with_signal, Prepared, Profile, SectionCenter, SectionReject, STACK_SAMPLES};

/// Half-width of the extended window in units of the start's σ: beyond
/// 2.5σ a sample carries less than 1 % of the centre information of the
/// steepest one, and all of them together 0.6 % of the total.
pub const REACH_SIGMAS: f64 = 2.5;

/// Levenberg–Marquardt steps on the extended window. From the seed
/// window's weighted log-parabola, or the previous section's fit (the fused
/// default), the start is within a few hundredths of a pixel; Gauss–Newton
/// converges quadratically from there, and the loop stops as soon as a
/// step is below [`super::grid_lm::CONVERGED_PX`].
const LM_ITERATIONS: u32 = 3;

/// The IGCF-W centre of one section.
pub fn igcf_wide_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| {
        igcf_wide_prepared(profile, prep, z, None)
    })
}

/// The IGCF-W centre of a section already prepared (`z` its
/// background-free samples), started from `start` (a Gaussian close to
/// this section's, centre relative to the coarse centre) or, without one,
/// from the seed window's log-parabola.
pub fn igcf_wide_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
    start: Option<GaussFit>,
) -> Result<SectionCenter, SectionReject> {
    let c = prep.center;
    let v = profile.values;
    let n = v.len();
    let start = match start {
        Some(s) if s.sigma.is_finite() && s.sigma > 0.3 && s.amplitude.is_finite() => s,
        _ => {
            let mut u = [0.0f64; 9];
            let mut zs = [0.0f64; 9];
            let m = seed_window(profile, prep, z, &mut u, &mut zs);
            if m < 5 {
                return Err(SectionReject::TooFewUsable);
            }
            log_parabola_start(&u[..m], &zs[..m])
        }
    };
    if !(start.sigma.is_finite() && start.center.abs() < n as f64) {
        return Err(SectionReject::BadFit);
    }
    let sigma = start.sigma.clamp(0.3, n as f64);
    let reach = REACH_SIGMAS * sigma + 0.5;
    let mid = c + start.center;
    let mut first = (mid - reach).ceil().max(0.0) as usize;
    let mut last = ((mid + reach).max(0.0) as usize).min(n - 1);
    first = first.min(last);
    // At least the seed window: four usable samples on each side of the
    // centre (a narrow stripe with a wide saturated core has few within
    // 2.5σ; IGCF's far flank samples are what stabilises its fit). The
    // mask is built once; the window is widened only when a side is short
    // (the saturation rule tested once per sample: it is a third of the
    // cost of this function otherwise).
    let usable = |i: usize| !excluded_by_saturation_rule(v, i, profile.saturation);
    let side = |i: usize| (i as f64) < mid;
    let on_side = |i: usize, below: bool| side(i) == below && (i as f64) != mid;
    let (mut left, mut right) = (0usize, 0usize);
    let mut stack = [false; STACK_SAMPLES];
    let mut heap = Vec::new();
    let mut fill = |first: usize, mask: &mut [bool]| {
        for (k, m) in mask.iter_mut().enumerate() {
            let i = first + k;
            *m = usable(i);
            left += (*m && on_side(i, true)) as usize;
            right += (*m && on_side(i, false)) as usize;
        }
    };
    let span = last - first + 1;
    if span <= STACK_SAMPLES {
        fill(first, &mut stack[..span]);
    } else {
        heap.resize(span, false);
        fill(first, &mut heap);
    }
    if left < 4 || right < 4 {
        while left < 4 && first > 0 {
            first -= 1;
            left += usable(first) as usize;
        }
        while right < 4 && last + 1 < n {
            last += 1;
            right += usable(last) as usize;
        }
        let span = last - first + 1;
        heap.clear();
        heap.extend((first..=last).map(usable));
        if span <= STACK_SAMPLES {
            stack[..span].copy_from_slice(&heap);
            heap.clear();
        }
    }
    if last < first + 4 {
        return Err(SectionReject::TooFewUsable);
    }
    let span = last - first + 1;
    let mask: &[bool] = if heap.is_empty() {
        &stack[..span]
    } else {
        &heap
    };
    let used = mask.iter().filter(|&&m| m).count();
    if used < 5 {
        return Err(SectionReject::TooFewUsable);
    }
    let fit =
        refine_lm_grid(z, mask, first, c, start, LM_ITERATIONS).ok_or(SectionReject::BadFit)?;
    check_fit(&fit, &[first as f64 - c, last as f64 - c])?;
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + c + fit.center,
        width_px: fit.sigma,
        amplitude_gray: fit.amplitude,
        used: used as u32,
        saturated_excluded: prep.excluded,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(center: f64, sigma: f64, peak: f64, n: usize) -> Vec<u16> {
        crate::pipeline::stripe::profile::sloped_gaussian_profile(
            (20.0, 0.4),
            center,
            sigma,
            peak,
            n,
        )
    }

    #[test]
    fn wide_and_unsaturated_stripes_use_the_whole_flank() {
        // σ = 5 clipped: 3.5σ each side minus the saturated core; the seed
        // would use 8 samples. Rounding noise only: < 0.01 px.
        for &(c, sigma, peak) in &[(40.3, 5.0, 400.0), (40.5, 3.0, 200.0), (40.0, 1.5, 300.0)] {
            // (σ = 1.5 px keeps the seed's four samples per side: fewer lie
            // within 2.5σ of a stripe with a saturated core.)
            let v = profile(c, sigma, peak, 81);
            let p = Profile {
                values: &v,
                start_px: 10,
                saturation: 255,
            };
            let r = igcf_wide_center(&p).unwrap();
            assert!((r.center_px - 10.0 - c).abs() < 0.01, "{c} {sigma}: {r:?}");
            assert!((r.width_px - sigma).abs() < 0.05 * sigma, "{r:?}");
            let expect = ((2.0 * REACH_SIGMAS * sigma) as u32 - r.saturated_excluded).max(8);
            assert!(r.used + 2 >= expect && r.used <= expect + 2, "{r:?}");
        }
    }

    #[test]
    fn narrow_stripe_with_a_wide_core_keeps_four_samples_per_side() {
        // σ = 1.5, peak 400, centred between two pixels: a plateau of four
        // saturated samples and only two usable ones per side within 2.5σ.
        let v = profile(20.5, 1.5, 400.0, 41);
        let r = igcf_wide_center(&Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        })
        .unwrap();
        assert!((r.center_px - 20.5).abs() < 0.01, "{r:?}");
        assert!(r.used >= 8, "{r:?}");
    }

    #[test]
    fn flat_profile_is_rejected() {
        let v = vec![40u16; 25];
        let p = Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        };
        assert!(matches!(igcf_wide_center(&p), Err(SectionReject::NoSignal)));
    }
}
