//! CSF: the cubic-spline error model of seed 000 ("Cubic Spline Fitting",
//! ΔS(X) = Σ P_i B_{i,3}(X)), fitted by penalised, robust least squares,
//! with a term for the direction of travel.
//!
//! # Model
//!
//! The seed calls the CSF an interpolation, yet fits it (PPSO searches the
//! coefficients): calibration errors carry noise, so an interpolating
//! spline would pass the noise on into every compensated reading. Read here
//! as a fitted spline (DESIGN.md, known problems). The error of a stop at
//! measured value x reached in direction d is
//!
//! e(x, d) = m(x) + σ_d h(x),  σ_forward = +½, σ_backward = −½,
//!
//! with m and h cubic B-splines on one knot vector ([`super::bspline`]):
//! m is the mean of the two directions' errors and h their difference
//! (forward − backward: backlash, direction-dependent settling). A
//! position-only spline leaves h in the residual — 1–3 µm RMS on a stage
//! whose error depends on the direction of travel (issue 16) — while two
//! independent splines, one per direction, spend twice the unknowns on
//! what is mostly one shape: here h has its own smoothing weight, so a
//! nearly constant hysteresis costs almost nothing and a shaped one is
//! still followed. With λ_h → 0 the model *is* a spline per direction; with
//! one direction in the table h is dropped.
//!
//! # Fit
//!
//! Coefficients c = (c_m, c_h) minimise, for given knots,
//!
//! Σ_i w_i (e_i − m(x_i) − σ_i h(x_i))² + N L³ (λ_m c_mᵀΩc_m + λ_h c_hᵀΩc_h),
//!
//! Ω the exact bending-energy Gram matrix of the basis, N the row count and
//! L the span: the factor N L³ makes λ dimensionless (the penalty of the
//! spline on the unit interval against the mean squared residual), so one
//! search range serves mm and degrees, short and long tables. The normal
//! equations are a small symmetric positive definite system (2(m+4)
//! unknowns), solved by Cholesky; a relative ridge of 1e-10 keeps it
//! definite where a knot span holds no data.
//!
//! # Robustness
//!
//! A gross outlier row (a bumped stage, a misread fringe) must not bend the
//! model. Tukey's bisquare weights (Beaton & Tukey 1974), by iteratively
//! reweighted least squares:
//!
//! w_i = (1 − u_i²)² for |u_i| < 1, else 0,  u_i = r_i / (4.685 s),
//! s = 1.4826 · median |r_i|,
//!
//! from the unweighted fit, eight iterations (the weights settle in three
//! to five on tables like the seed's). 4.685 s gives 95 % efficiency on
//! Gaussian noise. Rows left with weight below 0.25 (|r| ≳ 3.5 s) are
//! reported as down-weighted: at Gaussian noise that is one row in about
//! two thousand, so a report is worth a look.
//!
//! # Validation
//!
//! [`loro_residuals`]: leave-one-run-out cross-validation — refit without
//! each run (the robust weights kept) and predict it. Runs, not rows, are
//! left out because the rows of one run share its drift: leaving out a row
//! would let its neighbours in time vouch for it.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::bspline::CubicBasis;
use super::{Axis, CompensationError, Direction};

/// Bisquare tuning constant (95 % Gaussian efficiency).
const BISQUARE_C: f64 = 4.685;
/// Weight below which a row is reported as down-weighted.
pub const DOWNWEIGHT_REPORT: f64 = 0.25;
/// IRLS iterations.
const IRLS_ITERATIONS: usize = 8;
/// Relative ridge keeping the normal equations definite.
const RIDGE: f64 = 1e-10;

/// The fitted error model e(x, d) = m(x) + σ_d h(x).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectionalSpline {
    /// The full clamped knot vector.
    pub knots: Vec<f64>,
    /// Coefficients of the mean spline m.
    pub mean: Vec<f64>,
    /// Coefficients of the forward − backward spline h (empty: no
    /// direction term).
    pub diff: Vec<f64>,
}

impl DirectionalSpline {
    /// Checks the parts fit together and returns the basis.
    pub fn basis(&self) -> Result<CubicBasis, CompensationError> {
        let basis = CubicBasis::from_knot_vector(&self.knots)?;
        if self.mean.len() != basis.len()
            || !(self.diff.is_empty() || self.diff.len() == basis.len())
        {
            return Err(CompensationError::BadModel(format!(
                "{} knots need {} coefficients per spline, the model has {} and {}",
                self.knots.len(),
                basis.len(),
                self.mean.len(),
                self.diff.len()
            )));
        }
        if self.mean.iter().chain(&self.diff).any(|c| !c.is_finite()) {
            return Err(CompensationError::BadModel(
                "a coefficient is not finite".into(),
            ));
        }
        Ok(basis)
    }

