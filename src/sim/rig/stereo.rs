//! The virtual IR stereo system of seed 001 §3.1 as the rig factory hands
//! it out to the stereo sessions (`workflows::stereo_capture`,
//! `workflows::seed_experiments`): the two cameras as
//! [`CameraSource`]s, the laser tracker, the calibration grid and the
//! renderings the experiments need, all as plain data.
//!
//! The system's geometry is the default of `stereo_rig` (two 2048x1536
//! cameras 800 mm apart, toed in on the volume centre 2 m away). Seeds
//! (from the rig seed s, the streams the Stereo panel has always used):
//! the observation-level grid's pixel noise s, its tracker readings
//! s ⊕ 0x7ac, camera k's frames s·31 + k.

use nalgebra::{Point2, Point3};

use super::{RigError, VirtualRig};
use crate::devices::CameraSource;
use crate::pipeline::geometry::camera::PosedCamera;
use crate::sim::stereo_camera::VirtualStereoCamera;
use crate::sim::stereo_images::{self, ir_render_params, PATCH_MARGIN_PX};
use crate::sim::stereo_rig::{self, StereoRigConfig, VirtualStereoRig};

pub use crate::sim::stereo_images::{
    CalibrationImages, CameraPatches, Hidden, ImagedTarget, StereoImageError, TargetPatch,
};
pub use crate::sim::stereo_rig::{CircularTarget, LaserTracker};

/// Edge of the seed's 5x5x5 calibration cube (mm).
pub const CALIBRATION_CUBE_EDGE_MM: f64 = 400.0;

/// Offset of the grid tracker's seed from the rig seed (xor).
const GRID_TRACKER_SEED: u64 = 0x7ac;

/// The seed's grid seen at the observation level: what a calibration of
/// each camera from a 3D point set is given.
#[derive(Debug, Clone, PartialEq)]
pub struct GridObservation {
    /// The laser tracker's readings of the grid points (rig frame, mm):
    /// the calibration's object points.
    pub object_mm: Vec<Point3<f64>>,
    /// Each camera's pixel of every grid point (`image_px[camera][point]`,
    /// raw px, localisation noise included).
    pub image_px: Vec<Vec<Point2<f64>>>,
}

/// The virtual IR stereo system of a rig.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoSystem {
    /// The rig seed.
    pub seed: u64,
    /// The true cameras (rig frame): what a perfect calibration would
    /// find. A session uses them only for the truth columns of its report.
    pub truth: Vec<PosedCamera>,
    /// Centre of the measurement volume (rig frame, mm).
    pub volume_centre_mm: Point3<f64>,
}

impl VirtualRig {
    /// The rig's IR stereo system.
    pub fn stereo_system(&self) -> StereoSystem {
        let config = StereoRigConfig::default();
        StereoSystem {
            seed: self.seed,
            truth: stereo_rig::true_cameras(&config),
            volume_centre_mm: Point3::new(0.0, 0.0, config.distance_mm),
        }
    }
}

impl StereoSystem {
    /// The seed's 5x5x5 grid over a cube of `edge_mm` on the volume centre
    /// (true positions, mm).
    pub fn calibration_grid_mm(&self, edge_mm: f64) -> Vec<Point3<f64>> {
        stereo_rig::calibration_grid(&self.volume_centre_mm, edge_mm)
    }

    /// The seed's laser tracker (AT960: σ 15 µm, 0.003°) with `seed`.
    pub fn laser_tracker(&self, seed: u64) -> LaserTracker {
        LaserTracker::at960(seed)
    }

    /// The 400 mm grid measured by the tracker and seen by both cameras
    /// at the observation level: each image point the projection of the
    /// grid point plus Gaussian noise of `sigma_px` per axis.
    pub fn observe_grid(&self, sigma_px: f64) -> Result<GridObservation, RigError> {
        let mut sim = VirtualStereoRig::new(StereoRigConfig {
            sigma_px,
            seed: self.seed,
            ..StereoRigConfig::default()
        })
        .map_err(|e| RigError::Meter(e.to_string()))?;
        let mut tracker = self.laser_tracker(self.seed ^ GRID_TRACKER_SEED);
        let grid = self.calibration_grid_mm(CALIBRATION_CUBE_EDGE_MM);
        let observed = sim
            .observe_points(&grid)
            .map_err(|e| RigError::Meter(format!("grid observation: {e}")))?;
        let object_mm = grid.iter().map(|p| tracker.measure_point(p)).collect();
        let image_px = (0..sim.cameras.len())
            .map(|k| observed.iter().map(|uv| uv[k]).collect())
            .collect();
        Ok(GridObservation {
            object_mm,
            image_px,
        })
    }

    /// The workbench's demo fixture: twelve 12 mm targets around the
    /// volume centre (their design layout, which is also the truth).
    pub fn demo_target_set(&self) -> Vec<CircularTarget> {
        stereo_images::demo_target_set(&self.volume_centre_mm)
    }

    /// Both cameras looking at `targets`, as frame sources (camera k's
    /// frame 0 seeded with rig seed · 31 + k).
    pub fn cameras(&self, targets: &[CircularTarget]) -> Vec<Box<dyn CameraSource>> {
        self.truth
            .iter()
            .enumerate()
            .map(|(k, camera)| {
                Box::new(VirtualStereoCamera::new(
                    format!("virtual stereo camera {k}"),
                    *camera,
                    targets.to_vec(),
                    self.seed.wrapping_mul(31).wrapping_add(k as u64),
                )) as Box<dyn CameraSource>
            })
            .collect()
    }
}

/// `camera`'s image patches of `targets` (IR sensor, the default margin
/// around each ellipse), noise seeded by `seed`.
pub fn render_target_patches(
    camera: &PosedCamera,
    targets: &[CircularTarget],
    seed: u64,
) -> Result<CameraPatches, StereoImageError> {
    stereo_images::render_target_patches(
        camera,
        targets,
        &ir_render_params(),
        seed,
        PATCH_MARGIN_PX,
    )
}

/// `camera`'s rendered calibration data (§3.2): the seed's nine-target end
/// effector (manufacturing errors seeded by `effector_seed`) with its SMR
/// at each of `smr_mm` (truth), `measured_mm` the tracker's readings;
/// sensor noise seeded by `seed`.
pub fn render_calibration_grid(
    camera: &PosedCamera,
    smr_mm: &[Point3<f64>],
    measured_mm: &[Point3<f64>],
    effector_seed: u64,
    seed: u64,
) -> Result<CalibrationImages, StereoImageError> {
    let effector = stereo_rig::calibration_end_effector(effector_seed);
    stereo_images::render_calibration_grid(
        camera,
        smr_mm,
        measured_mm,
        &effector,
        &ir_render_params(),
        seed,
    )
}
