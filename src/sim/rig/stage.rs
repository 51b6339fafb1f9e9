//! The calibration bench of the rig factory (seed 000, "System
//! Calibration"): a precision translation stage read by a laser
//! interferometer, a rotary stage read by a theodolite, and the
//! laser-cross fixture's reading of either ([`VirtualStage::laser_cross`],
//! its error model in [`super::stage_errors`]).
//!
//! # Model
//!
//! A stage moved to a commanded position p arrives at p + e with a
//! positioning error e ~ N(0, σ_pos²) drawn per move (a real stage's
//! repeatability; the interferometer, not the stage's encoder, is the
//! reference), and stays there until the next move. The reference
//! instrument reads the *attained* position with its own noise,
//! r = p + e + n, n ~ N(0, σ_ref²), drawn per reading. The seed's
//! instruments: interferometer ±0.5 µm, theodolite ±0.5″, read here as
//! expanded uncertainties with k = 2 (σ_ref 0.25 µm, 0.25″); stage
//! repeatability σ_pos 1 µm and 2″.
//!
//! The interferometer reports what its fringe counter sees: the optical
//! path n_air · d_T, d_T the displacement of the warm stage, computed with
//! the He-Ne vacuum wavelength, and its weather station's environment
//! ([`ReferenceInstrument::environment`]); the caller corrects it to the
//! displacement at 20 °C (`pipeline::compensation::air_refraction`), as an
//! interferometer's software does. The laboratory's air and the stage warm
//! slowly with the moves ([`super::stage_errors::Laboratory`]).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::stage_errors::Laboratory;
use super::*;
use crate::devices::{EnvironmentReading, Stage, StageError, StageInfo, StageKind};
use crate::pipeline::compensation::air_refraction::{raw_reading_mm, HENE_VACUUM_WAVELENGTH_UM};

/// Interferometer: ±0.5 µm (k = 2).
const INTERFEROMETER_SIGMA_MM: f64 = 0.25e-3;
/// Theodolite: ±0.5″ (k = 2).
const THEODOLITE_SIGMA_DEG: f64 = 0.25 / 3600.0;
/// Translation stage repeatability (mm).
const TRANSLATION_REPEATABILITY_MM: f64 = 1e-3;
/// Rotary stage repeatability (deg).
const ROTARY_REPEATABILITY_DEG: f64 = 2.0 / 3600.0;

#[derive(Debug)]
pub(super) struct StageState {
    pub(super) commanded: f64,
    pub(super) attained: f64,
    /// Signed length of the last move (commanded).
    pub(super) last_move: f64,
    /// Moves made so far (the bench's clock).
    pub(super) moves: u64,
    rng: ChaCha8Rng,
}

/// A virtual one-axis stage, shared with the instrument that reads it.
#[derive(Clone)]
pub struct VirtualStage {
    info: StageInfo,
    repeatability: f64,
    state: Arc<Mutex<StageState>>,
}

impl VirtualStage {
    pub(super) fn lock(&self) -> MutexGuard<'_, StageState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The stage's home, the calibration zero: the middle of its travel
    /// (the seed's 0–70 mm as −35…+35 mm around it, ±5°).
    pub fn home(&self) -> f64 {
        0.5 * (self.info.min + self.info.max)
    }

    /// The reference instrument that reads this stage: a laser
    /// interferometer for a translation stage, a theodolite for a rotary
    /// one (seeded apart from the stage).
    pub fn reference(&self, seed: u64) -> Box<dyn ReferenceInstrument> {
        let (kind, name, sigma) = match self.info.kind {
            StageKind::TranslationMm => (
                InstrumentKind::Interferometer,
                "virtual laser interferometer (±0.5 µm)",
                INTERFEROMETER_SIGMA_MM,
            ),
            StageKind::RotationDeg => (
                InstrumentKind::Theodolite,
                "virtual theodolite (±0.5″)",
                THEODOLITE_SIGMA_DEG,
            ),
        };
        Box::new(StageReader {
            stage: self.clone(),
            info: InstrumentInfo {
                kind,
                name: name.into(),
            },
            sigma,
            rng: ChaCha8Rng::seed_from_u64(seed),
            laboratory: Laboratory::new(seed.wrapping_add(1)),
        })
    }
}

