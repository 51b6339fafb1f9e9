//! Circular target localisation (seed 001 §1.2 and §2, eq. 1–13, Table I):
//! detection of bright retro-reflective targets and six ways of measuring
//! each one's centre to a small fraction of a pixel.
//!
//! # Pipeline
//!
//! 1. [`detect_targets`] (`detection.rs`): threshold (`threshold.rs`,
//!    parameters in `detection_params.rs`), strided scan and union-find
//!    labelling of its runs (`run_labelling.rs`), blob fill with holes and
//!    fill ratio (`blob_fill.rs`), filters, ROI with margin (`roi.rs`),
//!    local background and noise (`ring_statistics.rs`); blobs at the
//!    border or merged with a neighbour are flagged partial.
//! 2. For each whole blob, one [`Method`], working only inside its ROI:
//!    * `centroid` — gray-weighted centroid, background subtracted, over
//!      a window around the blob (eq. 13, `centroid.rs`);
//!    * `binary-centroid` — mean of the pixels above half contrast
//!      (`binary_centroid.rs`);
//!    * `point` — Fitzgibbon's direct ellipse fit (eq. 4–7) in the
//!      Halíř–Flusser form on Hartley-normalised sub-pixel Canny edge points
//!      (`fitzgibbon.rs`, `edges.rs`);
//!    * `corrected-point` — the same after Heikkilä's curvature correction
//!      of the edge points (`heikkila.rs`);
//!    * `line` — Ouellet's dual ellipse from the gradients of all edge
//!      pixels (eq. 8–10, `ouellet.rs`);
//!    * `point-line` — Pătrăucean's stacked point and gradient equations
//!      (eq. 11–12) written for every edge-region pixel (`patraucean.rs`).
//!
//!    ROI pixels nearer to a neighbouring blob, and edge pixels whose
//!    gradient does not point towards the blob's centre (within 60°), are
//!    left out (`ownership.rs`).
//! 3. A [`TargetReport`]: one [`Target`] per blob with centre, axes, angle,
//!    area, 1-sigma centre uncertainty (residual-based for the point fits,
//!    propagated from the pixel noise for the centroid and the gradient
//!    methods, `uncertainty.rs`, `noise_propagation.rs`) and the partial
//!    flag; per-target failures become warnings, not an aborted frame.
//!
//! Conic ↔ ellipse conversions and the rejection of non-ellipses live in
//! `conic.rs`.
//!
//! # What is measured
//!
//! The centre of the target's *image ellipse*. Under perspective the image
//! of a circle's centre is not the ellipse's centre (DESIGN.md); that
//! correction belongs to the stereo pipeline, which knows the camera.
//!
//! # Speed
//!
//! Detection looks at every fourth row once; everything else happens in
//! the ROIs with buffers owned by a reusable [`TargetWorkspace`], so a frame
//! allocates a handful of vectors, never one per target. The gradient fits
//! spend their time in per-pixel loops — the scatter matrices (`scatter.rs`,
//! written out) and the noise propagation of the centre covariance
//! (`noise_propagation.rs`: three map updates per pixel along runs, only the
//! touched rectangle summed and cleared) — which run four pixels at a time
//! in SSE2 or AVX2 registers (`lanes.rs`, chosen at run time, identical
//! results). Per 14 px target the point-line fit with its covariance costs
//! 162k instructions (callgrind; 90k without the covariance, 231k and 404k
//! before the last two rounds of changes); `cargo bench --bench targets`
//! gives the times, and the README has the latest run.
//!
//! # Accuracy (synthetic, `accuracy_tests.rs`)
//!
//! Centre RMS per axis, semi-axes 5–25 px, axis ratio 0.8–1, blur
//! 0.5–1.5 px, contrast 180 gray levels, 60 targets per cell:
//!
//! | method | σ=0 | σ=1 | σ=2 | σ=4 | σ=8 |
//! |---|---|---|---|---|---|
//! | centroid | 0.0009 | 0.0046 | 0.0066 | 0.0171 | 0.0293 |
//! | binary-centroid | 0.0398 | 0.0437 | 0.0434 | 0.0537 | 0.0523 |
//! | point | 0.0019 | 0.0051 | 0.0108 | 0.0205 | 0.0561 |
//! | corrected-point | 0.0019 | 0.0051 | 0.0108 | 0.0205 | 0.0554 |
//! | line | 0.0025 | 0.0038 | 0.0062 | 0.0110 | 0.0223 |
//! | point-line | 0.0019 | 0.0029 | 0.0049 | 0.0098 | 0.0195 |
//!
//! The predicted 1-sigma of line and point-line tracks the real error
//! within 0.86–1.08, centroid 0.91–1.07, point 0.75–0.88.
//!
//! Dim targets (contrast 50, noise up to 8, `dim_target_tests.rs`) need the
//! noise floors: of the threshold (`threshold.rs`), of the Canny and
//! gradient-pixel thresholds (in units of a Sobel component's noise,
//! `gradient::sobel_component_noise`); the gradient methods stay within 3x
//! of the Cramér–Rao bound there.

