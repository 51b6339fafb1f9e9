//! Baseline section centres for an honest comparison with IGCF.
//!
//! Both work on the same windows with the same linear background removal as
//! IGCF (see [`super::profile`]), so that the comparison measures the
//! centre estimators and nothing else. Neither is tuned down: each is the
//! careful textbook version.
//!
//! # Gray gravity (centroid)
//!
//! `y_c = Σ y_i z_i / Σ z_i` over the contiguous samples around the peak
//! with `z_i > 0.05 z_max` (Fisher & Naidu's classic comparison calls it
//! the centre of mass). The 5 % cut keeps background noise (whose lever
//! arm grows with distance) out while losing < 0.1 % of the stripe's light;
//! a saturated plateau's middle is the peak. A hard cut is not symmetric
//! about the true centre, which biases the centroid with the pixel phase
//! (up to 0.04 px on an untilted σ = 1.5 stripe), so the careful version
//! re-centres twice: the same width, symmetric about the current centre,
//! boundary pixels weighted by their overlap (a symmetric profile's
//! windowed centroid is then at its centre). Clipped or not, the result is
//! unbiased for a symmetric profile; its noise grows with the width.
//!
//! # Plain Gaussian fit
//!
//! Levenberg–Marquardt fit of `A exp(−(y−μ)²/2σ²)` to *every* sample of the
//! window, saturated ones included (the conventional fit the seed improves
//! on), started from the weighted log-parabola of the samples above 5 % of
//! the maximum. On a clipped profile the model is wrong (a flat top), which
//! costs accuracy; on an unclipped one it is the maximum-likelihood estimate
//! and uses more samples than IGCF's 5–9.

use super::gauss_fit::{log_parabola, refine_lm, GaussFit};
use super::profile::{round_index, with_signal, Prepared, Profile, SectionCenter, SectionReject};

/// Fraction of the peak below which samples are left out (gray gravity, the
/// Gaussian fit's start).
pub const CUT_FRACTION: f64 = 0.05;

/// The contiguous run `lo..=hi` of samples above `cut` around the peak
/// index `p`; `None` if it reaches a window end (the profile would be cut).
pub fn contiguous_above(z: &[f64], p: usize, cut: f64) -> Option<(usize, usize)> {
    let mut lo = p;
    while lo > 0 && z[lo - 1] > cut {
        lo -= 1;
    }
    let mut hi = p;
    while hi + 1 < z.len() && z[hi + 1] > cut {
        hi += 1;
    }
    (lo > 0 && hi + 1 < z.len()).then_some((lo, hi))
}

/// Gray-gravity (centroid) centre of one section.
pub fn gray_gravity_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| gray_gravity_prepared(profile, prep, z))
}

/// The gray-gravity centre of a section already prepared (`z` its
/// background-free samples).
pub fn gray_gravity_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
) -> Result<SectionCenter, SectionReject> {
    let (p, zmax) = prep.peak(z)?;
    // The stripe must not run into the window edge: the centroid would be cut.
    let (lo, hi) = contiguous_above(z, p, CUT_FRACTION * zmax).ok_or(SectionReject::BadFit)?;
    let (mut s0, mut s1) = (0.0, 0.0);
    for (k, &zk) in z[lo..=hi].iter().enumerate() {
        s0 += zk;
        s1 += zk * (k + 1) as f64;
    }
    gray_gravity_in(profile, z, (lo, hi), (s0, s1), zmax)
}

