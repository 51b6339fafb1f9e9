//! The layer rules of DESIGN.md, read from the source: every `crate::…`
//! path (in `use` declarations and in expressions) and every `super::…`
//! path that climbs out of a top-level module is resolved to the module it
//! names, and each rule is checked on it:
//!
//! - `pipeline` imports nothing of the crate outside `pipeline` (its test
//!   code may use `sim` for ground truth);
//! - `devices` imports only `pipeline`;
//! - `sim` imports only `pipeline`, `devices` and itself (never `project`,
//!   `workflows`, `formats`, `app`, `cli`);
//! - `workflows` never imports `app` or `cli`;
//! - `app` never imports `cli`; nor does `formats` (it holds every file
//!   reader and writer; `cli` and `app` only call it);
//! - `report` (certificates) imports only `pipeline`, `project`, `formats`
//!   and itself; `cli`, `app` and `workflows` may use it;
//! - outside `sim/`, non-test code names no sim module but the rig factory
//!   `sim::rig`;
//! - the GUI crates appear only in `app` (and `main.rs`).
//!
//! Each rule also has a test that plants a violation in a scratch tree and
//! checks that the scan reports it, so a broken scanner cannot pass.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const GUI_CRATES: &[&str] = &[
    "egui",
    "eframe",
    "egui_plot",
    "egui_dock",
    "egui_kittest",
    "rfd",
];

/// A path the scan found: the file, its line, whether it is test code, the
/// top-level module of the file and the module path it names.
#[derive(Debug, Clone)]
struct Reference {
    file: String,
    line: usize,
    in_test: bool,
    from: String,
    target: Vec<String>,
}

/// The module path of a source file (`src/app/stereo_panel/job.rs` →
/// `app::stereo_panel::job`; `mod.rs` is its folder).
fn module_path(root: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root).unwrap_or(file);
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts
        .last()
        .is_some_and(|p| p == "mod" || p == "lib" || p == "main")
    {
        parts.pop();
    }
    parts
}

