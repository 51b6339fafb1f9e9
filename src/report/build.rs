//! Builds the [`Certificate`] of one record of a project: checks the
//! metadata, picks and dates the reference instruments, hands the record
//! to its kind's builder ([`super::iso9283_certificate`],
//! [`super::handeye_certificate`]) and adds what every certificate holds
//! (ISO/IEC 17025 §7.8.2.1, §7.8.4.1): the header block (laboratory,
//! customer, item, dates), traceability, environment, the uncertainty
//! budgets, deviations, the conformity statement and the closing
//! statements.
//!
//! Nothing is invented: a value the certificate must state and the project
//! lacks is refused with its field named ([`ReportError::Metadata`]).

use crate::project::{CertificateMeta, Project, RecordKind, RecordRef, SpecifiedQuantity};

use super::canonical::record_sha256;
use super::metadata::{instruments_for, iso_date, missing_fields, UsedInstrument};
use super::model::{Align, Certificate, Column, Content, Field, Section, Table, CERTIFICATE_MODEL_VERSION};
use super::uncertainty::{Budget, Distribution, Evaluation, Input};
use super::{handeye_certificate, iso9283_certificate, ReportError};

/// What the issuer decides besides the project: the record, the date of
/// issue and the override for expired instruments.
#[derive(Debug, Clone, PartialEq)]
pub struct CertificateRequest {
    /// The record's id.
    pub record_id: String,
    /// Date of issue (ISO 8601 date).
    pub issued_on: String,
    /// Keep an instrument whose calibration was due before the measurement,
    /// stated as a deviation.
    pub allow_expired_instruments: bool,
}

/// What a kind's builder returns: its sections, rows and budgets.
pub(super) struct KindContent {
    /// "Calibration certificate" or "Test certificate".
    pub title: &'static str,
    /// The item and method lines of the header.
    pub item: Vec<Field>,
    /// Sections, in order.
    pub sections: Vec<Section>,
    /// The rows of the CSV.
    pub results: Vec<super::model::ResultRow>,
    /// The budgets.
    pub budgets: Vec<Budget>,
    /// Deviations found by the kind's builder.
    pub deviations: Vec<String>,
    /// The largest RP and AP with their budgets, for a decision rule.
    pub specified: Vec<(SpecifiedQuantity, f64, f64)>,
}

/// The next certificate id for `record_id` and the id it replaces, if the
/// record was certified before: `PREFIX-RECORD-NN`, NN counting the
/// record's certificates.
pub fn next_certificate_id(meta: &CertificateMeta, record_id: &str) -> (String, Option<String>) {
    let prefix = match meta.laboratory.certificate_prefix.trim() {
        "" => "PL",
        p => p,
    };
    let earlier: Vec<_> = meta.issued.iter().filter(|c| c.record == record_id).collect();
    (
        format!("{prefix}-{record_id}-{:02}", earlier.len() + 1),
        earlier.last().map(|c| c.id.clone()),
    )
}

/// Everything that must be filled before `record_id` can be certified
/// (metadata fields and the record's own; empty: ready). The list the
/// workbench's form highlights.
pub fn missing_for_record(project: &Project, record_id: &str) -> Vec<String> {
    let mut missing = missing_fields(&project.certificate);
    match project.record(record_id) {
        Some(RecordRef::Run(run)) => missing.extend(iso9283_certificate::missing_in_run(run)),
        Some(RecordRef::Calibration(cal)) => {
            missing.extend(handeye_certificate::missing_in_calibration(cal))
        }
        None => missing.push(format!("record {record_id} (no such record)")),
    }
    missing
}

