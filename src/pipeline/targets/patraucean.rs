//! The point-line ellipse of Pătrăucean, Gurdjos & Grompone von Gioi
//! ("A parameterless line segment and elliptical arc detector with enhanced
//! ellipse fitting", ECCV 2012), seed 001 §2.3, eq. (11)–(12).
//!
//! # Model
//!
//! Each sub-pixel edge point p_i = (x_i, y_i) with unit gradient n_i gives
//! two algebraic equations in θ = [A, B, C, D, E, F]:
//!
//! * the point lies on the conic (eq. 2, a row of D, eq. 5):
//!   [x², xy, y², x, y, 1]·θ = 0;
//! * the conic's tangent at p_i is the edge direction t_i = n_i⊥ =
//!   (−n_y, n_x): ∇F(p_i)·t_i / 2 = 0, i.e. the row of Q (eq. 10)
//!   [t_x x, ½(t_x y + t_y x), t_y y, ½ t_x, ½ t_y, 0]·θ = 0.
//!
//! The seed's eq. (10) prints x_1, y_1 in every row of Q; the row of point
//! i uses x_i, y_i (as Pătrăucean's derivation, and the pole–polar duality
//! the seed cites, require) — corrected here.
//!
//! The stacked design matrix M = [D; Q] (eq. 12) is minimised under
//! Fitzgibbon's constraint 4AC − B² = 1 (eq. 6–7) with the Halíř–Flusser
//! solver of `fitzgibbon.rs`, on Hartley-normalised coordinates.
//!
//! # Which pixels
//!
//! Pătrăucean writes the equations for every pixel of the detected arc's
//! region, not for thinned edge points, and so does the `point-line` method
//! here ([`fit_point_line_region`]): every ROI pixel whose gradient exceeds
//! `line_min_fraction` of the maximum contributes a point row and a tangent
//! row, both weighted by ‖∇I‖² (the inverse variance of the gradient
//! direction, as in Ouellet's line fit). Pixel centres are exact positions;
//! the band of pixels across the blurred edge is point-symmetric about the
//! centre, so it widens the residuals but does not move the centre. On the
//! synthetic study this halves the centre error of the Canny-point version
//! ([`fit_point_line_ellipse`], kept for comparison): 0.0050 instead of
//! 0.0098 px RMS at noise 2.
//!
//! The tangent rows get a further weight [`TANGENT_WEIGHT`] = 4: in
//! normalised coordinates a point row's residual is dominated by the band
//! width (a systematic, symmetric misfit), a tangent row's by the direction
//! noise, and the direction rows are the ones that carry the centre.

use super::conic::Conic;
use super::detection::Roi;
use super::edges::EdgePoint;
use super::fitzgibbon::{
    finish_constrained_fit, point_row, solve_ellipse_constrained, Normalisation, Scatter,
};
use super::gradient::GradPixel;
use super::uncertainty::{constrained_centre_response, NoisePropagation};
use super::{EllipseFit, FitError};
use nalgebra::SMatrix;

/// Relative weight of the tangent rows of the region fit, chosen by the
/// accuracy study (`accuracy_tests.rs`): with weights 1, 4 and 10 the
/// centre RMS at noise 2 was 0.0057, 0.0050 and 0.0060 px.
pub const TANGENT_WEIGHT: f64 = 4.0;

/// The row of Q (eq. 10, corrected to x_i, y_i) at a normalised point with
/// unit gradient (nx, ny): ∇F·t/2 with t = (−ny, nx).
#[inline]
pub fn tangent_row(x: f64, y: f64, nx: f64, ny: f64) -> [f64; 6] {
    let (tx, ty) = (-ny, nx);
    [
        tx * x,
        0.5 * (tx * y + ty * x),
        ty * y,
        0.5 * tx,
        0.5 * ty,
        0.0,
    ]
}

/// Fits the point-line ellipse to Canny edge points with their gradients,
/// equal weights (the seed's §2.3 form). [`fit_point_line_region`] is what
/// the `point-line` method uses.
pub fn fit_point_line_ellipse(points: &[EdgePoint]) -> Result<EllipseFit, FitError> {
    if points.len() < 3 {
        return Err(FitError::TooFewPoints {
            found: points.len(),
            needed: 3,
        });
    }
    let norm = Normalisation::of_points(points.iter().map(|p| (p.x, p.y)))
        .ok_or(FitError::Degenerate("edge points coincide"))?;
    let mut sc = Scatter::default();
    for p in points {
        let (x, y) = norm.apply(p.x, p.y);
        sc.add(&point_row(x, y), 1.0);
        sc.add(&tangent_row(x, y, p.nx, p.ny), 1.0);
    }
    finish_constrained_fit(&sc, &norm)
}

