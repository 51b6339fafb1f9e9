//! The certificate of a 5 × 30 ISO 9283 test (issue 18: ≤ 1 s): build
//! the model from the record, sign it, write the PDF and the CSV.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use ed25519_dalek::SigningKey;
use poselab::project::Project;
use poselab::report::{
    build_certificate, csv::to_csv, pdf::write_pdf, signing::sign, CertificateRequest,
};

fn certificate(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/certificate_project.ron");
    let project = Project::load(&path).expect("the certificate fixture loads");
    let request = CertificateRequest {
        record_id: "run-1".into(),
        issued_on: "2026-12-21".into(),
        allow_expired_instruments: false,
    };
    let key = SigningKey::from_bytes(&[42u8; 32]);
    let mut group = c.benchmark_group("certificate");
    group.sample_size(10);
    group.bench_function("iso9283_5x30_build_sign_pdf_csv", |b| {
        b.iter(|| {
            let cert = build_certificate(&project, &request).expect("certificate");
            let csv = to_csv(&cert);
            let signed = sign(cert, &key).expect("signed");
            let pdf = write_pdf(&signed, &mut |_, _| {}).expect("pdf");
            (pdf.len(), csv.len())
        })
    });
    group.finish();
}

criterion_group!(benches, certificate);
criterion_main!(benches);
