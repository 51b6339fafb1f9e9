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
//! (x0, y0) = (D/2, E/2) — linear in the unknowns. Ouellet estimates its
//! covariance as ¼ of the (D, E) block of σ²(AᵀWA)⁻¹ with
//! σ² = Σ w r²/(n − 5); on blurred targets that overestimated the real
//! error elevenfold in our study, because the residuals are dominated by
//! the (centre-neutral) misfit of the pixels beside the edge. The
//! covariance is therefore propagated from the pixel noise instead: the
//! derivative of the solution with respect to each pixel's gradient
//! direction and weight, pushed through the Sobel operator
//! (`uncertainty::NoisePropagation`).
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

use nalgebra::{Matrix3, Matrix5, Vector5};

use super::conic::Conic;
use super::fitzgibbon::{Normalisation, Scatter};
use super::gradient::GradientField;
use super::uncertainty::NoisePropagation;
use super::{EllipseFit, FitError};

/// Fits the line ellipse to the ROI pixels whose gradient magnitude is at
/// least `min_fraction` of the ROI's maximum.
/// The centre covariance is propagated from pixel noise `noise_sigma`
/// (gray levels) with `prop` (see `uncertainty.rs`).
pub fn fit_line_ellipse(
    field: &GradientField,
    min_fraction: f32,
    noise_sigma: f64,
    prop: &mut NoisePropagation,
) -> Result<EllipseFit, FitError> {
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
    let theta = [p[0], p[1], p[2], p[3], p[4], 1.0];
    // δp = −H⁻¹[δSθ̃]₀..₅ and c = m + (p₃, p₄)/(2s): the centre's response
    // to δ(Sθ̃) is G = −(rows 3, 4 of H⁻¹)/(2s).
    let g = |v: &[f64; 6]| -> [f64; 2] {
        let mut out = [0.0; 2];
        for (o, row) in out.iter_mut().zip([3usize, 4]) {
            *o = -(0..5).map(|j| inv[(row, j)] * v[j]).sum::<f64>() / (2.0 * norm.scale);
        }
        out
    };
    prop.reset(w, h);
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            let m = field.mag[k];
            if m < cut || m <= 0.0 {
                continue;
            }
            let m = m as f64;
            let (a, b) = (field.gx[k] as f64 / m, field.gy[k] as f64 / m);
            let (u, v) = norm.apply(x as f64, y as f64);
            let c = -(a * u + b * v);
            let r = [a * a, a * b, b * b, a * c, b * c, c * c];
            // d/dφ of the row for n = (cos φ, sin φ).
            let (da, db, dc) = (-b, a, b * u - a * v);
            let dr = [
                2.0 * a * da,
                da * b + a * db,
                2.0 * b * db,
                da * c + a * dc,
                db * c + b * dc,
                2.0 * c * dc,
            ];
            let e: f64 = r.iter().zip(&theta).map(|(x, t)| x * t).sum();
            let de: f64 = dr.iter().zip(&theta).map(|(x, t)| x * t).sum();
            // δ(w r rᵀθ) = w′e r δm + w (e r′ + (r′ᵀθ) r) δφ, w = m²,
            // δm = n·δg, δφ = t·δg/m with t = (−b, a).
            let (wt, dw) = (m * m, 2.0 * m);
            let vm: [f64; 6] = std::array::from_fn(|i| dw * e * r[i]);
            let vphi: [f64; 6] = std::array::from_fn(|i| wt * (e * dr[i] + de * r[i]) / m);
            let vx: [f64; 6] = std::array::from_fn(|i| vm[i] * a - vphi[i] * b);
            let vy: [f64; 6] = std::array::from_fn(|i| vm[i] * b + vphi[i] * a);
            prop.add(x, y, g(&vx), g(&vy));
        }
    }
    let cov = prop.covariance(noise_sigma);
    Ok(EllipseFit {
        ellipse,
        centre_cov_px2: cov,
        points_used: n,
    })
}
