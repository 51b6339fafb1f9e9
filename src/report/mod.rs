//! Test and calibration certificates (ISO/IEC 17025 §7.8) of a project's
//! records, as a signed PDF and a CSV.
//!
//! The flow, each step plain data in and out:
//!
//! 1. [`build::build_certificate`]: project + record id → [`model::Certificate`]
//!    (refused with the missing field named, [`ReportError::Metadata`]; a
//!    record without results, [`ReportError::NoResults`]; an instrument
//!    whose calibration had expired, [`ReportError::ExpiredInstrument`]).
//!    The kinds: [`iso9283_certificate`] (ISO 9283 pose tests) and
//!    [`handeye_certificate`] (hand-eye calibrations). The budgets are
//!    [`uncertainty`] (GUM) with [`coverage_factor`]; the record's hash is
//!    [`canonical`]; the metadata checks are [`metadata`].
//! 2. [`signing::sign`]: the laboratory's Ed25519 key signs the
//!    certificate's canonical content.
//! 3. Writers: [`csv::to_csv`] and [`pdf::write_pdf`] (A4, krilla, PDF/A-3b,
//!    the charts of [`charts`]); [`preview::render_page_png`] rasterises a
//!    page for a preview.
//! 4. [`verify::verify_certificate`]: a PDF against the project — the
//!    signature, the record's hash, and that the pages are the rendering
//!    of the signed content.
//!
//! Layering: `report` uses `pipeline`, `project` and `formats`; `cli`,
//! `app` and `workflows` use `report`; `report` never uses `app`, `cli` or
//! `sim` (`tests/layering.rs`).

pub mod build;
pub mod canonical;
pub mod charts;
pub mod content;
pub mod coverage_factor;
pub mod csv;
pub mod handeye_certificate;
pub mod iso9283_certificate;
pub mod metadata;
pub mod model;
pub mod pdf;
pub mod preview;
pub mod signing;
pub mod uncertainty;
pub mod verify;

#[cfg(test)]
pub(crate) mod test_support;

use thiserror::Error;

pub use build::{build_certificate, missing_for_record, CertificateRequest};
pub use model::Certificate;
pub use signing::SignedCertificate;

/// Errors of building, writing and verifying certificates.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ReportError {
    /// The record cannot be certified as it is (unknown id, unsupported
    /// kind, results that do not follow from its samples).
    #[error("{0}")]
    Record(String),
    /// The record has no results yet.
    #[error("record {0} has no results: only a completed measurement can be certified")]
    NoResults(String),
    /// Fields the certificate must state are empty (their paths in the
    /// project file).
    #[error("missing for the certificate: {}", .0.join(", "))]
    Metadata(Vec<String>),
    /// A reference instrument's calibration had expired on the measurement date.
    #[error("{0}")]
    ExpiredInstrument(String),
    /// An uncertainty budget cannot be formed.
    #[error("uncertainty budget: {0}")]
    Budget(String),
    /// The laboratory key is missing or malformed.
    #[error("{0}")]
    Key(String),
    /// A signature does not verify.
    #[error("{0}")]
    Signature(String),
    /// The PDF could not be written or read.
    #[error("PDF: {0}")]
    Pdf(String),
}