    /// The modelled error at x for direction d, with the basis.
    pub fn error_with(&self, basis: &CubicBasis, x: f64, d: Direction) -> f64 {
        let (first, b) = basis.values(x);
        let mut e = 0.0;
        for (k, bk) in b.iter().enumerate() {
            e += self.mean[first + k] * bk;
            if !self.diff.is_empty() {
                e += d.half_sign() * self.diff[first + k] * bk;
            }
        }
        e
    }
}

/// What is fixed when the coefficients are fitted.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineSettings {
    /// Range of the basis (the fitted range).
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Interior knots.
    pub interior: Vec<f64>,
    /// Dimensionless smoothing of the mean spline.
    pub lambda_mean: f64,
    /// Dimensionless smoothing of the direction spline.
    pub lambda_diff: f64,
    /// Whether to fit the direction term.
    pub direction_term: bool,
}

/// The rows a spline is fitted to.
#[derive(Debug, Clone, Copy)]
pub struct Rows<'a> {
    /// Measured values.
    pub x: &'a [f64],
    /// Directions of travel.
    pub direction: &'a [Direction],
    /// Errors measured − reference.
    pub error: &'a [f64],
    /// Run of each row (for leave-one-run-out).
    pub run: &'a [u32],
}

/// A fitted spline with what the fit says about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineFit {
    /// The model.
    pub spline: DirectionalSpline,
    /// Effective degrees of freedom, tr of the hat matrix.
    pub edf: f64,
    /// The final robustness weight of each row (1 without reweighting).
    pub weights: Vec<f64>,
}

impl SplineFit {
    /// Rows whose weight ended below [`DOWNWEIGHT_REPORT`].
    pub fn downweighted(&self) -> Vec<usize> {
        (0..self.weights.len())
            .filter(|&i| self.weights[i] < DOWNWEIGHT_REPORT)
            .collect()
    }
}

/// The penalised weighted least-squares fit for fixed weights (`mask`
/// false drops a row, as cross-validation does).
pub fn fit_weighted(
    axis: Axis,
    rows: Rows<'_>,
    weights: &[f64],
    mask: Option<&dyn Fn(usize) -> bool>,
    settings: &SplineSettings,
) -> Result<SplineFit, CompensationError> {
    let basis = CubicBasis::new(settings.lo, settings.hi, &settings.interior)?;
    let n = basis.len();
    let blocks = if settings.direction_term { 2 } else { 1 };
    let p = n * blocks;
    let mut gram = DMatrix::<f64>::zeros(p, p);
    let mut rhs = DVector::<f64>::zeros(p);
    let mut used = 0usize;
    for (i, &weight) in weights.iter().enumerate().take(rows.x.len()) {
        if mask.is_some_and(|m| !m(i)) || weight <= 0.0 {
            continue;
        }
        used += 1;
        let (first, b) = basis.values(rows.x[i]);
        let mut idx = [0usize; 8];
        let mut val = [0.0; 8];
        let mut len = 0;
        for (k, &bk) in b.iter().enumerate() {
            idx[len] = first + k;
            val[len] = bk;
            len += 1;
            if blocks == 2 {
                idx[len] = n + first + k;
                val[len] = rows.direction[i].half_sign() * b[k];
                len += 1;
            }
        }
        let w = weights[i];
        for a in 0..len {
            rhs[idx[a]] += w * val[a] * rows.error[i];
            for c in 0..len {
                gram[(idx[a], idx[c])] += w * val[a] * val[c];
            }
        }
    }
    if used == 0 {
        return Err(CompensationError::Singular {
            axis,
            message: "no rows with weight left to fit".into(),
        });
    }
    let data_gram = gram.clone();
    let span = settings.hi - settings.lo;
    let scale = used as f64 * span.powi(3);
    let omega = basis.roughness_gram();
    let lambdas = [settings.lambda_mean, settings.lambda_diff];
    for blk in 0..blocks {
        let l = lambdas[blk] * scale;
        for j in 0..n {
            for k in 0..n {
                gram[(blk * n + j, blk * n + k)] += l * omega[(j, k)];
            }
        }
    }
    let trace = (0..p).map(|j| gram[(j, j)]).sum::<f64>() / p as f64;
    for j in 0..p {
        gram[(j, j)] += RIDGE * trace.max(f64::MIN_POSITIVE);
    }
    let chol = gram.cholesky().ok_or_else(|| CompensationError::Singular {
        axis,
        message: "the spline's normal equations are not positive definite".into(),
    })?;
    let c = chol.solve(&rhs);
    if c.iter().any(|v| !v.is_finite()) {
        return Err(CompensationError::Singular {
            axis,
            message: "the spline fit is not finite".into(),
        });
    }
    let edf = chol.solve(&data_gram).trace();
    let mean = c.rows(0, n).iter().copied().collect();
    let diff = if blocks == 2 {
        c.rows(n, n).iter().copied().collect()
    } else {
        Vec::new()
    };
    Ok(SplineFit {
        spline: DirectionalSpline {
            knots: basis.knots().to_vec(),
            mean,
            diff,
        },
        edf,
        weights: weights.to_vec(),
    })
}