/// The code of a line without its comment (doc links are not imports) and
/// without string literals.
fn code_of(line: &str) -> String {
    let mut out = String::new();
    let mut in_string = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        if in_string {
            if c == '\\' {
                chars.next();
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        if c == '"' {
            in_string = true;
            continue;
        }
        if c == '/' && chars.peek() == Some(&'/') {
            break;
        }
        out.push(c);
    }
    out
}

/// Expands `use` groups: `crate::{a::b, c::{d, e}}` → `crate::a::b`,
/// `crate::c::d`, `crate::c::e`. Other text passes through as paths found
/// by [`paths_in`].
fn expand_groups(prefix: &str, body: &str, out: &mut Vec<String>) {
    let mut depth = 0;
    let mut start = 0;
    let bytes: Vec<char> = body.chars().collect();
    let mut items = Vec::new();
    for (i, &c) in bytes.iter().enumerate() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(bytes[start..i].iter().collect::<String>());
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(bytes[start..].iter().collect::<String>());
    for item in items {
        let item = item.trim();
        if item.is_empty() {
            continue;
        }
        if let Some(open) = item.find('{') {
            let head = item[..open].trim().trim_end_matches("::");
            let inner = item[open + 1..].trim_end().trim_end_matches('}');
            expand_groups(&format!("{prefix}{head}::"), inner, out);
        } else {
            out.push(format!("{prefix}{item}"));
        }
    }
}

/// Every `crate::…` / `super::…` path in a piece of code, groups expanded.
fn paths_in(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let chars: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let rest: String = chars[i..].iter().collect();
        let starts_word = i == 0
            || !(chars[i - 1].is_alphanumeric() || chars[i - 1] == '_' || chars[i - 1] == ':');
        let keyword = ["crate::", "super::"]
            .into_iter()
            .find(|k| rest.starts_with(k));
        if let (true, Some(_)) = (starts_word, keyword) {
            // Take the path up to its end; a `{` opens a group.
            let mut j = i;
            let mut depth = 0;
            while j < chars.len() {
                let c = chars[j];
                if c == '{' {
                    depth += 1;
                } else if c == '}' {
                    if depth == 0 {
                        break;
                    }
                    depth -= 1;
                    if depth == 0 {
                        j += 1;
                        break;
                    }
                } else if depth == 0 && !(c.is_alphanumeric() || c == '_' || c == ':' || c == '*') {
                    break;
                }
                j += 1;
            }
            let path: String = chars[i..j].iter().collect();
            if let Some(open) = path.find('{') {
                let head = &path[..open];
                let inner = path[open + 1..].trim_end_matches('}');
                expand_groups(head, inner, &mut out);
            } else {
                out.push(path);
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

/// Resolves a path to a crate-absolute module path (segments after
/// `crate`), given the module of the file it is written in.
fn resolve(path: &str, module: &[String]) -> Vec<String> {
    let segments: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
    if segments.first() == Some(&"crate") {
        return segments[1..].iter().map(|s| s.to_string()).collect();
    }
    let supers = segments.iter().take_while(|s| **s == "super").count();
    let keep = module.len().saturating_sub(supers);
    let mut resolved: Vec<String> = module[..keep].to_vec();
    resolved.extend(segments[supers..].iter().map(|s| s.to_string()));
    resolved
}

/// Scans one file's text.
fn scan_text(
    root: &Path,
    file: &Path,
    text: &str,
    refs: &mut Vec<Reference>,
    gui: &mut Vec<Reference>,
) {
    let module = module_path(root, file);
    let from = module.first().cloned().unwrap_or_default();
    // Test-only files by name: `tests.rs`, `*_tests.rs`, `test_support.rs`,
    // anything under a `tests/` folder.
    let file_is_test = file
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n == "tests.rs" || n.ends_with("_tests.rs") || n.starts_with("test_"))
        || file.components().any(|c| c.as_os_str() == "tests");
    // Inline `mod name { … }` blocks extend the module path (`super::`
    // inside `mod tests` names the file's own module).
    let mut inline: Vec<(String, i64)> = Vec::new();
    // A `#[cfg(test)] mod x { … }` block is test code until its braces close.
    let mut pending_cfg_test = false;
    let mut test_depth: Option<i64> = None;
    let mut depth: i64 = 0;
    // Statements may span lines: collect a `use` until its `;`.
    let mut statement = String::new();
    let mut statement_line = 0;
    for (i, line) in text.lines().enumerate() {
        let code = code_of(line);
        let trimmed = code.trim();
        if trimmed.starts_with("#[cfg(test)]") {
            pending_cfg_test = true;
        } else if pending_cfg_test && trimmed.starts_with("mod ") && trimmed.ends_with('{') {
            test_depth = Some(depth);
            pending_cfg_test = false;
        } else if !trimmed.is_empty() && !trimmed.starts_with("#[") {
            pending_cfg_test = false;
        }
        let inline_mod = trimmed
            .trim_start_matches("pub ")
            .strip_prefix("mod ")
            .and_then(|rest| rest.strip_suffix('{'))
            .map(|name| name.trim().to_string());
        if let Some(name) = inline_mod {
            inline.push((name, depth));
        }
        let mut module_here = module.clone();
        module_here.extend(inline.iter().map(|(n, _)| n.clone()));
        let in_test = file_is_test || test_depth.is_some();
        if statement.is_empty() {
            statement_line = i + 1;
        }
        statement.push_str(&code);
        statement.push(' ');
        let open = statement.matches('{').count();
        let close = statement.matches('}').count();
        let is_use = statement.trim_start().starts_with("use ")
            || statement.trim_start().starts_with("pub use ")
            || statement.trim_start().starts_with("pub(crate) use ")
            || statement.trim_start().starts_with("pub(super) use ");
        if is_use && !statement.contains(';') && open >= close {
            // A multi-line use: wait for its end.
        } else {
            for path in paths_in(&statement) {
                refs.push(Reference {
                    file: file.display().to_string(),
                    line: statement_line,
                    in_test,
                    from: from.clone(),
                    target: resolve(&path, &module_here),
                });
            }
            for krate in GUI_CRATES {
                let stmt = statement.trim_start();
                let named = stmt.contains(&format!("{krate}::"))
                    && !stmt.contains(&format!("_{krate}::"))
                    || stmt.starts_with(&format!("use {krate}::"))
                    || stmt.starts_with(&format!("use ::{krate}::"));
                if named {
                    gui.push(Reference {
                        file: file.display().to_string(),
                        line: statement_line,
                        in_test,
                        from: from.clone(),
                        target: vec![krate.to_string()],
                    });
                }
            }
            statement.clear();
        }
        for c in code.chars() {
            if c == '{' {
                depth += 1;
            } else if c == '}' {
                depth -= 1;
                if test_depth == Some(depth) {
                    test_depth = None;
                }
                if inline.last().is_some_and(|(_, d)| *d == depth) {
                    inline.pop();
                }
            }
        }
    }
}

fn scan_dir(root: &Path, dir: &Path, refs: &mut Vec<Reference>, gui: &mut Vec<Reference>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            scan_dir(root, &path, refs, gui);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            scan_text(root, &path, &text, refs, gui);
        }
    }
}

/// Every rule broken in the tree under `root` (a `src/`), one line each.
fn violations(root: &Path) -> Vec<String> {
    let mut refs = Vec::new();
    let mut gui = Vec::new();
    scan_dir(root, root, &mut refs, &mut gui);
    let mut out = BTreeSet::new();
    for r in &refs {
        let Some(to) = r.target.first().map(String::as_str) else {
            continue;
        };
        let from = r.from.as_str();
        let broken = match from {
            "pipeline" => to != "pipeline" && !(r.in_test && to == "sim"),
            "devices" => !matches!(to, "devices" | "pipeline"),
            "sim" => !matches!(to, "sim" | "pipeline" | "devices"),
            "workflows" => matches!(to, "app" | "cli"),
            "app" | "formats" => to == "cli",
            "report" => !matches!(to, "report" | "pipeline" | "project" | "formats"),
            _ => false,
        };
        let names_sim_type = from != "sim"
            && to == "sim"
            && !r.in_test
            && from != "pipeline"
            && r.target.get(1).map(String::as_str) != Some("rig");
        if broken {
            out.insert(format!(
                "{}:{}: {from} imports crate::{}",
                r.file,
                r.line,
                r.target.join("::")
            ));
        }
        if names_sim_type {
            out.insert(format!(
                "{}:{}: {from} names crate::{} (only the rig factory sim::rig is open outside sim/)",
                r.file,
                r.line,
                r.target.join("::")
            ));
        }
    }
    for g in &gui {
        if g.from != "app" && g.from != "main" && !g.in_test {
            out.insert(format!(
                "{}:{}: {} uses the GUI crate {}",
                g.file, g.line, g.from, g.target[0]
            ));
        }
    }
    out.into_iter().collect()
}

/// The module-level import graph inside one folder: `a` → `b` when a file
/// of the folder imports a sibling. Returns the pairs that import each
/// other (a loop).
fn sibling_loops(root: &Path) -> Vec<String> {
    let mut refs = Vec::new();
    let mut gui = Vec::new();
    scan_dir(root, root, &mut refs, &mut gui);
    let mut edges = BTreeSet::new();
    for r in refs.iter().filter(|r| !r.in_test) {
        let module = module_path(root, Path::new(&r.file));
        if module.len() < 2 || r.target.len() < module.len() {
            continue;
        }
        let parent = &module[..module.len() - 1];
        if r.target[..parent.len()] == *parent {
            let from = module[module.len() - 1].clone();
            let to = r.target[parent.len()].clone();
            if from != to {
                edges.insert((parent.join("::"), from, to));
            }
        }
    }
    let mut loops = Vec::new();
    for (parent, a, b) in &edges {
        if a < b && edges.contains(&(parent.clone(), b.clone(), a.clone())) {
            loops.push(format!("{parent}: {a} <-> {b}"));
        }
    }
    loops
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn the_crate_keeps_every_layer_rule() {
    let v = violations(&src());
    assert!(v.is_empty(), "layer rules broken:\n{}", v.join("\n"));
}

#[test]
fn no_two_modules_of_a_folder_import_each_other() {
    let loops = sibling_loops(&src());
    assert!(loops.is_empty(), "import loops:\n{}", loops.join("\n"));
}

/// A scratch `src/` with one planted file.
fn planted(path: &str, text: &str) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join(path);
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    std::fs::write(&file, text).unwrap();
    violations(dir.path())
}

#[test]
fn a_planted_violation_of_each_rule_is_found() {
    let cases = [
        ("pipeline/targets/x.rs", "use crate::project::Project;"),
        (
            "pipeline/x.rs",
            "fn f() { let _ = crate::sim::rig::VirtualRig::new(1); }",
        ),
        ("devices/x.rs", "use crate::sim::rig::VirtualRig;"),
        (
            "devices/x.rs",
            "use crate::{pipeline::image::GrayImage, project::Project};",
        ),
        ("sim/x.rs", "use crate::project::PoseSample;"),
        ("sim/robot/x.rs", "use crate::workflows::job::JobContext;"),
        ("sim/x.rs", "use crate::formats::FormatError;"),
        ("workflows/x.rs", "use crate::cli::OutputFormat;"),
        (
            "workflows/x.rs",
            "use crate::{\n    app::Tab,\n    pipeline::image::GrayImage,\n};",
        ),
        ("app/x.rs", "fn f() { crate::cli::repeatability::run(); }"),
        ("formats/x.rs", "use crate::cli::CliError;"),
        ("app/panel/x.rs", "use super::super::super::cli::CliError;"),
        (
            "sim/x.rs",
            "mod inner {\n    fn f() { super::super::super::project::Project::default(); }\n}",
        ),
        ("app/x.rs", "use crate::sim::stereo_rig::VirtualStereoRig;"),
        (
            "cli/x.rs",
            "use crate::sim::{rig::VirtualRig, pose_meter::VirtualPoseMeter};",
        ),
        (
            "workflows/x.rs",
            "use crate::sim::robot::virtual_robot::VirtualRobot;",
        ),
        ("sim/x.rs", "use egui::Color32;"),
        ("workflows/x.rs", "fn f(ui: &mut egui::Ui) {}"),
        ("pipeline/x.rs", "use rfd::FileDialog;"),
        ("report/x.rs", "use crate::sim::rig::VirtualRig;"),
        ("report/pdf/x.rs", "use crate::cli::CliError;"),
        ("report/x.rs", "use crate::workflows::job::JobContext;"),
        ("report/x.rs", "fn f() { crate::app::Tab::default(); }"),
    ];
    for (path, text) in cases {
        let found = planted(path, text);
        assert_eq!(found.len(), 1, "{path}: {text:?} gave {found:?}");
    }
}

#[test]
fn allowed_paths_are_not_reported() {
    let cases = [
        ("pipeline/x.rs", "use crate::pipeline::image::GrayImage;"),
        (
            "pipeline/x.rs",
            "#[cfg(test)]\nmod tests {\n    use crate::sim::ellipse_render::render_targets;\n}",
        ),
        (
            "pipeline/targets/tests.rs",
            "use crate::sim::ellipse_render::render_targets;",
        ),
        ("devices/x.rs", "use crate::pipeline::image::GrayImage;"),
        (
            "sim/x.rs",
            "use crate::devices::Robot;\nuse crate::pipeline::iso9283::TestPlan;",
        ),
        (
            "workflows/x.rs",
            "use crate::sim::rig::VirtualRig;\nuse crate::project::Project;",
        ),
        (
            "app/x.rs",
            "use crate::workflows::job::Job;\nuse egui::Color32;",
        ),
        (
            "app/x.rs",
            "//! Draws what [`crate::cli::targets`] prints.\nfn f() {}",
        ),
        ("app/x.rs", "fn f() { let s = \"crate::cli::x\"; }"),
        (
            "cli/x.rs",
            "use crate::sim::rig::{PoseMeterKind, VirtualRig};",
        ),
        (
            "workflows/x.rs",
            "#[cfg(test)]\nmod tests {\n    use crate::sim::robot::virtual_robot::VirtualRobot;\n}",
        ),
        (
            "report/x.rs",
            "use crate::pipeline::iso9283::repeatability;\nuse crate::project::Project;\nuse crate::formats::csv_table::CsvTable;\nuse super::model::Certificate;",
        ),
        ("cli/x.rs", "use crate::report::build_certificate;"),
        ("workflows/x.rs", "use crate::report::pdf::write_pdf;"),
        ("app/x.rs", "use crate::report::preview::render_page_png;"),
    ];
    for (path, text) in cases {
        let found = planted(path, text);
        assert!(found.is_empty(), "{path}: {text:?} gave {found:?}");
    }
}

#[test]
fn a_planted_import_loop_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("pipeline/stripe");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("sections.rs"), "use super::steger::Ridge;").unwrap();
    std::fs::write(
        folder.join("steger.rs"),
        "use crate::pipeline::stripe::sections::Section;",
    )
    .unwrap();
    std::fs::write(folder.join("mod.rs"), "pub mod sections;\npub mod steger;").unwrap();
    assert_eq!(
        sibling_loops(dir.path()),
        vec!["pipeline::stripe: sections <-> steger".to_string()]
    );
    std::fs::write(folder.join("steger.rs"), "use super::profile::Profile;").unwrap();
    assert!(sibling_loops(dir.path()).is_empty());
}
