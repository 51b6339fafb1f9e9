//! `poselab handeye-capture`: the wizard's capture session from the command
//! line — the same stations and solution as the workflow the wizard runs,
//! and a station table that `poselab handeye` solves to the same X.

use std::process::Command;

use poselab::sim::rig::{HandEyeInstrument, HandEyePlan, HandEyeTool, VirtualRig};
use poselab::workflows::handeye_capture::{pose_error, run_virtual_capture, CaptureSettings};
use poselab::workflows::job::JobContext;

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

fn pose(v: &serde_json::Value) -> [f64; 7] {
    ["x", "y", "z", "qw", "qx", "qy", "qz"].map(|k| v[k].as_f64().unwrap())
}

#[test]
fn the_capture_matches_the_wizards_session_and_its_table_solves_to_the_same_x() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("stations.csv");
    let (status, stdout, stderr) = poselab(&[
        "handeye-capture",
        "--stations",
        "16",
        "--seed",
        "3",
        "--out",
        table.to_str().unwrap(),
    ]);
    assert_eq!(status, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["planned"], 16);
    let captured = v["captured"].as_u64().unwrap() as usize;
    assert_eq!(captured + v["skipped"].as_array().unwrap().len(), 16);

    // The wizard's session with the same settings (its defaults).
    let cell = VirtualRig::new(3)
        .handeye_cell(
            "ABB IRB 2600",
            HandEyeTool::SpindleTarget,
            HandEyeInstrument::VirtualStereo,
        )
        .unwrap();
    let plan = HandEyePlan {
        count: 16,
        orientation_spread_deg: 15.0,
        volume_half_extent_mm: HandEyeInstrument::VirtualStereo.volume_half_extent_mm(),
        seed: 3,
    };
    let session = run_virtual_capture(
        &JobContext::foreground(),
        &cell,
        &plan,
        CaptureSettings {
            resolve_every: 4,
            pause_ms: 0,
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(session.rows.len(), captured);
    let s = session.solution.unwrap().unwrap();
    let q = s.flange_from_target.rotation.quaternion();
    let t = s.flange_from_target.translation.vector;
    // The same numbers (the pose record's conversion may move the last bit).
    for (a, b) in pose(&v["x"])
        .iter()
        .zip([t.x, t.y, t.z, q.w, q.i, q.j, q.k])
    {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
    }
    // X against the virtual cell's truth: the robot's uncalibrated
    // kinematics (~0.2 mm) dominate; within a millimetre and 0.2°.
    let (dt, da) = pose_error(&s.flange_from_target, &cell.flange_from_target());
    assert!(dt < 1.0 && da < 0.2, "{dt} mm {da} deg");

    // The station table solves to the same X: the table keeps every digit,
    // its rows are renumbered (CSV lines); `refined` stops at its own
    // convergence tolerance, far below a micrometre.
    let (status, stdout, stderr) =
        poselab(&["handeye", table.to_str().unwrap(), "--method", "refined"]);
    assert_eq!(status, 0, "{stderr}");
    let w: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for (a, b) in pose(&w["x"]).iter().zip(pose(&v["x"])) {
        assert!((a - b).abs() < 1e-7, "{a} vs {b}");
    }
}

#[test]
fn bad_settings_exit_2() {
    for args in [
        vec!["handeye-capture", "--robot", "KUKA KR 16"],
        vec!["handeye-capture", "--stations", "2"],
        vec!["handeye-capture", "--spread-deg", "NaN"],
        vec!["handeye-capture", "--format", "csv"],
    ] {
        let (status, _, stderr) = poselab(&args);
        assert_eq!(status, 2, "{args:?}: {stderr}");
        assert!(!stderr.is_empty());
    }
}
