//! The three camera images of the virtual laser-cross rig, and a seeded
//! fixture trajectory for live demonstrations.
//!
//! # Images
//!
//! For a fixture pose, the screen crosses of the actual rig
//! ([`VirtualLaserCrossRig::screen_crosses`]) are mapped through each
//! camera's homography to the *ideal* image, where the screen lines are
//! straight, and rendered on the camera's sensor size with the
//! [`CrossLook`] (Gaussian stripe profile, saturation, speckle, noise).
//! A camera with lens distortion draws each stripe along the exact image of
//! its straight ideal line through the distortion, a curve
//! ([`render_cross_through_lens`]); one without draws straight stripes
//! ([`render_cross`]). So the images show what a lens does to a straight
//! laser line, and a measurement that fits straight lines in the distorted
//! image is off by what a real lens would make it (0.4 px and 280″ on an
//! oblique camera with k1 ≈ −0.007). The bowed screen's own bending of the
//! lines (below 0.1 px over a stripe for
//! [`super::lasercross_rig::RigErrors::typical`]) is not drawn: its lines
//! are the tangents at the hit point.
//!
//! [`RigImages::truth`] holds the crosses as the cameras see them (the
//! distorted centre and the curves' tangents there) and
//! [`RigImages::ideal_truth`] the exact crosses in the ideal images.
//!
//! # Trajectory
//!
//! [`PoseScatter`] is the fixture returning to a taught pose again and
//! again, as in a repeatability test: a seeded Gaussian scatter of a few
//! µm and arc-seconds plus a slow sinusoidal drift (warm-up), the same
//! poses for the same seed and index.

use nalgebra::{Isometry3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use thiserror::Error;

use super::lasercross_rig::VirtualLaserCrossRig;
use super::lens_stripe_render::render_cross_through_lens;
use super::lens_stripe_render::RenderLens;
use super::stripe_render::{render_cross, CrossScene, SensorLook, StripeRenderError};
use crate::pipeline::geometry::pose::pose_from_xyz_abc;
use crate::pipeline::image::{BitDepth, GrayImage};
use crate::pipeline::lasercross::image_from_screen::ImageCross;
use crate::pipeline::lasercross::{LaserCrossError, ScreenId};

/// Errors of the image rendering.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RigImageError {
    /// The pose gives no cross on a screen (off the screen, grazing, ...).
    #[error(transparent)]
    Geometry(#[from] LaserCrossError),
    /// The renderer refused the scene of a screen.
    #[error("screen {screen}: {source}")]
    Render {
        /// The screen.
        screen: ScreenId,
        /// The renderer's reason.
        source: StripeRenderError,
    },
}

/// How the crosses look in the images (the same on all three cameras).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossLook {
    /// Cross-section sigma of both stripes (px).
    pub sigma_px: f64,
    /// Peak of both stripes before clipping (gray levels).
    pub peak_gray: f64,
    /// Sample depth.
    pub depth: BitDepth,
    /// Background level (gray levels).
    pub background_gray: f64,
    /// Relative rms of the speckle gain.
    pub speckle_contrast: f64,
    /// Speckle grain spacing (px).
    pub speckle_grain_px: f64,
    /// Additive sensor noise, 1 sigma (gray levels).
    pub noise_gray: f64,
}

impl Default for CrossLook {
    /// An 8-bit camera with a saturated stripe: σ = 3 px, peak 400 (clipped
    /// at 255), background 20, 5 % speckle of 4 px grain, noise σ = 2.
    fn default() -> Self {
        Self {
            sigma_px: 3.0,
            peak_gray: 400.0,
            depth: BitDepth::Eight,
            background_gray: 20.0,
            speckle_contrast: 0.05,
            speckle_grain_px: 4.0,
            noise_gray: 2.0,
        }
    }
}

/// The three rendered images of one pose with their exact crosses.
#[derive(Debug, Clone)]
pub struct RigImages {
    /// The images of screens k, p, q.
    pub images: [GrayImage; 3],
    /// The exact crosses as the cameras see them (k, p, q): the distorted
    /// centre and the stripes' tangents there.
    pub truth: [ImageCross; 3],
    /// The exact crosses in the ideal (distortion-free) images (k, p, q):
    /// what a measurement that undistorts before fitting should find.
    pub ideal_truth: [ImageCross; 3],
}

