//! The laser-cross fixture as the pose meter of an ISO 9283 run: every
//! attained pose is measured through rendered camera images, the stripe
//! module's cross finder and the exact inverse (seed 000's measuring chain),
//! not by adding noise to the truth.
//!
//! # Model
//!
//! The fixture (three beams, frame F) sits on the flange at
//! `flange_from_fixture`. At each test point j the three screens are set up
//! so that the fixture's reference pose — the robot exactly at the commanded
//! pose C_j — is the rig's nominal pose (meas_from_fixture = I):
//!
//! ```text
//! base_from_meas_j = C_j · flange_from_fixture
//! ```
//!
//! A visit with the true attained flange pose A puts the fixture at
//! `meas_from_fixture = base_from_meas_j⁻¹ · A · flange_from_fixture`. The
//! three camera images of that pose are rendered on the virtual rig (its
//! actual, slightly wrong geometry: beam non-orthogonality, l_i errors,
//! screen bow and lens distortion), the crosses are found in them, and the
//! deviation (ΔR, Δt) from the reference images of station j — rendered
//! once, at the rig's nominal pose — is solved with the rig the pipeline
//! *believes* (`nominal`). With the convention of
//! [`crate::sim::lasercross_images::true_deviation`] (ΔR = R₁R₀ᵀ,
//! Δt = t₁ − t₀, R₀ = I, t₀ = 0) the measured fixture pose is (ΔR, Δt) and
//!
//! ```text
//! measured base_from_flange = base_from_meas_j · (ΔR, Δt) · flange_from_fixture⁻¹
//! ```
//!
//! The station frames are taken as registered to the base exactly (as a
//! tracker registration would provide); pose *accuracy* (AP) therefore
//! carries no registration error here, while repeatability, which only
//! needs the scatter, is what the chain measures for real: its noise floor
//! (≈ 1 µm, 1″ at the default geometry) and the rig's scale errors
//! (≈ 1e-3 of a µm-sized deviation) are inside the result.
//!
//! The station of a visit is the test point nearest to the attained pose:
//! ISO 9283 points are hundreds of mm apart and the fixture's range is
//! ±35 mm, so there is no ambiguity; a pose farther than
//! [`MAX_STATION_DISTANCE_MM`] from every point is refused.

use nalgebra::{Isometry3, Vector3};
use thiserror::Error;

use crate::pipeline::geometry::pose::pose_from_xyz_abc;
use crate::pipeline::lasercross::chain::{
    deviation_from_found, find_crosses, ChainError, ChainOptions, FoundCrosses,
};
use crate::pipeline::lasercross::LaserCrossError;
use crate::sim::lasercross_images::{render_rig_images, CrossLook, RigImageError};
use crate::sim::lasercross_rig::VirtualLaserCrossRig;

/// A visit farther than this from every test point has no station (mm).
pub const MAX_STATION_DISTANCE_MM: f64 = 35.0;

