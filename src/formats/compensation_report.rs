//! The outputs of `poselab compensation fit|apply` (FORMATS.md
//! "Reference-instrument calibration tables").
//!
//! `fit`, JSON: `format` (1), `model`, `axes` (each: `axis`, `unit`, `n`,
//! `range` [min, max], `raw_max_abs`, `fit_rms`, `cv_rms`, `fit_max_abs`,
//! `knots` (interior knots; empty for a polynomial), `esn` ({`reservoir`,
//! `spectral_radius`, `leak_rate`, `input_scaling`, `washout`, `ridge`} or
//! null), then `downweighted_lines`, the table lines the robust fit
//! down-weighted), `elapsed_ms`. CSV: one row per axis, [`FIT_CSV_HEADER`].
//!
//! `apply`, JSON: `format` (1), `rows` (each: `axis`, `run`, `step`,
//! `measured`, `compensated`) in the input's row order. CSV:
//! [`APPLY_CSV_HEADER`].

use serde::Serialize;

use crate::pipeline::compensation::{Axis, AxisModel, ModelKind};

/// Header of the `fit` CSV.
pub const FIT_CSV_HEADER: &str =
    "axis,unit,n,range_min,range_max,raw_max_abs,fit_rms,cv_rms,fit_max_abs,knots,esn_reservoir";
/// Header of the `apply` CSV.
pub const APPLY_CSV_HEADER: &str = "axis,run,step,measured,compensated";

#[derive(Serialize)]
struct EsnJson {
    reservoir: usize,
    spectral_radius: f64,
    leak_rate: f64,
    input_scaling: f64,
    washout: usize,
    ridge: f64,
}

#[derive(Serialize)]
struct AxisJson<'a> {
    axis: &'a str,
    unit: &'a str,
    n: usize,
    range: [f64; 2],
    raw_max_abs: f64,
    fit_rms: f64,
    cv_rms: f64,
    fit_max_abs: f64,
    knots: Vec<f64>,
    esn: Option<EsnJson>,
    downweighted_lines: Vec<u64>,
}

#[derive(Serialize)]
struct FitJson<'a> {
    format: u32,
    model: &'a str,
    axes: Vec<AxisJson<'a>>,
    elapsed_ms: f64,
}

/// One fitted axis with the file lines of its down-weighted rows.
pub struct FittedAxis<'a> {
    /// The model.
    pub model: &'a AxisModel,
    /// Lines of the rows the robust fit down-weighted.
    pub downweighted_lines: Vec<u64>,
}

/// The `fit` JSON document.
pub fn fit_json(
    kind: ModelKind,
    axes: &[FittedAxis<'_>],
    elapsed_ms: f64,
) -> Result<String, serde_json::Error> {
    let doc = FitJson {
        format: 1,
        model: kind.name(),
        axes: axes
            .iter()
            .map(|a| {
                let m = a.model;
                AxisJson {
                    axis: m.axis.name(),
                    unit: m.axis.unit(),
                    n: m.summary.n,
                    range: m.range,
                    raw_max_abs: m.summary.raw_max_abs,
                    fit_rms: m.summary.fit_rms,
                    cv_rms: m.summary.cv_rms,
                    fit_max_abs: m.summary.fit_max_abs,
                    knots: m.interior_knots(),
                    esn: m.esn.as_ref().map(|e| EsnJson {
                        reservoir: e.reservoir,
                        spectral_radius: e.spectral_radius,
                        leak_rate: e.leak_rate,
                        input_scaling: e.input_scaling,
                        washout: e.washout,
                        ridge: e.ridge,
                    }),
                    downweighted_lines: a.downweighted_lines.clone(),
                }
            })
            .collect(),
        elapsed_ms,
    };
    serde_json::to_string(&doc)
}

/// The `fit` CSV (one row per axis).
pub fn fit_csv(axes: &[FittedAxis<'_>]) -> String {
    let mut out = format!("{FIT_CSV_HEADER}\n");
    for a in axes {
        let m = a.model;
        let s = &m.summary;
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            m.axis.name(),
            m.axis.unit(),
            s.n,
            m.range[0],
            m.range[1],
            s.raw_max_abs,
            s.fit_rms,
            s.cv_rms,
            s.fit_max_abs,
            m.interior_knots().len(),
            m.esn
                .as_ref()
                .map_or(String::new(), |e| e.reservoir.to_string())
        ));
    }
    out
}

/// One compensated row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompensatedRow {
    /// The axis (its file name).
    #[serde(serialize_with = "axis_name")]
    pub axis: Axis,
    /// Run.
    pub run: u32,
    /// Step.
    pub step: u32,
    /// The reading.
    pub measured: f64,
    /// The reading with the modelled error removed.
    pub compensated: f64,
}

fn axis_name<S: serde::Serializer>(axis: &Axis, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(axis.name())
}

#[derive(Serialize)]
struct ApplyJson<'a> {
    format: u32,
    rows: &'a [CompensatedRow],
}

/// The `apply` JSON document.
pub fn apply_json(rows: &[CompensatedRow]) -> Result<String, serde_json::Error> {
    serde_json::to_string(&ApplyJson { format: 1, rows })
}

/// The `apply` CSV.
pub fn apply_csv(rows: &[CompensatedRow]) -> String {
    let mut out = format!("{APPLY_CSV_HEADER}\n");
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{}\n",
            r.axis.name(),
            r.run,
            r.step,
            r.measured,
            r.compensated
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_outputs_follow_the_contract() {
        let rows = [CompensatedRow {
            axis: Axis::X,
            run: 1,
            step: 1,
            measured: 12.3461,
            compensated: 12.3012,
        }];
        assert_eq!(
            apply_json(&rows).unwrap(),
            r#"{"format":1,"rows":[{"axis":"x","run":1,"step":1,"measured":12.3461,"compensated":12.3012}]}"#
        );
        assert_eq!(
            apply_csv(&rows),
            "axis,run,step,measured,compensated\nx,1,1,12.3461,12.3012\n"
        );
    }
}
