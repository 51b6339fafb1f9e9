//! The layering rule of DESIGN.md: `pipeline/` and `sim/` never mention the
//! GUI crates. (CI also builds the library with `--no-default-features`,
//! which proves it by compilation; this test names the offending file.)

use std::path::Path;

fn scan(dir: &Path, offenders: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            scan(&path, offenders);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for krate in ["egui", "eframe", "rfd", "egui_plot", "egui_dock"] {
                    let used = code.contains(&format!("{krate}::"))
                        || code.contains(&format!("use {krate}"));
                    if used {
                        offenders.push(format!("{}:{}: {}", path.display(), i + 1, line.trim()));
                    }
                }
            }
        }
    }
}

#[test]
fn pipeline_and_sim_do_not_use_gui_crates() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut offenders = Vec::new();
    scan(&root.join("pipeline"), &mut offenders);
    scan(&root.join("sim"), &mut offenders);
    assert!(
        offenders.is_empty(),
        "GUI crates used below the app layer:\n{}",
        offenders.join("\n")
    );
}