/// Builds the certificate of `request.record_id`.
pub fn build_certificate(
    project: &Project,
    request: &CertificateRequest,
) -> Result<Certificate, ReportError> {
    let id = &request.record_id;
    let record = project
        .record(id)
        .ok_or_else(|| ReportError::Record(format!("the project has no record \"{id}\"")))?;
    let issued_on = iso_date(&request.issued_on, "date of issue")?;
    let (measured_on, measuring_system) = match record {
        RecordRef::Run(run) => {
            if run.kind != RecordKind::Iso9283PoseTest {
                return Err(unsupported(run.kind, id));
            }
            if run.results.is_none() {
                return Err(ReportError::NoResults(id.clone()));
            }
            let system = run.conditions.as_ref().map(|c| c.measuring_system.clone());
            (iso_date(&run.started, &format!("record {id}: started"))?, system)
        }
        RecordRef::Calibration(cal) => {
            if cal.kind != RecordKind::HandEyeCalibration {
                return Err(unsupported(cal.kind, id));
            }
            if cal.result.is_none() {
                return Err(ReportError::NoResults(id.clone()));
            }
            let system = handeye_certificate::measuring_system(cal).map(str::to_string);
            (iso_date(&cal.date, &format!("record {id}: date"))?, system)
        }
    };
    let missing = missing_for_record(project, id);
    if !missing.is_empty() {
        return Err(ReportError::Metadata(missing));
    }
    let meta = &project.certificate;
    let measuring_system = measuring_system.unwrap_or_default();
    let instruments = instruments_for(
        meta,
        &measuring_system,
        &measured_on,
        request.allow_expired_instruments,
    )?;
    let mut content = match record {
        RecordRef::Run(run) => iso9283_certificate::build(run, meta, &instruments)?,
        RecordRef::Calibration(cal) => handeye_certificate::build(cal, &instruments)?,
    };
    let (cert_id, replaces) = next_certificate_id(meta, id);
    let mut deviations = Vec::new();
    for used in instruments.iter().filter(|u| u.expired) {
        deviations.push(format!(
            "Reference instrument {} ({}, certificate {}) was used after its calibration was due ({}), by the laboratory's explicit decision.",
            used.instrument.serial, used.instrument.kind, used.instrument.certificate, used.instrument.calibration_due
        ));
    }
    deviations.append(&mut content.deviations);

    let lab = &meta.laboratory;
    let mut header = vec![
        Field::new("Laboratory", format!("{}, {}", lab.name, lab.address)),
        Field::new("Place of measurement", lab.site.clone()),
        Field::new("Customer", format!("{}, {}", meta.customer, meta.customer_address)),
    ];
    header.extend(content.item.drain(..));
    header.extend([
        Field::new("Item condition", meta.item_condition.clone()),
        Field::new("Record", format!("{id} ({})", record_kind(record).label())),
        Field::new("Date of measurement", measured_on.clone()),
        Field::new("Date of issue", issued_on.clone()),
        Field::new("Operator", meta.operator.clone()),
    ]);
    if let Some(r) = &replaces {
        header.push(Field::new("Replaces", format!("certificate {r}, which is withdrawn")));
    }

    let mut sections = content.sections;
    sections.push(traceability_section(&instruments));
    sections.push(environment_section(meta));
    sections.push(budget_section(&content.budgets));
    let conformity = conformity_statement(meta, &content.specified);
    Ok(Certificate {
        format: CERTIFICATE_MODEL_VERSION,
        id: cert_id,
        replaces,
        title: content.title.to_string(),
        record_id: id.clone(),
        record_sha256: record_sha256(record)?,
        measured_on,
        issued_on,
        producer: format!("poselab {}", crate::VERSION),
        header,
        sections,
        results: content.results,
        budgets: content.budgets,
        deviations,
        conformity,
        authorised_by: meta.authoriser.clone(),
    })
}

fn record_kind(record: RecordRef<'_>) -> RecordKind {
    match record {
        RecordRef::Run(r) => r.kind,
        RecordRef::Calibration(c) => c.kind,
    }
}

fn unsupported(kind: RecordKind, id: &str) -> ReportError {
    ReportError::Record(format!(
        "record {id} is a {}: certificates are written for ISO 9283 pose tests and hand-eye calibrations",
        kind.label()
    ))
}

/// The type B inputs of the reference instruments for a quantity in
/// `unit` (`mm` or `deg`): u = U/k from each stated uncertainty in that
/// unit, sensitivity 1. An instrument stating none in the unit is refused.
pub(super) fn instrument_inputs(
    instruments: &[UsedInstrument],
    unit: &str,
) -> Result<Vec<Input>, ReportError> {
    let mut inputs = Vec::new();
    for used in instruments {
        let stated: Vec<_> = used.instrument.stated.iter().filter(|s| s.unit == unit).collect();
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
                    used.instrument.kind, used.instrument.serial, used.instrument.certificate, s.expanded, s.coverage_factor
                ),
                evaluation: Evaluation::B,
                distribution: Distribution::Normal { k: s.coverage_factor },
                quoted: s.expanded,
                unit: unit.to_string(),
                sensitivity: 1.0,
                dof: s.dof,
            });
        }
    }
    Ok(inputs)
}

