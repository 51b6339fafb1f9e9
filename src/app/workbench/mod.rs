//! The workbench shell: menu bar, project tree, dockable tabs, status bar,
//! dialogs. It holds state in plain structs, draws it each frame, executes
//! the frame's [`Command`]s, and hands long work to [`crate::workflows::job`].

mod dialogs;
mod execute;
mod menu;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui_dock::{DockArea, DockState};

use super::command::Command;
use super::file_dialog::{FileDialog, FilePurpose};
use super::help::HelpWindow;
pub use super::panels::Panels;
use super::recent::RecentProjects;
use super::tab::Tab;
use super::tabs::Viewer;
use crate::pipeline::image::GrayImage;
use crate::project::Project;
use crate::workflows::job::{Job, JobError, JobState, Progress};

/// The project opened when none is named.
pub const DEMO_PROJECT: &str = "projects/demo.ron";

/// What a background job hands back to the shell.
pub enum JobOutput {
    /// A decoded image and where it came from.
    Image(PathBuf, GrayImage),
}

/// A message in the status bar.
#[derive(Debug, Clone, PartialEq)]
pub struct StatusMessage {
    /// The text.
    pub text: String,
    /// Whether it reports a failure.
    pub is_error: bool,
}

/// An action waiting for the answer to "save changes?".
#[derive(Debug, Clone, PartialEq)]
enum Pending {
    Command(Command),
    Close,
}

/// The workbench.
pub struct Workbench {
    /// The open project.
    pub project: Project,
    /// Its file, if it has one.
    pub project_path: Option<PathBuf>,
    /// The project as last loaded or saved: unsaved changes are the
    /// difference (derived, never a flag to forget).
    saved: Project,
    /// Recently opened projects.
    pub recent: RecentProjects,
    /// Dark (true) or light theme.
    pub dark_theme: bool,
    /// Whether the project tree is shown (View → Project tree).
    pub show_tree: bool,
    dock: DockState<Tab>,
    /// Panel state.
    pub panels: Panels,
    /// The last status message.
    pub status: Option<StatusMessage>,
    job: Option<(String, Job<JobOutput>)>,
    job_progress: Progress,
    /// Whether the About window is open.
    pub about_open: bool,
    /// The help window.
    pub help: HelpWindow,
    open_path_window: Option<String>,
    pending: Option<Pending>,
    /// What to do once the project has a file (Save on a new project opens
    /// the file dialog first).
    after_save: Option<Pending>,
    /// The open file dialog, if any.
    pub file_dialog: Option<FileDialog>,
    /// The title last sent to the window (`*` while unsaved).
    shown_title: String,
    close_confirmed: bool,
    commands: Vec<Command>,
}

impl Workbench {
    /// A workbench on `project`, loaded from `path` (if any).
    pub fn new(project: Project, path: Option<PathBuf>, recent: RecentProjects) -> Self {
        // What a new user sees first: the virtual rig's laser cross measured,
        // the other measurements one click away.
        let dock = DockState::new(Tab::ALL.to_vec());
        Self {
            saved: project.clone(),
            project,
            project_path: path,
            recent,
            dark_theme: true,
            show_tree: true,
            dock,
            panels: Panels::default(),
            status: None,
            job: None,
            job_progress: Progress::default(),
            about_open: false,
            help: HelpWindow::default(),
            open_path_window: None,
            pending: None,
            after_save: None,
            file_dialog: None,
            shown_title: String::new(),
            close_confirmed: false,
            commands: Vec::new(),
        }
    }

    /// Opens `path`, or the demo project when `None`. A project that cannot
    /// be read leaves an empty project and the error in the status bar.
    pub fn open(path: Option<PathBuf>, recent: RecentProjects) -> Self {
        let path = path.unwrap_or_else(|| PathBuf::from(DEMO_PROJECT));
        match Project::load(&path) {
            Ok(project) => {
                let mut wb = Self::new(project, Some(path.clone()), recent);
                wb.recent.add(&path);
                wb.info(format!("Opened {}", shown_path(&path)));
                wb
            }
            Err(e) => {
                let mut wb = Self::new(Project::default(), None, recent);
                wb.error(e.to_string());
                wb
            }
        }
    }

