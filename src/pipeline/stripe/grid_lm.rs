//! Levenberg–Marquardt fit of `A exp(−(u − μ)²/2σ²)` to samples on the
//! pixel grid, with the exponentials by recurrence.
//!
//! The same model and cost as [`super::gauss_fit::refine_lm`] (ordinary
//! least squares, the maximum-likelihood estimate for additive Gaussian
//! noise), specialised to what a cross-section is: samples at consecutive
//! integer positions `j = first..=last` (offset `u_j = j − origin`), some
//! of them masked out (the saturation rule). On such a grid
//!
//! ```text
//! e_j = exp(−(j − m)²/2σ²),   m = origin + μ
//! e_{j+1} = e_j ρ_j,  ρ_j = exp(−(2(j − m) + 1)/2σ²),  ρ_{j+1} = ρ_j q,  q = exp(−1/σ²)
//! ```
//!
//! (and likewise downwards), so one pass over a window costs three `exp` (`q`, `e`, `ρ` at the
//! start; `λ₀ = q/ρ₀`)
//! instead of one per sample. Walking outwards from the sample nearest the
//! centre keeps every factor ≤ 1 beyond it: the products only decrease, the
//! relative rounding error grows by ~1e-16 per step.
//!
//! The pass accumulates moments of `e²` and `e r` rather than products of
//! Jacobian columns (see [`moments`]). Each iteration is one pass: at the
//! trial parameters it evaluates the
//! cost and, in the same loop, the gradient and `JᵀJ` there; if the cost
//! went down the step is accepted and those sums give the next step at no
//! extra pass, otherwise the damping grows and the trial is discarded. A
//! step too small to matter is not evaluated at all.

use super::gauss_fit::{solve3, GaussFit};

/// A step below this (px, centre and width) ends the iteration and is
/// taken without evaluating it: Gauss–Newton converges quadratically, so
/// the error left after it is of order step²/σ, ≤ 1e-6 px, four orders
/// below a section's noise.
pub const CONVERGED_PX: f64 = 3e-3;

/// Sums of one pass at given parameters.
struct Pass {
    cost: f64,
    jtj: [[f64; 3]; 3],
    grad: [f64; 3],
}

/// Moments of one pass: `M_k = Σ e² d^k` (k = 0..4) and `R_k = Σ e r d^k`
/// (k = 0..2), `d = j − m`, `r = z_j − A e_j`. With `J = (e, A e d/σ²,
/// A e d²/σ³)`, `JᵀJ` and `Jᵀr` are these moments times powers of `A/σ`,
/// and the cost is `Σz² − 2A R₀ − A² M₀`: eight sums per sample instead
/// of ten products of Jacobian columns (the loop keeps its accumulators in
/// registers).
#[inline(always)]
fn moments(z: f64, d: f64, e: f64, a: f64, acc: &mut [f64; 8]) {
    let e2 = e * e;
    let er = e * (z - a * e);
    let d2 = d * d;
    let e2d2 = e2 * d2;
    acc[0] += e2;
    acc[1] += e2 * d;
    acc[2] += e2d2;
    acc[3] += e2d2 * d;
    acc[4] += e2d2 * d2;
    acc[5] += er;
    acc[6] += er * d;
    acc[7] += er * d2;
}

