//! The content of a hand-eye calibration certificate, from the record.
//!
//! # What is printed
//!
//! X = `T_flange<-target` and Y = `T_meas<-base` (FORMATS.md `handeye`):
//! each translation component with its expanded uncertainty, each
//! orientation as a unit quaternion (w, x, y, z) with the expanded
//! uncertainty of a small rotation about x, y, z applied to it (its value
//! is 0 by definition: the estimate), and the residuals e_m (seed 001's
//! mean relative-motion error), RMS position and rotation.
//!
//! # Uncertainty model
//!
//! t_x = t̂_x + δ_meas: type A, the solver's standard deviation σ from the
//! record (the least-squares covariance), with ν = 6 m − 12 for m stations
//! (six residuals per station, twelve unknowns of X and Y); type B, the
//! reference instruments' stated U/k in mm (c = 1). Rotations likewise
//! with σ in deg and the instruments' angle U/k. A record without σ
//! cannot be certified (`result.*.sigma_mm` is named).

use crate::project::{CalibrationRecord, CalibrationResult, PoseResult};

use super::content::{instrument_inputs, KindContent};
use super::metadata::UsedInstrument;
use super::model::{Align, Column, Content, Field, ResultRow, Section, Table};
use super::uncertainty::{combine, Distribution, Evaluation, Input};
use super::ReportError;

/// The record's measuring system (its `measuring system` setting).
pub fn measuring_system(cal: &CalibrationRecord) -> Option<&str> {
    cal.settings
        .iter()
        .find(|(k, _)| k == "measuring system")
        .map(|(_, v)| v.as_str())
}

/// The record fields a hand-eye certificate needs that `cal` lacks.
pub fn missing_in_calibration(cal: &CalibrationRecord) -> Vec<String> {
    let path = format!("calibrations[{}]", cal.id);
    let mut missing = Vec::new();
    if measuring_system(cal).is_none_or(|s| s.trim().is_empty()) {
        missing.push(format!("{path}.settings.\"measuring system\""));
    }
    if let Some(CalibrationResult::HandEye(h)) = &cal.result {
        for (pose, name) in [
            (&h.flange_from_target, "flange_from_target"),
            (&h.meas_from_base, "meas_from_base"),
        ] {
            if pose.sigma_mm.is_none() {
                missing.push(format!("{path}.result.{name}.sigma_mm"));
            }
            if pose.sigma_deg.is_none() {
                missing.push(format!("{path}.result.{name}.sigma_deg"));
            }
        }
    }
    missing
}

