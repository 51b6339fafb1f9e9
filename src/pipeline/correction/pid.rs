//! The seed's 6-axis PID (seed 001 §4.5, eq. 20, Table II) discretised
//! with the measurement's sample time (FORMATS.md "Online pose
//! correction").
//!
//! # Discretisation
//!
//! Eq. 20, u_i(t) = K_p e_i + K_i ∫ e_i dt + K_d de_i/dt, is applied per
//! axis i ∈ (x, y, z, a, b, c) at each measurement k, dt_k the time since
//! the previous one; u_k is the relative motion of one step (mm, deg):
//!
//! - P_k = K_p e_k;
//! - I_k = I_{k−1} + K_i e_k dt_k (backward Euler), held within
//!   ±`integral_limit` and not advanced while the output is saturated in
//!   the direction the increment would push it (anti-windup by clamping —
//!   conditional integration);
//! - D_k = T_f/(T_f + dt_k) · D_{k−1} + K_d/(T_f + dt_k) · (e_k − e_{k−1}):
//!   the derivative K_d s/(T_f s + 1) by backward Euler, on the measured
//!   error (the setpoint is the fixed desired pose, so this is the
//!   derivative on the measurement, and no setpoint change can kick it);
//!   T_f = `derivative_filter_s` (0: unfiltered);
//! - u_k = clamp(P_k + I_k + D_k, ±`output_limit`).
//!
//! Bumpless start: at the first sample the integral and the derivative are
//! zero and e_{−1} = e_0, so the first output is K_p e_0.
//!
//! Units: K_p is dimensionless (mm of motion per mm of error), K_i in 1/s,
//! K_d in s. With dt of the order of 0.1 s, Table II's K_i = 0.05 1/s adds
//! 0.5 % of the error per step and K_d = 0.05 s weighs the last change by
//! K_d/dt ≈ 0.5.

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};

use super::{finite_vector, non_negative, positive, CorrectionError};

/// Gains and limits of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisGains {
    /// Proportional gain (1).
    pub kp: f64,
    /// Integral gain (1/s).
    pub ki: f64,
    /// Derivative gain (s).
    pub kd: f64,
    /// Largest output per step (mm or deg), if limited.
    pub output_limit: Option<f64>,
    /// Largest integral term (mm or deg), if limited.
    pub integral_limit: Option<f64>,
    /// Time constant of the derivative filter (s; 0 = unfiltered).
    pub derivative_filter_s: f64,
}

impl AxisGains {
    /// Plain gains, no limits, no filter.
    pub fn new(kp: f64, ki: f64, kd: f64) -> Self {
        Self {
            kp,
            ki,
            kd,
            output_limit: None,
            integral_limit: None,
            derivative_filter_s: 0.0,
        }
    }

    fn check(&self) -> Result<(), CorrectionError> {
        non_negative("kp", self.kp)?;
        non_negative("ki", self.ki)?;
        non_negative("kd", self.kd)?;
        non_negative("derivative_filter_s", self.derivative_filter_s)?;
        if let Some(l) = self.output_limit {
            positive("output_limit", l)?;
        }
        if let Some(l) = self.integral_limit {
            non_negative("integral_limit", l)?;
        }
        Ok(())
    }
}

/// Gains of the six axes x, y, z, a, b, c.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidGains {
    /// Per axis, FORMATS.md order.
    pub axes: [AxisGains; 6],
}

impl PidGains {
    /// Seed 001 Table II: x, y, z K_p 0.6, K_i 0.05, K_d 0.05; rotations
    /// K_p 0.4, K_i 0.01, K_d 0.05. No limits or filter (the seed states
    /// none; the safety limits still hold on every move).
    pub fn table_ii() -> Self {
        let t = AxisGains::new(0.6, 0.05, 0.05);
        let r = AxisGains::new(0.4, 0.01, 0.05);
        Self {
            axes: [t, t, t, r, r, r],
        }
    }

    /// Checks every axis.
    pub fn check(&self) -> Result<(), CorrectionError> {
        self.axes.iter().try_for_each(AxisGains::check)
    }
}

/// The discrete 6-axis PID with its state.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid6 {
    gains: PidGains,
    integral: Vector6<f64>,
    derivative: Vector6<f64>,
    last: Option<Vector6<f64>>,
}

/// One step's terms, for plots and records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidOutput {
    /// The relative motion of this step (mm, deg), limited.
    pub output: Vector6<f64>,
    /// Which axes hit their output limit.
    pub saturated: [bool; 6],
}