/// Residuals e_i − ê(x_i, d_i) of a spline.
pub fn residuals(
    spline: &DirectionalSpline,
    rows: Rows<'_>,
) -> Result<Vec<f64>, CompensationError> {
    let basis = spline.basis()?;
    Ok((0..rows.x.len())
        .map(|i| rows.error[i] - spline.error_with(&basis, rows.x[i], rows.direction[i]))
        .collect())
}

/// The robust fit: bisquare IRLS from unit weights.
pub fn fit_robust(
    axis: Axis,
    rows: Rows<'_>,
    settings: &SplineSettings,
) -> Result<SplineFit, CompensationError> {
    let mut weights = vec![1.0; rows.x.len()];
    let mut fit = fit_weighted(axis, rows, &weights, None, settings)?;
    for _ in 0..IRLS_ITERATIONS {
        let r = residuals(&fit.spline, rows)?;
        weights = bisquare_weights(&r, rows.error);
        fit = fit_weighted(axis, rows, &weights, None, settings)?;
    }
    Ok(fit)
}

/// Bisquare weights of residuals, with the scale from their median
/// absolute value (floored so that an exact fit keeps unit weights).
pub fn bisquare_weights(residuals: &[f64], data: &[f64]) -> Vec<f64> {
    let mut abs: Vec<f64> = residuals.iter().map(|r| r.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let median = if abs.is_empty() {
        0.0
    } else {
        abs[abs.len() / 2]
    };
    let floor = 1e-9 * (1.0 + super::max_abs(data));
    let s = (1.4826 * median).max(floor);
    residuals
        .iter()
        .map(|r| {
            let u = r / (BISQUARE_C * s);
            if u.abs() < 1.0 {
                (1.0 - u * u).powi(2)
            } else {
                0.0
            }
        })
        .collect()
}

/// Leave-one-run-out residuals: each row predicted by the fit to the other
/// runs (weights fixed). Rows of a run that cannot be left out (it is the
/// only one) are an error.
pub fn loro_residuals(
    axis: Axis,
    rows: Rows<'_>,
    weights: &[f64],
    settings: &SplineSettings,
) -> Result<Vec<f64>, CompensationError> {
    let mut runs: Vec<u32> = rows.run.to_vec();
    runs.sort_unstable();
    runs.dedup();
    if runs.len() < 2 {
        return Err(CompensationError::OneRun {
            axis,
            run: runs.first().copied().unwrap_or(1),
        });
    }
    let mut out = vec![0.0; rows.x.len()];
    for &held in &runs {
        let keep = |i: usize| rows.run[i] != held;
        let fit = fit_weighted(axis, rows, weights, Some(&keep), settings)?;
        let basis = fit.spline.basis()?;
        for i in (0..rows.x.len()).filter(|&i| rows.run[i] == held) {
            out[i] = rows.error[i] - fit.spline.error_with(&basis, rows.x[i], rows.direction[i]);
        }
    }
    Ok(out)
}

/// RMS of residuals over rows with weight ≥ [`DOWNWEIGHT_REPORT`] (the
/// reported outliers do not count against a model that ignored them).
pub fn inlier_rms(residuals: &[f64], weights: &[f64]) -> f64 {
    let kept: Vec<f64> = residuals
        .iter()
        .zip(weights)
        .filter(|(_, &w)| w >= DOWNWEIGHT_REPORT)
        .map(|(r, _)| *r)
        .collect();
    super::rms(&kept)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    struct Table {
        x: Vec<f64>,
        d: Vec<Direction>,
        e: Vec<f64>,
        run: Vec<u32>,
    }

    fn truth(x: f64, d: Direction) -> f64 {
        0.06 * (x / 35.0).powi(3) + 0.01 * (x / 11.0).sin() + d.half_sign() * 0.003
    }

    fn table(sigma: f64, seed: u64) -> Table {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, sigma).unwrap();
        let mut t = Table {
            x: vec![],
            d: vec![],
            e: vec![],
            run: vec![],
        };
        for run in 1..=5 {
            for k in 0..30 {
                let (pos, d) = if k < 15 {
                    (-35.0 + 5.0 * k as f64, Direction::Forward)
                } else {
                    (35.0 - 5.0 * (k - 15) as f64, Direction::Backward)
                };
                t.x.push(pos);
                t.d.push(d);
                t.e.push(truth(pos, d) + noise.sample(&mut rng));
                t.run.push(run);
            }
        }
        t
    }

    fn settings(direction_term: bool) -> SplineSettings {
        SplineSettings {
            lo: -35.0,
            hi: 35.0,
            interior: super::super::bspline::uniform_interior(-35.0, 35.0, 11),
            lambda_mean: 1e-9,
            lambda_diff: 1e-3,
            direction_term,
        }
    }

    fn rows(t: &Table) -> Rows<'_> {
        Rows {
            x: &t.x,
            direction: &t.d,
            error: &t.e,
            run: &t.run,
        }
    }

    #[test]
    fn recovers_a_known_error_with_its_direction_term_to_the_noise() {
        let sigma = 0.2e-3;
        let t = table(sigma, 1);
        let fit = fit_robust(Axis::X, rows(&t), &settings(true)).unwrap();
        let basis = fit.spline.basis().unwrap();
        // Between the calibration steps too: the model error is far below
        // the noise (σ/√10 rows per position ≈ 0.06 µm).
        let mut worst: f64 = 0.0;
        for k in 0..=140 {
            let x = -35.0 + 0.5 * k as f64;
            for d in [Direction::Forward, Direction::Backward] {
                worst = worst.max((fit.spline.error_with(&basis, x, d) - truth(x, d)).abs());
            }
        }
        assert!(worst < 0.25e-3, "worst model error {worst} mm");
        assert!(fit.downweighted().is_empty(), "{:?}", fit.downweighted());
        // Without the direction term the ±1.5 µm hysteresis stays in the residual.
        let flat = fit_robust(Axis::X, rows(&t), &settings(false)).unwrap();
        let r = residuals(&flat.spline, rows(&t)).unwrap();
        let rms = super::super::rms(&r);
        assert!((rms - 1.5e-3).abs() < 0.1e-3, "position-only rms {rms}");
    }

    #[test]
    fn a_gross_outlier_is_down_weighted_and_reported() {
        let mut t = table(0.2e-3, 2);
        t.e[37] += 0.05;
        let fit = fit_robust(Axis::X, rows(&t), &settings(true)).unwrap();
        assert_eq!(fit.downweighted(), vec![37]);
        let basis = fit.spline.basis().unwrap();
        let at = fit.spline.error_with(&basis, t.x[37], t.d[37]) - truth(t.x[37], t.d[37]);
        assert!(at.abs() < 0.3e-3, "the outlier moved the model by {at}");
    }

    #[test]
    fn leave_one_run_out_residuals_are_near_the_noise() {
        let sigma = 0.2e-3;
        let t = table(sigma, 3);
        let w = vec![1.0; t.x.len()];
        let r = loro_residuals(Axis::X, rows(&t), &w, &settings(true)).unwrap();
        let rms = inlier_rms(&r, &w);
        // A held-out row carries its own noise plus the fit's (σ²/(4 runs))
        // at its position: √(1 + 1/4) σ ≈ 0.22 µm, ±15 %.
        assert!(
            (rms / (sigma * 1.25f64.sqrt()) - 1.0).abs() < 0.15,
            "cv rms {rms}"
        );
        let one_run: Vec<u32> = vec![1; t.x.len()];
        let rows1 = Rows {
            run: &one_run,
            ..rows(&t)
        };
        assert!(matches!(
            loro_residuals(Axis::X, rows1, &w, &settings(true)),
            Err(CompensationError::OneRun { .. })
        ));
    }

    #[test]
    fn a_model_with_mismatched_parts_is_refused() {
        let t = table(0.0, 4);
        let mut fit = fit_robust(Axis::X, rows(&t), &settings(true)).unwrap();
        fit.spline.diff.pop();
        assert!(matches!(
            fit.spline.basis(),
            Err(CompensationError::BadModel(_))
        ));
        fit.spline.diff.clear();
        fit.spline.mean[0] = f64::NAN;
        assert!(fit.spline.basis().is_err());
    }
}