/// The crosses of a pose in each camera's ideal image (homography only).
pub fn ideal_crosses_exact(
    rig: &VirtualLaserCrossRig,
    meas_from_fixture: &Isometry3<f64>,
) -> Result<[ImageCross; 3], LaserCrossError> {
    let screen = rig.screen_crosses(meas_from_fixture)?;
    let mut out = [ImageCross {
        center_px: [0.0; 2],
        h_angle_deg: 0.0,
        v_angle_deg: 0.0,
    }; 3];
    for id in ScreenId::ALL {
        let camera = &rig.truth.screens[id.index()].image_from_screen;
        out[id.index()] = camera.ideal_cross_from_screen(id, &screen[id.index()])?;
    }
    Ok(out)
}

/// Renders one camera's scene: through its lens when it has distortion
/// (the scene then holds the ideal cross), straight otherwise.
pub fn render_scene(
    rig: &VirtualLaserCrossRig,
    screen: ScreenId,
    scene: &CrossScene,
) -> Result<GrayImage, StripeRenderError> {
    let lens = RenderLens::of(&rig.truth.screens[screen.index()].image_from_screen);
    if lens.is_identity() {
        render_cross(scene)
    } else {
        render_cross_through_lens(scene, &lens)
    }
}

/// The scene of one camera (`cross` in the camera's ideal image when it
/// has distortion, see [`render_scene`]).
pub fn cross_scene(
    rig: &VirtualLaserCrossRig,
    screen: ScreenId,
    cross: &ImageCross,
    look: &CrossLook,
    seed: u64,
) -> CrossScene {
    let camera = &rig.truth.screens[screen.index()].image_from_screen;
    CrossScene {
        center_x_px: cross.center_px[0],
        center_y_px: cross.center_px[1],
        h_angle_deg: cross.h_angle_deg,
        v_angle_deg: cross.v_angle_deg,
        h_sigma_px: look.sigma_px,
        v_sigma_px: look.sigma_px,
        h_peak_gray: look.peak_gray,
        v_peak_gray: look.peak_gray,
        sensor: SensorLook {
            width: camera.width_px,
            height: camera.height_px,
            depth: look.depth,
            background_gray: look.background_gray,
            gradient_x_gray_per_px: 0.0,
            gradient_y_gray_per_px: 0.0,
            speckle_contrast: look.speckle_contrast,
            speckle_grain_px: look.speckle_grain_px,
            noise_gray: look.noise_gray,
            // Distinct noise per camera and per frame seed.
            seed: seed.wrapping_mul(3).wrapping_add(screen.index() as u64),
        },
    }
}

/// Renders the three camera images for a fixture pose; `seed` selects the
/// noise and speckle (use a new one per frame).
pub fn render_rig_images(
    rig: &VirtualLaserCrossRig,
    meas_from_fixture: &Isometry3<f64>,
    look: &CrossLook,
    seed: u64,
) -> Result<RigImages, RigImageError> {
    let truth = rig.image_crosses_exact(meas_from_fixture)?;
    let ideal_truth = ideal_crosses_exact(rig, meas_from_fixture)?;
    let scenes = ScreenId::ALL.map(|id| {
        (
            id,
            cross_scene(rig, id, &ideal_truth[id.index()], look, seed),
        )
    });
    // The three cameras render on their own threads: each scene carries its
    // own seed, so the images are the same as rendered one after another,
    // and a frame of the default 2448x2048 rig takes a third of the time on
    // three cores.
    let rendered = std::thread::scope(|scope| {
        let handles =
            scenes.map(|(id, scene)| (id, scope.spawn(move || render_scene(rig, id, &scene))));
        handles.map(|(id, handle)| {
            // A panic in a renderer is re-raised here, as it would have been
            // without the threads.
            handle
                .join()
                .unwrap_or_else(|payload| std::panic::resume_unwind(payload))
                .map_err(|source| RigImageError::Render { screen: id, source })
        })
    });
    let [k, p, q] = rendered;
    Ok(RigImages {
        images: [k?, p?, q?],
        truth,
        ideal_truth,
    })
}

