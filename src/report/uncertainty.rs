//! The uncertainty budget of one reported quantity (GUM, JCGM 100:2008).
//!
//! # Model (GUM §5, §6, Annex G)
//!
//! The quantity is Y = f(X_1, …, X_N) with uncorrelated inputs. Each input
//! X_i has a standard uncertainty u(x_i): type A from the scatter of
//! repeated observations (a standard deviation of a mean, ν_i = n − 1),
//! or type B from other information — a stated expanded uncertainty U
//! with its k (normal, u = U/k), a half-width a (rectangular, u = a/√3;
//! triangular, a/√6; U-shaped, a/√2). Its contribution to the result is
//! u_i(y) = |c_i| u(x_i) with the sensitivity coefficient c_i = ∂f/∂x_i.
//!
//! - combined: u_c(y) = √(Σ u_i(y)²) (GUM eq. 10 without correlations);
//! - effective degrees of freedom (Welch–Satterthwaite, GUM eq. G.2b):
//!   ν_eff = u_c⁴ / Σ (u_i⁴ / ν_i), a term with ν_i = ∞ adding nothing,
//!   ν_eff = ∞ when every ν_i is;
//! - coverage factor k = t_95.45(⌊ν_eff⌋) ([`super::coverage_factor`]);
//! - expanded uncertainty U = k u_c, stated with k.
//!
//! Every number of the table is kept, so the certificate prints exactly
//! what was combined (source, type, distribution, divisor, u, c, u_i, ν).

use serde::{Deserialize, Serialize};

use super::coverage_factor::coverage_factor;
use super::ReportError;

/// How an input's standard uncertainty was evaluated (GUM §4.2, §4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Evaluation {
    /// Type A: statistics of repeated observations.
    A,
    /// Type B: other information (certificates, specifications).
    B,
}

/// The distribution assumed for an input, which fixes the divisor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Distribution {
    /// Normal, quoted as an expanded uncertainty with coverage factor k
    /// (divisor k; a standard deviation is quoted with k = 1).
    Normal {
        /// The coverage factor the value was quoted with.
        k: f64,
    },
    /// Rectangular, quoted as its half-width (divisor √3).
    Rectangular,
    /// Triangular, quoted as its half-width (divisor √6).
    Triangular,
    /// U-shaped (arcsine), quoted as its half-width (divisor √2).
    UShaped,
}

impl Distribution {
    /// The divisor from the quoted value to the standard uncertainty.
    pub fn divisor(self) -> f64 {
        match self {
            Distribution::Normal { k } => k,
            Distribution::Rectangular => 3f64.sqrt(),
            Distribution::Triangular => 6f64.sqrt(),
            Distribution::UShaped => 2f64.sqrt(),
        }
    }

    /// Its name in the budget table.
    pub fn label(self) -> &'static str {
        match self {
            Distribution::Normal { .. } => "normal",
            Distribution::Rectangular => "rectangular",
            Distribution::Triangular => "triangular",
            Distribution::UShaped => "U-shaped",
        }
    }
}

/// One input of a budget, as entered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Input {
    /// Where it comes from ("repeatability of the barycentre, 30 cycles").
    pub source: String,
    /// Type A or B.
    pub evaluation: Evaluation,
    /// The assumed distribution.
    pub distribution: Distribution,
    /// The quoted value (U, a half-width or a standard deviation), in the
    /// input's own unit.
    pub quoted: f64,
    /// The input's unit.
    pub unit: String,
    /// ∂f/∂x_i (result unit per input unit).
    pub sensitivity: f64,
    /// Degrees of freedom of u(x_i); `None` for infinite.
    pub dof: Option<f64>,
}

/// One row of a budget with the numbers derived from its input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contribution {
    /// The input as entered.
    pub input: Input,
    /// u(x_i) = quoted / divisor.
    pub standard_uncertainty: f64,
    /// u_i(y) = |c_i| u(x_i), in the result's unit.
    pub contribution: f64,
}

/// The budget of one reported quantity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// The quantity ("AP of P1").
    pub quantity: String,
    /// The value it is the uncertainty of.
    pub value: f64,
    /// The result's unit.
    pub unit: String,
    /// The rows.
    pub contributions: Vec<Contribution>,
    /// u_c(y).
    pub combined: f64,
    /// ν_eff by Welch–Satterthwaite; `None` for infinite.
    pub effective_dof: Option<f64>,
    /// k = t_95.45(⌊ν_eff⌋).
    pub coverage_factor: f64,
    /// U = k u_c.
    pub expanded: f64,
}

