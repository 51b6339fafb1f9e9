//! Laser stripe centrelines and the laser cross (seed 000, "Image
//! Processing and Centerline Extraction via IGCF Algorithm" and "Cross
//! Center Location and Angle Calculation").
//!
//! # Pipeline
//!
//! ```text
//! image ─ segment (scan-line threshold, 1-D morphology, H/V separation, coarse lines)
//!       ─ sections (every column of H, every row of V, crossing region excluded)
//!       ─ section centres (IGCF-fused (default) | IGCF | gray gravity | plain Gaussian
//!                         | log-parabola | Steger)
//!       ─ bisquare orthogonal line fit per stripe (outliers flagged)
//!       ─ cross: intersection, tilt = mean angle, perpendicularity, 1-sigma
//! ```
//!
//! Each step is one file: [`segment`], [`sections`], [`igcf`] (with
//! [`gauss_fit`], [`grid_lm`] and [`profile`]), [`igcf_wide`], [`speckle_log`],
//! [`igcf_fused`], [`section_baselines`], [`log_parabola`], [`steger`],
//! [`bisquare_line`], [`cross_geometry`]. [`find_cross`] runs them all.
//!
//! The default, **IGCF-fused**, is our improvement of the seed's IGCF
//! ([`igcf_fused`]): per section three centres on one preparation of the
//! profile — IGCF-W (the seed's IGCF with the fit extended over the whole
//! usable flank), LP-S (the unweighted log-domain parabola, efficient under
//! multiplicative speckle) and the centroid — combined by the weights that
//! minimise the *line's* error variance, estimated from the image's own
//! line residuals (batch means along the stripe). It is IGCF-W where sensor
//! noise limits, saturated or not, and moves to LP-S under speckle; the
//! measured comparison with every baseline is in the `accuracy_tests`
//! module (`cargo test accuracy -- --nocapture`).
//!
//! Nothing here makes a full-image pass: the segmentation reads scan
//! lines, the sections read windows along the coarse lines. A 1280x960
//! frame touches about a fifth of its pixels.
//!
//! Angles follow FORMATS.md: the horizontal line's direction from +x, the
//! vertical line's from +y, both positive from +x towards +y.

pub mod bisquare_line;
pub mod cross_geometry;
pub mod gauss_fit;
pub mod grid_lm;
pub mod igcf;
pub mod igcf_fused;
pub mod igcf_wide;
pub mod log_parabola;
pub mod profile;
pub mod section_baselines;
pub mod sections;
pub mod segment;
pub mod speckle_log;
pub mod steger;
pub mod undistorted_cross;

use thiserror::Error;

use crate::pipeline::image::GrayImage;
use bisquare_line::{fit_line_bisquare_from, LineFit, LineFitError, BISQUARE_C};
use cross_geometry::cross_from_lines;
use igcf_fused::fused_points;
use sections::{section_points, SectionAxis, SectionPoint, SectionStats};
use segment::{segment_cross, CoarseStripe, SegmentParams};

/// Errors of the stripe and cross pipeline.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StripeError {
    /// The image has (almost) no gray-level range: blank, all white or all black.
    #[error(
        "image has no contrast (gray levels {min_gray}..{max_gray}); no laser stripe can be found"
    )]
    NoContrast {
        /// Darkest level seen.
        min_gray: u32,
        /// Brightest level seen.
        max_gray: u32,
    },
    /// No stripe crosses any scan line above the threshold.
    #[error("no laser stripe found (threshold {threshold_gray})")]
    NoStripe {
        /// The threshold used.
        threshold_gray: u16,
    },
    /// Only one of the two stripes was found.
    #[error("only one laser stripe found (the {found} one); a cross needs two")]
    OneStripe {
        /// Which one was found.
        found: &'static str,
    },
    /// Two or more parallel stripes in one direction.
    #[error(
        "parallel {direction} stripes found; a cross needs one horizontal and one vertical stripe"
    )]
    ParallelStripes {
        /// The direction with several stripes.
        direction: &'static str,
    },
    /// Stripes found, but they do not form a cross.
    #[error("not a laser cross: {reason}")]
    NotACross {
        /// Why.
        reason: String,
    },
    /// Too few section centres for a line (stripe too short, or rejected sections).
    #[error("the {line} stripe gave only {found} usable section centres (need {needed})")]
    TooFewSections {
        /// "horizontal" or "vertical".
        line: &'static str,
        /// Centres found.
        found: usize,
        /// Centres needed.
        needed: usize,
    },
    /// The robust line fit failed.
    #[error("line fit of the {line} stripe failed: {source}")]
    LineFit {
        /// "horizontal" or "vertical".
        line: &'static str,
        /// The cause.
        source: LineFitError,
    },
    /// A section centre could not be mapped through the lens model (the
    /// inverse distortion does not converge there).
    #[error("the {line} stripe's centre at ({x_px:.1}, {y_px:.1}) px cannot be undistorted by the lens model")]
    Undistortion {
        /// "horizontal" or "vertical".
        line: &'static str,
        /// The centre, x (px).
        x_px: f64,
        /// The centre, y (px).
        y_px: f64,
    },
    /// A parameter is out of range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// What is allowed.
        reason: &'static str,
    },
}

