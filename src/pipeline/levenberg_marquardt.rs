//! Dense Levenberg–Marquardt least squares, with the covariance of the
//! solution — shared by every nonlinear fit of the pipeline (camera and
//! stereo calibration, the laser-cross inverse, hand-eye refinement).
//!
//! Minimises F(p) = ½ Σ r_i(p)² over p ∈ ℝⁿ (or a manifold through
//! [`LeastSquaresProblem::retract`]). Each iteration solves the damped
//! normal equations with Marquardt's diagonal scaling
//!
//! (JᵀJ + λ D) δ = −Jᵀr,  D = diag(JᵀJ) (floored, so an unobserved
//! parameter still gets damping),
//!
//! by Cholesky; a step that lowers F is taken and λ is divided by 3,
//! otherwise λ is multiplied by 4 (Nielsen-style schedule, see Madsen,
//! Nielsen & Tingleff, "Methods for non-linear least squares problems",
//! 2004, §3.2).
//!
//! Stops when the gradient ‖Jᵀr‖∞ ≤ `gradient_tolerance`, the relative step
//! ‖δ‖ ≤ `step_tolerance` (‖p‖ + step_tolerance), the relative decrease of F
//! is below `cost_tolerance`, or after `max_iterations`.
//!
//! Uncertainty: at the optimum the parameter covariance is
//! Σ = s² (JᵀJ)⁻¹ with s² = 2F/(m − n) the residual variance (the usual
//! first-order estimate; it assumes independent residuals of equal
//! variance, which the caller arranges by weighting). `(JᵀJ)⁻¹` is taken
//! through the symmetric eigen-decomposition so that a rank-deficient
//! problem is *reported* (an infinite standard deviation and a condition
//! number) instead of silently inverted.
//!
//! Why not the `levenberg-marquardt` crate: it ties the problem to
//! nalgebra's generic storage types and reports no covariance; the
//! iteration itself is ~100 lines and this one is tested below.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Errors of the least-squares solver.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LmError {
    /// Fewer residuals than parameters, or no parameters.
    #[error("{residuals} residuals cannot determine {parameters} parameters")]
    Underdetermined {
        /// Residual count.
        residuals: usize,
        /// Parameter count.
        parameters: usize,
    },
    /// The start or an evaluated point produced NaN or infinity.
    #[error("the residuals are not finite at the {0} point")]
    NotFinite(&'static str),
    /// The problem's own evaluation failed.
    #[error("{0}")]
    Model(String),
}

/// A least-squares problem: residuals and (optionally) their Jacobian.
pub trait LeastSquaresProblem {
    /// Number of parameters n.
    fn parameter_count(&self) -> usize;
    /// Number of residuals m.
    fn residual_count(&self) -> usize;
    /// The residuals r(p) into `out` (length m).
    fn residuals(&self, params: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError>;
    /// The Jacobian ∂r/∂p (m x n) into `out`. The default is central
    /// differences with step 1e-6 (|p_j| + 1); override it where an
    /// analytic Jacobian exists.
    fn jacobian(&self, params: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), LmError> {
        let m = self.residual_count();
        let mut plus = DVector::zeros(m);
        let mut minus = DVector::zeros(m);
        let mut p = params.clone();
        for j in 0..params.len() {
            let h = 1e-6 * (params[j].abs() + 1.0);
            p[j] = params[j] + h;
            self.residuals(&p, &mut plus)?;
            p[j] = params[j] - h;
            self.residuals(&p, &mut minus)?;
            p[j] = params[j];
            out.set_column(j, &((&plus - &minus) / (2.0 * h)));
        }
        Ok(())
    }
    /// Applies a step: `params + delta` by default; a manifold problem
    /// (rotations) composes instead.
    fn retract(&self, params: &DVector<f64>, delta: &DVector<f64>) -> DVector<f64> {
        params + delta
    }
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Stop when ‖Jᵀr‖∞ falls below this.
    pub gradient_tolerance: f64,
    /// Stop when the relative step falls below this.
    pub step_tolerance: f64,
    /// Stop when the relative cost decrease falls below this.
    pub cost_tolerance: f64,
    /// Initial damping λ relative to max diag(JᵀJ).
    pub initial_damping: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            gradient_tolerance: 1e-14,
            step_tolerance: 1e-14,
            cost_tolerance: 1e-16,
            initial_damping: 1e-3,
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The gradient vanished.
    Gradient,
    /// The step became negligible.
    Step,
    /// The cost stopped decreasing.
    Cost,
    /// The iteration limit was reached (the result may not be converged).
    MaxIterations,
}

/// The solution and what is known about it.
#[derive(Debug, Clone, PartialEq)]
pub struct LmReport {
    /// The optimal parameters.
    pub params: DVector<f64>,
    /// The residuals at the optimum.
    pub residuals: DVector<f64>,
    /// The Jacobian at the optimum.
    pub jacobian: DMatrix<f64>,
    /// ½ Σ r² at the optimum.
    pub cost: f64,
    /// Iterations used.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

impl LmReport {
    /// Root mean square of the residuals.
    pub fn rms(&self) -> f64 {
        (2.0 * self.cost / self.residuals.len().max(1) as f64).sqrt()
    }