pub mod binary_centroid;
mod blob_fill;
pub mod boundary;
pub mod centroid;
pub mod conic;
pub mod detection;
pub mod detection_params;
pub mod edges;
pub mod fitzgibbon;
pub mod gradient;
pub mod heikkila;
pub mod lanes;
pub mod noise_propagation;
pub mod ouellet;
pub mod ownership;
pub mod patraucean;
mod ring_statistics;
pub mod roi;
mod run_labelling;
pub mod scatter;
pub mod strong_pixels;
pub mod threshold;
pub mod uncertainty;

use std::fmt;
use std::str::FromStr;

use nalgebra::Matrix2;
use thiserror::Error;

pub use conic::{ConicError, Ellipse};
pub use detection::{
    detect_targets, Blob, DetectionParams, PartialReason, Roi, Threshold, ThresholdUsed,
};
pub use edges::{EdgeParams, EdgePoint};

use crate::pipeline::image::GrayImage;

/// Errors of target localisation as a whole (a frame).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TargetError {
    /// A parameter is outside its domain.
    #[error("invalid target parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A method name that is not one of FORMATS.md's.
    #[error("unknown target method '{0}' (expected one of centroid, binary-centroid, point, corrected-point, line, point-line)")]
    UnknownMethod(String),
}

/// Why one target could not be fitted.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FitError {
    /// Not enough edge points or gradient pixels.
    #[error("too few points ({found}, need {needed})")]
    TooFewPoints {
        /// Points available.
        found: usize,
        /// Points needed.
        needed: usize,
    },
    /// The data cannot determine a conic (collinear, singular system).
    #[error("degenerate data: {0}")]
    Degenerate(&'static str),
    /// The solver found no ellipse.
    #[error("not an ellipse: {0}")]
    NotAnEllipse(&'static str),
    /// The fitted conic is not a real ellipse.
    #[error(transparent)]
    Conic(#[from] ConicError),
}

/// The localisation methods, by their FORMATS.md names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Method {
    /// Gray-weighted centroid (eq. 13).
    Centroid,
    /// Binary centroid.
    BinaryCentroid,
    /// Fitzgibbon point ellipse (eq. 4–7).
    Point,
    /// Heikkilä-corrected points, then Fitzgibbon.
    CorrectedPoint,
    /// Ouellet line (dual) ellipse (eq. 8–10).
    Line,
    /// Pătrăucean point-line ellipse (eq. 11–12).
    PointLine,
}

impl Method {
    /// Every method, in FORMATS.md order.
    pub const ALL: [Method; 6] = [
        Method::Centroid,
        Method::BinaryCentroid,
        Method::Point,
        Method::CorrectedPoint,
        Method::Line,
        Method::PointLine,
    ];

    /// The FORMATS.md name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Centroid => "centroid",
            Method::BinaryCentroid => "binary-centroid",
            Method::Point => "point",
            Method::CorrectedPoint => "corrected-point",
            Method::Line => "line",
            Method::PointLine => "point-line",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = TargetError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| TargetError::UnknownMethod(s.to_string()))
    }
}

