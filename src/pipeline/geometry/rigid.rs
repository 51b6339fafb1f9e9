//! The rigid transform between two corresponding point sets, by SVD
//! (seed 001 §4, its ref. \[57\]: Arun, Huang & Blostein, "Least-squares
//! fitting of two 3-D point sets", IEEE PAMI 9(5), 1987), with Umeyama's
//! reflection fix (Umeyama, "Least-squares estimation of transformation
//! parameters between two point patterns", IEEE PAMI 13(4), 1991) and
//! per-point weights.
//!
//! # Model
//!
//! Given points p_i (frame b) and q_i (frame a) with weights w_i ≥ 0, find
//! the rotation R and translation t minimising Σ w_i ‖q_i − (R p_i + t)‖².
//! With the weighted centroids p̄, q̄ and the cross-covariance
//!
//! H = Σ w_i (p_i − p̄)(q_i − q̄)ᵀ = U S Vᵀ,
//!
//! the optimum is R = V diag(1, 1, d) Uᵀ with d = sign det(V Uᵀ) (the
//! reflection fix: without it a noisy, nearly planar set can come out as a
//! mirror image), and t = q̄ − R p̄.
//!
//! # Observability
//!
//! The rotation is unique only if the centred points span at least a plane:
//! three or more points, not all on one line. The test is on the singular
//! values of the centred, weighted point matrix: the second one must exceed
//! [`COLLINEARITY_TOLERANCE`] times the first. Collinear or coincident sets
//! are refused ([`RigidError::Degenerate`]) rather than answered with an
//! arbitrary roll about the line.
//!
//! The seed calls the result a "relative pose of two subsequent
//! configurations of the targets" (§4); [`rigid_transform`] is exactly that
//! with p = the first configuration and q = the second.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use thiserror::Error;

/// The second singular value of the centred point set must exceed this
/// fraction of the first; below it the set counts as collinear.
pub const COLLINEARITY_TOLERANCE: f64 = 1e-9;

/// Errors of the rigid fit.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RigidError {
    /// The two sets (or the weights) have different lengths.
    #[error("point sets differ in length: {from} source, {to} destination, {weights} weights")]
    CountMismatch {
        /// Source points.
        from: usize,
        /// Destination points.
        to: usize,
        /// Weights (equal to `from` when none are given).
        weights: usize,
    },
    /// Fewer than three points with positive weight.
    #[error("{0} weighted points cannot determine a rigid transform (need at least 3)")]
    TooFewPoints(usize),
    /// A coordinate or weight is NaN/infinite, or a weight is negative.
    #[error("point {0} has a non-finite coordinate or an invalid weight")]
    NotFinite(usize),
    /// The points are collinear (or coincident): the rotation about their
    /// line is not determined.
    #[error("the points are collinear (singular value ratio {ratio:.3e}): rotation about their line is undetermined")]
    Degenerate {
        /// σ₂/σ₁ of the centred source set.
        ratio: f64,
    },
}

/// A fitted rigid transform with its residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidFit {
    /// The transform a_from_b from the `from` points' frame b to the `to`
    /// points' frame a (see the module documentation): q ≈ a_from_b · p.
    pub a_from_b: Isometry3<f64>,
    /// Residual vectors q_i − T p_i (mm), one per point.
    pub residuals_mm: Vec<Vector3<f64>>,
    /// Weighted RMS of the residual lengths (mm):
    /// sqrt(Σ w_i ‖r_i‖² / Σ w_i).
    pub rms_mm: f64,
}

