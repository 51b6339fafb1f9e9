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
use super::detection::Roi;
use super::fitzgibbon::Normalisation;
use super::gradient::GradPixel;
use super::scatter::Scatter;
use super::uncertainty::{pixel_ranges, NoisePropagation, V2};
use super::{EllipseFit, FitError};

/// Fits the line ellipse to `pixels` (ROI-local, from
/// [`GradientField::strong_pixels`]) of the ROI `roi`. If `noise_sigma` is
/// given, the centre covariance is propagated from that pixel noise (gray
/// levels) with `prop` (see `uncertainty.rs`).
pub fn fit_line_ellipse(
    pixels: &[GradPixel],
    roi: Roi,
    noise_sigma: Option<f64>,
    prop: &mut NoisePropagation,
) -> Result<EllipseFit, FitError> {
    let n = pixels.len();
    if n < 6 {
        return Err(FitError::TooFewPoints {
            found: n,
            needed: 6,
        });
    }
    // Weighted mean and mean distance (Ouellet's normalisation).
    let (mut sw, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
    for p in pixels {
        let wt = p.mag * p.mag;
        sw += wt;
        sx += wt * p.x;
        sy += wt * p.y;
    }
    let (mx, my) = (sx / sw, sy / sw);
    let sd: f64 = pixels
        .iter()
        .map(|p| p.mag * p.mag * ((p.x - mx).powi(2) + (p.y - my).powi(2)).sqrt())
        .sum();
    let mean_dist = sd / sw;
    if mean_dist.is_nan() || mean_dist <= 1e-9 {
        return Err(FitError::Degenerate("contributing pixels coincide"));
    }
    let norm = Normalisation {
        mean_x: mx,
        mean_y: my,
        scale: std::f64::consts::SQRT_2 / mean_dist,
    };
    // Scatter of [a², ab, b², ac, bc, c²] with weight ‖g‖².
    let mut sc = Scatter::default();
    for p in pixels {
        let (a, b) = (p.nx, p.ny);
        let (u, v) = norm.apply(p.x, p.y);
        let c = -(a * u + b * v);
        sc.add(&[a * a, a * b, b * b, a * c, b * c, c * c], p.mag * p.mag);
    }
    let s = sc.matrix();
    let ata: Matrix5<f64> = s.fixed_view::<5, 5>(0, 0).into();
    let atb: Vector5<f64> = -Vector5::from_iterator(s.fixed_view::<5, 1>(0, 5).iter().copied());
    let chol = ata.cholesky().ok_or(FitError::Degenerate(
        "gradient directions do not span an ellipse",
    ))?;
    let p = chol.solve(&atb);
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
    let mut ellipse = norm.denormalise(&conic_norm).to_ellipse()?;
    // The dual conic's centre is exact and linear in the unknowns; use it
    // rather than the round trip through the inverse.
    ellipse.x = mx + p[3] / 2.0 / norm.scale + roi.x0 as f64;
    ellipse.y = my + p[4] / 2.0 / norm.scale + roi.y0 as f64;
    let cov = noise_sigma.and_then(|sigma| {
        let inv = chol.inverse();
        let theta = [p[0], p[1], p[2], p[3], p[4], 1.0];
        propagate(pixels, roi, &norm, &inv, &theta, prop);
        prop.covariance(sigma)
    });
    Ok(EllipseFit {
        ellipse,
        centre_cov_px2: cov,
        points_used: n,
    })
}

/// Feeds the centre's sensitivity to every pixel's gradient into `prop`.
///
/// The row r = [a², ab, b², ac, bc, c²] of the line l = (a, b, c) is the
/// quadratic form lᵀ·Q·l of a symmetric 3x3 Q, so θ·r and G_k·r are
/// evaluated as ½ l·∇(lᵀQl) and their derivatives with respect to the
/// gradient direction as ∇(lᵀQl)·l′, without building r or r′.
fn propagate(
    pixels: &[GradPixel],
    roi: Roi,
    norm: &Normalisation,
    inv: &Matrix5<f64>,
    theta: &[f64; 6],
    prop: &mut NoisePropagation,
) {
    // δp = −H⁻¹[δSθ̃]₀..₅ and c = m + (p₃, p₄)/(2s): the centre's response
    // to δ(Sθ̃) is G = −(rows 3, 4 of H⁻¹)/(2s); its sixth entry (the
    // fixed F) is 0.
    let k = -0.5 / norm.scale;
    // The five rows' coefficients as 2-vectors (x and y of the centre); the
    // sixth (the fixed F) is 0.
    let g: [V2; 5] = std::array::from_fn(|j| V2([inv[(3, j)] * k, inv[(4, j)] * k]));
    let [t0, t1, t2, t3, t4, t5] = *theta;
    let (xs, ys) = pixel_ranges(pixels.iter().map(|p| (p.col, p.row)));
    prop.reset(roi.width as usize, roi.height as usize, xs, ys);
    for px in pixels {
        let (a, b, m) = (px.nx, px.ny, px.mag);
        let (u, v) = norm.apply(px.x, px.y);
        let c = -(a * u + b * v);
        // d/dφ of the line for n = (cos φ, sin φ).
        let (da, db, dc) = (-b, a, b * u - a * v);
        // ∇ of θ·r with respect to (a, b, c), θ·r = ½ l·∇ and its
        // derivative ∇·l′.
        let te = [
            2.0 * t0 * a + t1 * b + t3 * c,
            t1 * a + 2.0 * t2 * b + t4 * c,
            t3 * a + t4 * b + 2.0 * t5 * c,
        ];
        let e = 0.5 * (a * te[0] + b * te[1] + c * te[2]);
        let de = da * te[0] + db * te[1] + dc * te[2];
        // The same for the two rows of G at once.
        let tg = [
            g[0] * (2.0 * a) + g[1] * b + g[3] * c,
            g[1] * a + g[2] * (2.0 * b) + g[4] * c,
            g[3] * a + g[4] * b,
        ];
        let gr = (tg[0] * a + tg[1] * b + tg[2] * c) * 0.5;
        let gdr = tg[0] * da + tg[1] * db + tg[2] * dc;
        // δ(w r rᵀθ) = w′e r δm + w (e r′ + (r′ᵀθ) r) δφ, w = m²,
        // δm = n·δg, δφ = t·δg/m with t = (−b, a); G is linear, so apply
        // it to r and r′ once.
        let gm = gr * (2.0 * m * e);
        let gphi = (gdr * e + gr * de) * m;
        let ax = gm * a - gphi * b;
        let ay = gm * b + gphi * a;
        prop.add(px.col as usize, px.row as usize, ax, ay);
    }
}