/// Parameters of the sub-pixel methods.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitParams {
    /// Canny hysteresis thresholds (point, corrected-point, point-line).
    pub edges: EdgeParams,
    /// Centroid method: the window is the blob's moment ellipse grown by
    /// this margin (px; ≥ 3 PSF sigmas, `centroid.rs`) on targets whose
    /// peak is 25 noise sigmas or more above the background.
    pub centroid_margin_px: f64,
    /// Centroid method: the margin at a peak of 15 noise sigmas or less,
    /// where the background noise in the window outweighs the cut
    /// edge signal (`centroid::window_margin_px`).
    pub centroid_low_snr_margin_px: f64,
    /// Line and point-line methods: pixels with |∇I| below this fraction of
    /// the ROI's maximum are left out.
    pub line_min_fraction: f32,
    /// Line and point-line methods: pixels with |∇I| below this many noise
    /// sigmas of one Sobel component are left out.
    pub line_noise_sigmas: f32,
    /// Compute the line and point-line methods' centre covariance (noise
    /// propagation; about as costly as the fit itself).
    pub centre_uncertainty: bool,
}

impl Default for FitParams {
    fn default() -> Self {
        Self {
            edges: EdgeParams::default(),
            centroid_margin_px: 5.0,
            centroid_low_snr_margin_px: 3.0,
            line_min_fraction: 0.1,
            line_noise_sigmas: 3.0,
            centre_uncertainty: true,
        }
    }
}

impl FitParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), TargetError> {
        let e = &self.edges;
        if !(e.low > 0.0 && e.low <= e.high && e.high <= 1.0) {
            return Err(TargetError::InvalidParameter {
                name: "edges",
                reason: "need 0 < low <= high <= 1".into(),
            });
        }
        if !(self.centroid_margin_px.is_finite()
            && self.centroid_low_snr_margin_px >= 0.0
            && self.centroid_low_snr_margin_px <= self.centroid_margin_px)
        {
            return Err(TargetError::InvalidParameter {
                name: "centroid_margin_px",
                reason: "need 0 <= centroid_low_snr_margin_px <= centroid_margin_px, finite".into(),
            });
        }
        if !(self.edges.high_noise_sigmas >= 0.0
            && self.edges.low_noise_sigmas >= 0.0
            && self.edges.high_noise_sigmas.is_finite()
            && self.edges.low_noise_sigmas.is_finite()
            && self.line_noise_sigmas >= 0.0
            && self.line_noise_sigmas.is_finite())
        {
            return Err(TargetError::InvalidParameter {
                name: "noise_sigmas",
                reason: "edge and line noise floors must be finite and >= 0".into(),
            });
        }
        if !(self.line_min_fraction >= 0.0 && self.line_min_fraction < 1.0) {
            return Err(TargetError::InvalidParameter {
                name: "line_min_fraction",
                reason: "must be in [0, 1)".into(),
            });
        }
        Ok(())
    }
}

/// All parameters of [`locate_targets`].
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Params {
    /// Detection.
    pub detection: DetectionParams,
    /// Sub-pixel fitting.
    pub fit: FitParams,
}

/// One method's result for one target before it becomes a [`Target`].
#[derive(Debug, Clone, PartialEq)]
pub struct EllipseFit {
    /// The ellipse (image pixels).
    pub ellipse: Ellipse,
    /// Centre covariance (px²), if the method estimates one.
    pub centre_cov_px2: Option<Matrix2<f64>>,
    /// Edge points, gradient pixels or pixels used.
    pub points_used: usize,
}

/// A located target.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Target {
    /// The blob's index in the frame's detection order.
    pub id: usize,
    /// Centre column (px).
    pub x: f64,
    /// Centre row (px).
    pub y: f64,
    /// Semi-major axis (px).
    pub semi_major: f64,
    /// Semi-minor axis (px).
    pub semi_minor: f64,
    /// Major-axis direction in (−90, 90] degrees.
    pub angle_deg: f64,
    /// Pixels of the blob above the detection threshold.
    pub area_px: u32,
    /// 1-sigma centre uncertainty sqrt((σx² + σy²)/2) (px), if estimated.
    pub sigma_px: Option<f64>,
    /// Centre covariance [σxx², σxy, σyy²] (px²), if estimated.
    pub centre_cov_px2: Option<[f64; 3]>,
    /// Edge points / gradient pixels / pixels the method used.
    pub points_used: usize,
    /// Set for targets at the border or merged with a neighbour: their
    /// values are the blob's binary moments, not a fit.
    pub partial: Option<PartialReason>,
}

