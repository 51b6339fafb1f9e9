//! The screen calibration of the laser-cross rig: each screen's
//! `image_from_screen` (homography with lens distortion) from a camera
//! image of a dot-grid plate on the screen
//! ([`crate::pipeline::lasercross::dot_grid`]), one screen at a time
//! ([`calibrate_screen_image`], the `lasercross-screen` subcommand) or the
//! three screens of the virtual rig in one session ([`calibrate_screens`],
//! the "Calibrate screens" button), with the calibrated map's difference
//! from the true one where the rig knows it.
//!
//! # The map difference
//!
//! Two maps a, t of the same camera are compared on a 2 mm raster s over
//! the screen's active area (half extent (A, B) mm): the image points
//! differ by δx = a(s) − t(s) px; through the inverse of t's Jacobian
//! J = ∂t/∂s (px/mm) at s this is the screen displacement J⁻¹ δx (mm), to
//! first order the distance between the screen points the two maps put at
//! the same pixel. The difference is its largest norm over the raster, in
//! µm on the screen ([`map_difference_um`]); raster points where either
//! map is undefined or J is singular are skipped.
//!
//! # Residual display
//!
//! Each dot's residual is drawn magnified by the largest 1-2-5 number that
//! draws the RMS residual at most 0.4 grid pitches long
//! ([`residual_scale`]); the pitch in pixels is the square root of
//! |det J| at the screen origin times the pitch in mm.

use std::sync::Arc;

use nalgebra::Vector2;
use thiserror::Error;

use crate::devices::CameraError;
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::dot_grid::{
    calibrate_screen_from_image, DotGridCalibration, DotGridError, DotGridOptions, DotGridSpec,
};
use crate::pipeline::lasercross::image_from_screen::ImageFromScreen;
use crate::pipeline::lasercross::ScreenId;
use crate::sim::rig::VirtualLaserCross;
use crate::workflows::job::{JobContext, JobError};

/// Raster spacing of the map difference (mm on the screen).
const RASTER_MM: f64 = 2.0;

/// Errors of the screen calibration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ScreenCalibrationError {
    /// The camera gave no image of the plate.
    #[error("screen {screen}: {source}")]
    Camera {
        /// The screen.
        screen: ScreenId,
        /// The camera's reason.
        source: CameraError,
    },
    /// The image has no usable grid, or the fit failed.
    #[error("screen {screen}: {source}")]
    Calibration {
        /// The screen.
        screen: ScreenId,
        /// The dot-grid module's reason.
        source: DotGridError,
    },
    /// No raster point of the active area maps through both maps.
    #[error("screen {0}: the maps share no point of the active area")]
    NoOverlap(ScreenId),
    /// The session was cancelled.
    #[error("cancelled")]
    Cancelled,
}

impl From<ScreenCalibrationError> for JobError {
    fn from(e: ScreenCalibrationError) -> Self {
        match e {
            ScreenCalibrationError::Cancelled => JobError::Cancelled,
            other => JobError::Failed(other.to_string()),
        }
    }
}

/// One screen's calibration from one image.
#[derive(Debug, Clone)]
pub struct ScreenImageCalibration {
    /// The pipeline's result (map, residuals, covariance, warnings).
    pub result: DotGridCalibration,
    /// Residual vectors are best drawn this many times their length.
    pub residual_scale: f64,
}

/// One screen of a session on the virtual rig.
#[derive(Debug, Clone)]
pub struct CalibratedScreen {
    /// The screen.
    pub screen: ScreenId,
    /// The calibration from its dot-grid image.
    pub calibration: ScreenImageCalibration,
    /// The dot-grid image.
    pub image: Arc<GrayImage>,
    /// Largest difference of the map the rig believed before from the true
    /// map over the active area (µm on the screen).
    pub before_um: f64,
    /// The same for the calibrated map (µm).
    pub after_um: f64,
}

/// The magnification of residual vectors (see the module doc): `rms_px`
/// and `pitch_px` below 1e-9 px or not finite are taken as 1e-9 px and
/// 1 px.
pub fn residual_scale(rms_px: f64, pitch_px: f64) -> f64 {
    let rms = if rms_px.is_finite() {
        rms_px.max(1e-9)
    } else {
        1e-9
    };
    let pitch = if pitch_px.is_finite() && pitch_px > 1e-9 {
        pitch_px
    } else {
        1.0
    };
    let target = 0.4 * pitch / rms;
    let decade = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&v| v <= target)
        .unwrap_or(decade)
}

