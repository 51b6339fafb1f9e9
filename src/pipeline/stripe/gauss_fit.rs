//! Least-squares fit of a 1-D Gaussian `f(u) = A exp(−(u − μ)² / 2σ²)`.
//!
//! Seed 000, "Image Processing and Centerline Extraction via IGCF
//! Algorithm", fits `f(y) = A e^{−(y−y0)²/2σ²}` to the selected pixels of a
//! cross-section; `y0` is the sub-pixel centre. The seed does not say how.
//! We do it in two stages:
//!
//! 1. **Weighted log-parabola** (Caruana's transform with Guo's weights,
//!    H. Guo, IEEE Signal Processing Magazine 28(5), 2011): `ln f` is the
//!    parabola `a + b u + c u²`, and minimising
//!    `Σ z_i² (ln z_i − a − b u_i − c u_i²)²` over the samples with `z_i > 0`
//!    is one 3x3 linear solve. The weights `z_i²` undo the log transform's
//!    amplification of noise on small samples (`var(ln z) ≈ σ_n²/z²`). Then
//!    `μ = −b/2c`, `σ² = −1/2c`, `A = exp(a − b²/4c)`. Closed form, no start
//!    value, but still biased: noise enters nonlinearly through the log.
//! 2. **Levenberg–Marquardt** on the original model and the original
//!    (additive, homoscedastic) noise, started from stage 1: the maximum
//!    likelihood estimate for Gaussian sensor noise, unbiased to first order.
//!    The 5–9 samples make each iteration a handful of `exp` calls and a 3x3
//!    solve; stage 1 is so close that 2–4 iterations converge (|Δμ| < 1e-7).
//!
//! Why not stage 1 alone: on a saturated stripe the remaining samples are
//! the flanks, where the log-parabola's noise bias is largest; the
//! LM step removes it for a few hundred nanoseconds. Why not LM alone: it
//! needs a start, and the log-parabola is the best cheap one.
//!
//! The 1-sigma of μ is `sqrt(s² [(JᵀJ)⁻¹]_μμ)`, `s²` the residual variance.

/// The result of a Gaussian fit (positions in the caller's `u` coordinate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussFit {
    /// Amplitude A (gray).
    pub amplitude: f64,
    /// Centre μ.
    pub center: f64,
    /// Width σ (> 0).
    pub sigma: f64,
    /// 1-sigma of the centre from the fit's covariance.
    pub sigma_center: f64,
    /// Residual rms (gray).
    pub rms: f64,
    /// Whether LM met its convergence test.
    pub converged: bool,
}

/// The weighted log-parabola (stage 1) over samples with `z > 0`; `None` if
/// fewer than 3 such samples or the parabola opens upwards.
pub fn log_parabola(u: &[f64], z: &[f64]) -> Option<GaussFit> {
    // Normal equations of Σ w (ln z − a − b u − c u²)², w = z².
    let mut m = [[0.0f64; 3]; 3];
    let mut rhs = [0.0f64; 3];
    let mut count = 0;
    for (&ui, &zi) in u.iter().zip(z) {
        if zi <= 0.0 {
            continue;
        }
        count += 1;
        let w = zi * zi;
        let l = zi.ln();
        let basis = [1.0, ui, ui * ui];
        for r in 0..3 {
            rhs[r] += w * basis[r] * l;
            for c in r..3 {
                m[r][c] += w * basis[r] * basis[c];
            }
        }
    }
    if count < 3 {
        return None;
    }
    m[1][0] = m[0][1];
    m[2][0] = m[0][2];
    m[2][1] = m[1][2];
    let [a, b, c] = solve3(&m, &rhs)?;
    if c >= 0.0 || !c.is_finite() {
        return None;
    }
    let center = -b / (2.0 * c);
    let sigma = (-1.0 / (2.0 * c)).sqrt();
    let amplitude = (a - b * b / (4.0 * c)).exp();
    (center.is_finite() && sigma.is_finite() && amplitude.is_finite()).then_some(GaussFit {
        amplitude,
        center,
        sigma,
        sigma_center: f64::INFINITY,
        rms: f64::INFINITY,
        converged: false,
    })
}

