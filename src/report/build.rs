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
use super::model::{
    Align, Certificate, Column, Content, Field, Section, Table, CERTIFICATE_MODEL_VERSION,
};
use super::uncertainty::Budget;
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

/// The next certificate id for `record_id` and the id it replaces, if the
/// record was certified before: `PREFIX-RECORD-NN`, NN counting the
/// record's certificates.
pub fn next_certificate_id(meta: &CertificateMeta, record_id: &str) -> (String, Option<String>) {
    let prefix = match meta.laboratory.certificate_prefix.trim() {
        "" => "PL",
        p => p,
    };
    let earlier: Vec<_> = meta
        .issued
        .iter()
        .filter(|c| c.record == record_id)
        .collect();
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
            (
                iso_date(&run.started, &format!("record {id}: started"))?,
                system,
            )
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
        Field::new(
            "Customer",
            format!("{}, {}", meta.customer, meta.customer_address),
        ),
    ];
    header.append(&mut content.item);
    header.extend([
        Field::new("Item condition", meta.item_condition.clone()),
        Field::new("Record", format!("{id} ({})", record_kind(record).label())),
        Field::new("Date of measurement", measured_on.clone()),
        Field::new("Date of issue", issued_on.clone()),
        Field::new("Operator", meta.operator.clone()),
    ]);
    if let Some(r) = &replaces {
        header.push(Field::new(
            "Replaces",
            format!("certificate {r}, which is withdrawn"),
        ));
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
        producer: format!("poselab {}", env!("CARGO_PKG_VERSION")),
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
    let verdict = if value <= acceptance {
        "conforms"
    } else {
        "does not conform"
    };
    let how = if rule.guard_band == 0.0 {
        "simple acceptance (ILAC-G8), guard band 0 mm".to_string()
    } else {
        format!(
            "guarded acceptance (ILAC-G8), guard band {} mm",
            rule.guard_band
        )
    };
    Some(format!(
        "{name} = {value:.4} mm (U = {u:.4} mm) {verdict} to the specification ≤ {} mm ({}); decision rule: {how}, acceptance limit {acceptance:.4} mm.",
        rule.limit, rule.source
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::project::RecordKind;
    use crate::report::test_support::{request, sample_project, SIGMA_MM};

    #[test]
    fn an_iso_certificate_states_every_value_with_a_budget_that_adds_up() {
        let cert = build_certificate(&sample_project(), &request("run-1")).unwrap();
        assert_eq!(cert.id, "PLT-run-1-01");
        assert_eq!(cert.replaces, None);
        assert_eq!(cert.measured_on, "2026-12-02");
        assert_eq!(cert.results.len(), 5 * 9 + 1);
        assert_eq!(cert.budgets.len(), 5 * 5);
        for r in cert.results.iter().filter(|r| r.quantity == "AP") {
            // Offset (0.03, −0.04, 0) mm: AP = 0.05 mm; the barycentre's σ is
            // 0.008/√30 = 0.0015 mm per axis, so 4σ ≈ 0.006 mm.
            assert!((r.value - 0.05).abs() < 0.006, "{} AP {}", r.item, r.value);
        }
        for r in cert.results.iter().filter(|r| r.quantity == "RP") {
            // RP → 3.616 σ for an isotropic normal scatter.
            assert!(
                (r.value - 3.616 * SIGMA_MM).abs() < 0.008,
                "{} RP {}",
                r.item,
                r.value
            );
        }
        for b in &cert.budgets {
            let uc = b
                .contributions
                .iter()
                .map(|c| c.contribution.powi(2))
                .sum::<f64>()
                .sqrt();
            assert!((b.combined - uc).abs() < 1e-15);
            assert!((b.expanded - b.coverage_factor * uc).abs() < 1e-15);
            assert!(
                b.coverage_factor >= 2.0 && b.coverage_factor < 2.1,
                "{} k {}",
                b.quantity,
                b.coverage_factor
            );
        }
        // AP: scatter (type A, ν = 29), the pose meter (U/k = 0.00075 mm) and
        // temperature (1e-6/K × L × 0.5 K, rectangular).
        let ap = &cert.budgets[0];
        assert_eq!(ap.quantity, "AP of P1");
        assert_eq!(ap.contributions.len(), 3);
        assert!((ap.contributions[1].standard_uncertainty - 0.00075).abs() < 1e-15);
        let l = (1000f64.powi(2) + 200f64.powi(2) + 900f64.powi(2)).sqrt();
        assert!(
            (ap.contributions[2].standard_uncertainty - 1e-6 * l * 0.5 / 3f64.sqrt()).abs() < 1e-12
        );
        let ua = ap.contributions[0].contribution;
        let nu = ap.effective_dof.unwrap();
        assert!(
            (nu - 29.0 * (ap.combined / ua).powi(4)).abs() < 1e-6 * nu,
            "ν_eff {nu}"
        );
        let rp_row = cert.results.iter().find(|r| r.quantity == "RP").unwrap();
        assert_eq!(rp_row.expanded, Some(cert.budgets[1].expanded));
        assert!(cert
            .conformity
            .as_deref()
            .unwrap()
            .contains("conforms to the specification ≤ 0.04 mm"));
        assert_eq!(cert.record_sha256.len(), 64);
    }

    #[test]
    fn a_handeye_certificate_states_x_and_y_with_their_uncertainty() {
        let cert = build_certificate(&sample_project(), &request("cal-1")).unwrap();
        assert_eq!(cert.title, "Calibration certificate");
        assert_eq!(cert.results.len(), 2 * 10 + 3);
        let tx = &cert.results[0];
        assert_eq!(
            (tx.item.as_str(), tx.quantity.as_str(), tx.value),
            ("X flange_from_target", "tx", 10.0)
        );
        // u_c = √(0.004² + 0.00075²); ν = 6·40 − 12 = 228 for the solver term.
        let b = &cert.budgets[0];
        let uc = (0.004f64.powi(2) + 0.00075f64.powi(2)).sqrt();
        assert!((b.combined - uc).abs() < 1e-15);
        assert!((b.effective_dof.unwrap() - 228.0 * (uc / 0.004).powi(4)).abs() < 1e-6);
        assert_eq!(tx.expanded, Some(b.expanded));
    }

    #[test]
    fn what_the_certificate_cannot_state_is_refused_with_its_field() {
        let mut p = sample_project();
        p.runs[0].results = None;
        assert_eq!(
            build_certificate(&p, &request("run-1")),
            Err(ReportError::NoResults("run-1".into()))
        );

        let mut p = sample_project();
        p.runs[0].conditions.as_mut().unwrap().mounting = None;
        p.certificate.customer.clear();
        match build_certificate(&p, &request("run-1")) {
            Err(ReportError::Metadata(f)) => assert_eq!(
                f,
                vec![
                    "certificate.customer".to_string(),
                    "runs[run-1].conditions.mounting".to_string()
                ]
            ),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            missing_for_record(&sample_project(), "run-1"),
            Vec::<String>::new()
        );

        let mut p = sample_project();
        p.runs[0].results.as_mut().unwrap().points[2].rp_mm += 0.001;
        assert!(matches!(
            build_certificate(&p, &request("run-1")),
            Err(ReportError::Record(m)) if m.contains("do not follow from its samples")
        ));

        let mut p = sample_project();
        p.calibrations[0].kind = RecordKind::StereoCalibration;
        assert!(matches!(
            build_certificate(&p, &request("cal-1")),
            Err(ReportError::Record(_))
        ));
        let mut p = sample_project();
        if let Some(crate::project::CalibrationResult::HandEye(h)) = &mut p.calibrations[0].result {
            h.meas_from_base.sigma_deg = None;
        }
        assert!(matches!(
            build_certificate(&p, &request("cal-1")),
            Err(ReportError::Metadata(f)) if f == vec!["calibrations[cal-1].result.meas_from_base.sigma_deg".to_string()]
        ));
        assert!(matches!(
            build_certificate(&sample_project(), &request("run-7")),
            Err(ReportError::Record(_))
        ));
    }

    #[test]
    fn a_reissue_names_the_certificate_it_replaces() {
        let mut p = sample_project();
        p.certificate
            .issued
            .push(crate::project::IssuedCertificate {
                id: "PLT-run-1-01".into(),
                record: "run-1".into(),
                record_sha256: String::new(),
                issued_on: "2026-12-09".into(),
                replaces: None,
            });
        let cert = build_certificate(&p, &request("run-1")).unwrap();
        assert_eq!(cert.id, "PLT-run-1-02");
        assert_eq!(cert.replaces.as_deref(), Some("PLT-run-1-01"));
        assert!(cert.header.iter().any(|f| f.label == "Replaces"));
    }
}