/// A repeatability-like scatter about a taught pose (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseScatter {
    /// The taught pose: translation from nominal (mm).
    pub center_mm: [f64; 3],
    /// The taught pose: Euler angles (α, θ, γ) from nominal (deg).
    pub center_deg: [f64; 3],
    /// Scatter of each translation component, 1 sigma (mm).
    pub sigma_mm: f64,
    /// Scatter of each angle, 1 sigma (deg).
    pub sigma_deg: f64,
    /// Drift amplitude per translation component (mm).
    pub drift_mm: [f64; 3],
    /// Drift amplitude per angle (deg).
    pub drift_deg: [f64; 3],
    /// Samples per drift period.
    pub drift_period: f64,
    /// Seed of the scatter.
    pub seed: u64,
}

impl PoseScatter {
    /// 2 µm and 1″ scatter about (5, −3, 2) mm, (0.2, −0.1, 0.3)°, with a
    /// drift of up to 4 µm and 3″ over 60 samples.
    pub fn typical(seed: u64) -> Self {
        Self {
            center_mm: [5.0, -3.0, 2.0],
            center_deg: [0.2, -0.1, 0.3],
            sigma_mm: 2e-3,
            sigma_deg: 1.0 / 3600.0,
            drift_mm: [4e-3, -2e-3, 3e-3],
            drift_deg: [2.0 / 3600.0, -3.0 / 3600.0, 1.0 / 3600.0],
            drift_period: 60.0,
            seed,
        }
    }

    /// The taught pose itself.
    pub fn taught(&self) -> Isometry3<f64> {
        pose_from_xyz_abc(
            Vector3::from(self.center_mm),
            Vector3::from(self.center_deg),
        )
    }

    /// The `index`-th visit (deterministic for the seed and index).
    pub fn pose(&self, index: u64) -> Isometry3<f64> {
        let mut rng =
            ChaCha8Rng::seed_from_u64(self.seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let unit = Normal::new(0.0, 1.0).ok();
        let mut draw = || unit.map_or(0.0, |n| n.sample(&mut rng));
        let phase = if self.drift_period > 0.0 {
            (std::f64::consts::TAU * index as f64 / self.drift_period).sin()
        } else {
            0.0
        };
        let t = Vector3::from_fn(|i, _| {
            self.center_mm[i] + self.drift_mm[i] * phase + self.sigma_mm * draw()
        });
        let r = Vector3::from_fn(|i, _| {
            self.center_deg[i] + self.drift_deg[i] * phase + self.sigma_deg * draw()
        });
        pose_from_xyz_abc(t, r)
    }
}

/// The true deviation of `current` from `reference` in the measurement's
/// convention (ΔR = R₁R₀ᵀ as Euler angles (α, θ, γ) in deg, Δt = t₁ − t₀
/// in mm): what a perfect rig would report.
pub fn true_deviation(
    reference: &Isometry3<f64>,
    current: &Isometry3<f64>,
) -> ([f64; 3], [f64; 3]) {
    let dt = current.translation.vector - reference.translation.vector;
    let dr = current.rotation * reference.rotation.inverse();
    let (a, b, c) = dr.euler_angles();
    (
        [dt.x, dt.y, dt.z],
        [a.to_degrees(), b.to_degrees(), c.to_degrees()],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scatter_is_deterministic_and_small() {
        let s = PoseScatter::typical(3);
        assert_eq!(s.pose(7), s.pose(7));
        assert_ne!(s.pose(7), s.pose(8));
        let d = s.pose(7).translation.vector - s.taught().translation.vector;
        assert!(d.norm() < 0.03, "{d}");
    }

    #[test]
    fn threaded_rendering_gives_the_sequential_images() {
        let mut config = crate::pipeline::lasercross::rig::LaserCrossRig::default_rig();
        for screen in &mut config.screens {
            // A small camera keeps the test fast; the threading is the same.
            screen.image_from_screen =
                crate::pipeline::lasercross::image_from_screen::ImageFromScreen::square_on(
                    320, 256, 2.0,
                );
        }
        let rig = VirtualLaserCrossRig::new(
            config,
            &super::super::lasercross_rig::RigErrors::none(),
            crate::pipeline::lasercross::inverse::CrossNoise::default(),
            5,
        )
        .unwrap();
        let pose = PoseScatter::typical(3).pose(2);
        let look = CrossLook::default();
        let frame = render_rig_images(&rig, &pose, &look, 9).unwrap();
        for id in ScreenId::ALL {
            let scene = cross_scene(&rig, id, &frame.ideal_truth[id.index()], &look, 9);
            let alone = render_scene(&rig, id, &scene).unwrap();
            assert_eq!(frame.images[id.index()], alone, "screen {id:?}");
        }
    }
}
