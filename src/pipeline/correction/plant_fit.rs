//! The plant of one correction axis as what it is — a relative-motion
//! command integrates into the pose, after a dead time and with the
//! robot's motion lag — fitted from a step test, and the gains the SIMC
//! rule for integrating plants proposes for it (the auto-tune of the PID
//! tuning panel; seed 001 §4.5 tunes Table II by hand and states no plant).
//!
//! # Model
//!
//! A relative command u sent at t_c moves the axis by
//!
//! y(t) = G · u · h(t − t_c),   h(τ_s) = 1 − e^{−(τ_s − θ)/τ} for τ_s > θ, else 0,
//!
//! G the gain (1 for an exact hand-eye X and robot; the calibration error
//! and the arm's local accuracy make it differ), θ the dead time (image
//! processing, transport, the controller's cycle), τ the lag with which
//! the arm follows its new target. The pose is the sum of the responses to
//! all commands: in the loop's samples (period dt) an integrator
//! G z⁻¹/(1 − z⁻¹) with a lag residue c·a^m, a = e^{−dt/τ}, c = e^{θ/τ}.
//!
//! # Fit ([`fit_plant`])
//!
//! A step test sends one command u and samples the axis at the camera's
//! frame rate afterwards (from when the controller reports the move done).
//! For t > θ the response is G u − B e^{−t/τ} with B = G u e^{θ/τ}: for
//! each τ on a 1 ms grid (1–300 ms) G and B follow by linear least
//! squares; the τ with the least squared residual wins, θ = τ ln(B/(G u))
//! (0 if B ≤ G u: no dead time visible). The samples must start while the
//! lag still shows (the residue above the noise), else τ and θ are not
//! observable and the fit says τ = 1 ms, θ = 0: a pure integrator.
//!
//! # Gains ([`simc_gains`])
//!
//! SIMC for an integrating plant k e^{−θs}/s (Skogestad 2003: K_c =
//! 1/(k(τ_c + θ)), τ_I = 4(τ_c + θ), the tight choice τ_c = θ) with the
//! lag folded into the dead time by SIMC's half rule, θ_e = θ + τ/2. The
//! loop is sampled: the relative command of one step is applied at once,
//! so the sampled closed loop with proportional action is
//! e_{k+1} = (1 − G K_p) e_k. The SIMC target, a first-order closed loop
//! with time constant τ_c, is that pole at e^{−dt/τ_c}:
//!
//! K_p = (1 − e^{−dt/τ_c}) / G,   K_i = K_p / τ_I,   K_d = 0,
//!
//! which tends to SIMC's continuous K_c = 1/(k τ_c) (k = G/dt) for
//! dt ≪ τ_c. No derivative: on an integrating plant whose lag is shorter
//! than the sample time the derivative of the falling error only brakes
//! the correction (as Table II's K_d = 0.05 s does).

use serde::{Deserialize, Serialize};

use super::pid::AxisGains;
use super::{positive, CorrectionError};

/// The fitted plant of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlantModel {
    /// Motion per unit of command (1).
    pub gain: f64,
    /// Dead time from the command to the start of the motion (s).
    pub dead_time_s: f64,
    /// Lag of the motion (s).
    pub lag_s: f64,
}

impl PlantModel {
    /// The fraction of one command's motion done `t_s` after it was sent.
    pub fn unit_response(&self, t_s: f64) -> f64 {
        if t_s <= self.dead_time_s {
            0.0
        } else if self.lag_s <= 0.0 {
            1.0
        } else {
            1.0 - (-(t_s - self.dead_time_s) / self.lag_s).exp()
        }
    }

    pub(crate) fn check(&self) -> Result<(), CorrectionError> {
        positive("plant gain", self.gain)?;
        super::non_negative("dead time", self.dead_time_s)?;
        super::non_negative("lag", self.lag_s)
    }

