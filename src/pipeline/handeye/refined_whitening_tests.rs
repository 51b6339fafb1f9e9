//! The rotation whitening of `refined` ([`super::whitening`]): it recovers
//! an anisotropic rotation noise covariance, ignores a gross outlier,
//! stays finite without scatter, and falls back to the isotropic scale on
//! few stations.
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::{robust_sigmas, whitening, NoiseFrame, MIN_STATIONS_ANISOTROPIC};
use crate::pipeline::handeye::Station;
use crate::sim::handeye_stations::{simulate_stations, SimulatedStations, StationPlan};

/// Rotation noise of a stereo system 2.5 m away: tilts about x and y
/// (across the line of sight) 8 times worse than the roll about z.
const SIGMA_RAD: [f64; 3] = [4e-4, 4e-4, 0.5e-4];

/// Exact stations whose measured rotations get noise of `SIGMA_RAD` per
/// axis of the measuring frame, translations 0.02 mm.
fn anisotropic(count: usize, seed: u64) -> SimulatedStations {
    let mut sim = simulate_stations(&StationPlan {
        count,
        meas_noise_mm: 0.02,
        meas_noise_rad: 0.0,
        seed,
        ..StationPlan::default()
    })
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xa515);
    let normal = Normal::new(0.0, 1.0).unwrap();
    for s in &mut sim.stations {
        let d = Vector3::from_fn(|k, _| SIGMA_RAD[k] * normal.sample(&mut rng));
        s.meas_from_target.rotation =
            UnitQuaternion::from_scaled_axis(d) * s.meas_from_target.rotation;
    }
    sim
}

/// The rotation covariance a whitening stands for, (WᵀW)⁻¹, at the truth.
fn implied_covariance(sim: &SimulatedStations, stations: &[Station]) -> Matrix3<f64> {
    let (x, y) = (sim.flange_from_target, sim.meas_from_base);
    let frame = NoiseFrame::Measurement;
    let (sigma_mm, sigma_rad) = robust_sigmas(stations, &x, &y, frame);
    let w = whitening(stations, &x, &y, frame, true, sigma_mm, sigma_rad);
    (w.rotation.transpose() * w.rotation).try_inverse().unwrap()
}

#[test]
fn the_rotation_noise_covariance_is_recovered() {
    // 2000 stations: a sample variance is within √(2/2000) = 3.2 % (1 sd)
    // of the truth, a σ within half that; 5 % on σ is three sd.
    let sim = anisotropic(2000, 7);
    let c = implied_covariance(&sim, &sim.stations);
    for k in 0..3 {
        let ratio = c[(k, k)].sqrt() / SIGMA_RAD[k];
        assert!((ratio - 1.0).abs() < 0.05, "axis {k}: σ ratio {ratio}");
    }
    // Off-diagonal correlations are sampling noise only (sd 1/√2000).
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let rho = c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt();
        assert!(rho.abs() < 0.07, "ρ{i}{j} = {rho}");
    }
}

#[test]
fn a_gross_outlier_does_not_inflate_the_covariance() {
    let sim = anisotropic(300, 8);
    let clean = implied_covariance(&sim, &sim.stations);
    let mut stations = sim.stations.clone();
    // A 2° wrong orientation: 90 times the tilt noise.
    stations[17].meas_from_target.rotation =
        UnitQuaternion::from_scaled_axis(Vector3::new(0.0349, 0.0, 0.0))
            * stations[17].meas_from_target.rotation;
    let with_outlier = implied_covariance(&sim, &stations);
    for k in 0..3 {
        let ratio = (with_outlier[(k, k)] / clean[(k, k)]).sqrt();
        assert!((ratio - 1.0).abs() < 0.02, "axis {k}: {ratio}");
    }
}

#[test]
fn few_stations_use_the_isotropic_scale() {
    let sim = anisotropic(MIN_STATIONS_ANISOTROPIC - 1, 9);
    let (x, y) = (sim.flange_from_target, sim.meas_from_base);
    let frame = NoiseFrame::Measurement;
    let (sigma_mm, sigma_rad) = robust_sigmas(&sim.stations, &x, &y, frame);
    let w = whitening(&sim.stations, &x, &y, frame, true, sigma_mm, sigma_rad);
    assert_eq!(w.rotation, Matrix3::identity() / sigma_rad);
    assert_eq!(w.translation, 1.0 / sigma_mm);
}

#[test]
fn no_scatter_about_one_axis_stays_finite() {
    // Noise-free data: every residual is rounding; the floor keeps the
    // whitening finite instead of dividing by zero.
    let sim = simulate_stations(&StationPlan {
        count: 40,
        meas_noise_mm: 0.0,
        meas_noise_rad: 0.0,
        ..StationPlan::default()
    })
    .unwrap();
    let (x, y) = (sim.flange_from_target, sim.meas_from_base);
    let frame = NoiseFrame::Measurement;
    let (sigma_mm, sigma_rad) = robust_sigmas(&sim.stations, &x, &y, frame);
    let w = whitening(&sim.stations, &x, &y, frame, true, sigma_mm, sigma_rad);
    assert!(w.rotation.iter().all(|v| v.is_finite()));
    assert!(w.translation.is_finite());
}
