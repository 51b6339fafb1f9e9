//! Robust orthogonal line fit with Tukey's bisquare weights.
//!
//! # Model
//!
//! The section centres `p_i = (x_i, y_i)` of one stripe lie on a line
//! `n · (p − c) = 0` (unit normal `n`, point `c`) up to noise and a few
//! outliers (speckle grains, dust, a section that caught the other stripe).
//! Seed 000 fits them "using a robust Bisquare method"; we make it
//! *orthogonal* (total least squares): the residual is the perpendicular
//! distance `r_i = n · (p_i − c)`, so a vertical stripe is fitted exactly as
//! well as a horizontal one (an ordinary `y = a + b x` regression cannot
//! represent a vertical line and is biased for steep ones).
//!
//! # Iteratively reweighted total least squares
//!
//! Given weights `w_i`, the weighted TLS line passes through the weighted
//! centroid `c = Σ w_i p_i / Σ w_i` with direction the major eigenvector of
//! the weighted scatter matrix `S = Σ w_i (p_i − c)(p_i − c)ᵀ`; for the 2x2
//! case the direction angle is `θ = ½ atan2(2 S_xy, S_xx − S_yy)`.
//! Tukey's bisquare (Beaton & Tukey 1974; the MATLAB `robustfit`
//! convention the seed's wording follows) sets
//!
//! ```text
//! s   = 1.4826 · median |r|    (robust scale: the MAD about 0, `robust_stats.rs`)
//! u_i = r_i / (4.685 s)
//! w_i = (1 − u_i²)²  if |u_i| < 1,  else 0   (an outlier)
//! ```
//!
//! 4.685 gives 95 % efficiency for Gaussian residuals; `s` is floored at
//! [`SCALE_FLOOR_PX`] (noise-free data would otherwise collapse it). The
//! scale is
//! re-estimated each iteration until it changes by less than 1 %, then held.
//! Starting from equal
//! weights, the fit and the weights are updated until the line moves by less
//! than 1e-6 px anywhere along the points' span (and 1e-8 rad in angle), or
//! 50 iterations: 1 % of the line's 1σ on a 1280-px stripe at noise 3
//! (~1e-4 px, 1.4e-6 rad), so the tolerance adds nothing measurable, and
//! it saves two of the five iterations a cross used to take.
//!
//! # Uncertainty
//!
//! With the final weights, the residual variance is
//! `σ_r² = Σ w_i r_i² / (Σ w_i − 2)`, and (the standard TLS line covariance,
//! the centroid making offset and angle uncorrelated)
//!
//! ```text
//! var(offset at c) = σ_r² / Σ w_i,    var(θ) = σ_r² / Σ w_i t_i²
//! ```
//!
//! with `t_i` the coordinate along the line from `c`. Neighbouring section
//! centres are not independent (speckle grains and the smoothing of a
//! stripe several pixels wide correlate them), so both variances are
//! inflated by the AR(1) factor `(1 + ρ)/(1 − ρ)`, ρ the lag-1
//! autocorrelation of the inlier residuals in their order along the line
//! (clamped to [0, 0.95]); without it the reported 1-sigma would be
//! optimistic by up to a factor 3 on speckled stripes.
//!
//! The AR(1) factor assumes an exponential correlation; speckle grains,
//! the stripe's own width and the pixel phase of a tilted stripe give
//! correlations of other shapes. So the fit also reports the *batch-means*
//! 1-sigma (the heteroscedasticity-and-autocorrelation-consistent sandwich
//! of the estimating equations, Flegal & Jones 2010): offset and angle are
//! the linear functionals `δo = Σ w̃_i e_i / Σ w̃_i` and
//! `δθ = Σ w̃_i t_i e_i / Σ w̃_i t_i²` of the point errors `e_i`; with the
//! inliers in line order cut into `B` consecutive batches `b` of about
//! [`BATCH_POINTS`] points each, longer than any correlation of the
//! centres, the batch sums `Σ_{i∈b} w̃_i r_i` are nearly independent and
//!
//! ```text
//! var(δo) ≈ B/(B − 2) · Σ_b (Σ_{i∈b} w̃_i r_i)² / (Σ w̃_i)²
//! var(δθ) ≈ B/(B − 2) · Σ_b (Σ_{i∈b} w̃_i t_i r_i)² / (Σ w̃_i t_i²)²
//! ```
//!
//! (B/(B − 2): the two fitted parameters). It needs no model of the
//! correlation, only that it is shorter than a batch.
//!
//! # Per-point uncertainty
//!
//! [`fit_line_bisquare_scaled`] takes a relative 1-sigma `s_i` per point
//! (a centre mapped through a lens model has its noise scaled by the
//! map's Jacobian, see [`super::undistorted_cross`]): the residuals are
//! standardised, `u_i = r_i / (4.685 s s_i)`, and the TLS weight is
//! `w̃_i = w_i / s_i²`; all `s_i = 1` is the plain fit.