    /// The error samples of the loop on this model: start error `e0`,
    /// `gains`, sample time `dt_s`, `steps` samples (no noise, no limits;
    /// the bumpless start of [`super::Pid6`]). The "predicted step" beside
    /// the one simulated on the cell.
    pub fn predict(
        &self,
        gains: &AxisGains,
        dt_s: f64,
        e0: f64,
        steps: usize,
    ) -> Result<Vec<f64>, CorrectionError> {
        self.check()?;
        positive("dt_s", dt_s)?;
        let mut pid = super::Pid6::new(super::PidGains { axes: [*gains; 6] })?;
        let mut sent: Vec<(f64, f64)> = Vec::with_capacity(steps);
        let mut out = Vec::with_capacity(steps);
        for k in 0..steps {
            let t = k as f64 * dt_s;
            let moved: f64 = sent
                .iter()
                .map(|&(tc, u)| self.gain * u * self.unit_response(t - tc))
                .sum();
            let e = e0 - moved;
            out.push(e);
            let u = pid
                .update(&nalgebra::Vector6::from_element(e), dt_s)?
                .output[0];
            sent.push((t, u));
        }
        Ok(out)
    }
}

/// A step test: one command and the axis sampled after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepTest {
    /// The command (mm or deg).
    pub step: f64,
    /// (time since the command (s), motion of the axis since before it).
    pub samples: Vec<(f64, f64)>,
}

