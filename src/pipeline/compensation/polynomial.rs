//! Baseline: a polynomial in the measured value, its degree chosen by
//! leave-one-run-out cross-validation.
//!
//! e(x) ≈ Σ_{k=0}^{d} a_k P_k(ξ),  ξ = (x − centre)/half-span ∈ [−1, 1],
//!
//! with P_k the Legendre polynomials (Bonnet's recurrence
//! (k+1) P_{k+1} = (2k+1) ξ P_k − k P_{k−1}): on [−1, 1] they are nearly
//! orthogonal over evenly spread stops, so the least-squares problem stays
//! well conditioned at degree 10 where monomials would lose most digits.
//! Solved by SVD (nalgebra). The degree d ∈ 1 … min(10, P − 2), P the
//! number of distinct positions, minimises the RMS of the held-out runs'
//! residuals — the usual way to choose a polynomial's order without
//! looking at the test data.
//!
//! This baseline ignores the direction of travel by construction: where
//! the error depends on it, its residual keeps that dependence (issue 16).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::{Axis, CompensationError};

/// Highest degree tried.
pub const MAX_DEGREE: usize = 10;

/// A fitted polynomial error model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Polynomial {
    /// Centre of the scaling.
    pub center: f64,
    /// Half-width of the scaling.
    pub half_span: f64,
    /// Legendre coefficients a_0 … a_d.
    pub coefficients: Vec<f64>,
}

impl Polynomial {
    /// The modelled error at x.
    pub fn error(&self, x: f64) -> f64 {
        let xi = (x - self.center) / self.half_span;
        let (mut p0, mut p1) = (1.0, xi);
        let mut e = 0.0;
        for (k, a) in self.coefficients.iter().enumerate() {
            let pk = match k {
                0 => 1.0,
                1 => xi,
                _ => {
                    let kf = (k - 1) as f64;
                    let next = ((2.0 * kf + 1.0) * xi * p1 - kf * p0) / (kf + 1.0);
                    p0 = p1;
                    p1 = next;
                    next
                }
            };
            e += a * pk;
        }
        e
    }

    /// Checks the parts.
    pub fn check(&self) -> Result<(), CompensationError> {
        if self.coefficients.is_empty()
            || (self.half_span <= 0.0 || self.half_span.is_nan())
            || !self.center.is_finite()
            || self.coefficients.iter().any(|c| !c.is_finite())
        {
            return Err(CompensationError::BadModel(
                "polynomial without usable coefficients".into(),
            ));
        }
        Ok(())
    }
}

fn legendre_row(xi: f64, degree: usize) -> Vec<f64> {
    let mut row = Vec::with_capacity(degree + 1);
    row.push(1.0);
    if degree >= 1 {
        row.push(xi);
    }
    for k in 1..degree {
        let kf = k as f64;
        let next = ((2.0 * kf + 1.0) * xi * row[k] - kf * row[k - 1]) / (kf + 1.0);
        row.push(next);
    }
    row
}

fn fit_degree(
    axis: Axis,
    x: &[f64],
    e: &[f64],
    keep: impl Fn(usize) -> bool,
    center: f64,
    half_span: f64,
    degree: usize,
) -> Result<Polynomial, CompensationError> {
    let idx: Vec<usize> = (0..x.len()).filter(|&i| keep(i)).collect();
    let a = DMatrix::from_fn(idx.len(), degree + 1, |r, c| {
        legendre_row((x[idx[r]] - center) / half_span, degree)[c]
    });
    let b = DVector::from_iterator(idx.len(), idx.iter().map(|&i| e[i]));
    let sol = a
        .svd(true, true)
        .solve(&b, 1e-12)
        .map_err(|m| CompensationError::Singular {
            axis,
            message: m.to_string(),
        })?;
    Ok(Polynomial {
        center,
        half_span,
        coefficients: sol.iter().copied().collect(),
    })
}

/// Fits the polynomial whose degree validates best (leave one run out);
/// returns it with its held-out residuals. `positions` is the number of
/// distinct positions in the table.
pub fn fit_cv(
    axis: Axis,
    x: &[f64],
    e: &[f64],
    run: &[u32],
    range: (f64, f64),
    positions: usize,
) -> Result<(Polynomial, Vec<f64>), CompensationError> {
    if positions < 3 {
        return Err(CompensationError::TooFewRows {
            axis,
            rows: x.len(),
            positions,
            needed: 3,
        });
    }
    let center = 0.5 * (range.0 + range.1);
    let half_span = 0.5 * (range.1 - range.0);
    let mut runs: Vec<u32> = run.to_vec();
    runs.sort_unstable();
    runs.dedup();
    let mut best: Option<(usize, f64, Vec<f64>)> = None;
    for degree in 1..=MAX_DEGREE.min(positions - 2) {
        let mut cv = vec![0.0; x.len()];
        for &held in &runs {
            let p = fit_degree(axis, x, e, |i| run[i] != held, center, half_span, degree)?;
            for i in (0..x.len()).filter(|&i| run[i] == held) {
                cv[i] = e[i] - p.error(x[i]);
            }
        }
        let score = super::rms(&cv);
        if best.as_ref().is_none_or(|(_, s, _)| score < *s) {
            best = Some((degree, score, cv));
        }
    }
    let (degree, _, cv) = best.ok_or(CompensationError::TooFewRows {
        axis,
        rows: x.len(),
        positions,
        needed: 3,
    })?;
    Ok((
        fit_degree(axis, x, e, |_| true, center, half_span, degree)?,
        cv,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_cubic_and_chooses_its_degree() {
        let mut x = Vec::new();
        let mut e = Vec::new();
        let mut run = Vec::new();
        for r in 1..=3u32 {
            for k in 0..15 {
                let v = -35.0 + 5.0 * k as f64 + 0.01 * r as f64;
                x.push(v);
                // Exact cubic plus a tiny run-dependent wiggle.
                e.push(1e-6 * v * v * v - 2e-4 * v + 1e-7 * ((k * r as usize) % 3) as f64);
                run.push(r);
            }
        }
        let (p, cv) = fit_cv(Axis::X, &x, &e, &run, (-35.1, 35.1), 15).unwrap();
        assert!(
            p.coefficients.len() >= 4,
            "degree {}",
            p.coefficients.len() - 1
        );
        assert!(super::super::rms(&cv) < 1e-6, "{}", super::super::rms(&cv));
        let v: f64 = 12.5;
        assert!((p.error(v) - (1e-6 * v.powi(3) - 2e-4 * v)).abs() < 1e-6);
        // Legendre evaluation against the monomial form: P_3 = (5ξ³ − 3ξ)/2.
        let q = Polynomial {
            center: 0.0,
            half_span: 1.0,
            coefficients: vec![0.0, 0.0, 0.0, 1.0],
        };
        assert!((q.error(0.3) - (5.0 * 0.027 - 0.9) / 2.0).abs() < 1e-15);
    }

    #[test]
    fn too_few_positions_and_bad_coefficients_are_refused() {
        assert!(matches!(
            fit_cv(Axis::X, &[0.0, 1.0], &[0.0, 0.0], &[1, 2], (0.0, 1.0), 2),
            Err(CompensationError::TooFewRows { needed: 3, .. })
        ));
        let q = Polynomial {
            center: 0.0,
            half_span: 0.0,
            coefficients: vec![1.0],
        };
        assert!(q.check().is_err());
    }
}