use thiserror::Error;

use crate::pipeline::robust_stats::mad_sigma_about_zero;

/// Tukey's bisquare tuning constant (95 % Gaussian efficiency).
pub const BISQUARE_C: f64 = 4.685;

/// Smallest robust scale (px). On noise-free or quantised data (the coarse
/// candidates are half-pixel run midpoints) the MAD can be 0 or shrink with
/// every iteration together with the residuals, until the weights reject
/// every point; a thousandth of a pixel is far below any real image's
/// centre noise, so the floor only matters there.
pub const SCALE_FLOOR_PX: f64 = 1e-3;

/// Points per batch of the batch-means uncertainty: 32 section centres
/// span 32–64 px of stripe, several speckle grains and stripe widths.
pub const BATCH_POINTS: usize = 32;

/// Errors of the robust line fit.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LineFitError {
    /// Fewer than three points (a line and its scale need at least three).
    #[error("a line fit needs at least 3 points, got {count}")]
    TooFewPoints {
        /// Points given.
        count: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the offending point.
        index: usize,
    },
    /// All points coincide, or too few have weight left: no direction.
    #[error("the points do not determine a line (they coincide)")]
    Degenerate,
}

/// A fitted line with its per-point residuals and 1-sigma uncertainty.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LineFit {
    /// Weighted centroid of the inliers, x (px): a point of the line.
    pub point_x_px: f64,
    /// Weighted centroid of the inliers, y (px).
    pub point_y_px: f64,
    /// Unit direction, x component (sign: see [`LineFit::oriented`]).
    pub dir_x: f64,
    /// Unit direction, y component.
    pub dir_y: f64,
    /// Signed perpendicular residual of every input point (px), in input order.
    pub residuals_px: Vec<f64>,
    /// Final bisquare weight of every input point (0 = outlier).
    pub weights: Vec<f64>,
    /// Number of points with non-zero weight.
    pub inliers: usize,
    /// Robust residual scale 1.4826 · median|r| (px).
    pub scale_px: f64,
    /// Weighted residual rms (px).
    pub rms_px: f64,
    /// 1-sigma of the line's normal offset at the centroid (px).
    pub sigma_offset_px: f64,
    /// 1-sigma of the direction angle (rad).
    pub sigma_angle_rad: f64,
    /// Lag-1 autocorrelation of the inlier residuals used for the inflation.
    pub residual_autocorrelation: f64,
    /// Batch-means 1-sigma of the normal offset at the centroid (px); see
    /// the module doc. `None` with fewer than four batches.
    pub batch_sigma_offset_px: Option<f64>,
    /// Batch-means 1-sigma of the direction angle (rad).
    pub batch_sigma_angle_rad: Option<f64>,
    /// Iterations used.
    pub iterations: u32,
    /// Whether the convergence test was met within the iteration limit.
    pub converged: bool,
}

impl LineFit {
    /// The same line with its direction flipped, if needed, so that
    /// `dir · (ax, ay) >= 0`.
    pub fn oriented(mut self, ax: f64, ay: f64) -> Self {
        if self.dir_x * ax + self.dir_y * ay < 0.0 {
            self.dir_x = -self.dir_x;
            self.dir_y = -self.dir_y;
            for r in &mut self.residuals_px {
                *r = -*r;
            }
        }
        self
    }

