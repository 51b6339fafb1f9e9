//! The "Laser cross rig" panel's live session: visits of the fixture's
//! trajectory captured one after the other
//! ([`super::lasercross_capture::capture_visit`]), each with its images
//! binned for display ([`crate::pipeline::binning`]) when a camera frame
//! is larger than the GPU's largest texture, handed to the panel as they
//! come until it cancels or stops listening.

use std::sync::Arc;

use crate::devices::CameraSource;
use crate::pipeline::binning::{bin_mean, factor_to_fit};
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::chain::ChainOptions;
use crate::sim::rig::VirtualLaserCross;
use crate::workflows::job::{JobContext, JobError};
use crate::workflows::lasercross_capture::{capture_visit, CapturedPose};

/// One pose as the cameras saw it, with its images as shown.
#[derive(Clone)]
pub struct DisplayedPose {
    /// The pose: visit number, true pose, images, crosses found.
    pub pose: CapturedPose,
    /// The images as shown: binned by `display_bin` when a camera image is
    /// larger than the display's largest texture.
    pub display: [Arc<GrayImage>; 3],
    /// The display binning factor (1 = full resolution).
    pub display_bin: u32,
}

/// `image` binned so that its longer side fits `max_side_px`, with the
/// factor used (1: the image itself).
pub fn binned_for_display(image: Arc<GrayImage>, max_side_px: usize) -> (Arc<GrayImage>, u32) {
    let bin = factor_to_fit(image.width().max(image.height()), max_side_px);
    if bin <= 1 {
        return (image, 1);
    }
    match bin_mean(&image, bin) {
        Ok(binned) => (Arc::new(binned), bin),
        Err(_) => (image, 1),
    }
}

/// Captures visit `index` and bins its images so that the longer side fits
/// `max_side_px`.
pub fn capture_for_display(
    fixture: &VirtualLaserCross,
    cameras: &mut [Box<dyn CameraSource>; 3],
    options: &ChainOptions,
    index: u64,
    max_side_px: usize,
) -> Result<DisplayedPose, JobError> {
    let pose = capture_visit(fixture, cameras, options, index)
        .map_err(|e| JobError::Failed(e.to_string()))?;
    // The three cameras share one factor (the largest any of them needs),
    // so that the three views are drawn at the same scale.
    let longest = pose
        .images
        .iter()
        .map(|i| i.width().max(i.height()))
        .max()
        .unwrap_or(1);
    let bin = factor_to_fit(longest, max_side_px);
    let display = pose
        .images
        .clone()
        .map(|image| match bin_mean(&image, bin) {
            Ok(binned) if bin > 1 => Arc::new(binned),
            _ => image,
        });
    Ok(DisplayedPose {
        pose,
        display,
        display_bin: bin,
    })
}

/// Captures visits `first`, `first + 1`, … and hands each to `deliver`
/// until the job is cancelled (an error, [`JobError::Cancelled`]) or
/// `deliver` returns false (the listener is gone: a normal end).
pub fn stream_visits(
    ctx: &JobContext,
    fixture: &VirtualLaserCross,
    options: &ChainOptions,
    first: u64,
    max_side_px: usize,
    mut deliver: impl FnMut(DisplayedPose) -> bool,
) -> Result<(), JobError> {
    let mut cameras = fixture.cameras();
    let mut index = first;
    loop {
        ctx.checkpoint()?;
        let pose = capture_for_display(fixture, &mut cameras, options, index, max_side_px)?;
        if !deliver(pose) {
            return Ok(());
        }
        index += 1;
        ctx.progress(0.0, format!("pose {index}"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rig::VirtualRig;
    use crate::workflows::job::Job;

    #[test]
    fn streamed_poses_are_consecutive_binned_and_stop_when_asked() {
        let fixture = VirtualRig::new(3).laser_cross().unwrap();
        let options = ChainOptions::default();
        let job = Job::spawn(
            "stream",
            || {},
            move |ctx| {
                let mut got = Vec::new();
                stream_visits(ctx, &fixture, &options, 5, 1024, |p| {
                    got.push(p);
                    got.len() < 2
                })?;
                Ok(got)
            },
        );
        let got = job.wait().unwrap();
        assert_eq!(got.iter().map(|p| p.pose.index).collect::<Vec<_>>(), [5, 6]);
        for p in &got {
            let full = &p.pose.images[0];
            let shown = &p.display[0];
            assert!(shown.width().max(shown.height()) <= 1024);
            assert_eq!(shown.width(), full.width() / p.display_bin);
            assert!(
                p.display_bin >= 2,
                "the rig's cameras are larger than 1024 px"
            );
        }
        let small = Arc::new(
            GrayImage::from_vec(4, 2, crate::pipeline::image::BitDepth::Eight, vec![8; 8]).unwrap(),
        );
        let (same, bin) = binned_for_display(small.clone(), 4);
        assert_eq!((bin, same.width()), (1, 4));
        let (half, bin) = binned_for_display(small, 2);
        assert_eq!((bin, half.width(), half.height()), (2, 2, 1));
    }
}
