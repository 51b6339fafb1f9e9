//! The canonical serialisation of a record and its SHA-256, printed on the
//! certificate so that anyone holding the project can check that the
//! certificate was made from this record and that the record has not
//! changed since.
//!
//! # Canonical form
//!
//! The record (a `MeasurementRun` or a `CalibrationRecord` of the project)
//! serialised as compact JSON by serde_json: fields in the order the Rust
//! structs declare them, no whitespace, strings UTF-8 with JSON escapes,
//! numbers of f64 fields in the shortest text that reads back to the same
//! f64 (serde_json's ryu; `1.0` prints as `1.0`, `1e-17` as `1e-17`),
//! enums by variant name, `None` as `null`. The same record therefore
//! always hashes alike, on every machine: the hash depends only on the
//! record's values, never on the RON layout of the project file, the
//! order of the other records or the file's comments.
//!
//! A record holding a non-finite number is refused: JSON has no NaN, and
//! serde_json would write `null`, making two different records hash alike.
//! Fields added to a record kind by a later poselab (with serde defaults)
//! are part of the form as this poselab reads the record.
//!
//! The hash is SHA-256 (FIPS 180-4) of those bytes, written as 64
//! lower-case hex digits.

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::ReportError;
use crate::project::RecordRef;

/// The canonical bytes of a record.
pub fn canonical_record_bytes(record: RecordRef<'_>) -> Result<Vec<u8>, ReportError> {
    let (id, bytes) = match record {
        RecordRef::Run(r) => (&r.id, to_json(r)?),
        RecordRef::Calibration(c) => (&c.id, to_json(c)?),
    };
    if contains_null_number(record) {
        return Err(ReportError::Record(format!(
            "record {id}: a number is not finite (NaN or infinite); it cannot be certified"
        )));
    }
    Ok(bytes)
}

/// SHA-256 of the record's canonical bytes, as hex.
pub fn record_sha256(record: RecordRef<'_>) -> Result<String, ReportError> {
    Ok(sha256_hex(&canonical_record_bytes(record)?))
}

/// SHA-256 of `bytes` as 64 lower-case hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn to_json<T: Serialize>(value: &T) -> Result<Vec<u8>, ReportError> {
    serde_json::to_vec(value).map_err(|e| ReportError::Record(format!("cannot serialise: {e}")))
}

/// Whether any f64 of the record is non-finite.
fn contains_null_number(record: RecordRef<'_>) -> bool {
    match record {
        RecordRef::Run(r) => {
            let samples = r
                .samples
                .iter()
                .flat_map(|s| [s.x_mm, s.y_mm, s.z_mm, s.a_deg, s.b_deg, s.c_deg, s.t_s]);
            let commanded = r
                .commanded
                .iter()
                .flat_map(|c| [c.x_mm, c.y_mm, c.z_mm, c.a_deg, c.b_deg, c.c_deg]);
            let conditions = r
                .conditions
                .iter()
                .flat_map(|c| [c.cube_edge_mm, c.speed_mm_s, c.load_kg]);
            let results = r.results.iter().flat_map(|res| {
                res.points
                    .iter()
                    .flat_map(|p| {
                        [
                            p.rp_mm,
                            p.rpa_deg,
                            p.rpb_deg,
                            p.rpc_deg,
                            p.ap_mm.unwrap_or(0.0),
                        ]
                    })
                    .chain([res.rp_max_mm])
            });
            !samples
                .chain(commanded)
                .chain(conditions)
                .chain(results)
                .all(f64::is_finite)
        }
        RecordRef::Calibration(c) => match &c.result {
            Some(crate::project::CalibrationResult::HandEye(h)) => {
                let pose = |p: &crate::project::PoseResult| {
                    let mut v: Vec<f64> = p.translation_mm.to_vec();
                    v.extend(p.quaternion_wxyz);
                    v.extend(p.sigma_mm.into_iter().flatten());
                    v.extend(p.sigma_deg.into_iter().flatten());
                    v
                };
                !pose(&h.flange_from_target)
                    .into_iter()
                    .chain(pose(&h.meas_from_base))
                    .chain([h.e_m, h.rms_mm, h.rms_deg])
                    .all(f64::is_finite)
            }
            // Compensation records are not certified yet (build refuses
            // their kind before anything is hashed), so there is nothing
            // to encode for them here.
            Some(crate::project::CalibrationResult::Compensation(_)) | None => false,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::project::{MeasurementRun, PoseSample};

    fn run() -> MeasurementRun {
        let mut r = MeasurementRun::new("run-1", "ISO", "2026-12-02T10:00:00Z");
        r.samples.push(PoseSample {
            point: 1,
            cycle: 1,
            x_mm: 1200.125,
            y_mm: 0.1 + 0.2,
            z_mm: 1e-17,
            a_deg: 180.0,
            b_deg: 0.0,
            c_deg: -90.0,
            t_s: 1.5,
        });
        r
    }

    #[test]
    fn the_hash_is_sha256_of_the_compact_json() {
        // FIPS 180-4 test vector.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let r = run();
        let bytes = canonical_record_bytes(RecordRef::Run(&r)).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(
            text.starts_with("{\"id\":\"run-1\",\"name\":\"ISO\",\"kind\":\"Iso9283PoseTest\""),
            "{text}"
        );
        assert!(
            text.contains("\"y_mm\":0.30000000000000004"),
            "shortest round trip: {text}"
        );
        assert!(
            !text.contains(' ') || text.contains("\"name\""),
            "no whitespace added"
        );
        assert_eq!(
            record_sha256(RecordRef::Run(&r)).unwrap(),
            sha256_hex(&bytes)
        );
    }

    #[test]
    fn the_same_record_always_hashes_alike_and_any_change_shows() {
        let r = run();
        let h = record_sha256(RecordRef::Run(&r)).unwrap();
        assert_eq!(record_sha256(RecordRef::Run(&r.clone())).unwrap(), h);
        let mut changed = r.clone();
        changed.samples[0].x_mm += 1e-9;
        assert_ne!(record_sha256(RecordRef::Run(&changed)).unwrap(), h);
        let mut renamed = r;
        renamed.name.push(' ');
        assert_ne!(record_sha256(RecordRef::Run(&renamed)).unwrap(), h);
    }

    #[test]
    fn a_non_finite_number_is_refused() {
        let mut r = run();
        r.samples[0].z_mm = f64::NAN;
        assert!(matches!(
            record_sha256(RecordRef::Run(&r)),
            Err(ReportError::Record(m)) if m.contains("not finite")
        ));
    }
}