/// The largest difference of `a` from `truth` over the active area of half
/// extent `half_extent_mm` (µm on the screen, see the module doc); `None`
/// when no raster point maps through both.
pub fn map_difference_um(
    a: &ImageFromScreen,
    truth: &ImageFromScreen,
    half_extent_mm: [f64; 2],
) -> Option<f64> {
    let steps = |h: f64| {
        if h.is_finite() && h >= 0.0 {
            // At most 10⁴ raster points per axis: a bound for absurd extents.
            (h / RASTER_MM).floor().min(5000.0) as i32
        } else {
            -1
        }
    };
    let (ni, nj) = (steps(half_extent_mm[0]), steps(half_extent_mm[1]));
    let mut worst: Option<f64> = None;
    for i in -ni..=ni {
        for j in -nj..=nj {
            let s = Vector2::new(RASTER_MM * i as f64, RASTER_MM * j as f64);
            let (Some(x), Some((t, jac))) = (a.image_from_screen(s), truth.map_with_jacobian(s))
            else {
                continue;
            };
            let Some(inv) = jac.try_inverse() else {
                continue;
            };
            let d_um = (inv * (x - t)).norm() * 1000.0;
            if d_um.is_finite() {
                worst = Some(worst.map_or(d_um, |w| w.max(d_um)));
            }
        }
    }
    worst
}

/// One screen's map from its dot-grid `image` (the subcommand's and the
/// session's step).
pub fn calibrate_screen_image(
    screen: ScreenId,
    image: &GrayImage,
    spec: &DotGridSpec,
    options: &DotGridOptions,
) -> Result<ScreenImageCalibration, ScreenCalibrationError> {
    let result = calibrate_screen_from_image(image, spec, options)
        .map_err(|source| ScreenCalibrationError::Calibration { screen, source })?;
    let map = &result.calibration.image_from_screen;
    let pitch_px = map
        .map_with_jacobian(Vector2::zeros())
        .map_or(1.0, |(_, j)| j.determinant().abs().sqrt() * spec.pitch_mm);
    let residual_scale = residual_scale(result.calibration.rms_px, pitch_px);
    Ok(ScreenImageCalibration {
        result,
        residual_scale,
    })
}

