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
    finish_constrained_fit, point_row, solve_ellipse_constrained, Normalisation,
};
use super::lanes::{wide_fn, Lanes4};
use super::noise_propagation::{pixel_ranges, NoisePropagation};
use super::scatter::{PointMoments, Scatter};
use super::strong_pixels::StrongPixels;
use super::uncertainty::constrained_centre_response;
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
    pixels: &StrongPixels,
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
    let norm =
        Normalisation::of_points(pixels.xs().iter().copied().zip(pixels.ys().iter().copied()))
            .ok_or(FitError::Degenerate("edge pixels coincide"))?;
    let max2 = pixels.mags().iter().copied().fold(0.0, f64::max).powi(2);
    let inv_max2 = 1.0 / max2;
    let sc = region_scatter(pixels, &norm, inv_max2);
    let s = sc.matrix();
    let theta = solve_ellipse_constrained(&s)?;
    let mut ellipse = norm.denormalise(&Conic { theta }).to_ellipse()?;
    ellipse.x += roi.x0 as f64;
    ellipse.y += roi.y0 as f64;
    let cov = noise_sigma.and_then(|sigma| {
        let g = constrained_centre_response(&s, &theta)? / norm.scale;
        propagate(pixels, roi, &norm, &g, &theta, inv_max2, prop);
        prop.covariance(sigma)
    });
    Ok(EllipseFit {
        ellipse,
        centre_cov_px2: cov,
        points_used: pixels.len(),
    })
}

wide_fn! {
    /// Σ w (r rᵀ + k q qᵀ) over `pixels` (w = m²/max², k =
    /// [`TANGENT_WEIGHT`]): point rows as moments, tangent rows (last entry
    /// 0) directly, four pixels at a time (`lanes.rs`).
    fn region_scatter<L>(pixels: &StrongPixels, norm: &Normalisation, inv_max2: f64) -> Scatter {
        let (mut points, mut tangents) = (PointMoments::<L>::default(), Scatter::<L>::default());
        for first in pixels.group_starts() {
            let p = pixels.group::<L>(first);
            let (x, y) = norm.apply4(p.x, p.y);
            let wt = p.mag * p.mag * inv_max2;
            points.add(x, y, wt);
            tangents.add_without_last(&tangent_row5(x, y, p.nx, p.ny), wt * TANGENT_WEIGHT);
        }
        let mut sc = points.reduce(pixels.len()).scatter();
        sc.add_scatter(&tangents.reduce(pixels.len()));
        sc
    }
}

/// [`tangent_row`] without its last entry, which is always 0, for four
/// pixels.
#[inline(always)]
fn tangent_row5<L: Lanes4>(x: L, y: L, nx: L, ny: L) -> [L; 5] {
    let (tx, ty) = (-ny, nx);
    [tx * x, (tx * y + ty * x) * 0.5, ty * y, tx * 0.5, ty * 0.5]
}

wide_fn! {
    /// Feeds the centre's sensitivity to every pixel's gradient into `prop`.
    ///
    /// For a pixel at normalised p with unit gradient n, t = (−n_y, n_x), the
    /// three rows involved are the point row r, the tangent row q(t) and its
    /// derivative q′ = q(−n) with respect to the gradient direction. Their
    /// products with θ are F(p), ½∇F·t and −½∇F·n; their products with a row
    /// G_k of the centre response are the conic G_k evaluated at p (G_k·r) and
    /// U_k t_x + V_k t_y, −(U_k n_x + V_k n_y) with (U_k, V_k) = ½∇G_k(p), so
    /// no row is built.
    fn propagate<L>(
        pixels: &StrongPixels,
        roi: Roi,
        norm: &Normalisation,
        g: &SMatrix<f64, 2, 6>,
        theta: &[f64; 6],
        inv_max2: f64,
        prop: &mut NoisePropagation,
    ) {
        let [a, b, c, d, e, f] = *theta;
        // The centre response's two rows, six coefficients each.
        let gx: [f64; 6] = std::array::from_fn(|i| g[(0, i)]);
        let gy: [f64; 6] = std::array::from_fn(|i| g[(1, i)]);
        let kw = TANGENT_WEIGHT;
        let (xs, ys) = pixel_ranges(pixels.cells());
        prop.reset(roi.width as usize, roi.height as usize, xs, ys);
        for first in pixels.group_starts() {
            let p = pixels.group::<L>(first);
            let (nx, ny, m) = (p.nx, p.ny, p.mag);
            let (x, y) = norm.apply4(p.x, p.y);
            let (xx, xy, yy) = (x * x, x * y, y * y);
            // θ·r, ½∇F, θ·q and θ·q′.
            let ep = xx * a + xy * b + yy * c + x * d + y * e + L::splat(f);
            let fx = x * a + (y * b + L::splat(d)) * 0.5;
            let fy = y * c + (x * b + L::splat(e)) * 0.5;
            let eq = fy * nx - fx * ny;
            let deq = -(fx * nx + fy * ny);
            // δ(w r rᵀθ) = w′e r δm + w (e r′ + (r′ᵀθ) r) δφ with w = m²/max²,
            // δm = n·δg, δφ = t·δg/m; G is linear, so it is applied to the
            // three rows once, for each centre coordinate.
            let dw = m * (2.0 * inv_max2);
            let kphi = m * (kw * inv_max2);
            let rows = RowsAt {
                x,
                y,
                xx,
                xy,
                yy,
                nx,
                ny,
            };
            let terms = [ep, eq, deq, dw, kphi];
            let (ax_of_cx, ay_of_cx) = rows.sensitivity(&gx, &terms);
            let (ax_of_cy, ay_of_cy) = rows.sensitivity(&gy, &terms);
            prop.add_group(pixels, p.first, (ax_of_cx, ay_of_cx), (ax_of_cy, ay_of_cy));
        }
    }
}

