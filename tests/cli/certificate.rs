//! `poselab certificate`, `verify-certificate` and `certificate-key` at
//! the binary level, and the PDF checked by independent tools where they
//! are installed (poppler's pdftotext, pdfinfo, pdftoppm; qpdf):
//! every CSV value in the PDF's text with the same digits, the id and
//! "page N of M" on every page, no structural error; page 1 against its
//! stored snapshot.

use std::path::{Path, PathBuf};
use std::process::Command;

use poselab::formats::csv_table::CsvTable;
use poselab::project::Project;

const ISSUED_ON: &str = "2026-12-21";

fn poselab(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args(args)
        .env_remove("POSELAB_LAB_KEY")
        .output()
        .expect("run poselab");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A copy of the certificate fixture (a 5 × 30 pose-meter run, `run-1`,
/// and complete metadata) in a scratch folder.
fn fixture(dir: &tempfile::TempDir) -> PathBuf {
    let path = dir.path().join("p.ron");
    std::fs::copy(data("certificate_project.ron"), &path).unwrap();
    path
}

fn key() -> String {
    data("certificate_test_lab.key").display().to_string()
}

/// Runs `certificate` on `project` for run-1; returns (status, stdout,
/// stderr, pdf path, csv path).
fn certify(
    dir: &tempfile::TempDir,
    project: &Path,
    extra: &[&str],
) -> (i32, String, String, PathBuf, PathBuf) {
    let pdf = dir.path().join("c.pdf");
    let csv = dir.path().join("c.csv");
    let key = key();
    let mut args = vec![
        "certificate",
        project.to_str().unwrap(),
        "--record",
        "run-1",
        "--pdf",
        pdf.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--key",
        &key,
        "--issued-on",
        ISSUED_ON,
    ];
    args.extend_from_slice(extra);
    let (s, o, e) = poselab(&args);
    (s, o, e, pdf, csv)
}

fn tool(name: &str) -> bool {
    let found = Command::new(name).arg("-v").output().is_ok();
    if !found {
        eprintln!("{name} is not installed: its check is skipped (scripts/install-system-packages installs it)");
    }
    found
}

fn pdftotext(pdf: &Path, page: Option<usize>) -> String {
    let mut cmd = Command::new("pdftotext");
    if let Some(p) = page {
        cmd.args(["-f", &p.to_string(), "-l", &p.to_string()]);
    }
    let out = cmd.arg(pdf).arg("-").output().unwrap();
    assert!(out.status.success(), "pdftotext failed");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_certificate_holds_every_csv_value_and_its_id_on_every_page() {
    let dir = tempfile::tempdir().unwrap();
    let project = fixture(&dir);
    let (status, stdout, stderr, pdf, csv) = certify(&dir, &project, &[]);
    assert_eq!(status, 0, "{stderr}");
    assert!(
        stdout.starts_with("certificate PL-run-1-01: record run-1"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let columns = [
        "section",
        "item",
        "quantity",
        "value",
        "unit",
        "expanded_uncertainty",
        "coverage_factor",
    ];
    let table = CsvTable::parse(&text, "c.csv", &columns, &[]).unwrap();
    // 5 points × (AP, RP, RPa, RPb, RPc, 4 drift values) + RP max.
    assert_eq!(table.rows.len(), 5 * 9 + 1);
    let bytes = std::fs::read(&pdf).unwrap();
    assert!(bytes.starts_with(b"%PDF-"));

    // The issue is noted in the project, with the record's hash.
    let saved = Project::load(&project).unwrap();
    assert_eq!(saved.certificate.issued.len(), 1);
    assert_eq!(saved.certificate.issued[0].id, "PL-run-1-01");

    if tool("pdfinfo") {
        let out = Command::new("pdfinfo").arg(&pdf).output().unwrap();
        let info = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "pdfinfo: {info}");
        assert!(info.contains("595.276 x 841.89 pts (A4)"), "{info}");
    }
    if !tool("pdftotext") {
        return;
    }
    let pages: usize = {
        let out = Command::new("pdfinfo").arg(&pdf).output().unwrap();
        let info = String::from_utf8_lossy(&out.stdout).into_owned();
        info.lines()
            .find_map(|l| l.strip_prefix("Pages:"))
            .and_then(|n| n.trim().parse().ok())
            .expect("pdfinfo gives the page count")
    };
    assert!(pages >= 3, "{pages} pages");
    for p in 1..=pages {
        let page_text = pdftotext(&pdf, Some(p));
        assert!(
            page_text.contains(&format!("Certificate PL-run-1-01 · page {p} of {pages}")),
            "page {p} lacks its id and number:\n{page_text}"
        );
    }
    let all = pdftotext(&pdf, None);
    for row in &table.rows {
        for column in ["value", "expanded_uncertainty", "coverage_factor"] {
            let v = table.text(row, column).unwrap();
            assert!(
                v.is_empty() || all.contains(v),
                "line {}: {column} {v} is not in the PDF's text",
                row.line
            );
        }
    }
    for must in [
        "results relate only to the item tested",
        "not be reproduced except in full",
        "Record SHA-256",
        "Key fingerprint",
    ] {
        assert!(all.contains(must), "{must}");
    }
    if tool("pdftoppm") {
        let out = Command::new("pdftoppm")
            .args(["-png", "-r", "30"])
            .arg(&pdf)
            .arg(dir.path().join("page"))
            .output()
            .unwrap();
        assert!(out.status.success());
        let rendered = std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with("page")
            })
            .count();
        assert_eq!(rendered, pages, "pdftoppm renders every page");
    }
    if tool("qpdf") {
        let out = Command::new("qpdf")
            .arg("--check")
            .arg(&pdf)
            .output()
            .unwrap();
        let report = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "qpdf --check: {report}");
        assert!(
            report.contains("No syntax or stream encoding errors found"),
            "{report}"
        );
    }
}

#[test]
fn verification_passes_and_reports_a_changed_record_or_an_altered_pdf() {
    let dir = tempfile::tempdir().unwrap();
    let project = fixture(&dir);
    let (status, _, stderr, pdf, _) = certify(&dir, &project, &[]);
    assert_eq!(status, 0, "{stderr}");
    let verify = |pdf: &Path| {
        poselab(&[
            "verify-certificate",
            pdf.to_str().unwrap(),
            project.to_str().unwrap(),
        ])
    };
    let (status, stdout, stderr) = verify(&pdf);
    assert_eq!(status, 0, "{stderr}");
    assert!(
        stdout.starts_with("OK: certificate PL-run-1-01 of record run-1"),
        "{stdout}"
    );

    // A pinned fingerprint that is not the key's fails.
    let (status, _, stderr) = poselab(&[
        "verify-certificate",
        pdf.to_str().unwrap(),
        project.to_str().unwrap(),
        "--fingerprint",
        "0000 0000 0000 0000 0000 0000 0000 0000",
    ]);
    assert_eq!(status, 1);
    assert!(stderr.contains("not by the expected"), "{stderr}");

    // One digit of a page's content stream changed: the rendering differs.
    let mut bytes = std::fs::read(&pdf).unwrap();
    let stream = bytes.windows(6).position(|w| w == b"stream").unwrap() + 40;
    bytes[stream] ^= 0x01;
    let altered = dir.path().join("altered.pdf");
    std::fs::write(&altered, &bytes).unwrap();
    let (status, _, stderr) = verify(&altered);
    assert_eq!(status, 1, "{stderr}");
    assert!(
        stderr.contains("FAILED") && stderr.contains("altered"),
        "{stderr}"
    );

    // The embedded content changed (a digit of the payload): the signature fails.
    let mut bytes = std::fs::read(&pdf).unwrap();
    let at = bytes
        .windows(16)
        .position(|w| w == b"poselab-payload=")
        .unwrap()
        + 200;
    bytes[at] = if bytes[at] == b'0' { b'1' } else { b'0' };
    std::fs::write(&altered, &bytes).unwrap();
    let (status, _, stderr) = verify(&altered);
    assert_eq!(status, 1, "{stderr}");
    assert!(stderr.contains("altered"), "{stderr}");

    // The record changed after the certificate was issued.
    let mut p = Project::load(&project).unwrap();
    p.runs[0].samples[3].x_mm += 0.001;
    p.save(&project).unwrap();
    let (status, _, stderr) = verify(&pdf);
    assert_eq!(status, 1);
    assert!(stderr.contains("record run-1 has changed"), "{stderr}");
}

#[test]
fn missing_metadata_and_a_record_without_results_are_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let project = fixture(&dir);
    let mut p = Project::load(&project).unwrap();
    p.certificate.authoriser.clear();
    p.certificate.environment.humidity_percent = None;
    p.save(&project).unwrap();
    let (status, _, stderr, pdf, _) = certify(&dir, &project, &[]);
    assert_eq!(status, 2, "{stderr}");
    assert!(
        stderr.contains("certificate.authoriser")
            && stderr.contains("certificate.environment.humidity_percent"),
        "{stderr}"
    );
    assert!(!pdf.exists(), "nothing is written");

    let mut p = Project::load(&data("certificate_project.ron")).unwrap();
    p.runs[0].results = None;
    p.save(&project).unwrap();
    let (status, _, stderr, _, _) = certify(&dir, &project, &[]);
    assert_eq!(status, 2);
    assert!(stderr.contains("record run-1 has no results"), "{stderr}");

    let (status, _, stderr) = poselab(&[
        "certificate",
        project.to_str().unwrap(),
        "--record",
        "run-9",
        "--pdf",
        "x.pdf",
        "--key",
        &key(),
    ]);
    assert_eq!(status, 2);
    assert!(stderr.contains("no record \"run-9\""), "{stderr}");
}

