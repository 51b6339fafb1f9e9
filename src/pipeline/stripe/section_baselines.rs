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
use super::igcf::{coarse_center, prepare, Prepared};
use super::profile::{estimate_background, Profile, SectionCenter, SectionReject};

/// Fraction of the peak below which samples are left out (gray gravity, the
/// Gaussian fit's start).
const CUT_FRACTION: f64 = 0.05;

/// The background-free samples and the peak index (the middle of the
/// longest saturated run, else the maximum).
fn background_free(profile: &Profile) -> Result<(Vec<f64>, usize), SectionReject> {
    let v = profile.values;
    if v.len() < 7 {
        return Err(SectionReject::TooShort);
    }
    let bg = estimate_background(v).ok_or(SectionReject::TooShort)?;
    let (c, _, _) = coarse_center(v, &bg, profile.saturation);
    let z = v
        .iter()
        .enumerate()
        .map(|(i, &x)| x as f64 - bg.at(i))
        .collect();
    Ok((z, c.round() as usize))
}

/// Gray-gravity (centroid) centre of one section (no allocation: it runs
/// in the default method's inner loop).
pub fn gray_gravity_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    gray_gravity_prepared(profile, &prepare(profile)?)
}

/// The gray-gravity centre of a section already [`prepare`]d.
pub fn gray_gravity_prepared(
    profile: &Profile,
    prep: &Prepared,
) -> Result<SectionCenter, SectionReject> {
    let v = profile.values;
    let bg = prep.bg;
    let p = prep.center.round() as usize;
    let z = |i: usize| v[i] as f64 - bg.at(i);
    let zmax = z(p);
    if zmax <= 0.0 {
        return Err(SectionReject::NoSignal);
    }
    let cut = CUT_FRACTION * zmax;
    let mut lo = p;
    while lo > 0 && z(lo - 1) > cut {
        lo -= 1;
    }
    let mut hi = p;
    while hi + 1 < v.len() && z(hi + 1) > cut {
        hi += 1;
    }
    if lo == 0 || hi + 1 == v.len() {
        // The stripe runs into the window edge: the centroid would be cut.
        return Err(SectionReject::BadFit);
    }
    // The background-free samples of lo-1..=hi+1 (the re-centred window
    // never leaves that range), on the stack for the usual widths.
    let (base, m) = (lo - 1, hi - lo + 3);
    let mut stack = [0.0f64; 64];
    let mut heap = Vec::new();
    let zs: &mut [f64] = if m <= 64 {
        &mut stack[..m]
    } else {
        heap.resize(m, 0.0);
        &mut heap
    };
    for (k, zk) in zs.iter_mut().enumerate() {
        *zk = z(base + k);
    }
    // First pass: the plain centroid of the samples above the cut.
    let (mut s0, mut s1) = (0.0, 0.0);
    for (k, &zk) in zs.iter().enumerate().take(m - 1).skip(1) {
        s0 += zk;
        s1 += zk * k as f64;
    }
    let mut mean = s1 / s0;
    // Re-centred passes over a window of the same width symmetric about the
    // current centre, the two boundary pixels weighted by their overlap:
    // removes the pixel-phase bias of a hard cut (up to 0.04 px at 0° tilt
    // otherwise).
    let half = 0.5 * (m - 2) as f64;
    let mut s2 = 0.0;
    for pass in 0..2 {
        let (a, b) = (mean - half, mean + half);
        let first = a.round().clamp(0.0, (m - 1) as f64) as usize;
        let last = b.round().clamp(0.0, (m - 1) as f64) as usize;
        (s0, s1, s2) = (0.0, 0.0, 0.0);
        for (k, &zk) in zs.iter().enumerate().take(last + 1).skip(first) {
            let x = k as f64;
            let w = if k == first || k == last {
                ((x + 0.5).min(b) - (x - 0.5).max(a)).clamp(0.0, 1.0) * zk
            } else {
                zk
            };
            s0 += w;
            s1 += w * x;
            if pass == 1 {
                s2 += w * x * x;
            }
        }
        if s0 <= 0.0 {
            return Err(SectionReject::BadFit);
        }
        mean = s1 / s0;
    }
    let width_px = (s2 / s0 - mean * mean).max(0.0).sqrt();
    let mean = mean + base as f64;
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + mean,
        width_px,
        amplitude_gray: zmax,
        used: (hi - lo + 1) as u32,
        saturated_excluded: 0,
    })
}

/// Plain Gaussian fit (no saturation rule) of one section.
pub fn plain_gaussian_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    let (z, p) = background_free(profile)?;
    let zmax = z[p];
    if zmax <= 0.0 {
        return Err(SectionReject::NoSignal);
    }
    let u: Vec<f64> = (0..z.len()).map(|i| i as f64 - p as f64).collect();
    let cut = CUT_FRACTION * zmax;
    let (us, zs): (Vec<f64>, Vec<f64>) = u
        .iter()
        .zip(&z)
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
    let fit = refine_lm(&u, &z, start, 30).ok_or(SectionReject::BadFit)?;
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

    fn profile(center: f64, sigma: f64, peak: f64, n: usize) -> Vec<u16> {
        (0..n)
            .map(|i| {
                let d = i as f64 - center;
                let v = 15.0 + 0.3 * i as f64 + peak * (-d * d / (2.0 * sigma * sigma)).exp();
                v.round().clamp(0.0, 255.0) as u16
            })
            .collect()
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
        assert!(gray_gravity_center(&p).is_err());
        assert!(plain_gaussian_center(&p).is_err());
        let p = Profile {
            values: &v[..4],
            start_px: 0,
            saturation: 255,
        };
        assert_eq!(gray_gravity_center(&p), Err(SectionReject::TooShort));
    }
}
