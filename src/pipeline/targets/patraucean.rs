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
//! solver of `fitzgibbon.rs`, on Hartley-normalised coordinates (in which
//! both kinds of rows are O(1), so they are weighted equally as in the
//! original method). The gradient rows pin the tangent directions, which
//! point positions alone constrain poorly on short or noisy contours.

use super::edges::EdgePoint;
use super::fitzgibbon::{finish_constrained_fit, point_row, Normalisation, Scatter};
use super::{EllipseFit, FitError};

/// Fits the point-line ellipse to edge points with their gradients.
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
        let (tx, ty) = (-p.ny, p.nx);
        sc.add(
            &[
                tx * x,
                0.5 * (tx * y + ty * x),
                ty * y,
                0.5 * tx,
                0.5 * ty,
                0.0,
            ],
            1.0,
        );
    }
    finish_constrained_fit(&sc, &norm)
}