/// Cost, `JᵀJ` and `Jᵀr` of the model `(a, mu, s)` over the samples
/// `first + k` with `mask[k]` (`z2` their `Σ z²`), `u_j = j − origin`.
fn pass(
    z: &[f64],
    mask: &[bool],
    first: usize,
    origin: f64,
    z2: f64,
    (a, mu, s): (f64, f64, f64),
) -> Pass {
    let last = first + mask.len() - 1;
    let zs = &z[first..=last];
    let m = origin + mu;
    let inv2s2 = 0.5 / (s * s);
    let q = (-2.0 * inv2s2).exp();
    let k0 = (m.max(first as f64).min(last as f64) + 0.5) as usize - first;
    let d0 = (k0 + first) as f64 - m;
    let e0 = (-d0 * d0 * inv2s2).exp();
    let rho0 = (-(2.0 * d0 + 1.0) * inv2s2).exp();
    let mut acc = [0.0f64; 8];
    // Upwards from k0: e_{j+1} = e_j ρ_j.
    let (mut e, mut rho, mut d) = (e0, rho0, d0);
    for (&zk, &use_k) in zs[k0..].iter().zip(&mask[k0..]) {
        if use_k {
            moments(zk, d, e, a, &mut acc);
        }
        e *= rho;
        rho *= q;
        d += 1.0;
    }
    // Downwards from k0 − 1: e_{j−1} = e_j λ_j, λ_j = exp((2(j − m) − 1)/2σ²).
    // λ₀ ρ₀ = exp(−1/σ²) = q: one exp fewer (ρ₀ ≥ exp(−1/σ²) as |d₀| ≤ ½).
    let (mut e, mut lambda, mut d) = (e0, q / rho0, d0);
    for (&zk, &use_k) in zs[..k0].iter().zip(&mask[..k0]).rev() {
        e *= lambda;
        lambda *= q;
        d -= 1.0;
        if use_k {
            moments(zk, d, e, a, &mut acc);
        }
    }
    let [m0, m1, m2, m3, m4, r0, r1, r2] = acc;
    let (g1, g2) = (a / (s * s), a / (s * s * s));
    let jtj01 = g1 * m1;
    let jtj02 = g2 * m2;
    let jtj11 = g1 * g1 * m2;
    let jtj12 = g1 * g2 * m3;
    let jtj22 = g2 * g2 * m4;
    Pass {
        cost: (z2 - 2.0 * a * r0 - a * a * m0).max(0.0),
        jtj: [
            [m0, jtj01, jtj02],
            [jtj01, jtj11, jtj12],
            [jtj02, jtj12, jtj22],
        ],
        grad: [r0, g1 * r1, g2 * r2],
    }
}