/// Why a laser-cross measurement failed.
#[derive(Debug, Error)]
pub enum LaserCrossMeterError {
    /// No test point was given.
    #[error("the laser-cross meter needs at least one test point")]
    NoStations,
    /// The virtual rig could not be built.
    #[error("the virtual laser-cross rig: {0}")]
    Rig(#[from] LaserCrossError),
    /// A commanded pose or the fixture mount is not finite.
    #[error("test point {point}: the commanded pose is not finite")]
    BadStation {
        /// 1-based test point.
        point: usize,
    },
    /// The attained pose is not near any station.
    #[error("the attained pose is {distance_mm:.1} mm from the nearest test point (P{point}); the fixture's screens are not there")]
    NoStationNearby {
        /// Nearest 1-based test point.
        point: usize,
        /// Its distance (mm).
        distance_mm: f64,
    },
    /// Rendering the images failed (the cross is off a screen, ...).
    #[error("test point P{point}: {source}")]
    Render {
        /// 1-based test point.
        point: usize,
        /// Why.
        source: RigImageError,
    },
    /// The chain found no cross or could not solve.
    #[error("test point P{point}: {source}")]
    Chain {
        /// 1-based test point.
        point: usize,
        /// Why.
        source: ChainError,
    },
}

struct Station {
    base_from_meas: Isometry3<f64>,
    reference: FoundCrosses,
}

/// The laser-cross fixture measuring an ISO 9283 run (see the module doc).
pub struct LaserCrossPoseMeter {
    rig: VirtualLaserCrossRig,
    look: CrossLook,
    options: ChainOptions,
    flange_from_fixture: Isometry3<f64>,
    stations: Vec<Station>,
    seed: u64,
    frames: u64,
}

impl LaserCrossPoseMeter {
    /// Sets up a station at every commanded pose and takes its reference
    /// images (rendered at the rig's nominal pose).
    pub fn new(
        rig: VirtualLaserCrossRig,
        look: CrossLook,
        options: ChainOptions,
        flange_from_fixture: Isometry3<f64>,
        commanded: &[Isometry3<f64>],
        seed: u64,
    ) -> Result<Self, LaserCrossMeterError> {
        if commanded.is_empty() {
            return Err(LaserCrossMeterError::NoStations);
        }
        let mut meter = Self {
            rig,
            look,
            options,
            flange_from_fixture,
            stations: Vec::with_capacity(commanded.len()),
            seed,
            frames: 0,
        };
        for (i, c) in commanded.iter().enumerate() {
            let point = i + 1;
            let base_from_meas = c * flange_from_fixture;
            if !is_finite(&base_from_meas) {
                return Err(LaserCrossMeterError::BadStation { point });
            }
            let reference = meter.find(point, &Isometry3::identity())?;
            meter.stations.push(Station {
                base_from_meas,
                reference,
            });
        }
        Ok(meter)
    }

    /// The virtual rig's default fixture (the beams' origin 80 mm in front
    /// of the flange) and look, measuring at `commanded`.
    pub fn typical(commanded: &[Isometry3<f64>], seed: u64) -> Result<Self, LaserCrossMeterError> {
        let rig = VirtualLaserCrossRig::typical_with_known_lenses(seed)?;
        Self::new(
            rig,
            CrossLook::default(),
            ChainOptions::default(),
            Isometry3::translation(0.0, 0.0, 80.0),
            commanded,
            seed,
        )
    }

    /// Measures the true attained flange pose `base_from_flange`: the
    /// flange pose as the fixture chain reports it, in the base frame.
    pub fn measure(
        &mut self,
        base_from_flange: &Isometry3<f64>,
    ) -> Result<Isometry3<f64>, LaserCrossMeterError> {
        let fixture = base_from_flange * self.flange_from_fixture;
        let (index, distance_mm) = self
            .stations
            .iter()
            .map(|s| (fixture.translation.vector - s.base_from_meas.translation.vector).norm())
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .ok_or(LaserCrossMeterError::NoStations)?;
        let point = index + 1;
        if distance_mm.is_nan() || distance_mm > MAX_STATION_DISTANCE_MM {
            return Err(LaserCrossMeterError::NoStationNearby { point, distance_mm });
        }
        let base_from_meas = self.stations[index].base_from_meas;
        let meas_from_fixture = base_from_meas.inverse() * fixture;
        let current = self.find(point, &meas_from_fixture)?;
        let measured = deviation_from_found(
            &self.rig.nominal,
            &self.stations[index].reference,
            &current,
            &self.options,
        )
        .map_err(|source| LaserCrossMeterError::Chain { point, source })?;
        let d = &measured.deviation;
        let meas_from_fixture_measured = pose_from_xyz_abc(
            Vector3::from(d.translation_mm),
            Vector3::from(d.rotation_deg),
        );
        Ok(base_from_meas * meas_from_fixture_measured * self.flange_from_fixture.inverse())
    }

