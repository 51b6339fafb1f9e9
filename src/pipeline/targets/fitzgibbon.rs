//! Fitzgibbon's direct ellipse-specific least squares (seed 001 §2.1,
//! eq. 4–7; Fitzgibbon, Pilu & Fisher, PAMI 1999) in the numerically stable
//! form of Halíř & Flusser (WSCG 1998), on Hartley-normalised data.
//!
//! # Model
//!
//! Minimise the algebraic distance E = ‖Dθ‖² = θᵀSθ (eq. 4, S = DᵀD the
//! scatter matrix of the design matrix D of eq. 5) subject to the
//! ellipse-specific constraint θᵀNθ = 4AC − B² = 1 (eq. 6–7). Lagrange gives
//! the generalised eigenproblem Sθ = λNθ, whose only positive eigenvalue
//! belongs to the ellipse.
//!
//! # Halíř–Flusser reduction
//!
//! N is zero outside its top-left 3x3 block, so split θ = [a1; a2] with
//! a1 = (A, B, C), a2 = (D, E, F) and S = [S1 S2; S2ᵀ S3]. The lower block
//! rows give a2 = −S3⁻¹S2ᵀa1, and the remaining 3x3 problem is
//! M_r a1 = λ C1 a1 with M_r = S1 − S2 S3⁻¹ S2ᵀ (symmetric, positive
//! semi-definite) and C1 = [0 0 2; 0 −1 0; 2 0 0]. This removes the singular
//! N from the eigenproblem, which is what makes the original formulation
//! unstable. Instead of Halíř–Flusser's non-symmetric C1⁻¹M_r we factor
//! M_r = LLᵀ (Cholesky) and solve the *symmetric* problem
//! K w = μ w, K = L⁻¹C1L⁻ᵀ, μ = 1/λ, a1 = L⁻ᵀw: the ellipse is the
//! eigenvector of the largest (the only positive) μ, found with a symmetric
//! eigensolver that cannot return complex pairs. For exact data M_r is
//! singular; a relative ridge of 1e-12·trace keeps the Cholesky defined
//! without moving the solution measurably.
//!
//! # Conditioning (Hartley)
//!
//! Pixel coordinates of ~1000 make the columns x², x, 1 of D differ by six
//! orders of magnitude. Points are translated to their centroid and scaled so
//! that their RMS distance from it is √2; the fitted conic is mapped back by
//! [`Normalisation::denormalise`].
//!
//! The same constrained solver serves the point-line fit
//! (`patraucean.rs`): only the scatter matrix differs.

use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector3};

use super::conic::Conic;
use super::edges::EdgePoint;
use super::lanes::Lanes4;
pub use super::scatter::point_row;
use super::scatter::{PointMoments, Scatter};
use super::uncertainty::{conic_centre_covariance, scale_covariance};
use super::{EllipseFit, FitError};

/// Hartley normalisation: p' = (p − mean)·scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    /// Mean x of the data (px).
    pub mean_x: f64,
    /// Mean y of the data (px).
    pub mean_y: f64,
    /// Scale factor (1/px) making the RMS distance from the mean √2.
    pub scale: f64,
}

impl Normalisation {
    /// The normalisation of a set of points, or `None` if they coincide.
    ///
    /// Hartley's scaling with the RMS instead of the mean distance (both
    /// condition the scatter matrix alike): one pass and one square root
    /// instead of one per point, which was a tenth of a target's fit time.
    /// The coordinates are ROI-local (tens of px), so `Σ(x²+y²)/n − |mean|²`
    /// loses no significant digits.
    pub fn of_points(points: impl Iterator<Item = (f64, f64)>) -> Option<Self> {
        let mut n = 0usize;
        let (mut sx, mut sy, mut s2) = (0.0, 0.0, 0.0);
        for (x, y) in points {
            sx += x;
            sy += y;
            s2 += x * x + y * y;
            n += 1;
        }
        if n == 0 {
            return None;
        }
        let inv_n = 1.0 / n as f64;
        let (mean_x, mean_y) = (sx * inv_n, sy * inv_n);
        let mean_sq = (s2 * inv_n - (mean_x * mean_x + mean_y * mean_y)).max(0.0);
        let rms_dist = mean_sq.sqrt();
        (rms_dist > 1e-12 && rms_dist.is_finite()).then(|| Self {
            mean_x,
            mean_y,
            scale: std::f64::consts::SQRT_2 / rms_dist,
        })
    }