/// The least-squares rigid transform mapping `from` onto `to`, optionally
/// weighted (one weight per point, finite and ≥ 0).
pub fn rigid_transform(
    from: &[Point3<f64>],
    to: &[Point3<f64>],
    weights: Option<&[f64]>,
) -> Result<RigidFit, RigidError> {
    let n = from.len();
    let weight_count = weights.map_or(n, <[f64]>::len);
    if to.len() != n || weight_count != n {
        return Err(RigidError::CountMismatch {
            from: n,
            to: to.len(),
            weights: weight_count,
        });
    }
    let weight = |i: usize| weights.map_or(1.0, |w| w[i]);
    for i in 0..n {
        let finite = from[i]
            .coords
            .iter()
            .chain(to[i].coords.iter())
            .all(|v| v.is_finite());
        let w = weight(i);
        if !finite || !w.is_finite() || w < 0.0 {
            return Err(RigidError::NotFinite(i));
        }
    }
    let used = (0..n).filter(|&i| weight(i) > 0.0).count();
    if used < 3 {
        return Err(RigidError::TooFewPoints(used));
    }
    let total: f64 = (0..n).map(weight).sum();
    let centroid = |pts: &[Point3<f64>]| {
        (0..n).fold(Vector3::zeros(), |acc, i| acc + weight(i) * pts[i].coords) / total
    };
    let p_bar = centroid(from);
    let q_bar = centroid(to);
    let mut h = Matrix3::zeros();
    let mut spread = Matrix3::zeros();
    for i in 0..n {
        let dp = from[i].coords - p_bar;
        let dq = to[i].coords - q_bar;
        h += weight(i) * dp * dq.transpose();
        spread += weight(i) * dp * dp.transpose();
    }
    // Eigenvalues of the scatter matrix are the squared singular values of
    // the centred set.
    let mut sv: Vec<f64> = spread
        .symmetric_eigenvalues()
        .iter()
        .map(|v| v.max(0.0).sqrt())
        .collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    let ratio = if sv[0] > 0.0 { sv[1] / sv[0] } else { 0.0 };
    if ratio <= COLLINEARITY_TOLERANCE {
        return Err(RigidError::Degenerate { ratio });
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(RigidError::Degenerate { ratio });
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = q_bar - rotation * p_bar;
    let a_from_b = Isometry3::from_parts(Translation3::from(t), rotation);
    let residuals_mm: Vec<Vector3<f64>> =
        from.iter().zip(to).map(|(p, q)| q - a_from_b * p).collect();
    let rms_mm = ((0..n)
        .map(|i| weight(i) * residuals_mm[i].norm_squared())
        .sum::<f64>()
        / total)
        .sqrt();
    Ok(RigidFit {
        a_from_b,
        residuals_mm,
        rms_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn random_pose(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-1000.0..1000.0),
                rng.random_range(-1000.0..1000.0),
                rng.random_range(-1000.0..1000.0),
            ),
            UnitQuaternion::from_scaled_axis(axis * rng.random_range(0.0..3.1)),
        )
    }

    fn random_points(rng: &mut ChaCha8Rng, n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|_| {
                Point3::new(
                    rng.random_range(-80.0..80.0),
                    rng.random_range(-80.0..80.0),
                    rng.random_range(-20.0..20.0),
                )
            })
            .collect()
    }

    #[test]
    fn exact_transforms_are_recovered_for_many_random_poses() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..1000 {
            let truth = random_pose(&mut rng);
            let p = random_points(&mut rng, 4);
            let q: Vec<_> = p.iter().map(|x| truth * x).collect();
            let fit = rigid_transform(&p, &q, None).unwrap();
            // Round-off only: 1e-9 mm on 1000 mm coordinates.
            assert!(fit.rms_mm < 1e-9, "rms {}", fit.rms_mm);
            assert!(fit.a_from_b.rotation.angle_to(&truth.rotation) < 1e-11);
            assert_relative_eq!(
                fit.a_from_b.translation.vector,
                truth.translation.vector,
                epsilon = 1e-9
            );
        }
    }

    #[test]
    fn noisy_planar_sets_never_come_out_mirrored() {
        // Three points with noise comparable to their spread out of plane:
        // without the reflection fix det R = −1 happens often.
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let noise = Normal::new(0.0, 0.5).unwrap();
        for _ in 0..500 {
            let truth = random_pose(&mut rng);
            let p = random_points(&mut rng, 3);
            let q: Vec<_> = p
                .iter()
                .map(|x| {
                    truth * x
                        + Vector3::new(
                            noise.sample(&mut rng),
                            noise.sample(&mut rng),
                            noise.sample(&mut rng),
                        )
                })
                .collect();
            let fit = rigid_transform(&p, &q, None).unwrap();
            let det = fit
                .a_from_b
                .rotation
                .to_rotation_matrix()
                .matrix()
                .determinant();
            assert_relative_eq!(det, 1.0, epsilon = 1e-12);
        }
    }

    #[test]
    fn rms_matches_the_noise_and_weights_silence_an_outlier() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let sigma = 0.01;
        let noise = Normal::new(0.0, sigma).unwrap();
        let truth = random_pose(&mut rng);
        let p = random_points(&mut rng, 400);
        let mut q: Vec<_> = p
            .iter()
            .map(|x| {
                truth * x
                    + Vector3::new(
                        noise.sample(&mut rng),
                        noise.sample(&mut rng),
                        noise.sample(&mut rng),
                    )
            })
            .collect();
        let fit = rigid_transform(&p, &q, None).unwrap();
        // E‖r‖² = 3σ²(1 − 6/(3n)) ≈ 3σ²; the sample RMS over 400 points is
        // within a few percent of σ√3.
        assert_relative_eq!(fit.rms_mm, sigma * 3f64.sqrt(), max_relative = 0.08);
        q[0] += Vector3::new(50.0, 0.0, 0.0);
        let mut w = vec![1.0; 400];
        w[0] = 0.0;
        let weighted = rigid_transform(&p, &q, Some(&w)).unwrap();
        assert_relative_eq!(weighted.rms_mm, fit.rms_mm, max_relative = 0.05);
        assert!(weighted.residuals_mm[0].norm() > 49.0);
    }

    #[test]
    fn bad_inputs_are_refused() {
        let p = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        assert_eq!(
            rigid_transform(&p, &p[..2], None),
            Err(RigidError::CountMismatch {
                from: 3,
                to: 2,
                weights: 3
            })
        );
        assert_eq!(
            rigid_transform(&p[..2], &p[..2], None),
            Err(RigidError::TooFewPoints(2))
        );
        assert_eq!(
            rigid_transform(&p, &p, Some(&[1.0, 1.0, 0.0])),
            Err(RigidError::TooFewPoints(2))
        );
        assert_eq!(
            rigid_transform(&p, &p, Some(&[1.0, -1.0, 1.0])),
            Err(RigidError::NotFinite(1))
        );
        let mut nan = p;
        nan[2].x = f64::NAN;
        assert_eq!(
            rigid_transform(&nan, &p, None),
            Err(RigidError::NotFinite(2))
        );
        let line: Vec<_> = (0..5)
            .map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.0))
            .collect();
        assert!(matches!(
            rigid_transform(&line, &line, None),
            Err(RigidError::Degenerate { .. })
        ));
    }
}
