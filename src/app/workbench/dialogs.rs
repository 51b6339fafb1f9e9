//! The workbench's windows: the file dialog, About, open by path, the
//! unsaved-changes question, window close and dropped files.

use std::path::PathBuf;

use super::{is_project_file, Pending, Workbench};
use crate::app::command::Command;
use crate::app::file_dialog::{DialogOutcome, FileDialog, FileDialogMode, FilePurpose};

impl Workbench {
    pub(super) fn dialogs_ui(&mut self, ctx: &egui::Context) {
        self.help.show(ctx);
        if let Some(dialog) = &mut self.file_dialog {
            match dialog.show(ctx, system_dialog) {
                DialogOutcome::Open => {}
                DialogOutcome::Cancelled => {
                    self.file_dialog = None;
                    self.after_save = None;
                }
                DialogOutcome::Chosen(path) => {
                    let purpose = dialog.purpose;
                    self.file_dialog = None;
                    self.commands.push(command_for(purpose, path));
                }
            }
        }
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
                    ui.label("camera and hand-eye calibration, on the built-in virtual rig.");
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
                        } else if self.file_dialog.is_some() {
                            // A new project: resume once it is saved.
                            self.after_save = Some(pending.clone());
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

    pub(super) fn resume(&mut self, pending: Pending, ctx: &egui::Context) {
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

/// The desktop's own dialog for `dialog`'s purpose (rfd, through the XDG
/// portal); `None` if cancelled or there is no portal.
fn system_dialog(dialog: &FileDialog) -> Option<PathBuf> {
    let extensions = dialog.purpose.extensions();
    let rfd_dialog = rfd::FileDialog::new()
        .set_title(dialog.purpose.title())
        .set_directory(&dialog.dir)
        .add_filter("files", &extensions);
    match dialog.purpose.mode() {
        FileDialogMode::Open => rfd_dialog.pick_file(),
        FileDialogMode::Save => rfd_dialog.set_file_name(dialog.name.as_str()).save_file(),
    }
}

/// The command that does what the chosen file was asked for.
fn command_for(purpose: FilePurpose, path: PathBuf) -> Command {
    match purpose {
        FilePurpose::OpenProject => Command::OpenProject(path),
        FilePurpose::SaveProjectAs => Command::SaveAs(path),
        FilePurpose::OpenImage => Command::OpenImage(path),
        FilePurpose::ExportRuns => Command::ExportRuns(path),
        FilePurpose::ExportRepeatability { results } => {
            Command::ExportRepeatability { path, results }
        }
    }
}
