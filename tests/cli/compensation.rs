//! `poselab compensation fit|apply` at the binary level: a table of known
//! error compensated between its calibration steps, MODEL.ron written and
//! read back, and exit status 2 with line and column on bad input.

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

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let path = dir.path().join(name);
    std::fs::write(&path, text).expect("write table");
    path.display().to_string()
}

/// The known error (mm): a smooth ±60 µm shape, ±1 µm hysteresis.
fn error_mm(x: f64, forward: bool) -> f64 {
    0.06 * (x / 35.0).powi(3) + 0.01 * (x / 12.0).sin() + if forward { 1e-3 } else { -1e-3 }
}

/// Three runs over −35…35 mm in 5 mm steps, forward then backward, a
/// deterministic ±0.1 µm "noise"; a y axis of angles too.
fn table() -> String {
    let mut s = String::from("run,axis,step,direction,reference,measured\n");
    for run in 1..=3u32 {
        let mut step = 0;
        for (k, forward) in (0..15)
            .map(|k| (k, true))
            .chain((0..15).rev().map(|k| (k, false)))
        {
            step += 1;
            let x = -35.0 + 5.0 * k as f64;
            let wiggle = 1e-4 * (((run * 7 + step) % 5) as f64 - 2.0) / 2.0;
            let dir = if forward { "forward" } else { "backward" };
            s.push_str(&format!(
                "{run},x,{step},{dir},{x},{}\n",
                x + error_mm(x, forward) + wiggle
            ));
            let a = x / 7.0;
            s.push_str(&format!(
                "{run},a,{step},{dir},{a},{}\n",
                a + 0.01 * (a / 5.0).powi(3) + wiggle / 10.0
            ));
        }
    }
    s
}

#[test]
fn fit_writes_a_model_that_apply_uses_between_the_calibration_steps() {
    let dir = tempfile::tempdir().unwrap();
    let t = write(&dir, "t.csv", &table());
    let model = dir.path().join("model.ron").display().to_string();
    let (status, stdout, stderr) = poselab(&[
        "compensation",
        "fit",
        &t,
        "--out",
        &model,
        "--model",
        "csf",
        "--seed",
        "3",
    ]);
    assert_eq!(status, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["format"], 1);
    assert_eq!(v["model"], "csf");
    let x = &v["axes"][0];
    assert_eq!(
        (x["axis"].as_str(), x["unit"].as_str(), x["n"].as_u64()),
        (Some("x"), Some("mm"), Some(90))
    );
    assert!(x["esn"].is_null());
    // 0.06 + 0.01 sin(35/12) + 1e-3 at the ends, plus the wiggle.
    assert!(
        (x["raw_max_abs"].as_f64().unwrap() - 0.0633).abs() < 0.2e-3,
        "{x}"
    );
    assert!(x["cv_rms"].as_f64().unwrap() < 0.3e-3, "{x}");
    assert!(v["elapsed_ms"].as_f64().unwrap() >= 0.0);
    // Between the steps, backward then forward (directions from the order).
    let mut meas = String::from("axis,run,step,measured\n");
    let mut truth = Vec::new();
    for (k, x) in [12.5, -7.5, 3.0, 31.0].iter().enumerate() {
        let forward = k != 1;
        meas.push_str(&format!("x,1,{},{}\n", k + 1, x + error_mm(*x, forward)));
        truth.push(*x);
    }
    let m = write(&dir, "m.csv", &meas);
    let (status, stdout, stderr) = poselab(&["compensation", "apply", &model, &m]);
    assert_eq!(status, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for (r, t) in rows.iter().zip(&truth) {
        let c = r["compensated"].as_f64().unwrap();
        assert!((c - t).abs() < 0.3e-3, "{r} vs {t}");
    }
    let (status, stdout, _) = poselab(&["compensation", "apply", &model, &m, "--format", "csv"]);
    assert_eq!(status, 0);
    assert!(
        stdout.starts_with("axis,run,step,measured,compensated\nx,1,1,"),
        "{stdout}"
    );
}

#[test]
fn bad_input_is_exit_2_with_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.ron").display().to_string();
    let one_run = write(
        &dir,
        "one.csv",
        "axis,run,step,reference,measured\nx,1,1,0,0\nx,1,2,1,1\n",
    );
    let (status, _, stderr) = poselab(&["compensation", "fit", &one_run, "--out", &model]);
    assert_eq!(status, 2);
    assert!(
        stderr.contains("one.csv:2: run: axis x: only run 1"),
        "{stderr}"
    );
    let few = write(
        &dir,
        "few.csv",
        "axis,run,step,reference,measured\nx,1,1,0,0\nx,1,2,1,1\nx,2,1,0,0\nx,2,2,1,1\n",
    );
    let (status, _, stderr) = poselab(&["compensation", "fit", &few, "--out", &model]);
    assert_eq!(status, 2);
    assert!(
        stderr.contains("few.csv:2: measured: axis x: 4 rows at 2 distinct positions"),
        "{stderr}"
    );
    // Fit a good model, then apply it outside its range and to a missing axis.
    let t = write(&dir, "t.csv", &table());
    let (status, _, stderr) = poselab(&[
        "compensation",
        "fit",
        &t,
        "--out",
        &model,
        "--model",
        "polynomial",
    ]);
    assert_eq!(status, 0, "{stderr}");
    let m = write(&dir, "m.csv", "axis,run,step,measured\nx,1,1,0\nx,1,2,36\n");
    let (status, _, stderr) = poselab(&["compensation", "apply", &model, &m]);
    assert_eq!(status, 2);
    assert!(
        stderr.contains("m.csv:3: measured: axis x: measured 36 is outside the fitted range"),
        "{stderr}"
    );
    let m = write(&dir, "m2.csv", "axis,run,step,measured\nz,1,1,0\n");
    let (status, _, stderr) = poselab(&["compensation", "apply", &model, &m]);
    assert_eq!(status, 2);
    assert!(stderr.contains("m2.csv:2: axis: the model"), "{stderr}");
    let broken = write(&dir, "broken.ron", "(format: 1, model: Csf,\n seed: x)");
    let (status, _, stderr) = poselab(&["compensation", "apply", &broken, &m]);
    assert_eq!(status, 2);
    assert!(stderr.contains("broken.ron:2:"), "{stderr}");
}
