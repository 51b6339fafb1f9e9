//! Robust location and scale: the median and the MAD-based sigma, written
//! once for the whole pipeline.
//!
//! # Median
//!
//! For n values sorted as x₍₁₎ ≤ … ≤ x₍ₙ₎ the median is x₍₍ₙ₊₁₎/₂₎ for odd
//! n and, for even n, the mean of the two middle values,
//!
//! ```text
//! median = (x₍ₙ/₂₎ + x₍ₙ/₂₊₁₎) / 2,
//! ```
//!
//! the usual convention (it is symmetric: the median of −x is −median(x)).
//! [`median`] finds it by selection (`select_nth_unstable_by`, O(n)), not
//! by sorting; the result is the same number a sort would give.
//!
//! # MAD sigma
//!
//! The median absolute deviation MAD = median |xᵢ − median(x)| of a
//! Gaussian sample of standard deviation σ tends to σ·Φ⁻¹(3/4) (half the
//! values lie within ±Φ⁻¹(3/4)·σ of the centre), Φ⁻¹(3/4) = 0.674 489 75…
//! So
//!
//! ```text
//! σ̂ = 1.4826 · MAD,   1.4826 ≈ 1/Φ⁻¹(3/4) = 1.482 602 2…
//! ```
//!
//! is a consistent estimate of σ that ignores up to half the sample being
//! outliers (breakdown point 50 %; Hampel 1974, Rousseeuw & Croux 1993).
//! [`MAD_TO_SIGMA`] is the four-decimal value the pipeline has always used;
//! its rounding (1.5e-6 relative) is far below the estimator's own
//! sampling error (about 1.67/√n relative for n Gaussian values).
//!
//! Residuals that are centred by construction (a least-squares fit's,
//! a hand-eye solution's) are scaled about zero instead,
//! σ̂ = 1.4826 · median |xᵢ| ([`mad_sigma_about_zero`]): early in a robust
//! fit an outlier can drag the solution so that every inlier shares an
//! offset; the spread about the median would not see it, the spread about
//! zero does.
//!
//! # Bad input
//!
//! An empty slice has no median ([`RobustStatsError::Empty`]); a NaN
//! has no place in the order ([`RobustStatsError::NaN`], with its index).
//! Infinities are ordered and allowed. Nothing here panics.

use thiserror::Error;

/// 1/Φ⁻¹(3/4) to four decimals: the MAD of a Gaussian sample times this is
/// a consistent estimate of its sigma (see the module documentation).
pub const MAD_TO_SIGMA: f64 = 1.4826;

/// Why a robust statistic could not be computed.
#[derive(Debug, Error, Clone, Copy, PartialEq, Eq)]
pub enum RobustStatsError {
    /// No values were given.
    #[error("no values to take the median of")]
    Empty,
    /// A value is NaN.
    #[error("value {index} is NaN")]
    NaN {
        /// Index of the first NaN in the input.
        index: usize,
    },
}

