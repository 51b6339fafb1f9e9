//! Three-point log-parabola ("Gaussian approximation"): a baseline.
//!
//! The classic sub-pixel peak estimator of laser-stripe scanners (Naidu &
//! Fisher, "A comparative analysis of algorithms for determining the peak
//! position of a stripe to sub-pixel accuracy", BMVC 1991, their
//! "Gaussian approximation"): the logarithm of a sampled Gaussian is a
//! parabola, so three samples around the maximum `p` determine it, and
//! its vertex is
//!
//! ```text
//! δ = (ln z_{p−1} − ln z_{p+1}) / (2 (ln z_{p−1} − 2 ln z_p + ln z_{p+1})),   centre = p + δ
//! ```
//!
//! with `z` the background-free profile (the same linear background as
//! every other method, [`super::profile`]). Exact for a noise-free sampled
//! Gaussian; on a clipped one the three samples around the maximum lie on
//! the flat top, which is the case the comparison has to show.
//!
//! The peak `p` is the same as for gray gravity: the middle of the longest
//! saturated run, else the brightest sample. Where the three samples are
//! equal (a plateau of three or more) the parabola is flat and its vertex
//! undefined; the plateau's middle, the limit of the formula for a
//! symmetric plateau, is returned. For a plateau of two, `p` is one of its
//! samples and the formula gives the middle itself (δ ≈ ∓½). Nothing in the
//! method is weakened: it is the textbook estimator, carefully guarded.

use super::profile::{with_signal, Prepared, Profile, SectionCenter, SectionReject};

/// The log-parabola centre of one section.
pub fn log_parabola_center(profile: &Profile) -> Result<SectionCenter, SectionReject> {
    with_signal(profile, |prep, z| log_parabola_prepared(profile, prep, z))
}

/// The log-parabola centre of a section already prepared (`z` its
/// background-free samples).
pub fn log_parabola_prepared(
    profile: &Profile,
    prep: &Prepared,
    z: &[f64],
) -> Result<SectionCenter, SectionReject> {
    let p = prep.center.round() as usize;
    if p == 0 || p + 1 >= z.len() {
        return Err(SectionReject::BadFit);
    }
    let (zl, z0, zr) = (z[p - 1], z[p], z[p + 1]);
    if zl <= 0.0 || z0 <= 0.0 || zr <= 0.0 {
        return Err(SectionReject::NoSignal);
    }
    let (ll, l0, lr) = (zl.ln(), z0.ln(), zr.ln());
    let curvature = ll - 2.0 * l0 + lr;
    let sat = profile.saturation;
    let v = profile.values;
    let center = if v[p - 1] == sat && v[p] == sat && v[p + 1] == sat {
        // A plateau (flat up to the background slope): the vertex of a
        // flat parabola is its middle.
        prep.center
    } else if curvature < 0.0 {
        let delta = (ll - lr) / (2.0 * curvature);
        if delta.abs() > 1.0 {
            return Err(SectionReject::BadFit);
        }
        p as f64 + delta
    } else {
        // Not a maximum (noise on a dim or flat profile).
        return Err(SectionReject::BadFit);
    };
    let width_px = if curvature < 0.0 {
        (-1.0 / curvature).sqrt()
    } else {
        f64::INFINITY
    };
    Ok(SectionCenter {
        center_px: profile.start_px as f64 + center,
        width_px,
        amplitude_gray: z0,
        used: 3,
        saturated_excluded: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampled(center: f64, sigma: f64, peak: f64, n: usize, sat: f64) -> Vec<u16> {
        (0..n)
            .map(|i| {
                let d = i as f64 - center;
                (30.0 + peak * (-d * d / (2.0 * sigma * sigma)).exp())
                    .min(sat)
                    .round() as u16
            })
            .collect()
    }

    #[test]
    fn unsaturated_gaussian_vertex() {
        // Rounding to integers (0.29 gray rms) on a 150-gray peak: the
        // three-point estimate moves by ~0.29·√2/(150·2/σ²·…) < 0.01 px.
        for &c in &[20.0, 20.2, 20.5, 20.8] {
            let v = sampled(c, 2.0, 150.0, 41, 1e9);
            let r = log_parabola_center(&Profile {
                values: &v,
                start_px: 5,
                saturation: 255,
            })
            .unwrap();
            assert!((r.center_px - 5.0 - c).abs() < 0.01, "{c}: {r:?}");
            assert!((r.width_px - 2.0).abs() < 0.1, "{r:?}");
        }
    }

    #[test]
    fn saturated_plateau_gives_its_middle() {
        // Peak 400 clipped at 255 (225 above the background): the flat top
        // is the method's weakness; the result is the plateau's middle.
        let v = sampled(20.3, 3.0, 400.0, 41, 255.0);
        let r = log_parabola_center(&Profile {
            values: &v,
            start_px: 0,
            saturation: 255,
        })
        .unwrap();
        let sat: Vec<usize> = (0..v.len()).filter(|&i| v[i] == 255).collect();
        let middle = 0.5 * (sat[0] + sat[sat.len() - 1]) as f64;
        assert!((r.center_px - middle).abs() < 1e-12, "{r:?} {sat:?}");
    }

    #[test]
    fn flat_and_dark_profiles_are_rejected() {
        let flat = vec![40u16; 25];
        let p = Profile {
            values: &flat,
            start_px: 0,
            saturation: 255,
        };
        assert!(matches!(
            log_parabola_center(&p),
            Err(SectionReject::NoSignal)
        ));
        let short = [1u16, 2, 3];
        let p = Profile {
            values: &short,
            start_px: 0,
            saturation: 255,
        };
        assert_eq!(log_parabola_center(&p), Err(SectionReject::TooShort));
    }
}
