//! Laser stripe centrelines and the laser cross (seed 000, "Image
//! Processing and Centerline Extraction via IGCF Algorithm" and "Cross
//! Center Location and Angle Calculation").
//!
//! # Pipeline
//!
//! ```text
//! image ─ segment (scan-line threshold, 1-D morphology, H/V separation, coarse lines)
//!       ─ sections (every column of H, every row of V, crossing region excluded)
//!       ─ section centres (IGCF-fused (default) | IGCF | gray gravity | plain Gaussian | Steger)
//!       ─ bisquare orthogonal line fit per stripe (outliers flagged)
//!       ─ cross: intersection, tilt = mean angle, perpendicularity, 1-sigma
//! ```
//!
//! Each step is one file: [`segment`], [`sections`], [`igcf`] (with
//! [`gauss_fit`] and [`profile`]), [`section_baselines`], [`steger`],
//! [`bisquare_line`], [`cross_geometry`]. [`find_cross`] runs them all.
//!
//! The default, **IGCF-fused**, is our improvement of the seed's IGCF: the
//! IGCF centre and the gray-gravity centre of every section, combined with
//! the minimum-variance weight estimated from the image's own line
//! residuals ([`fused_points`]). It equals IGCF where sensor noise limits
//! (saturated or not) and the centroid where laser speckle does; the
//! measured comparison with every baseline is in the `accuracy` test module
//! (`cargo test accuracy -- --nocapture`).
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
pub mod igcf;
pub mod profile;
pub mod section_baselines;
pub mod sections;
pub mod segment;
pub mod steger;

use thiserror::Error;

use crate::pipeline::image::GrayImage;
use bisquare_line::{fit_line_bisquare, fit_line_bisquare_from, LineFit, LineFitError, BISQUARE_C};
use cross_geometry::cross_from_lines;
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
    /// IGCF fused with the gray-gravity centre of the same section by
    /// minimum-variance weights estimated from the line residuals (see
    /// [`fused_points`]); the default.
    #[default]
    IgcfFused,
    /// The seed's IGCF: saturation rule, 5–9 samples, Gaussian fit.
    Igcf,
    /// Centroid of the background-free profile (baseline).
    GrayGravity,
    /// Gaussian fit of the whole window, no saturation rule (baseline).
    Gaussian,
    /// Steger's Hessian line point (baseline, state of the art).
    Steger,
}

impl CenterMethod {
    /// All methods, the default first.
    pub const ALL: [CenterMethod; 5] = [
        CenterMethod::IgcfFused,
        CenterMethod::Igcf,
        CenterMethod::GrayGravity,
        CenterMethod::Gaussian,
        CenterMethod::Steger,
    ];

    /// The CLI/file name (`igcf`, `gray-gravity`, `gaussian`, `steger`).
    pub fn name(self) -> &'static str {
        match self {
            CenterMethod::IgcfFused => "igcf-fused",
            CenterMethod::Igcf => "igcf",
            CenterMethod::GrayGravity => "gray-gravity",
            CenterMethod::Gaussian => "gaussian",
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
    /// IGCF-fused only: the weight of the IGCF centres in the fusion
    /// (1 = pure IGCF, 0 = pure gray gravity).
    pub igcf_weight: Option<f64>,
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
    let (xy, start, igcf_weight) = if params.method == CenterMethod::IgcfFused {
        let f = fused_points(&points, axis, params.bisquare_c)
            .map_err(|source| StripeError::LineFit { line, source })?;
        (f.points, Some(f.start_weights), Some(f.igcf_weight))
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
        .zip(fit.residuals_px.iter().zip(&fit.weights))
        .map(|(&point, (&residual_px, &weight))| FittedPoint {
            point,
            residual_px,
            weight,
            inlier: weight > 0.0,
        })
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
        igcf_weight,
    })
}

