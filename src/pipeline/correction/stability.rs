//! Whether given gains are stable on a fitted plant, before a robot moves:
//! the spectral radius of the sampled closed loop (the tuning panel's
//! warning, and the loop's refusal of gains that would run away).
//!
//! # Model
//!
//! The loop of [`super::plant_fit::PlantModel`] sampled every dt with the
//! PID of [`super::pid`], without limits (a saturating loop is at best as
//! stable as its linear part). With a = e^{−dt/τ}, c = e^{θ'/τ}, the dead
//! time split into d = ⌊θ/dt⌋ whole samples and θ' = θ − d·dt, the state
//! at a sample is the integrated motion Y, the lag residue s, the d
//! commands still in transit, the integral I, the derivative D and the
//! previous error. One sample maps it linearly:
//!
//! e = −Y + s;  I ← I + K_i e dt;  D ← βD + κ(e − e_prev);
//! u = K_p e + I + D;  v = the command leaving the transit line (u if d = 0);
//! Y ← Y + G v;  s ← a (s + G c v);  e_prev ← e
//!
//! (β = T_f/(T_f + dt), κ = K_d/(T_f + dt)). Then e at the next sample
//! carries −G v (1 − c a), the response h(dt) of the fitted model, and
//! −G v (1 − c a^m) after m samples. The loop is stable when every
//! eigenvalue of that map is inside the unit circle; the spectral radius ρ
//! is the factor by which the slowest mode shrinks per sample (the error
//! halves every ln 2 / −ln ρ samples).

use nalgebra::DMatrix;
use serde::Serialize;

use super::pid::AxisGains;
use super::plant_fit::PlantModel;
use super::{positive, CorrectionError};

/// The verdict on one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stability {
    /// Largest |eigenvalue| of the sampled closed loop.
    pub spectral_radius: f64,
    /// ρ < 1.
    pub stable: bool,
}