/// Levenberg–Marquardt refinement from `start` (stage 2). Returns `None`
/// if the fit degenerates (σ ≤ 0, non-finite values). Converged when the
/// centre and width move by less than 1e-5 px: Gauss–Newton converges
/// quadratically here, so the remaining error is ~1e-10 px, and even the
/// step itself is four orders of magnitude below a section's noise.
pub fn refine_lm(u: &[f64], z: &[f64], start: GaussFit, max_iter: u32) -> Option<GaussFit> {
    let n = u.len();
    if n < 4 || z.len() != n {
        return None;
    }
    // The exponentials of the current parameters are kept between
    // iterations: one pass of `exp` per accepted step.
    let mut stack = [[0.0f64; 64]; 2];
    let mut heap;
    let (cur, trial): (&mut [f64], &mut [f64]) = if n <= 64 {
        let (a, b) = stack.split_at_mut(1);
        (&mut a[0][..n], &mut b[0][..n])
    } else {
        heap = vec![0.0f64; 2 * n];
        heap.split_at_mut(n)
    };
    let (mut a, mut mu, mut s) = (start.amplitude, start.center, start.sigma);
    if !(s > 0.0 && a.is_finite() && mu.is_finite() && s.is_finite()) {
        return None;
    }
    let mut cost = exps_and_cost(u, z, a, mu, s, cur);
    let mut lambda = 1e-6;
    let mut converged = false;
    let mut jtj = [[0.0f64; 3]; 3];
    for _ in 0..max_iter {
        let mut g = [0.0f64; 3];
        jtj = [[0.0f64; 3]; 3];
        let inv_s2 = 1.0 / (s * s);
        for i in 0..n {
            let d = u[i] - mu;
            let e = cur[i];
            let model = a * e;
            let r = z[i] - model;
            let j = [e, model * d * inv_s2, model * d * d * inv_s2 / s];
            for p in 0..3 {
                g[p] += j[p] * r;
                for q in p..3 {
                    jtj[p][q] += j[p] * j[q];
                }
            }
        }
        jtj[1][0] = jtj[0][1];
        jtj[2][0] = jtj[0][2];
        jtj[2][1] = jtj[1][2];
        let mut accepted = None;
        for _ in 0..8 {
            let mut damped = jtj;
            for (p, row) in damped.iter_mut().enumerate() {
                row[p] *= 1.0 + lambda;
            }
            let Some(step) = solve3(&damped, &g) else {
                lambda *= 10.0;
                continue;
            };
            let (na, nmu, ns) = (a + step[0], mu + step[1], s + step[2]);
            if !(ns > 0.0 && na.is_finite() && nmu.is_finite() && ns.is_finite()) {
                lambda *= 10.0;
                continue;
            }
            let next = exps_and_cost(u, z, na, nmu, ns, trial);
            if next <= cost {
                accepted = Some((na, nmu, ns, next, step));
                lambda = (lambda * 0.1).max(1e-12);
                break;
            }
            lambda *= 10.0;
        }
        let Some((na, nmu, ns, next, step)) = accepted else {
            // No step lowers the cost: at the minimum to rounding.
            converged = true;
            break;
        };
        a = na;
        mu = nmu;
        s = ns;
        cost = next;
        cur.copy_from_slice(trial);
        if step[1].abs() < 1e-5 && step[2].abs() < 1e-5 {
            converged = true;
            break;
        }
    }
    let dof = n.saturating_sub(3).max(1) as f64;
    let var_r = cost / dof;
    let var_mu = inverse_diag1(&jtj).unwrap_or(f64::INFINITY) * var_r;
    Some(GaussFit {
        amplitude: a,
        center: mu,
        sigma: s,
        sigma_center: var_mu.max(0.0).sqrt(),
        rms: (cost / n as f64).sqrt(),
        converged,
    })
}

