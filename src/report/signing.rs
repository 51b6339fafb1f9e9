//! The laboratory's signature on a certificate (Ed25519, RFC 8032).
//!
//! # What is signed
//!
//! The certificate's canonical content: the [`Certificate`] serialised as
//! compact JSON by serde_json (fields in declaration order, shortest
//! round-trip floats — the same canonical form as the record's hash,
//! [`super::canonical`]). It holds every printed value, the record's
//! SHA-256, the id and the dates; the PDF is a deterministic rendering of
//! it, so [`super::verify`] can check both the signature and that the
//! PDF's pages are the rendering of the signed content.
//!
//! # The key
//!
//! The laboratory's 32-byte Ed25519 secret key lives in a file outside the
//! project (given with `--key FILE` or the `POSELAB_LAB_KEY` environment
//! variable): 64 hex digits on the first line, anything after ignored.
//! [`generate_key_file`] writes a new one from the operating system's
//! random source (readable by its owner only on Unix). The public key's
//! fingerprint — the first 16 bytes of SHA-256 of the 32 public-key
//! bytes, as 8 groups of 4 hex digits — is printed on every certificate
//! and embedded with the signature.

use std::path::Path;

use ed25519_dalek::{Signature, Signer, SigningKey, Verifier, VerifyingKey};
use rand::RngCore;
use sha2::{Digest, Sha256};

use super::canonical::hex;
use super::model::Certificate;
use super::ReportError;

/// The environment variable naming the laboratory's key file.
pub const KEY_ENV: &str = "POSELAB_LAB_KEY";

/// A certificate with the laboratory's signature over its canonical content.
#[derive(Debug, Clone, PartialEq)]
pub struct SignedCertificate {
    /// The content.
    pub certificate: Certificate,
    /// The Ed25519 signature (64 bytes).
    pub signature: [u8; 64],
    /// The public key (32 bytes).
    pub public_key: [u8; 32],
}

impl SignedCertificate {
    /// The signature as 128 hex digits.
    pub fn signature_hex(&self) -> String {
        hex(&self.signature)
    }

    /// The public key's fingerprint.
    pub fn fingerprint(&self) -> String {
        fingerprint(&self.public_key)
    }
}

/// The canonical content of a certificate (what is signed).
pub fn canonical_certificate_bytes(certificate: &Certificate) -> Result<Vec<u8>, ReportError> {
    serde_json::to_vec(certificate)
        .map_err(|e| ReportError::Record(format!("cannot serialise the certificate: {e}")))
}

/// The fingerprint of a public key (`1a2b 3c4d …`, 8 groups).
pub fn fingerprint(public_key: &[u8; 32]) -> String {
    let digest = Sha256::digest(public_key);
    digest[..16]
        .chunks(2)
        .map(hex)
        .collect::<Vec<_>>()
        .join(" ")
}

/// Signs `certificate` with `key`.
pub fn sign(certificate: Certificate, key: &SigningKey) -> Result<SignedCertificate, ReportError> {
    let bytes = canonical_certificate_bytes(&certificate)?;
    Ok(SignedCertificate {
        signature: key.sign(&bytes).to_bytes(),
        public_key: key.verifying_key().to_bytes(),
        certificate,
    })
}

/// Checks the signature of `signed` with its own public key.
pub fn verify_signature(signed: &SignedCertificate) -> Result<(), ReportError> {
    let key = VerifyingKey::from_bytes(&signed.public_key)
        .map_err(|e| ReportError::Signature(format!("the embedded public key is invalid: {e}")))?;
    let bytes = canonical_certificate_bytes(&signed.certificate)?;
    key.verify(&bytes, &Signature::from_bytes(&signed.signature))
        .map_err(|_| {
            ReportError::Signature(
                "the signature does not match the certificate's content: the signed content was altered".into(),
            )
        })
}