/// The section-centre estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CenterMethod {
    /// IGCF-W, LP-S and gray gravity of every section, fused by the
    /// weights that minimise the line's error variance (see
    /// [`igcf_fused`]); the default.
    #[default]
    IgcfFused,
    /// The seed's IGCF: saturation rule, 5–9 samples, Gaussian fit.
    Igcf,
    /// Centroid of the background-free profile (baseline).
    GrayGravity,
    /// Gaussian fit of the whole window, no saturation rule (baseline).
    Gaussian,
    /// Three-point log-parabola around the maximum (baseline).
    LogParabola,
    /// Steger's Hessian line point (baseline, state of the art).
    Steger,
}

impl CenterMethod {
    /// All methods, the default first.
    pub const ALL: [CenterMethod; 6] = [
        CenterMethod::IgcfFused,
        CenterMethod::Igcf,
        CenterMethod::GrayGravity,
        CenterMethod::Gaussian,
        CenterMethod::LogParabola,
        CenterMethod::Steger,
    ];

    /// The CLI/file name (`igcf-fused`, `igcf`, `gray-gravity`, `gaussian`,
    /// `log-parabola`, `steger`).
    pub fn name(self) -> &'static str {
        match self {
            CenterMethod::IgcfFused => "igcf-fused",
            CenterMethod::Igcf => "igcf",
            CenterMethod::GrayGravity => "gray-gravity",
            CenterMethod::Gaussian => "gaussian",
            CenterMethod::LogParabola => "log-parabola",
            CenterMethod::Steger => "steger",
        }
    }
}

/// Parameters of [`find_cross`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CrossParams {
    /// The section-centre estimator.
    pub method: CenterMethod,
    /// Segmentation (threshold, scan lines, morphology).
    pub segment: SegmentParams,
    /// Use every n-th column/row as a section (1 = all).
    pub section_step_px: u32,
    /// Tukey bisquare tuning constant (4.685).
    pub bisquare_c: f64,
    /// Fewest section centres per line.
    pub min_sections: usize,
}

impl Default for CrossParams {
    fn default() -> Self {
        Self {
            method: CenterMethod::default(),
            segment: SegmentParams::default(),
            section_step_px: 1,
            bisquare_c: BISQUARE_C,
            min_sections: 10,
        }
    }
}

/// One section centre with its line-fit verdict.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FittedPoint {
    /// The section centre.
    pub point: SectionPoint,
    /// The point that entered the line fit (px): the section centre, or
    /// for IGCF-fused the fused centre.
    pub fit_xy_px: (f64, f64),
    /// Signed perpendicular residual to the fitted line (px).
    pub residual_px: f64,
    /// Bisquare weight (0 = rejected outlier).
    pub weight: f64,
    /// Whether the point was kept (weight > 0).
    pub inlier: bool,
}

/// One fitted centreline.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LineResult {
    /// Direction angle (deg): from +x for the horizontal line, from +y for the vertical.
    pub angle_deg: f64,
    /// 1-sigma of `angle_deg` (deg).
    pub sigma_angle_deg: f64,
    /// Section centres that entered the fit with non-zero weight.
    pub points_used: usize,
    /// Section centres rejected by the bisquare weights.
    pub outliers: usize,
    /// The line fit (point, direction, scale, uncertainty; residual vectors emptied, see `points`).
    pub fit: LineFit,
    /// Every section centre, in order along the line.
    pub points: Vec<FittedPoint>,
    /// Skipped and rejected sections.
    pub stats: SectionStats,
    /// The coarse line of the segmentation.
    pub coarse: CoarseStripe,
    /// IGCF-fused only: the fusion weights of IGCF-W, LP-S and gray
    /// gravity (each ≥ 0, sum 1).
    pub fusion_weights: Option<[f64; 3]>,
}

/// The laser cross found in an image.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrossResult {
    /// The estimator used.
    pub method: CenterMethod,
    /// Centre, angles, perpendicularity and their 1-sigma uncertainties.
    pub geometry: cross_geometry::CrossGeometry,
    /// The horizontal stripe's centreline.
    pub h_line: LineResult,
    /// The vertical stripe's centreline.
    pub v_line: LineResult,
    /// The binary threshold used (gray).
    pub threshold_gray: u16,
    /// Things a metrologist should look at (partial failures, odd geometry).
    pub warnings: Vec<String>,
}