    /// Renders a new frame of the fixture at `meas_from_fixture` and finds
    /// its three crosses.
    fn find(
        &mut self,
        point: usize,
        meas_from_fixture: &Isometry3<f64>,
    ) -> Result<FoundCrosses, LaserCrossMeterError> {
        self.frames += 1;
        let frame_seed = self.seed.wrapping_mul(1_000_003).wrapping_add(self.frames);
        let images = render_rig_images(&self.rig, meas_from_fixture, &self.look, frame_seed)
            .map_err(|source| LaserCrossMeterError::Render { point, source })?;
        let [k, p, q] = &images.images;
        find_crosses([k, p, q], &self.options)
            .map_err(|source| LaserCrossMeterError::Chain { point, source })
    }
}

fn is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    /// A pose `offset_mm` / `angle_deg` from `base` (tests).
    fn perturbed(
        base: &Isometry3<f64>,
        offset_mm: [f64; 3],
        angle_deg: [f64; 3],
    ) -> Isometry3<f64> {
        let r = UnitQuaternion::from_euler_angles(
            angle_deg[0].to_radians(),
            angle_deg[1].to_radians(),
            angle_deg[2].to_radians(),
        );
        Isometry3::from_parts(
            Translation3::from(base.translation.vector + Vector3::from(offset_mm)),
            r * base.rotation,
        )
    }

    fn station() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(950.0, 0.0, 850.0),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.3, -0.2),
        )
    }

    #[test]
    fn measures_micron_deviations_within_the_chain_noise_floor() {
        let commanded = [
            station(),
            perturbed(&station(), [-300.0, 200.0, -300.0], [0.0; 3]),
        ];
        let mut meter = LaserCrossPoseMeter::typical(&commanded, 7).unwrap();
        // Visits scattered like a robot's repeatability: tens of µm, arc-seconds.
        let mut worst_mm: f64 = 0.0;
        let mut worst_deg: f64 = 0.0;
        for (i, (dt, dr)) in [
            ([0.012, -0.020, 0.008], [2.0, -3.0, 1.5]),
            ([-0.030, 0.015, 0.025], [-4.0, 1.0, 2.5]),
            ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ]
        .into_iter()
        .enumerate()
        {
            let attained = perturbed(&commanded[i % 2], dt, dr.map(|s| s / 3600.0));
            let measured = meter.measure(&attained).unwrap();
            let e = measured.translation.vector - attained.translation.vector;
            worst_mm = worst_mm.max(e.amax());
            let angle = (measured.rotation * attained.rotation.inverse()).angle();
            worst_deg = worst_deg.max(angle.to_degrees());
        }
        eprintln!("worst {:.2} µm, {:.2}″", worst_mm * 1e3, worst_deg * 3600.0);
        // The chain's floor is ≈ 1 µm and 1″ (1σ) per component, plus the
        // reference frame's own noise; 5 µm and 5″ is beyond 3σ of both.
        assert!(worst_mm < 5e-3, "position error {worst_mm} mm");
        assert!(
            worst_deg * 3600.0 < 5.0,
            "angle error {}″",
            worst_deg * 3600.0
        );
    }

    #[test]
    fn a_pose_away_from_every_station_is_refused_with_the_distance() {
        let mut meter = LaserCrossPoseMeter::typical(&[station()], 1).unwrap();
        let far = perturbed(&station(), [0.0, 100.0, 0.0], [0.0; 3]);
        match meter.measure(&far) {
            Err(LaserCrossMeterError::NoStationNearby { point, distance_mm }) => {
                assert_eq!(point, 1);
                assert!((distance_mm - 100.0).abs() < 1e-6, "{distance_mm}");
            }
            other => panic!(
                "expected NoStationNearby, got {other:?}",
                other = other.err()
            ),
        }
    }

    #[test]
    fn bad_stations_are_refused() {
        assert!(matches!(
            LaserCrossPoseMeter::typical(&[], 1),
            Err(LaserCrossMeterError::NoStations)
        ));
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            LaserCrossPoseMeter::typical(&[station(), nan], 1),
            Err(LaserCrossMeterError::BadStation { point: 2 })
        ));
    }
}