/// Refines `start` (`center` relative to `origin`) on the samples
/// `first + k` of `z` with `mask[k]` by at most `max_iter`
/// Levenberg–Marquardt steps. Converged when a step moves the centre and
/// width by less than [`CONVERGED_PX`]; that step is taken without a pass.
/// `None` if fewer than 4 samples or the fit degenerates.
pub fn refine_lm_grid(
    z: &[f64],
    mask: &[bool],
    first: usize,
    origin: f64,
    start: GaussFit,
    max_iter: u32,
) -> Option<GaussFit> {
    if mask.is_empty() || first + mask.len() > z.len() {
        return None;
    }
    let mut p = (start.amplitude, start.center, start.sigma);
    if !(p.2 > 0.0 && p.0.is_finite() && p.1.is_finite() && p.2.is_finite()) {
        return None;
    }
    let (used, z2) = mask
        .iter()
        .zip(&z[first..first + mask.len()])
        .filter(|(&m, _)| m)
        .fold((0usize, 0.0), |(n, s), (_, &zk)| (n + 1, s + zk * zk));
    if used < 4 {
        return None;
    }
    let mut cur = pass(z, mask, first, origin, z2, p);
    let mut lambda = 1e-6;
    let mut converged = false;
    let mut iterations = 0;
    let mut trials = 0;
    while iterations < max_iter && trials < 4 * max_iter + 8 {
        trials += 1;
        let mut damped = cur.jtj;
        for (k, row) in damped.iter_mut().enumerate() {
            row[k] *= 1.0 + lambda;
        }
        let Some(step) = solve3(&damped, &cur.grad) else {
            lambda *= 10.0;
            continue;
        };
        if step[1].abs() < CONVERGED_PX && step[2].abs() < CONVERGED_PX {
            // Taken without evaluating it: near the minimum the Gauss–Newton
            // step is exact to second order.
            p = (p.0 + step[0], p.1 + step[1], p.2 + step[2]);
            converged = true;
            break;
        }
        let next = (p.0 + step[0], p.1 + step[1], p.2 + step[2]);
        if !(next.2 > 0.0 && next.0.is_finite() && next.1.is_finite() && next.2.is_finite()) {
            lambda *= 10.0;
            continue;
        }
        let trial = pass(z, mask, first, origin, z2, next);
        if trial.cost > cur.cost {
            lambda *= 10.0;
            continue;
        }
        p = next;
        cur = trial;
        iterations += 1;
        lambda = (lambda * 0.1).max(1e-12);
    }
    let n = used;
    let dof = n.saturating_sub(3).max(1) as f64;
    let j = &cur.jtj;
    let det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1])
        - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
    let var_mu = if det.abs() > 1e-300 {
        (j[0][0] * j[2][2] - j[0][2] * j[2][0]) / det * cur.cost / dof
    } else {
        f64::INFINITY
    };
    Some(GaussFit {
        amplitude: p.0,
        center: p.1,
        sigma: p.2,
        sigma_center: var_mu.max(0.0).sqrt(),
        rms: (cur.cost / n as f64).sqrt(),
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::stripe::gauss_fit::refine_lm;

    #[test]
    fn recurrence_matches_direct_exponentials_and_refine_lm() {
        // Noisy samples (a fixed pseudo-random pattern), a masked core: the
        // grid fit must land where the generic fit does.
        let (mu, sigma, amp, origin) = (0.37, 2.3, 180.0, 20.5);
        let z: Vec<f64> = (0..41)
            .map(|j| {
                let d = j as f64 - origin - mu;
                amp * (-d * d / (2.0 * sigma * sigma)).exp()
                    + 3.0 * ((j * 7919 % 13) as f64 / 6.0 - 1.0)
            })
            .collect();
        let masked = |j: usize| !(19..=22).contains(&j);
        let mask: Vec<bool> = (8..=33).map(masked).collect();
        let start = GaussFit {
            amplitude: 170.0,
            center: 0.2,
            sigma: 2.0,
            sigma_center: 0.0,
            rms: 0.0,
            converged: false,
        };
        let grid = refine_lm_grid(&z, &mask, 8, origin, start, 20).unwrap();
        let (u, zs): (Vec<f64>, Vec<f64>) = (8..=33)
            .filter(|&j| masked(j))
            .map(|j| (j as f64 - origin, z[j]))
            .unzip();
        let generic = refine_lm(&u, &zs, start, 50).unwrap();
        // refine_lm stops after applying a step < 1e-5, this after taking
        // one < CONVERGED_PX unevaluated: the same minimum to 2e-5 px, three
        // orders below the noise of a section (0.02 px here).
        assert!(
            (grid.center - generic.center).abs() < 2e-5,
            "{grid:?} {generic:?}"
        );
        assert!((grid.sigma - generic.sigma).abs() < 1e-4);
        assert!((grid.amplitude - generic.amplitude).abs() < 2e-2);
        assert!(grid.converged);
        // refine_lm takes JᵀJ one step before its final point, this at it.
        assert!((grid.sigma_center - generic.sigma_center).abs() < 1e-3 * generic.sigma_center);
    }

    #[test]
    fn degenerate_inputs_are_refused() {
        let z = vec![1.0; 10];
        let start = GaussFit {
            amplitude: 1.0,
            center: 0.0,
            sigma: -1.0,
            sigma_center: 0.0,
            rms: 0.0,
            converged: false,
        };
        assert!(refine_lm_grid(&z, &[true; 10], 0, 5.0, start, 5).is_none());
        let start = GaussFit {
            sigma: 1.0,
            ..start
        };
        assert!(refine_lm_grid(&z, &[true; 3], 0, 1.0, start, 5).is_none());
        assert!(refine_lm_grid(&z, &[true; 10], 3, 5.0, start, 5).is_none());
        assert!(refine_lm_grid(&z, &[], 0, 5.0, start, 5).is_none());
    }
}
