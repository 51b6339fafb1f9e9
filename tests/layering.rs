//! The layering rules of DESIGN.md: `pipeline/` and `sim/` never mention the
//! GUI crates (CI also builds the library with `--no-default-features`,
//! which proves it by compilation; this test names the offending file), and
//! `app/` and `formats/` never reach into the command line (`formats/` holds
//! every file reader and writer; `cli/` and `app/` only call it).

use std::path::Path;

/// Every line of code (comments cut off) under `dir` that contains one of
/// `patterns`.
fn scan(dir: &Path, patterns: &[String], offenders: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            scan(&path, patterns, offenders);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                if patterns.iter().any(|p| code.contains(p.as_str())) {
                    offenders.push(format!("{}:{}: {}", path.display(), i + 1, line.trim()));
                }
            }
        }
    }
}

#[test]
fn pipeline_and_sim_do_not_use_gui_crates() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let patterns: Vec<String> = ["egui", "eframe", "rfd", "egui_plot", "egui_dock"]
        .iter()
        .flat_map(|krate| [format!("{krate}::"), format!("use {krate}")])
        .collect();
    let mut offenders = Vec::new();
    scan(&root.join("pipeline"), &patterns, &mut offenders);
    scan(&root.join("sim"), &patterns, &mut offenders);
    assert!(
        offenders.is_empty(),
        "GUI crates used below the app layer:\n{}",
        offenders.join("\n")
    );
}

#[test]
fn app_and_formats_do_not_use_the_cli() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let patterns = ["crate::cli".to_string(), "super::cli".to_string()];
    let mut offenders = Vec::new();
    scan(&root.join("app"), &patterns, &mut offenders);
    scan(&root.join("formats"), &patterns, &mut offenders);
    assert!(
        offenders.is_empty(),
        "the command line used by the app or the file formats:\n{}",
        offenders.join("\n")
    );
}