/// Builds the hand-eye content of `cal`.
pub(super) fn build(
    cal: &CalibrationRecord,
    instruments: &[UsedInstrument],
) -> Result<KindContent, ReportError> {
    let Some(CalibrationResult::HandEye(h)) = &cal.result else {
        return Err(ReportError::NoResults(cal.id.clone()));
    };
    let mm_inputs = instrument_inputs(instruments, "mm")?;
    let deg_inputs = instrument_inputs(instruments, "deg")?;
    let dof = 6.0 * h.stations as f64 - 12.0;
    if dof < 1.0 || dof.is_nan() {
        return Err(ReportError::Record(format!(
            "record {}: {} stations leave no degrees of freedom for the twelve unknowns of X and Y",
            cal.id, h.stations
        )));
    }
    let mut results = Vec::new();
    let mut budgets = Vec::new();
    let mut rows = Vec::new();
    for (pose, item) in [
        (&h.flange_from_target, "X flange_from_target"),
        (&h.meas_from_base, "Y meas_from_base"),
    ] {
        let missing = |what: &str| {
            ReportError::Metadata(vec![format!(
                "calibrations[{}].result.{item}.{what}",
                cal.id
            )])
        };
        let sigma_mm = pose.sigma_mm.ok_or_else(|| missing("sigma_mm"))?;
        let sigma_deg = pose.sigma_deg.ok_or_else(|| missing("sigma_deg"))?;
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let mut inputs = vec![solver_input(sigma_mm[axis], "mm", h.stations, dof)];
            inputs.extend(mm_inputs.iter().cloned());
            let b = combine(
                &format!("t{name} of {item}"),
                pose.translation_mm[axis],
                "mm",
                inputs,
            )?;
            results.push(result_row(
                item,
                &format!("t{name}"),
                pose.translation_mm[axis],
                "mm",
                4,
                Some(&b),
            ));
            budgets.push(b);
        }
        results.extend(quaternion_rows(item, pose));
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let mut inputs = vec![solver_input(sigma_deg[axis], "deg", h.stations, dof)];
            inputs.extend(deg_inputs.iter().cloned());
            let b = combine(
                &format!("rotation about {name} of {item}"),
                0.0,
                "deg",
                inputs,
            )?;
            results.push(result_row(
                item,
                &format!("rotation about {name}"),
                0.0,
                "deg",
                5,
                Some(&b),
            ));
            budgets.push(b);
        }
    }
    for (q, v, unit, d) in [
        ("e_m", h.e_m, "mixed", 5),
        ("RMS position", h.rms_mm, "mm", 4),
        ("RMS rotation", h.rms_deg, "deg", 5),
    ] {
        results.push(ResultRow {
            section: "residuals".into(),
            item: "relative motions".into(),
            quantity: q.into(),
            value: v,
            unit: unit.into(),
            decimals: d,
            expanded: None,
            coverage_factor: None,
        });
    }
    for r in &results {
        rows.push(vec![
            r.item.clone(),
            r.quantity.clone(),
            r.value_text(),
            r.unit.clone(),
            r.expanded_text(),
            r.coverage_factor_text(),
        ]);
    }
    let settings: Vec<Field> = cal
        .settings
        .iter()
        .map(|(k, v)| Field::new(k.clone(), v.clone()))
        .collect();
    let sections = vec![
        Section {
            title: "Calibration settings".into(),
            content: vec![Content::Fields(settings)],
        },
        Section {
            title: "Results: hand-eye transforms X and Y".into(),
            content: vec![
                Content::Paragraph("Orientations as unit quaternions (w, x, y, z); their uncertainty is that of a small rotation about x, y, z applied to the estimate (value 0). e_m: seed 001's mean of ‖e_i‖ over relative motions, [mm, deg] mixed.".into()),
                Content::Table(Table {
                    columns: vec![
                        Column::new("Item", Align::Left, 2.0),
                        Column::new("Quantity", Align::Left, 1.6),
                        Column::new("Value", Align::Right, 1.4),
                        Column::new("Unit", Align::Left, 0.7),
                        Column::new("U", Align::Right, 1.0),
                        Column::new("k", Align::Right, 0.6),
                    ],
                    rows,
                }),
            ],
        },
    ];
    let system = measuring_system(cal).unwrap_or_default().to_string();
    Ok(KindContent {
        title: "Calibration certificate",
        item: vec![
            Field::new("Item", format!("hand-eye calibration of {}", cal.name)),
            Field::new("Measuring system", system),
            Field::new(
                "Method",
                format!(
                    "AX = YB, solver {}, {} stations (seed 001 §2.3)",
                    h.method, h.stations
                ),
            ),
        ],
        sections,
        results,
        budgets,
        deviations: Vec::new(),
        specified: Vec::new(),
    })
}

fn solver_input(sigma: f64, unit: &str, stations: usize, dof: f64) -> Input {
    Input {
        source: format!("least-squares solution ({stations} stations)"),
        evaluation: Evaluation::A,
        distribution: Distribution::Normal { k: 1.0 },
        quoted: sigma,
        unit: unit.to_string(),
        sensitivity: 1.0,
        dof: Some(dof),
    }
}

fn result_row(
    item: &str,
    quantity: &str,
    value: f64,
    unit: &str,
    decimals: usize,
    budget: Option<&super::uncertainty::Budget>,
) -> ResultRow {
    ResultRow {
        section: "hand-eye".into(),
        item: item.into(),
        quantity: quantity.into(),
        value,
        unit: unit.into(),
        decimals,
        expanded: budget.map(|b| b.expanded),
        coverage_factor: budget.map(|b| b.coverage_factor),
    }
}

fn quaternion_rows(item: &str, pose: &PoseResult) -> Vec<ResultRow> {
    ["qw", "qx", "qy", "qz"]
        .iter()
        .zip(pose.quaternion_wxyz)
        .map(|(q, v)| result_row(item, q, v, "1", 8, None))
        .collect()
}
