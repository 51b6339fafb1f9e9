//! `poselab stereo-capture`: the subcommand prints the numbers of the
//! Stereo panel's own session (`workflows::stereo_capture::run_capture`,
//! which the panel's job calls) for the same settings, its CSV has a row
//! per target, and bad arguments exit 2.

use std::process::{Command, Output};

use poselab::workflows::job::JobContext;
use poselab::workflows::stereo_capture::{run_capture, StereoSettings};
use serde_json::Value;

fn poselab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_poselab"))
        .arg("stereo-capture")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Same code, same seeds: the numbers agree to the last printed digit
/// (serde_json prints the shortest text that reads back the same f64).
fn same(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * a.abs().max(1.0),
        "{what}: CLI {a} vs workflow {b}"
    );
}

#[test]
fn the_subcommand_prints_the_panels_numbers() {
    let out = poselab(&["--seed", "3", "--format", "json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let settings = StereoSettings {
        seed: 3,
        ..StereoSettings::default()
    };
    let capture = run_capture(settings, &JobContext::foreground()).unwrap();
    assert_eq!(v["format"], 1);
    assert_eq!(v["method"], "point-line");
    assert_eq!(v["seed"], 3);
    assert_eq!(v["layout_targets"], capture.layout_len);
    assert!(v["correction_error"].is_null());
    let cameras = v["cameras"].as_array().unwrap();
    assert_eq!(cameras.len(), 2);
    for (cam, cal) in cameras.iter().zip(&capture.calibrations) {
        same(f(&cam["rms_px"]), cal.rms_px, "calibration RMS");
        assert_eq!(cam["points"], 125);
        let params = cam["parameters"].as_array().unwrap();
        assert_eq!(params.len(), 9);
        for (p, q) in params.iter().zip(&cal.parameters) {
            assert_eq!(p["name"], q.name);
            same(f(&p["value"]), q.value, q.name);
            same(f(&p["std"]), q.std, q.name);
        }
    }
    let targets = v["targets"].as_array().unwrap();
    assert_eq!(targets.len(), capture.points.len());
    assert_eq!(targets.len(), 12, "every target matched on seed 3");
    for (t, p) in targets.iter().zip(&capture.points) {
        assert_eq!(t["id"].as_u64().map(|id| id as usize), p.id);
        let tri = &p.triangulated;
        same(f(&t["x"]), tri.point_mm.x, "x");
        same(f(&t["y"]), tri.point_mm.y, "y");
        same(f(&t["z"]), tri.point_mm.z, "z");
        same(f(&t["reproj_rms_px"]), tri.reproj_rms_px, "reproj_rms_px");
        same(f(&t["sigma_mm"]) * 1000.0, p.sigma_um.unwrap(), "sigma");
        let c = p.corrected.as_ref().expect("identified and corrected");
        let tc = &t["corrected"];
        same(f(&tc["x"]), c.triangulated.point_mm.x, "corrected x");
        same(f(&tc["y"]), c.triangulated.point_mm.y, "corrected y");
        same(f(&tc["z"]), c.triangulated.point_mm.z, "corrected z");
        same(f(&tc["shift_mm"]) * 1000.0, c.shift_um, "shift");
    }
    let first = &targets[0];
    eprintln!(
        "seed 3, T{}: ({}, {}, {}) mm, rms {} px, sigma {} mm; corrected ({}, {}, {})",
        first["id"],
        first["x"],
        first["y"],
        first["z"],
        first["reproj_rms_px"],
        first["sigma_mm"],
        first["corrected"]["x"],
        first["corrected"]["y"],
        first["corrected"]["z"]
    );
}

#[test]
fn csv_has_a_row_per_target_and_bad_arguments_exit_2() {
    let out = poselab(&["--method", "centroid", "--format", "csv"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("id,detection_0,detection_1,x,y,z,reproj_rms_px,sigma_mm"));
    assert_eq!(lines.len(), 13, "header and 12 targets:\n{text}");
    let columns = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == columns));

    for bad in [
        &["--grid-sigma-px", "-1"][..],
        &["--grid-sigma-px", "nan"],
        &["--method", "hough"],
        &["--format", "xml"],
    ] {
        let out = poselab(bad);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert!(!out.stderr.is_empty());
    }
}
