//! Locating circular targets in one frame (the "Targets" panel): one
//! method of seed 001 or all of them, and, for a frame of the virtual rig,
//! each method's error against the ellipses the renderer drew.
//!
//! # The error against the truth
//!
//! For every whole (not partial) target of a report, the distance from its
//! centre to the nearest drawn ellipse centre is its error, provided it is
//! below [`MATCH_RADIUS_PX`] (farther, the target is not that ellipse: a
//! spurious blob or a merged pair, which the method comparison shows
//! instead). The RMS of those errors is the method's error on the frame,
//!
//! RMS = sqrt( Σ_k |c_k − e(k)|² / n ),
//!
//! with c_k the located centre and e(k) the nearest drawn centre; it is
//! `None` when no target matched. The drawn ellipse centre is the truth of
//! the image, not the image of the circle's centre (DESIGN.md, "Known
//! problems in the seeds"): this is the localisation error alone, as in
//! seed 001's comparison of the methods.

use thiserror::Error;

use crate::pipeline::image::GrayImage;
use crate::pipeline::targets::{
    locate_all_methods, locate_targets, Method, Params, TargetError, TargetReport,
};
use crate::sim::rig::{TrueTarget, VirtualRig, VirtualSourceError};

/// Largest distance (px) at which a located target counts as a drawn one.
pub const MATCH_RADIUS_PX: f64 = 1.0;

/// Errors of the target measurement.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TargetMeasurementError {
    /// The virtual frame could not be rendered.
    #[error(transparent)]
    Source(#[from] VirtualSourceError),
    /// The locator refused the image or its parameters.
    #[error("locating targets: {0}")]
    Locate(#[from] TargetError),
}

/// One frame's targets, per method.
#[derive(Debug, Clone)]
pub struct TargetMeasurement {
    /// One report per method run (the selected one, or all six).
    pub reports: Vec<TargetReport>,
    /// Per report (same order), the RMS centre error (px) against the
    /// renderer's truth: `None` for an image without truth, or a report
    /// none of whose whole targets matched a drawn one.
    pub truth_rms_px: Vec<Option<f64>>,
    /// Whether the frame came with the renderer's truth.
    pub has_truth: bool,
}

/// The RMS centre error (px) of `report`'s whole targets against the
/// nearest of `truth` within [`MATCH_RADIUS_PX`] (see the module doc).
pub fn truth_rms_px(report: &TargetReport, truth: &[TrueTarget]) -> Option<f64> {
    let errors: Vec<f64> = report
        .targets
        .iter()
        .filter(|t| t.partial.is_none() && t.x.is_finite() && t.y.is_finite())
        .filter_map(|t| {
            truth
                .iter()
                .map(|e| (e.center_x_px - t.x).hypot(e.center_y_px - t.y))
                .filter(|d| d.is_finite())
                .min_by(f64::total_cmp)
                .filter(|d| *d < MATCH_RADIUS_PX)
        })
        .collect();
    (!errors.is_empty())
        .then(|| (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt())
}

/// Locates the targets of `image` with `method` (all methods for `None`)
/// and `params`, and compares each report with `truth` when the image has
/// one (the panel's and the `targets` subcommand's step).
pub fn measure_targets(
    image: &GrayImage,
    method: Option<Method>,
    params: &Params,
    truth: Option<&[TrueTarget]>,
) -> Result<TargetMeasurement, TargetMeasurementError> {
    let reports = match method {
        Some(m) => vec![locate_targets(image, m, params)?],
        None => locate_all_methods(image, params)?,
    };
    let truth_rms_px = reports
        .iter()
        .map(|r| truth.and_then(|t| truth_rms_px(r, t)))
        .collect();
    Ok(TargetMeasurement {
        reports,
        truth_rms_px,
        has_truth: truth.is_some(),
    })
}

/// The virtual rig's demo target frame of `seed`, measured with the
/// default parameters: the image and its measurement against the truth.
pub fn measure_virtual_frame(
    seed: u64,
    method: Option<Method>,
) -> Result<(GrayImage, TargetMeasurement), TargetMeasurementError> {
    let frame = VirtualRig::new(seed).target_frame()?;
    let measurement = measure_targets(
        &frame.image,
        method,
        &Params::default(),
        Some(&frame.targets),
    )?;
    Ok((frame.image, measurement))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;

    #[test]
    fn the_seed_1_frame_is_located_within_the_noise_by_every_method() {
        let (_, m) = measure_virtual_frame(1, None).unwrap();
        assert_eq!(m.reports.len(), 6);
        assert!(m.has_truth);
        for (r, rms) in m.reports.iter().zip(&m.truth_rms_px) {
            let rms = rms.expect("matched targets");
            println!("{}: RMS {rms:.4} px", r.method.name());
            // Noise σ 2 on an amplitude of 190 over 6–18 px targets: the
            // centroid's 1σ is ~0.01 px; every method stays below 0.1 px.
            assert!(rms < 0.1, "{}: {rms} px", r.method.name());
        }
        let point_line = m
            .reports
            .iter()
            .position(|r| r.method == Method::PointLine)
            .unwrap();
        let rms = m.truth_rms_px[point_line].unwrap();
        assert!(rms < 0.02, "point-line {rms} px");
    }

    #[test]
    fn an_image_without_truth_has_no_truth_error() {
        let frame = VirtualRig::new(2).target_frame().unwrap();
        let m = measure_targets(
            &frame.image,
            Some(Method::PointLine),
            &Params::default(),
            None,
        )
        .unwrap();
        assert_eq!(m.reports.len(), 1);
        assert_eq!(m.truth_rms_px, vec![None]);
        assert!(!m.has_truth);
        assert!(m.reports[0].targets.len() >= 25);
    }

    #[test]
    fn a_truth_far_from_every_target_matches_nothing() {
        let frame = VirtualRig::new(1).target_frame().unwrap();
        let m = measure_targets(
            &frame.image,
            Some(Method::PointLine),
            &Params::default(),
            None,
        )
        .unwrap();
        let far = [TrueTarget {
            center_x_px: -1e6,
            center_y_px: f64::NAN,
            semi_major_px: 5.0,
            semi_minor_px: 5.0,
            angle_deg: 0.0,
        }];
        assert_eq!(truth_rms_px(&m.reports[0], &far), None);
        assert_eq!(truth_rms_px(&m.reports[0], &[]), None);
    }

    #[test]
    fn a_blank_image_gives_no_targets_or_an_error_but_no_nan() {
        let blank = GrayImage::filled(64, 48, BitDepth::Eight, 0).unwrap();
        match measure_targets(&blank, None, &Params::default(), Some(&[])) {
            Ok(m) => {
                assert!(m.reports.iter().all(|r| r.targets.is_empty()));
                assert!(m.truth_rms_px.iter().all(Option::is_none));
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
}
