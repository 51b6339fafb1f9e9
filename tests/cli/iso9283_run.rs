//! `poselab iso9283-run` at the binary level: the ISO 9283 session of the
//! Repeatability tab from the command line, its record in the project, and
//! what a killed session leaves on disk.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use poselab::project::{Project, RecordKind};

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

/// A copy of the demo project in a scratch folder.
fn demo_copy(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("projects/demo.ron"),
        &path,
    )
    .expect("copy demo project");
    path
}

#[test]
fn a_pose_meter_run_prints_the_iso_statistics_with_accuracy_and_drift() {
    let dir = tempfile::tempdir().unwrap();
    let project = demo_copy(&dir, "p.ron");
    let p = project.to_str().unwrap();
    let args = [
        "iso9283-run",
        p,
        "--meter",
        "pose-meter",
        "--cycles",
        "12",
        "--seed",
        "5",
    ];
    let (status, stdout, stderr) = poselab(&args);
    assert_eq!(status, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["format"], 1);
    assert_eq!(
        v["robot"], "ABB IRB 2600-12/1.65",
        "the demo rig's first robot"
    );
    assert_eq!(v["seed"], 5);
    assert_eq!(v["record"], serde_json::Value::Null);
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 5);
    for pt in points {
        assert_eq!(pt["n"], 12);
        // The IRB 2600's scatter model is set to its data sheet's RP
        // 0.04 mm near the centre; 12 cycles scatter RP by ~15 % (1σ).
        let rp = pt["rp_mm"].as_f64().unwrap();
        assert!((0.015..0.09).contains(&rp), "{pt}");
        // The twin's kinematic errors put the barycentre ~0.1–2 mm off the
        // command: AP is the robot's accuracy, not zero.
        let ap = pt["ap_mm"].as_f64().unwrap();
        assert!((0.01..5.0).contains(&ap), "{pt}");
        assert!(pt["drift"]["d_barycenter_mm"].as_f64().unwrap() >= 0.0);
    }
    let rp_max = points
        .iter()
        .map(|p| p["rp_mm"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert_eq!(v["rp_max_mm"].as_f64().unwrap(), rp_max);
    // The same seed gives the same numbers; the project file is untouched.
    let (_, again, _) = poselab(&args);
    let w: serde_json::Value = serde_json::from_str(&again).unwrap();
    assert_eq!(w["points"], v["points"]);
    assert!(Project::load(&project).unwrap().runs.is_empty());

    let (status, csv, _) = poselab(&[
        "iso9283-run",
        p,
        "--meter",
        "pose-meter",
        "--cycles",
        "12",
        "--seed",
        "5",
        "--format",
        "csv",
    ]);
    assert_eq!(status, 0);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 6);
    assert!(lines[0].starts_with("point,n,barycenter_x"));
    let rp_col = lines[0].split(',').position(|c| c == "rp_mm").unwrap();
    let rp1: f64 = lines[1].split(',').nth(rp_col).unwrap().parse().unwrap();
    assert_eq!(rp1, points[0]["rp_mm"].as_f64().unwrap());
}

