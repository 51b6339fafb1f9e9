//! The virtual IR stereo system of seed 001 §3.1 and a laser-tracker
//! reference, at the observation level.
//!
//! # Model
//!
//! Two cameras, 2048x1536 px, f ≈ 2800 px (a 12 mm lens on 4.3 µm pixels,
//! as the seed's 3.2 MP cameras), each with its own OpenCV distortion,
//! `baseline_mm` apart on the rig's x axis and toed in towards the centre
//! of the measurement volume at (0, 0, `distance_mm`) in the rig frame (the
//! rig frame: origin midway between the cameras, z towards the volume, y
//! down). Targets are retro-reflective circles (radius, centre, normal).
//!
//! What a camera reports for a target is its image centre plus Gaussian
//! pixel noise of `sigma_px` per axis. [`CentreModel::EllipseCentre`]
//! reports the centre of the exact perspective image of the circle (with
//! the perspective bias of `pipeline::geometry::ellipse_bias`), which is
//! what an ideal ellipse fit finds; [`CentreModel::CircleCentre`] reports
//! the projection of the circle's centre. `sigma_px` stands for a target
//! localisation method's precision until the image renderer (the target
//! localisation helper's work) is wired in: a `render(...)` producing the
//! camera images from the same [`CircularTarget`]s and [`PosedCamera`]s
//! slots in next to [`VirtualStereoRig::observe`], and the pipeline's
//! detectors then replace the noise model.
//!
//! The laser tracker (Leica AT960 class, seed §3.1: "±30 µm") is modelled
//! as isotropic Gaussian noise with σ = 15 µm per axis (±30 µm read as a
//! k = 2 expanded uncertainty, the usual meaning in a data sheet) and, for
//! the 6D probe, σ = 0.003° per rotation axis.
//!
//! Everything is seeded (ChaCha8) and deterministic.

use nalgebra::{Isometry3, Point2, Point3, Translation3, Unit, UnitQuaternion, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use thiserror::Error;

use crate::pipeline::geometry::camera::{CameraModel, Distortion, Intrinsics, PosedCamera};
use crate::pipeline::geometry::ellipse_bias::{ellipse_centre_pixel, CircleInCamera};

/// Errors of the simulator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A target is outside a camera's image, behind it, or seen edge-on.
    #[error("target {target} is not visible in camera {camera}")]
    NotVisible {
        /// The target's index.
        target: usize,
        /// The camera's index.
        camera: usize,
    },
    /// A noise level is negative or not finite.
    #[error("noise level {0} is not a non-negative number")]
    BadNoise(f64),
}

/// Which image point the cameras report for a circular target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CentreModel {
    /// The projection of the circle's centre (no perspective bias).
    CircleCentre,
    /// The centre of the circle's exact perspective image (biased).
    EllipseCentre,
}

/// A retro-reflective circular target in the rig frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircularTarget {
    /// Centre (mm, rig frame).
    pub centre_mm: Point3<f64>,
    /// Unit normal (rig frame), pointing out of the reflective face.
    pub normal: Unit<Vector3<f64>>,
    /// Radius (mm); the seed's stickers are 12 mm in diameter.
    pub radius_mm: f64,
}

/// Settings of the virtual stereo system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoRigConfig {
    /// Distance between the camera centres (mm).
    pub baseline_mm: f64,
    /// Distance from the rig origin to the volume centre (mm).
    pub distance_mm: f64,
    /// Target localisation noise per image axis (px).
    pub sigma_px: f64,
    /// RNG seed.
    pub seed: u64,
}

impl Default for StereoRigConfig {
    fn default() -> Self {
        Self {
            baseline_mm: 800.0,
            distance_mm: 2000.0,
            sigma_px: 0.02,
            seed: 1,
        }
    }
}

/// The two true cameras of the rig (2048x1536, f ≈ 2800 px, distortion).
pub fn true_cameras(config: &StereoRigConfig) -> Vec<PosedCamera> {
    let models = [
        CameraModel {
            width: 2048,
            height: 1536,
            intrinsics: Intrinsics {
                fx: 2801.3,
                fy: 2800.6,
                cx: 1027.4,
                cy: 764.9,
            },
            distortion: Distortion {
                k1: -0.082,
                k2: 0.115,
                p1: 2.1e-4,
                p2: -1.4e-4,
                k3: -0.03,
            },
        },
        CameraModel {
            width: 2048,
            height: 1536,
            intrinsics: Intrinsics {
                fx: 2797.8,
                fy: 2798.9,
                cx: 1020.1,
                cy: 771.6,
            },
            distortion: Distortion {
                k1: -0.076,
                k2: 0.098,
                p1: -1.7e-4,
                p2: 2.6e-4,
                k3: -0.021,
            },
        },
    ];
    let half = 0.5 * config.baseline_mm;
    let toe = (half / config.distance_mm).atan();
    models
        .iter()
        .zip([(-half, toe), (half, -toe)])
        .map(|(&model, (x, yaw))| PosedCamera {
            model,
            rig_from_camera: Isometry3::from_parts(
                Translation3::new(x, 0.0, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw),
            ),
        })
        .collect()
}

