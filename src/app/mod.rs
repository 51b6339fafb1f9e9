//! The egui/eframe workbench (feature `gui`): the only module that draws.

/// Opens the workbench window on `project` (default `projects/demo.ron`).
pub fn run(project: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    let _ = project;
    anyhow::bail!("the workbench shell is being built")
}