/// Fits [`PlantModel`] to a step test (module documentation).
pub fn fit_plant(test: &StepTest) -> Result<PlantModel, CorrectionError> {
    let n = test.samples.len();
    if n < 4 {
        return Err(CorrectionError::TooFewSamples {
            what: "step test",
            found: n,
            needed: 4,
        });
    }
    if !test.step.is_finite() || test.step == 0.0 {
        return Err(CorrectionError::BadSetting {
            name: "step",
            value: test.step,
            expected: "a finite, non-zero command",
        });
    }
    if test
        .samples
        .iter()
        .any(|(t, y)| !(t.is_finite() && y.is_finite() && *t >= 0.0))
    {
        return Err(CorrectionError::NotFinite("step test sample"));
    }
    let moved = test.samples.iter().map(|s| s.1.abs()).fold(0.0, f64::max);
    if moved < 0.1 * test.step.abs() {
        return Err(CorrectionError::NoResponse {
            moved,
            step: test.step.abs(),
        });
    }
    // Per unit command: y/u = G − b e^{−t/τ}.
    let ys: Vec<(f64, f64)> = test
        .samples
        .iter()
        .map(|&(t, y)| (t, y / test.step))
        .collect();
    let mut best: Option<(f64, f64, f64, f64)> = None;
    for ms in 1..=300 {
        let tau = ms as f64 * 1e-3;
        let (mut s1, mut sx, mut sxx, mut sy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(t, y) in &ys {
            let x = -(-t / tau).exp();
            s1 += 1.0;
            sx += x;
            sxx += x * x;
            sy += y;
            sxy += x * y;
        }
        let det = s1 * sxx - sx * sx;
        if det.abs() < 1e-300 {
            continue;
        }
        let g = (sxx * sy - sx * sxy) / det;
        let b = (s1 * sxy - sx * sy) / det;
        let sse: f64 = ys
            .iter()
            .map(|&(t, y)| (y - g + b * (-t / tau).exp()).powi(2))
            .sum();
        if best.is_none_or(|(_, _, _, s)| sse < s) {
            best = Some((tau, g, b, sse));
        }
    }
    let (tau, g, b, _) = best.ok_or(CorrectionError::NoResponse {
        moved,
        step: test.step.abs(),
    })?;
    if !(g.is_finite() && g > 0.0) {
        return Err(CorrectionError::NoResponse {
            moved,
            step: test.step.abs(),
        });
    }
    let dead_time_s = if b > g { tau * (b / g).ln() } else { 0.0 };
    Ok(PlantModel {
        gain: g,
        dead_time_s,
        lag_s: tau,
    })
}

/// The SIMC gains for `model` in a loop of sample time `dt_s` (module
/// documentation), with the limits and filter of `template` kept.
pub fn simc_gains(
    model: &PlantModel,
    dt_s: f64,
    template: &AxisGains,
) -> Result<AxisGains, CorrectionError> {
    model.check()?;
    positive("dt_s", dt_s)?;
    // A plant without visible delay still has the sample's own.
    let theta = (model.dead_time_s + 0.5 * model.lag_s).max(1e-3);
    let tau_c = theta;
    let kp = (1.0 - (-dt_s / tau_c).exp()) / model.gain;
    let tau_i = 4.0 * (tau_c + theta);
    Ok(AxisGains {
        kp,
        ki: kp / tau_i,
        kd: 0.0,
        ..*template
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn test_of(model: &PlantModel, step: f64, noise: f64, seed: u64) -> StepTest {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise).unwrap();
        // Sampled at 30 fps from 74 ms (when the controller reports done).
        let samples = (0..10)
            .map(|k| {
                let t = 0.074 + k as f64 / 30.0;
                (
                    t,
                    step * model.gain * model.unit_response(t) + n.sample(&mut rng),
                )
            })
            .collect();
        StepTest { step, samples }
    }

    #[test]
    fn a_noise_free_step_test_gives_the_plant_back() {
        let truth = PlantModel {
            gain: 0.97,
            dead_time_s: 0.02,
            lag_s: 0.03,
        };
        let fit = fit_plant(&test_of(&truth, 1.0, 0.0, 1)).unwrap();
        assert_relative_eq!(fit.gain, 0.97, epsilon = 1e-6);
        assert_relative_eq!(fit.lag_s, 0.03, epsilon = 1e-9);
        assert_relative_eq!(fit.dead_time_s, 0.02, epsilon = 1e-6);
    }

    #[test]
    fn with_the_cells_noise_the_fit_is_within_its_scatter() {
        // 5 µm per sample on a 1 mm step: the residue at the first sample
        // is 16 %, so τ and θ are seen to a few ms.
        let truth = PlantModel {
            gain: 1.0,
            dead_time_s: 0.02,
            lag_s: 0.03,
        };
        for seed in 0..10 {
            let fit = fit_plant(&test_of(&truth, -1.0, 0.005, seed)).unwrap();
            assert!((fit.gain - 1.0).abs() < 0.01, "{fit:?}");
            assert!((fit.lag_s - 0.03).abs() < 0.012, "{fit:?}");
            assert!(
                (fit.dead_time_s + fit.lag_s / 2.0 - 0.035).abs() < 0.015,
                "{fit:?}"
            );
        }
    }

    #[test]
    fn simc_gives_the_stated_numbers_and_the_prediction_settles() {
        let model = PlantModel {
            gain: 1.0,
            dead_time_s: 0.02,
            lag_s: 0.03,
        };
        let g = simc_gains(&model, 0.1, &AxisGains::new(0.0, 0.0, 0.0)).unwrap();
        let tau_c: f64 = 0.035;
        assert_relative_eq!(g.kp, 1.0 - (-0.1 / tau_c).exp(), epsilon = 1e-12);
        assert_relative_eq!(g.ki, g.kp / (8.0 * tau_c), epsilon = 1e-12);
        assert_eq!(g.kd, 0.0);
        let fast = model.predict(&g, 0.1, 1.0, 20).unwrap();
        let table = model
            .predict(&AxisGains::new(0.6, 0.05, 0.05), 0.1, 1.0, 20)
            .unwrap();
        let below = |e: &[f64]| e.iter().position(|v| v.abs() < 0.03).unwrap();
        assert!(below(&fast) < below(&table), "{fast:?} vs {table:?}");
        assert!(fast[19].abs() < 0.01);
    }

    #[test]
    fn bad_step_tests_are_refused() {
        let model = PlantModel {
            gain: 1.0,
            dead_time_s: 0.02,
            lag_s: 0.03,
        };
        let mut t = test_of(&model, 1.0, 0.0, 1);
        t.samples.truncate(3);
        assert!(matches!(
            fit_plant(&t),
            Err(CorrectionError::TooFewSamples { .. })
        ));
        let flat = StepTest {
            step: 1.0,
            samples: (0..6).map(|k| (0.1 * k as f64, 0.0)).collect(),
        };
        assert!(matches!(
            fit_plant(&flat),
            Err(CorrectionError::NoResponse { .. })
        ));
        let mut nan = test_of(&model, 1.0, 0.0, 1);
        nan.samples[2].1 = f64::NAN;
        assert!(fit_plant(&nan).is_err());
        assert!(fit_plant(&StepTest {
            step: 0.0,
            ..test_of(&model, 1.0, 0.0, 1)
        })
        .is_err());
        assert!(simc_gains(
            &PlantModel { gain: 0.0, ..model },
            0.1,
            &AxisGains::new(0.0, 0.0, 0.0)
        )
        .is_err());
    }
}