    /// The 1-sigmas (offset px, angle rad) the cross uses: the batch-means
    /// estimate (see the module doc), or the AR(1)-inflated one for a line
    /// too short for four batches. On rendered distorted rigs the batch
    /// means track the real scatter (RMS error / RMS sigma 0.7–1.35 on
    /// speckled, saturated and noise-free images); the AR(1) factor, exact
    /// only for an exponential correlation, over-reported noise-free
    /// images by up to 1.7x.
    pub fn sigmas(&self) -> (f64, f64) {
        (
            self.batch_sigma_offset_px.unwrap_or(self.sigma_offset_px),
            self.batch_sigma_angle_rad.unwrap_or(self.sigma_angle_rad),
        )
    }

    /// The unit normal `(−dir_y, dir_x)`; residuals are measured along it.
    pub fn normal(&self) -> (f64, f64) {
        (-self.dir_y, self.dir_x)
    }
}

/// Fits a line to `points` (x, y in px) by bisquare-reweighted orthogonal
/// least squares with tuning constant `c` (use [`BISQUARE_C`]). `points`
/// should be in their order along the line (section order), which the
/// autocorrelation correction of the uncertainty uses.
pub fn fit_line_bisquare(points: &[(f64, f64)], c: f64) -> Result<LineFit, LineFitError> {
    fit_line_bisquare_from(points, c, None)
}

/// [`fit_line_bisquare`] started from given weights (e.g. those of a fit of
/// nearly the same points), which saves most iterations; `None` or weights
/// of the wrong length start from equal weights.
pub fn fit_line_bisquare_from(
    points: &[(f64, f64)],
    c: f64,
    start_weights: Option<&[f64]>,
) -> Result<LineFit, LineFitError> {
    fit_line_bisquare_scaled(points, None, c, start_weights)
}