/// The targets of one frame by one method.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TargetReport {
    /// The method used.
    pub method: Method,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// The targets, in detection order (ids may skip failed fits).
    pub targets: Vec<Target>,
    /// Targets that could not be fitted, one line each.
    pub warnings: Vec<String>,
    /// The detection threshold (`None` when the blobs were given, see
    /// [`locate_blobs`], or the image was flat).
    pub threshold: Option<ThresholdUsed>,
}

/// Reusable scratch buffers for [`locate_targets_with`].
#[derive(Debug, Clone, Default)]
pub struct TargetWorkspace {
    detection: detection::DetectionScratch,
    field: gradient::GradientField,
    edges: Vec<EdgePoint>,
    edge_scratch: edges::EdgeScratch,
    propagation: noise_propagation::NoisePropagation,
    values: Vec<f64>,
    strong: strong_pixels::StrongPixels,
    neighbours: Vec<ownership::Disc>,
}

/// Detects every target and locates it with `method`.
pub fn locate_targets(
    image: &GrayImage,
    method: Method,
    params: &Params,
) -> Result<TargetReport, TargetError> {
    locate_targets_with(image, method, params, &mut TargetWorkspace::default())
}

/// [`locate_targets`] with a caller-owned workspace (no allocation per
/// target; reuse it across frames).
pub fn locate_targets_with(
    image: &GrayImage,
    method: Method,
    params: &Params,
    ws: &mut TargetWorkspace,
) -> Result<TargetReport, TargetError> {
    params.fit.validate()?;
    let blobs = detection::detect_targets_with(image, &params.detection, &mut ws.detection)?;
    Ok(TargetReport {
        threshold: ws.detection.last_threshold(),
        ..locate_blobs(image, &blobs, method, &params.fit, ws)
    })
}

/// Every method on the same detected blobs (the method comparison of the
/// seed's study), in [`Method::ALL`] order.
pub fn locate_all_methods(
    image: &GrayImage,
    params: &Params,
) -> Result<Vec<TargetReport>, TargetError> {
    params.fit.validate()?;
    let mut ws = TargetWorkspace::default();
    let blobs = detection::detect_targets_with(image, &params.detection, &mut ws.detection)?;
    let threshold = ws.detection.last_threshold();
    Ok(Method::ALL
        .iter()
        .map(|&m| TargetReport {
            threshold,
            ..locate_blobs(image, &blobs, m, &params.fit, &mut ws)
        })
        .collect())
}

/// Locates already detected blobs with `method`.
pub fn locate_blobs(
    image: &GrayImage,
    blobs: &[Blob],
    method: Method,
    params: &FitParams,
    ws: &mut TargetWorkspace,
) -> TargetReport {
    let mut targets = Vec::with_capacity(blobs.len());
    let mut warnings = Vec::new();
    let mut neighbours = std::mem::take(&mut ws.neighbours);
    for (index, blob) in blobs.iter().enumerate() {
        ownership::neighbours_of(blobs, index, &mut neighbours);
        match fit_blob_among(image, blob, &neighbours, method, params, ws) {
            Ok(t) => targets.push(t),
            Err(e) => warnings.push(format!(
                "target {} near ({:.1}, {:.1}): {method} fit failed: {e}",
                blob.id, blob.x, blob.y
            )),
        }
    }
    ws.neighbours = neighbours;
    TargetReport {
        method,
        width: image.width(),
        height: image.height(),
        targets,
        warnings,
        threshold: None,
    }
}

/// Locates one blob with `method`, as if it had no neighbours (partial blobs
/// keep their binary moments and are not fitted).
pub fn fit_blob(
    image: &GrayImage,
    blob: &Blob,
    method: Method,
    params: &FitParams,
    ws: &mut TargetWorkspace,
) -> Result<Target, FitError> {
    fit_blob_among(image, blob, &[], method, params, ws)
}

