//! Conic sections and their ellipse parameters.
//!
//! A conic is the zero set of the quadratic polynomial of seed 001 eq. (1),
//!
//! ```text
//! F(x, y) = A x² + B xy + C y² + D x + E y + F = 0,
//! ```
//!
//! with the parameter vector θ = [A, B, C, D, E, F]ᵀ and the symmetric matrix
//! C_c of eq. (3), so that pᵀ C_c p = 0 for homogeneous points p = (x, y, 1)ᵀ.
//! The dual conic C_c* (eq. 8) is the adjugate of C_c (any non-zero multiple
//! of C_c⁻¹); a line l = (a, b, c)ᵀ is tangent to the conic iff lᵀ C_c* l = 0.
//!
//! The conic is a real ellipse iff the discriminant 4AC − B² is positive
//! (the constraint of eq. 6–7) *and* the value of F at the centre has the
//! opposite sign of A + C (otherwise it is an imaginary ellipse or a point).
//! [`Conic::to_ellipse`] checks both and reports which one failed.
//!
//! Centre: the gradient of F vanishes, so [2A B; B 2C] (x0, y0)ᵀ = −(D, E)ᵀ.
//! With F0 = F(x0, y0) = F + (D x0 + E y0)/2 and λ1 ≤ λ2 the eigenvalues of
//! [A B/2; B/2 C] (normalised so that A + C > 0), the semi-axes are
//! sqrt(−F0/λ1) ≥ sqrt(−F0/λ2), the major axis along λ1's eigenvector.
//!
//! Moment ellipse: a uniformly filled ellipse with semi-axes a ≥ b has the
//! second moments a²/4 and b²/4 along its axes, so a pixel set's semi-axes
//! are 2√λ of the eigenvalues λ of its second-moment matrix and its major
//! axis lies along the larger one's eigenvector ([`moment_axes`]; used by
//! detection, the boundary test and the centroid methods).

use nalgebra::{Matrix2, Matrix3, SymmetricEigen};

/// An ellipse by its geometric parameters (pixels, degrees).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ellipse {
    /// Centre column (px, pixel-centre origin).
    pub x: f64,
    /// Centre row (px).
    pub y: f64,
    /// Semi-major axis (px), ≥ `semi_minor`.
    pub semi_major: f64,
    /// Semi-minor axis (px), > 0.
    pub semi_minor: f64,
    /// Direction of the major axis from +x towards +y, in (−90, 90] degrees.
    pub angle_deg: f64,
}

/// Why a conic is not a usable ellipse.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ConicError {
    /// A coefficient is NaN or infinite.
    #[error("conic has non-finite coefficients")]
    NonFinite,
    /// 4AC − B² ≤ 0: a parabola, a hyperbola or a degenerate pair of lines.
    #[error("conic is not an ellipse (4AC - B^2 = {discriminant:.3e} <= 0)")]
    NotElliptic {
        /// The discriminant 4AC − B² (after scaling to unit norm).
        discriminant: f64,
    },
    /// The discriminant is positive but the ellipse has no real points
    /// (F at the centre has the sign of A + C) or collapses to a point.
    #[error("conic is an imaginary or point ellipse")]
    Imaginary,
    /// A matrix that must be inverted (dual conic) is singular.
    #[error("conic matrix is singular")]
    Singular,
}

/// A conic A x² + B xy + C y² + D x + E y + F = 0 (seed eq. 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conic {
    /// θ = [A, B, C, D, E, F].
    pub theta: [f64; 6],
}

impl Conic {
    /// The conic of an ellipse.
    pub fn from_ellipse(e: &Ellipse) -> Self {
        let (s, c) = e.angle_deg.to_radians().sin_cos();
        let (ia2, ib2) = (
            1.0 / (e.semi_major * e.semi_major),
            1.0 / (e.semi_minor * e.semi_minor),
        );
        // ((x' c + y' s)/a)² + ((−x' s + y' c)/b)² = 1 with x' = x − x0.
        let a = c * c * ia2 + s * s * ib2;
        let b = 2.0 * c * s * (ia2 - ib2);
        let cc = s * s * ia2 + c * c * ib2;
        let d = -2.0 * a * e.x - b * e.y;
        let ee = -b * e.x - 2.0 * cc * e.y;
        let f = a * e.x * e.x + b * e.x * e.y + cc * e.y * e.y - 1.0;
        Self {
            theta: [a, b, cc, d, ee, f],
        }
    }