/// The virtual stereo system: true cameras and the noise of the target
/// localisation.
#[derive(Debug, Clone)]
pub struct VirtualStereoRig {
    /// The true cameras (what a perfect calibration would find).
    pub cameras: Vec<PosedCamera>,
    /// Settings.
    pub config: StereoRigConfig,
    rng: ChaCha8Rng,
}

impl VirtualStereoRig {
    /// A rig with the default cameras of [`true_cameras`].
    pub fn new(config: StereoRigConfig) -> Result<Self, SimError> {
        if !(config.sigma_px.is_finite() && config.sigma_px >= 0.0) {
            return Err(SimError::BadNoise(config.sigma_px));
        }
        Ok(Self {
            cameras: true_cameras(&config),
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
        })
    }

    /// The centre of the measurement volume in the rig frame.
    pub fn volume_centre(&self) -> Point3<f64> {
        Point3::new(0.0, 0.0, self.config.distance_mm)
    }

    /// The noise-free image point of a target in camera `k`.
    pub fn image_point(
        &self,
        k: usize,
        target: &CircularTarget,
        model: CentreModel,
    ) -> Option<Point2<f64>> {
        let cam = self.cameras.get(k)?;
        let camera_from_rig = cam.rig_from_camera.inverse();
        let centre = camera_from_rig * target.centre_mm;
        let pixel = match model {
            CentreModel::CircleCentre => cam.model.project(&centre).ok()?,
            CentreModel::EllipseCentre => {
                let circle = CircleInCamera {
                    centre_mm: centre,
                    normal: Unit::new_normalize(camera_from_rig * target.normal.into_inner()),
                    radius_mm: target.radius_mm,
                };
                ellipse_centre_pixel(&cam.model, &circle).ok()?
            }
        };
        let inside = pixel.x >= -0.5
            && pixel.y >= -0.5
            && pixel.x <= f64::from(cam.model.width) - 0.5
            && pixel.y <= f64::from(cam.model.height) - 0.5;
        // A target facing away from the camera is not seen (retro-reflection).
        let facing = (camera_from_rig * target.normal.into_inner()).dot(&centre.coords) < 0.0;
        (inside && facing).then_some(pixel)
    }

    /// Observes targets: one noisy pixel per camera per target.
    pub fn observe(
        &mut self,
        targets: &[CircularTarget],
        model: CentreModel,
    ) -> Result<Vec<Vec<Point2<f64>>>, SimError> {
        let noise = Normal::new(0.0, self.config.sigma_px)
            .map_err(|_| SimError::BadNoise(self.config.sigma_px))?;
        let mut out = Vec::with_capacity(targets.len());
        for (t, target) in targets.iter().enumerate() {
            let mut pixels = Vec::with_capacity(self.cameras.len());
            for camera in 0..self.cameras.len() {
                let p = self
                    .image_point(camera, target, model)
                    .ok_or(SimError::NotVisible { target: t, camera })?;
                pixels.push(
                    p + Vector2::new(noise.sample(&mut self.rng), noise.sample(&mut self.rng)),
                );
            }
            out.push(pixels);
        }
        Ok(out)
    }

    /// Observes bare points (targets facing the rig, no perspective bias).
    pub fn observe_points(
        &mut self,
        points: &[Point3<f64>],
    ) -> Result<Vec<Vec<Point2<f64>>>, SimError> {
        let targets: Vec<CircularTarget> = points
            .iter()
            .map(|&centre_mm| CircularTarget {
                centre_mm,
                normal: -Vector3::z_axis(),
                radius_mm: 6.0,
            })
            .collect();
        self.observe(&targets, CentreModel::CircleCentre)
    }
}

/// A laser tracker with a 6D probe: the reference instrument.
#[derive(Debug, Clone)]
pub struct LaserTracker {
    /// Position noise per axis (mm).
    pub sigma_mm: f64,
    /// Orientation noise per axis (deg).
    pub sigma_deg: f64,
    rng: ChaCha8Rng,
}

impl LaserTracker {
    /// The seed's AT960 (σ = 0.015 mm per axis, 0.003° per axis).
    pub fn at960(seed: u64) -> Self {
        Self::new(0.015, 0.003, seed)
    }