/// The three screens of the virtual rig: each screen's camera takes an
/// image of a `spec` plate, the map is calibrated from it, and the believed
/// and the calibrated map are compared with the truth. The rig is not
/// changed: the caller stores the maps ([`VirtualLaserCross::set_believed_map`]).
pub fn calibrate_screens(
    rig: &VirtualLaserCross,
    spec: &DotGridSpec,
    options: &DotGridOptions,
    ctx: &JobContext,
) -> Result<[CalibratedScreen; 3], ScreenCalibrationError> {
    let cancelled = |_| ScreenCalibrationError::Cancelled;
    let mut out = Vec::with_capacity(3);
    for screen in ScreenId::ALL {
        ctx.checkpoint().map_err(cancelled)?;
        let i = screen.index();
        ctx.progress(
            i as f32 / 3.0,
            format!("screen {screen}: rendering the dot grid"),
        );
        let frame = rig
            .dot_grid_camera(screen, spec)
            .grab()
            .map_err(|source| ScreenCalibrationError::Camera { screen, source })?;
        ctx.checkpoint().map_err(cancelled)?;
        ctx.progress(
            (i as f32 + 0.5) / 3.0,
            format!("screen {screen}: calibrating"),
        );
        let calibration = calibrate_screen_image(screen, &frame.image, spec, options)?;
        let (truth, half_extent_mm) = rig.true_map(screen);
        let believed = &rig.believed().screens[i].image_from_screen;
        let difference = |map: &ImageFromScreen| {
            map_difference_um(map, truth, half_extent_mm)
                .ok_or(ScreenCalibrationError::NoOverlap(screen))
        };
        let before_um = difference(believed)?;
        let after_um = difference(&calibration.result.calibration.image_from_screen)?;
        out.push(CalibratedScreen {
            screen,
            calibration,
            image: Arc::new(frame.image),
            before_um,
            after_um,
        });
    }
    let [k, p, q]: [CalibratedScreen; 3] = out
        .try_into()
        .map_err(|_| ScreenCalibrationError::NoOverlap(ScreenId::K))?;
    Ok([k, p, q])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;
    use crate::sim::rig::VirtualRig;

    #[test]
    fn the_virtual_rigs_screens_calibrate_to_a_micrometre_of_the_truth() {
        let rig = VirtualRig::new(7).laser_cross().unwrap();
        let screens = calibrate_screens(
            &rig,
            &DotGridSpec::default(),
            &DotGridOptions::default(),
            &JobContext::foreground(),
        )
        .unwrap();
        for s in &screens {
            let c = &s.calibration.result.calibration;
            println!(
                "screen {}: {} dots, RMS {:.3} µm, map {:.2} -> {:.3} µm, ×{}",
                s.screen, c.dots, c.rms_um, s.before_um, s.after_um, s.calibration.residual_scale
            );
            // Point-line on 20 px dots at noise 2: ~0.25 µm per axis.
            assert!(c.rms_um < 0.6, "RMS {} µm", c.rms_um);
            assert!(c.dots > 450, "{} dots", c.dots);
            // The believed (uncalibrated) map is tens of µm off (300 ppm
            // scale, lens distortion); the fitted one below a µm.
            assert!(s.before_um > 10.0, "{} µm", s.before_um);
            assert!(s.after_um < 1.0, "{} µm", s.after_um);
        }
    }

    #[test]
    fn the_map_difference_is_zero_for_the_same_map_and_the_shift_otherwise() {
        let truth = ImageFromScreen::square_on(640, 480, 10.0);
        assert_eq!(map_difference_um(&truth, &truth, [20.0, 15.0]), Some(0.0));
        let mut shifted = truth.clone();
        // 1 px at 10 px/mm: 100 µm everywhere.
        shifted.homography[0][2] += 1.0;
        let d = map_difference_um(&shifted, &truth, [20.0, 15.0]).unwrap();
        assert!((d - 100.0).abs() < 1e-6, "{d} µm");
        assert_eq!(map_difference_um(&shifted, &truth, [f64::NAN, 1.0]), None);
        assert_eq!(map_difference_um(&shifted, &truth, [-1.0, 1.0]), None);
    }

    #[test]
    fn the_residual_scale_is_a_1_2_5_number_and_finite_on_bad_input() {
        // 0.4 · 100 px / 0.01 px = 4000: the largest 1-2-5 number ≤ it.
        assert_eq!(residual_scale(0.01, 100.0), 2000.0);
        assert_eq!(residual_scale(0.02, 100.0), 2000.0);
        assert_eq!(residual_scale(0.04, 100.0), 1000.0);
        for (rms, pitch) in [
            (0.0, 100.0),
            (f64::NAN, 100.0),
            (0.01, f64::NAN),
            (0.01, 0.0),
        ] {
            let s = residual_scale(rms, pitch);
            assert!(s.is_finite() && s > 0.0, "{rms} {pitch}: {s}");
        }
    }

    #[test]
    fn an_image_without_a_grid_is_a_calibration_error() {
        let blank = GrayImage::filled(320, 240, BitDepth::Eight, 20).unwrap();
        let e = calibrate_screen_image(
            ScreenId::P,
            &blank,
            &DotGridSpec::default(),
            &DotGridOptions::default(),
        )
        .unwrap_err();
        assert!(
            matches!(e, ScreenCalibrationError::Calibration { .. }),
            "{e}"
        );
        assert!(e.to_string().starts_with("screen p"), "{e}");
    }

    #[test]
    fn a_plate_the_renderer_refuses_is_a_camera_error() {
        let rig = VirtualRig::new(7).laser_cross().unwrap();
        let bad = DotGridSpec {
            pitch_mm: 0.0,
            ..DotGridSpec::default()
        };
        let e = calibrate_screens(
            &rig,
            &bad,
            &DotGridOptions::default(),
            &JobContext::foreground(),
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                ScreenCalibrationError::Camera {
                    screen: ScreenId::K,
                    ..
                }
            ),
            "{e}"
        );
    }
}
