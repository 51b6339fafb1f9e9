//! Binary-level checks of `poselab lasercross-screen`: a dot-grid image of
//! the virtual rig's screen k calibrates the screen, `--write` stores it in
//! the rig file atomically, bad input exits with status 2.

use std::path::Path;
use std::process::Command;

use nalgebra::Vector2;
use poselab::pipeline::image::{BitDepth, GrayImage};
use poselab::pipeline::lasercross::dot_grid::DotGridSpec;
use poselab::pipeline::lasercross::rig::LaserCrossRig;
use poselab::pipeline::lasercross::ScreenId;
use poselab::sim::lasercross_rig::VirtualLaserCrossRig;
use poselab::sim::screen_dot_grid::{default_look, render_screen_dot_grid};

/// `poselab lasercross-screen RIG --screen SCREEN IMAGE` with `extra`
/// arguments (`--pitch-mm 5` unless `extra` gives a pitch).
fn run(rig: &str, screen: &str, image: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![rig, "--screen", screen, image];
    if !extra.iter().any(|a| a.starts_with("--pitch-mm")) {
        args.extend(["--pitch-mm", "5"]);
    }
    args.extend(extra);
    Command::new(env!("CARGO_BIN_EXE_poselab"))
        .arg("lasercross-screen")
        .args(args)
        .output()
        .unwrap()
}

/// The JSON output of a successful run.
fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn write_rig(path: &Path, rig: &LaserCrossRig) {
    std::fs::write(
        path,
        ron::ser::to_string_pretty(rig, Default::default()).unwrap(),
    )
    .unwrap();
}

#[test]
fn a_dot_grid_image_calibrates_the_screen_and_is_written_to_the_rig() {
    let dir = tempfile::tempdir().unwrap();
    let sim = VirtualLaserCrossRig::typical(1).unwrap();
    let rig_path = dir.path().join("rig.ron");
    write_rig(&rig_path, &sim.nominal);
    let before = std::fs::read_to_string(&rig_path).unwrap();
    let grid = render_screen_dot_grid(
        &sim,
        ScreenId::K,
        &DotGridSpec::default(),
        &default_look(),
        4,
    )
    .unwrap();
    let image = dir.path().join("k_grid.png");
    grid.image.save_png(&image).unwrap();
    let rig = rig_path.to_str().unwrap();
    let img = image.to_str().unwrap();
    let out = run(rig, "k", img, &["--write", "--format", "json"]);
    let v = json_of(&out);
    assert_eq!(v["format"], 1);
    assert_eq!(v["screen"], "k");
    assert_eq!(v["written"], rig);
    let rms_um = v["rms_um"].as_f64().unwrap();
    let used = v["dots"]["used"].as_u64().unwrap();
    println!(
        "screen k: {used} dots, RMS {rms_um:.3} µm, k1 = {} ± {}",
        v["image_from_screen"]["distortion"]["k1"], v["parameter_sigma"]["k1"]
    );
    // Point-line on 20 px dots at noise 2: ~0.005 px per axis, 0.25 µm at
    // 20 px/mm; the RMS distance is √2 of that.
    assert!(rms_um < 0.6, "{rms_um}");
    assert!(used > 450, "{used}");
    assert_eq!(v["residuals"].as_array().unwrap().len() as u64, used);
    // The rig file now holds the calibrated map; the old one is kept.
    let written: LaserCrossRig =
        ron::from_str(&std::fs::read_to_string(&rig_path).unwrap()).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.path().join("rig.ron.bak")).unwrap(),
        before
    );
    let truth = &sim.truth.screens[0].image_from_screen;
    let fitted = &written.screens[0].image_from_screen;
    let mut worst = 0.0f64;
    for i in -12..=12 {
        for j in -10..=10 {
            let s = Vector2::new(i as f64 * 5.0, j as f64 * 5.0);
            let e =
                (fitted.image_from_screen(s).unwrap() - truth.image_from_screen(s).unwrap()).norm();
            worst = worst.max(e);
        }
    }
    println!("  written map vs truth over ±60 x ±50 mm: {worst:.4} px");
    // The believed (uncalibrated) map is ~0.4 px off at the edge.
    assert!(worst < 0.01, "{worst} px");
    assert_eq!(written.screens[1], sim.nominal.screens[1]);

    // CSV: the residual table.
    let out = run(rig, "k", img, &["--format", "csv"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("i,j,u_mm,v_mm,x_px,y_px,dx_px,dy_px,du_um,dv_um,outlier")
    );
    assert_eq!(lines.count() as u64, used);
}

#[test]
fn bad_input_exits_with_status_2_and_names_the_screen() {
    let dir = tempfile::tempdir().unwrap();
    let rig_path = dir.path().join("rig.ron");
    write_rig(&rig_path, &LaserCrossRig::default_rig());
    let rig = rig_path.to_str().unwrap();
    let blank = dir.path().join("blank.png");
    GrayImage::filled(2448, 2048, BitDepth::Eight, 20)
        .unwrap()
        .save_png(&blank)
        .unwrap();
    let out = run(rig, "q", blank.to_str().unwrap(), &[]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("q (Z beam)") && err.contains("no dots"),
        "{err}"
    );

    // An image of another size is not written into the rig.
    let small = dir.path().join("small.png");
    let grid = poselab::sim::screen_dot_grid::render_dot_grid(
        &poselab::pipeline::lasercross::image_from_screen::ImageFromScreen::square_on(
            640, 480, 10.0,
        ),
        &DotGridSpec::default(),
        &default_look(),
        1,
    )
    .unwrap();
    grid.image.save_png(&small).unwrap();
    let before = std::fs::read_to_string(&rig_path).unwrap();
    let out = run(rig, "p", small.to_str().unwrap(), &["--write"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("640x480") && err.contains("not written"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&rig_path).unwrap(), before);
    // Without --write it calibrates and warns.
    let out = run(rig, "p", small.to_str().unwrap(), &[]);
    let v = json_of(&out);
    assert!(v["warnings"][0].as_str().unwrap().contains("640x480"));
    assert!(v["written"].is_null());

    // A missing rig, a bad pitch, an unknown method.
    let out = run("nope.ron", "k", small.to_str().unwrap(), &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.ron"));
    let out = run(rig, "k", small.to_str().unwrap(), &["--pitch-mm=0"]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(rig, "k", small.to_str().unwrap(), &["--method", "magic"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("magic"));
}