/// Combines `inputs` into the budget of `quantity` (its `value` in `unit`).
pub fn combine(
    quantity: &str,
    value: f64,
    unit: &str,
    inputs: Vec<Input>,
) -> Result<Budget, ReportError> {
    if inputs.is_empty() {
        return Err(ReportError::Budget(format!(
            "{quantity}: a budget needs at least one input"
        )));
    }
    let mut contributions = Vec::with_capacity(inputs.len());
    for input in inputs {
        let divisor = input.distribution.divisor();
        let bad_dof = input.dof.is_some_and(|d| d <= 0.0 || d.is_nan());
        let valid = input.quoted.is_finite()
            && input.quoted >= 0.0
            && divisor.is_finite()
            && divisor > 0.0
            && input.sensitivity.is_finite()
            && !bad_dof;
        if !valid {
            return Err(ReportError::Budget(format!(
                "{quantity}: input \"{}\" has a quoted value {}, divisor {divisor}, sensitivity {} and dof {:?}: each must be finite, the value ≥ 0, the divisor and dof > 0",
                input.source, input.quoted, input.sensitivity, input.dof
            )));
        }
        let standard_uncertainty = input.quoted / divisor;
        let contribution = input.sensitivity.abs() * standard_uncertainty;
        contributions.push(Contribution {
            input,
            standard_uncertainty,
            contribution,
        });
    }
    let combined = contributions
        .iter()
        .map(|c| c.contribution * c.contribution)
        .sum::<f64>()
        .sqrt();
    let denominator: f64 = contributions
        .iter()
        .filter_map(|c| c.input.dof.map(|nu| c.contribution.powi(4) / nu))
        .sum();
    let effective_dof = if denominator > 0.0 {
        Some(combined.powi(4) / denominator)
    } else {
        None
    };
    if combined == 0.0 {
        return Err(ReportError::Budget(format!(
            "{quantity}: every contribution is zero; an uncertainty of zero is not a measurement result"
        )));
    }
    let k = coverage_factor(effective_dof)?;
    Ok(Budget {
        quantity: quantity.to_string(),
        value,
        unit: unit.to_string(),
        contributions,
        combined,
        effective_dof,
        coverage_factor: k,
        expanded: k * combined,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(source: &str, quoted: f64, distribution: Distribution, dof: Option<f64>) -> Input {
        Input {
            source: source.into(),
            evaluation: Evaluation::B,
            distribution,
            quoted,
            unit: "nm".into(),
            sensitivity: 1.0,
            dof,
        }
    }

    /// GUM H.1 (calibration of an end gauge), Table H.1: the contributions
    /// u_i(l) in nm with their degrees of freedom; the GUM gives
    /// u_c(l) = 32 nm and ν_eff(l) = 16 (16.7 before truncation).
    #[test]
    fn the_gum_end_gauge_example_h1_is_reproduced() {
        let normal = Distribution::Normal { k: 1.0 };
        let inputs = vec![
            input("calibration of the standard", 25.0, normal, Some(18.0)),
            input("measured difference", 9.7, normal, Some(25.6)),
            input("thermal expansion coefficient", 0.0, normal, None),
            input("temperature of the bed", 0.0, normal, None),
            input(
                "difference in expansion coefficients",
                2.9,
                normal,
                Some(50.0),
            ),
            input("difference in temperatures", 16.6, normal, Some(2.0)),
        ];
        let b = combine("l", 50_000_838.0, "nm", inputs).unwrap();
        // Hand computation: √(25² + 9.7² + 2.9² + 16.6²) = √1003.06 = 31.671 nm;
        // ν_eff = 31.671⁴ / (25⁴/18 + 9.7⁴/25.6 + 2.9⁴/50 + 16.6⁴/2) = 16.76.
        assert!((b.combined - 31.671).abs() < 5e-4, "u_c = {}", b.combined);
        let nu = b.effective_dof.unwrap();
        assert!((nu - 16.76).abs() < 0.01, "ν_eff = {nu}");
        assert_eq!(nu.floor(), 16.0, "GUM H.1.6: ν_eff(l) = 16");
        // t_95.45(16) = 2.17 (between Table G.2's 2.18 at 15 and 2.13 at 20).
        assert!(
            (b.coverage_factor - 2.169).abs() < 0.002,
            "k = {}",
            b.coverage_factor
        );
        assert!((b.expanded - b.coverage_factor * b.combined).abs() < 1e-12);
    }

    #[test]
    fn divisors_follow_the_distributions_and_infinite_dof_give_k_2() {
        let inputs = vec![
            input("certificate", 0.016, Distribution::Normal { k: 2.0 }, None),
            input("resolution", 0.01, Distribution::Rectangular, None),
            input("triangular", 0.006, Distribution::Triangular, None),
            input("U-shaped", 0.002, Distribution::UShaped, None),
        ];
        let b = combine("x", 1.0, "mm", inputs).unwrap();
        let u: Vec<f64> = b
            .contributions
            .iter()
            .map(|c| c.standard_uncertainty)
            .collect();
        let expected = [
            0.008,
            0.01 / 3f64.sqrt(),
            0.006 / 6f64.sqrt(),
            0.002 / 2f64.sqrt(),
        ];
        for (got, want) in u.iter().zip(expected) {
            assert!((got - want).abs() < 1e-15, "{got} vs {want}");
        }
        assert_eq!(b.effective_dof, None);
        assert_eq!(b.coverage_factor, 2.0);
        let uc = expected.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((b.expanded - 2.0 * uc).abs() < 1e-15);
    }

    #[test]
    fn the_sensitivity_scales_the_contribution() {
        let mut i = input("S_l", 0.004, Distribution::Normal { k: 1.0 }, Some(29.0));
        i.sensitivity = -3.0;
        let b = combine("RP", 0.02, "mm", vec![i]).unwrap();
        assert!((b.contributions[0].contribution - 0.012).abs() < 1e-15);
        assert!(
            (b.effective_dof.unwrap() - 29.0).abs() < 1e-9,
            "one input keeps its dof"
        );
    }

    #[test]
    fn bad_inputs_are_refused() {
        let ok = input("a", 1.0, Distribution::Normal { k: 2.0 }, None);
        assert!(combine("q", 1.0, "mm", vec![]).is_err());
        for bad in [
            Input {
                quoted: f64::NAN,
                ..ok.clone()
            },
            Input {
                quoted: -1.0,
                ..ok.clone()
            },
            Input {
                distribution: Distribution::Normal { k: 0.0 },
                ..ok.clone()
            },
            Input {
                sensitivity: f64::INFINITY,
                ..ok.clone()
            },
            Input {
                dof: Some(0.0),
                ..ok.clone()
            },
            Input {
                quoted: 0.0,
                ..ok.clone()
            },
        ] {
            assert!(
                matches!(
                    combine("q", 1.0, "mm", vec![bad.clone()]),
                    Err(ReportError::Budget(_))
                ),
                "{bad:?}"
            );
        }
    }
}
