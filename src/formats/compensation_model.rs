//! MODEL.ron, the file `poselab compensation fit` writes and `apply` reads
//! (FORMATS.md "Reference-instrument calibration tables"): the format
//! version, the model's name, the seed it was fitted with and one fitted
//! model per axis — the range it is valid on, the spline's knot vector and
//! coefficients (or the polynomial's), the echo state network's every
//! weight, and the fit statistics. Numbers are written in shortest
//! round-trip form, so a model read back compensates bit for bit as the
//! one written.
//!
//! Refused on reading, with the file and RON's line:column: text that is
//! not this structure, a format version other than 1, two models of one
//! axis, and parts that do not fit together (a knot vector and coefficient
//! counts that disagree, weights of the wrong size, a non-finite number).

use serde::{Deserialize, Serialize};

use super::FormatError;
use crate::pipeline::compensation::{Axis, AxisModel, ModelKind};

/// The version this build writes and reads.
pub const MODEL_FORMAT: u32 = 1;

/// The contents of a MODEL.ron.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// Format version (1).
    pub format: u32,
    /// The model fitted to every axis.
    pub model: ModelKind,
    /// The seed it was fitted with.
    pub seed: u64,
    /// One model per axis.
    pub axes: Vec<AxisModel>,
}

impl ModelFile {
    /// The model of an axis.
    pub fn axis(&self, axis: Axis) -> Option<&AxisModel> {
        self.axes.iter().find(|m| m.axis == axis)
    }
}

/// Parses and checks a MODEL.ron.
pub fn parse_model(text: &str, file: &str) -> Result<ModelFile, FormatError> {
    let model: ModelFile = ron::from_str(text).map_err(|e| {
        let line = e.position.line as u64;
        let column = e.position.col as u64;
        FormatError::at_column(file, line.max(1), column.max(1), e.code.to_string())
    })?;
    if model.format != MODEL_FORMAT {
        return Err(FormatError::at(
            file,
            None,
            Some("format"),
            format!(
                "format {} is not supported (this poselab reads {MODEL_FORMAT})",
                model.format
            ),
        ));
    }
    for (k, m) in model.axes.iter().enumerate() {
        if model.axes[..k].iter().any(|o| o.axis == m.axis) {
            return Err(FormatError::at(
                file,
                None,
                Some(&format!("axes[{k}]")),
                format!("a second model of axis {}", m.axis),
            ));
        }
        m.check()
            .map_err(|e| FormatError::at(file, None, Some(&format!("axes[{k}]")), e.to_string()))?;
    }
    Ok(model)
}

/// Writes a MODEL.ron.
pub fn write_model(model: &ModelFile) -> Result<String, ron::Error> {
    ron::ser::to_string_pretty(model, ron::ser::PrettyConfig::default())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::compensation::{
        apply_axis, fit_axis, AxisTable, CalibrationSample, Direction, MeasuredSample,
    };

    fn table() -> AxisTable {
        let mut samples = Vec::new();
        for run in 1..=3 {
            for k in 0..12u32 {
                let x = -30.0 + 5.0 * k as f64;
                samples.push(CalibrationSample {
                    run,
                    step: k + 1,
                    direction: Direction::Forward,
                    reference: x,
                    measured: x + 1e-3 * (x / 9.0).sin() + 1e-5 * run as f64,
                });
            }
        }
        AxisTable {
            axis: Axis::Z,
            samples,
        }
    }

    #[test]
    fn a_written_model_reads_back_and_compensates_identically() {
        let m = fit_axis(&table(), ModelKind::CsfPpsoEsn, 4).unwrap();
        let file = ModelFile {
            format: 1,
            model: ModelKind::CsfPpsoEsn,
            seed: 4,
            axes: vec![m],
        };
        let text = write_model(&file).unwrap();
        let back = parse_model(&text, "m.ron").unwrap();
        assert_eq!(back, file);
        let meas: Vec<MeasuredSample> = (0..10)
            .map(|k| MeasuredSample {
                run: 1,
                step: k + 1,
                measured: -27.5 + 5.5 * k as f64,
            })
            .collect();
        assert_eq!(
            apply_axis(&back.axes[0], &meas).unwrap(),
            apply_axis(&file.axes[0], &meas).unwrap()
        );
    }

    #[test]
    fn broken_models_are_refused_with_the_place() {
        let e = parse_model("(format: 1, model: Csf,\n seed: x)", "m.ron").unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
        let m = fit_axis(&table(), ModelKind::Csf, 1).unwrap();
        let mut file = ModelFile {
            format: 2,
            model: ModelKind::Csf,
            seed: 1,
            axes: vec![m.clone()],
        };
        let e = parse_model(&write_model(&file).unwrap(), "m.ron").unwrap_err();
        assert!(e.to_string().contains("format 2 is not supported"), "{e}");
        file.format = 1;
        file.axes.push(m.clone());
        let e = parse_model(&write_model(&file).unwrap(), "m.ron").unwrap_err();
        assert!(e.to_string().contains("a second model of axis z"), "{e}");
        file.axes.pop();
        if let crate::pipeline::compensation::Correction::Spline(s) = &mut file.axes[0].correction {
            s.mean.pop();
        }
        let e = parse_model(&write_model(&file).unwrap(), "m.ron").unwrap_err();
        assert!(e.to_string().contains("axes[0]"), "{e}");
    }
}