/// The quantities of four pixels that [`propagate`] evaluates the centre
/// response's rows at.
struct RowsAt<L> {
    x: L,
    y: L,
    xx: L,
    xy: L,
    yy: L,
    nx: L,
    ny: L,
}

impl<L: Lanes4> RowsAt<L> {
    /// (∂c/∂g_x, ∂c/∂g_y) of one centre coordinate whose response row is
    /// `g`, given [θ·r, θ·q, θ·q′, w′, k w/m] (see [`propagate`]).
    #[inline(always)]
    fn sensitivity(&self, g: &[f64; 6], &[ep, eq, deq, dw, kphi]: &[L; 5]) -> (L, L) {
        let Self {
            x,
            y,
            xx,
            xy,
            yy,
            nx,
            ny,
        } = *self;
        let [g0, g1, g2, g3, g4, g5] = *g;
        let gp = xx * g0 + xy * g1 + yy * g2 + x * g3 + y * g4 + L::splat(g5);
        let u = x * g0 + (y * g1 + L::splat(g3)) * 0.5;
        let v = y * g2 + (x * g1 + L::splat(g4)) * 0.5;
        let gq = v * nx - u * ny;
        let gdq = -(u * nx + v * ny);
        let gm = (gp * ep + gq * eq * TANGENT_WEIGHT) * dw;
        let gphi = (gdq * eq + gq * deq) * kphi;
        (gm * nx - gphi * ny, gm * ny + gphi * nx)
    }
}

#[cfg(test)]
mod tests {
    use crate::pipeline::targets::lanes::force_baseline;
    use crate::pipeline::targets::{detect_targets, fit_blob, Method, Params, TargetWorkspace};
    use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

    #[test]
    fn every_lane_type_gives_the_same_bits() {
        // `lanes.rs`: the SSE2 and AVX versions of the per-pixel loops run
        // the same operations in the same order. 37 strong pixels or so per
        // row of the ROI, so the last group of four is a filled one for
        // some targets: three sizes.
        for (k, a) in [5.3, 9.1, 14.0].into_iter().enumerate() {
            let spec = EllipseSpec {
                x: 30.3,
                y: 29.6,
                semi_major: a,
                semi_minor: 0.85 * a,
                angle_deg: 20.0,
            };
            let params = RenderParams {
                noise_sigma: 2.0,
                ..RenderParams::default()
            };
            let img = render_targets(64, 64, &[spec], &params, k as u64).expect("render");
            let p = Params::default();
            let blob = &detect_targets(&img, &p.detection).expect("detect")[0];
            let mut ws = TargetWorkspace::default();
            for m in [Method::Line, Method::PointLine] {
                let wide = fit_blob(&img, blob, m, &p.fit, &mut ws).expect("fit");
                force_baseline(true);
                let base = fit_blob(&img, blob, m, &p.fit, &mut ws).expect("fit");
                force_baseline(false);
                let bits = |t: &crate::pipeline::targets::Target| {
                    let cov = t.centre_cov_px2.expect("uncertainty on");
                    [t.x, t.y, t.semi_major, t.semi_minor, cov[0], cov[1], cov[2]].map(f64::to_bits)
                };
                assert_eq!(bits(&wide), bits(&base), "{m} a {a}");
                assert!(
                    (wide.x - spec.x).abs() < 0.05,
                    "{m}: {} vs {}",
                    wide.x,
                    spec.x
                );
            }
        }
    }
}