/// Finds the laser cross: both centrelines, their intersection and tilt.
pub fn find_cross(image: &GrayImage, params: &CrossParams) -> Result<CrossResult, StripeError> {
    if !(params.bisquare_c.is_finite() && params.bisquare_c > 0.0) {
        return Err(StripeError::InvalidParameter {
            name: "bisquare_c",
            reason: "must be a positive number",
        });
    }
    if params.segment.scan_step_px == Some(0) || params.segment.max_width_px == 0 {
        return Err(StripeError::InvalidParameter {
            name: "segment",
            reason: "scan step and maximum width must be positive",
        });
    }
    let seg = segment_cross(image, &params.segment)?;
    let t = seg.threshold_gray;
    let h_line = fit_stripe(
        image,
        &seg.h,
        &seg.v,
        SectionAxis::Column,
        params,
        t,
        "horizontal",
    )?;
    let v_line = fit_stripe(
        image,
        &seg.v,
        &seg.h,
        SectionAxis::Row,
        params,
        t,
        "vertical",
    )?;
    let geometry = cross_from_lines(&h_line.fit, &v_line.fit).ok_or(StripeError::NotACross {
        reason: "the fitted centrelines are parallel".into(),
    })?;
    let mut warnings = Vec::new();
    for (name, l) in [("horizontal", &h_line), ("vertical", &v_line)] {
        let tried = l.stats.attempted - l.stats.crossing - l.stats.outside;
        if tried > 0 && l.stats.rejected * 5 > tried {
            warnings.push(format!(
                "{name} stripe: {} of {tried} sections gave no centre",
                l.stats.rejected
            ));
        }
        if l.outliers * 10 > l.points.len() {
            warnings.push(format!(
                "{name} stripe: {} of {} centres rejected as outliers",
                l.outliers,
                l.points.len()
            ));
        }
        if !l.fit.converged {
            warnings.push(format!("{name} stripe: bisquare fit did not converge"));
        }
        if l.stats.clipped * 10 > l.points.len() {
            warnings.push(format!(
                "{name} stripe: {} sections near the image border measured with a one-sided background",
                l.stats.clipped
            ));
        }
    }
    let (w, h) = (image.width() as f64, image.height() as f64);
    if geometry.center_x_px < -0.5
        || geometry.center_y_px < -0.5
        || geometry.center_x_px > w - 0.5
        || geometry.center_y_px > h - 0.5
    {
        warnings.push("the cross centre lies outside the image (extrapolated)".into());
    }
    if geometry.perpendicularity_deg.abs() > 5.0 {
        warnings.push(format!(
            "the stripes are {:.2}° off perpendicular",
            geometry.perpendicularity_deg
        ));
    }
    Ok(CrossResult {
        method: params.method,
        geometry,
        h_line,
        v_line,
        threshold_gray: seg.threshold_gray,
        warnings,
    })
}

fn fit_stripe(
    image: &GrayImage,
    stripe: &CoarseStripe,
    other: &CoarseStripe,
    axis: SectionAxis,
    params: &CrossParams,
    threshold_gray: u16,
    line: &'static str,
) -> Result<LineResult, StripeError> {
    let (points, stats) = section_points(
        image,
        stripe,
        other,
        axis,
        params.method,
        params.section_step_px,
        threshold_gray,
    );
    let needed = params.min_sections.max(3);
    if points.len() < needed {
        return Err(StripeError::TooFewSections {
            line,
            found: points.len(),
            needed,
        });
    }
    let (xy, start, fusion_weights) = if params.method == CenterMethod::IgcfFused {
        let f = fused_points(&points, axis, params.bisquare_c)
            .map_err(|source| StripeError::LineFit { line, source })?;
        (f.points, Some(f.start_weights), Some(f.weights))
    } else {
        (
            points.iter().map(|p| (p.x_px, p.y_px)).collect(),
            None,
            None,
        )
    };
    let fit = fit_line_bisquare_from(&xy, params.bisquare_c, start.as_deref())
        .map_err(|source| StripeError::LineFit { line, source })?;
    let mut fit = match axis {
        SectionAxis::Column => fit.oriented(1.0, 0.0),
        SectionAxis::Row => fit.oriented(0.0, 1.0),
    };
    let (angle_deg, sigma_angle_deg) = match axis {
        SectionAxis::Column => (
            fit.dir_y.atan2(fit.dir_x).to_degrees(),
            fit.sigma_angle_rad.to_degrees(),
        ),
        SectionAxis::Row => (
            (-fit.dir_x).atan2(fit.dir_y).to_degrees(),
            fit.sigma_angle_rad.to_degrees(),
        ),
    };
    let fitted: Vec<FittedPoint> = points
        .iter()
        .zip(&xy)
        .zip(fit.residuals_px.iter().zip(&fit.weights))
        .map(
            |((&point, &fit_xy_px), (&residual_px, &weight))| FittedPoint {
                point,
                fit_xy_px,
                residual_px,
                weight,
                inlier: weight > 0.0,
            },
        )
        .collect();
    fit.residuals_px = Vec::new();
    fit.weights = Vec::new();
    let points_used = fit.inliers;
    Ok(LineResult {
        angle_deg,
        sigma_angle_deg,
        points_used,
        outliers: fitted.len() - points_used,
        fit,
        points: fitted,
        stats,
        coarse: *stripe,
        fusion_weights,
    })
}

#[cfg(test)]
mod accuracy_tests;

#[cfg(test)]
mod tests;
