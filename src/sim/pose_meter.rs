//! A virtual 6-DoF pose measuring system, standing in for the laser-cross
//! chain (and for a laser tracker with 6D probe) until that chain lands.
//!
//! # Model
//!
//! The meter observes the true flange pose `base_from_flange` of a virtual
//! robot and reports `meas_from_flange = meas_from_base · base_from_flange`
//! with noise added, where `meas_from_base` is its registration to the robot base
//! (identity by default: the meter reports in the base frame, which is what
//! pose *accuracy* needs) and the noise is an independent draw per
//! measurement:
//!
//! - translation: N(0, σ_p²) on each axis of the measuring frame;
//! - rotation: a rotation vector with N(0, σ_r²) components, applied in the
//!   measuring frame's axes about the flange origin (R → exp([δr]×) R).
//!
//! # Stated noise
//!
//! Seed 000 ("System Calibration") states the compensated laser-cross
//! system at ±1.5 µm in displacement and ±2″ in angle. Read as expanded
//! uncertainties with coverage factor k = 2, that is σ_p = 0.75 µm and
//! σ_r = 1″ = 4.85 µrad: [`VirtualPoseMeter::seed_000`]. Against a robot
//! scatter of σ ≈ 11 µm per axis (RP 0.04 mm) this inflates the measured
//! RP by √(1 + (0.75/11)²) − 1 ≈ 0.2 %, and RPa/b/c (robot σ ≈ 18 µrad) by
//! ≈ 3.5 %: a real measuring system's contribution, stated so that a test
//! can account for it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A virtual pose meter with Gaussian noise (see the module documentation).
#[derive(Debug, Clone)]
pub struct VirtualPoseMeter {
    /// Translation noise σ_p per axis (mm).
    pub sigma_position_mm: f64,
    /// Rotation noise σ_r per axis (rad).
    pub sigma_rotation_rad: f64,
    /// Registration of the meter to the robot base.
    pub meas_from_base: Isometry3<f64>,
    rng: ChaCha8Rng,
}

impl VirtualPoseMeter {
    /// A meter with the given noise, registered to the base (identity).
    /// Negative or non-finite sigmas are taken as zero noise.
    pub fn new(sigma_position_mm: f64, sigma_rotation_rad: f64, seed: u64) -> Self {
        let clean = |v: f64| if v.is_finite() && v > 0.0 { v } else { 0.0 };
        Self {
            sigma_position_mm: clean(sigma_position_mm),
            sigma_rotation_rad: clean(sigma_rotation_rad),
            meas_from_base: Isometry3::identity(),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Seed 000's compensated laser-cross system: σ_p = 0.75 µm, σ_r = 1″.
    pub fn seed_000(seed: u64) -> Self {
        Self::new(0.75e-3, (1.0f64 / 3600.0).to_radians(), seed)
    }

    /// A noiseless meter (for tests of the rest of the chain).
    pub fn perfect() -> Self {
        Self::new(0.0, 0.0, 0)
    }

    /// One measurement of a true flange pose: `meas_from_flange`.
    pub fn measure(&mut self, base_from_flange: &Isometry3<f64>) -> Isometry3<f64> {
        let mut draw =
            || -> Vector3<f64> { Vector3::from_fn(|_, _| StandardNormal.sample(&mut self.rng)) };
        let dt = draw() * self.sigma_position_mm;
        let dr = draw() * self.sigma_rotation_rad;
        // The rotation noise turns the frame about its own origin (a noisy
        // orientation reading must not move the measured position).
        let truth = self.meas_from_base * base_from_flange;
        Isometry3::from_parts(
            Translation3::from(truth.translation.vector + dt),
            UnitQuaternion::from_scaled_axis(dr) * truth.rotation,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_stated_standard_deviations() {
        let mut m = VirtualPoseMeter::seed_000(2);
        let truth = Isometry3::from_parts(
            Translation3::new(900.0, -50.0, 700.0),
            UnitQuaternion::from_euler_angles(3.1, 0.1, -0.4),
        );
        let n = 20_000;
        let (mut ss_p, mut ss_r) = (0.0, 0.0);
        for _ in 0..n {
            let got = m.measure(&truth);
            let dp = got.translation.vector - truth.translation.vector;
            ss_p += dp.norm_squared();
            ss_r += (got.rotation * truth.rotation.inverse())
                .scaled_axis()
                .norm_squared();
        }
        // Sample variance over 3n values: relative standard error √(2/3n) ≈ 0.6 %.
        let sigma_p = (ss_p / (3.0 * n as f64)).sqrt();
        let sigma_r = (ss_r / (3.0 * n as f64)).sqrt();
        assert!((sigma_p / 0.75e-3 - 1.0).abs() < 0.03, "{sigma_p}");
        assert!((sigma_r / 4.848_136_8e-6 - 1.0).abs() < 0.03, "{sigma_r}");
    }

    #[test]
    fn a_perfect_meter_reports_the_truth_and_bad_sigmas_mean_no_noise() {
        let truth = Isometry3::translation(1.0, 2.0, 3.0);
        assert_eq!(VirtualPoseMeter::perfect().measure(&truth), truth);
        let mut m = VirtualPoseMeter::new(f64::NAN, -1.0, 3);
        assert_eq!(m.measure(&truth), truth);
    }
}
