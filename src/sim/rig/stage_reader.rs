//! The laser-cross fixture reading a virtual stage
//! ([`super::stage::VirtualStage`]) through the error model of
//! [`super::stage_errors`], one frame per reading.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::stage::VirtualStage;
use super::stage_errors::{StageErrorModel, DRIFT_MOVES};
use crate::devices::{
    InstrumentError, InstrumentInfo, InstrumentKind, Reading, ReferenceInstrument, Stage, StageKind,
};

/// The laser-cross fixture reading a virtual stage, one frame per reading.
pub struct LaserCrossStageReader {
    stage: VirtualStage,
    model: StageErrorModel,
    rng: ChaCha8Rng,
    drift: f64,
    moves_seen: u64,
}

impl LaserCrossStageReader {
    /// The reader of `stage` with `model`, seeded.
    pub fn new(stage: VirtualStage, model: StageErrorModel, seed: u64) -> Self {
        Self {
            stage,
            model,
            rng: ChaCha8Rng::seed_from_u64(seed),
            drift: 0.0,
            moves_seen: 0,
        }
    }
}

impl ReferenceInstrument for LaserCrossStageReader {
    fn info(&self) -> InstrumentInfo {
        InstrumentInfo {
            kind: InstrumentKind::LaserCrossFixture,
            name: "virtual laser-cross fixture (stage reading, one frame)".into(),
        }
    }

    fn read(&mut self) -> Result<Reading, InstrumentError> {
        let (attained, last_move, moves) = {
            let s = self.stage.lock();
            (s.attained, s.last_move, s.moves)
        };
        let m = self.model;
        // Ornstein–Uhlenbeck drift, one step per move since the last frame.
        let rho = (-1.0 / DRIFT_MOVES).exp();
        let step = Normal::new(0.0, m.drift_sigma * (1.0 - rho * rho).sqrt()).map_err(|e| {
            InstrumentError::NoReading {
                instrument: self.info().name,
                message: e.to_string(),
            }
        })?;
        while self.moves_seen < moves {
            self.drift = rho * self.drift + step.sample(&mut self.rng);
            self.moves_seen += 1;
        }
        let noise = Normal::new(0.0, m.frame_sigma)
            .map(|n| n.sample(&mut self.rng))
            .unwrap_or(0.0);
        let r = attained - self.stage.home();
        let value = r + m.position_error(r) + m.settling_error(last_move) + self.drift + noise;
        Ok(if m.angle {
            Reading::AngleDeg {
                value_deg: value,
                sigma_deg: m.frame_sigma,
            }
        } else {
            Reading::DisplacementMm {
                value_mm: value,
                sigma_mm: m.frame_sigma,
            }
        })
    }
}

impl VirtualStage {
    /// The laser-cross fixture's reading of this stage along (translation)
    /// or about (rotation) fixture axis `axis` (0, 1, 2 = X, Y, Z), relative
    /// to the home: the attained position plus the measuring system's error
    /// (smooth systematic ±80 µm / ±40″, a small periodic term, a
    /// direction-dependent settling term, slow drift, frame noise
    /// 0.85 µm / 0.6″), one frame per reading. Seeded apart from the stage.
    pub fn laser_cross(&self, axis: usize, seed: u64) -> Box<dyn ReferenceInstrument> {
        let model = match Stage::info(self).kind {
            StageKind::TranslationMm => StageErrorModel::translation(axis),
            StageKind::RotationDeg => StageErrorModel::rotation(axis),
        };
        Box::new(LaserCrossStageReader::new(self.clone(), model, seed))
    }
}