impl Stage for VirtualStage {
    fn info(&self) -> StageInfo {
        self.info.clone()
    }

    fn move_to(&mut self, position: f64) -> Result<(), StageError> {
        let info = &self.info;
        if !position.is_finite() {
            return Err(StageError::BadCommand {
                stage: info.name.clone(),
                message: format!("position {position} is not a number"),
            });
        }
        if position < info.min || position > info.max {
            return Err(StageError::OutOfTravel {
                stage: info.name.clone(),
                position,
                unit: info.kind.unit(),
                min: info.min,
                max: info.max,
            });
        }
        let repeatability = self.repeatability;
        let mut s = self.lock();
        let error = Normal::new(0.0, repeatability)
            .map(|n| n.sample(&mut s.rng))
            .unwrap_or(0.0);
        s.last_move = position - s.commanded;
        s.moves += 1;
        s.commanded = position;
        s.attained = position + error;
        Ok(())
    }

    fn commanded_position(&self) -> f64 {
        self.lock().commanded
    }
}

/// The instrument reading a [`VirtualStage`].
struct StageReader {
    stage: VirtualStage,
    info: InstrumentInfo,
    sigma: f64,
    rng: ChaCha8Rng,
    laboratory: Laboratory,
}

impl ReferenceInstrument for StageReader {
    fn info(&self) -> InstrumentInfo {
        self.info.clone()
    }

    fn read(&mut self) -> Result<Reading, InstrumentError> {
        let (attained, moves) = {
            let s = self.stage.lock();
            (s.attained, s.moves)
        };
        let noise = Normal::new(0.0, self.sigma)
            .map(|n| n.sample(&mut self.rng))
            .unwrap_or(0.0);
        let value = match self.info.kind {
            // The optical path of the warm stage in the laboratory's air.
            InstrumentKind::Interferometer => {
                let env = self.laboratory.at(moves);
                raw_reading_mm(attained, HENE_VACUUM_WAVELENGTH_UM, &env) + noise
            }
            _ => attained + noise,
        };
        Ok(match self.info.kind {
            InstrumentKind::Theodolite => Reading::AngleDeg {
                value_deg: value,
                sigma_deg: self.sigma,
            },
            _ => Reading::DisplacementMm {
                value_mm: value,
                sigma_mm: self.sigma,
            },
        })
    }

    fn environment(&mut self) -> Result<Option<EnvironmentReading>, InstrumentError> {
        if self.info.kind != InstrumentKind::Interferometer {
            return Ok(None);
        }
        let moves = self.stage.lock().moves;
        Ok(Some(EnvironmentReading {
            environment: self.laboratory.sensors_at(moves),
            vacuum_wavelength_um: HENE_VACUUM_WAVELENGTH_UM,
        }))
    }
}

impl VirtualRig {
    /// The seed's translation stage: its 70 mm (±35 mm around the home at
    /// 40 mm) with 5 mm beyond each end to approach them: travel 0–80 mm,
    /// starting at 0.
    pub fn translation_stage(&self) -> VirtualStage {
        self.stage(
            "virtual translation stage 0–80 mm",
            StageKind::TranslationMm,
            (0.0, 80.0),
            TRANSLATION_REPEATABILITY_MM,
        )
    }

    /// The seed's rotary stage: its ±5° with 1° beyond each end, ±6°, at
    /// home (0).
    pub fn rotary_stage(&self) -> VirtualStage {
        self.stage(
            "virtual rotary stage ±6°",
            StageKind::RotationDeg,
            (-6.0, 6.0),
            ROTARY_REPEATABILITY_DEG,
        )
    }