/// Parses a key file's text (64 hex digits on the first line).
pub fn parse_key(text: &str, path: &str) -> Result<SigningKey, ReportError> {
    let line = text.lines().next().unwrap_or("").trim();
    let bytes = parse_hex::<32>(line).ok_or_else(|| {
        ReportError::Key(format!(
            "{path}:1:1: a laboratory key is 64 hex digits (32 bytes) on the first line"
        ))
    })?;
    Ok(SigningKey::from_bytes(&bytes))
}

/// Reads the laboratory's key file.
pub fn load_key(path: &Path) -> Result<SigningKey, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        ReportError::Key(format!(
            "cannot read the laboratory key ({e}): {}",
            path.display()
        ))
    })?;
    parse_key(&text, &path.display().to_string())
}

/// Writes a new random key to `path` (refusing to overwrite a file) and
/// returns its fingerprint.
pub fn generate_key_file(path: &Path) -> Result<String, ReportError> {
    let mut secret = [0u8; 32];
    rand::rng().fill_bytes(&mut secret);
    let key = SigningKey::from_bytes(&secret);
    let print = fingerprint(&key.verifying_key().to_bytes());
    let text = format!(
        "{}\n# poselab laboratory key (Ed25519 secret); public key fingerprint {print}\n",
        hex(&secret)
    );
    let io = |e: std::io::Error| {
        ReportError::Key(format!(
            "cannot write the laboratory key ({e}): {}",
            path.display()
        ))
    };
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.mode(0o600);
    }
    let mut file = options.open(path).map_err(io)?;
    std::io::Write::write_all(&mut file, text.as_bytes()).map_err(io)?;
    Ok(print)
}

/// `N` bytes from 2N hex digits.
pub fn parse_hex<const N: usize>(text: &str) -> Option<[u8; N]> {
    if text.len() != 2 * N || !text.is_ascii() {
        return None;
    }
    let mut out = [0u8; N];
    for (i, byte) in out.iter_mut().enumerate() {
        *byte = u8::from_str_radix(&text[2 * i..2 * i + 2], 16).ok()?;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::test_support::sample_certificate;

    fn key() -> SigningKey {
        SigningKey::from_bytes(&[7u8; 32])
    }

    #[test]
    fn rfc8032_test_vector_1_signs_as_published() {
        let secret =
            parse_hex::<32>("9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60")
                .unwrap();
        let key = SigningKey::from_bytes(&secret);
        assert_eq!(
            hex(&key.verifying_key().to_bytes()),
            "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a"
        );
        assert_eq!(
            hex(&key.sign(b"").to_bytes()),
            "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e065224901555fb8821590a33bacc61e39701cf9b46bd25bf5f0595bbe24655141438e7a100b"
        );
    }

    #[test]
    fn a_signed_certificate_verifies_and_any_change_breaks_it() {
        let signed = sign(sample_certificate(), &key()).unwrap();
        verify_signature(&signed).unwrap();
        let mut altered = signed.clone();
        altered.certificate.results[0].value += 1e-4;
        assert!(matches!(
            verify_signature(&altered),
            Err(ReportError::Signature(_))
        ));
        let mut altered = signed.clone();
        altered.certificate.issued_on = "2030-01-01".into();
        assert!(verify_signature(&altered).is_err());
        let mut other_key = signed;
        other_key.public_key = SigningKey::from_bytes(&[8u8; 32])
            .verifying_key()
            .to_bytes();
        assert!(verify_signature(&other_key).is_err());
    }

    #[test]
    fn key_files_round_trip_and_bad_ones_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lab.key");
        let print = generate_key_file(&path).unwrap();
        let loaded = load_key(&path).unwrap();
        assert_eq!(fingerprint(&loaded.verifying_key().to_bytes()), print);
        assert_eq!(print.len(), 8 * 4 + 7);
        assert!(generate_key_file(&path).is_err(), "never overwrites a key");
        for bad in ["", "abc", &"zz".repeat(32), &"00".repeat(31)] {
            assert!(
                matches!(parse_key(bad, "k"), Err(ReportError::Key(m)) if m.starts_with("k:1:1"))
            );
        }
        assert!(load_key(&dir.path().join("missing.key")).is_err());
    }
}