#[cfg(test)]
mod accuracy;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;
    use crate::sim::stripe_render::{render_cross, render_stripes, CrossScene, LaserStripe};

    fn small_scene(seed: u64) -> CrossScene {
        let mut s = CrossScene::typical(seed);
        s.sensor.width = 400;
        s.sensor.height = 300;
        s.center_x_px = 210.4;
        s.center_y_px = 140.7;
        s.h_angle_deg = 2.0;
        s.v_angle_deg = 2.2;
        s
    }

    #[test]
    fn small_cross_is_found_with_all_methods() {
        // ~370 + ~270 sections at noise 3: the centre's 1-sigma is about
        // 0.002 px (the full-size table has 0.001 px with 3x the sections);
        // 0.01 px is 5 sigma.
        let scene = small_scene(3);
        let img = render_cross(&scene).unwrap();
        let t = scene.truth();
        for method in CenterMethod::ALL {
            let r = find_cross(
                &img,
                &CrossParams {
                    method,
                    ..Default::default()
                },
            )
            .unwrap();
            let g = r.geometry;
            assert!(
                (g.center_x_px - t.center_x_px).abs() < 0.01,
                "{method:?}: {g:?}"
            );
            assert!(
                (g.center_y_px - t.center_y_px).abs() < 0.01,
                "{method:?}: {g:?}"
            );
            assert!((g.tilt_deg - t.tilt_deg).abs() < 0.005, "{method:?}: {g:?}");
            assert!(
                (g.perpendicularity_deg - 0.2).abs() < 0.01,
                "{method:?}: {g:?}"
            );
            assert!(r.warnings.is_empty(), "{:?}", r.warnings);
            // The crossing region is excluded from both lines.
            for p in r.h_line.points.iter() {
                assert!(
                    (p.point.x_px - t.center_x_px).abs() > 8.0,
                    "{method:?}: {p:?}"
                );
            }
            for p in r.v_line.points.iter() {
                assert!(
                    (p.point.y_px - t.center_y_px).abs() > 8.0,
                    "{method:?}: {p:?}"
                );
            }
        }
    }

    #[test]
    fn extreme_tilts_widths_and_peaks() {
        // The issue's ranges: tilt ±10°, σ 1.5–5 px, peak 120–400, a centre
        // far from the image centre and 3° off perpendicular. 1280x960 at
        // noise 3: the centre's 1-sigma is <= 0.003 px in all of these (the
        // dim σ = 1.5 stripe being the worst); 0.015 px is 5 sigma.
        let cases = [
            (10.0, 1.5, 120.0),
            (-10.0, 5.0, 400.0),
            (7.0, 3.0, 250.0),
            (-4.0, 1.5, 400.0),
        ];
        for (k, &(tilt, sigma, peak)) in cases.iter().enumerate() {
            let mut scene = CrossScene::typical(20 + k as u64);
            scene.center_x_px = 300.7;
            scene.center_y_px = 650.2;
            scene.h_angle_deg = tilt;
            scene.v_angle_deg = tilt + 3.0;
            scene.h_sigma_px = sigma;
            scene.v_sigma_px = sigma;
            scene.h_peak_gray = peak;
            scene.v_peak_gray = peak;
            let t = scene.truth();
            let img = render_cross(&scene).unwrap();
            let r = find_cross(&img, &CrossParams::default()).unwrap();
            let g = r.geometry;
            let what = format!(
                "tilt {tilt} sigma {sigma} peak {peak}: {g:?} {:?}",
                r.warnings
            );
            assert!((g.center_x_px - t.center_x_px).abs() < 0.015, "{what}");
            assert!((g.center_y_px - t.center_y_px).abs() < 0.015, "{what}");
            assert!((g.tilt_deg - t.tilt_deg).abs() < 0.003, "{what}");
            assert!((g.perpendicularity_deg - 3.0).abs() < 0.006, "{what}");
            assert!(
                r.h_line.points_used > 1000 && r.v_line.points_used > 700,
                "{what}"
            );
        }
    }

    #[test]
    fn sixteen_bit_cross_keeps_its_range() {
        // The same scene at 16 bit (all gray values x 257): same accuracy.
        let mut scene = small_scene(4);
        scene.sensor.depth = BitDepth::Sixteen;
        scene.h_peak_gray *= 257.0;
        scene.v_peak_gray *= 257.0;
        scene.sensor.background_gray *= 257.0;
        scene.sensor.noise_gray *= 257.0;
        scene.sensor.gradient_x_gray_per_px *= 257.0;
        scene.sensor.gradient_y_gray_per_px *= 257.0;
        let img = render_cross(&scene).unwrap();
        let r = find_cross(&img, &CrossParams::default()).unwrap();
        let t = scene.truth();
        assert!(
            (r.geometry.center_x_px - t.center_x_px).abs() < 0.01,
            "{:?}",
            r.geometry
        );
        assert!(
            (r.geometry.center_y_px - t.center_y_px).abs() < 0.01,
            "{:?}",
            r.geometry
        );
        assert!(r.threshold_gray > 255, "{}", r.threshold_gray);
        // The saturation rule saw the 16-bit maximum.
        assert!(r
            .h_line
            .points
            .iter()
            .all(|p| p.point.saturated_excluded >= 2));
    }

    #[test]
    fn outliers_are_flagged() {
        // A bright blob on the horizontal stripe, away from the crossing:
        // its sections are shifted and must come out as outliers.
        let scene = small_scene(5);
        let mut img = render_cross(&scene).unwrap();
        let w = img.width() as usize;
        for x in 60..66 {
            let y = (scene.center_y_px + (x as f64 - scene.center_x_px) * 2f64.to_radians().tan())
                as usize;
            for yy in y + 3..y + 7 {
                img.data_mut()[yy * w + x] = 255;
            }
        }
        let r = find_cross(
            &img,
            &CrossParams {
                method: CenterMethod::Igcf,
                ..Default::default()
            },
        )
        .unwrap();
        let flagged: Vec<f64> = r
            .h_line
            .points
            .iter()
            .filter(|p| !p.inlier)
            .map(|p| p.point.x_px)
            .collect();
        assert!(
            flagged.iter().any(|&x| (60.0..66.0).contains(&x)),
            "{flagged:?}"
        );
        assert!((r.geometry.center_y_px - scene.center_y_px).abs() < 0.01);
    }

    fn err_of(img: &GrayImage) -> StripeError {
        match find_cross(img, &CrossParams::default()) {
            Err(e) => e,
            Ok(r) => panic!("expected an error, got {:?}", r.geometry),
        }
    }

    #[test]
    fn blank_white_and_black_images_have_no_contrast() {
        for v in [0, 255] {
            let img = GrayImage::filled(320, 240, BitDepth::Eight, v).unwrap();
            assert!(
                matches!(err_of(&img), StripeError::NoContrast { .. }),
                "{v}"
            );
        }
        let img = GrayImage::filled(320, 240, BitDepth::Sixteen, 65535).unwrap();
        assert!(matches!(err_of(&img), StripeError::NoContrast { .. }));
    }

    #[test]
    fn noise_only_image_has_no_stripe() {
        let mut scene = small_scene(6);
        scene.h_peak_gray = 0.0;
        scene.v_peak_gray = 0.0;
        scene.sensor.gradient_x_gray_per_px = 0.05;
        let img = render_cross(&scene).unwrap();
        assert!(
            matches!(err_of(&img), StripeError::NoStripe { .. }),
            "{:?}",
            err_of(&img)
        );
    }

    #[test]
    fn one_stripe_is_refused() {
        for tilt in [0.0, 4.0] {
            let mut scene = small_scene(7);
            scene.v_peak_gray = 0.0;
            scene.h_angle_deg = tilt;
            let img = render_cross(&scene).unwrap();
            assert_eq!(
                err_of(&img),
                StripeError::OneStripe {
                    found: "horizontal"
                },
                "tilt {tilt}"
            );
            let mut scene = small_scene(7);
            scene.h_peak_gray = 0.0;
            scene.v_angle_deg = tilt;
            let img = render_cross(&scene).unwrap();
            assert_eq!(
                err_of(&img),
                StripeError::OneStripe { found: "vertical" },
                "tilt {tilt}"
            );
        }
    }

    #[test]
    fn parallel_stripes_are_refused() {
        let scene = small_scene(8);
        let line = |y: f64, dir: f64| LaserStripe {
            point_x_px: 200.0,
            point_y_px: y,
            direction_deg: dir,
            sigma_px: 3.0,
            peak_gray: 400.0,
        };
        let img = render_stripes(&[line(100.0, 1.0), line(180.0, 1.0)], &scene.sensor).unwrap();
        assert_eq!(
            err_of(&img),
            StripeError::ParallelStripes {
                direction: "horizontal"
            }
        );
        // With a vertical stripe as well: still not one cross.
        let img = render_stripes(
            &[line(100.0, 1.0), line(180.0, 1.0), line(150.0, 91.0)],
            &scene.sensor,
        )
        .unwrap();
        assert_eq!(
            err_of(&img),
            StripeError::ParallelStripes {
                direction: "horizontal"
            }
        );
        let img = render_stripes(
            &[
                line(150.0, 90.0),
                LaserStripe {
                    point_x_px: 300.0,
                    ..line(150.0, 90.0)
                },
            ],
            &scene.sensor,
        )
        .unwrap();
        assert_eq!(
            err_of(&img),
            StripeError::ParallelStripes {
                direction: "vertical"
            }
        );
    }

    #[test]
    fn tiny_images_and_bad_parameters_are_errors() {
        for (w, h) in [(1, 1), (3, 200), (200, 3), (12, 12)] {
            let data: Vec<u16> = (0..w * h).map(|i| ((i * 37) % 256) as u16).collect();
            let img = GrayImage::from_vec(w, h, BitDepth::Eight, data).unwrap();
            assert!(
                find_cross(&img, &CrossParams::default()).is_err(),
                "{w}x{h}"
            );
        }
        let img = render_cross(&small_scene(9)).unwrap();
        let bad = CrossParams {
            bisquare_c: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            find_cross(&img, &bad),
            Err(StripeError::InvalidParameter { .. })
        ));
    }
}
