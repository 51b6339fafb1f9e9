//! The error structure of the laser-cross fixture's reading of a
//! calibration stage (issue 16; seed 000, "System Calibration": raw errors
//! ±80 µm and ±40″), and the laboratory the interferometer works in.
//!
//! # The laser-cross reading
//!
//! With r the attained position relative to the home (mm or deg), ρ its
//! half range (35 mm, 5°) and u = r/ρ, one frame reads
//!
//! m = r + E(u) + P(r) + S(Δ) + D_k + n,
//!
//! - E(u) = A₃ u³ + A_s sin(2.5 u + φ_s) − A_s sin φ_s: the smooth
//!   systematic error of the image chain (screen homography residuals,
//!   lens distortion left over, the first-order terms of the
//!   direction-cosine model) — ±80 µm / ±40″ at the ends of the range,
//!   zero at home;
//! - P(r) = A_p sin(2π r/λ_p + φ_p) − A_p sin φ_p: a small periodic term
//!   (the stripe's speckle pattern and the pixel grid, λ_p 20 mm / 2°),
//!   1.5 µm / 0.8″;
//! - S(Δ) = sign(Δ) A_h (1 − e^{−|Δ|/τ}), Δ the stage's last move: the
//!   fixture's mount is still creeping in the direction of travel when the
//!   frames are taken (τ 2 mm / 0.2°), 1.2 µm / 0.8″ — what makes the
//!   error depend on the direction of travel;
//! - D_k: slow drift (the cameras' and screens' warm-up), an
//!   Ornstein–Uhlenbeck process in the move count k with correlation time
//!   30 moves and σ 0.12 µm / 0.06″: over a run of 30 moves it changes by
//!   σ√(2(1 − e⁻¹)) ≈ 0.14 µm / 0.07″ (at most ~0.3 µm / 0.15″);
//! - n ~ N(0, σ_f²): frame noise, σ_f 0.85 µm / 0.6″, so that averaging 19
//!   frames (0.85/0.2)² brings a stop to 0.2 µm and 36 frames to 0.1″.
//!
//! The three fixture axes (X, Y, Z; a, b, c) get different coefficients,
//! as three screens and cameras would.
//!
//! # The laboratory
//!
//! Air temperature, pressure and humidity and the stage's temperature vary
//! slowly with the move count (warm-up over a few hundred moves, slow
//! oscillations of the air conditioning); the weather station reads them
//! with small offsets (0.02 K, 5 Pa, 1 %RH, 0.02 K) — a few nanometres at
//! 35 mm.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;

#[cfg(test)]
use crate::devices::Reading;
use crate::pipeline::compensation::air_refraction::Environment;

/// One axis' error model (units of the stage: mm or deg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageErrorModel {
    /// Angle (deg) rather than displacement (mm).
    pub angle: bool,
    /// Half range ρ.
    pub half_range: f64,
    /// Cubic amplitude A₃.
    pub cubic: f64,
    /// Sine amplitude A_s and phase φ_s.
    pub sine: (f64, f64),
    /// Periodic amplitude A_p, period λ_p, phase φ_p.
    pub periodic: (f64, f64, f64),
    /// Settling amplitude A_h and length τ.
    pub settling: (f64, f64),
    /// Drift σ.
    pub drift_sigma: f64,
    /// Frame noise σ_f.
    pub frame_sigma: f64,
}

/// Drift correlation time (moves).
pub(super) const DRIFT_MOVES: f64 = 30.0;

impl StageErrorModel {
    /// The translation stage read along fixture axis 0, 1, 2 (mm).
    pub fn translation(axis: usize) -> Self {
        let k = axis.min(2) as f64;
        Self {
            angle: false,
            half_range: 35.0,
            cubic: [0.068, -0.060, 0.064][axis.min(2)],
            sine: (0.010 - 0.002 * k, 0.4 + 0.9 * k),
            periodic: (1.5e-3, 20.0, 0.7 + k),
            settling: (1.2e-3, 2.0),
            drift_sigma: 0.12e-3,
            frame_sigma: 0.85e-3,
        }
    }

    /// The rotary stage read about fixture axis 0, 1, 2 (deg).
    pub fn rotation(axis: usize) -> Self {
        let k = axis.min(2) as f64;
        let arcsec = 1.0 / 3600.0;
        Self {
            angle: true,
            half_range: 5.0,
            cubic: [34.0, -31.0, 33.0][axis.min(2)] * arcsec,
            sine: ((5.0 - k) * arcsec, 0.2 + 0.8 * k),
            periodic: (0.8 * arcsec, 2.0, 0.3 + k),
            settling: (0.8 * arcsec, 0.2),
            drift_sigma: 0.06 * arcsec,
            frame_sigma: 0.6 * arcsec,
        }
    }

    /// E(u) + P(r): the error that depends on the position only.
    pub fn position_error(&self, r: f64) -> f64 {
        let u = r / self.half_range;
        let (a_s, phi_s) = self.sine;
        let (a_p, lambda_p, phi_p) = self.periodic;
        self.cubic * u.powi(3)
            + a_s * ((2.5 * u + phi_s).sin() - phi_s.sin())
            + a_p * ((std::f64::consts::TAU * r / lambda_p + phi_p).sin() - phi_p.sin())
    }