#[test]
fn save_stores_a_typed_record_with_conditions_commands_samples_and_results() {
    let dir = tempfile::tempdir().unwrap();
    let project = demo_copy(&dir, "p.ron");
    let p = project.to_str().unwrap();
    let (status, stdout, stderr) = poselab(&[
        "iso9283-run",
        p,
        "--meter",
        "pose-meter",
        "--robot",
        "UR5e",
        "--cycles",
        "4",
        "--seed",
        "9",
        "--save",
    ]);
    assert_eq!(status, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["record"], "run-1");
    let saved = Project::load(&project).unwrap();
    let run = &saved.runs[0];
    assert_eq!(
        (run.id.as_str(), run.kind),
        ("run-1", RecordKind::Iso9283PoseTest)
    );
    let c = run.conditions.as_ref().unwrap();
    assert_eq!(
        (c.robot.as_str(), c.cycles, c.virtual_rig_seed),
        ("Universal Robots UR5e", 4, Some(9))
    );
    assert!(c.measuring_system.contains("pose meter"));
    assert_eq!(run.commanded.len(), 5);
    assert_eq!(run.samples.len(), 20);
    assert!(run.samples.windows(2).all(|w| w[1].t_s > w[0].t_s));
    let results = run.results.as_ref().unwrap();
    for (r, pt) in results.points.iter().zip(v["points"].as_array().unwrap()) {
        assert_eq!(r.rp_mm, pt["rp_mm"].as_f64().unwrap());
        assert_eq!(r.ap_mm, pt["ap_mm"].as_f64());
    }
    // A second run gets the next id; the first is kept.
    let (_, stdout, _) = poselab(&[
        "iso9283-run",
        p,
        "--meter",
        "pose-meter",
        "--cycles",
        "2",
        "--seed",
        "9",
        "--save",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["record"], "run-2");
    assert_eq!(Project::load(&project).unwrap().runs.len(), 2);
}

#[test]
fn a_killed_session_loses_at_most_the_move_in_flight() {
    let dir = tempfile::tempdir().unwrap();
    // An uninterrupted run of the same seed: the reference samples.
    let reference = demo_copy(&dir, "reference.ron");
    let (status, _, stderr) = poselab(&[
        "iso9283-run",
        reference.to_str().unwrap(),
        "--meter",
        "pose-meter",
        "--cycles",
        "60",
        "--seed",
        "4",
        "--save",
    ]);
    assert_eq!(status, 0, "{stderr}");
    let reference = Project::load(&reference).unwrap().runs[0].samples.clone();
    assert_eq!(reference.len(), 300);

    // The same session, planned far longer, killed once it has saved a few
    // dozen moves: every move is saved before the next starts.
    let killed = demo_copy(&dir, "killed.ron");
    let mut child = Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args([
            "iso9283-run",
            killed.to_str().unwrap(),
            "--meter",
            "pose-meter",
            "--cycles",
            "5000",
            "--seed",
            "4",
            "--save",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start poselab");
    let start = Instant::now();
    let mut seen = 0;
    while seen < 30 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no progress on disk"
        );
        std::thread::sleep(Duration::from_millis(5));
        // The file on disk is always a whole project (atomic saves).
        if let Ok(p) = Project::load(&killed) {
            seen = p.runs.first().map_or(0, |r| r.samples.len());
        }
    }
    child.kill().expect("kill poselab");
    child.wait().unwrap();
    let after = Project::load(&killed).expect("a killed session leaves a whole project");
    let run = &after.runs[0];
    let kept = run.samples.len();
    assert!(
        kept >= seen,
        "{kept} samples on disk after kill, {seen} seen before"
    );
    // The kept samples are the run's own: the same as the uninterrupted
    // run's (the first moves of a plan do not depend on its cycle count).
    let common = kept.min(reference.len());
    assert_eq!(run.samples[..common], reference[..common]);
    assert!(run.results.is_none(), "an interrupted run has no results");
    assert_eq!(run.commanded.len(), 5);
}

#[test]
fn bad_arguments_and_files_exit_2_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let project = demo_copy(&dir, "p.ron");
    let p = project.to_str().unwrap();
    let (status, _, stderr) = poselab(&[
        "iso9283-run",
        p,
        "--robot",
        "KUKA KR 16",
        "--meter",
        "pose-meter",
    ]);
    assert_eq!(status, 2);
    assert!(
        stderr.contains("KUKA KR 16") && stderr.contains("UR5e"),
        "{stderr}"
    );
    let (status, _, stderr) =
        poselab(&["iso9283-run", p, "--cycles", "1", "--meter", "pose-meter"]);
    assert_eq!(status, 2);
    assert!(stderr.contains("cycle"), "{stderr}");
    let (status, _, stderr) = poselab(&["iso9283-run", p, "--edge-mm=-3", "--meter", "pose-meter"]);
    assert_eq!(status, 2);
    assert!(stderr.contains("edge"), "{stderr}");
    let (status, _, stderr) = poselab(&[
        "iso9283-run",
        p,
        "--edge-mm",
        "5000",
        "--meter",
        "pose-meter",
    ]);
    assert_eq!(status, 2, "a cube beyond the reach is refused: {stderr}");
    let missing = dir.path().join("missing.ron");
    let (status, _, stderr) = poselab(&["iso9283-run", missing.to_str().unwrap()]);
    assert_eq!(status, 2);
    assert!(stderr.contains("missing.ron"), "{stderr}");
    let garbled = dir.path().join("garbled.ron");
    std::fs::write(&garbled, "Project(\n  format: 2,\n  name: @").unwrap();
    let (status, _, stderr) = poselab(&["iso9283-run", garbled.to_str().unwrap()]);
    assert_eq!(status, 2);
    assert!(stderr.contains("garbled.ron:3:"), "{stderr}");
}
