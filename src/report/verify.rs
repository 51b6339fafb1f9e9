//! Verification of a certificate PDF against the project it came from.
//!
//! 1. The signed content, signature and public key are read back from the
//!    PDF's attachment ([`super::pdf`]; should the file hold more than one
//!    copy, all must agree).
//! 2. The signature is checked over the canonical content
//!    ([`super::signing`]); optionally the key must be a given one.
//! 3. The PDF must be byte for byte the rendering of the signed content:
//!    any edit of a page (a changed digit in a table), of the metadata or
//!    of the structure shows as a difference.
//! 4. The record's SHA-256 is recomputed from the project
//!    ([`super::canonical`]) and must equal the certified one.

use crate::project::Project;

use super::canonical::record_sha256;
use super::model::Certificate;
use super::pdf::{write_pdf, PAYLOAD_KEY, PUBLIC_KEY_KEY, SIGNATURE_KEY};
use super::signing::{fingerprint, parse_hex, verify_signature, SignedCertificate};
use super::ReportError;

/// What a successful verification found.
#[derive(Debug, Clone, PartialEq)]
pub struct Verified {
    /// The certificate's id.
    pub id: String,
    /// The record it certifies.
    pub record_id: String,
    /// The record's SHA-256 (as certified and as recomputed).
    pub record_sha256: String,
    /// The signing key's fingerprint.
    pub fingerprint: String,
}

/// Every value following `key` in `bytes` (hex digits up to the first
/// other byte); all copies must agree.
fn embedded_hex(bytes: &[u8], key: &str) -> Result<String, ReportError> {
    let key = key.as_bytes();
    let mut found: Option<String> = None;
    let mut i = 0;
    while let Some(pos) = bytes[i..].windows(key.len()).position(|w| w == key) {
        let start = i + pos + key.len();
        let end = bytes[start..]
            .iter()
            .position(|b| !b.is_ascii_hexdigit())
            .map_or(bytes.len(), |p| start + p);
        let value = String::from_utf8_lossy(&bytes[start..end]).into_owned();
        match &found {
            Some(v) if *v != value => {
                return Err(ReportError::Signature(format!(
                    "the PDF holds two different {} values: its embedded content was altered",
                    String::from_utf8_lossy(key).trim_end_matches('=')
                )))
            }
            _ => found = Some(value),
        }
        i = end;
    }
    found.ok_or_else(|| {
        ReportError::Pdf(format!(
            "not a poselab certificate: no {} in the file",
            String::from_utf8_lossy(key).trim_end_matches('=')
        ))
    })
}

/// Reads the signed certificate embedded in a PDF (without checking it).
pub fn extract(pdf: &[u8]) -> Result<SignedCertificate, ReportError> {
    let payload = embedded_hex(pdf, PAYLOAD_KEY)?;
    let bytes: Vec<u8> = (0..payload.len() / 2)
        .map(|i| u8::from_str_radix(&payload[2 * i..2 * i + 2], 16))
        .collect::<Result<_, _>>()
        .map_err(|_| ReportError::Signature("the embedded content is not hex".into()))?;
    let certificate: Certificate = serde_json::from_slice(&bytes).map_err(|e| {
        ReportError::Signature(format!(
            "the embedded content does not read as a certificate ({e}): it was altered"
        ))
    })?;
    let signature = parse_hex::<64>(&embedded_hex(pdf, SIGNATURE_KEY)?).ok_or_else(|| {
        ReportError::Signature("the embedded signature is not 64 bytes of hex".into())
    })?;
    let public_key = parse_hex::<32>(&embedded_hex(pdf, PUBLIC_KEY_KEY)?).ok_or_else(|| {
        ReportError::Signature("the embedded public key is not 32 bytes of hex".into())
    })?;
    Ok(SignedCertificate {
        certificate,
        signature,
        public_key,
    })
}

/// Verifies `pdf` against `project`; `expected_fingerprint`, if given,
/// must be the signing key's.
pub fn verify_certificate(
    pdf: &[u8],
    project: &Project,
    expected_fingerprint: Option<&str>,
) -> Result<Verified, ReportError> {
    let signed = extract(pdf)?;
    verify_signature(&signed)?;
    let print = fingerprint(&signed.public_key);
    if let Some(expected) = expected_fingerprint {
        let norm = |s: &str| {
            s.chars()
                .filter(|c| !c.is_whitespace())
                .collect::<String>()
                .to_lowercase()
        };
        if norm(expected) != norm(&print) {
            return Err(ReportError::Signature(format!(
                "signed by the key {print}, not by the expected {expected}"
            )));
        }
    }
    let rendered = write_pdf(&signed, &mut |_, _| {})?;
    if rendered != pdf {
        return Err(ReportError::Signature(
            "the PDF is not the rendering of its signed content: the file was altered after signing".into(),
        ));
    }
    let c = &signed.certificate;
    let record = project.record(&c.record_id).ok_or_else(|| {
        ReportError::Record(format!(
            "the project has no record {}: the certified record was removed or renamed",
            c.record_id
        ))
    })?;
    let now = record_sha256(record)?;
    if now != c.record_sha256 {
        return Err(ReportError::Record(format!(
            "record {} has changed since certificate {} was issued: its SHA-256 is now {now}, the certificate states {}",
            c.record_id, c.id, c.record_sha256
        )));
    }
    Ok(Verified {
        id: c.id.clone(),
        record_id: c.record_id.clone(),
        record_sha256: now,
        fingerprint: print,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::signing::sign;
    use crate::report::test_support::{sample_certificate, sample_project};
    use ed25519_dalek::SigningKey;

    #[test]
    fn a_written_pdf_is_pdf_a_deterministic_and_verifies_until_the_record_changes() {
        let signed = sign(sample_certificate(), &SigningKey::from_bytes(&[3u8; 32])).unwrap();
        let mut pages = 0;
        let pdf = write_pdf(&signed, &mut |_, total| pages = total).unwrap();
        assert!(pdf.starts_with(b"%PDF-1.7"), "PDF/A-3b is PDF 1.7");
        assert!(pages >= 3, "{pages} pages");
        assert_eq!(
            write_pdf(&signed, &mut |_, _| {}).unwrap(),
            pdf,
            "deterministic"
        );
        assert_eq!(extract(&pdf).unwrap(), signed);
        let mut project = sample_project();
        let v = verify_certificate(&pdf, &project, None).unwrap();
        assert_eq!(v.id, "PLT-run-1-01");
        assert_eq!(v.fingerprint, signed.fingerprint());
        project.runs[0].samples[0].z_mm += 1e-6;
        assert!(matches!(
            verify_certificate(&pdf, &project, None),
            Err(ReportError::Record(m)) if m.contains("has changed")
        ));
        assert!(matches!(
            extract(b"%PDF-1.7 nothing"),
            Err(ReportError::Pdf(_))
        ));
    }
}