    /// A point in normalised coordinates.
    #[inline]
    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        (
            (x - self.mean_x) * self.scale,
            (y - self.mean_y) * self.scale,
        )
    }

    /// Four points in normalised coordinates.
    #[inline(always)]
    pub fn apply4<L: Lanes4>(&self, x: L, y: L) -> (L, L) {
        (
            (x - L::splat(self.mean_x)) * self.scale,
            (y - L::splat(self.mean_y)) * self.scale,
        )
    }

    /// The conic in pixel coordinates of a conic fitted in normalised ones:
    /// with p' = T p, pᵀ(TᵀC'T)p = 0.
    pub fn denormalise(&self, c: &Conic) -> Conic {
        let s = self.scale;
        let t = Matrix3::new(
            s,
            0.0,
            -s * self.mean_x,
            0.0,
            s,
            -s * self.mean_y,
            0.0,
            0.0,
            1.0,
        );
        Conic::from_matrix(&(t.transpose() * c.matrix() * t))
    }
}

/// Minimises θᵀSθ subject to 4AC − B² = 1 (Halíř–Flusser, see the module
/// essay). Returns θ scaled to unit norm.
pub fn solve_ellipse_constrained(s: &Matrix6<f64>) -> Result<[f64; 6], FitError> {
    if !s.iter().all(|v| v.is_finite()) {
        return Err(FitError::Degenerate("non-finite scatter matrix"));
    }
    let s1: Matrix3<f64> = s.fixed_view::<3, 3>(0, 0).into();
    let s2: Matrix3<f64> = s.fixed_view::<3, 3>(0, 3).into();
    let s3: Matrix3<f64> = s.fixed_view::<3, 3>(3, 3).into();
    let s3_inv = s3
        .cholesky()
        .map(|c| c.inverse())
        .ok_or(FitError::Degenerate("points are collinear (S3 singular)"))?;
    // T maps a1 to a2 = T a1.
    let t = -(s3_inv * s2.transpose());
    let mut m_r = s1 + s2 * t;
    m_r = (m_r + m_r.transpose()) * 0.5;
    let ridge = 1e-12 * m_r.trace().abs().max(f64::MIN_POSITIVE);
    for i in 0..3 {
        m_r[(i, i)] += ridge;
    }
    let chol = m_r.cholesky().ok_or(FitError::Degenerate(
        "reduced scatter matrix not positive definite",
    ))?;
    let l_inv = chol
        .l()
        .try_inverse()
        .ok_or(FitError::Degenerate("reduced scatter matrix singular"))?;
    let c1 = Matrix3::new(0.0, 0.0, 2.0, 0.0, -1.0, 0.0, 2.0, 0.0, 0.0);
    let k = l_inv * c1 * l_inv.transpose();
    let eig = SymmetricEigen::new((k + k.transpose()) * 0.5);
    let (imax, &mu) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .ok_or(FitError::Degenerate("no eigenvalues"))?;
    if mu <= 0.0 || !mu.is_finite() {
        return Err(FitError::NotAnEllipse(
            "no positive generalised eigenvalue (data is not elliptic)",
        ));
    }
    let w: Vector3<f64> = eig.eigenvectors.column(imax).into();
    let a1 = l_inv.transpose() * w;
    let a2 = t * a1;
    let theta = [a1[0], a1[1], a1[2], a2[0], a2[1], a2[2]];
    let norm = theta.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(FitError::Degenerate("zero conic"));
    }
    Ok(theta.map(|v| v / norm))
}

/// Fitzgibbon's point ellipse (eq. 4–7) through edge points.
pub fn fit_point_ellipse(points: &[EdgePoint]) -> Result<EllipseFit, FitError> {
    if points.len() < 6 {
        return Err(FitError::TooFewPoints {
            found: points.len(),
            needed: 6,
        });
    }
    let norm = Normalisation::of_points(points.iter().map(|p| (p.x, p.y)))
        .ok_or(FitError::Degenerate("edge points coincide"))?;
    let mut moments = PointMoments::default();
    for p in points {
        let (u, v) = norm.apply(p.x, p.y);
        moments.add(u, v, 1.0);
    }
    let mut fit = finish_constrained_fit(&moments.scatter(), &norm)?;
    fit.centre_cov_px2 = fit
        .centre_cov_px2
        .map(|c| c * EDGE_CORRELATION_VARIANCE_FACTOR);
    Ok(fit)
}

