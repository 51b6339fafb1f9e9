//! The workbench's windows and native dialogs: About, open by path, the
//! unsaved-changes question, window close and dropped files.

use std::path::PathBuf;

use super::{is_project_file, Pending, Workbench};
use crate::app::command::Command;

impl Workbench {
    pub(super) fn dialogs_ui(&mut self, ctx: &egui::Context) {
        if self.about_open {
            let mut open = true;
            egui::Window::new("About poselab")
                .open(&mut open)
                .collapsible(false)
                .resizable(false)
                .show(ctx, |ui| {
                    ui.heading(format!("poselab {}", crate::VERSION));
                    ui.label("Metrology workbench for industrial-robot pose measurement:");
                    ui.label("laser-cross 6-DoF repeatability (ISO 9283), IR stereo targets,");
                    ui.label("camera and hand-eye calibration, online pose correction.");
                    ui.add_space(4.0);
                    ui.label("Units: mm and degrees in files; µm and arc-seconds on screen.");
                });
            self.about_open = open;
        }
        if let Some(mut text) = self.open_path_window.take() {
            let mut keep = true;
            egui::Window::new("Open file by path")
                .collapsible(false)
                .show(ctx, |ui| {
                    ui.label("A project (.ron) or an image (.png, .tif):");
                    ui.text_edit_singleline(&mut text);
                    ui.horizontal(|ui| {
                        if ui.button("Open").clicked() {
                            let path = PathBuf::from(text.trim());
                            self.commands.push(if is_project_file(&path) {
                                Command::OpenProject(path)
                            } else {
                                Command::OpenImage(path)
                            });
                            keep = false;
                        }
                        if ui.button("Cancel").clicked() {
                            keep = false;
                        }
                    });
                });
            if keep {
                self.open_path_window = Some(text);
            }
        }
        if let Some(pending) = self.pending.clone() {
            let name = self.project.name.clone();
            egui::Modal::new(egui::Id::unique("save-changes")).show(ctx, |ui| {
                ui.heading("Unsaved changes");
                ui.label(format!("Save the changes to \"{name}\" first?"));
                ui.horizontal(|ui| {
                    if ui.button("Save").clicked() {
                        self.pending = None;
                        if self.save_current() {
                            self.resume(pending.clone(), ctx);
                        }
                    }
                    if ui.button("Discard").clicked() {
                        self.pending = None;
                        self.saved = self.project.clone();
                        self.resume(pending.clone(), ctx);
                    }
                    if ui.button("Cancel").clicked() {
                        self.pending = None;
                    }
                });
            });
        }
    }

    fn resume(&mut self, pending: Pending, ctx: &egui::Context) {
        match pending {
            Pending::Command(c) => self.execute(c, ctx),
            Pending::Close => {
                self.close_confirmed = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }

    pub(super) fn handle_close_request(&mut self, ctx: &egui::Context) {
        if ctx.input(|i| i.viewport().close_requested())
            && !self.close_confirmed
            && self.has_unsaved_changes()
        {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.pending = Some(Pending::Close);
        }
    }

    pub(super) fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        for path in dropped {
            self.commands.push(if is_project_file(&path) {
                Command::OpenProject(path)
            } else {
                Command::OpenImage(path)
            });
        }
    }
}

/// A native open dialog; `None` if cancelled or no dialog backend exists
/// (then the "Open file by path" window and drag-and-drop still work).
pub(super) fn pick_file(title: &str, filters: &[(&str, &[&str])]) -> Option<PathBuf> {
    let mut dialog = rfd::FileDialog::new().set_title(title);
    for (name, ext) in filters {
        dialog = dialog.add_filter(*name, ext);
    }
    dialog.pick_file()
}

/// A native save dialog; `None` if cancelled or unavailable.
pub(super) fn save_file(
    title: &str,
    default_name: &str,
    filters: &[(&str, &[&str])],
) -> Option<PathBuf> {
    let mut dialog = rfd::FileDialog::new()
        .set_title(title)
        .set_file_name(default_name);
    for (name, ext) in filters {
        dialog = dialog.add_filter(*name, ext);
    }
    dialog.save_file()
}