/// [`fit_line_bisquare_from`] with a relative 1-sigma per point
/// (`sigma_scale[i] > 0`, see the module doc); `None` is all ones.
pub fn fit_line_bisquare_scaled(
    points: &[(f64, f64)],
    sigma_scale: Option<&[f64]>,
    c: f64,
    start_weights: Option<&[f64]>,
) -> Result<LineFit, LineFitError> {
    if let Some(s) = sigma_scale {
        if s.len() != points.len() {
            return Err(LineFitError::Degenerate);
        }
        if let Some(index) = s.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(LineFitError::NonFinite { index });
        }
    }
    let scale_of = |i: usize| sigma_scale.map_or(1.0, |s| s[i]);
    if points.len() < 3 {
        return Err(LineFitError::TooFewPoints {
            count: points.len(),
        });
    }
    if let Some(index) = points
        .iter()
        .position(|p| !p.0.is_finite() || !p.1.is_finite())
    {
        return Err(LineFitError::NonFinite { index });
    }
    let n = points.len();
    let mut weights = match start_weights {
        Some(w) if w.len() == n && w.iter().any(|&x| x > 0.0) => w.to_vec(),
        _ => vec![1.0; n],
    };
    let mut residuals = vec![0.0; n];
    let mut standardized = vec![0.0; n];
    let mut scratch = Vec::with_capacity(n);
    let inv_var: Vec<f64> = (0..n).map(|i| 1.0 / (scale_of(i) * scale_of(i))).collect();
    let tls_weights =
        |w: &[f64]| -> Vec<f64> { w.iter().zip(&inv_var).map(|(a, b)| a * b).collect() };
    let mut line = weighted_tls(points, &tls_weights(&weights))
        .or_else(|| {
            weights.iter_mut().for_each(|w| *w = 1.0);
            weighted_tls(points, &tls_weights(&weights))
        })
        .ok_or(LineFitError::Degenerate)?;
    let mut scale = 0.0;
    let mut scale_settled = false;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < 50 {
        iterations += 1;
        line.residuals(points, &mut residuals);
        for (i, (u, r)) in standardized.iter_mut().zip(&residuals).enumerate() {
            *u = r / scale_of(i);
        }
        // The scale is re-estimated until it settles (changes < 1 %), then
        // held: the MAD's two selections are most of an iteration's cost,
        // and a fixed preliminary scale is the classical M-estimator anyway.
        if !scale_settled {
            // About zero, not the median (`robust_stats.rs`): early on an
            // outlier drags the line so that every inlier shares an offset.
            // No residuals or a NaN one: the floor.
            let next = mad_sigma_about_zero(&standardized, &mut scratch)
                .unwrap_or(0.0)
                .max(SCALE_FLOOR_PX);
            scale_settled = iterations > 1 && (next - scale).abs() <= 0.01 * scale;
            scale = next;
        }
        let cut = c * scale;
        for (w, r) in weights.iter_mut().zip(&standardized) {
            let u = r / cut;
            *w = if u.abs() < 1.0 {
                (1.0 - u * u) * (1.0 - u * u)
            } else {
                0.0
            };
        }
        let next = weighted_tls(points, &tls_weights(&weights)).ok_or(LineFitError::Degenerate)?;
        let moved = line.distance_to(&next, points);
        line = next;
        if moved.0 < 1e-6 && moved.1 < 1e-8 {
            converged = true;
            break;
        }
    }
    line.residuals(points, &mut residuals);
    let inliers = weights.iter().filter(|&&w| w > 0.0).count();
    let sum_w: f64 = weights.iter().sum();
    if inliers < 3 || sum_w <= 2.0 {
        return Err(LineFitError::Degenerate);
    }
    // In units of the points' relative sigma: w̃ = w/s², r/s.
    let wt = tls_weights(&weights);
    let sum_wt: f64 = wt.iter().sum();
    let along: Vec<f64> = points
        .iter()
        .map(|p| (p.0 - line.cx) * line.dx + (p.1 - line.cy) * line.dy)
        .collect();
    let sum_wr2: f64 = wt.iter().zip(&residuals).map(|(w, r)| w * r * r).sum();
    let sum_wt2: f64 = wt.iter().zip(&along).map(|(w, t)| w * t * t).sum();
    if sum_wt2 <= 0.0 || sum_wt <= 0.0 {
        return Err(LineFitError::Degenerate);
    }
    // σ_r² of a unit-scale point (Σ w̃ r² = Σ w (r/s)²), with Σw − 2
    // degrees of freedom.
    let var_r = sum_wr2 / (sum_w - 2.0);
    let rho = lag1_autocorrelation(&standardized_of(&residuals, sigma_scale), &weights);
    let inflation = (1.0 + rho) / (1.0 - rho);
    let batch = batch_means(&wt, &residuals, &along, sum_wt, sum_wt2);
    let rms_px = (weights
        .iter()
        .zip(&residuals)
        .map(|(w, r)| w * r * r)
        .sum::<f64>()
        / sum_w)
        .sqrt();
    Ok(LineFit {
        point_x_px: line.cx,
        point_y_px: line.cy,
        dir_x: line.dx,
        dir_y: line.dy,
        residuals_px: residuals,
        weights,
        inliers,
        scale_px: scale,
        rms_px,
        sigma_offset_px: (var_r / sum_wt * inflation).sqrt(),
        sigma_angle_rad: (var_r / sum_wt2 * inflation).sqrt(),
        residual_autocorrelation: rho,
        batch_sigma_offset_px: batch.map(|b| b.0),
        batch_sigma_angle_rad: batch.map(|b| b.1),
        iterations,
        converged,
    })
}

/// A line through (cx, cy) with unit direction (dx, dy).
#[derive(Debug, Clone, Copy)]
struct RawLine {
    cx: f64,
    cy: f64,
    dx: f64,
    dy: f64,
}

impl RawLine {
    fn residuals(&self, points: &[(f64, f64)], out: &mut [f64]) {
        let (nx, ny) = (-self.dy, self.dx);
        for (r, p) in out.iter_mut().zip(points) {
            *r = nx * (p.0 - self.cx) + ny * (p.1 - self.cy);
        }
    }