/// Variance factor for the residual-based centre covariance of edge-point
/// fits. Neighbouring sub-pixel edge points share samples through the 3x3
/// Sobel support and the 3-sample parabola, so only about half of the
/// residuals are independent; the Monte-Carlo study
/// (`accuracy_tests::uncertainty_tracks_the_real_error`) measured
/// predicted/real ratios of 0.62 and 0.53 without the factor, 0.88 and 0.75
/// with it.
pub const EDGE_CORRELATION_VARIANCE_FACTOR: f64 = 2.0;

/// Solves a constrained fit of the scatter matrix `sc` (built in the
/// normalised frame `norm`), maps it to pixels and attaches the centre
/// covariance of `uncertainty.rs`.
pub fn finish_constrained_fit(sc: &Scatter, norm: &Normalisation) -> Result<EllipseFit, FitError> {
    let s = sc.matrix();
    let theta = solve_ellipse_constrained(&s)?;
    let rss = quadratic_form(&s, &theta);
    let ellipse = norm.denormalise(&Conic { theta }).to_ellipse()?;
    let cov = conic_centre_covariance(&s, &theta, rss, sc.rows())
        .map(|c| scale_covariance(&c, norm.scale));
    Ok(EllipseFit {
        ellipse,
        centre_cov_px2: cov,
        points_used: sc.rows(),
    })
}

/// The residual sum of squares θᵀSθ of a unit-norm θ.
pub fn quadratic_form(s: &Matrix6<f64>, theta: &[f64; 6]) -> f64 {
    let mut acc = 0.0;
    for i in 0..6 {
        for j in 0..6 {
            acc += theta[i] * s[(i, j)] * theta[j];
        }
    }
    acc.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::conic::Ellipse;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn fit(points: &[(f64, f64)]) -> Result<Ellipse, FitError> {
        let norm = Normalisation::of_points(points.iter().copied())
            .ok_or(FitError::Degenerate("no points"))?;
        let mut sc = Scatter::default();
        for &(x, y) in points {
            let (u, v) = norm.apply(x, y);
            sc.add(&point_row(u, v), 1.0);
        }
        let theta = solve_ellipse_constrained(&sc.matrix())?;
        Ok(norm.denormalise(&Conic { theta }).to_ellipse()?)
    }

    #[test]
    fn exact_points_give_the_exact_ellipse_far_from_the_origin() {
        let (x0, y0, a, b, ang) = (1812.25_f64, 1440.75_f64, 14.0_f64, 9.0_f64, 35.0_f64);
        let (s, c) = ang.to_radians().sin_cos();
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|i| {
                let t = i as f64 / 40.0 * std::f64::consts::TAU;
                let (u, v) = (a * t.cos(), b * t.sin());
                (x0 + u * c - v * s, y0 + u * s + v * c)
            })
            .collect();
        let e = fit(&pts).unwrap();
        assert_relative_eq!(e.x, x0, epsilon = 1e-8);
        assert_relative_eq!(e.y, y0, epsilon = 1e-8);
        assert_relative_eq!(e.semi_major, a, epsilon = 1e-8);
        assert_relative_eq!(e.semi_minor, b, epsilon = 1e-8);
        assert_relative_eq!(e.angle_deg, ang, epsilon = 1e-6);
    }

    #[test]
    fn noisy_points_recover_the_centre_within_noise() {
        // 200 points with sigma 0.05 px on a 10 px circle: the centre's
        // standard error is about sigma*sqrt(2/n) = 0.005 px; allow 4x.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.05).unwrap();
        let pts: Vec<(f64, f64)> = (0..200)
            .map(|i| {
                let t = i as f64 / 200.0 * std::f64::consts::TAU;
                let r = 10.0 + noise.sample(&mut rng);
                (50.0 + r * t.cos(), 60.0 + r * t.sin())
            })
            .collect();
        let e = fit(&pts).unwrap();
        assert!(
            (e.x - 50.0).abs() < 0.02 && (e.y - 60.0).abs() < 0.02,
            "{e:?}"
        );
    }

    #[test]
    fn collinear_points_are_refused() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 2.0 * i as f64)).collect();
        assert!(matches!(fit(&pts), Err(FitError::Degenerate(_))));
        assert!(Normalisation::of_points([(1.0, 1.0); 4].into_iter()).is_none());
        let mut bad = Matrix6::identity();
        bad[(0, 0)] = f64::NAN;
        assert!(matches!(
            solve_ellipse_constrained(&bad),
            Err(FitError::Degenerate(_))
        ));
    }
}
