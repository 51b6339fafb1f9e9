//! Figures of one axis's correction response, as the tuning panel shows
//! them beside the plot (seed 001 Figs 17–18).
//!
//! The loop regulates the error e(t) from its start e₀ to zero; the
//! response is the fraction corrected, y(t) = 1 − e(t)/e₀, sampled at the
//! measurements (t_k, e_k) with the outputs u_k.
//!
//! - rise time: from y = 0.1 to y = 0.9, each crossing interpolated
//!   linearly between the samples around it;
//! - overshoot: the largest excursion past zero against the start,
//!   max(0, −e_k/e₀) in %;
//! - settling time: the time of the first sample from which every later
//!   |e_k| is below the tolerance (`None` if the run ends outside it);
//! - steady-state error: the RMS of e_k over the last quarter of the run
//!   (at least one sample): the floor of the scatter and the noise;
//! - control effort: Σ |u_k|, the total motion commanded on the axis
//!   (mm or deg; a direct correction costs |e₀|).

use serde::Serialize;

use super::{positive, CorrectionError};

/// The figures of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisFigures {
    /// The start error e₀ (mm or deg).
    pub start: f64,
    /// 10–90 % rise time (s), if the response got to 90 %.
    pub rise_time_s: Option<f64>,
    /// Overshoot past zero (% of the start).
    pub overshoot_pct: f64,
    /// Time from which the error stays within the tolerance (s).
    pub settling_time_s: Option<f64>,
    /// RMS error over the last quarter (mm or deg).
    pub steady_state_error: f64,
    /// Σ |u_k| (mm or deg).
    pub control_effort: f64,
}

/// The figures of one axis from the samples `t_s`, `error`, `output` (one
/// per measurement, the output the one commanded after it; an output may
/// be missing at the end) with `tolerance` (same unit).
pub fn step_figures(
    t_s: &[f64],
    error: &[f64],
    output: &[f64],
    tolerance: f64,
) -> Result<AxisFigures, CorrectionError> {
    positive("tolerance", tolerance)?;
    let n = error.len();
    if n < 2 || t_s.len() != n || output.len() > n {
        return Err(CorrectionError::TooFewSamples {
            what: "step response (times, errors and at most as many outputs)",
            found: n.min(t_s.len()),
            needed: 2,
        });
    }
    if t_s
        .iter()
        .chain(error)
        .chain(output)
        .any(|v| !v.is_finite())
    {
        return Err(CorrectionError::NotFinite("step response sample"));
    }
    if t_s.windows(2).any(|w| w[1] <= w[0]) {
        return Err(CorrectionError::BadSetting {
            name: "sample times",
            value: f64::NAN,
            expected: "strictly increasing",
        });
    }
    let start = error[0];
    let crossing = |level: f64| -> Option<f64> {
        if start == 0.0 {
            return None;
        }
        let y = |k: usize| 1.0 - error[k] / start;
        (1..n).find(|&k| y(k) >= level).map(|k| {
            let (y0, y1) = (y(k - 1), y(k));
            if y0 >= level {
                t_s[k - 1]
            } else {
                t_s[k - 1] + (level - y0) / (y1 - y0) * (t_s[k] - t_s[k - 1])
            }
        })
    };
    let rise_time_s = match (crossing(0.1), crossing(0.9)) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    let overshoot_pct = if start == 0.0 {
        0.0
    } else {
        error.iter().map(|e| -e / start).fold(0.0, f64::max) * 100.0
    };
    let last_outside = error.iter().rposition(|e| e.abs() >= tolerance);
    let settling_time_s = match last_outside {
        None => Some(t_s[0]),
        Some(k) if k + 1 < n => Some(t_s[k + 1]),
        Some(_) => None,
    }
    .map(|t| t - t_s[0]);
    let tail = &error[n - (n / 4).max(1)..];
    let steady_state_error = (tail.iter().map(|e| e * e).sum::<f64>() / tail.len() as f64).sqrt();
    Ok(AxisFigures {
        start,
        rise_time_s,
        overshoot_pct,
        settling_time_s,
        steady_state_error,
        control_effort: output.iter().map(|u| u.abs()).sum(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn a_geometric_decay_has_its_analytic_figures() {
        // e_k = 0.4^k every 0.1 s: y crosses 0.1 in the first interval and
        // 0.9 between k = 2 (0.84) and k = 3 (0.936).
        let t: Vec<f64> = (0..12).map(|k| 0.1 * k as f64).collect();
        let e: Vec<f64> = (0..12).map(|k| 0.4f64.powi(k)).collect();
        let u: Vec<f64> = e.iter().map(|e| 0.6 * e).collect();
        let f = step_figures(&t, &e, &u, 0.1).unwrap();
        let t10 = 0.1 / 0.6 * 0.1;
        let t90 = 0.2 + (0.9 - 0.84) / (0.936 - 0.84) * 0.1;
        assert_relative_eq!(f.rise_time_s.unwrap(), t90 - t10, epsilon = 1e-12);
        assert_eq!(f.overshoot_pct, 0.0);
        // 0.4^3 = 0.064 is the first below 0.1.
        assert_relative_eq!(f.settling_time_s.unwrap(), 0.3, epsilon = 1e-12);
        // Σ 0.6·0.4^k ≈ 1 (the whole correction).
        assert_relative_eq!(f.control_effort, 1.0, epsilon = 1e-4);
        assert!(f.steady_state_error < 1e-3);
    }

    #[test]
    fn an_overshoot_and_a_late_excursion_are_seen() {
        let t = [0.0, 0.1, 0.2, 0.3, 0.4];
        let e = [1.0, -0.3, 0.05, 0.12, 0.02];
        let f = step_figures(&t, &e, &[], 0.1).unwrap();
        assert_relative_eq!(f.overshoot_pct, 30.0, epsilon = 1e-12);
        assert_relative_eq!(f.settling_time_s.unwrap(), 0.4, epsilon = 1e-12);
        let never = step_figures(&t, &[1.0, 0.5, 0.3, 0.2, 0.15], &[], 0.1).unwrap();
        assert_eq!(never.settling_time_s, None);
        assert_eq!(never.rise_time_s, None);
    }

    #[test]
    fn bad_series_are_refused() {
        assert!(step_figures(&[0.0], &[1.0], &[], 0.1).is_err());
        assert!(step_figures(&[0.0, 0.1], &[1.0, f64::NAN], &[], 0.1).is_err());
        assert!(step_figures(&[0.0, 0.0], &[1.0, 0.5], &[], 0.1).is_err());
        assert!(step_figures(&[0.0, 0.1], &[1.0, 0.5], &[], 0.0).is_err());
    }
}