    /// A tracker with the given noise (negative or NaN noise counts as 0).
    pub fn new(sigma_mm: f64, sigma_deg: f64, seed: u64) -> Self {
        let clean = |v: f64| if v.is_finite() && v > 0.0 { v } else { 0.0 };
        Self {
            sigma_mm: clean(sigma_mm),
            sigma_deg: clean(sigma_deg),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    fn gaussian3(&mut self, sigma: f64) -> Vector3<f64> {
        match Normal::new(0.0, sigma) {
            Ok(n) => Vector3::new(
                n.sample(&mut self.rng),
                n.sample(&mut self.rng),
                n.sample(&mut self.rng),
            ),
            Err(_) => Vector3::zeros(),
        }
    }

    /// A measured position (SMR) of a true point.
    pub fn measure_point(&mut self, truth: &Point3<f64>) -> Point3<f64> {
        truth + self.gaussian3(self.sigma_mm)
    }

    /// A measured 6D pose (T-Mac probe) of a true pose.
    pub fn measure_pose(&mut self, truth: &Isometry3<f64>) -> Isometry3<f64> {
        let dt = self.gaussian3(self.sigma_mm);
        let dr = self.gaussian3(self.sigma_deg.to_radians());
        Isometry3::from_parts(
            Translation3::from(truth.translation.vector + dt),
            UnitQuaternion::from_scaled_axis(dr) * truth.rotation,
        )
    }
}

/// The seed's calibration grid (§3.2): 5x5x5 points, equally spaced over a
/// cube of `size_mm` centred on `centre`.
pub fn calibration_grid(centre: &Point3<f64>, size_mm: f64) -> Vec<Point3<f64>> {
    let step = size_mm / 4.0;
    (0..125)
        .map(|i| {
            let (a, b, c) = ((i % 5) as f64, ((i / 5) % 5) as f64, (i / 25) as f64);
            centre + Vector3::new(a * step, b * step, c * step) - Vector3::repeat(size_mm / 2.0)
        })
        .collect()
}

/// The seed's calibration end effector (§3.2): nine passive 12 mm targets
/// around a laser-tracker SMR on a plate that faces the rig, "made by
/// manually positioning the passive targets", so their barycentre misses
/// the SMR and each target misses its design position.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationEndEffector {
    /// Design positions relative to the targets' barycentre (mm, rig
    /// frame): a 3x3 grid at 30 mm pitch in the plate. This is what a
    /// calibration knows.
    pub nominal_mm: Vec<Vector3<f64>>,
    /// As-built positions relative to the SMR (mm, rig frame).
    pub actual_mm: Vec<Vector3<f64>>,
    /// The plate's normal (rig frame), towards the rig.
    pub normal: Unit<Vector3<f64>>,
    /// Target radius (mm).
    pub radius_mm: f64,
}

impl CalibrationEndEffector {
    /// The as-built targets with the SMR at `smr_mm` (the end effector is
    /// only translated between grid points, as in the seed).
    pub fn targets_at(&self, smr_mm: &Point3<f64>) -> Vec<CircularTarget> {
        self.actual_mm
            .iter()
            .map(|o| CircularTarget {
                centre_mm: smr_mm + o,
                normal: self.normal,
                radius_mm: self.radius_mm,
            })
            .collect()
    }

