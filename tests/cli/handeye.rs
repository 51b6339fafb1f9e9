//! `poselab handeye` at the binary level: exit statuses and streams.
use std::process::Command;

use poselab::formats::station_csv::write_stations;
use poselab::sim::handeye_stations::{simulate_stations, StationPlan};

fn station_table(count: usize) -> String {
    let sim = simulate_stations(&StationPlan {
        count,
        ..StationPlan::default()
    })
    .unwrap();
    write_stations(&sim.stations)
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn refined_on_a_valid_table_prints_formats_json() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("poses.csv");
    std::fs::write(&path, station_table(40)).unwrap();
    let p = path.to_str().unwrap();
    let (status, stdout, stderr) = run(&["handeye", p, "--method", "refined", "--format", "json"]);
    assert_eq!(status, 0, "stderr: {stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["format"], 1);
    assert_eq!(v["method"], "refined");
    assert_eq!(v["n_poses"], 40);
    // Default plan: X translation (12, -35, 180) mm, 0.02 mm noise.
    assert!(
        (v["x"]["z"].as_f64().unwrap() - 180.0).abs() < 0.1,
        "{stdout}"
    );
    let (status, stdout, _) = run(&["handeye", p, "--all-methods", "--format", "csv"]);
    assert_eq!(status, 0);
    assert_eq!(stdout.lines().count(), 12);
}

#[test]
#[ignore = "issue #22: eiv puts the measured rotation noise (truth 0.01°) on the robot (0.0103°, measurement 0.0006°) without flagging the split as inseparable"]
fn eiv_prints_the_noise_levels_and_refuses_a_bad_sigma() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("poses.csv");
    std::fs::write(&path, station_table(40)).unwrap();
    let p = path.to_str().unwrap();
    let (status, stdout, stderr) =
        run(&["handeye", p, "--method", "eiv", "--meas-sigma-mm", "0.02"]);
    assert_eq!(status, 0, "stderr: {stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["method"], "eiv");
    assert!(
        (v["x"]["z"].as_f64().unwrap() - 180.0).abs() < 0.1,
        "{stdout}"
    );
    let c = &v["noise"]["components"];
    assert_eq!(c[2]["name"], "measurement translation");
    assert_eq!(c[2]["given"], true);
    assert_eq!(c[2]["sigma"], 0.02);
    // Default plan: 0.01° measured rotation noise, an exact robot.
    let mr = c[3]["sigma"].as_f64().unwrap();
    assert!((mr - 0.01).abs() < 0.003, "{stdout}");
    let (status, _, stderr) = run(&["handeye", p, "--method", "eiv", "--robot-sigma-deg=-1"]);
    assert_eq!(status, 2);
    assert!(stderr.contains("robot rotation"), "{stderr}");
}

#[test]
fn bad_input_is_exit_2_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    let text: Vec<String> = station_table(6)
        .replace('\n', "\r\n")
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 1 {
                l.replacen(',', ",x", 1)
            } else {
                l.to_string()
            }
        })
        .collect();
    let text = text.join("\n");
    std::fs::write(&path, text).unwrap();
    let p = path.to_str().unwrap();
    let (status, stdout, stderr) = run(&["handeye", p, "--method", "li"]);
    assert_eq!(status, 2, "stderr: {stderr}");
    assert!(stdout.is_empty());
    assert!(stderr.contains("bad.csv:2: robot_y:"), "{stderr}");
    let (status, _, stderr) = run(&["handeye", "/nonexistent/poses.csv", "--method", "li"]);
    assert_eq!(status, 2);
    assert!(stderr.contains("/nonexistent/poses.csv"), "{stderr}");
    let (status, _, _) = run(&["handeye", p, "--method", "nope"]);
    assert_eq!(status, 2);
}

#[test]
fn too_few_stations_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.csv");
    std::fs::write(&path, station_table(2)).unwrap();
    let (status, _, stderr) = run(&["handeye", path.to_str().unwrap(), "--method", "tsai"]);
    assert_eq!(status, 2);
    assert!(stderr.contains("2 stations"), "{stderr}");
}

#[test]
fn a_degenerate_set_is_solved_with_a_warning_on_stderr() {
    // Four stations: solvable, but fewer than the diagnostics want; the
    // result is printed (exit 0) and the warning goes to stderr, once for
    // a single method and once for the whole table.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("four.csv");
    std::fs::write(&path, station_table(4)).unwrap();
    let p = path.to_str().unwrap();
    for args in [
        &["handeye", p, "--method", "refined"][..],
        &["handeye", p, "--all-methods", "--format", "csv"][..],
    ] {
        let (status, stdout, stderr) = run(args);
        assert_eq!(status, 0, "stderr: {stderr}");
        assert!(!stdout.is_empty());
        let warning = format!("poselab: warning: {p}: only 4 stations");
        assert_eq!(stderr.matches(&warning).count(), 1, "{stderr}");
    }
}
