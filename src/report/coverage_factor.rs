//! The coverage factor k of an expanded uncertainty from the effective
//! degrees of freedom (GUM, JCGM 100:2008, Annex G).
//!
//! # Model
//!
//! With the combined standard uncertainty u_c and ν_eff effective degrees
//! of freedom, (y − Y)/u_c is taken as Student-t distributed with ν_eff
//! degrees of freedom (GUM G.3.2, G.4.1), and the expanded uncertainty
//! U = k u_c uses k = t_p(ν_eff), the two-sided quantile for the coverage
//! probability p. poselab states p = 95.45 %: precisely
//! p = erf(√2) = 0.954 499 736…, the probability of ±2σ of a normal
//! distribution, so that k = 2 exactly for ν_eff → ∞ (GUM G.6.6: "k = 2
//! for large ν_eff") and k → t_p(ν) as in GUM Table G.2 (ν = 10: 2.28,
//! ν = 20: 2.13, ν = 50: 2.05).
//!
//! GUM G.4.1 note 1: a non-integer ν_eff is truncated to the next lower
//! integer before the table is read; so is it here.
//!
//! # Computation
//!
//! The t distribution's CDF through the regularised incomplete beta
//! function, P(|T| ≤ t) = 1 − I_{ν/(ν+t²)}(ν/2, 1/2), evaluated by its
//! continued fraction (Lentz's method, Numerical Recipes §6.4), with
//! ln Γ by the Lanczos approximation (g = 7, n = 9; relative error
//! < 1e-15). The quantile is found by bisection on [1, 1000] (t_p(1) is
//! 13.97 for p = 95.45 %), to 1e-12.

use super::ReportError;

/// The coverage probability of every expanded uncertainty poselab states:
/// erf(√2) (95.45 %, ±2σ of a normal distribution).
pub const COVERAGE_PROBABILITY: f64 = 0.954_499_736_103_641_6;

/// ν_eff above which k is 2.00 to the two decimals a certificate prints
/// (t_p(10⁶) − 2 < 1e-5); the infinite limit is exactly 2.
const LARGE_DOF: f64 = 1.0e6;

/// The coverage factor k = t_p(⌊ν_eff⌋) for [`COVERAGE_PROBABILITY`];
/// `None` (infinite degrees of freedom) gives 2.
pub fn coverage_factor(effective_dof: Option<f64>) -> Result<f64, ReportError> {
    let Some(nu) = effective_dof else {
        return Ok(2.0);
    };
    if nu < 1.0 || nu.is_nan() {
        return Err(ReportError::Budget(format!(
            "effective degrees of freedom {nu}: at least 1 is needed for a coverage factor"
        )));
    }
    if nu >= LARGE_DOF {
        return Ok(2.0);
    }
    Ok(t_quantile_two_sided(nu.floor(), COVERAGE_PROBABILITY))
}

/// The t value with P(|T| ≤ t) = p for ν degrees of freedom (ν ≥ 1).
fn t_quantile_two_sided(nu: f64, p: f64) -> f64 {
    let (mut lo, mut hi) = (1.0_f64, 1000.0_f64);
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if t_two_sided_probability(mid, nu) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// P(|T| ≤ t) of Student's t with ν degrees of freedom.
fn t_two_sided_probability(t: f64, nu: f64) -> f64 {
    1.0 - regularized_incomplete_beta(nu / (nu + t * t), 0.5 * nu, 0.5)
}

/// I_x(a, b), by the continued fraction on whichever side converges.
fn regularized_incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(x, a, b) / a
    } else {
        1.0 - front * beta_continued_fraction(1.0 - x, b, a) / b
    }
}

/// The continued fraction of I_x(a, b) (Lentz's method).
fn beta_continued_fraction(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let delta = d * c;
        h *= delta;
        if (delta - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(π x).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_follows_gum_table_g2_for_95_45_percent() {
        // JCGM 100:2008 Table G.2, column p = 95.45 %.
        let table = [
            (1.0, 13.97),
            (2.0, 4.53),
            (3.0, 3.31),
            (4.0, 2.87),
            (5.0, 2.65),
            (6.0, 2.52),
            (7.0, 2.43),
            (8.0, 2.37),
            (9.0, 2.32),
            (10.0, 2.28),
            (15.0, 2.18),
            (20.0, 2.13),
            (25.0, 2.11),
            (30.0, 2.09),
            (35.0, 2.07),
            (40.0, 2.06),
            (45.0, 2.06),
            (50.0, 2.05),
            (100.0, 2.025),
        ];
        for (nu, k) in table {
            let got = coverage_factor(Some(nu)).unwrap();
            assert!(
                (got - k).abs() <= 0.005 + 1e-9,
                "ν = {nu}: expected k = {k} (GUM Table G.2), got {got}"
            );
        }
        assert_eq!(coverage_factor(None).unwrap(), 2.0);
        assert_eq!(coverage_factor(Some(1e7)).unwrap(), 2.0);
    }

    #[test]
    fn fractional_dof_is_truncated_as_gum_g4_1_says() {
        assert_eq!(
            coverage_factor(Some(16.7)).unwrap(),
            coverage_factor(Some(16.0)).unwrap()
        );
        assert!(coverage_factor(Some(16.0)).unwrap() > coverage_factor(Some(17.0)).unwrap());
    }

    #[test]
    fn the_t_cdf_matches_closed_forms() {
        // ν = 1 (Cauchy): P(|T| ≤ t) = 2 atan(t) / π; ν = 2: t / √(2 + t²).
        for t in [0.5, 1.0, 2.0, 5.0] {
            let cauchy = 2.0 * f64::atan(t) / std::f64::consts::PI;
            assert!((t_two_sided_probability(t, 1.0) - cauchy).abs() < 1e-12);
            let two = t / (2.0 + t * t).sqrt();
            assert!((t_two_sided_probability(t, 2.0) - two).abs() < 1e-12);
        }
    }

    #[test]
    fn too_few_dof_are_refused() {
        for nu in [0.5, 0.0, -3.0, f64::NAN] {
            assert!(
                matches!(coverage_factor(Some(nu)), Err(ReportError::Budget(_))),
                "ν = {nu}"
            );
        }
    }
}