    /// s² = 2F/(m − n), the residual variance estimate (`None` if m = n).
    pub fn residual_variance(&self) -> Option<f64> {
        let dof = self.residuals.len().checked_sub(self.params.len())?;
        (dof > 0).then(|| 2.0 * self.cost / dof as f64)
    }

    /// (JᵀJ)⁻¹ through the eigen-decomposition and the condition number of
    /// JᵀJ after Jacobi (column) equilibration: with S = diag(JᵀJ)^(−1/2),
    /// (JᵀJ)⁻¹ = S (S JᵀJ S)⁻¹ S, so parameters of very different scales
    /// (a focal length in px and a distortion coefficient) do not make a
    /// well-determined one look singular. Directions of S JᵀJ S with
    /// eigenvalue below 1e-12 · max get infinite variance, so an
    /// unobservable parameter shows as such.
    pub fn inverse_normal_matrix(&self) -> (DMatrix<f64>, f64) {
        let jtj = self.jacobian.transpose() * &self.jacobian;
        let n = jtj.nrows();
        let scale: Vec<f64> = (0..n)
            .map(|i| {
                if jtj[(i, i)] > 0.0 {
                    1.0 / jtj[(i, i)].sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        let mut scaled = jtj.clone();
        for i in 0..n {
            for j in 0..n {
                scaled[(i, j)] *= scale[i] * scale[j];
            }
        }
        let eig = scaled.symmetric_eigen();
        let max = eig.eigenvalues.iter().cloned().fold(0.0f64, f64::max);
        let min = eig
            .eigenvalues
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let condition = if min > 0.0 { max / min } else { f64::INFINITY };
        let mut inv = DMatrix::zeros(n, n);
        for k in 0..n {
            let v = eig.eigenvectors.column(k);
            let lambda = eig.eigenvalues[k];
            let inv_lambda = if lambda > 1e-12 * max && max > 0.0 {
                1.0 / lambda
            } else {
                f64::INFINITY
            };
            for i in 0..n {
                for j in 0..n {
                    let term = v[i] * v[j];
                    // 0·∞ stays 0: a parameter not touching a null
                    // direction keeps a finite variance.
                    if term != 0.0 {
                        inv[(i, j)] += inv_lambda * term;
                    }
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                // A parameter with no sensitivity at all (zero column) is
                // unobservable: infinite variance, not zero.
                let (si, sj) = (scale[i], scale[j]);
                inv[(i, j)] = if si == 0.0 || sj == 0.0 {
                    if i == j {
                        f64::INFINITY
                    } else {
                        0.0
                    }
                } else {
                    inv[(i, j)] * si * sj
                };
            }
        }
        (inv, condition)
    }

    /// Σ = σ² (JᵀJ)⁻¹ with σ² = `sigma2` if given (a known measurement
    /// variance, residuals already weighted by it: pass 1.0) or else the
    /// residual variance s².
    pub fn covariance(&self, sigma2: Option<f64>) -> Option<DMatrix<f64>> {
        let s2 = sigma2.or_else(|| self.residual_variance())?;
        Some(self.inverse_normal_matrix().0 * s2)
    }

    /// The standard deviation of every parameter (see [`LmReport::covariance`]).
    pub fn standard_deviations(&self, sigma2: Option<f64>) -> Option<DVector<f64>> {
        let cov = self.covariance(sigma2)?;
        Some(DVector::from_iterator(
            cov.nrows(),
            (0..cov.nrows()).map(|i| cov[(i, i)].sqrt()),
        ))
    }
}

/// Minimises ½‖r(p)‖² from `start`.
pub fn minimize<P: LeastSquaresProblem + ?Sized>(
    problem: &P,
    start: &DVector<f64>,
    options: &LmOptions,
) -> Result<LmReport, LmError> {
    let n = problem.parameter_count();
    let m = problem.residual_count();
    if n == 0 || m < n || start.len() != n {
        return Err(LmError::Underdetermined {
            residuals: m,
            parameters: n,
        });
    }
    let mut p = start.clone();
    let mut r = DVector::zeros(m);
    problem.residuals(&p, &mut r)?;
    if !r.iter().all(|v| v.is_finite()) {
        return Err(LmError::NotFinite("starting"));
    }
    let mut cost = 0.5 * r.norm_squared();
    let mut jac = DMatrix::zeros(m, n);
    problem.jacobian(&p, &mut jac)?;
    let mut lambda = f64::NAN;
    let mut trial_r = DVector::zeros(m);
    let mut iterations = 0;
    let termination = loop {
        if !jac.iter().all(|v| v.is_finite()) {
            return Err(LmError::NotFinite("Jacobian's"));
        }
        let jtj = jac.transpose() * &jac;
        let gradient = jac.transpose() * &r;
        if gradient.amax() <= options.gradient_tolerance {
            break Termination::Gradient;
        }
        if iterations >= options.max_iterations {
            break Termination::MaxIterations;
        }
        iterations += 1;
        let diag_max = (0..n)
            .map(|i| jtj[(i, i)])
            .fold(0.0f64, f64::max)
            .max(1e-300);
        if lambda.is_nan() {
            lambda = options.initial_damping;
        }
        // Inner loop: raise the damping until a step lowers the cost.
        let mut stop = None;
        loop {
            let mut a = jtj.clone();
            for i in 0..n {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-9 * diag_max);
            }
            let step = match a.cholesky() {
                Some(ch) => ch.solve(&(-&gradient)),
                None => {
                    lambda *= 4.0;
                    if lambda > 1e32 {
                        stop = Some(Termination::Step);
                        break;
                    }
                    continue;
                }
            };
            if step.norm() <= options.step_tolerance * (p.norm() + options.step_tolerance) {
                stop = Some(Termination::Step);
                break;
            }
            let trial = problem.retract(&p, &step);
            let ok = problem.residuals(&trial, &mut trial_r).is_ok()
                && trial_r.iter().all(|v| v.is_finite());
            let trial_cost = if ok {
                0.5 * trial_r.norm_squared()
            } else {
                f64::INFINITY
            };
            if trial_cost < cost {
                let decrease = (cost - trial_cost) / cost.max(1e-300);
                p = trial;
                std::mem::swap(&mut r, &mut trial_r);
                cost = trial_cost;
                lambda = (lambda / 3.0).max(1e-12);
                problem.jacobian(&p, &mut jac)?;
                if decrease <= options.cost_tolerance {
                    stop = Some(Termination::Cost);
                }
                break;
            }
            lambda *= 4.0;
            if lambda > 1e32 {
                stop = Some(Termination::Cost);
                break;
            }
        }
        if let Some(t) = stop {
            break t;
        }
    };
    Ok(LmReport {
        params: p,
        residuals: r,
        jacobian: jac,
        cost,
        iterations,
        termination,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// y = a exp(−b x) + c, sampled with Gaussian noise.
    struct Decay {
        x: Vec<f64>,
        y: Vec<f64>,
    }

    impl LeastSquaresProblem for Decay {
        fn parameter_count(&self) -> usize {
            3
        }
        fn residual_count(&self) -> usize {
            self.x.len()
        }
        fn residuals(&self, p: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
            for (i, (&x, &y)) in self.x.iter().zip(&self.y).enumerate() {
                out[i] = p[0] * (-p[1] * x).exp() + p[2] - y;
            }
            Ok(())
        }
    }

    fn decay(noise: f64, seed: u64) -> Decay {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0.0, noise.max(1e-300)).unwrap();
        let x: Vec<f64> = (0..60).map(|i| i as f64 * 0.1).collect();
        let y = x
            .iter()
            .map(|&x| {
                5.0 * (-0.7 * x).exp()
                    + 1.5
                    + if noise > 0.0 {
                        normal.sample(&mut rng)
                    } else {
                        0.0
                    }
            })
            .collect();
        Decay { x, y }
    }

    #[test]
    fn exact_data_is_fitted_exactly_from_a_poor_start() {
        let problem = decay(0.0, 0);
        let report = minimize(
            &problem,
            &DVector::from_vec(vec![1.0, 0.1, 0.0]),
            &LmOptions::default(),
        )
        .unwrap();
        assert!((report.params[0] - 5.0).abs() < 1e-9, "{:?}", report.params);
        assert!((report.params[1] - 0.7).abs() < 1e-9);
        assert!((report.params[2] - 1.5).abs() < 1e-9);
        assert!(report.rms() < 1e-10);
    }

    #[test]
    fn reported_standard_deviations_match_the_observed_spread() {
        // 300 noisy repetitions: the spread of the estimates must match the
        // mean reported standard deviation. With 300 samples the sample std
        // itself has a relative standard error of 1/sqrt(2·300) ≈ 4 %, so a
        // 15 % band is a 3.5-sigma test.
        let mut b_estimates = Vec::new();
        let mut b_reported = Vec::new();
        for seed in 0..300 {
            let problem = decay(0.05, seed);
            let report = minimize(
                &problem,
                &DVector::from_vec(vec![4.0, 0.5, 1.0]),
                &LmOptions::default(),
            )
            .unwrap();
            b_estimates.push(report.params[1]);
            b_reported.push(report.standard_deviations(None).unwrap()[1]);
        }
        let mean = b_estimates.iter().sum::<f64>() / 300.0;
        let spread = (b_estimates.iter().map(|b| (b - mean).powi(2)).sum::<f64>() / 299.0).sqrt();
        let reported = b_reported.iter().sum::<f64>() / 300.0;
        assert!(
            (spread / reported - 1.0).abs() < 0.15,
            "spread {spread}, reported {reported}"
        );
        assert!((mean - 0.7).abs() < 4.0 * spread / 300f64.sqrt());
    }

    /// Two parameters of which only the sum is observable.
    struct SumOnly;
    impl LeastSquaresProblem for SumOnly {
        fn parameter_count(&self) -> usize {
            2
        }
        fn residual_count(&self) -> usize {
            3
        }
        fn residuals(&self, p: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
            for i in 0..3 {
                out[i] = p[0] + p[1] - 2.0 + 0.01 * i as f64;
            }
            Ok(())
        }
    }

    #[test]
    fn unobservable_parameters_are_reported_not_inverted() {
        let report = minimize(
            &SumOnly,
            &DVector::from_vec(vec![0.0, 0.0]),
            &LmOptions::default(),
        )
        .unwrap();
        assert!((report.params[0] + report.params[1] - 1.99).abs() < 1e-9);
        let (_, condition) = report.inverse_normal_matrix();
        assert!(condition > 1e12 || condition.is_infinite());
        let sd = report.standard_deviations(None).unwrap();
        assert!(sd[0].is_infinite() && sd[1].is_infinite());
    }

    /// y = a·x + b·1e-6·x²: parameters whose columns differ by 1e6 in scale.
    struct BadlyScaled;
    impl LeastSquaresProblem for BadlyScaled {
        fn parameter_count(&self) -> usize {
            2
        }
        fn residual_count(&self) -> usize {
            20
        }
        fn residuals(&self, p: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
            for i in 0..20 {
                let x = i as f64 * 100.0;
                let noise = if i % 2 == 0 { 0.01 } else { -0.01 };
                out[i] = p[0] * x + p[1] * 1e-6 * x * x - (2.0 * x + 3e-6 * x * x + noise);
            }
            Ok(())
        }
    }

    #[test]
    fn badly_scaled_parameters_keep_finite_uncertainties() {
        let report = minimize(
            &BadlyScaled,
            &DVector::from_vec(vec![0.0, 0.0]),
            &LmOptions::default(),
        )
        .unwrap();
        let sd = report.standard_deviations(None).unwrap();
        assert!(sd.iter().all(|s| s.is_finite() && *s > 0.0), "{sd:?}");
        // Equilibrated, the two columns are merely correlated, not singular.
        assert!(report.inverse_normal_matrix().1 < 1e4);
    }

    #[test]
    fn bad_problems_are_errors() {
        let short = Decay {
            x: vec![0.0, 1.0],
            y: vec![1.0, 2.0],
        };
        assert!(matches!(
            minimize(
                &short,
                &DVector::from_vec(vec![1.0, 1.0, 1.0]),
                &LmOptions::default()
            ),
            Err(LmError::Underdetermined { .. })
        ));
        let problem = decay(0.0, 0);
        assert!(matches!(
            minimize(
                &problem,
                &DVector::from_vec(vec![f64::NAN, 1.0, 1.0]),
                &LmOptions::default()
            ),
            Err(LmError::NotFinite(_))
        ));
        assert!(matches!(
            minimize(
                &problem,
                &DVector::from_vec(vec![1.0]),
                &LmOptions::default()
            ),
            Err(LmError::Underdetermined { .. })
        ));
    }
}
