//! `poselab seed-experiments`: the report's numbers against the virtual
//! rig's truth (small counts), its text tables, and bad arguments (exit 2).

use std::process::{Command, Output};

use serde_json::Value;

fn poselab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_poselab"))
        .arg("seed-experiments")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn json_report_is_sane_against_the_truth() {
    let out = poselab(&[
        "--pairs",
        "3",
        "--poses",
        "2",
        "--methods",
        "point-line,binary-centroid",
        "--format",
        "json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["format"], 1);
    assert_eq!(v["seed"], 0);

    // §3.2: sensor noise 1.5 levels and the tracker's 15 µm give ~0.03 px
    // residuals; the focal lengths within 3σ of the truth.
    let cameras = v["calibration"]["cameras"].as_array().unwrap();
    assert_eq!(cameras.len(), 2);
    for cam in cameras {
        assert!((0.01..0.06).contains(&f(&cam["rms_px"])), "{cam}");
        let params = cam["parameters"].as_array().unwrap();
        assert_eq!(params.len(), 9);
        for p in &params[..2] {
            let e = (f(&p["refined"]) - f(&p["truth"])).abs();
            assert!(e < 3.0 * f(&p["std"]), "{p}");
        }
    }
    let refined = f(&v["calibration"]["volume_rms_refined_mm"]);
    assert!(refined < f(&v["calibration"]["volume_rms_single_pass_mm"]));
    assert!(refined < 0.05, "{refined} mm");

    // §3.3: the two methods, then point-line with the single-pass rig;
    // 1–4 targets each. The tracker's σ√2 = 0.021 mm dominates the
    // gradient method; the binary centroid is ~0.1 mm at worst (CI run).
    let rows = v["distance"]["rows"].as_array().unwrap();
    let labels: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r["method"].as_str().unwrap(), r["rig"].as_str().unwrap()))
        .collect();
    assert_eq!(
        labels,
        [
            ("point-line", "refined"),
            ("binary-centroid", "refined"),
            ("point-line", "single-pass")
        ]
    );
    for row in rows {
        let limit = if row["method"] == "point-line" {
            0.1
        } else {
            0.4
        };
        let cells = row["cells"].as_array().unwrap();
        assert_eq!(cells.len(), 4);
        for (n, c) in cells.iter().enumerate() {
            assert_eq!(c["targets"], n + 1);
            assert_eq!(c["missed"], 0);
            assert!(f(&c["tracker"]["mean_abs_mm"]) < limit, "{row}");
            assert!(f(&c["truth"]["std_mm"]) < limit, "{row}");
        }
    }

    // §3.4: 4/8/18/30 targets; point-line RMS ~0.03 mm and ~0.03°
    // (4 targets) against the tracker, the binary centroid up to ~0.16 mm
    // and ~0.3° (4 targets).
    let blocks = v["six_d"]["blocks"].as_array().unwrap();
    let counts: Vec<u64> = blocks
        .iter()
        .map(|b| b["targets"].as_u64().unwrap())
        .collect();
    assert_eq!(counts, [4, 8, 18, 30]);
    for b in blocks {
        for m in b["methods"].as_array().unwrap() {
            let (mm, deg) = if m["method"] == "point-line" {
                (0.1, 0.1)
            } else {
                (0.5, 1.0)
            };
            let rms: Vec<f64> = m["tracker"].as_array().unwrap().iter().map(f).collect();
            assert!(rms[..3].iter().all(|&e| e < mm), "{m}");
            assert!(rms[3..].iter().all(|&e| e < deg), "{m}");
            assert_eq!(m["missed"], 0);
        }
    }
}

#[test]
fn text_report_has_the_three_tables() {
    let out = poselab(&["--pairs", "2", "--poses", "1", "--methods", "line"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "§3.2 calibration",
        "    fx 2801.300000",
        "§3.3 distance accuracy, 2 pairs",
        "  line                    0.",
        "§3.4 6D accuracy, RMS over 1 poses",
        "       30 line             0.",
    ] {
        assert!(text.contains(needle), "{needle:?} not in\n{text}");
    }
    // point-line not selected: no single-pass row.
    assert!(!text.contains("point-line, single pass"), "{text}");
}

#[test]
fn bad_arguments_exit_2_with_a_message() {
    for (args, message) in [
        (&["--pairs", "1"][..], "pairs"),
        (&["--poses", "0"][..], "poses"),
        (
            &["--methods", "point-line,blob"][..],
            "unknown target method",
        ),
        (&["--methods", "line,line"][..], "twice"),
        (&["--format", "csv"][..], "csv"),
        (&["--pairs", "-3"][..], "-3"),
    ] {
        let out = poselab(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
}