impl Pid6 {
    /// A controller with `gains`, at rest.
    pub fn new(gains: PidGains) -> Result<Self, CorrectionError> {
        gains.check()?;
        Ok(Self {
            gains,
            integral: Vector6::zeros(),
            derivative: Vector6::zeros(),
            last: None,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PidGains {
        &self.gains
    }

    /// The integral terms (mm, deg).
    pub fn integral(&self) -> Vector6<f64> {
        self.integral
    }

    /// One sample: the measured `error` (mm, deg) after `dt_s` since the
    /// previous sample (ignored at the first).
    pub fn update(
        &mut self,
        error: &Vector6<f64>,
        dt_s: f64,
    ) -> Result<PidOutput, CorrectionError> {
        finite_vector("error", error)?;
        let first = self.last.is_none();
        if !first {
            positive("dt_s", dt_s)?;
        }
        let previous = self.last.unwrap_or(*error);
        let mut output = Vector6::zeros();
        let mut saturated = [false; 6];
        for i in 0..6 {
            let g = &self.gains.axes[i];
            let e = error[i];
            let p = g.kp * e;
            if !first {
                let tf = g.derivative_filter_s;
                self.derivative[i] =
                    tf / (tf + dt_s) * self.derivative[i] + g.kd / (tf + dt_s) * (e - previous[i]);
            }
            let mut integral = self.integral[i];
            if !first {
                integral += g.ki * e * dt_s;
            }
            if let Some(limit) = g.integral_limit {
                integral = integral.clamp(-limit, limit);
            }
            let unlimited = p + integral + self.derivative[i];
            let limited = match g.output_limit {
                Some(limit) => unlimited.clamp(-limit, limit),
                None => unlimited,
            };
            saturated[i] = limited != unlimited;
            // Conditional integration: keep the integral when the output is
            // saturated and the increment would drive it further.
            let increment = integral - self.integral[i];
            if !(saturated[i] && increment * unlimited > 0.0) {
                self.integral[i] = integral;
            }
            output[i] = match g.output_limit {
                Some(limit) => (p + self.integral[i] + self.derivative[i]).clamp(-limit, limit),
                None => p + self.integral[i] + self.derivative[i],
            };
        }
        self.last = Some(*error);
        Ok(PidOutput { output, saturated })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn axis(e: f64) -> Vector6<f64> {
        Vector6::new(e, 0.0, 0.0, 0.0, 0.0, 0.0)
    }

    #[test]
    fn the_first_output_is_proportional_only() {
        let mut pid = Pid6::new(PidGains::table_ii()).unwrap();
        let e = Vector6::new(1.0, -0.5, 0.2, 1.0, -1.0, 0.3);
        let u = pid.update(&e, f64::NAN).unwrap().output;
        let expected = Vector6::new(0.6, -0.3, 0.12, 0.4, -0.4, 0.12);
        assert_relative_eq!(u, expected, epsilon = 1e-12);
    }

    #[test]
    fn the_terms_follow_the_discretised_eq_20() {
        let g = AxisGains::new(0.6, 0.05, 0.05);
        let mut pid = Pid6::new(PidGains { axes: [g; 6] }).unwrap();
        pid.update(&axis(1.0), 0.1).unwrap();
        let u = pid.update(&axis(0.4), 0.1).unwrap().output[0];
        // P 0.24, I 0.05·0.4·0.1 = 0.002, D 0.05/0.1·(0.4 − 1) = −0.3.
        assert_relative_eq!(u, 0.24 + 0.002 - 0.3, epsilon = 1e-12);
        // With a filter of 0.1 s the derivative is halved at dt = 0.1 s.
        let mut filtered = Pid6::new(PidGains {
            axes: [AxisGains {
                derivative_filter_s: 0.1,
                ..g
            }; 6],
        })
        .unwrap();
        filtered.update(&axis(1.0), 0.1).unwrap();
        let uf = filtered.update(&axis(0.4), 0.1).unwrap().output[0];
        assert_relative_eq!(uf, 0.24 + 0.002 - 0.15, epsilon = 1e-12);
    }

    #[test]
    fn the_integral_does_not_wind_up_against_the_output_limit() {
        let g = AxisGains {
            output_limit: Some(0.2),
            ..AxisGains::new(0.5, 1.0, 0.0)
        };
        let mut pid = Pid6::new(PidGains { axes: [g; 6] }).unwrap();
        for _ in 0..50 {
            let out = pid.update(&axis(2.0), 0.1).unwrap();
            assert_relative_eq!(out.output[0], 0.2, epsilon = 1e-12);
            assert!(out.saturated[0]);
        }
        // Saturated from the first sample: the integral never grew.
        assert_relative_eq!(pid.integral()[0], 0.0, epsilon = 1e-12);
        // Once the error reverses the output follows at once.
        let u = pid.update(&axis(-0.2), 0.1).unwrap().output[0];
        assert!(u < 0.0, "{u}");
    }

    #[test]
    fn the_integral_limit_holds() {
        let g = AxisGains {
            integral_limit: Some(0.05),
            ..AxisGains::new(0.0, 1.0, 0.0)
        };
        let mut pid = Pid6::new(PidGains { axes: [g; 6] }).unwrap();
        for _ in 0..20 {
            pid.update(&axis(1.0), 0.1).unwrap();
        }
        assert_relative_eq!(pid.integral()[0], 0.05, epsilon = 1e-12);
    }

    #[test]
    fn bad_gains_and_samples_are_refused() {
        let mut g = PidGains::table_ii();
        g.axes[2].kp = -1.0;
        assert!(Pid6::new(g).is_err());
        g.axes[2].kp = f64::NAN;
        assert!(Pid6::new(g).is_err());
        let mut pid = Pid6::new(PidGains::table_ii()).unwrap();
        pid.update(&axis(1.0), 0.1).unwrap();
        assert!(pid.update(&axis(1.0), 0.0).is_err());
        assert!(pid.update(&Vector6::from_element(f64::NAN), 0.1).is_err());
    }
}