/// The point-line ellipse written for every pixel of the edge region
/// (`pixels`, ROI-local, from `GradientField::strong_pixels`), each pair of
/// rows weighted by ‖∇I‖² and the tangent row by a further
/// [`TANGENT_WEIGHT`] (see the module essay).
///
/// If `noise_sigma` is given, the centre covariance is propagated from that
/// pixel noise (gray levels) with `prop`, as for the line method: the
/// residuals of the point rows measure the width of the edge band, not the
/// noise.
pub fn fit_point_line_region(
    pixels: &[GradPixel],
    roi: Roi,
    noise_sigma: Option<f64>,
    prop: &mut NoisePropagation,
) -> Result<EllipseFit, FitError> {
    if pixels.len() < 3 {
        return Err(FitError::TooFewPoints {
            found: pixels.len(),
            needed: 3,
        });
    }
    let norm = Normalisation::of_points(pixels.iter().map(|p| (p.x, p.y)))
        .ok_or(FitError::Degenerate("edge pixels coincide"))?;
    let max2 = pixels.iter().map(|p| p.mag).fold(0.0, f64::max).powi(2);
    let mut sc = Scatter::default();
    for p in pixels {
        let (x, y) = norm.apply(p.x, p.y);
        let wt = p.mag * p.mag / max2;
        sc.add(&point_row(x, y), wt);
        sc.add(&tangent_row(x, y, p.nx, p.ny), wt * TANGENT_WEIGHT);
    }
    let s = sc.matrix();
    let theta = solve_ellipse_constrained(&s)?;
    let mut ellipse = norm.denormalise(&Conic { theta }).to_ellipse()?;
    ellipse.x += roi.x0 as f64;
    ellipse.y += roi.y0 as f64;
    let cov = noise_sigma.and_then(|sigma| {
        let g = constrained_centre_response(&s, &theta)? / norm.scale;
        propagate(pixels, roi, &norm, &g, &theta, max2, prop);
        prop.covariance(sigma)
    });
    Ok(EllipseFit {
        ellipse,
        centre_cov_px2: cov,
        points_used: pixels.len(),
    })
}

/// Feeds the centre's sensitivity to every pixel's gradient into `prop`.
fn propagate(
    pixels: &[GradPixel],
    roi: Roi,
    norm: &Normalisation,
    g: &SMatrix<f64, 2, 6>,
    theta: &[f64; 6],
    max2: f64,
    prop: &mut NoisePropagation,
) {
    let (g0, g1): ([f64; 6], [f64; 6]) = (
        std::array::from_fn(|c| g[(0, c)]),
        std::array::from_fn(|c| g[(1, c)]),
    );
    let apply = |v: &[f64; 6]| -> [f64; 2] {
        let (mut a, mut b) = (0.0, 0.0);
        for c in 0..6 {
            a += g0[c] * v[c];
            b += g1[c] * v[c];
        }
        [a, b]
    };
    let dot = |a: &[f64; 6]| a.iter().zip(theta).map(|(x, t)| x * t).sum::<f64>();
    let kw = TANGENT_WEIGHT;
    prop.reset(roi.width as usize, roi.height as usize);
    for p in pixels {
        let (nx, ny, m) = (p.nx, p.ny, p.mag);
        let (x, y) = norm.apply(p.x, p.y);
        let pr = point_row(x, y);
        let q = tangent_row(x, y, nx, ny);
        // d/dφ of the tangent row: t′ = −n, i.e. the row of (−ny, nx).
        let dq = tangent_row(x, y, -ny, nx);
        let (ep, eq, deq) = (dot(&pr), dot(&q), dot(&dq));
        // δ(w r rᵀθ) = w′e r δm + w (e r′ + (r′ᵀθ) r) δφ with w = m²/max²,
        // δm = n·δg, δφ = t·δg/m, t = (−ny, nx); G is linear, so apply it
        // to the three rows once.
        let (wt, dw) = (m * m / max2, 2.0 * m / max2);
        let (gp, gq, gdq) = (apply(&pr), apply(&q), apply(&dq));
        let gm: [f64; 2] = std::array::from_fn(|i| dw * (ep * gp[i] + kw * eq * gq[i]));
        let kphi = kw * wt / m;
        let gphi: [f64; 2] = std::array::from_fn(|i| kphi * (eq * gdq[i] + deq * gq[i]));
        let ax = [gm[0] * nx - gphi[0] * ny, gm[1] * nx - gphi[1] * ny];
        let ay = [gm[0] * ny + gphi[0] * nx, gm[1] * ny + gphi[1] * nx];
        prop.add(p.x as usize, p.y as usize, ax, ay);
    }
}