/// Gray gravity from the region `lo..=hi` above 5 % of the peak `zmax`
/// (the caller found it) and its first-pass sums `Σ z_i` and
/// `Σ z_i (i − lo + 1)`.
pub fn gray_gravity_in(
    profile: &Profile,
    z: &[f64],
    (lo, hi): (usize, usize),
    (s0, s1): (f64, f64),
    zmax: f64,
) -> Result<SectionCenter, SectionReject> {
    if lo == 0 || hi + 1 >= z.len() || s0.is_nan() || s0 <= 0.0 {
        return Err(SectionReject::BadFit);
    }
    // Indices relative to lo − 1 (the sums stay well conditioned); the
    // samples above the cut are zs[1..m−1].
    let zs = &z[lo - 1..=hi + 1];
    let m = zs.len();
    let (mut s0, mut s1) = (s0, s1);
    let mut mean = s1 / s0;
    // Re-centred passes over a window of the same width symmetric about the
    // current centre, the two boundary pixels weighted by their overlap:
    // removes the pixel-phase bias of a hard cut (up to 0.04 px at 0° tilt
    // otherwise). The window never leaves lo−1..=hi+1.
    let half = 0.5 * (m - 2) as f64;
    let top = (m - 1) as f64;
    let mut s2 = 0.0;
    for pass in 0..2 {
        let (a, b) = (mean - half, mean + half);
        let first = round_index(a.clamp(0.0, top));
        let last = round_index(b.clamp(0.0, top));
        let overlap = |k: usize| {
            let x = k as f64;
            ((x + 0.5).min(b) - (x - 0.5).max(a)).clamp(0.0, 1.0) * zs[k]
        };
        let w_first = overlap(first);
        let w_last = if last > first { overlap(last) } else { 0.0 };
        let (f, l) = (first as f64, last as f64);
        s0 = w_first + w_last;
        s1 = w_first * f + w_last * l;
        let inner = zs.get(first + 1..last).unwrap_or(&[]);
        let mut x = f;
        if pass == 0 {
            for &zk in inner {
                x += 1.0;
                s0 += zk;
                s1 += zk * x;
            }
        } else {
            // The last pass also gives the second moment (the width).
            s2 = w_first * f * f + w_last * l * l;
            for &zk in inner {
                x += 1.0;
                let zx = zk * x;
                s0 += zk;
                s1 += zx;
                s2 += zx * x;
            }
        }
        if s0 <= 0.0 {
            return Err(SectionReject::BadFit);
        }
        mean = s1 / s0;
    }
    let width_px = (s2 / s0 - mean * mean).max(0.0).sqrt();
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + mean + (lo - 1) as f64,
        width_px,
        amplitude_gray: zmax,
        used: (hi - lo + 1) as u32,
        saturated_excluded: 0,
    })
}

/// Plain Gaussian fit (no saturation rule) of one section.
pub fn plain_gaussian_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| plain_gaussian_prepared(profile, prep, z))
}

/// The plain Gaussian fit of a section already prepared (`z` its
/// background-free samples).
pub fn plain_gaussian_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
) -> Result<SectionCenter, SectionReject> {
    let (p, zmax) = prep.peak(z)?;
    let u: Vec<f64> = (0..z.len()).map(|i| i as f64 - p as f64).collect();
    let cut = CUT_FRACTION * zmax;
    let (us, zs): (Vec<f64>, Vec<f64>) = u
        .iter()
        .zip(z)
        .filter(|(_, &zi)| zi > cut)
        .map(|(&a, &b)| (a, b))
        .unzip();
    let start = log_parabola(&us, &zs).unwrap_or(GaussFit {
        amplitude: zmax,
        center: 0.0,
        sigma: 2.0,
        sigma_center: f64::INFINITY,
        rms: f64::INFINITY,
        converged: false,
    });
    let fit = refine_lm(&u, z, start, 30).ok_or(SectionReject::BadFit)?;
    let half = 0.5 * z.len() as f64;
    if fit.center.abs() > half || fit.sigma < 0.3 || fit.sigma > z.len() as f64 {
        return Err(SectionReject::BadFit);
    }
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + p as f64 + fit.center,
        width_px: fit.sigma,
        amplitude_gray: fit.amplitude,
        used: z.len() as u32,
        saturated_excluded: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::stripe::profile::sloped_gaussian_profile;

    fn profile(center: f64, sigma: f64, peak: f64, n: usize) -> Vec<u16> {
        sloped_gaussian_profile((15.0, 0.3), center, sigma, peak, n)
    }

    #[test]
    fn both_baselines_find_symmetric_centres() {
        // Rounding noise only (0.29 gray rms): sub-0.02 px for the fit. The
        // gray-gravity truncation at 5 % of the peak leaves one boundary
        // sample of z ≈ 0.05 peak at d ≈ 2.45σ unmatched on the other side:
        // a bias up to 0.05·2.45σ·peak / (√(2π)σ·peak) ≈ 0.05 px.
        for &(c, peak) in &[(20.3, 150.0), (20.5, 400.0), (19.9, 900.0)] {
            let v = profile(c, 2.5, peak, 41);
            let p = Profile {
                values: &v,
                start_px: 7,
                saturation: 255,
            };
            let g = gray_gravity_center(&p).unwrap();
            assert!((g.center_px - 7.0 - c).abs() < 0.05, "gg {c} {peak}: {g:?}");
            let f = plain_gaussian_center(&p).unwrap();
            assert!(
                (f.center_px - 7.0 - c).abs() < 0.02,
                "gauss {c} {peak}: {f:?}"
            );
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
        assert!(matches!(
            gray_gravity_center(&p),
            Err(SectionReject::NoSignal)
        ));
        assert!(matches!(
            plain_gaussian_center(&p),
            Err(SectionReject::NoSignal)
        ));
        let p = Profile {
            values: &v[..4],
            start_px: 0,
            saturation: 255,
        };
        assert_eq!(gray_gravity_center(&p), Err(SectionReject::TooShort));
    }
}