/// Locates one blob with `method`; the ROI pixels nearer to one of the
/// `neighbours` (`ownership.rs`) are left out.
pub fn fit_blob_among(
    image: &GrayImage,
    blob: &Blob,
    neighbours: &[ownership::Disc],
    method: Method,
    params: &FitParams,
    ws: &mut TargetWorkspace,
) -> Result<Target, FitError> {
    let owner = ownership::Ownership {
        own: ownership::Disc::of(blob),
        others: neighbours,
    };
    if blob.partial.is_some() {
        return Ok(Target {
            id: blob.id,
            x: blob.x,
            y: blob.y,
            semi_major: blob.semi_major,
            semi_minor: blob.semi_minor,
            angle_deg: blob.angle_deg,
            area_px: blob.area_px,
            sigma_px: None,
            centre_cov_px2: None,
            points_used: blob.area_px as usize,
            partial: blob.partial,
        });
    }
    let fit = match method {
        Method::Centroid => {
            let margin = centroid::window_margin_px(
                (blob.peak as f64 - blob.background) / blob.noise_sigma,
                params.centroid_low_snr_margin_px,
                params.centroid_margin_px,
            );
            let window = Ellipse {
                x: blob.x,
                y: blob.y,
                semi_major: blob.semi_major + margin,
                semi_minor: blob.semi_minor + margin,
                angle_deg: blob.angle_deg,
            };
            centroid::gray_centroid(
                image,
                blob.roi,
                &window,
                blob.background,
                blob.noise_sigma,
                &owner,
            )?
        }
        Method::BinaryCentroid => binary_centroid::binary_centroid(
            image,
            blob.roi,
            blob.background,
            blob.peak as f64,
            &owner,
        )?,
        Method::Line | Method::PointLine => {
            ws.field.compute(image, blob.roi);
            ws.field.strong_pixels(
                params.line_min_fraction,
                params.line_noise_sigmas * gradient::sobel_component_noise(blob.noise_sigma),
                &owner,
                &mut ws.strong,
            );
            let noise = params.centre_uncertainty.then_some(blob.noise_sigma);
            if method == Method::Line {
                ouellet::fit_line_ellipse(&ws.strong, blob.roi, noise, &mut ws.propagation)?
            } else {
                patraucean::fit_point_line_region(&ws.strong, blob.roi, noise, &mut ws.propagation)?
            }
        }
        Method::Point | Method::CorrectedPoint => {
            ws.field.compute(image, blob.roi);
            edges::canny_edges(
                &ws.field,
                &params.edges,
                blob.noise_sigma,
                &owner,
                &mut ws.edge_scratch,
                &mut ws.edges,
            );
            let first = fitzgibbon::fit_point_ellipse(&ws.edges)?;
            if method == Method::Point {
                first
            } else {
                heikkila::correct_edge_points(
                    &ws.field,
                    &first.ellipse,
                    &mut ws.edges,
                    &mut ws.values,
                );
                fitzgibbon::fit_point_ellipse(&ws.edges)?
            }
        }
    };
    let e = fit.ellipse;
    // A fit whose centre left the blob's ROI is not this target.
    let roi = blob.roi;
    let inside = e.x >= roi.x0 as f64
        && e.y >= roi.y0 as f64
        && e.x <= (roi.x0 + roi.width) as f64
        && e.y <= (roi.y0 + roi.height) as f64;
    if !inside {
        return Err(FitError::NotAnEllipse(
            "fitted centre outside the target's ROI",
        ));
    }
    let cov = fit.centre_cov_px2;
    Ok(Target {
        id: blob.id,
        x: e.x,
        y: e.y,
        semi_major: e.semi_major,
        semi_minor: e.semi_minor,
        angle_deg: e.angle_deg,
        area_px: blob.area_px,
        sigma_px: cov.map(|c| uncertainty::sigma_of(&c)),
        centre_cov_px2: cov.map(|c| [c[(0, 0)], c[(0, 1)], c[(1, 1)]]),
        points_used: fit.points_used,
        partial: None,
    })
}

#[cfg(test)]
mod accuracy_tests;
#[cfg(test)]
mod dim_target_tests;
#[cfg(test)]
mod merged_tests;