#[test]
fn an_expired_instrument_is_refused_unless_allowed_and_then_stated() {
    let dir = tempfile::tempdir().unwrap();
    let project = fixture(&dir);
    let mut p = Project::load(&project).unwrap();
    let pm = p
        .certificate
        .reference_instruments
        .iter_mut()
        .find(|i| i.serial == "VIRT-PM-0001")
        .unwrap();
    pm.calibration_due = "2026-01-01".into();
    p.save(&project).unwrap();
    let (status, _, stderr, _, _) = certify(&dir, &project, &[]);
    assert_eq!(status, 2);
    assert!(
        stderr.contains("VIRT-PM-0001") && stderr.contains("2026-01-01"),
        "{stderr}"
    );
    let (status, _, stderr, pdf, _) = certify(&dir, &project, &["--allow-expired-instrument"]);
    assert_eq!(status, 0, "{stderr}");
    assert!(stderr.contains("deviation stated"), "{stderr}");
    if tool("pdftotext") {
        let text = pdftotext(&pdf, None).replace('\n', " ");
        assert!(
            text.contains("VIRT-PM-0001") && text.contains("after its calibration was due"),
            "{text}"
        );
    }
}

#[test]
fn a_reissue_gets_a_new_id_naming_the_one_it_replaces() {
    let dir = tempfile::tempdir().unwrap();
    let project = fixture(&dir);
    assert_eq!(certify(&dir, &project, &[]).0, 0);
    let (status, stdout, stderr, pdf, _) = certify(&dir, &project, &[]);
    assert_eq!(status, 0, "{stderr}");
    assert!(
        stdout.starts_with("certificate PL-run-1-02 (replaces PL-run-1-01)"),
        "{stdout}"
    );
    let p = Project::load(&project).unwrap();
    assert_eq!(
        p.certificate.issued[1].replaces.as_deref(),
        Some("PL-run-1-01")
    );
    if tool("pdftotext") {
        assert!(pdftotext(&pdf, Some(1)).contains("certificate PL-run-1-01, which is withdrawn"));
    }
}

