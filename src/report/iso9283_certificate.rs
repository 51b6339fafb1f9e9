//! The content of an ISO 9283 pose-test certificate, from the run record.
//!
//! # What is printed (ISO 9283:1998)
//!
//! - test conditions of clause 6: mounting, warm-up, load, velocity, the
//!   commanded poses P1–P5 in the test cube and the number of cycles;
//! - pose by pose: AP (§7.2.1), RP, RPa, RPb, RPc (§7.2.2), each with its
//!   expanded uncertainty, and the drift of the pose characteristics
//!   (d barycentre, dAP, dRP over windows of [`DRIFT_WINDOW_CYCLES`]
//!   cycles, and the least-squares trend over the run);
//! - the scatter around each barycentre with the RP circle, the RP bars.
//!
//! The statistics are recomputed from the record's raw samples with the
//! pipeline (`pipeline::iso9283`) and must equal the record's stored
//! results (to 1e-9 mm/deg): a record whose results do not follow from
//! its samples is refused rather than certified.
//!
//! # Uncertainty models
//!
//! With n cycles, S_x, S_y, S_z the per-axis sample standard deviations
//! of the attained positions and d = x̄ − x_c the accuracy vector:
//!
//! - AP = ‖x̄ − x_c‖ + δ_meas + δ_T. Type A: the barycentre's scatter
//!   projected on d, u = √(Σ_i (d_i/‖d‖)² S_i² / n), ν = n − 1. Type B: the
//!   instruments' stated U/k (δ_meas, c = 1); δ_T = α L ΔT for an
//!   instrument stating a temperature coefficient α (L = ‖x_c‖ the
//!   distance measured, ΔT the stated half-width of the temperature
//!   variation, rectangular).
//! - RP = l̄ + 3 S_l + δ_meas. Type A: u(l̄) = S_l/√n (c = 1) and
//!   u(S_l) = S_l/√(2(n − 1)) (the standard error of a normal standard
//!   deviation, c = 3), both ν = n − 1; type B: the instruments (c = 1).
//! - RPa = 3 S_a + δ_meas (likewise b, c): u(S_a) = S_a/√(2(n − 1)),
//!   c = 3, ν = n − 1, and the instruments' angle U/k.

use nalgebra::Vector3;

use crate::pipeline::iso9283::{point_accuracy, point_drift, repeatability};
use crate::project::{CertificateMeta, MeasurementRun, SpecifiedQuantity};

use super::charts::{Bar, BarChart, Chart, ScatterChart, ScatterPanel};
use super::content::{instrument_inputs, KindContent};
use super::metadata::UsedInstrument;
use super::model::{Align, Column, Content, Field, ResultRow, Section, Table};
use super::uncertainty::{combine, Budget, Distribution, Evaluation, Input};
use super::ReportError;

/// Cycles per drift window (the same as the session's evaluation).
pub const DRIFT_WINDOW_CYCLES: usize = 10;

/// Decimals printed for mm and deg values.
const MM_DECIMALS: usize = 4;
const DEG_DECIMALS: usize = 5;

/// The record fields an ISO 9283 certificate needs that `run` lacks.
pub fn missing_in_run(run: &MeasurementRun) -> Vec<String> {
    let path = format!("runs[{}]", run.id);
    let mut missing = Vec::new();
    match &run.conditions {
        None => missing.push(format!("{path}.conditions")),
        Some(c) => {
            if c.mounting.as_deref().is_none_or(|m| m.trim().is_empty()) {
                missing.push(format!("{path}.conditions.mounting"));
            }
            if c.warm_up.as_deref().is_none_or(|m| m.trim().is_empty()) {
                missing.push(format!("{path}.conditions.warm_up"));
            }
        }
    }
    if run.commanded.is_empty() {
        missing.push(format!("{path}.commanded"));
    }
    missing
}

fn row(
    section: &str,
    item: &str,
    quantity: &str,
    value: f64,
    unit: &str,
    budget: Option<&Budget>,
) -> ResultRow {
    ResultRow {
        section: section.to_string(),
        item: item.to_string(),
        quantity: quantity.to_string(),
        value,
        unit: unit.to_string(),
        decimals: if unit == "deg" {
            DEG_DECIMALS
        } else {
            MM_DECIMALS
        },
        expanded: budget.map(|b| b.expanded),
        coverage_factor: budget.map(|b| b.coverage_factor),
    }
}

fn type_a(source: String, u: f64, unit: &str, sensitivity: f64, n: usize) -> Input {
    Input {
        source,
        evaluation: Evaluation::A,
        distribution: Distribution::Normal { k: 1.0 },
        quoted: u,
        unit: unit.to_string(),
        sensitivity,
        dof: Some(n as f64 - 1.0),
    }
}

