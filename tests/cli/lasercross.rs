//! Binary-level checks of `poselab lasercross`: exit status and output.

use std::path::Path;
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

#[test]
fn camera_images_are_measured_and_an_image_without_a_cross_exits_with_2() {
    use poselab::pipeline::image::{BitDepth, GrayImage};
    use poselab::sim::lasercross_images::{render_rig_images, CrossLook};

    let dir = tempfile::tempdir().unwrap();
    let sim = VirtualLaserCrossRig::new(
        LaserCrossRig::default_rig(),
        &RigErrors::none(),
        CrossNoise::default(),
        1,
    )
    .unwrap();
    // The rig file is written with ron from the default rig.
    let rig = dir.path().join("rig.ron");
    std::fs::write(
        &rig,
        ron::ser::to_string_pretty(&LaserCrossRig::default_rig(), Default::default()).unwrap(),
    )
    .unwrap();
    let look = CrossLook::default();
    let write = |tag: &str, pose, seed| {
        let images = render_rig_images(&sim, &pose, &look, seed).unwrap();
        ["k", "p", "q"]
            .iter()
            .zip(images.images.iter())
            .map(|(s, image)| {
                let path = dir.path().join(format!("{s}{tag}.png"));
                image.save_png(&path).unwrap();
                path.display().to_string()
            })
            .collect::<Vec<_>>()
    };
    let r = write(
        "0",
        pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros()),
        1,
    );
    let c = write(
        "1",
        pose_from_xyz_abc(Vector3::new(12.0, -7.5, 4.0), Vector3::new(1.2, -0.8, 2.0)),
        2,
    );
    let rig = rig.display().to_string();
    let out = run(&rig, &r, &c);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let y = v["translation_mm"]["y"].as_f64().unwrap();
    let sy = v["translation_sigma_mm"]["y"].as_f64().unwrap();
    assert!((y + 7.5).abs() < 3.0 * sy + 1e-4, "{y} ± {sy}");
    assert!((v["rotation_deg"]["b"].as_f64().unwrap() + 0.8).abs() < 1e-3);
    // Six images: the sigmas come from the line fits, and the rig model
    // explains the crosses.
    assert_eq!(v["sigma_source"], "fit");
    assert_eq!(v["model_fit"]["ok"], true, "{v}");

    // A dark frame on screen q: no cross, exit 2 with the screen named.
    let (w, h) = (2448, 2048);
    GrayImage::filled(w, h, BitDepth::Eight, 20)
        .unwrap()
        .save_png(Path::new(&c[2]))
        .unwrap();
    let out = run(&rig, &r, &c);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("q (Z beam)") && err.contains("q1.png"),
        "{err}"
    );
}