fn traceability_section(instruments: &[UsedInstrument]) -> Section {
    let rows = instruments
        .iter()
        .map(|u| {
            let i = &u.instrument;
            vec![
                format!("{} {}", i.kind, i.model),
                i.serial.clone(),
                i.certificate.clone(),
                i.calibrated_on.clone(),
                i.calibration_due.clone(),
                i.uncertainty.clone(),
            ]
        })
        .collect();
    Section {
        title: "Reference instruments (traceability)".into(),
        content: vec![Content::Table(Table {
            columns: vec![
                Column::new("Instrument", Align::Left, 3.0),
                Column::new("Serial", Align::Left, 1.6),
                Column::new("Certificate", Align::Left, 1.8),
                Column::new("Calibrated", Align::Left, 1.3),
                Column::new("Due", Align::Left, 1.3),
                Column::new("Stated U", Align::Left, 1.2),
            ],
            rows,
        })],
    }
}

fn environment_section(meta: &CertificateMeta) -> Section {
    let e = &meta.environment;
    let fmt = |v: Option<f64>, unit: &str| v.map(|v| format!("{v} {unit}")).unwrap_or_default();
    Section {
        title: "Environmental conditions".into(),
        content: vec![Content::Fields(vec![
            Field::new(
                "Air temperature",
                format!(
                    "{} ± {}",
                    fmt(e.temperature_c, "°C"),
                    fmt(e.temperature_variation_k, "K")
                ),
            ),
            Field::new("Relative humidity", fmt(e.humidity_percent, "%")),
        ])],
    }
}

fn dof_text(dof: Option<f64>) -> String {
    dof.map(|d| format!("{d:.1}")).unwrap_or_else(|| "∞".into())
}

fn budget_section(budgets: &[Budget]) -> Section {
    let mut content = vec![Content::Paragraph(
        "Uncertainty budgets after the GUM (JCGM 100:2008): u_i = |c_i|·u(x_i), u_c = √Σu_i², ν_eff by Welch–Satterthwaite, k = t(95.45 %, ν_eff), U = k·u_c.".into(),
    )];
    for b in budgets {
        let mut rows: Vec<Vec<String>> = b
            .contributions
            .iter()
            .map(|c| {
                vec![
                    c.input.source.clone(),
                    format!("{:?}", c.input.evaluation),
                    c.input.distribution.label().to_string(),
                    format!("{:.3}", c.input.distribution.divisor()),
                    format!("{:.3e} {}", c.standard_uncertainty, c.input.unit),
                    format!("{:.3}", c.input.sensitivity),
                    format!("{:.3e}", c.contribution),
                    dof_text(c.input.dof),
                ]
            })
            .collect();
        rows.push(vec![
            format!(
                "combined u_c; expanded U = {:.3e} {} (k = {:.2})",
                b.expanded, b.unit, b.coverage_factor
            ),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            format!("{:.3e}", b.combined),
            format!("ν_eff {}", dof_text(b.effective_dof)),
        ]);
        content.push(Content::Paragraph(format!("{} ({})", b.quantity, b.unit)));
        content.push(Content::Table(Table {
            columns: vec![
                Column::new("Source", Align::Left, 5.2),
                Column::new("Type", Align::Left, 0.6),
                Column::new("Distribution", Align::Left, 1.3),
                Column::new("Divisor", Align::Right, 0.9),
                Column::new("u(x_i)", Align::Right, 1.5),
                Column::new("c_i", Align::Right, 0.8),
                Column::new("u_i", Align::Right, 1.1),
                Column::new("ν", Align::Right, 1.1),
            ],
            rows,
        }));
    }
    Section {
        title: "Uncertainty budgets".into(),
        content,
    }
}

fn conformity_statement(
    meta: &CertificateMeta,
    specified: &[(SpecifiedQuantity, f64, f64)],
) -> Option<String> {
    let rule = meta.decision_rule.as_ref()?;
    let (name, value, u) = match specified.iter().find(|(q, _, _)| *q == rule.quantity) {
        Some((q, v, u)) => (
            match q {
                SpecifiedQuantity::RpMax => "RP (largest over the points)",
                SpecifiedQuantity::ApMax => "AP (largest over the points)",
            },
            *v,
            *u,
        ),
        None => {
            return Some(format!(
                "No conformity statement: the specification ({:?}, {}) names a quantity this record does not report.",
                rule.quantity, rule.source
            ))
        }
    };
    let acceptance = rule.limit - rule.guard_band;
    let verdict = if value <= acceptance { "conforms" } else { "does not conform" };
    let how = if rule.guard_band == 0.0 {
        "simple acceptance (ILAC-G8), guard band 0 mm".to_string()
    } else {
        format!("guarded acceptance (ILAC-G8), guard band {} mm", rule.guard_band)
    };
    Some(format!(
        "{name} = {value:.4} mm (U = {u:.4} mm) {verdict} to the specification ≤ {} mm ({}); decision rule: {how}, acceptance limit {acceptance:.4} mm.",
        rule.limit, rule.source
    ))
}