    fn stage(
        &self,
        name: &str,
        kind: StageKind,
        travel: (f64, f64),
        repeatability: f64,
    ) -> VirtualStage {
        VirtualStage {
            info: StageInfo {
                name: name.into(),
                kind,
                min: travel.0,
                max: travel.1,
            },
            repeatability,
            state: Arc::new(Mutex::new(StageState {
                commanded: 0.0,
                attained: 0.0,
                last_move: 0.0,
                moves: 0,
                rng: ChaCha8Rng::seed_from_u64(self.seed.wrapping_add(METER_SEED_OFFSET + 7)),
            })),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::pipeline::compensation::air_refraction::corrected_displacement_mm;

    /// An interferometer reading corrected for the environment, as the
    /// session does.
    fn corrected(ifm: &mut Box<dyn ReferenceInstrument>) -> f64 {
        let raw = displacement(ifm.read().unwrap());
        let env = ifm
            .environment()
            .unwrap()
            .expect("an interferometer has a weather station");
        corrected_displacement_mm(raw, env.vacuum_wavelength_um, &env.environment)
    }

    fn displacement(r: Reading) -> f64 {
        match r {
            Reading::DisplacementMm { value_mm, .. } => value_mm,
            Reading::AngleDeg { value_deg, .. } => value_deg,
            other => panic!("a stage reading is one number: {other:?}"),
        }
    }

    #[test]
    fn the_interferometer_reads_the_attained_position_with_its_stated_noise() {
        let rig = VirtualRig::new(5);
        let mut stage = rig.translation_stage();
        let mut ifm = stage.reference(9);
        assert_eq!(ifm.info().kind, InstrumentKind::Interferometer);
        // Repeated readings of one stop scatter by the instrument's σ only.
        stage.move_to(35.0).unwrap();
        assert_eq!(stage.commanded_position(), 35.0);
        // Uncorrected, the air and the warm steel add ~9 µm at 35 mm.
        let raw = displacement(ifm.read().unwrap());
        assert!((raw - 35.0 - 9.5e-3).abs() < 2e-3, "raw {raw}");
        let n = 4000;
        let reads: Vec<f64> = (0..n).map(|_| corrected(&mut ifm)).collect();
        let mean = reads.iter().sum::<f64>() / n as f64;
        let sd = (reads.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        // sd of a sample sd is σ/√(2(n−1)) ≈ 1.1 %: 5 % is > 4 of them.
        assert!((sd / INTERFEROMETER_SIGMA_MM - 1.0).abs() < 0.05, "{sd}");
        // The stop itself is off the command by the stage's repeatability
        // (1 µm): the mean of the readings is within 5 µm, not exactly 35.
        assert!((mean - 35.0).abs() < 5e-3 && mean != 35.0, "{mean}");
        // Over many stops the attained position scatters by √(σ_pos² + σ_ref²).
        let stops: Vec<f64> = (0..2000)
            .map(|k| {
                stage.move_to(10.0 + (k % 2) as f64).unwrap();
                corrected(&mut ifm) - (10.0 + (k % 2) as f64)
            })
            .collect();
        let m = stops.iter().sum::<f64>() / stops.len() as f64;
        let s =
            (stops.iter().map(|r| (r - m).powi(2)).sum::<f64>() / (stops.len() - 1) as f64).sqrt();
        let expected = TRANSLATION_REPEATABILITY_MM.hypot(INTERFEROMETER_SIGMA_MM);
        assert!((s / expected - 1.0).abs() < 0.07, "{s} vs {expected}");
    }

    #[test]
    fn the_theodolite_reads_the_rotary_stage_in_degrees() {
        let rig = VirtualRig::new(2);
        let mut stage = rig.rotary_stage();
        let mut theodolite = stage.reference(3);
        stage.move_to(-4.5).unwrap();
        match theodolite.read().unwrap() {
            Reading::AngleDeg {
                value_deg,
                sigma_deg,
            } => {
                assert!((value_deg + 4.5).abs() < 10.0 / 3600.0, "{value_deg}");
                assert_eq!(sigma_deg, THEODOLITE_SIGMA_DEG);
            }
            other => panic!("{other:?}"),
        }
        // A theodolite needs no environment correction.
        assert_eq!(theodolite.environment().unwrap(), None);
    }

    #[test]
    fn commands_outside_the_travel_or_not_finite_are_refused() {
        let rig = VirtualRig::new(1);
        let mut stage = rig.rotary_stage();
        assert!(matches!(
            stage.move_to(6.5),
            Err(StageError::OutOfTravel { unit: "deg", .. })
        ));
        assert!(matches!(
            stage.move_to(f64::NAN),
            Err(StageError::BadCommand { .. })
        ));
        // A refused command leaves the stage where it was.
        assert_eq!(stage.commanded_position(), 0.0);
        let mut linear = rig.translation_stage();
        assert!(matches!(
            linear.move_to(-0.1),
            Err(StageError::OutOfTravel { min, max, .. }) if min == 0.0 && max == 80.0
        ));
    }
}
