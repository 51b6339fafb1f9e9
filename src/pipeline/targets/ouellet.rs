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
//! (`noise_propagation.rs`).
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
use super::lanes::{wide_fn, Lanes4};
use super::noise_propagation::{pixel_ranges, NoisePropagation};
use super::scatter::Scatter;
use super::strong_pixels::StrongPixels;
use super::{EllipseFit, FitError};

/// Fits the line ellipse to `pixels` (ROI-local, from
/// [`GradientField::strong_pixels`]) of the ROI `roi`. If `noise_sigma` is
/// given, the centre covariance is propagated from that pixel noise (gray
/// levels) with `prop` (see `noise_propagation.rs`).
pub fn fit_line_ellipse(
    pixels: &StrongPixels,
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
    let (xs, ys, mags) = (pixels.xs(), pixels.ys(), pixels.mags());
    for ((&x, &y), &m) in xs.iter().zip(ys).zip(mags) {
        let wt = m * m;
        sw += wt;
        sx += wt * x;
        sy += wt * y;
    }
    let (mx, my) = (sx / sw, sy / sw);
    let sd: f64 = xs
        .iter()
        .zip(ys)
        .zip(mags)
        .map(|((&x, &y), &m)| m * m * ((x - mx).powi(2) + (y - my).powi(2)).sqrt())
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
    let s = line_scatter(pixels, &norm).matrix();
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

wide_fn! {
    /// The scatter of the rows [a², ab, b², ac, bc, c²] with weight ‖g‖²,
    /// four pixels at a time (`lanes.rs`).
    fn line_scatter<L>(pixels: &StrongPixels, norm: &Normalisation) -> Scatter {
        let mut sc = Scatter::<L>::default();
        for first in pixels.group_starts() {
            let p = pixels.group::<L>(first);
            let (a, b) = (p.nx, p.ny);
            let (u, v) = norm.apply4(p.x, p.y);
            let c = -(a * u + b * v);
            sc.add(&[a * a, a * b, b * b, a * c, b * c, c * c], p.mag * p.mag);
        }
        sc.reduce(pixels.len())
    }
}

/// Feeds the centre's sensitivity to every pixel's gradient into `prop`.
///
/// The row r = [a², ab, b², ac, bc, c²] of the line l = (a, b, c) is the
/// quadratic form lᵀ·Q·l of a symmetric 3x3 Q, so θ·r and G_k·r are
/// evaluated as ½ l·∇(lᵀQl) and their derivatives with respect to the
/// gradient direction as ∇(lᵀQl)·l′, without building r or r′.
fn propagate(
    pixels: &StrongPixels,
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
    let gx: [f64; 5] = std::array::from_fn(|j| inv[(3, j)] * k);
    let gy: [f64; 5] = std::array::from_fn(|j| inv[(4, j)] * k);
    let (xs, ys) = pixel_ranges(pixels.cells());
    prop.reset(roi.width as usize, roi.height as usize, xs, ys);
    add_sensitivities(pixels, norm, &gx, &gy, theta, prop);
}

wide_fn! {
    /// The per-pixel part of [`propagate`], four pixels at a time, for the
    /// centre response rows `gx`, `gy`.
    fn add_sensitivities<L>(
        pixels: &StrongPixels,
        norm: &Normalisation,
        gx: &[f64; 5],
        gy: &[f64; 5],
        theta: &[f64; 6],
        prop: &mut NoisePropagation,
    ) {
        let [t0, t1, t2, t3, t4, t5] = *theta;
        for first in pixels.group_starts() {
            let px = pixels.group::<L>(first);
            let (a, b, m) = (px.nx, px.ny, px.mag);
            let (u, v) = norm.apply4(px.x, px.y);
            let c = -(a * u + b * v);
            // d/dφ of the line for n = (cos φ, sin φ).
            let line = Line {
                a,
                b,
                c,
                da: -b,
                db: a,
                dc: b * u - a * v,
            };
            // ∇ of θ·r with respect to (a, b, c); θ·r = ½ l·∇ and its
            // derivative ∇·l′.
            let te = line.gradient(&[t0, t1, t2, t3, t4], t5);
            let e = line.half_dot(&te);
            let de = line.dot_derivative(&te);
            let (ax_of_cx, ay_of_cx) = line.sensitivity(gx, e, de, m);
            let (ax_of_cy, ay_of_cy) = line.sensitivity(gy, e, de, m);
            prop.add_group(pixels, px.first, (ax_of_cx, ay_of_cx), (ax_of_cy, ay_of_cy));
        }
    }
}

/// Four pixels' lines l = (a, b, c) and their derivatives l′ with respect
/// to the gradient direction.
struct Line<L> {
    a: L,
    b: L,
    c: L,
    da: L,
    db: L,
    dc: L,
}

impl<L: Lanes4> Line<L> {
    /// ∇_l (lᵀQl) for the dual conic's coefficients q = [A, B, C, D, E]
    /// and F (`f`, zero for a response row).
    #[inline(always)]
    fn gradient(&self, q: &[f64; 5], f: f64) -> [L; 3] {
        let &Self { a, b, c, .. } = self;
        let [q0, q1, q2, q3, q4] = *q;
        [
            a * (2.0 * q0) + b * q1 + c * q3,
            a * q1 + b * (2.0 * q2) + c * q4,
            a * q3 + b * q4 + c * (2.0 * f),
        ]
    }

    #[inline(always)]
    fn half_dot(&self, g: &[L; 3]) -> L {
        (self.a * g[0] + self.b * g[1] + self.c * g[2]) * 0.5
    }

    #[inline(always)]
    fn dot_derivative(&self, g: &[L; 3]) -> L {
        self.da * g[0] + self.db * g[1] + self.dc * g[2]
    }

    /// (∂c/∂g_x, ∂c/∂g_y) of one centre coordinate with response row `g`,
    /// given θ·r (`e`), its derivative (`de`) and ‖g‖ (`m`).
    ///
    /// δ(w r rᵀθ) = w′e r δm + w (e r′ + (r′ᵀθ) r) δφ, w = m², δm = n·δg,
    /// δφ = t·δg/m with t = (−b, a); G is linear, so it is applied to r and
    /// r′ once.
    #[inline(always)]
    fn sensitivity(&self, g: &[f64; 5], e: L, de: L, m: L) -> (L, L) {
        let tg = self.gradient(g, 0.0);
        let gr = self.half_dot(&tg);
        let gdr = self.dot_derivative(&tg);
        let gm = gr * (m * e * 2.0);
        let gphi = (gdr * e + gr * de) * m;
        let (a, b) = (self.a, self.b);
        (gm * a - gphi * b, gm * b + gphi * a)
    }
}
