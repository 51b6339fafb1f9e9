//! Capturing and measuring poses of the laser-cross fixture (the "Laser
//! cross rig" panel): move the fixture to a visit of its trajectory, take
//! a frame from each of the three screens' cameras, find the cross in each
//! ([`crate::pipeline::lasercross::chain::find_crosses`]), and measure the
//! 6-DoF deviation of a pose from a reference pose through the believed
//! rig ([`crate::pipeline::lasercross::chain::deviation_from_found`]),
//! next to the true deviation the virtual rig knows.
//!
//! # Data flow (DESIGN.md, "Data flow of a repeatability test")
//!
//! fixture at visit i → three camera frames → stripe cross per screen
//! (centre, line angles, their 1σ) → screen coordinates through each
//! camera's believed `image_from_screen` → exact ray–plane inverse against
//! the reference's crosses → (Δx, Δy, Δz) mm and (Δα, Δθ, Δγ) deg with
//! 1σ and the seed's redundancy residuals.
//!
//! The true deviation is ΔR = R₁R₀ᵀ as Euler angles (α, θ, γ) and
//! Δt = t₁ − t₀ of the fixture's actual poses (what a perfect rig would
//! report), so the difference of the two is the chain's error.
//!
//! The three cameras are grabbed on three threads (each renders or exposes
//! on its own); the cross search runs per image as the chain does. The
//! search of one pose (three 5 MP images) takes tens of milliseconds, the
//! inverse [`measure_sample`] well under one: the panel runs the first in
//! a job and the second on the UI thread.

use std::sync::Arc;

use nalgebra::Isometry3;
use thiserror::Error;

use crate::devices::{CameraError, CameraSource};
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::chain::{
    deviation_from_found, find_crosses, ChainError, ChainMeasurement, ChainOptions, FoundCrosses,
};
use crate::pipeline::lasercross::rig::LaserCrossRig;
use crate::sim::rig::{true_deviation, VirtualLaserCross};

/// Errors of a capture or a measurement.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CaptureError {
    /// A camera gave no frame.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A frame had no usable cross, or the inverse failed.
    #[error(transparent)]
    Chain(#[from] ChainError),
    /// A camera thread stopped unexpectedly (a bug in a driver).
    #[error("a camera thread stopped unexpectedly")]
    CameraThread,
}

/// One pose as the cameras saw it.
#[derive(Debug, Clone)]
pub struct CapturedPose {
    /// Visit number along the fixture's trajectory.
    pub index: u64,
    /// The actual fixture pose `meas_from_fixture` (the virtual rig's truth).
    pub true_pose: Isometry3<f64>,
    /// The frames of screens k, p, q.
    pub images: [Arc<GrayImage>; 3],
    /// The crosses found in them.
    pub found: FoundCrosses,
}

/// One measured sample: a pose against the reference.
#[derive(Debug, Clone)]
pub struct DeviationSample {
    /// The pose's visit number.
    pub index: u64,
    /// The chain's result (deviation with uncertainties, timing).
    pub measurement: ChainMeasurement,
    /// The true translation deviation (mm) from the virtual rig.
    pub true_translation_mm: [f64; 3],
    /// The true rotation deviation (deg).
    pub true_rotation_deg: [f64; 3],
}

