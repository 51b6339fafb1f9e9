//! Finding the laser cross in one image (the "Laser cross" panel): the
//! stripe pipeline with a selectable centre method, and, for the virtual
//! rig's demo image, the errors against the cross the renderer drew.
//!
//! # The errors against the truth
//!
//! With the measured centre (x, y), line angles h (from +x), v (from +y)
//! and tilt t = (h + v)/2 (FORMATS.md `angle_deg`), and the drawn ones
//! (x̂, ŷ, ĥ, v̂, t̂), the errors are the plain differences x − x̂, y − ŷ
//! (px) and h − ĥ, v − v̂, t − t̂ in arc-seconds (3600″ per degree). The
//! renderer draws straight stripes, so the drawn geometry is exact.

use thiserror::Error;

use crate::pipeline::image::GrayImage;
use crate::pipeline::stripe::{find_cross, CenterMethod, CrossParams, CrossResult};
use crate::sim::rig::{TrueCross, VirtualRig, VirtualSourceError};

/// Arc-seconds per degree.
const ARCSEC_PER_DEG: f64 = 3600.0;

/// Why no demo image could be measured.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CrossMeasurementError {
    /// The virtual image could not be rendered.
    #[error(transparent)]
    Source(#[from] VirtualSourceError),
}

/// The measured cross minus the drawn one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossErrors {
    /// Centre x error (px).
    pub center_x_px: f64,
    /// Centre y error (px).
    pub center_y_px: f64,
    /// Tilt error (″).
    pub tilt_arcsec: f64,
    /// Horizontal line angle error (″).
    pub h_angle_arcsec: f64,
    /// Vertical line angle error (″).
    pub v_angle_arcsec: f64,
}

/// One image's cross.
#[derive(Debug, Clone)]
pub struct CrossMeasurement {
    /// The cross drawn, for a rendered image.
    pub truth: Option<TrueCross>,
    /// The measurement, or why the stripe pipeline found no cross (a
    /// result of the session, shown to the user, not a failure of it).
    pub result: Result<CrossResult, String>,
    /// The measurement minus the truth, when both exist.
    pub errors: Option<CrossErrors>,
}

/// The errors of `result` against `truth` (see the module doc).
pub fn cross_errors(result: &CrossResult, truth: &TrueCross) -> CrossErrors {
    let g = &result.geometry;
    CrossErrors {
        center_x_px: g.center_x_px - truth.center_x_px,
        center_y_px: g.center_y_px - truth.center_y_px,
        tilt_arcsec: (g.tilt_deg - truth.tilt_deg) * ARCSEC_PER_DEG,
        h_angle_arcsec: (g.h_angle_deg - truth.h_angle_deg) * ARCSEC_PER_DEG,
        v_angle_arcsec: (g.v_angle_deg - truth.v_angle_deg) * ARCSEC_PER_DEG,
    }
}

/// The stripe parameters with `method` and the defaults otherwise (the
/// panel's).
pub fn cross_params(method: CenterMethod) -> CrossParams {
    CrossParams {
        method,
        ..CrossParams::default()
    }
}

/// Finds the cross of `image` with `params` and compares it with `truth`
/// where given (the panel's and the `cross` subcommand's step).
pub fn measure_cross(
    image: &GrayImage,
    params: &CrossParams,
    truth: Option<TrueCross>,
) -> CrossMeasurement {
    let result = find_cross(image, params).map_err(|e| e.to_string());
    let errors = match (&result, &truth) {
        (Ok(r), Some(t)) => Some(cross_errors(r, t)),
        _ => None,
    };
    CrossMeasurement {
        truth,
        result,
        errors,
    }
}

/// The virtual rig's demo cross of `seed` (with `speckle_contrast` where
/// given), measured with `method`: the image and its measurement.
pub fn measure_virtual_cross(
    seed: u64,
    speckle_contrast: Option<f64>,
    method: CenterMethod,
) -> Result<(GrayImage, CrossMeasurement), CrossMeasurementError> {
    let rendered = VirtualRig::new(seed).cross_image(speckle_contrast)?;
    let measurement = measure_cross(&rendered.image, &cross_params(method), Some(rendered.truth));
    Ok((rendered.image, measurement))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;

    #[test]
    fn the_seed_1_cross_is_found_within_a_hundredth_of_a_pixel() {
        let (_, m) = measure_virtual_cross(1, None, CenterMethod::default()).unwrap();
        let e = m.errors.expect("a cross and its truth");
        println!("{e:?}");
        // A saturated σ = 3 px stripe at noise 3 over ~1000 sections per
        // line: the centre to well below 0.01 px, the tilt to a few ″.
        assert!(
            e.center_x_px.abs() < 0.01 && e.center_y_px.abs() < 0.01,
            "{e:?}"
        );
        // Seed 1: 0.0004 / −0.0006 px, tilt 0.24″, h 0.38″, v 0.10″.
        assert!(e.tilt_arcsec.abs() < 2.0, "{e:?}");
        assert!(
            e.h_angle_arcsec.abs() < 2.0 && e.v_angle_arcsec.abs() < 2.0,
            "{e:?}"
        );
    }

    #[test]
    fn speckle_costs_accuracy_but_still_finds_the_cross() {
        let (_, m) = measure_virtual_cross(1, Some(0.25), CenterMethod::default()).unwrap();
        let e = m.errors.expect("a cross and its truth");
        println!("{e:?}");
        // Seed 1 with 25 % speckle: 0.0036 / 0.0058 px, v line 17″.
        assert!(
            e.center_x_px.abs() < 0.02 && e.center_y_px.abs() < 0.02,
            "{e:?}"
        );
        assert!(e.v_angle_arcsec.abs() < 60.0, "{e:?}");
    }

    #[test]
    fn a_blank_image_has_no_cross_and_no_errors() {
        let blank = GrayImage::filled(320, 240, BitDepth::Eight, 20).unwrap();
        let truth = TrueCross {
            center_x_px: 160.0,
            center_y_px: 120.0,
            h_angle_deg: 0.0,
            v_angle_deg: 0.0,
            tilt_deg: 0.0,
        };
        let m = measure_cross(&blank, &cross_params(CenterMethod::default()), Some(truth));
        assert!(
            matches!(&m.result, Err(reason) if !reason.is_empty()),
            "{:?}",
            m.result
        );
        assert!(m.errors.is_none());
        assert_eq!(m.truth, Some(truth));
    }

    #[test]
    fn a_bad_speckle_contrast_is_refused() {
        let e = measure_virtual_cross(1, Some(f64::NAN), CenterMethod::default()).unwrap_err();
        assert!(e.to_string().contains("speckle"), "{e}");
    }
}
