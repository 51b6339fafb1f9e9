//! Issuing a certificate as a session step, shared by `poselab
//! certificate` and the workbench's "Certificate…" dialog: build the
//! certificate of a record ([`crate::report`]), sign it with the
//! laboratory's key, render the PDF page by page with progress, write the
//! PDF (and the CSV), and note the issue in the project file (saved
//! atomically) so that the next certificate of the same record is a
//! reissue with a new id naming this one.
//!
//! The panel's API: [`missing`] lists the fields its form must highlight
//! (empty: ready); [`issue_certificate`] runs in a `Job` (progress per
//! page, cancel checked between pages); [`preview_png`] renders page 1 of
//! the written PDF for the preview (through `pdftoppm`).

use std::path::{Path, PathBuf};

use ed25519_dalek::SigningKey;

use crate::project::{IssuedCertificate, Project};
use crate::report::{
    build_certificate, csv::to_csv, missing_for_record, pdf::write_pdf, preview::render_page_png,
    signing::sign, CertificateRequest, ReportError, SignedCertificate,
};
use crate::workflows::job::{JobContext, JobError};

/// Where the certificate goes.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportTargets {
    /// The PDF file.
    pub pdf: PathBuf,
    /// The CSV file, if wanted.
    pub csv: Option<PathBuf>,
}

/// What was issued.
#[derive(Debug, Clone, PartialEq)]
pub struct Issued {
    /// The signed certificate.
    pub signed: SignedCertificate,
    /// The PDF's bytes (as written).
    pub pdf: Vec<u8>,
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The certificate cannot be made from the project as it is (fields
    /// missing, no results, an expired instrument): the user's to fix.
    #[error("{0}")]
    Certificate(ReportError),
    /// Writing the files or the project failed, or the job was cancelled.
    #[error("{0}")]
    Job(JobError),
}

/// The fields the form must fill before `record_id` can be certified.
pub fn missing(project: &Project, record_id: &str) -> Vec<String> {
    missing_for_record(project, record_id)
}

/// Builds, signs and writes the certificate of `request.record_id` of the
/// project at `project_path`, then saves the project with the issue noted.
pub fn issue_certificate(
    ctx: &JobContext,
    project_path: &Path,
    request: &CertificateRequest,
    key: &SigningKey,
    targets: &ExportTargets,
) -> Result<Issued, ExportError> {
    let failed = |m: String| ExportError::Job(JobError::Failed(m));
    let mut project = Project::load(project_path).map_err(|e| failed(e.to_string()))?;
    ctx.progress(0.0, "building the certificate");
    let certificate = build_certificate(&project, request).map_err(ExportError::Certificate)?;
    let csv = to_csv(&certificate);
    let signed = sign(certificate, key).map_err(ExportError::Certificate)?;
    let mut cancelled = false;
    let pdf = write_pdf(&signed, &mut |done, total| {
        ctx.progress(
            done as f32 / total.max(1) as f32,
            format!("page {done} of {total}"),
        );
        cancelled |= ctx.is_cancelled();
    })
    .map_err(ExportError::Certificate)?;
    if cancelled {
        return Err(ExportError::Job(JobError::Cancelled));
    }
    let write = |path: &Path, bytes: &[u8]| {
        std::fs::write(path, bytes)
            .map_err(|e| failed(format!("cannot write ({e}): {}", path.display())))
    };
    write(&targets.pdf, &pdf)?;
    if let Some(path) = &targets.csv {
        write(path, csv.as_bytes())?;
    }
    let c = &signed.certificate;
    project.certificate.issued.push(IssuedCertificate {
        id: c.id.clone(),
        record: c.record_id.clone(),
        record_sha256: c.record_sha256.clone(),
        issued_on: c.issued_on.clone(),
        replaces: c.replaces.clone(),
    });
    project
        .save(project_path)
        .map_err(|e| failed(e.to_string()))?;
    Ok(Issued { signed, pdf })
}

/// Page 1 of an issued certificate as PNG bytes (`dpi` 50–100 suits a
/// panel), rendered by `pdftoppm`.
pub fn preview_png(issued: &Issued, dpi: u32) -> Result<Vec<u8>, ReportError> {
    render_page_png(&issued.pdf, 1, dpi)
}