#[test]
fn keys_are_made_outside_the_project_and_a_missing_key_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("lab.key");
    let (status, stdout, stderr) = poselab(&["certificate-key", "--out", key.to_str().unwrap()]);
    assert_eq!(status, 0, "{stderr}");
    assert!(stdout.contains("fingerprint"), "{stdout}");
    let (status, _, _) = poselab(&["certificate-key", "--out", key.to_str().unwrap()]);
    assert_eq!(status, 2, "an existing key is never overwritten");

    let project = fixture(&dir);
    let (status, _, stderr) = poselab(&[
        "certificate",
        project.to_str().unwrap(),
        "--record",
        "run-1",
        "--pdf",
        "x.pdf",
    ]);
    assert_eq!(status, 2);
    assert!(stderr.contains("no laboratory key"), "{stderr}");
}

/// Page 1 rendered by pdftoppm at 50 dpi against the stored snapshot;
/// `UPDATE_SNAPSHOTS=1` rewrites it.
#[test]
fn page_1_matches_its_snapshot() {
    if !tool("pdftoppm") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let project = fixture(&dir);
    let (status, _, stderr, pdf, _) = certify(&dir, &project, &[]);
    assert_eq!(status, 0, "{stderr}");
    let png =
        poselab::report::preview::render_page_png(&std::fs::read(&pdf).unwrap(), 1, 50).unwrap();
    let snapshot =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/certificate_page1.png");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&snapshot, &png).unwrap();
    }
    assert!(
        snapshot.exists(),
        "no snapshot {}: run with UPDATE_SNAPSHOTS=1",
        snapshot.display()
    );
    let got = image::load_from_memory(&png).unwrap().to_luma8();
    let want = image::open(&snapshot).unwrap().to_luma8();
    assert_eq!(got.dimensions(), want.dimensions());
    let differing = got
        .pixels()
        .zip(want.pixels())
        .filter(|(a, b)| (i16::from(a[0]) - i16::from(b[0])).abs() > 48)
        .count();
    let share = differing as f64 / f64::from(got.width() * got.height());
    if share > 0.002 {
        std::fs::write(snapshot.with_extension("new.png"), &png).unwrap();
        panic!("page 1 differs from its snapshot in {:.2} % of the pixels (certificate_page1.new.png written)", share * 100.0);
    }
}
