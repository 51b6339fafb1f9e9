//! IGCF-F ("IGCF fused"): the default section-centre method, our
//! improvement of the seed's IGCF.
//!
//! See [`fused_points`] for the model and the equation. The accuracy table
//! (`accuracy` test module) shows where it helps: it equals IGCF where the
//! sensor noise limits and the centroid where laser speckle does.

use super::bisquare_line::{fit_line_bisquare, fit_line_bisquare_from, LineFitError};
use super::sections::{SectionAxis, SectionPoint};

/// The output of [`fused_points`].
#[derive(Debug, Clone, PartialEq)]
pub struct FusedPoints {
    /// The fused section centres (x, y px), in section order.
    pub points: Vec<(f64, f64)>,
    /// The IGCF fit's bisquare weights (a warm start for the final fit).
    pub start_weights: Vec<f64>,
    /// The weight `w` of the IGCF centres (1 − w for gray gravity).
    pub igcf_weight: f64,
}

/// The fused section centres of IGCF-F ("IGCF fused"), the default method.
///
/// IGCF's Gaussian fit of the flanks and the gray-gravity centroid of the
/// whole profile respond differently to the two error sources of a real
/// stripe: sensor noise (where IGCF's fit of the steep flanks is better,
/// see the accuracy table) and the multiplicative speckle pattern of the
/// laser on the screen (where the centroid, which averages the speckle over
/// the whole profile, is better). Per stripe we have both centres `a_i`
/// (IGCF) and `b_i` (gray gravity) of every section. Their residuals to
/// their own bisquare lines estimate the 2x2 covariance `C` of the two
/// estimators' errors (the common line offset drops out; the inliers of
/// both fits are used), and the minimum-variance unbiased combination is
///
/// ```text
/// c_i = w a_i + (1 − w) b_i,   w = (C_bb − C_ab) / (C_aa + C_bb − 2 C_ab)
/// ```
///
/// clamped to [0, 1] (and 1 when IGCF's residual rms is below 0.01 px:
/// then the image is practically noise-free and `C` undetermined). Both
/// estimators are unbiased for a symmetric profile when averaged over pixel
/// phases (a tilted line); on an untilted line the centroid keeps a
/// phase-dependent bias of up to 0.01 px on saturated stripes, which the
/// fused result inherits in proportion to `1 − w`. Otherwise,
/// so any such combination is too; the weight only trades their variances,
/// and it is estimated from the image itself (no tuning to a condition).
/// On a noise-dominated image `w → 1` (IGCF), on a speckle-dominated one it
/// moves towards the centroid.
pub fn fused_points(
    points: &[SectionPoint],
    axis: SectionAxis,
    c: f64,
) -> Result<FusedPoints, LineFitError> {
    let across = |p: &SectionPoint| match axis {
        SectionAxis::Column => p.y_px,
        SectionAxis::Row => p.x_px,
    };
    let compose = |p: &SectionPoint, v: f64| match axis {
        SectionAxis::Column => (p.x_px, v),
        SectionAxis::Row => (v, p.y_px),
    };
    let a: Vec<(f64, f64)> = points.iter().map(|p| compose(p, across(p))).collect();
    let b: Vec<(f64, f64)> = points
        .iter()
        .map(|p| compose(p, p.gray_gravity_px.unwrap_or(across(p))))
        .collect();
    let fa = fit_line_bisquare(&a, c)?;
    let fb = fit_line_bisquare_from(&b, c, Some(&fa.weights))?;
    let (mut caa, mut cbb, mut cab, mut n) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..points.len() {
        if fa.weights[i] > 0.0 && fb.weights[i] > 0.0 {
            // Residuals share the sign convention only if the normals agree.
            let sign = (fa.normal().0 * fb.normal().0 + fa.normal().1 * fb.normal().1).signum();
            let (ra, rb) = (fa.residuals_px[i], sign * fb.residuals_px[i]);
            caa += ra * ra;
            cbb += rb * rb;
            cab += ra * rb;
            n += 1.0;
        }
    }
    let denom = caa + cbb - 2.0 * cab;
    // Below 0.01 px rms the image is practically noise-free and the
    // covariance says nothing; IGCF (unbiased at every pixel phase) is kept.
    let w = if n >= 10.0 && denom > 0.0 && caa / n > 1e-4 {
        ((cbb - cab) / denom).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let fused = points
        .iter()
        .map(|p| {
            let v = w * across(p) + (1.0 - w) * p.gray_gravity_px.unwrap_or(across(p));
            compose(p, v)
        })
        .collect();
    Ok(FusedPoints {
        points: fused,
        start_weights: fa.weights,
        igcf_weight: w,
    })
}
