//! `poselab targets` at the binary level: exit codes and stdout/stderr
//! (the output's content is tested on the library side, `src/cli/targets.rs`).

use std::path::Path;
use std::process::Command;

use poselab::pipeline::image::{BitDepth, GrayImage};
use poselab::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

fn poselab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args(args)
        .output()
        .expect("run poselab")
}

fn write_targets_png(path: &Path, depth: BitDepth) {
    let params = RenderParams {
        depth,
        noise_sigma: 2.0,
        amplitude: if depth == BitDepth::Eight {
            180.0
        } else {
            45000.0
        },
        background: if depth == BitDepth::Eight {
            20.0
        } else {
            5000.0
        },
        ..RenderParams::default()
    };
    let t = [
        EllipseSpec {
            x: 40.4,
            y: 30.2,
            semi_major: 10.0,
            semi_minor: 9.0,
            angle_deg: 15.0,
        },
        EllipseSpec {
            x: 100.0,
            y: 60.0,
            semi_major: 7.0,
            semi_minor: 6.0,
            angle_deg: -40.0,
        },
    ];
    render_targets(140, 90, &t, &params, 4)
        .unwrap()
        .save_png(path)
        .unwrap();
}

#[test]
fn finds_targets_in_8_and_16_bit_pngs() {
    let dir = tempfile::tempdir().unwrap();
    for (name, depth) in [("a8.png", BitDepth::Eight), ("a16.png", BitDepth::Sixteen)] {
        let path = dir.path().join(name);
        write_targets_png(&path, depth);
        let out = poselab(&[
            "targets",
            path.to_str().unwrap(),
            "--method",
            "line",
            "--format",
            "json",
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["method"], "line");
        let t = v["targets"].as_array().unwrap();
        assert_eq!(t.len(), 2, "{v}");
        assert!((t[0]["x"].as_f64().unwrap() - 40.4).abs() < 0.05);
        assert!((t[1]["y"].as_f64().unwrap() - 60.0).abs() < 0.05);
    }
}

#[test]
fn csv_and_all_methods_exit_zero() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.png");
    write_targets_png(&path, BitDepth::Eight);
    let p = path.to_str().unwrap();
    let out = poselab(&["targets", p, "--all-methods", "--format", "csv"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 3, "{text}");
}

#[test]
fn an_image_without_targets_is_an_empty_list() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flat.png");
    GrayImage::filled(64, 64, BitDepth::Eight, 255)
        .unwrap()
        .save_png(&path)
        .unwrap();
    let out = poselab(&["targets", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["targets"].as_array().unwrap().len(), 0);
    assert_eq!(v["method"], "point-line");
}

#[test]
fn unreadable_input_exits_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.png");
    std::fs::write(&garbage, b"this is not a png").unwrap();
    let missing = dir.path().join("missing.png");
    for path in [&garbage, &missing] {
        let out = poselab(&["targets", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(path.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        assert!(out.stdout.is_empty());
    }
    let out = poselab(&[
        "targets",
        garbage.to_str().unwrap(),
        "--method",
        "fitEllipse",
    ]);
    assert_eq!(out.status.code(), Some(2));
}
