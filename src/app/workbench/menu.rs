//! The menu bar: File, View, Help.

use super::{shown_path, Workbench};
use crate::app::command::Command;
use crate::app::tab::Tab;

/// Draws the menu bar; choices become commands.
pub fn ui(ui: &mut egui::Ui, wb: &mut Workbench) {
    let mut out = Vec::new();
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            if ui.button("New project").clicked() {
                out.push(Command::NewProject);
            }
            if ui.button("Open project…").clicked() {
                out.push(Command::OpenProjectDialog);
            }
            ui.menu_button("Recent projects", |ui| {
                if wb.recent.paths.is_empty() {
                    ui.label("none yet");
                }
                for path in &wb.recent.paths {
                    if ui.button(shown_path(path)).clicked() {
                        out.push(Command::OpenProject(path.clone()));
                    }
                }
            });
            ui.separator();
            if ui.button("Save").clicked() {
                out.push(Command::Save);
            }
            if ui.button("Save as…").clicked() {
                out.push(Command::SaveAsDialog);
            }
            ui.separator();
            if ui.button("Open image…").clicked() {
                out.push(Command::OpenImageDialog);
            }
            if ui.button("Open file by path…").clicked() {
                out.push(Command::ShowOpenPath);
            }
            ui.menu_button("Export", |ui| {
                if ui.button("Measurement runs (CSV)…").clicked() {
                    out.push(Command::ExportRunsDialog);
                }
            });
            ui.separator();
            if ui.button("Quit").clicked() {
                out.push(Command::Quit);
            }
        });
        ui.menu_button("View", |ui| {
            for tab in Tab::ALL {
                if ui.button(tab.title()).clicked() {
                    out.push(Command::ShowTab(tab));
                }
            }
            ui.separator();
            let mut dark = wb.dark_theme;
            if ui.checkbox(&mut dark, "Dark theme").changed() {
                out.push(Command::SetDarkTheme(dark));
            }
        });
        ui.menu_button("Help", |ui| {
            if ui.button("About poselab").clicked() {
                out.push(Command::ShowAbout);
            }
        });
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            let title = match &wb.project_path {
                Some(p) => format!("{} — {}", wb.project.name, shown_path(p)),
                None => format!("{} — not saved yet", wb.project.name),
            };
            ui.label(title);
        });
    });
    for c in out {
        wb.command(c);
    }
}
