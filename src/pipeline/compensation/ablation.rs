//! The held-out ablation that decides the default model (issue 16): every
//! model is fitted on calibration runs and judged on runs it has not seen —
//! new positions between the calibration steps, and a run in random order
//! (so that what a model learnt from the order of a sweep is tested on an
//! order it never saw).
//!
//! For each model the held-out error after compensation is
//! `compensated − reference`; "raw" is `measured − reference`. Reported per
//! axis: the largest |error| and the RMS. The caller (a test on tables of
//! known generating model, the virtual-rig session of the README) compares
//! them with the floor the true error model leaves: its noise and drift,
//! which no model of the position, the direction or the sequence can
//! predict.

use super::{
    apply_axis, fit_axis, max_abs, rms, AxisTable, CompensationError, MeasuredSample, ModelKind,
};

/// One line of the ablation table.
#[derive(Debug, Clone, PartialEq)]
pub struct AblationLine {
    /// The model (`None`: raw, uncompensated).
    pub model: Option<ModelKind>,
    /// Largest |held-out error|.
    pub max_abs: f64,
    /// RMS of the held-out errors.
    pub rms: f64,
}

impl AblationLine {
    /// The model's name ("raw" for none).
    pub fn name(&self) -> &'static str {
        self.model.map_or("raw", ModelKind::name)
    }
}

/// The held-out errors of `kind` fitted on `train` (same axis as `held`).
pub fn held_out_errors(
    train: &AxisTable,
    held: &AxisTable,
    kind: ModelKind,
    seed: u64,
) -> Result<Vec<f64>, CompensationError> {
    let model = fit_axis(train, kind, seed)?;
    let samples: Vec<MeasuredSample> = held
        .samples
        .iter()
        .map(|s| MeasuredSample {
            run: s.run,
            step: s.step,
            measured: s.measured,
        })
        .collect();
    let compensated = apply_axis(&model, &samples)?;
    Ok(compensated
        .iter()
        .zip(&held.samples)
        .map(|(c, s)| c - s.reference)
        .collect())
}

/// The ablation of every model on one axis (raw first).
pub fn ablation(
    train: &AxisTable,
    held: &AxisTable,
    seed: u64,
) -> Result<Vec<AblationLine>, CompensationError> {
    let raw: Vec<f64> = held.samples.iter().map(|s| s.error()).collect();
    let mut lines = vec![AblationLine {
        model: None,
        max_abs: max_abs(&raw),
        rms: rms(&raw),
    }];
    for kind in [
        ModelKind::Polynomial,
        ModelKind::SmoothingSpline,
        ModelKind::Csf,
        ModelKind::CsfPpso,
        ModelKind::CsfPpsoEsn,
    ] {
        let e = held_out_errors(train, held, kind, seed)?;
        lines.push(AblationLine {
            model: Some(kind),
            max_abs: max_abs(&e),
            rms: rms(&e),
        });
    }
    Ok(lines)
}

#[cfg(test)]
mod tests;