    /// The symmetric matrix C_c of eq. (3).
    pub fn matrix(&self) -> Matrix3<f64> {
        let [a, b, c, d, e, f] = self.theta;
        Matrix3::new(
            a,
            b / 2.0,
            d / 2.0,
            b / 2.0,
            c,
            e / 2.0,
            d / 2.0,
            e / 2.0,
            f,
        )
    }

    /// The conic of a symmetric matrix (eq. 3 read backwards).
    pub fn from_matrix(m: &Matrix3<f64>) -> Self {
        Self {
            theta: [
                m[(0, 0)],
                m[(0, 1)] + m[(1, 0)],
                m[(1, 1)],
                m[(0, 2)] + m[(2, 0)],
                m[(1, 2)] + m[(2, 1)],
                m[(2, 2)],
            ],
        }
    }

    /// The point conic whose dual (line conic, eq. 8) is `dual`: its inverse.
    pub fn from_dual(dual: &Matrix3<f64>) -> Result<Self, ConicError> {
        let scale = dual.abs().max();
        if !scale.is_finite() || scale == 0.0 {
            return Err(ConicError::NonFinite);
        }
        let inv = (dual / scale).try_inverse().ok_or(ConicError::Singular)?;
        Ok(Self::from_matrix(&inv))
    }

    /// The algebraic value F(x, y).
    pub fn eval(&self, x: f64, y: f64) -> f64 {
        let [a, b, c, d, e, f] = self.theta;
        a * x * x + b * x * y + c * y * y + d * x + e * y + f
    }

    /// The centre (x0, y0), if the quadratic part is not singular.
    pub fn centre(&self) -> Option<(f64, f64)> {
        let [a, b, c, d, e, _] = self.theta;
        let det = 4.0 * a * c - b * b;
        if det.abs() <= f64::EPSILON * (a * a + b * b + c * c) || !det.is_finite() {
            return None;
        }
        Some(((b * e - 2.0 * c * d) / det, (b * d - 2.0 * a * e) / det))
    }

    /// The ellipse parameters, or why this conic is not a real ellipse.
    pub fn to_ellipse(&self) -> Result<Ellipse, ConicError> {
        let norm = self.theta.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !norm.is_finite() {
            return Err(ConicError::NonFinite);
        }
        if norm == 0.0 {
            return Err(ConicError::NotElliptic { discriminant: 0.0 });
        }
        // Scale so that A + C > 0; the conic is unchanged by scaling.
        let sign = if self.theta[0] + self.theta[2] < 0.0 {
            -1.0
        } else {
            1.0
        };
        let t = self.theta.map(|v| v * sign / norm);
        let [a, b, c, d, e, f] = t;
        let discriminant = 4.0 * a * c - b * b;
        if discriminant <= 0.0 {
            return Err(ConicError::NotElliptic { discriminant });
        }
        let x0 = (b * e - 2.0 * c * d) / discriminant;
        let y0 = (b * d - 2.0 * a * e) / discriminant;
        let f0 = f + (d * x0 + e * y0) / 2.0;
        if f0 >= 0.0 || !f0.is_finite() {
            return Err(ConicError::Imaginary);
        }
        let eig = SymmetricEigen::new(Matrix2::new(a, b / 2.0, b / 2.0, c));
        let (i_small, i_large) = if eig.eigenvalues[0] <= eig.eigenvalues[1] {
            (0, 1)
        } else {
            (1, 0)
        };
        let (l1, l2) = (eig.eigenvalues[i_small], eig.eigenvalues[i_large]);
        if l1 <= 0.0 {
            return Err(ConicError::NotElliptic { discriminant });
        }
        let semi_major = (-f0 / l1).sqrt();
        let semi_minor = (-f0 / l2).sqrt();
        let v = eig.eigenvectors.column(i_small);
        let angle_deg = normalise_angle_deg(v[1].atan2(v[0]).to_degrees());
        let out = Ellipse {
            x: x0,
            y: y0,
            semi_major,
            semi_minor,
            angle_deg,
        };
        if [out.x, out.y, out.semi_major, out.semi_minor, out.angle_deg]
            .iter()
            .all(|v| v.is_finite())
            && semi_minor > 0.0
        {
            Ok(out)
        } else {
            Err(ConicError::Imaginary)
        }
    }
}

