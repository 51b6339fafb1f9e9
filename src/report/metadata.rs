//! What a certificate needs from the project besides the record: the
//! laboratory, customer, people, environment and reference instruments
//! (ISO/IEC 17025 §7.8.2.1, §7.8.4.1), checked before anything is written.
//!
//! [`missing_fields`] names every required field that is empty, as the
//! path of the project file (`certificate.laboratory.name`) — the list the
//! workbench's form highlights and the CLI refuses with. [`instruments_for`]
//! picks the reference instruments whose `measures` covers the record's
//! measuring system and checks their calibration dates against the
//! measurement date: an instrument whose calibration was due before the
//! measurement is refused, or, with the override, kept and stated as a
//! deviation from the method.

use crate::project::{CertificateMeta, ReferenceInstrument};

use super::ReportError;

/// Every required field of `meta` that is empty, as its path in the
/// project file (empty: nothing missing). Instrument fields are checked by
/// [`instruments_for`], which knows which instruments the record uses.
pub fn missing_fields(meta: &CertificateMeta) -> Vec<String> {
    let mut missing = Vec::new();
    let mut need = |value: &str, path: &str| {
        if value.trim().is_empty() {
            missing.push(format!("certificate.{path}"));
        }
    };
    need(&meta.laboratory.name, "laboratory.name");
    need(&meta.laboratory.address, "laboratory.address");
    need(&meta.laboratory.site, "laboratory.site");
    need(&meta.customer, "customer");
    need(&meta.customer_address, "customer_address");
    need(&meta.operator, "operator");
    need(&meta.authoriser, "authoriser");
    need(&meta.robot_under_test, "robot_under_test");
    need(&meta.item_condition, "item_condition");
    if meta.environment.temperature_c.is_none() {
        missing.push("certificate.environment.temperature_c".into());
    }
    if meta.environment.temperature_variation_k.is_none() {
        missing.push("certificate.environment.temperature_variation_k".into());
    }
    if meta.environment.humidity_percent.is_none() {
        missing.push("certificate.environment.humidity_percent".into());
    }
    missing
}

/// The date part (`YYYY-MM-DD`) of an ISO 8601 date or time, checked.
pub fn iso_date(text: &str, what: &str) -> Result<String, ReportError> {
    let date = text.get(..10).unwrap_or("");
    let b = date.as_bytes();
    let digits =
        |r: std::ops::Range<usize>| r.clone().all(|i| b.get(i).is_some_and(u8::is_ascii_digit));
    let month: u32 = date.get(5..7).and_then(|m| m.parse().ok()).unwrap_or(0);
    let day: u32 = date.get(8..10).and_then(|d| d.parse().ok()).unwrap_or(0);
    if date.len() == 10
        && digits(0..4)
        && b[4] == b'-'
        && digits(5..7)
        && b[7] == b'-'
        && digits(8..10)
        && (1..=12).contains(&month)
        && (1..=31).contains(&day)
    {
        Ok(date.to_string())
    } else {
        Err(ReportError::Metadata(vec![format!(
            "{what}: \"{text}\" is not an ISO 8601 date (YYYY-MM-DD)"
        )]))
    }
}

/// An instrument a certificate names, and whether its calibration had
/// expired at the measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct UsedInstrument {
    /// Its index in `certificate.reference_instruments`.
    pub index: usize,
    /// The instrument.
    pub instrument: ReferenceInstrument,
    /// Its calibration was due before the measurement date.
    pub expired: bool,
}

