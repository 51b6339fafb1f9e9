//! What the workbench does with a [`Command`]: project files, images and
//! exports, and the shell's own state (tabs, theme, windows).

use super::{file_name, shown_path, JobOutput, Pending, Workbench};
use crate::app::command::Command;
use crate::app::file_dialog::FilePurpose;
use crate::app::tab::Tab;
use crate::pipeline::image::GrayImage;
use crate::project::{Project, RecordKind};
use crate::workflows::job::{Job, JobError};

impl Workbench {
    /// Executes one command (also the test entry point). Commands that
    /// would replace the project ask about unsaved changes first.
    pub fn execute(&mut self, command: Command, ctx: &egui::Context) {
        let guarded = matches!(
            command,
            Command::NewProject | Command::OpenProject(_) | Command::OpenProjectDialog
        );
        if guarded && self.has_unsaved_changes() {
            self.pending = Some(Pending::Command(command));
            return;
        }
        match command {
            Command::NewProject
            | Command::OpenProjectDialog
            | Command::OpenProject(_)
            | Command::Save
            | Command::SaveQuietly
            | Command::SaveAsDialog
            | Command::SaveAs(_) => self.execute_project(command, ctx),
            Command::OpenImageDialog
            | Command::OpenImage(_)
            | Command::ExportRunsDialog
            | Command::ExportRuns(_)
            | Command::ExportRepeatabilityDialog { .. }
            | Command::ExportRepeatability { .. } => self.execute_file(command, ctx),
            Command::ShowTab(tab) => {
                if let Some(found) = self.dock.find_tab(&tab) {
                    // The tab was just found, so activating it cannot fail.
                    let _ = self.dock.set_active_tab(found);
                } else {
                    self.dock.push_to_focused_leaf(tab);
                }
            }
            Command::OpenRecord(id) => self.open_record(&id, ctx),
            Command::SetDarkTheme(dark) => self.dark_theme = dark,
            Command::ShowAbout => self.about_open = true,
            Command::ShowHelp(page) => {
                self.help.open = true;
                self.help.page = page;
            }
            Command::ShowOpenPath => self.open_path_window = Some(String::new()),
            Command::CancelJob => {
                if let Some((_, job)) = &self.job {
                    job.cancel();
                }
            }
            Command::Quit => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }

    /// A run opens in the Repeatability tab; a calibration (and anything
    /// else) in the Project tab's record view.
    fn open_record(&mut self, id: &str, ctx: &egui::Context) {
        let is_run = self
            .project
            .runs
            .iter()
            .any(|r| r.id == id && r.kind == RecordKind::Iso9283PoseTest);
        if is_run {
            match self.panels.repeatability.show_stored(&self.project, id) {
                Ok(()) => self.execute(Command::ShowTab(Tab::Repeatability), ctx),
                Err(e) => self.error(e),
            }
        } else {
            self.panels.records.selected = Some(id.to_string());
            self.execute(Command::ShowTab(Tab::Project), ctx);
        }
    }

    /// New, open and save.
    fn execute_project(&mut self, command: Command, ctx: &egui::Context) {
        match command {
            Command::NewProject => {
                self.panels = Default::default();
                self.project = Project::default();
                self.saved = self.project.clone();
                self.project_path = None;
                self.info("New project");
            }
            Command::OpenProjectDialog => self.open_file_dialog(FilePurpose::OpenProject),
            Command::OpenProject(path) => match Project::load(&path) {
                Ok(project) => {
                    // Panels show the old project's results and messages
                    // otherwise.
                    self.panels = Default::default();
                    self.saved = project.clone();
                    self.project = project;
                    self.recent.add(&path);
                    self.info(format!("Opened {}", shown_path(&path)));
                    self.project_path = Some(path);
                }
                Err(e) => self.error(e.to_string()),
            },
            Command::Save => {
                self.save_current();
            }
            Command::SaveQuietly => {
                if let Some(path) = self.project_path.clone() {
                    match self.project.save(&path) {
                        Ok(()) => self.saved = self.project.clone(),
                        Err(e) => self.error(e.to_string()),
                    }
                }
            }
            Command::SaveAsDialog => self.open_file_dialog(FilePurpose::SaveProjectAs),
            Command::SaveAs(path) => {
                let previous = self.project_path.replace(path);
                if self.save_current() {
                    if let Some(pending) = self.after_save.take() {
                        self.resume(pending, ctx);
                    }
                } else {
                    self.project_path = previous;
                }
            }
            _ => {}
        }
    }

    /// Images in, measurement runs out.
    fn execute_file(&mut self, command: Command, ctx: &egui::Context) {
        match command {
            Command::OpenImageDialog => self.open_file_dialog(FilePurpose::OpenImage),
            Command::OpenImage(path) => {
                let repaint = ctx.clone();
                let name = format!("Loading {}", file_name(&path));
                let job = Job::spawn(
                    &name,
                    move || repaint.request_repaint(),
                    move |job| {
                        job.progress(0.0, "decoding");
                        GrayImage::load(&path)
                            .map(|img| JobOutput::Image(path.clone(), img))
                            .map_err(|e| JobError::Failed(format!("{e}: {}", shown_path(&path))))
                    },
                );
                self.start_job(name, job);
            }
            Command::ExportRunsDialog => self.open_file_dialog(FilePurpose::ExportRuns),
            Command::ExportRepeatabilityDialog { results } => {
                self.open_file_dialog(FilePurpose::ExportRepeatability { results })
            }
            Command::ExportRepeatability { path, results } => {
                match self
                    .panels
                    .repeatability
                    .export(&self.project, &path, results)
                {
                    Ok(()) => self.info(format!("Exported {}", shown_path(&path))),
                    Err(e) => self.error(e),
                }
            }
            Command::ExportRuns(path) => {
                let samples: Vec<_> = self
                    .project
                    .runs
                    .iter()
                    .flat_map(|r| r.samples.iter().copied())
                    .collect();
                let text = crate::formats::measurement_csv::samples_to_csv(&samples);
                match std::fs::write(&path, text) {
                    Ok(()) => self.info(format!("Exported runs to {}", shown_path(&path))),
                    Err(e) => self.error(format!("cannot write {}: {e}", shown_path(&path))),
                }
            }
            _ => {}
        }
    }
}
