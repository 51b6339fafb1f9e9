//! Binary-level checks of `poselab lasercross`: exit status and output.

use std::process::Command;

use nalgebra::Vector3;
use poselab::pipeline::geometry::pose::pose_from_xyz_abc;
use poselab::pipeline::lasercross::inverse::CrossNoise;
use poselab::pipeline::lasercross::rig::LaserCrossRig;
use poselab::sim::lasercross_rig::{RigErrors, VirtualLaserCrossRig};

fn write_inputs(dir: &std::path::Path) -> (String, Vec<String>, Vec<String>) {
    let sim = VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &RigErrors::none(),
        CrossNoise::default(),
        1,
    )
    .unwrap();
    let rig = dir.join("rig.ron");
    std::fs::write(
        &rig,
        ron::ser::to_string_pretty(&sim.nominal, Default::default()).unwrap(),
    )
    .unwrap();
    let write = |tag: &str, pose| {
        let crosses = sim.image_crosses_exact(&pose).unwrap();
        ["k", "p", "q"]
            .iter()
            .zip(crosses)
            .map(|(s, c)| {
                let path = dir.join(format!("{s}{tag}.json"));
                let text = format!(
                    "{{\"format\":1,\"center\":{{\"x\":{},\"y\":{}}},\"h_line\":{{\"angle_deg\":{}}},\"v_line\":{{\"angle_deg\":{}}}}}",
                    c.center_px[0], c.center_px[1], c.h_angle_deg, c.v_angle_deg
                );
                std::fs::write(&path, text).unwrap();
                path.display().to_string()
            })
            .collect::<Vec<_>>()
    };
    let r = write("0", pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros()));
    let c = write(
        "1",
        pose_from_xyz_abc(Vector3::new(0.0, 12.0, 0.0), Vector3::zeros()),
    );
    (rig.display().to_string(), r, c)
}

fn run(rig: &str, r: &[String], c: &[String]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_poselab"))
        .arg("lasercross")
        .arg(rig)
        .arg("--reference")
        .args(r)
        .arg("--current")
        .args(c)
        .args(["--format", "json"])
        .output()
        .unwrap()
}

#[test]
fn a_deviation_is_printed_and_bad_input_exits_with_2() {
    let dir = tempfile::tempdir().unwrap();
    let (rig, r, c) = write_inputs(dir.path());
    let out = run(&rig, &r, &c);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["translation_mm"]["y"].as_f64().unwrap() - 12.0).abs() < 1e-9);

    std::fs::write(&c[1], "{\"format\":1}").unwrap();
    let out = run(&rig, &r, &c);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("p (Y beam)"));
}