    /// S(Δ): the settling error after a move Δ.
    pub fn settling_error(&self, last_move: f64) -> f64 {
        let (a_h, tau) = self.settling;
        if last_move == 0.0 {
            return 0.0;
        }
        last_move.signum() * a_h * (1.0 - (-last_move.abs() / tau).exp())
    }
}

/// The laboratory's environment over a session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Laboratory {
    phase: [f64; 3],
}

impl Laboratory {
    /// A laboratory with seeded phases of its slow variations.
    pub fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let u = rand_distr::Uniform::new(0.0, std::f64::consts::TAU).ok();
        let mut draw = || u.map_or(0.0, |u| u.sample(&mut rng));
        Self {
            phase: [draw(), draw(), draw()],
        }
    }

    /// The true environment after `moves` moves.
    pub fn at(&self, moves: u64) -> Environment {
        let k = moves as f64;
        Environment {
            air_temperature_c: 20.4
                + 0.3 * (1.0 - (-k / 400.0).exp())
                + 0.05 * (k / 90.0 + self.phase[0]).sin(),
            pressure_pa: 100_900.0 + 40.0 * (k / 500.0 + self.phase[1]).sin(),
            humidity_percent: 42.0 + 2.0 * (k / 300.0 + self.phase[2]).sin(),
            material_temperature_c: 20.8 + 0.2 * (1.0 - (-k / 600.0).exp()),
        }
    }

    /// What the weather station reads (small calibration offsets).
    pub fn sensors_at(&self, moves: u64) -> Environment {
        let e = self.at(moves);
        Environment {
            air_temperature_c: e.air_temperature_c + 0.02,
            pressure_pa: e.pressure_pa - 5.0,
            humidity_percent: e.humidity_percent + 1.0,
            material_temperature_c: e.material_temperature_c - 0.02,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::Stage;
    use crate::sim::rig::VirtualRig;

    fn value(r: Reading) -> f64 {
        match r {
            Reading::DisplacementMm { value_mm, .. } => value_mm,
            Reading::AngleDeg { value_deg, .. } => value_deg,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_error_has_the_seeds_size_and_its_structure() {
        for axis in 0..3 {
            let t = StageErrorModel::translation(axis);
            let worst = (0..=700)
                .map(|k| t.position_error(-35.0 + 0.1 * k as f64).abs())
                .fold(0.0, f64::max);
            assert!((0.065..=0.090).contains(&worst), "axis {axis}: ±{worst} mm");
            assert_eq!(t.position_error(0.0), 0.0);
            let r = StageErrorModel::rotation(axis);
            let worst = (0..=100)
                .map(|k| r.position_error(-5.0 + 0.1 * k as f64).abs())
                .fold(0.0, f64::max)
                * 3600.0;
            assert!((33.0..=45.0).contains(&worst), "axis {axis}: ±{worst}″");
        }
        let t = StageErrorModel::translation(0);
        // Forward and backward arrivals differ by 2 A_h (1 − e^{−5/2}).
        let h = t.settling_error(5.0) - t.settling_error(-5.0);
        assert!((h - 2.0 * 1.2e-3 * (1.0 - (-2.5f64).exp())).abs() < 1e-12);
    }

    #[test]
    fn frames_scatter_by_their_sigma_and_drift_is_slow() {
        let rig = VirtualRig::new(3);
        let mut stage = rig.translation_stage();
        let mut lc = stage.laser_cross(0, 11);
        stage.move_to(50.0).unwrap();
        let n = 4000;
        let frames: Vec<f64> = (0..n).map(|_| value(lc.read().unwrap())).collect();
        let mean = frames.iter().sum::<f64>() / n as f64;
        // The stop is off the command by the stage's repeatability: the
        // fixture reads the attained position.
        let off = stage.lock().attained - 50.0;
        let sd = (frames.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        assert!((sd / 0.85e-3 - 1.0).abs() < 0.05, "{sd}");
        // At +10 mm from the home (40 mm): the systematic error, settling
        // and drift.
        let m = StageErrorModel::translation(0);
        let expected = 10.0 + off + m.position_error(10.0) + m.settling_error(50.0);
        assert!((mean - expected).abs() < 1.5e-3, "{mean} vs {expected}");
        // Drift over 30 moves: the change of the mean at one position stays
        // well under 0.5 µm (σ 0.14 µm).
        for _ in 0..15 {
            stage.move_to(45.0).unwrap();
            stage.move_to(50.0).unwrap();
        }
        let again: f64 = (0..n).map(|_| value(lc.read().unwrap())).sum::<f64>() / n as f64;
        let off_again = stage.lock().attained - 50.0;
        // The same position error, settling within 0.1 µm (5 mm vs 50 mm move).
        let drift = (again - off_again) - (mean - off);
        assert!(drift.abs() < 0.5e-3, "drift {drift}");
    }

    #[test]
    fn the_laboratory_is_plausible_and_its_sensors_nearly_right() {
        let lab = Laboratory::new(1);
        for k in [0, 100, 1000, 10_000] {
            let e = lab.at(k);
            assert!(e.is_plausible(), "{e:?}");
            let s = lab.sensors_at(k);
            assert!((s.air_temperature_c - e.air_temperature_c).abs() < 0.05);
        }
    }
}
