//! Heikkilä-style curvature correction of sub-pixel edge points (seed 001
//! §2.1, ref. [51]: J. Heikkilä, "Moment and curvature preserving technique
//! for accurate ellipse boundary detection", ICPR 1998).
//!
//! # Model
//!
//! The gradient maximum of a *curved* blurred edge is not on the edge: for a
//! bright disc of radius R blurred by a Gaussian of sigma σ_e, the radial
//! derivative of the image is ∝ exp(−(r − R)²/2σ_e²)·√(R/r) to first order
//! in σ_e/R, whose maximum lies at r ≈ R − σ_e²/(2R). Edge points therefore
//! sit inside the true contour by σ_e²κ/2 (κ = 1/R the local curvature),
//! which makes the point ellipse too small and, on an ellipse, distorts its
//! shape (κ varies along the contour).
//!
//! The correction moves every edge point outwards along its normal by
//! σ_e²κ/2, with
//!
//! * σ_e² the effective blur (PSF plus the Sobel operator) measured from the
//!   edges themselves: for a Gaussian-shaped gradient profile the curvature
//!   of the magnitude at its peak is m''/m0 = −1/σ_e²; m'' comes from the
//!   magnitudes at p ± u (the Canny parabola) and the median over all
//!   points is used;
//! * κ the curvature of a first point-ellipse fit at the point's eccentric
//!   anomaly t: κ = ab/(a² sin²t + b² cos²t)^{3/2}.
//!
//! The correction is point-symmetric about the centre, so it corrects size
//! and shape but cannot move the centre: the seed accordingly found the
//! corrected point ellipse no more accurate in position than the plain one
//! (Table I), at several times the cost.

use super::conic::Ellipse;
use super::edges::EdgePoint;
use super::gradient::GradientField;

/// Moves `points` outwards by σ_e²κ/2 (see the module essay), using a first
/// fit `first` for the curvature and the field for the blur; `scratch` is
/// reused between calls.
pub fn correct_edge_points(
    field: &GradientField,
    first: &Ellipse,
    points: &mut [EdgePoint],
    scratch: &mut Vec<f64>,
) {
    let Some(roi) = field.roi else { return };
    let blur2 = effective_blur_sq(field, roi.x0 as f64, roi.y0 as f64, points, scratch);
    let Some(blur2) = blur2 else { return };
    let (s, c) = first.angle_deg.to_radians().sin_cos();
    let (a, b) = (first.semi_major, first.semi_minor);
    for p in points.iter_mut() {
        let (dx, dy) = (p.x - first.x, p.y - first.y);
        let (u, v) = (dx * c + dy * s, -dx * s + dy * c);
        let t = (v / b).atan2(u / a);
        let (st, ct) = t.sin_cos();
        let denom = (a * a * st * st + b * b * ct * ct).powf(1.5);
        if denom <= 0.0 {
            continue;
        }
        let kappa = a * b / denom;
        let shift = 0.5 * blur2 * kappa;
        // Outwards is against the gradient of a bright target.
        p.x -= shift * p.nx;
        p.y -= shift * p.ny;
    }
}

/// Median of −m0/m'' over the edge points (px²), if any is usable.
fn effective_blur_sq(
    field: &GradientField,
    x0: f64,
    y0: f64,
    points: &[EdgePoint],
    values: &mut Vec<f64>,
) -> Option<f64> {
    values.clear();
    for p in points {
        // Back to the pixel the point came from (the shift is < 0.5 px).
        let (lx, ly) = ((p.x - x0) as f32, (p.y - y0) as f32);
        let (ux, uy) = (p.nx as f32, p.ny as f32);
        let m0 = field.mag_at(lx, ly);
        let mp = field.mag_at(lx + ux, ly + uy);
        let mm = field.mag_at(lx - ux, ly - uy);
        let second = (mp - 2.0 * m0 + mm) as f64;
        if second < 0.0 && m0 > 0.0 {
            values.push(-(m0 as f64) / second);
        }
    }
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    let (_, &mut median, _) = values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    // A sampled parabola over ±1 px cannot resolve sigma below ~0.5 px nor
    // a flat-topped profile; clamp to a physical range.
    Some(median.clamp(0.25, 9.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::detection::Roi;
    use crate::pipeline::targets::edges::{canny_edges, EdgeParams, EdgeScratch};
    use crate::pipeline::targets::fitzgibbon::fit_point_ellipse;
    use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

    #[test]
    fn correction_reduces_the_size_bias_of_a_blurred_small_disc() {
        // R = 5, blur 1.5: the edge points sit ~σ_e²/(2R) ≈ 0.3 px inside
        // (σ_e² ≈ 1.5² + Sobel's ~0.6); after correction the radius error
        // must shrink by at least half.
        let t = EllipseSpec {
            x: 20.2,
            y: 19.7,
            semi_major: 5.0,
            semi_minor: 5.0,
            angle_deg: 0.0,
        };
        let params = RenderParams {
            blur_sigma_px: 1.5,
            ..RenderParams::default()
        };
        let img = render_targets(40, 40, &[t], &params, 0).unwrap();
        let mut field = GradientField::default();
        field.compute(
            &img,
            Roi {
                x0: 8,
                y0: 8,
                width: 25,
                height: 25,
            },
        );
        let mut pts = Vec::new();
        canny_edges(
            &field,
            &EdgeParams::default(),
            0.0,
            &crate::pipeline::targets::ownership::Ownership::alone_at(0.0, 0.0),
            &mut EdgeScratch::default(),
            &mut pts,
        );
        let first = fit_point_ellipse(&pts).unwrap().ellipse;
        correct_edge_points(&field, &first, &mut pts, &mut Vec::new());
        let second = fit_point_ellipse(&pts).unwrap().ellipse;
        let before = (first.semi_major - 5.0).abs();
        let after = (second.semi_major - 5.0).abs();
        assert!(before > 0.1, "uncorrected bias {before}");
        assert!(after < 0.5 * before, "before {before} after {after}");
        // The correction is point-symmetric: the centre must not move.
        assert!(
            (second.x - first.x).abs() < 1e-3 && (second.y - first.y).abs() < 1e-3,
            "{first:?} {second:?}"
        );
    }
}