/// The spectral radius of `gains` on `model` sampled every `dt_s`.
pub fn closed_loop_spectral_radius(
    model: &PlantModel,
    gains: &AxisGains,
    dt_s: f64,
) -> Result<Stability, CorrectionError> {
    model.check()?;
    positive("dt_s", dt_s)?;
    crate::pipeline::correction::PidGains { axes: [*gains; 6] }.check()?;
    let d = (model.dead_time_s / dt_s).floor() as usize;
    if d > 50 {
        return Err(CorrectionError::BadSetting {
            name: "dead time",
            value: model.dead_time_s,
            expected: "at most 50 sample times",
        });
    }
    let theta_rest = model.dead_time_s - d as f64 * dt_s;
    let (a, c) = if model.lag_s > 0.0 {
        (
            (-dt_s / model.lag_s).exp(),
            (theta_rest / model.lag_s).exp(),
        )
    } else {
        (0.0, 0.0)
    };
    let tf = gains.derivative_filter_s;
    let beta = tf / (tf + dt_s);
    let kappa = gains.kd / (tf + dt_s);
    let g = model.gain;
    // State: [Y, s, q_1..q_d, I, D, e_prev].
    let n = 5 + d;
    let (iy, is, iq, ii, id, ie) = (0, 1, 2, 2 + d, 3 + d, 4 + d);
    let step = |x: &[f64]| -> Vec<f64> {
        let e = -x[iy] + x[is];
        // Without integral action the integral state is not part of the
        // loop (it stays 0); kept as a state it would be a pole at 1.
        let integral = if gains.ki == 0.0 {
            0.0
        } else {
            x[ii] + gains.ki * e * dt_s
        };
        let derivative = beta * x[id] + kappa * (e - x[ie]);
        let u = gains.kp * e + integral + derivative;
        let mut y = vec![0.0; n];
        let v = if d == 0 {
            u
        } else {
            for k in 0..d - 1 {
                y[iq + k] = x[iq + k + 1];
            }
            y[iq + d - 1] = u;
            x[iq]
        };
        y[iy] = x[iy] + g * v;
        y[is] = a * (x[is] + g * c * v);
        y[ii] = integral;
        y[id] = derivative;
        y[ie] = e;
        y
    };
    let mut m = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut unit = vec![0.0; n];
        unit[j] = 1.0;
        for (i, v) in step(&unit).into_iter().enumerate() {
            m[(i, j)] = v;
        }
    }
    let spectral_radius = m
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    if !spectral_radius.is_finite() {
        return Err(CorrectionError::NotFinite("closed-loop eigenvalue"));
    }
    Ok(Stability {
        spectral_radius,
        stable: spectral_radius < 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn integrator() -> PlantModel {
        PlantModel {
            gain: 1.0,
            dead_time_s: 0.0,
            lag_s: 0.0,
        }
    }

    #[test]
    fn proportional_control_of_a_sampled_integrator_has_its_known_pole() {
        // e_{k+1} = (1 − K_p) e_k: ρ = |1 − K_p|, unstable beyond K_p = 2.
        for kp in [0.3, 0.6, 1.0, 1.5, 2.5] {
            let s = closed_loop_spectral_radius(&integrator(), &AxisGains::new(kp, 0.0, 0.0), 0.1)
                .unwrap();
            // A double pole at 0 (K_p = 1) comes out at √ε.
            assert_relative_eq!(s.spectral_radius, (1.0 - kp).abs(), epsilon = 1e-7);
            assert_eq!(s.stable, kp < 2.0);
        }
    }

    #[test]
    fn a_whole_sample_of_dead_time_halves_the_stable_gain() {
        // e_{k+1} = e_k − K_p e_{k−1}: z² − z + K_p, stable for K_p < 1.
        let model = PlantModel {
            dead_time_s: 0.1,
            ..integrator()
        };
        let s = closed_loop_spectral_radius(&model, &AxisGains::new(0.9, 0.0, 0.0), 0.1).unwrap();
        assert_relative_eq!(s.spectral_radius, 0.9f64.sqrt(), epsilon = 1e-9);
        let s = closed_loop_spectral_radius(&model, &AxisGains::new(1.1, 0.0, 0.0), 0.1).unwrap();
        assert!(!s.stable);
    }

    #[test]
    fn the_prediction_decays_at_the_spectral_radius() {
        let model = PlantModel {
            gain: 0.95,
            dead_time_s: 0.02,
            lag_s: 0.03,
        };
        let gains = AxisGains::new(0.6, 0.05, 0.05);
        let s = closed_loop_spectral_radius(&model, &gains, 0.1).unwrap();
        assert!(s.stable);
        let e = model.predict(&gains, 0.1, 1.0, 80).unwrap();
        // Over the tail the envelope shrinks by about ρ per sample.
        let late: f64 = e[60..].iter().map(|v| v.abs()).fold(0.0, f64::max);
        let early: f64 = e[40..50].iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(
            late <= early * s.spectral_radius.powi(10) * 2.0 + 1e-15,
            "{early} {late} {s:?}"
        );
        // A derivative gain of 0.5 s at dt = 0.1 s runs away: seen before any move.
        let wild =
            closed_loop_spectral_radius(&model, &AxisGains::new(0.6, 0.05, 0.5), 0.1).unwrap();
        assert!(!wild.stable, "{wild:?}");
        let run = model
            .predict(&AxisGains::new(0.6, 0.05, 0.5), 0.1, 1.0, 60)
            .unwrap();
        assert!(run[59].abs() > 10.0, "{}", run[59]);
    }

    #[test]
    fn bad_models_are_refused() {
        let g = AxisGains::new(0.6, 0.05, 0.05);
        assert!(closed_loop_spectral_radius(
            &PlantModel {
                gain: -1.0,
                ..integrator()
            },
            &g,
            0.1
        )
        .is_err());
        assert!(closed_loop_spectral_radius(&integrator(), &g, 0.0).is_err());
        assert!(closed_loop_spectral_radius(
            &PlantModel {
                dead_time_s: 100.0,
                ..integrator()
            },
            &g,
            0.1
        )
        .is_err());
    }
}
