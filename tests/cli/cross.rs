//! Binary-level tests of `poselab cross`: exit codes and the JSON document.

use std::process::Command;

use poselab::pipeline::image::{BitDepth, GrayImage};
use poselab::sim::stripe_render::{render_cross, CrossScene};

fn poselab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_poselab"))
        .args(args)
        .output()
        .expect("run poselab")
}

fn scene(depth: BitDepth) -> CrossScene {
    let mut s = CrossScene::typical(11);
    s.sensor.width = 320;
    s.sensor.height = 240;
    s.center_x_px = 161.3;
    s.center_y_px = 118.8;
    if depth == BitDepth::Sixteen {
        s.sensor.depth = depth;
        s.h_peak_gray *= 257.0;
        s.v_peak_gray *= 257.0;
        s.sensor.background_gray *= 257.0;
        s.sensor.noise_gray *= 257.0;
    }
    s
}

#[test]
fn finds_the_cross_in_8_and_16_bit_png() {
    let dir = tempfile::tempdir().unwrap();
    for (depth, method) in [
        (BitDepth::Eight, "igcf"),
        (BitDepth::Sixteen, "steger"),
        (BitDepth::Eight, "gray-gravity"),
        (BitDepth::Eight, "gaussian"),
        (BitDepth::Eight, "log-parabola"),
    ] {
        let path = dir.path().join("k0.png");
        render_cross(&scene(depth))
            .unwrap()
            .save_png(&path)
            .unwrap();
        let p = path.to_str().unwrap();
        let out = poselab(&["cross", p, "--format", "json", "--method", method]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["format"], 1);
        assert_eq!(v["image"], p);
        // ~500 sections on this small image: 1-sigma ≈ 0.003 px; 0.02 is > 5
        // sigma. The three-point log-parabola sits on the clipped plateau of
        // this saturated stripe and quantises its centres to half pixels,
        // which a 0.8° tilt averages only over ~4 phase cycles: 0.1 px.
        let tol = if method == "log-parabola" { 0.1 } else { 0.02 };
        assert!(
            (v["center"]["x"].as_f64().unwrap() - 161.3).abs() < tol,
            "{method}: {v}"
        );
        assert!(
            (v["center"]["y"].as_f64().unwrap() - 118.8).abs() < tol,
            "{method}: {v}"
        );
    }
}

#[test]
fn default_method_and_bad_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.png");
    render_cross(&scene(BitDepth::Eight))
        .unwrap()
        .save_png(&good)
        .unwrap();
    let out = poselab(&["cross", good.to_str().unwrap(), "--format", "json"]);
    assert_eq!(out.status.code(), Some(0));

    let garbage = dir.path().join("garbage.png");
    std::fs::write(&garbage, b"not a png").unwrap();
    let white = dir.path().join("white.png");
    GrayImage::filled(100, 80, BitDepth::Eight, 255)
        .unwrap()
        .save_png(&white)
        .unwrap();
    let missing = dir.path().join("missing.png");
    for path in [&garbage, &white, &missing] {
        let p = path.to_str().unwrap();
        let out = poselab(&["cross", p, "--format", "json"]);
        assert_eq!(out.status.code(), Some(2), "{p}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(p) && err.lines().count() == 1, "{err}");
        assert!(out.stdout.is_empty());
    }
    let out = poselab(&["cross", good.to_str().unwrap(), "--method", "nonsense"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn every_method_is_accepted_by_name_and_an_unknown_one_lists_them() {
    use poselab::pipeline::stripe::CenterMethod;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("k0.png");
    render_cross(&scene(BitDepth::Eight))
        .unwrap()
        .save_png(&path)
        .unwrap();
    let p = path.to_str().unwrap();
    let help = String::from_utf8(poselab(&["cross", "--help"]).stdout).unwrap();
    for m in CenterMethod::ALL {
        let out = poselab(&["cross", p, "--method", m.name()]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            m.name(),
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // Steger and log-parabola are the loosest on this small saturated
        // image (see finds_the_cross_in_8_and_16_bit_png): 0.1 px.
        assert!(
            (v["center"]["x"].as_f64().unwrap() - 161.3).abs() < 0.1,
            "{}: {v}",
            m.name()
        );
        assert!(help.contains(&format!("- {}:", m.name())), "{help}");
    }
    assert!(help.contains("[default: igcf-fused]"), "{help}");
    let out = poselab(&["cross", p, "--method", "igcf-turbo"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    let listed = CenterMethod::ALL.map(|m| m.name()).join(", ");
    assert!(
        err.contains("igcf-turbo") && err.contains(&format!("[possible values: {listed}]")),
        "{err}"
    );
}