/// Fills `e` with `exp(−(u−μ)²/2σ²)` and returns the sum of squared residuals.
fn exps_and_cost(u: &[f64], z: &[f64], a: f64, mu: f64, s: f64, e: &mut [f64]) -> f64 {
    let inv = 0.5 / (s * s);
    let mut cost = 0.0;
    for i in 0..u.len() {
        let d = u[i] - mu;
        e[i] = (-d * d * inv).exp();
        let r = z[i] - a * e[i];
        cost += r * r;
    }
    cost
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Solves the symmetric system `m x = b` (normal equations) by its
/// adjugate; `None` if `m` is (nearly) singular.
pub fn solve3(m: &[[f64; 3]; 3], b: &[f64; 3]) -> Option<[f64; 3]> {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[1][2];
    let c01 = m[0][2] * m[1][2] - m[0][1] * m[2][2];
    let c02 = m[0][1] * m[1][2] - m[0][2] * m[1][1];
    let c11 = m[0][0] * m[2][2] - m[0][2] * m[0][2];
    let c12 = m[0][1] * m[0][2] - m[0][0] * m[1][2];
    let c22 = m[0][0] * m[1][1] - m[0][1] * m[0][1];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    // Normal matrices are positive semi-definite: the largest element is
    // on the diagonal.
    let scale = m[0][0].abs().max(m[1][1].abs()).max(m[2][2].abs());
    if !det.is_finite() || det.abs() <= 1e-300 || det.abs() < 1e-14 * scale * scale * scale {
        return None;
    }
    let inv = 1.0 / det;
    Some([
        (c00 * b[0] + c01 * b[1] + c02 * b[2]) * inv,
        (c01 * b[0] + c11 * b[1] + c12 * b[2]) * inv,
        (c02 * b[0] + c12 * b[1] + c22 * b[2]) * inv,
    ])
}

/// Element (1, 1) of the inverse of a symmetric 3x3 matrix.
fn inverse_diag1(m: &[[f64; 3]; 3]) -> Option<f64> {
    let det = det3(m);
    (det.abs() > 1e-300).then(|| (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(mu: f64, sigma: f64, amp: f64, n: i32) -> (Vec<f64>, Vec<f64>) {
        let u: Vec<f64> = (-n..=n).map(|i| i as f64).collect();
        let z = u
            .iter()
            .map(|&x| amp * (-(x - mu) * (x - mu) / (2.0 * sigma * sigma)).exp())
            .collect();
        (u, z)
    }

    #[test]
    fn exact_gaussian_is_recovered_by_both_stages() {
        let (u, z) = samples(0.37, 2.1, 180.0, 4);
        let lp = log_parabola(&u, &z).unwrap();
        assert!((lp.center - 0.37).abs() < 1e-10 && (lp.sigma - 2.1).abs() < 1e-10);
        let lm = refine_lm(&u, &z, lp, 10).unwrap();
        assert!((lm.center - 0.37).abs() < 1e-9 && (lm.amplitude - 180.0).abs() < 1e-6);
        assert!(lm.converged);
    }

    #[test]
    fn lm_recovers_from_a_rough_start() {
        let (u, z) = samples(-0.8, 1.6, 90.0, 4);
        let start = GaussFit {
            amplitude: 60.0,
            center: 0.0,
            sigma: 2.5,
            sigma_center: 0.0,
            rms: 0.0,
            converged: false,
        };
        let lm = refine_lm(&u, &z, start, 50).unwrap();
        assert!((lm.center + 0.8).abs() < 1e-8, "{lm:?}");
    }

    #[test]
    fn flat_or_empty_data_is_refused() {
        assert!(log_parabola(&[0.0, 1.0, 2.0], &[0.0, 0.0, 0.0]).is_none());
        // An upward parabola (a valley) has no Gaussian.
        assert!(log_parabola(&[-1.0, 0.0, 1.0], &[5.0, 1.0, 5.0]).is_none());
        assert!(refine_lm(
            &[0.0],
            &[1.0],
            log_parabola(&[-1.0, 0.0, 1.0], &[1.0, 2.0, 1.0]).unwrap(),
            5
        )
        .is_none());
    }
}