/// The median of `values` (the mean of the two middle values for an even
/// count); reorders `values`.
pub fn median(values: &mut [f64]) -> Result<f64, RobustStatsError> {
    let n = values.len();
    if n == 0 {
        return Err(RobustStatsError::Empty);
    }
    if let Some(index) = values.iter().position(|v| v.is_nan()) {
        return Err(RobustStatsError::NaN { index });
    }
    let mid = n / 2;
    let (lower, upper_middle, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    let upper_middle = *upper_middle;
    if n % 2 == 1 {
        Ok(upper_middle)
    } else {
        let lower_middle = lower.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Ok(0.5 * (upper_middle + lower_middle))
    }
}

/// 1.4826 · median |xᵢ − median(x)|: the MAD sigma of `values` (`scratch`
/// is reused for the deviations).
pub fn mad_sigma(values: &[f64], scratch: &mut Vec<f64>) -> Result<f64, RobustStatsError> {
    scratch.clear();
    scratch.extend_from_slice(values);
    let centre = median(scratch)?;
    for v in scratch.iter_mut() {
        *v = (*v - centre).abs();
    }
    Ok(MAD_TO_SIGMA * median(scratch)?)
}

/// 1.4826 · median |xᵢ|: the MAD sigma about zero, for residuals centred by
/// construction (`scratch` is reused for the absolute values).
pub fn mad_sigma_about_zero(
    values: &[f64],
    scratch: &mut Vec<f64>,
) -> Result<f64, RobustStatsError> {
    scratch.clear();
    scratch.extend(values.iter().map(|v| v.abs()));
    Ok(MAD_TO_SIGMA * median(scratch)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Ok(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Ok(2.5));
        assert_eq!(median(&mut [7.0]), Ok(7.0));
        assert_eq!(median(&mut [-1.0, 5.0]), Ok(2.0));
        // Ties and infinities are ordered like any value.
        assert_eq!(median(&mut [2.0, 2.0, 9.0, 2.0]), Ok(2.0));
        assert_eq!(
            median(&mut [f64::NEG_INFINITY, 1.0, f64::INFINITY]),
            Ok(1.0)
        );
    }

    #[test]
    fn median_is_symmetric() {
        let mut a = [0.3, -2.0, 8.5, 1.25, 4.0, -0.5];
        let mut b = a.map(|v: f64| -v);
        assert_eq!(median(&mut a).map(|m| -m), median(&mut b));
    }

    #[test]
    fn empty_and_nan_input_are_errors() {
        assert_eq!(median(&mut []), Err(RobustStatsError::Empty));
        assert_eq!(
            median(&mut [1.0, f64::NAN, 3.0]),
            Err(RobustStatsError::NaN { index: 1 })
        );
        let mut scratch = Vec::new();
        assert_eq!(mad_sigma(&[], &mut scratch), Err(RobustStatsError::Empty));
        assert_eq!(
            mad_sigma_about_zero(&[f64::NAN], &mut scratch),
            Err(RobustStatsError::NaN { index: 0 })
        );
    }

    #[test]
    fn mad_sigma_of_known_values() {
        let mut scratch = Vec::new();
        // Median 3, deviations [2, 1, 0, 1, 97]: MAD 1.
        let values = [1.0, 2.0, 3.0, 4.0, 100.0];
        assert_eq!(mad_sigma(&values, &mut scratch), Ok(MAD_TO_SIGMA));
        // About zero: median |x| = 3.
        assert_eq!(
            mad_sigma_about_zero(&[-1.0, 2.0, -3.0, 4.0, 100.0], &mut scratch),
            Ok(3.0 * MAD_TO_SIGMA)
        );
        // A constant sample has no spread.
        assert_eq!(mad_sigma(&[5.0; 4], &mut scratch), Ok(0.0));
    }

    #[test]
    fn consistency_constant_is_one_over_the_gaussian_quartile() {
        // Φ(0.674489750196) = 3/4 (Abramowitz & Stegun 26.2.17 gives the
        // same to 7 digits); the constant is its inverse to 4 decimals.
        let quartile = 0.674_489_750_196_081_7;
        assert!((MAD_TO_SIGMA - 1.0 / quartile).abs() < 5e-5);
    }

    #[test]
    fn mad_sigma_estimates_a_gaussian_sigma() {
        // 20 000 values of N(10, 3²): the MAD sigma's relative standard
        // error is about 1.67/√n = 1.2 %, so 5 % is a 4-sigma bound. With
        // 10 % of them replaced by gross outliers at 1000 the median and
        // MAD become quantiles of the clean 90 %: the median moves 0.14 σ
        // and the sigma grows by about 14 % (the standard deviation would
        // grow 100-fold), so 20 % bounds it.
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let normal = Normal::new(10.0, 3.0).expect("valid normal");
        let mut values: Vec<f64> = (0..20_000).map(|_| normal.sample(&mut rng)).collect();
        let mut scratch = Vec::new();
        let clean = mad_sigma(&values, &mut scratch).expect("finite values");
        assert!((clean / 3.0 - 1.0).abs() < 0.05, "{clean}");
        for v in values.iter_mut().step_by(10) {
            *v = 1000.0;
        }
        let dirty = mad_sigma(&values, &mut scratch).expect("finite values");
        assert!((dirty / 3.0 - 1.0).abs() < 0.2, "{dirty}");
    }
}
