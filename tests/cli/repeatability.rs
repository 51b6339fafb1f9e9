//! `poselab repeatability` at the binary level: output on stdout, exit
//! status 0 on good input and 2 (with line and column on stderr) on bad.

use std::process::Command;

fn poselab(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args(args)
        .output()
        .expect("run poselab");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let path = dir.path().join(name);
    std::fs::write(&path, text).expect("write table");
    path.display().to_string()
}

#[test]
fn json_and_csv_of_a_crlf_table_with_a_bom() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        &dir,
        "m.csv",
        "\u{feff}point,cycle,x,y,z,a,b,c\r\nP1,1,0,0,0,10,0,0\r\nP1,2,0.02,0,0,10.002,0,0\r\nP2,1,100,0,0,0,0,0\r\nP2,2,100,0.01,0,0,0,0",
    );
    let (status, stdout, stderr) = poselab(&["repeatability", &path, "--format", "json"]);
    assert_eq!(status, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    // Two samples 0.02 mm apart: l = 0.01 each, S_l = 0, RP = 0.01 mm.
    assert!((v["points"][0]["rp_mm"].as_f64().unwrap() - 0.01).abs() < 1e-12);
    assert!((v["rp_max_mm"].as_f64().unwrap() - 0.01).abs() < 1e-12);
    // a = 10, 10.002: S_a = 0.002/√2, RPa = 3 S_a.
    let rpa = v["points"][0]["rpa_deg"].as_f64().unwrap();
    assert!((rpa - 3.0 * 0.002 / 2f64.sqrt()).abs() < 1e-9, "{rpa}");
    let (status, stdout, _) = poselab(&["repeatability", &path, "--format", "csv"]);
    assert_eq!(status, 0);
    assert_eq!(stdout.lines().count(), 3, "{stdout}");
    assert!(
        stdout
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("P2,2,100,0.005,0,"),
        "{stdout}"
    );
}

#[test]
fn malformed_tables_exit_2_naming_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "nan.csv",
            "point,cycle,x,y,z,a,b,c\nP1,1,0,0,0,0,0,0\nP1,2,0,nan,0,0,0,0\n",
            ":3: y: ",
        ),
        (
            "col.csv",
            "point,cycle,x,y,z,a,b,c,q\n",
            ":1: q: unknown column",
        ),
        (
            "one.csv",
            "point,cycle,x,y,z,a,b,c\nP1,1,0,0,0,0,0,0\n",
            ":2: cycle: point P1 has 1 cycle",
        ),
        (
            "num.csv",
            "point,cycle,x,y,z,a,b,c\nP1,1,0,0,0,0,0,0\nP1,2,0,0,0,0,0,1..2\n",
            ":3: c: '1..2'",
        ),
    ];
    for (name, text, expected) in cases {
        let path = write(&dir, name, text);
        let (status, stdout, stderr) = poselab(&["repeatability", &path]);
        assert_eq!(status, 2, "{name}: {stderr}");
        assert!(stdout.is_empty(), "{name}: {stdout}");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{name}: one message: {stderr}");
    }
    let (status, _, stderr) = poselab(&["repeatability", "/nonexistent/m.csv"]);
    assert_eq!(status, 2, "{stderr}");
    assert!(stderr.contains("/nonexistent/m.csv"), "{stderr}");
}

#[test]
fn a_header_without_rows_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [
        ("header.csv", "point,cycle,x,y,z,a,b,c\n"),
        ("bare.csv", "\u{feff}point,cycle,x,y,z,a,b,c"),
        ("blank.csv", "point,cycle,x,y,z,a,b,c\r\n\r\n\r\n"),
    ] {
        let path = write(&dir, name, text);
        let (status, stdout, stderr) = poselab(&["repeatability", &path, "--format", "json"]);
        assert_eq!(status, 2, "{name}: {stderr}");
        assert!(stdout.is_empty(), "{name}: {stdout}");
        assert!(
            stderr.contains(&format!("{path}:1: ")) && stderr.contains("no rows"),
            "{name}: {stderr}"
        );
        assert_eq!(stderr.lines().count(), 1, "{name}: one message: {stderr}");
    }
}