    /// The as-built barycentre − SMR (mm): the constant offset that only
    /// translates a calibration's frame.
    pub fn barycentre_offset_mm(&self) -> Vector3<f64> {
        self.actual_mm.iter().sum::<Vector3<f64>>() / self.actual_mm.len() as f64
    }
}

/// The end effector of the virtual rig: the plate faces −z (the rig), the
/// barycentre is (2.5, −1.8, 1.2) mm from the SMR, and each target is
/// placed with σ = 0.3 mm per in-plane axis (seeded).
pub fn calibration_end_effector(seed: u64) -> CalibrationEndEffector {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let placement = Normal::new(0.0, 0.3).expect("a positive constant sigma");
    let nominal_mm: Vec<Vector3<f64>> = (0..9)
        .map(|k| {
            Vector3::new(
                30.0 * f64::from(k % 3) - 30.0,
                30.0 * f64::from(k / 3) - 30.0,
                0.0,
            )
        })
        .collect();
    let miss = Vector3::new(2.5, -1.8, 1.2);
    let actual_mm = nominal_mm
        .iter()
        .map(|n| {
            n + miss + Vector3::new(placement.sample(&mut rng), placement.sample(&mut rng), 0.0)
        })
        .collect();
    CalibrationEndEffector {
        nominal_mm,
        actual_mm,
        normal: -Vector3::z_axis(),
        radius_mm: 6.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::triangulation::triangulate_point;

    #[test]
    fn the_volume_is_seen_by_both_cameras_and_triangulates_exactly() {
        let mut rig = VirtualStereoRig::new(StereoRigConfig {
            sigma_px: 0.0,
            ..StereoRigConfig::default()
        })
        .unwrap();
        let grid = calibration_grid(&rig.volume_centre(), 400.0);
        let obs = rig.observe_points(&grid).unwrap();
        let mut worst: f64 = 0.0;
        for (p, uv) in grid.iter().zip(&obs) {
            let t = triangulate_point(&rig.cameras, uv).unwrap();
            worst = worst.max((t.point_mm - p).norm());
        }
        assert!(worst < 1e-9, "worst {worst} mm");
        // The grid spans ~560 px of the sensor, centred.
        let xs: Vec<f64> = obs.iter().map(|uv| uv[0].x).collect();
        let span = xs.iter().cloned().fold(f64::MIN, f64::max)
            - xs.iter().cloned().fold(f64::MAX, f64::min);
        assert!(span > 450.0 && span < 800.0, "span {span} px");
    }

    #[test]
    fn noise_has_the_configured_spread_and_is_seeded() {
        let config = StereoRigConfig {
            sigma_px: 0.05,
            seed: 9,
            ..StereoRigConfig::default()
        };
        let mut a = VirtualStereoRig::new(config).unwrap();
        let mut b = VirtualStereoRig::new(config).unwrap();
        let p = vec![a.volume_centre(); 4000];
        let oa = a.observe_points(&p).unwrap();
        assert_eq!(oa, b.observe_points(&p).unwrap());
        let clean = a
            .image_point(
                0,
                &CircularTarget {
                    centre_mm: p[0],
                    normal: -Vector3::z_axis(),
                    radius_mm: 6.0,
                },
                CentreModel::CircleCentre,
            )
            .unwrap();
        let var = oa.iter().map(|uv| (uv[0].x - clean.x).powi(2)).sum::<f64>() / 4000.0;
        // Sample σ of 4000 draws: within 3 · σ/√8000 ≈ 3.4 % of 0.05.
        assert!((var.sqrt() / 0.05 - 1.0).abs() < 0.034, "σ {}", var.sqrt());
        let mut tracker = LaserTracker::at960(3);
        let d: f64 = (0..4000)
            .map(|_| (tracker.measure_point(&p[0]) - p[0]).norm_squared())
            .sum::<f64>()
            / 4000.0;
        assert!((d.sqrt() / (0.015 * 3f64.sqrt()) - 1.0).abs() < 0.05);
    }

    #[test]
    fn the_end_effector_is_built_by_hand() {
        let e = calibration_end_effector(4);
        assert_eq!(e.nominal_mm.len(), 9);
        let nominal_mean = e.nominal_mm.iter().sum::<Vector3<f64>>() / 9.0;
        assert!(nominal_mean.norm() < 1e-12);
        // The barycentre misses the SMR by the built-in (2.5, −1.8, 1.2) mm
        // plus the mean placement error (σ 0.3/3 = 0.1 mm per axis).
        let miss = e.barycentre_offset_mm() - Vector3::new(2.5, -1.8, 1.2);
        assert!(miss.norm() < 0.5 && miss.z.abs() < 1e-12, "{miss}");
        let smr = Point3::new(10.0, 20.0, 2000.0);
        for (t, (a, n)) in e
            .targets_at(&smr)
            .iter()
            .zip(e.actual_mm.iter().zip(&e.nominal_mm))
        {
            assert_eq!(t.centre_mm, smr + a);
            let placement = a - n - Vector3::new(2.5, -1.8, 1.2);
            assert!(placement.norm() < 1.5, "{placement}");
        }
        assert_eq!(calibration_end_effector(4), e);
        assert_ne!(calibration_end_effector(5), e);
    }

    #[test]
    fn invisible_targets_and_bad_noise_are_refused() {
        let mut rig = VirtualStereoRig::new(StereoRigConfig::default()).unwrap();
        let away = CircularTarget {
            centre_mm: rig.volume_centre(),
            normal: Vector3::z_axis(),
            radius_mm: 6.0,
        };
        assert_eq!(
            rig.observe(&[away], CentreModel::EllipseCentre),
            Err(SimError::NotVisible {
                target: 0,
                camera: 0
            })
        );
        let outside = Point3::new(3000.0, 0.0, 2000.0);
        assert!(matches!(
            rig.observe_points(&[outside]),
            Err(SimError::NotVisible { .. })
        ));
        assert!(matches!(
            VirtualStereoRig::new(StereoRigConfig {
                sigma_px: -1.0,
                ..StereoRigConfig::default()
            }),
            Err(SimError::BadNoise(_))
        ));
    }
}
