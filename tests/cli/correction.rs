//! `poselab correction`: FORMATS.md's document on the shipped cell, and
//! bad cell and gains files refused at their line and column (exit 2).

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

const CELL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/projects/drilling_cell.ron");

#[test]
fn the_iterative_run_prints_every_step_and_converges() {
    let (status, stdout, stderr) =
        poselab(&["correction", CELL, "--mode", "iterative", "--seed", "2"]);
    assert_eq!(status, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["format"], 1);
    assert_eq!(v["mode"], "iterative");
    assert_eq!(v["tolerance"]["mm"], 0.1);
    assert_eq!(v["converged"], true);
    let steps = v["steps"].as_array().unwrap();
    let k = v["steps_to_tolerance"].as_u64().unwrap() as usize;
    assert_eq!(steps.len(), k + 1, "step 0 is the first measurement");
    assert_eq!(steps[0]["step"], 0);
    assert_eq!(steps[0]["t_s"], 0.0);
    // The start: 1 mm / 1° (within the measurement noise).
    assert!((steps[0]["norm_mm"].as_f64().unwrap() - 1.0).abs() < 0.05);
    for axis in ["x", "y", "z", "a", "b", "c"] {
        let last = v["final"][axis].as_f64().unwrap();
        assert!(last.abs() < 0.1, "{axis} = {last}");
        assert_eq!(steps[k]["error"][axis], v["final"][axis]);
    }
}

#[test]
fn the_csv_has_one_row_per_step() {
    let (status, stdout, stderr) = poselab(&[
        "correction",
        CELL,
        "--mode",
        "iterative",
        "--seed",
        "2",
        "--format",
        "csv",
    ]);
    assert_eq!(status, 0, "{stderr}");
    let mut lines = stdout.lines();
    assert_eq!(lines.next(), Some("step,t_s,x,y,z,a,b,c,norm_mm,norm_deg"));
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() >= 2 && rows[0].starts_with("0,0,"), "{rows:?}");
}

#[test]
fn bad_cell_and_gains_files_are_refused_at_their_place() {
    let dir = tempfile::tempdir().unwrap();
    let cell = std::fs::read_to_string(CELL).unwrap();
    let bad = dir.path().join("cell.ron");
    std::fs::write(
        &bad,
        cell.replacen("camera_fps: 30.0", "camera_fps: 0.0", 1),
    )
    .unwrap();
    let line = cell
        .lines()
        .position(|l| l.contains("camera_fps:"))
        .unwrap()
        + 1;
    let (status, _, stderr) = poselab(&["correction", bad.to_str().unwrap(), "--mode", "pid"]);
    assert_eq!(status, 2);
    assert!(
        stderr.contains(&format!("cell.ron:{line}:5: camera_fps")),
        "{stderr}"
    );

    std::fs::write(&bad, cell.replacen("seed: 1,", "seed: one,", 1)).unwrap();
    let (status, _, stderr) = poselab(&["correction", bad.to_str().unwrap(), "--mode", "pid"]);
    assert_eq!(status, 2);
    let line = cell.lines().position(|l| l.contains("seed: 1,")).unwrap() + 1;
    assert!(stderr.contains(&format!("cell.ron:{line}:")), "{stderr}");

    let gains = dir.path().join("gains.csv");
    std::fs::write(&gains, "axis,kp,ki,kd\nx,0.6,0.05,0.05\ny,0.6,0.05,0.05\nz,0.6,0.05,0.05\na,0.4,0.01,0.05\nb,0.4,x,0.05\nc,0.4,0.01,0.05\n").unwrap();
    let (status, _, stderr) = poselab(&[
        "correction",
        CELL,
        "--mode",
        "pid",
        "--gains",
        gains.to_str().unwrap(),
    ]);
    assert_eq!(status, 2);
    assert!(stderr.contains("gains.csv:6: ki"), "{stderr}");
}