    /// Whether the project differs from its file.
    pub fn has_unsaved_changes(&self) -> bool {
        self.project != self.saved
    }

    /// The project's name and file, with `*` while it has unsaved changes.
    pub fn title(&self) -> String {
        let star = if self.has_unsaved_changes() { "*" } else { "" };
        match &self.project_path {
            Some(p) => format!("{star}{} — {}", self.project.name, shown_path(p)),
            None => format!("{star}{} — not saved yet", self.project.name),
        }
    }

    fn update_window_title(&mut self, ctx: &egui::Context) {
        let title = format!("{} — poselab {}", self.title(), crate::VERSION);
        if title != self.shown_title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.shown_title = title;
        }
    }

    /// Opens the workbench's file dialog for `purpose`, in the project's
    /// folder (else the working directory).
    fn open_file_dialog(&mut self, purpose: FilePurpose) {
        let dir = self
            .project_path
            .as_ref()
            .and_then(|p| p.parent())
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."));
        self.file_dialog = Some(FileDialog::new(purpose, dir));
    }

    /// The tab with keyboard focus (for F1).
    pub fn focused_tab(&mut self) -> Option<Tab> {
        self.dock.find_active_focused().map(|(_, tab)| *tab)
    }

    /// Queues a command for this frame.
    pub fn command(&mut self, command: Command) {
        self.commands.push(command);
    }

    /// The running job's name and latest progress.
    pub fn job_progress(&self) -> Option<(&str, &Progress)> {
        self.job
            .as_ref()
            .map(|(name, _)| (name.as_str(), &self.job_progress))
    }

    fn info(&mut self, text: impl Into<String>) {
        self.status = Some(StatusMessage {
            text: text.into(),
            is_error: false,
        });
    }

    fn error(&mut self, text: impl Into<String>) {
        self.status = Some(StatusMessage {
            text: text.into(),
            is_error: true,
        });
    }

    /// Draws one frame into the root `ui` and executes its commands.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        ctx.set_theme(if self.dark_theme {
            egui::Theme::Dark
        } else {
            egui::Theme::Light
        });
        self.poll_job();
        self.handle_dropped_files(&ctx);
        self.handle_close_request(&ctx);

        menu::shortcuts(&ctx, self);
        self.update_window_title(&ctx);
        egui::Panel::top("menu-bar").show(ui, |ui| menu::ui(ui, self));
        egui::Panel::bottom("status-bar").show(ui, |ui| self.status_bar_ui(ui));
        if self.show_tree {
            egui::Panel::left("project-tree")
                .resizable(true)
                .default_size(220.0)
                .show(ui, |ui| {
                    super::project_tree::ui(ui, &self.project, &mut self.commands)
                });
        }
        egui::CentralPanel::default().show(ui, |ui| {
            let mut viewer = Viewer {
                panels: &mut self.panels,
                project: &mut self.project,
                commands: &mut self.commands,
            };
            DockArea::new(&mut self.dock)
                .show_leaf_collapse_buttons(false)
                .show_leaf_close_all_buttons(false)
                .show_inside(ui, &mut viewer);
        });

        if let Some(record) = self.panels.handeye.take_accepted() {
            self.add_calibration(record);
        }
        self.dialogs_ui(&ctx);
        let commands = std::mem::take(&mut self.commands);
        if !commands.is_empty() {
            // Commands change what the next frame shows (a dialog, a tab).
            ctx.request_repaint();
        }
        for command in commands {
            self.execute(command, &ctx);
        }
    }

    fn status_bar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label("Rig: virtual rig");
            ui.separator();
            if let Some((name, _)) = &self.job {
                let p = &self.job_progress;
                ui.label(name.as_str());
                ui.add(
                    egui::ProgressBar::new(p.fraction)
                        .desired_width(160.0)
                        .text(p.text.as_str()),
                );
                if ui.small_button("Cancel").clicked() {
                    self.commands.push(Command::CancelJob);
                }
                ui.separator();
            }
            let panel_jobs = self.panels.job_statuses();
            for (i, status) in panel_jobs.iter().enumerate() {
                ui.label(status.name.as_str());
                ui.add(
                    egui::ProgressBar::new(status.progress.fraction)
                        .desired_width(160.0)
                        .text(status.progress.text.as_str()),
                );
                let cancel = egui::Button::new(if status.cancel.is_cancelling() {
                    "Cancelling…"
                } else {
                    "Cancel"
                })
                .small();
                if ui
                    .add_enabled(!status.cancel.is_cancelling(), cancel)
                    .on_hover_text(format!("Cancel job {}", i + 1))
                    .clicked()
                {
                    status.cancel.cancel();
                }
                ui.separator();
            }
            if self.job.is_none() && panel_jobs.is_empty() {
                ui.label("idle");
                ui.separator();
            }
            if self.has_unsaved_changes() {
                ui.label("unsaved changes");
                ui.separator();
            }
            if let Some(m) = &self.status {
                let color = if m.is_error {
                    ui.visuals().error_fg_color
                } else {
                    ui.visuals().text_color()
                };
                ui.colored_label(color, &m.text);
            }
        });
    }

    /// Adds a calibration with a new record id, numbering its name if the
    /// project has it already.
    pub fn add_calibration(&mut self, mut record: crate::project::CalibrationRecord) {
        record.id = self.project.new_record_id("cal");
        let base = record.name.clone();
        let mut n = 1;
        while self
            .project
            .calibrations
            .iter()
            .any(|c| c.name == record.name)
        {
            n += 1;
            record.name = format!("{base} {n}");
        }
        self.info(format!("Added calibration \"{}\"", record.name));
        self.project.calibrations.push(record);
    }

    /// Saves to the project's file (asking for one if it has none);
    /// returns whether it was saved.
    fn save_current(&mut self) -> bool {
        let path = match self.project_path.clone() {
            Some(p) => p,
            None => {
                self.open_file_dialog(FilePurpose::SaveProjectAs);
                return false;
            }
        };
        match self.project.save(&path) {
            Ok(()) => {
                self.saved = self.project.clone();
                // Deleted records are gone for good once the file is written.
                self.panels.records.trash.clear();
                self.recent.add(&path);
                self.info(format!("Saved {}", shown_path(&path)));
                self.project_path = Some(path);
                true
            }
            Err(e) => {
                self.error(e.to_string());
                false
            }
        }
    }

    fn start_job(&mut self, name: String, job: Job<JobOutput>) {
        if let Some((old, running)) = &self.job {
            running.cancel();
            self.info(format!("{old}: superseded"));
        }
        self.job_progress = Progress::default();
        self.job = Some((name, job));
    }

    fn poll_job(&mut self) {
        let Some((name, job)) = &mut self.job else {
            return;
        };
        match job.poll() {
            JobState::Running(p) => self.job_progress = p,
            JobState::Finished(result) => {
                let name = name.clone();
                self.job = None;
                self.job_finished(&name, result);
            }
            JobState::Done => self.job = None,
        }
    }

    fn job_finished(&mut self, name: &str, result: Result<JobOutput, JobError>) {
        match result {
            Ok(JobOutput::Image(path, image)) => {
                self.info(format!(
                    "Loaded {} ({}x{}, saturation {})",
                    path.display(),
                    image.width(),
                    image.height(),
                    image.saturation()
                ));
                self.panels.camera.set_image(Arc::new(image));
                self.commands.push(Command::ShowTab(Tab::Camera));
            }
            Err(JobError::Cancelled) => self.info(format!("{name}: cancelled")),
            Err(e) => self.error(e.to_string()),
        }
    }

    /// Blocks until the running job (if any) ends and hands its result to
    /// the shell, as the frame loop would; for tests, never the UI.
    pub fn finish_job_blocking(&mut self) {
        if let Some((name, job)) = self.job.take() {
            let result = job.wait();
            self.job_finished(&name, result);
        }
    }
}

pub use super::file_dialog::shown_path;

fn is_project_file(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ron"))
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
