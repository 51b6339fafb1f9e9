//! `poselab triangulate` and `poselab calibrate-camera`: the output
//! documents (as library functions) and the binary's exit codes.

use std::process::Command;

use poselab::cli::calibrate_camera::calibrate_camera_output;
use poselab::cli::triangulate::triangulate_output;
use poselab::cli::{CliError, OutputFormat, EXIT_BAD_INPUT};
use poselab::formats::camera_file::{parse_camera, write_rig};
use poselab::sim::stereo_rig::{calibration_grid, StereoRigConfig, VirtualStereoRig};
use serde_json::Value;

fn rig(sigma_px: f64) -> VirtualStereoRig {
    VirtualStereoRig::new(StereoRigConfig {
        sigma_px,
        ..StereoRigConfig::default()
    })
    .unwrap()
}

fn obs_json(sim: &mut VirtualStereoRig) -> (String, Vec<nalgebra::Point3<f64>>) {
    let points: Vec<_> = calibration_grid(&sim.volume_centre(), 300.0)
        .into_iter()
        .step_by(11)
        .collect();
    let uv = sim.observe_points(&points).unwrap();
    let entries: Vec<Value> = uv
        .iter()
        .enumerate()
        .map(|(i, uv)| serde_json::json!({"id": format!("t{i}"), "uv": uv.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()}))
        .collect();
    (
        serde_json::json!({"format": 1, "points": entries}).to_string(),
        points,
    )
}

#[test]
fn triangulate_output_matches_formats_md() {
    let mut sim = rig(0.0);
    let rig_text = write_rig(&sim.cameras);
    let (obs, truth) = obs_json(&mut sim);
    let out =
        triangulate_output(&rig_text, "rig.json", &obs, "obs.json", OutputFormat::Json).unwrap();
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["format"], 1);
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), truth.len());
    for (p, t) in points.iter().zip(&truth) {
        let mut keys: Vec<&String> = p.as_object().unwrap().keys().collect();
        keys.sort();
        assert_eq!(keys, ["id", "reproj_rms_px", "x", "y", "z"]);
        let d = ((p["x"].as_f64().unwrap() - t.x).powi(2)
            + (p["y"].as_f64().unwrap() - t.y).powi(2)
            + (p["z"].as_f64().unwrap() - t.z).powi(2))
        .sqrt();
        assert!(d < 1e-9, "{d} mm");
        assert!(p["reproj_rms_px"].as_f64().unwrap() < 1e-9);
    }
    assert!(out.starts_with("{\"format\":1,\"points\":[{\"id\":\"t0\",\"x\":"));
    let csv =
        triangulate_output(&rig_text, "rig.json", &obs, "obs.json", OutputFormat::Csv).unwrap();
    assert!(csv.starts_with("id,x,y,z,reproj_rms_px\nt0,"));
}

