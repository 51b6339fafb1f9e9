//! The line (dual) ellipse of Ouellet & Hébert ("Precise ellipse estimation
//! without contour point extraction", Machine Vision and Applications 21,
//! 2009), seed 001 §2.2, eq. (8)–(10).
//!
//! # Model
//!
//! At a pixel p_i on the blurred edge of the target the image gradient g_i
//! is normal to the contour, so the line through p_i perpendicular to g_i,
//!
//! ```text
//! l_i = (a_i, b_i, c_i)ᵀ = (n_x, n_y, −n·p_i)ᵀ,   n = g_i/‖g_i‖,
//! ```
//!
//! is tangent to the ellipse and satisfies l_iᵀ C* l_i = 0 (eq. 8) for the
//! dual conic C* = [A B/2 D/2; B/2 C E/2; D/2 E/2 F]. No contour points are
//! extracted: every ROI pixel whose gradient exceeds a small fraction of the
//! strongest one contributes its line. Pixels beside the edge give lines
//! tangent to the neighbouring level curves of the blurred target, which are
//! concentric with it, so they change the fitted size slightly but not the
//! centre.
//!
//! # Estimator
//!
//! F ≠ 0 for an ellipse (the line at infinity is not tangent to it), so
//! Ouellet fixes F = 1 and solves the *linear* weighted least squares
//!
//! ```text
//! min Σ w_i (A a² + B ab + C b² + D ac + E bc + c²)²,   w_i = ‖g_i‖²,
//! ```
//!
//! the weight being the inverse variance of the line's angle (δθ ≈ σ_g/‖g‖).
//! The centre of a dual conic is C* (0, 0, 1)ᵀ = (D/2, E/2, F)ᵀ, i.e.
//! (x0, y0) = (D/2, E/2) — linear in the unknowns, so its covariance is
//! exactly ¼ of the (D, E) block of σ²(AᵀWA)⁻¹ with σ² = Σ w r²/(n − 5):
//! Ouellet's centre uncertainty, for free.
//!
//! The seed's eq. (10) writes the point-line tangency rows with x_1, y_1 in
//! every row; it means x_i, y_i (see `patraucean.rs`, which uses them).
//!
//! # Normalisation
//!
//! As in Ouellet's paper, coordinates are translated to the weighted mean of
//! the contributing pixels and scaled so that their weighted mean distance
//! from it is √2; the unit normals are unchanged by that similarity, c_i is
//! computed in the new frame, and the centre maps back as m + c'/s.

use nalgebra::{Matrix2, Matrix3, Matrix5, Vector5};

use super::conic::Conic;
use super::fitzgibbon::{Normalisation, Scatter};
use super::gradient::GradientField;
use super::{EllipseFit, FitError};

/// Fits the line ellipse to the ROI pixels whose gradient magnitude is at
/// least `min_fraction` of the ROI's maximum.
pub fn fit_line_ellipse(field: &GradientField, min_fraction: f32) -> Result<EllipseFit, FitError> {
    let Some(roi) = field.roi else {
        return Err(FitError::TooFewPoints {
            found: 0,
            needed: 6,
        });
    };
    let (w, h) = (field.width(), field.height());
    let cut = min_fraction * field.max_mag;
    if field.max_mag <= 0.0 {
        return Err(FitError::TooFewPoints {
            found: 0,
            needed: 6,
        });
    }
    // Pass 1: weighted mean and mean distance.
    let (mut sw, mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for y in 0..h {
        for x in 0..w {
            let m = field.mag[y * w + x];
            if m >= cut && m > 0.0 {
                let wt = (m * m) as f64;
                sw += wt;
                sx += wt * x as f64;
                sy += wt * y as f64;
                n += 1;
            }
        }
    }
    if n < 6 {
        return Err(FitError::TooFewPoints {
            found: n,
            needed: 6,
        });
    }
    let (mx, my) = (sx / sw, sy / sw);
    let mut sd = 0.0;
    for y in 0..h {
        for x in 0..w {
            let m = field.mag[y * w + x];
            if m >= cut && m > 0.0 {
                sd += (m * m) as f64 * (x as f64 - mx).hypot(y as f64 - my);
            }
        }
    }
    let mean_dist = sd / sw;
    if mean_dist.is_nan() || mean_dist <= 1e-9 {
        return Err(FitError::Degenerate("contributing pixels coincide"));
    }
    let norm = Normalisation {
        mean_x: mx,
        mean_y: my,
        scale: std::f64::consts::SQRT_2 / mean_dist,
    };
    // Pass 2: scatter of [a², ab, b², ac, bc, c²] with weight ‖g‖².
    let mut sc = Scatter::default();
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            let m = field.mag[k];
            if m >= cut && m > 0.0 {
                let (a, b) = ((field.gx[k] / m) as f64, (field.gy[k] / m) as f64);
                let (u, v) = norm.apply(x as f64, y as f64);
                let c = -(a * u + b * v);
                sc.add(&[a * a, a * b, b * b, a * c, b * c, c * c], (m * m) as f64);
            }
        }
    }
    let s = sc.matrix();
    let ata: Matrix5<f64> = s.fixed_view::<5, 5>(0, 0).into();
    let atb: Vector5<f64> = -Vector5::from_iterator(s.fixed_view::<5, 1>(0, 5).iter().copied());
    let chol = ata.cholesky().ok_or(FitError::Degenerate(
        "gradient directions do not span an ellipse",
    ))?;
    let p = chol.solve(&atb);
    let inv = chol.inverse();
    // Weighted residual sum of squares: ‖Ap − b‖² = bᵀb − 2pᵀAᵀb + pᵀAᵀAp.
    let rss = (s[(5, 5)] - 2.0 * p.dot(&atb) + (p.transpose() * ata * p)[(0, 0)]).max(0.0);
    let dual = Matrix3::new(
        p[0],
        p[1] / 2.0,
        p[3] / 2.0,
        p[1] / 2.0,
        p[2],
        p[4] / 2.0,
        p[3] / 2.0,
        p[4] / 2.0,
        1.0,
    );
    let conic_norm = Conic::from_dual(&dual)?;
    let local = norm.denormalise(&conic_norm);
    let mut ellipse = local.to_ellipse()?;
    // The dual conic's centre is exact and linear in the unknowns; use it
    // rather than the round trip through the inverse.
    ellipse.x = mx + p[3] / 2.0 / norm.scale + roi.x0 as f64;
    ellipse.y = my + p[4] / 2.0 / norm.scale + roi.y0 as f64;
    let sigma2 = rss / (n - 5) as f64;
    let cov = Matrix2::new(inv[(3, 3)], inv[(3, 4)], inv[(4, 3)], inv[(4, 4)]) * (0.25 * sigma2)
        / (norm.scale * norm.scale);
    Ok(EllipseFit {
        ellipse,
        centre_cov_px2: cov.iter().all(|v| v.is_finite()).then_some(cov),
        points_used: n,
    })
}