/// The reference instruments covering `measuring_system`, checked on
/// `measured_on` (`YYYY-MM-DD`). Refused: none covers it, one lacks a
/// serial, dates, certificate number or numeric stated uncertainty, or its
/// calibration was due before `measured_on` and `allow_expired` is false.
pub fn instruments_for(
    meta: &CertificateMeta,
    measuring_system: &str,
    measured_on: &str,
    allow_expired: bool,
) -> Result<Vec<UsedInstrument>, ReportError> {
    let system = measuring_system.to_lowercase();
    let mut used = Vec::new();
    let mut problems = Vec::new();
    for (index, inst) in meta.reference_instruments.iter().enumerate() {
        let covers = inst
            .measures
            .iter()
            .any(|m| !m.trim().is_empty() && system.contains(&m.trim().to_lowercase()));
        if !covers {
            continue;
        }
        let path = format!("certificate.reference_instruments[{index}]");
        for (value, field) in [
            (&inst.serial, "serial"),
            (&inst.calibrated_on, "calibrated_on"),
            (&inst.calibration_due, "calibration_due"),
            (&inst.certificate, "certificate"),
        ] {
            if value.trim().is_empty() {
                problems.push(format!("{path}.{field}"));
            }
        }
        if inst.stated.is_empty() {
            problems.push(format!("{path}.stated"));
        }
        for (i, s) in inst.stated.iter().enumerate() {
            if !(s.unit == "mm" || s.unit == "deg")
                || !(s.expanded.is_finite() && s.expanded > 0.0)
                || !(s.coverage_factor.is_finite() && s.coverage_factor > 0.0)
            {
                problems.push(format!(
                    "{path}.stated[{i}] (U > 0 in mm or deg with a coverage factor > 0)"
                ));
            }
        }
        let mut expired = false;
        if !inst.calibration_due.trim().is_empty() {
            let due = iso_date(&inst.calibration_due, &format!("{path}.calibration_due"))?;
            iso_date(&inst.calibrated_on, &format!("{path}.calibrated_on"))?;
            expired = due.as_str() < measured_on;
            if expired && !allow_expired {
                return Err(ReportError::ExpiredInstrument(format!(
                    "reference instrument {} ({}): its calibration was due on {due}, before the measurement on {measured_on}; recalibrate it, or allow it (stated on the certificate as a deviation)",
                    inst.serial, inst.kind
                )));
            }
        }
        used.push(UsedInstrument {
            index,
            instrument: inst.clone(),
            expired,
        });
    }
    if !problems.is_empty() {
        return Err(ReportError::Metadata(problems));
    }
    if used.is_empty() {
        return Err(ReportError::Metadata(vec![format!(
            "certificate.reference_instruments[].measures (no reference instrument covers the measuring system \"{measuring_system}\")"
        )]));
    }
    Ok(used)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::project::{Environment, Laboratory, StatedUncertainty};

    fn tracker(due: &str) -> ReferenceInstrument {
        ReferenceInstrument {
            kind: "laser tracker".into(),
            model: "T1".into(),
            serial: "LT-1".into(),
            calibrated_on: "2026-01-10".into(),
            certificate: "C-1".into(),
            uncertainty: "±0.03 mm".into(),
            calibration_due: due.into(),
            measures: vec!["Pose Meter".into()],
            stated: vec![StatedUncertainty {
                expanded: 0.03,
                unit: "mm".into(),
                coverage_factor: 2.0,
                dof: None,
            }],
            temperature_coefficient_per_k: None,
        }
    }

    fn complete() -> CertificateMeta {
        CertificateMeta {
            customer: "ACME".into(),
            customer_address: "1 Road".into(),
            operator: "J. Doe".into(),
            authoriser: "A. Smith, head of lab".into(),
            robot_under_test: "IRB 2600 #4".into(),
            item_condition: "new".into(),
            laboratory: Laboratory {
                name: "Lab".into(),
                address: "2 Street".into(),
                site: "customer's hall 3".into(),
                certificate_prefix: "PL".into(),
            },
            environment: Environment {
                temperature_c: Some(20.5),
                temperature_variation_k: Some(0.5),
                humidity_percent: Some(45.0),
            },
            reference_instruments: vec![tracker("2027-01-10")],
            ..Default::default()
        }
    }

    #[test]
    fn a_complete_form_misses_nothing_and_each_blank_is_named() {
        assert!(missing_fields(&complete()).is_empty());
        let mut m = complete();
        m.laboratory.name = " ".into();
        m.authoriser.clear();
        m.environment.humidity_percent = None;
        assert_eq!(
            missing_fields(&m),
            vec![
                "certificate.laboratory.name",
                "certificate.authoriser",
                "certificate.environment.humidity_percent"
            ]
        );
        assert_eq!(missing_fields(&CertificateMeta::default()).len(), 12);
    }

    #[test]
    fn instruments_are_picked_by_measuring_system_and_dated() {
        let m = complete();
        let used = instruments_for(
            &m,
            "virtual pose meter (σ 0.75 µm, 1″)",
            "2026-12-02",
            false,
        )
        .unwrap();
        assert_eq!(used.len(), 1);
        assert!(!used[0].expired);
        assert!(matches!(
            instruments_for(&m, "laser-cross fixture", "2026-12-02", false),
            Err(ReportError::Metadata(f)) if f[0].contains("measures")
        ));
        // Due the day of the measurement: still valid; the day before: expired.
        let mut m = complete();
        m.reference_instruments[0].calibration_due = "2026-12-02".into();
        assert!(instruments_for(&m, "pose meter", "2026-12-02", false).is_ok());
        m.reference_instruments[0].calibration_due = "2026-12-01".into();
        match instruments_for(&m, "pose meter", "2026-12-02", false) {
            Err(ReportError::ExpiredInstrument(msg)) => {
                assert!(msg.contains("LT-1") && msg.contains("2026-12-01"))
            }
            other => panic!("expected an expired instrument, got {other:?}"),
        }
        let used = instruments_for(&m, "pose meter", "2026-12-02", true).unwrap();
        assert!(used[0].expired);
    }

    #[test]
    fn incomplete_instruments_and_bad_dates_are_named() {
        let mut m = complete();
        m.reference_instruments[0].certificate.clear();
        m.reference_instruments[0].stated[0].unit = "µm".into();
        match instruments_for(&m, "pose meter", "2026-12-02", false) {
            Err(ReportError::Metadata(f)) => assert_eq!(
                f,
                vec![
                    "certificate.reference_instruments[0].certificate".to_string(),
                    "certificate.reference_instruments[0].stated[0] (U > 0 in mm or deg with a coverage factor > 0)".to_string()
                ]
            ),
            other => panic!("{other:?}"),
        }
        let mut m = complete();
        m.reference_instruments[0].calibration_due = "next year".into();
        assert!(instruments_for(&m, "pose meter", "2026-12-02", false).is_err());
        assert_eq!(iso_date("2026-12-02T10:00:00Z", "x").unwrap(), "2026-12-02");
        for bad in ["2026-13-02", "26-12-02", "", "2026/12/02"] {
            assert!(iso_date(bad, "x").is_err(), "{bad}");
        }
    }
}