/// Semi-axes (2√λ, exact for a uniform ellipse) and the major-axis angle of
/// a second-moment matrix [cxx cxy; cxy cyy].
pub fn moment_axes(cxx: f64, cxy: f64, cyy: f64) -> (f64, f64, f64) {
    let half_tr = 0.5 * (cxx + cyy);
    let d = (0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy).sqrt();
    let l1 = (half_tr + d).max(0.0);
    let l2 = (half_tr - d).max(0.0);
    let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    (
        2.0 * l1.sqrt(),
        2.0 * l2.sqrt(),
        normalise_angle_deg(angle.to_degrees()),
    )
}

/// Maps an axis direction (degrees, any value) into (−90, 90].
pub fn normalise_angle_deg(angle_deg: f64) -> f64 {
    let mut a = angle_deg % 180.0;
    if a <= -90.0 {
        a += 180.0;
    } else if a > 90.0 {
        a -= 180.0;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn ellipse_conic_round_trip() {
        for &(x, y, a, b, ang) in &[
            (10.0, -3.0, 7.0, 4.0, 30.0),
            (812.4, 640.1, 14.02, 13.77, 12.5),
            (0.0, 0.0, 5.0, 5.0, 0.0),
            (3.0, 4.0, 9.0, 2.0, -89.0),
            (3.0, 4.0, 9.0, 2.0, 90.0),
        ] {
            let e = Ellipse {
                x,
                y,
                semi_major: a,
                semi_minor: b,
                angle_deg: ang,
            };
            let conic = Conic::from_ellipse(&e);
            // A point on the major axis end satisfies the equation.
            let (s, c) = ang.to_radians().sin_cos();
            assert!(conic.eval(x + a * c, y + a * s).abs() < 1e-9);
            let back = conic.to_ellipse().unwrap();
            assert_relative_eq!(back.x, x, epsilon = 1e-9);
            assert_relative_eq!(back.y, y, epsilon = 1e-9);
            assert_relative_eq!(back.semi_major, a, epsilon = 1e-9);
            assert_relative_eq!(back.semi_minor, b, epsilon = 1e-9);
            if a != b {
                assert_relative_eq!(back.angle_deg, ang, epsilon = 1e-7);
            }
            let c2 = conic.centre().unwrap();
            assert_relative_eq!(c2.0, x, epsilon = 1e-9);
        }
    }

    #[test]
    fn dual_round_trip() {
        let e = Ellipse {
            x: 5.0,
            y: 6.0,
            semi_major: 4.0,
            semi_minor: 3.0,
            angle_deg: 20.0,
        };
        let m = Conic::from_ellipse(&e).matrix();
        let dual = m.try_inverse().unwrap();
        let back = Conic::from_dual(&dual).unwrap().to_ellipse().unwrap();
        assert_relative_eq!(back.x, 5.0, epsilon = 1e-9);
        assert_relative_eq!(back.semi_minor, 3.0, epsilon = 1e-9);
    }

    #[test]
    fn non_ellipses_are_rejected_with_a_reason() {
        // Hyperbola x² − y² = 1.
        let h = Conic {
            theta: [1.0, 0.0, -1.0, 0.0, 0.0, -1.0],
        };
        assert!(matches!(
            h.to_ellipse(),
            Err(ConicError::NotElliptic { .. })
        ));
        // Imaginary ellipse x² + y² = −1.
        let i = Conic {
            theta: [1.0, 0.0, 1.0, 0.0, 0.0, 1.0],
        };
        assert_eq!(i.to_ellipse(), Err(ConicError::Imaginary));
        let n = Conic {
            theta: [f64::NAN, 0.0, 1.0, 0.0, 0.0, 1.0],
        };
        assert_eq!(n.to_ellipse(), Err(ConicError::NonFinite));
        let z = Conic { theta: [0.0; 6] };
        assert!(matches!(
            z.to_ellipse(),
            Err(ConicError::NotElliptic { .. })
        ));
        assert!(matches!(
            Conic::from_dual(&Matrix3::zeros()),
            Err(ConicError::NonFinite)
        ));
    }

    #[test]
    fn angles_are_normalised() {
        assert_eq!(normalise_angle_deg(90.0), 90.0);
        assert_eq!(normalise_angle_deg(-90.0), 90.0);
        assert_relative_eq!(normalise_angle_deg(135.0), -45.0);
        assert_relative_eq!(normalise_angle_deg(-100.0), 80.0);
    }
}
