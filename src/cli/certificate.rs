//! `poselab certificate PROJECT.ron --record ID --pdf OUT.pdf [--csv OUT.csv]
//! [--key FILE] [--issued-on DATE] [--allow-expired-instrument]`,
//! `poselab verify-certificate OUT.pdf PROJECT.ron [--fingerprint FP]` and
//! `poselab certificate-key --out FILE` (FORMATS.md "Test certificates";
//! README "certificate").
//!
//! `certificate` builds, signs and writes the certificate of one record,
//! then notes it in the project (`certificate.issued`, saved atomically)
//! so that a second certificate of the same record gets a new id naming
//! the one it replaces. Missing metadata, a record without results or an
//! expired reference instrument: exit 2 with the field named.
//! `verify-certificate` exits 0 when the signature, the rendering and the
//! record's hash all check, 1 naming what failed.

use std::path::PathBuf;

use super::CliError;
use crate::project::{now_iso8601, Project};
use crate::report::signing::{generate_key_file, load_key, KEY_ENV};
use crate::report::verify::verify_certificate;
use crate::report::{CertificateRequest, ReportError};
use crate::workflows::certificate_export::{issue_certificate, ExportError, ExportTargets};
use crate::workflows::job::JobContext;

/// Arguments of `poselab certificate`.
#[derive(Debug, clap::Args)]
pub struct CertificateArgs {
    /// The project holding the record.
    pub project: PathBuf,
    /// The record's id (`run-N`, `cal-N`).
    #[arg(long)]
    pub record: String,
    /// Where to write the PDF.
    #[arg(long)]
    pub pdf: PathBuf,
    /// Where to write the CSV of the results.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// The laboratory's signing key (default: the file named by
    /// POSELAB_LAB_KEY).
    #[arg(long)]
    pub key: Option<PathBuf>,
    /// Date of issue (YYYY-MM-DD; default: today, UTC).
    #[arg(long)]
    pub issued_on: Option<String>,
    /// Certify with a reference instrument whose calibration had expired,
    /// stating it as a deviation.
    #[arg(long)]
    pub allow_expired_instrument: bool,
}

/// Arguments of `poselab verify-certificate`.
#[derive(Debug, clap::Args)]
pub struct VerifyCertificateArgs {
    /// The certificate PDF.
    pub pdf: PathBuf,
    /// The project it was made from.
    pub project: PathBuf,
    /// The laboratory key's fingerprint the signature must be made with.
    #[arg(long)]
    pub fingerprint: Option<String>,
}

/// Arguments of `poselab certificate-key`.
#[derive(Debug, clap::Args)]
pub struct CertificateKeyArgs {
    /// Where to write the new key (never overwritten); keep it outside
    /// the project folder.
    #[arg(long)]
    pub out: PathBuf,
}

fn report_error(e: ReportError) -> CliError {
    match e {
        ReportError::Pdf(_) | ReportError::Budget(_) => CliError::failure(e),
        _ => CliError::bad_input(e),
    }
}

/// Runs `poselab certificate`.
pub fn run(args: &CertificateArgs) -> Result<(), CliError> {
    // A project that does not load is bad input (exit 2, with its place).
    Project::load(&args.project).map_err(CliError::bad_input)?;
    let key_path = match (&args.key, std::env::var_os(KEY_ENV)) {
        (Some(k), _) => k.clone(),
        (None, Some(k)) => PathBuf::from(k),
        (None, None) => {
            return Err(CliError::bad_input(format!(
                "no laboratory key: pass --key FILE or set {KEY_ENV} (make one with `poselab certificate-key --out FILE`, kept outside the project)"
            )))
        }
    };
    let key = load_key(&key_path).map_err(report_error)?;
    let issued_on = args
        .issued_on
        .clone()
        .unwrap_or_else(|| now_iso8601()[..10].to_string());
    let request = CertificateRequest {
        record_id: args.record.clone(),
        issued_on,
        allow_expired_instruments: args.allow_expired_instrument,
    };
    let targets = ExportTargets {
        pdf: args.pdf.clone(),
        csv: args.csv.clone(),
    };
    let issued = issue_certificate(
        &JobContext::foreground(),
        &args.project,
        &request,
        &key,
        &targets,
    )
    .map_err(|e| match e {
        ExportError::Certificate(e) => {
            CliError::bad_input(format!("{}: {e}", args.project.display()))
        }
        ExportError::Job(e) => CliError::failure(e),
    })?;
    let c = &issued.signed.certificate;
    let replaces = c
        .replaces
        .as_ref()
        .map(|r| format!(" (replaces {r})"))
        .unwrap_or_default();
    println!(
        "certificate {}{replaces}: record {}, SHA-256 {}, key {}, {} values: {}",
        c.id,
        c.record_id,
        c.record_sha256,
        issued.signed.fingerprint(),
        c.results.len(),
        args.pdf.display()
    );
    for d in &c.deviations {
        eprintln!("poselab: deviation stated: {d}");
    }
    Ok(())
}

/// Runs `poselab verify-certificate`.
pub fn run_verify(args: &VerifyCertificateArgs) -> Result<(), CliError> {
    let pdf = std::fs::read(&args.pdf).map_err(|e| {
        CliError::bad_input(format!(
            "cannot read the certificate ({e}): {}",
            args.pdf.display()
        ))
    })?;
    let project = Project::load(&args.project).map_err(CliError::bad_input)?;
    match verify_certificate(&pdf, &project, args.fingerprint.as_deref()) {
        Ok(v) => {
            println!(
                "OK: certificate {} of record {} (SHA-256 {}), signed by key {}",
                v.id, v.record_id, v.record_sha256, v.fingerprint
            );
            Ok(())
        }
        Err(ReportError::Pdf(m)) => {
            Err(CliError::bad_input(format!("{}: {m}", args.pdf.display())))
        }
        Err(e) => Err(CliError::failure(format!(
            "FAILED: {}: {e}",
            args.pdf.display()
        ))),
    }
}

/// Runs `poselab certificate-key`.
pub fn run_key(args: &CertificateKeyArgs) -> Result<(), CliError> {
    let print = generate_key_file(&args.out).map_err(report_error)?;
    println!("laboratory key {}: fingerprint {print}", args.out.display());
    Ok(())
}
