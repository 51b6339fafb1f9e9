//! What a record kind's builder hands to [`super::build`]: its sections,
//! result rows and budgets, and the reference instruments' type B inputs
//! that every kind's budgets share.

use crate::project::SpecifiedQuantity;

use super::metadata::UsedInstrument;
use super::model::{Field, ResultRow, Section};
use super::uncertainty::{Budget, Distribution, Evaluation, Input};
use super::ReportError;

/// What a kind's builder returns: its sections, rows and budgets.
pub struct KindContent {
    /// "Calibration certificate" or "Test certificate".
    pub title: &'static str,
    /// The item and method lines of the header.
    pub item: Vec<Field>,
    /// Sections, in order.
    pub sections: Vec<Section>,
    /// The rows of the CSV.
    pub results: Vec<ResultRow>,
    /// The budgets.
    pub budgets: Vec<Budget>,
    /// Deviations found by the kind's builder.
    pub deviations: Vec<String>,
    /// The largest RP and AP with their budgets, for a decision rule.
    pub specified: Vec<(SpecifiedQuantity, f64, f64)>,
}

/// The type B inputs of the reference instruments for a quantity in
/// `unit` (`mm` or `deg`): u = U/k from each stated uncertainty in that
/// unit, sensitivity 1. An instrument stating none in the unit is refused.
pub fn instrument_inputs(
    instruments: &[UsedInstrument],
    unit: &str,
) -> Result<Vec<Input>, ReportError> {
    let mut inputs = Vec::new();
    for used in instruments {
        let stated: Vec<_> = used
            .instrument
            .stated
            .iter()
            .filter(|s| s.unit == unit)
            .collect();
        if stated.is_empty() {
            return Err(ReportError::Metadata(vec![format!(
                "certificate.reference_instruments[{}].stated (an uncertainty in {unit})",
                used.index
            )]));
        }
        for s in stated {
            inputs.push(Input {
                source: format!(
                    "{} {}, certificate {} (U = {} {unit}, k = {})",
                    used.instrument.kind,
                    used.instrument.serial,
                    used.instrument.certificate,
                    s.expanded,
                    s.coverage_factor
                ),
                evaluation: Evaluation::B,
                distribution: Distribution::Normal {
                    k: s.coverage_factor,
                },
                quoted: s.expanded,
                unit: unit.to_string(),
                sensitivity: 1.0,
                dof: s.dof,
            });
        }
    }
    Ok(inputs)
}
