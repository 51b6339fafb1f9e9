//! Seeded hand-eye station sets: the robot presents the target at poses
//! spread inside the measurement volume, the tracker or stereo system
//! measures them with noise (seed 001 §4.1: ±15° orientation spread
//! inside the measurement volume, target visible from the cameras).
//!
//! The plan is made in the measurement frame, where visibility is
//! decided: station i puts the target at a position uniform in an
//! axis-aligned box (the measurement volume) and at an orientation
//! nominal · Rz(c) Ry(b) Rx(a) with a, b, c uniform in ±spread, so the
//! target keeps facing the cameras. The true robot pose follows from the
//! true X and Y: robot_i = Y⁻¹ · meas_i · X⁻¹ (meas_i = Y robot_i X,
//! FORMATS.md). The virtual DH robot is not needed for this: its
//! controller would report exactly these flange poses (kinematic errors
//! of a real robot appear here as robot noise).
//!
//! Noise (all Gaussian, seeded ChaCha8): the measured pose gets
//! t ← t + N(0, σ_mm²) per axis and R ← exp(N(0, σ_rad²) per axis) R, in
//! the measurement frame; the reported robot pose likewise in the base
//! frame. Zero sigmas give exact data; the noise has its own random
//! stream, so one seed gives the same geometry at every noise level.
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use thiserror::Error;

use crate::pipeline::geometry::pose::rotation_from_euler_deg;
use crate::pipeline::handeye::Station;

/// Errors of the station simulator.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimStationsError {
    /// A negative or non-finite noise, spread or volume size.
    #[error("{0} must be finite and non-negative")]
    BadParameter(&'static str),
}

/// What to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationPlan {
    /// Number of stations.
    pub count: usize,
    /// Orientation spread: each Euler angle uniform in ±this (deg).
    pub orientation_spread_deg: f64,
    /// Centre of the measurement volume in the measurement frame (mm).
    pub volume_center_mm: Vector3<f64>,
    /// Half extents of the measurement volume box (mm).
    pub volume_half_extent_mm: Vector3<f64>,
    /// The target's nominal orientation in the measurement frame.
    pub nominal_meas_from_target: UnitQuaternion<f64>,
    /// True X = `flange_from_target`.
    pub flange_from_target: Isometry3<f64>,
    /// True Y = `meas_from_base`.
    pub meas_from_base: Isometry3<f64>,
    /// Measurement noise per axis (mm).
    pub meas_noise_mm: f64,
    /// Measurement noise per axis (rad).
    pub meas_noise_rad: f64,
    /// Robot pose noise per axis (mm).
    pub robot_noise_mm: f64,
    /// Robot pose noise per axis (rad).
    pub robot_noise_rad: f64,
    /// RNG seed.
    pub seed: u64,
}

impl Default for StationPlan {
    /// 40 stations (as the seed's calibration), ±15°, a 400 x 400 x 300 mm
    /// volume 2.5 m in front of the system, a spindle target 180 mm below
    /// the flange, 0.02 mm / 0.01° measurement noise, exact robot.
    fn default() -> Self {
        Self {
            count: 40,
            orientation_spread_deg: 15.0,
            volume_center_mm: Vector3::new(0.0, 0.0, 2500.0),
            volume_half_extent_mm: Vector3::new(200.0, 200.0, 150.0),
            nominal_meas_from_target: rotation_from_euler_deg(180.0, 0.0, 0.0),
            flange_from_target: Isometry3::from_parts(
                Translation3::new(12.0, -35.0, 180.0),
                rotation_from_euler_deg(2.0, -3.0, 30.0),
            ),
            meas_from_base: Isometry3::from_parts(
                Translation3::new(-800.0, 300.0, 3200.0),
                rotation_from_euler_deg(100.0, 5.0, -60.0),
            ),
            meas_noise_mm: 0.02,
            meas_noise_rad: 0.01f64.to_radians(),
            robot_noise_mm: 0.0,
            robot_noise_rad: 0.0,
            seed: 1,
        }
    }
}

/// A simulated station set with its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedStations {
    /// The noisy stations (rows 1, 2, …).
    pub stations: Vec<Station>,
    /// True X.
    pub flange_from_target: Isometry3<f64>,
    /// True Y.
    pub meas_from_base: Isometry3<f64>,
}

fn perturb(
    pose: &Isometry3<f64>,
    sigma_mm: f64,
    sigma_rad: f64,
    rng: &mut ChaCha8Rng,
) -> Isometry3<f64> {
    let mut draw = |s: f64| {
        if s > 0.0 {
            Normal::new(0.0, s).map_or(0.0, |n| n.sample(rng))
        } else {
            0.0
        }
    };
    let dt = Vector3::new(draw(sigma_mm), draw(sigma_mm), draw(sigma_mm));
    let dr = Vector3::new(draw(sigma_rad), draw(sigma_rad), draw(sigma_rad));
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + dt),
        UnitQuaternion::from_scaled_axis(dr) * pose.rotation,
    )
}