#[test]
fn calibrate_camera_output_is_a_camera_file_with_uncertainties() {
    let mut sim = rig(0.02);
    let grid = calibration_grid(&sim.volume_centre(), 400.0);
    let uv = sim.observe_points(&grid).unwrap();
    let obs = serde_json::json!({
        "format": 1, "width": 2048, "height": 1536,
        "views": [{"object": grid.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
                   "image": uv.iter().map(|u| [u[0].x, u[0].y]).collect::<Vec<_>>()}]
    })
    .to_string();
    let out = calibrate_camera_output(&obs, "obs.json", OutputFormat::Json).unwrap();
    let camera = parse_camera(&out, "out.json").unwrap();
    let truth = sim.cameras[0];
    // 125 points with σ = 0.02 px: fx is known to ~0.3 px; 5 px is far
    // outside any honest error.
    assert!((camera.model.intrinsics.fx - truth.model.intrinsics.fx).abs() < 5.0);
    assert!(
        (camera.rig_from_camera.translation.vector - truth.rig_from_camera.translation.vector)
            .norm()
            < 5.0
    );
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["format"], 1);
    let rms = v["rms_px"].as_f64().unwrap();
    // RMS of 2D residual lengths ≈ σ√2 · sqrt((m − n)/m).
    assert!((0.02..0.035).contains(&rms), "rms {rms}");
    assert!(v["std"]["fx"].as_f64().unwrap() > 0.0);
    assert_eq!(v["views"].as_array().unwrap().len(), 1);
    assert!(v["views"][0]["camera_from_object"]["qw"].is_number());
    assert!(matches!(
        calibrate_camera_output(&obs, "obs.json", OutputFormat::Csv),
        Err(CliError {
            status: EXIT_BAD_INPUT,
            ..
        })
    ));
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
fn binary_exit_codes_and_key_paths() {
    let dir = tempfile::tempdir().unwrap();
    let mut sim = rig(0.0);
    let rig_path = dir.path().join("rig.json");
    std::fs::write(&rig_path, write_rig(&sim.cameras)).unwrap();
    let (obs, _) = obs_json(&mut sim);
    let obs_path = dir.path().join("obs.json");
    std::fs::write(&obs_path, &obs).unwrap();
    let (rig_s, obs_s) = (rig_path.to_str().unwrap(), obs_path.to_str().unwrap());

    let (code, stdout, _) = run(&["triangulate", rig_s, obs_s, "--format", "json"]);
    assert_eq!(code, 0);
    assert!(stdout.starts_with("{\"format\":1,"));

    // A non-unit quaternion in the second camera.
    let mut rig_value: Value = serde_json::from_str(&write_rig(&sim.cameras)).unwrap();
    rig_value["cameras"][1]["pose"]["qw"] = Value::from(0.5);
    let bad_rig = dir.path().join("bad_rig.json");
    std::fs::write(&bad_rig, rig_value.to_string()).unwrap();
    let (code, _, stderr) = run(&[
        "triangulate",
        bad_rig.to_str().unwrap(),
        obs_s,
        "--format",
        "json",
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("cameras[1].pose") && stderr.contains("bad_rig.json"),
        "{stderr}"
    );

    // A malformed number in the observations.
    let bad_obs = dir.path().join("bad_obs.json");
    std::fs::write(
        &bad_obs,
        "{\"format\":1,\"points\":[{\"id\":\"a\",\"uv\":[[1,2],[3,\"x\"]]}]}",
    )
    .unwrap();
    let (code, _, stderr) = run(&[
        "triangulate",
        rig_s,
        bad_obs.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("points[0].uv"), "{stderr}");

    // Diverging rays meet behind the cameras: refused with the point named.
    let behind = dir.path().join("behind.json");
    let c0 = sim.cameras[0].model.intrinsics;
    let c1 = sim.cameras[1].model.intrinsics;
    std::fs::write(
        &behind,
        format!(
            "{{\"format\":1,\"points\":[{{\"id\":\"p\",\"uv\":[[{},{}],[{},{}]]}}]}}",
            c0.cx - 600.0,
            c0.cy,
            c1.cx + 600.0,
            c1.cy
        ),
    )
    .unwrap();
    let (code, _, stderr) = run(&[
        "triangulate",
        rig_s,
        behind.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("points[0]"), "{stderr}");

    // calibrate-camera: a single planar view is refused with the reason;
    // a missing file and a wrong format version are bad input too.
    let planar = dir.path().join("planar.json");
    let board: Vec<[f64; 3]> = (0..30)
        .map(|i| [(i % 6) as f64 * 30.0, (i / 6) as f64 * 30.0, 2000.0])
        .collect();
    let image: Vec<[f64; 2]> = (0..30)
        .map(|i| [900.0 + (i % 6) as f64 * 40.0, 700.0 + (i / 6) as f64 * 40.0])
        .collect();
    std::fs::write(&planar, serde_json::json!({"format":1,"width":2048,"height":1536,"views":[{"object":board,"image":image}]}).to_string()).unwrap();
    let (code, _, stderr) = run(&[
        "calibrate-camera",
        planar.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("one planar view"), "{stderr}");
    let (code, _, _) = run(&["calibrate-camera", "/nonexistent/obs.json"]);
    assert_eq!(code, 2);
    let v2 = dir.path().join("v2.json");
    std::fs::write(
        &v2,
        "{\"format\":2,\"width\":2048,\"height\":1536,\"views\":[]}",
    )
    .unwrap();
    let (code, _, stderr) = run(&["calibrate-camera", v2.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(stderr.contains("format"), "{stderr}");
}
