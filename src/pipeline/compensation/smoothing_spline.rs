//! Baseline: a cubic smoothing spline per direction of travel, its
//! smoothing chosen by leave-one-run-out cross-validation — the strongest
//! simple baseline of issue 16.
//!
//! Each direction d gets s_d minimising Σ_{i∈d} (e_i − s_d(x_i))² +
//! λ N L³ ∫ s_d''² (Reinsch 1967; Green & Silverman, *Nonparametric
//! Regression and Generalized Linear Models*, 1994, ch. 2), with a knot at
//! every distinct calibration position — the natural smoothing spline's
//! knots, so nothing but λ is chosen. λ is taken from 10⁻¹² … 10⁻² (a
//! decade apart) by the RMS of the held-out runs' residuals. Not robust:
//! plain least squares, as the baseline is defined.
//!
//! Implementation: the two splines share their knots, so with
//! m = (s_f + s_b)/2 and h = s_f − s_b the pair is exactly the CSF's
//! direction model ([`super::csf`]) with λ_m = 2λ and λ_h = λ/2 (the
//! penalty λ(c_fᵀΩc_f + c_bᵀΩc_b) = λ(2 c_mᵀΩc_m + ½ c_hᵀΩc_h)), fitted by
//! the same solver. Where a table holds one direction only it is a single
//! smoothing spline.

use super::csf::{fit_weighted, loro_residuals, Rows, SplineFit, SplineSettings};
use super::{Axis, CompensationError};

/// Fits the per-direction smoothing spline with the validated λ, knots at
/// `positions` (the distinct calibration positions, sorted); returns the
/// fit and its held-out residuals.
pub fn fit(
    axis: Axis,
    rows: Rows<'_>,
    range: (f64, f64),
    positions: &[f64],
    direction_term: bool,
) -> Result<(SplineFit, Vec<f64>), CompensationError> {
    let interior: Vec<f64> = positions
        .iter()
        .copied()
        .filter(|&p| p > range.0 && p < range.1)
        .collect();
    let weights = vec![1.0; rows.x.len()];
    let settings = |lambda: f64| SplineSettings {
        lo: range.0,
        hi: range.1,
        interior: interior.clone(),
        lambda_mean: 2.0 * lambda,
        lambda_diff: 0.5 * lambda,
        direction_term,
    };
    let mut best: Option<(f64, f64, Vec<f64>)> = None;
    for exponent in -12..=-2 {
        let lambda = 10f64.powi(exponent);
        let cv = loro_residuals(axis, rows, &weights, &settings(lambda))?;
        let score = super::rms(&cv);
        if best.as_ref().is_none_or(|(_, s, _)| score < *s) {
            best = Some((lambda, score, cv));
        }
    }
    let (lambda, _, cv) = best.ok_or(CompensationError::Singular {
        axis,
        message: "no smoothing weight could be validated".into(),
    })?;
    Ok((
        fit_weighted(axis, rows, &weights, None, &settings(lambda))?,
        cv,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::compensation::Direction;

    #[test]
    fn equals_two_independent_splines_and_validates_its_smoothing() {
        // Forward and backward errors of different shapes, no noise but a
        // run-to-run offset: the held-out residual is that offset.
        let (mut x, mut d, mut e, mut run) = (vec![], vec![], vec![], vec![]);
        for r in 1..=4u32 {
            for k in 0..15 {
                let p = -35.0 + 5.0 * k as f64;
                for (dir, f) in [(Direction::Forward, 1.0), (Direction::Backward, -1.0)] {
                    x.push(p);
                    d.push(dir);
                    e.push(1e-3 * (p / 10.0).sin() + f * 2e-3 * (1.0 + p / 70.0) + 1e-5 * r as f64);
                    run.push(r);
                }
            }
        }
        let rows = Rows {
            x: &x,
            direction: &d,
            error: &e,
            run: &run,
        };
        let positions: Vec<f64> = (0..15).map(|k| -35.0 + 5.0 * k as f64).collect();
        let (fit, cv) = fit(Axis::Y, rows, (-35.1, 35.1), &positions, true).unwrap();
        let basis = fit.spline.basis().unwrap();
        for p in [-30.0, 1.0, 22.5] {
            for (dir, f) in [(Direction::Forward, 1.0), (Direction::Backward, -1.0)] {
                let truth = 1e-3 * (p / 10.0_f64).sin() + f * 2e-3 * (1.0 + p / 70.0) + 2.5e-5;
                let got = fit.spline.error_with(&basis, p, dir);
                assert!((got - truth).abs() < 2e-5, "{p} {dir:?}: {got} vs {truth}");
            }
        }
        // Held-out residual: the run offsets around their mean of the
        // other three, 1e-5·(r − mean of the others): RMS ≈ 1.5e-5.
        let rms = crate::pipeline::compensation::rms(&cv);
        assert!(rms < 2.5e-5, "{rms}");
    }
}