/// Simulates a station set.
pub fn simulate_stations(plan: &StationPlan) -> Result<SimulatedStations, SimStationsError> {
    let checks = [
        (plan.orientation_spread_deg, "orientation spread"),
        (plan.meas_noise_mm, "measurement noise (mm)"),
        (plan.meas_noise_rad, "measurement noise (rad)"),
        (plan.robot_noise_mm, "robot noise (mm)"),
        (plan.robot_noise_rad, "robot noise (rad)"),
    ];
    for (v, name) in checks {
        if !(v.is_finite() && v >= 0.0) {
            return Err(SimStationsError::BadParameter(name));
        }
    }
    if !plan
        .volume_half_extent_mm
        .iter()
        .all(|v| v.is_finite() && *v >= 0.0)
    {
        return Err(SimStationsError::BadParameter("volume half extent"));
    }
    // Geometry and noise draw from separate streams of the same seed, so
    // that the same seed gives the same stations at any noise level.
    let mut rng = ChaCha8Rng::seed_from_u64(plan.seed);
    let mut noise_rng = ChaCha8Rng::seed_from_u64(plan.seed);
    noise_rng.set_stream(1);
    let x_inv = plan.flange_from_target.inverse();
    let y_inv = plan.meas_from_base.inverse();
    let spread = plan.orientation_spread_deg;
    let mut stations = Vec::with_capacity(plan.count);
    for i in 0..plan.count {
        let mut uniform = |h: f64| {
            if h > 0.0 {
                rng.random_range(-h..=h)
            } else {
                0.0
            }
        };
        let offset = Vector3::new(
            uniform(plan.volume_half_extent_mm.x),
            uniform(plan.volume_half_extent_mm.y),
            uniform(plan.volume_half_extent_mm.z),
        );
        let (a, b, c) = (uniform(spread), uniform(spread), uniform(spread));
        let meas = Isometry3::from_parts(
            Translation3::from(plan.volume_center_mm + offset),
            plan.nominal_meas_from_target * rotation_from_euler_deg(a, b, c),
        );
        let robot = y_inv * meas * x_inv;
        let meas_noisy = perturb(
            &meas,
            plan.meas_noise_mm,
            plan.meas_noise_rad,
            &mut noise_rng,
        );
        let robot_noisy = perturb(
            &robot,
            plan.robot_noise_mm,
            plan.robot_noise_rad,
            &mut noise_rng,
        );
        stations.push(Station {
            row: i as u64 + 1,
            base_from_flange: robot_noisy,
            meas_from_target: meas_noisy,
        });
    }
    Ok(SimulatedStations {
        stations,
        flange_from_target: plan.flange_from_target,
        meas_from_base: plan.meas_from_base,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_free_stations_satisfy_the_model() {
        let plan = StationPlan {
            meas_noise_mm: 0.0,
            meas_noise_rad: 0.0,
            ..StationPlan::default()
        };
        let sim = simulate_stations(&plan).unwrap();
        assert_eq!(sim.stations.len(), 40);
        for s in &sim.stations {
            let predicted = sim.meas_from_base * s.base_from_flange * sim.flange_from_target;
            let dt = (predicted.translation.vector - s.meas_from_target.translation.vector).norm();
            let dr = predicted.rotation.angle_to(&s.meas_from_target.rotation);
            assert!(
                dt < 1e-9 && dr < 1e-12,
                "station {}: {dt} mm, {dr} rad",
                s.row
            );
        }
    }

    #[test]
    fn stations_stay_in_the_volume_and_the_spread() {
        let plan = StationPlan {
            meas_noise_mm: 0.0,
            meas_noise_rad: 0.0,
            count: 500,
            ..StationPlan::default()
        };
        let sim = simulate_stations(&plan).unwrap();
        for s in &sim.stations {
            let d = s.meas_from_target.translation.vector - plan.volume_center_mm;
            assert!(d.x.abs() <= 200.0 && d.y.abs() <= 200.0 && d.z.abs() <= 150.0);
            // Three angles of at most 15° compose to at most 45°.
            let tilt = plan
                .nominal_meas_from_target
                .angle_to(&s.meas_from_target.rotation)
                .to_degrees();
            assert!(tilt <= 45.0 + 1e-9, "tilt {tilt}°");
        }
    }

    #[test]
    fn noise_has_the_requested_sigma() {
        // 2000 stations x 3 axes: the sample sigma is within 3/sqrt(2·6000)
        // ≈ 3 % of the true one at 3 sigma; 5 % is asserted.
        let plan = StationPlan {
            count: 2000,
            meas_noise_mm: 0.05,
            meas_noise_rad: 0.0,
            ..StationPlan::default()
        };
        let noisy = simulate_stations(&plan).unwrap();
        let exact = simulate_stations(&StationPlan {
            meas_noise_mm: 0.0,
            ..plan
        })
        .unwrap();
        let mut sum = 0.0;
        for (a, b) in noisy.stations.iter().zip(&exact.stations) {
            sum += (a.meas_from_target.translation.vector - b.meas_from_target.translation.vector)
                .norm_squared();
        }
        let sigma = (sum / 6000.0).sqrt();
        assert!((sigma / 0.05 - 1.0).abs() < 0.05, "sigma {sigma}");
    }

    #[test]
    fn negative_noise_is_refused() {
        let plan = StationPlan {
            meas_noise_mm: -1.0,
            ..StationPlan::default()
        };
        assert_eq!(
            simulate_stations(&plan),
            Err(SimStationsError::BadParameter("measurement noise (mm)"))
        );
    }
}