/// Takes one frame from each camera (on a thread each) and finds the
/// three crosses.
pub fn grab_crosses(
    cameras: &mut [Box<dyn CameraSource>; 3],
    options: &ChainOptions,
) -> Result<([Arc<GrayImage>; 3], FoundCrosses), CaptureError> {
    let frames = std::thread::scope(|scope| {
        let handles: Vec<_> = cameras
            .iter_mut()
            .map(|camera| scope.spawn(move || camera.grab()))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .map_err(|_| CaptureError::CameraThread)?
                    .map_err(CaptureError::from)
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    let images: Vec<GrayImage> = frames.into_iter().map(|f| f.image).collect();
    let [k, p, q]: [GrayImage; 3] = images.try_into().map_err(|_| CaptureError::CameraThread)?;
    let found = find_crosses([&k, &p, &q], options)?;
    Ok(([k, p, q].map(Arc::new), found))
}

/// Moves the virtual fixture to visit `index`, grabs its three cameras and
/// finds the crosses.
pub fn capture_visit(
    fixture: &VirtualLaserCross,
    cameras: &mut [Box<dyn CameraSource>; 3],
    options: &ChainOptions,
    index: u64,
) -> Result<CapturedPose, CaptureError> {
    let true_pose = fixture.move_to_visit(index);
    let (images, found) = grab_crosses(cameras, options)?;
    Ok(CapturedPose {
        index,
        true_pose,
        images,
        found,
    })
}

/// The deviation of `current` from `reference` through the `believed`
/// rig, with the true deviation of the two poses.
pub fn measure_sample(
    believed: &LaserCrossRig,
    reference: &CapturedPose,
    current: &CapturedPose,
    options: &ChainOptions,
) -> Result<DeviationSample, CaptureError> {
    let measurement = deviation_from_found(believed, &reference.found, &current.found, options)?;
    let (true_translation_mm, true_rotation_deg) =
        true_deviation(&reference.true_pose, &current.true_pose);
    Ok(DeviationSample {
        index: current.index,
        measurement,
        true_translation_mm,
        true_rotation_deg,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::{CameraInfo, Frame};
    use crate::sim::rig::VirtualRig;

    #[test]
    fn two_visits_of_the_virtual_rig_are_measured_to_a_micrometre() {
        let fixture = VirtualRig::new(7).laser_cross().unwrap();
        let mut cameras = fixture.cameras();
        let options = ChainOptions::default();
        let reference = capture_visit(&fixture, &mut cameras, &options, 0).unwrap();
        let current = capture_visit(&fixture, &mut cameras, &options, 1).unwrap();
        let s = measure_sample(fixture.believed(), &reference, &current, &options).unwrap();
        assert_eq!(s.index, 1);
        let d = &s.measurement.deviation;
        for k in 0..3 {
            let e_um = (d.translation_mm[k] - s.true_translation_mm[k]) * 1e3;
            let e_as = (d.rotation_deg[k] - s.true_rotation_deg[k]) * 3600.0;
            println!("component {k}: {e_um:+.3} µm, {e_as:+.3}″");
            // The chain's noise floor is ~0.9 µm and 0.6″ per component
            // (sim::rig); the uncalibrated rig's systematic error over a
            // few µm of motion is far smaller.
            assert!(e_um.abs() < 1.0 && e_as.abs() < 1.0, "{e_um} µm, {e_as}″");
        }
        // The true motion between two visits is a few µm and arc-seconds.
        let t = s
            .true_translation_mm
            .iter()
            .map(|v| v.abs())
            .fold(0.0, f64::max);
        assert!(t > 1e-4 && t < 0.03, "{t} mm");
        // The same visit gives the same frames.
        let again = capture_visit(&fixture, &mut cameras, &options, 1).unwrap();
        assert_eq!(again.images, current.images);
    }

    struct Broken;

    impl CameraSource for Broken {
        fn info(&self) -> CameraInfo {
            CameraInfo {
                name: "broken".into(),
                width: 8,
                height: 8,
                bit_depth: crate::pipeline::image::BitDepth::Eight,
            }
        }

        fn grab(&mut self) -> Result<Frame, CameraError> {
            Err(CameraError::Acquisition {
                camera: "broken".into(),
                message: "unplugged".into(),
            })
        }
    }

    struct Blank;

    impl CameraSource for Blank {
        fn info(&self) -> CameraInfo {
            Broken.info()
        }

        fn grab(&mut self) -> Result<Frame, CameraError> {
            Ok(Frame {
                image: GrayImage::filled(64, 48, crate::pipeline::image::BitDepth::Eight, 20)
                    .unwrap(),
                timestamp_s: 0.0,
                exposure_us: None,
                gain_db: None,
            })
        }
    }

    #[test]
    fn a_camera_without_a_frame_or_a_frame_without_a_cross_is_an_error() {
        let options = ChainOptions::default();
        let mut broken: [Box<dyn CameraSource>; 3] =
            [Box::new(Blank), Box::new(Broken), Box::new(Blank)];
        let e = grab_crosses(&mut broken, &options).unwrap_err();
        assert!(matches!(e, CaptureError::Camera(_)), "{e}");
        assert!(e.to_string().contains("unplugged"), "{e}");
        let mut blank: [Box<dyn CameraSource>; 3] =
            [Box::new(Blank), Box::new(Blank), Box::new(Blank)];
        let e = grab_crosses(&mut blank, &options).unwrap_err();
        assert!(matches!(e, CaptureError::Chain(_)), "{e}");
    }
}