/// Builds the ISO 9283 content of `run`.
pub(super) fn build(
    run: &MeasurementRun,
    meta: &CertificateMeta,
    instruments: &[UsedInstrument],
) -> Result<KindContent, ReportError> {
    let id = &run.id;
    let stored = run
        .results
        .as_ref()
        .ok_or_else(|| ReportError::NoResults(id.clone()))?;
    let conditions = run
        .conditions
        .as_ref()
        .ok_or_else(|| ReportError::Metadata(vec![format!("runs[{id}].conditions")]))?;
    let points = crate::project::records::samples_by_point(&run.samples);
    let report =
        repeatability(&points).map_err(|e| ReportError::Record(format!("record {id}: {e}")))?;
    let mm_inputs = instrument_inputs(instruments, "mm")?;
    let deg_inputs = instrument_inputs(instruments, "deg")?;
    let variation_k = meta.environment.temperature_variation_k.unwrap_or(0.0);

    let mut results = Vec::new();
    let mut budgets = Vec::new();
    let mut deviations = Vec::new();
    let mut summary_rows = Vec::new();
    let mut drift_rows = Vec::new();
    let mut panels = Vec::new();
    let mut bars = Vec::new();
    let mut ap_max: Option<(f64, f64)> = None;
    let mut rp_max: Option<(f64, f64)> = None;
    for instrument in instruments
        .iter()
        .filter(|u| u.instrument.temperature_coefficient_per_k.is_none())
    {
        deviations.push(format!(
            "Temperature: reference instrument {} states no temperature coefficient; its thermal contribution is not in the budgets.",
            instrument.instrument.serial
        ));
    }
    for (p, r) in points.iter().zip(&report.points) {
        let stored_point = stored
            .points
            .iter()
            .find(|s| s.point == p.point)
            .ok_or_else(|| {
                ReportError::Record(format!(
                    "record {id}: the stored results have no {}",
                    p.point
                ))
            })?;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
        if !(close(stored_point.rp_mm, r.rp_mm)
            && close(stored_point.rpa_deg, r.rp_abc_deg.x)
            && close(stored_point.rpb_deg, r.rp_abc_deg.y)
            && close(stored_point.rpc_deg, r.rp_abc_deg.z))
        {
            return Err(ReportError::Record(format!(
                "record {id}: the stored results of {} (RP {} mm) do not follow from its samples (RP {} mm); re-evaluate the run",
                p.point, stored_point.rp_mm, r.rp_mm
            )));
        }
        let commanded = run
            .commanded
            .iter()
            .find(|c| c.label == p.point)
            .ok_or_else(|| {
                ReportError::Metadata(vec![format!(
                    "runs[{id}].commanded ({} has no commanded pose)",
                    p.point
                )])
            })?;
        let c_pos = Vector3::new(commanded.x_mm, commanded.y_mm, commanded.z_mm);
        let c_abc = Vector3::new(commanded.a_deg, commanded.b_deg, commanded.c_deg);
        let acc = point_accuracy(r, &c_pos, &c_abc)
            .map_err(|e| ReportError::Record(format!("record {id}: {e}")))?;
        let drift = point_drift(
            &p.point,
            &p.samples,
            DRIFT_WINDOW_CYCLES,
            Some((&c_pos, &c_abc)),
        )
        .map_err(|e| ReportError::Record(format!("record {id}: {e}")))?;
        let n = r.n;
        let nf = n as f64;
        // Per-axis sample standard deviations of the attained positions.
        let s_axis: Vec<f64> = (0..3)
            .map(|i| {
                let ss: f64 = r.deviations.iter().map(|d| d.position_mm[i].powi(2)).sum();
                (ss / (nf - 1.0)).sqrt()
            })
            .collect();
        let direction = if acc.ap_mm > 0.0 {
            acc.ap_xyz_mm / acc.ap_mm
        } else {
            Vector3::new(1.0, 0.0, 0.0)
        };
        let u_bary = ((0..3)
            .map(|i| direction[i].powi(2) * s_axis[i].powi(2))
            .sum::<f64>()
            / nf)
            .sqrt();
        let mut ap_inputs = vec![type_a(
            format!("barycentre scatter along AP ({n} cycles)"),
            u_bary,
            "mm",
            1.0,
            n,
        )];
        ap_inputs.extend(mm_inputs.iter().cloned());
        for used in instruments {
            if let Some(alpha) = used.instrument.temperature_coefficient_per_k {
                ap_inputs.push(Input {
                    source: format!(
                        "temperature: {} α = {alpha:e}/K, L = {:.0} mm, ±{variation_k} K",
                        used.instrument.serial,
                        c_pos.norm()
                    ),
                    evaluation: Evaluation::B,
                    distribution: Distribution::Rectangular,
                    quoted: alpha * c_pos.norm() * variation_k,
                    unit: "mm".into(),
                    sensitivity: 1.0,
                    dof: None,
                });
            }
        }
        let ap_b = combine(&format!("AP of {}", p.point), acc.ap_mm, "mm", ap_inputs)?;

        let se_s = |s: f64| s / (2.0 * (nf - 1.0)).sqrt();
        let mut rp_inputs = vec![
            type_a(
                format!("mean distance l̄ ({n} cycles)"),
                r.s_l_mm / nf.sqrt(),
                "mm",
                1.0,
                n,
            ),
            type_a(
                format!("standard deviation S_l ({n} cycles)"),
                se_s(r.s_l_mm),
                "mm",
                3.0,
                n,
            ),
        ];
        rp_inputs.extend(mm_inputs.iter().cloned());
        let rp_b = combine(&format!("RP of {}", p.point), r.rp_mm, "mm", rp_inputs)?;
        let mut angle_budgets = Vec::new();
        for (axis, name) in ["a", "b", "c"].iter().enumerate() {
            let mut inputs = vec![type_a(
                format!("standard deviation S_{name} ({n} cycles)"),
                se_s(r.s_abc_deg[axis]),
                "deg",
                3.0,
                n,
            )];
            inputs.extend(deg_inputs.iter().cloned());
            angle_budgets.push(combine(
                &format!("RP{name} of {}", p.point),
                r.rp_abc_deg[axis],
                "deg",
                inputs,
            )?);
        }
        let section = "pose characteristics";
        let point_rows = vec![
            row(section, &p.point, "AP", acc.ap_mm, "mm", Some(&ap_b)),
            row(section, &p.point, "RP", r.rp_mm, "mm", Some(&rp_b)),
            row(
                section,
                &p.point,
                "RPa",
                r.rp_abc_deg.x,
                "deg",
                Some(&angle_budgets[0]),
            ),
            row(
                section,
                &p.point,
                "RPb",
                r.rp_abc_deg.y,
                "deg",
                Some(&angle_budgets[1]),
            ),
            row(
                section,
                &p.point,
                "RPc",
                r.rp_abc_deg.z,
                "deg",
                Some(&angle_budgets[2]),
            ),
        ];
        summary_rows.push(
            std::iter::once(p.point.clone())
                .chain(
                    point_rows
                        .iter()
                        .flat_map(|r| [r.value_text(), r.expanded_text()]),
                )
                .collect(),
        );
        let drift_section = "drift";
        let d_rows = vec![
            row(
                drift_section,
                &p.point,
                "d barycentre",
                drift.d_barycenter_mm,
                "mm",
                None,
            ),
            // The command is known, so the pipeline always reports dAP.
            row(
                drift_section,
                &p.point,
                "dAP",
                drift.d_ap_mm.ok_or_else(|| {
                    ReportError::Record(format!("record {id}: {} has no dAP", p.point))
                })?,
                "mm",
                None,
            ),
            row(drift_section, &p.point, "dRP", drift.d_rp_mm, "mm", None),
            row(
                drift_section,
                &p.point,
                "trend over run",
                drift.trend_over_run_mm,
                "mm",
                None,
            ),
        ];
        drift_rows.push(
            std::iter::once(p.point.clone())
                .chain(std::iter::once(drift.windows.len().to_string()))
                .chain(d_rows.iter().map(ResultRow::value_text))
                .collect(),
        );
        if ap_max.is_none_or(|(v, _)| acc.ap_mm > v) {
            ap_max = Some((acc.ap_mm, ap_b.expanded));
        }
        if rp_max.is_none_or(|(v, _)| r.rp_mm > v) {
            rp_max = Some((r.rp_mm, rp_b.expanded));
        }
        panels.push(ScatterPanel {
            label: p.point.clone(),
            deviations_um: r
                .deviations
                .iter()
                .map(|d| [d.position_mm.x * 1e3, d.position_mm.y * 1e3])
                .collect(),
            rp_um: r.rp_mm * 1e3,
        });
        bars.push(Bar {
            label: p.point.clone(),
            value: r.rp_mm,
            expanded: Some(rp_b.expanded),
        });
        results.extend(point_rows);
        results.extend(d_rows);
        budgets.push(ap_b);
        budgets.push(rp_b);
        budgets.extend(angle_budgets);
    }
    let (rp_max_value, rp_max_u) = rp_max.unwrap_or((0.0, 0.0));
    results.push(row(
        "summary",
        "all points",
        "RP max",
        rp_max_value,
        "mm",
        None,
    ));

    let limit = meta
        .decision_rule
        .as_ref()
        .filter(|d| d.quantity == SpecifiedQuantity::RpMax)
        .map(|d| d.limit);
    let cube = conditions;
    let condition_fields = vec![
        Field::new("Mounting (§6.1)", cube.mounting.clone().unwrap_or_default()),
        Field::new("Warm-up (§6.3)", cube.warm_up.clone().unwrap_or_default()),
        Field::new("Load (§6.4)", format!("{} kg", cube.load_kg)),
        Field::new("Velocity (§6.5)", format!("{} mm/s", cube.speed_mm_s)),
        Field::new(
            "Test cube (§6.2)",
            format!(
                "edge {:.1} mm, poses P1–P5 on its measuring plane",
                cube.cube_edge_mm
            ),
        ),
        Field::new(
            "Cycles (§7.2)",
            format!(
                "{} per pose, approached from the same direction",
                cube.cycles
            ),
        ),
        Field::new(
            "Drift windows",
            format!("{DRIFT_WINDOW_CYCLES} consecutive cycles"),
        ),
        Field::new("Run started", run.started.clone()),
    ];
    let commanded_rows = run
        .commanded
        .iter()
        .map(|c| {
            vec![
                c.label.clone(),
                format!("{:.3}", c.x_mm),
                format!("{:.3}", c.y_mm),
                format!("{:.3}", c.z_mm),
                format!("{:.4}", c.a_deg),
                format!("{:.4}", c.b_deg),
                format!("{:.4}", c.c_deg),
            ]
        })
        .collect();
    let num = |t: &str, w: f32| Column::new(t, Align::Right, w);
    let sections = vec![
        Section {
            title: "Test conditions (ISO 9283 clause 6)".into(),
            content: vec![
                Content::Fields(condition_fields),
                Content::Paragraph("Commanded poses (robot base frame; mm, deg, ZYX angles a, b, c):".into()),
                Content::Table(Table {
                    columns: vec![
                        Column::new("Pose", Align::Left, 0.8),
                        num("x", 1.0),
                        num("y", 1.0),
                        num("z", 1.0),
                        num("a", 1.0),
                        num("b", 1.0),
                        num("c", 1.0),
                    ],
                    rows: commanded_rows,
                }),
            ],
        },
        Section {
            title: "Results: pose accuracy and repeatability (ISO 9283 §7.2.1, §7.2.2)".into(),
            content: vec![
                Content::Paragraph("AP and RP in mm, RPa, RPb, RPc in deg; U: expanded uncertainty (k in the budgets, p = 95.45 %).".into()),
                Content::Table(Table {
                    columns: vec![
                        Column::new("Pose", Align::Left, 0.7),
                        num("AP", 1.0),
                        num("U", 0.9),
                        num("RP", 1.0),
                        num("U", 0.9),
                        num("RPa", 1.0),
                        num("U", 0.9),
                        num("RPb", 1.0),
                        num("U", 0.9),
                        num("RPc", 1.0),
                        num("U", 0.9),
                    ],
                    rows: summary_rows,
                }),
                Content::Paragraph(format!(
                    "Largest RP: {:.*} mm (U = {:.*} mm).",
                    MM_DECIMALS, rp_max_value, MM_DECIMALS, rp_max_u
                )),
                Content::Chart(Chart::Scatter(ScatterChart {
                    title: "Attained positions around each barycentre (x–y plane, µm) with the RP circle".into(),
                    panels,
                })),
                Content::Chart(Chart::Bars(BarChart {
                    title: "RP per pose with U".into(),
                    unit: "mm".into(),
                    bars,
                    limit,
                })),
            ],
        },
        Section {
            title: "Drift of pose characteristics".into(),
            content: vec![
                Content::Paragraph("Changes over consecutive windows of cycles (mm); trend: least-squares slope times the run's cycles. Drift values are stated without uncertainty.".into()),
                Content::Table(Table {
                    columns: vec![
                        Column::new("Pose", Align::Left, 0.8),
                        num("Windows", 0.9),
                        num("d barycentre", 1.3),
                        num("dAP", 1.0),
                        num("dRP", 1.0),
                        num("trend over run", 1.4),
                    ],
                    rows: drift_rows,
                }),
            ],
        },
    ];
    let item = vec![
        Field::new("Item", format!("{} ({})", meta.robot_under_test, conditions.robot)),
        Field::new("Measuring system", conditions.measuring_system.clone()),
        Field::new("Method", "ISO 9283:1998 §7.2.1 pose accuracy, §7.2.2 pose repeatability, drift of pose characteristics; seed 000 end-effector pose repeatability procedure"),
    ];
    let mut specified = Vec::new();
    if let Some((v, u)) = ap_max {
        specified.push((SpecifiedQuantity::ApMax, v, u));
    }
    specified.push((SpecifiedQuantity::RpMax, rp_max_value, rp_max_u));
    Ok(KindContent {
        title: "Test certificate",
        item,
        sections,
        results,
        budgets,
        deviations,
        specified,
    })
}