    /// (largest offset change over the points' span, angle change) to `other`.
    fn distance_to(&self, other: &RawLine, points: &[(f64, f64)]) -> (f64, f64) {
        let cross = self.dx * other.dy - self.dy * other.dx;
        let dot = self.dx * other.dx + self.dy * other.dy;
        let angle = cross.atan2(dot).abs();
        let angle = angle.min(std::f64::consts::PI - angle);
        let (nx, ny) = (-other.dy, other.dx);
        let offset = (nx * (self.cx - other.cx) + ny * (self.cy - other.cy)).abs();
        // The angle change moves the ends of the point set by angle * half span.
        let span = points
            .iter()
            .map(|p| ((p.0 - other.cx) * other.dx + (p.1 - other.cy) * other.dy).abs())
            .fold(0.0, f64::max);
        (offset + angle * span, angle)
    }
}

fn weighted_tls(points: &[(f64, f64)], weights: &[f64]) -> Option<RawLine> {
    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (p, &w) in points.iter().zip(weights) {
        sw += w;
        sx += w * p.0;
        sy += w * p.1;
    }
    if sw <= 0.0 {
        return None;
    }
    let (cx, cy) = (sx / sw, sy / sw);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (p, &w) in points.iter().zip(weights) {
        let (u, v) = (p.0 - cx, p.1 - cy);
        sxx += w * u * u;
        sxy += w * u * v;
        syy += w * v * v;
    }
    if sxx + syy <= 0.0 {
        return None;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some(RawLine {
        cx,
        cy,
        dx: theta.cos(),
        dy: theta.sin(),
    })
}

fn standardized_of(residuals: &[f64], sigma_scale: Option<&[f64]>) -> Vec<f64> {
    match sigma_scale {
        Some(s) => residuals.iter().zip(s).map(|(r, s)| r / s).collect(),
        None => residuals.to_vec(),
    }
}

/// The batch-means 1-sigmas (offset px, angle rad) of the module doc;
/// `None` with fewer than four batches of inliers.
fn batch_means(
    wt: &[f64],
    residuals: &[f64],
    along: &[f64],
    sum_wt: f64,
    sum_wt2: f64,
) -> Option<(f64, f64)> {
    let inliers: Vec<usize> = (0..wt.len()).filter(|&i| wt[i] > 0.0).collect();
    let batches = inliers.len() / BATCH_POINTS;
    if batches < 4 {
        return None;
    }
    let (mut so, mut sa) = (0.0, 0.0);
    for b in 0..batches {
        // Equal shares of the inliers; the last batch takes the remainder.
        let lo = b * inliers.len() / batches;
        let hi = (b + 1) * inliers.len() / batches;
        let (mut o, mut a) = (0.0, 0.0);
        for &i in &inliers[lo..hi] {
            o += wt[i] * residuals[i];
            a += wt[i] * along[i] * residuals[i];
        }
        so += o * o;
        sa += a * a;
    }
    let correction = batches as f64 / (batches as f64 - 2.0);
    Some((
        (so * correction).sqrt() / sum_wt,
        (sa * correction).sqrt() / sum_wt2,
    ))
}

fn lag1_autocorrelation(residuals: &[f64], weights: &[f64]) -> f64 {
    let inl: Vec<f64> = residuals
        .iter()
        .zip(weights)
        .filter(|(_, &w)| w > 0.0)
        .map(|(r, _)| *r)
        .collect();
    if inl.len() < 10 {
        return 0.0;
    }
    let mean = inl.iter().sum::<f64>() / inl.len() as f64;
    let var: f64 = inl.iter().map(|r| (r - mean) * (r - mean)).sum();
    if var <= 0.0 {
        return 0.0;
    }
    let cov: f64 = inl.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    (cov / var).clamp(0.0, 0.95)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn noisy_line(n: usize, angle_deg: f64, noise: f64, seed: u64) -> Vec<(f64, f64)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g = Normal::new(0.0, noise).unwrap();
        let (dx, dy) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
        (0..n)
            .map(|i| {
                let t = i as f64 - n as f64 / 2.0;
                let e = g.sample(&mut rng);
                (100.0 + t * dx - e * dy, 50.0 + t * dy + e * dx)
            })
            .collect()
    }

    #[test]
    fn vertical_and_horizontal_lines_are_fitted_alike() {
        // 1000 points, noise 0.1 px: sigma(angle) = 0.1 / sqrt(Σt²) with
        // Σt² = n³/12 = 8.3e7, i.e. 1.1e-5 rad; assert within 5 sigma.
        for angle in [0.0, 3.0, 45.0, 90.0, 91.0, -89.5] {
            let pts = noisy_line(1000, angle, 0.1, 3);
            let fit = fit_line_bisquare(&pts, BISQUARE_C).unwrap();
            let got = fit.dir_y.atan2(fit.dir_x).to_degrees();
            let mut diff = (got - angle).rem_euclid(180.0);
            if diff > 90.0 {
                diff -= 180.0;
            }
            assert!(diff.abs().to_radians() < 5.5e-5, "{angle}: {got}");
            assert!(fit.converged);
            // Reported sigma matches the formula within 20 %.
            assert!(
                (fit.sigma_angle_rad / 1.1e-5 - 1.0).abs() < 0.2,
                "{}",
                fit.sigma_angle_rad
            );
        }
    }

    #[test]
    fn outliers_are_rejected_and_reported() {
        let mut pts = noisy_line(200, 1.0, 0.05, 4);
        for i in (0..200).step_by(20) {
            pts[i].1 += 5.0; // 100 sigma off the line
        }
        let fit = fit_line_bisquare(&pts, BISQUARE_C).unwrap();
        for i in 0..200 {
            assert_eq!(fit.weights[i] == 0.0, i % 20 == 0, "point {i}");
        }
        assert_eq!(fit.inliers, 190);
        // Scale 1.4826 · MAD of 0.05 px noise, within 20 %.
        assert!((fit.scale_px / 0.05 - 1.0).abs() < 0.2, "{}", fit.scale_px);
        let angle = fit.dir_y.atan2(fit.dir_x).to_degrees();
        // sigma(angle) = 0.05/sqrt(190³/12) = 6.5e-5 rad = 0.0037°; 5 sigma.
        assert!((angle - 1.0).abs() < 0.02, "{angle}");
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert_eq!(
            fit_line_bisquare(&[(0.0, 0.0), (1.0, 1.0)], BISQUARE_C),
            Err(LineFitError::TooFewPoints { count: 2 })
        );
        assert_eq!(
            fit_line_bisquare(&[(0.0, 0.0), (f64::NAN, 1.0), (2.0, 2.0)], BISQUARE_C),
            Err(LineFitError::NonFinite { index: 1 })
        );
        assert_eq!(
            fit_line_bisquare(&[(1.0, 1.0); 5], BISQUARE_C),
            Err(LineFitError::Degenerate)
        );
    }

    #[test]
    fn exact_points_converge_immediately() {
        let pts: Vec<_> = (0..10).map(|i| (i as f64, 2.0 * i as f64 + 1.0)).collect();
        let fit = fit_line_bisquare(&pts, BISQUARE_C).unwrap();
        assert!(fit.converged);
        assert!((fit.dir_y / fit.dir_x - 2.0).abs() < 1e-12);
        assert!(fit.sigma_angle_rad < 1e-12);
    }

    #[test]
    fn quantised_points_with_one_step_keep_their_inliers() {
        // 39 points exactly on y = 150 and one half a pixel off (the coarse
        // candidates of a noise-free image): the outlier goes, the rest stay.
        let mut pts: Vec<(f64, f64)> = (0..40).map(|i| (5.0 + 10.0 * i as f64, 150.0)).collect();
        pts[19].1 = 150.5;
        let fit = fit_line_bisquare(&pts, BISQUARE_C).unwrap();
        assert_eq!(fit.inliers, 39);
        assert_eq!(fit.weights[19], 0.0);
        assert!((fit.point_y_px - 150.0).abs() < 1e-9 && fit.dir_y.abs() < 1e-12);
    }
}
