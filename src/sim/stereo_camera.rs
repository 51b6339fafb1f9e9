//! A virtual IR stereo camera as a [`CameraSource`]: each grab renders the
//! camera's frame of a fixed target set (`stereo_images::render_camera_image`:
//! the exact perspective image of every circle, blurred, noisy), as the
//! seed's flash-synchronised cameras see a static fixture.
//!
//! Frame n's sensor noise is seeded by `seed + n·φ` (φ the 64-bit golden
//! ratio), so frame 0 is the frame the Stereo panel has always rendered
//! with `seed` and later frames are independent draws. Timestamps advance
//! by the frame period.

use crate::devices::{CameraError, CameraInfo, CameraSource, Frame};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::sim::ellipse_render::RenderParams;
use crate::sim::stereo_images::{ir_render_params, render_camera_image};
use crate::sim::stereo_rig::CircularTarget;

/// Frame period of the virtual cameras (s): 10 Hz.
const FRAME_PERIOD_S: f64 = 0.1;

/// Spreads the frame index over the seed space.
const FRAME_SEED_STEP: u64 = 0x9E37_79B9_7F4A_7C15;

/// One camera of the virtual IR stereo system, looking at a target set.
#[derive(Debug, Clone)]
pub struct VirtualStereoCamera {
    name: String,
    camera: PosedCamera,
    targets: Vec<CircularTarget>,
    params: RenderParams,
    seed: u64,
    frame: u64,
}

impl VirtualStereoCamera {
    /// `camera` (its true model and pose in the rig frame) seeing `targets`;
    /// `seed` seeds the noise of frame 0.
    pub fn new(
        name: impl Into<String>,
        camera: PosedCamera,
        targets: Vec<CircularTarget>,
        seed: u64,
    ) -> Self {
        Self {
            name: name.into(),
            camera,
            targets,
            params: ir_render_params(),
            seed,
            frame: 0,
        }
    }
}

impl CameraSource for VirtualStereoCamera {
    fn info(&self) -> CameraInfo {
        CameraInfo {
            name: self.name.clone(),
            width: self.camera.model.width,
            height: self.camera.model.height,
            bit_depth: self.params.depth,
        }
    }

    fn grab(&mut self) -> Result<Frame, CameraError> {
        let seed = self
            .seed
            .wrapping_add(self.frame.wrapping_mul(FRAME_SEED_STEP));
        let rendered = render_camera_image(&self.camera, &self.targets, &self.params, seed)
            .map_err(|e| CameraError::Acquisition {
                camera: self.name.clone(),
                message: format!("rendering failed: {e}"),
            })?;
        let timestamp_s = self.frame as f64 * FRAME_PERIOD_S;
        self.frame += 1;
        Ok(Frame {
            image: rendered.image,
            timestamp_s,
            exposure_us: None,
            gain_db: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::stereo_images::demo_target_set;
    use crate::sim::stereo_rig::{true_cameras, StereoRigConfig};

    #[test]
    fn frame_zero_is_the_rendering_with_the_seed_and_frames_differ() {
        let camera = true_cameras(&StereoRigConfig::default())[0];
        let targets = demo_target_set(&nalgebra::Point3::new(0.0, 0.0, 2000.0));
        let mut source = VirtualStereoCamera::new("left", camera, targets.clone(), 7);
        let info = source.info();
        assert_eq!((info.width, info.height), (2048, 1536));
        let first = source.grab().unwrap();
        let direct = render_camera_image(&camera, &targets, &ir_render_params(), 7).unwrap();
        assert_eq!(first.image, direct.image);
        assert_eq!(first.timestamp_s, 0.0);
        let second = source.grab().unwrap();
        assert!(second.timestamp_s > first.timestamp_s);
        assert_ne!(second.image, first.image, "fresh sensor noise");
    }
}
