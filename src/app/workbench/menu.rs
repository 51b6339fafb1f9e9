//! The menu bar (File, View, Help) and the keyboard shortcuts.

use super::{shown_path, Workbench};
use crate::app::command::Command;
use crate::app::tab::Tab;
use egui::{Key, KeyboardShortcut, Modifiers};

/// Draws the menu bar; choices become commands.
pub fn ui(ui: &mut egui::Ui, wb: &mut Workbench) {
    let mut out = Vec::new();
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            if ui
                .add(egui::Button::new("New project").shortcut_text("Ctrl+N"))
                .clicked()
            {
                out.push(Command::NewProject);
            }
            if ui
                .add(egui::Button::new("Open project…").shortcut_text("Ctrl+O"))
                .clicked()
            {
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
            if ui
                .add(egui::Button::new("Save").shortcut_text("Ctrl+S"))
                .clicked()
            {
                out.push(Command::Save);
            }
            if ui
                .add(egui::Button::new("Save as…").shortcut_text("Ctrl+Shift+S"))
                .clicked()
            {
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
            ui.checkbox(&mut wb.show_tree, "Project tree")
                .on_hover_text("Show or hide the project tree on the left");
            let mut dark = wb.dark_theme;
            if ui.checkbox(&mut dark, "Dark theme").changed() {
                out.push(Command::SetDarkTheme(dark));
            }
        });
        ui.menu_button("Help", |ui| {
            if ui
                .add(egui::Button::new("Quick start").shortcut_text("F1"))
                .clicked()
            {
                out.push(Command::ShowHelp(None));
            }
            ui.menu_button("Tabs", |ui| {
                for tab in Tab::ALL {
                    if ui.button(tab.title()).clicked() {
                        out.push(Command::ShowHelp(Some(tab)));
                    }
                }
            });
            ui.separator();
            if ui.button("About poselab").clicked() {
                out.push(Command::ShowAbout);
            }
        });
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            ui.label(wb.title());
        });
    });
    for c in out {
        wb.command(c);
    }
}

/// The keyboard shortcuts the menus list, plus Esc to cancel the running
/// job (when no dialog is open to take it).
pub fn shortcuts(ctx: &egui::Context, wb: &mut Workbench) {
    // Ctrl+Shift+S first: Ctrl+S also matches it (extra Shift is allowed).
    let table = [
        (
            Modifiers::COMMAND | Modifiers::SHIFT,
            Key::S,
            Command::SaveAsDialog,
        ),
        (Modifiers::COMMAND, Key::S, Command::Save),
        (Modifiers::COMMAND, Key::O, Command::OpenProjectDialog),
        (Modifiers::COMMAND, Key::N, Command::NewProject),
    ];
    for (modifiers, key, command) in table {
        if ctx.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(modifiers, key))) {
            wb.command(command);
        }
    }
    if ctx.input_mut(|i| i.consume_key(Modifiers::NONE, Key::F1)) {
        let tab = wb.focused_tab();
        wb.command(Command::ShowHelp(tab));
    }
    if wb.file_dialog.is_none()
        && wb.job_progress().is_some()
        && ctx.input(|i| i.key_pressed(Key::Escape))
    {
        wb.command(Command::CancelJob);
    }
}
