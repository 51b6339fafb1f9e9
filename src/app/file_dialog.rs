//! The workbench's own file dialog: a folder listing, a typed path, and
//! the system dialog as an option.
//!
//! rfd's native dialog goes through the XDG desktop portal on Linux; on a
//! plain X11 workstation without a portal it returns "no file" at once, so
//! Save as, Open and every export did nothing. This dialog is drawn by egui
//! itself, so it works wherever the workbench window does (and in the
//! headless snapshot tests); the system dialog stays one button away for
//! desktops that have one.

use std::path::{Path, PathBuf};

/// Open an existing file or name a file to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileDialogMode {
    /// Choose an existing file.
    Open,
    /// Name a file to write (asks before overwriting).
    Save,
}

/// What the chosen file is for; the shell turns it into a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilePurpose {
    /// File → Open….
    OpenProject,
    /// File → Save as….
    SaveProjectAs,
    /// File → Open image….
    OpenImage,
    /// File → Export → measurement runs.
    ExportRuns,
    /// The Repeatability tab's raw (`false`) or results (`true`) CSV.
    ExportRepeatability {
        /// Results table rather than raw samples.
        results: bool,
    },
}

impl FilePurpose {
    /// The dialog's title.
    pub fn title(self) -> &'static str {
        match self {
            FilePurpose::OpenProject => "Open project",
            FilePurpose::SaveProjectAs => "Save project as",
            FilePurpose::OpenImage => "Open image",
            FilePurpose::ExportRuns => "Export measurement runs (CSV)",
            FilePurpose::ExportRepeatability { results: false } => "Export raw samples (CSV)",
            FilePurpose::ExportRepeatability { results: true } => "Export results (CSV)",
        }
    }

    /// Open or save.
    pub fn mode(self) -> FileDialogMode {
        match self {
            FilePurpose::OpenProject | FilePurpose::OpenImage => FileDialogMode::Open,
            _ => FileDialogMode::Save,
        }
    }

    /// The file name offered when saving.
    pub fn default_name(self) -> &'static str {
        match self {
            FilePurpose::SaveProjectAs => "project.ron",
            FilePurpose::ExportRuns => "runs.csv",
            FilePurpose::ExportRepeatability { results: false } => "repeatability-raw.csv",
            FilePurpose::ExportRepeatability { results: true } => "repeatability-results.csv",
            FilePurpose::OpenProject | FilePurpose::OpenImage => "",
        }
    }

    /// The file kinds listed (lower-case extensions without the dot).
    pub fn extensions(self) -> Vec<&'static str> {
        match self {
            FilePurpose::OpenProject | FilePurpose::SaveProjectAs => vec!["ron"],
            FilePurpose::OpenImage => crate::pipeline::image::IMAGE_EXTENSIONS.to_vec(),
            FilePurpose::ExportRuns | FilePurpose::ExportRepeatability { .. } => vec!["csv"],
        }
    }
}

/// One row of the folder listing.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    name: String,
    is_dir: bool,
}

/// What the dialog did this frame.
#[derive(Debug, Clone, PartialEq)]
pub enum DialogOutcome {
    /// Still open.
    Open,
    /// Closed without a choice.
    Cancelled,
    /// This file was chosen.
    Chosen(PathBuf),
}

/// The dialog's state (plain data, drawn each frame).
#[derive(Debug, Clone)]
pub struct FileDialog {
    /// What the file is for.
    pub purpose: FilePurpose,
    /// The folder listed.
    pub dir: PathBuf,
    /// The file name typed or clicked (a full path is accepted too).
    pub name: String,
    /// List every file, not only the purpose's kinds.
    pub show_all: bool,
    entries: Vec<Entry>,
    listing_error: Option<String>,
    /// A save target that exists, waiting for "Replace".
    confirm_overwrite: Option<PathBuf>,
    /// Why the last choice was refused.
    pub problem: Option<String>,
}

impl FileDialog {
    /// A dialog for `purpose` starting in `dir`.
    pub fn new(purpose: FilePurpose, dir: PathBuf) -> Self {
        let mut dialog = Self {
            purpose,
            dir,
            name: purpose.default_name().to_string(),
            show_all: false,
            entries: Vec::new(),
            listing_error: None,
            confirm_overwrite: None,
            problem: None,
        };
        dialog.refresh();
        dialog
    }

    /// Re-reads the folder: sub-folders first, then the files of the
    /// purpose's kinds, each group by name; hidden entries left out.
    pub fn refresh(&mut self) {
        self.entries.clear();
        self.listing_error = None;
        let read = match std::fs::read_dir(&self.dir) {
            Ok(read) => read,
            Err(e) => {
                self.listing_error = Some(format!("cannot list {}: {e}", self.dir.display()));
                return;
            }
        };
        let extensions = self.purpose.extensions();
        for entry in read.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let is_dir = entry.path().is_dir();
            if !is_dir && !self.show_all && !has_extension(&name, &extensions) {
                continue;
            }
            self.entries.push(Entry { name, is_dir });
        }
        self.entries
            .sort_by(|a, b| b.is_dir.cmp(&a.is_dir).then(a.name.cmp(&b.name)));
    }

    /// The names listed (folders end in `/`), for tests.
    pub fn listing(&self) -> Vec<String> {
        self.entries
            .iter()
            .map(|e| {
                if e.is_dir {
                    format!("{}/", e.name)
                } else {
                    e.name.clone()
                }
            })
            .collect()
    }

    /// Enters a sub-folder or goes up (`..`).
    pub fn enter(&mut self, name: &str) {
        let next = if name == ".." {
            match self.dir.parent() {
                Some(parent) => parent.to_path_buf(),
                None => return,
            }
        } else {
            self.dir.join(name)
        };
        self.dir = next;
        self.confirm_overwrite = None;
        self.refresh();
    }

    /// The path the typed name stands for: absolute as typed, else in the
    /// listed folder; a saved file gets the purpose's extension when it has
    /// none (`results` → `results.csv`).
    pub fn target(&self) -> Option<PathBuf> {
        let typed = self.name.trim();
        if typed.is_empty() {
            return None;
        }
        let mut path = if Path::new(typed).is_absolute() {
            PathBuf::from(typed)
        } else {
            self.dir.join(typed)
        };
        if self.purpose.mode() == FileDialogMode::Save && path.extension().is_none() {
            if let Some(ext) = self.purpose.extensions().first() {
                path.set_extension(ext);
            }
        }
        Some(path)
    }

    /// Accepts the typed name: a folder is entered; an open dialog needs
    /// an existing file; a save dialog needs an existing folder and asks
    /// before replacing a file (`replace` answers that question).
    pub fn accept(&mut self, replace: bool) -> DialogOutcome {
        self.problem = None;
        let Some(path) = self.target() else {
            self.problem = Some("type or pick a file name".into());
            return DialogOutcome::Open;
        };
        // A typed folder is entered (before any extension is added).
        let typed = Path::new(self.name.trim());
        let as_typed = if typed.is_absolute() {
            typed.to_path_buf()
        } else {
            self.dir.join(typed)
        };
        if as_typed.is_dir() || path.is_dir() {
            self.dir = if as_typed.is_dir() { as_typed } else { path };
            self.name = self.purpose.default_name().to_string();
            self.refresh();
            return DialogOutcome::Open;
        }
        match self.purpose.mode() {
            FileDialogMode::Open => {
                if path.is_file() {
                    DialogOutcome::Chosen(path)
                } else {
                    self.problem = Some(format!("no such file: {}", path.display()));
                    DialogOutcome::Open
                }
            }
            FileDialogMode::Save => {
                let folder_exists = path
                    .parent()
                    .is_none_or(|p| p.as_os_str().is_empty() || p.is_dir());
                if !folder_exists {
                    self.problem = Some(format!("no such folder: {}", path.display()));
                    DialogOutcome::Open
                } else if path.exists() && !replace {
                    self.confirm_overwrite = Some(path);
                    DialogOutcome::Open
                } else {
                    DialogOutcome::Chosen(path)
                }
            }
        }
    }

    /// Draws the dialog; `system_dialog` is tried by its button (rfd).
    pub fn show(
        &mut self,
        ctx: &egui::Context,
        system_dialog: impl FnOnce(&FileDialog) -> Option<PathBuf>,
    ) -> DialogOutcome {
        let mut outcome = DialogOutcome::Open;
        let mut window_open = true;
        egui::Window::new(self.purpose.title())
            .id(egui::Id::unique("poselab-file-dialog"))
            .collapsible(false)
            .open(&mut window_open)
            .default_width(520.0)
            .show(ctx, |ui| {
                outcome = self.contents(ui, system_dialog);
            });
        if !window_open || ctx.input(|i| i.key_pressed(egui::Key::Escape)) {
            return DialogOutcome::Cancelled;
        }
        outcome
    }

    fn contents(
        &mut self,
        ui: &mut egui::Ui,
        system_dialog: impl FnOnce(&FileDialog) -> Option<PathBuf>,
    ) -> DialogOutcome {
        let mut outcome = DialogOutcome::Open;
        ui.horizontal(|ui| {
            if ui.button("Up").on_hover_text("The parent folder").clicked() {
                self.enter("..");
            }
            if let Some(home) = std::env::var_os("HOME") {
                if ui
                    .button("Home")
                    .on_hover_text("Your home folder")
                    .clicked()
                {
                    self.dir = PathBuf::from(home);
                    self.refresh();
                }
            }
            let shown = shown_path(&self.dir);
            ui.label(egui::RichText::new(shown).monospace());
        });
        ui.separator();
        let mut enter: Option<String> = None;
        let mut choose = false;
        egui::ScrollArea::vertical()
            .max_height(260.0)
            .auto_shrink([false, false])
            .show(ui, |ui| {
                if let Some(e) = &self.listing_error {
                    ui.colored_label(ui.visuals().error_fg_color, e);
                }
                for entry in &self.entries {
                    let text = if entry.is_dir {
                        format!("{}/", entry.name)
                    } else {
                        format!("    {}", entry.name)
                    };
                    let selected = !entry.is_dir && self.name == entry.name;
                    let response = ui.selectable_label(selected, text);
                    if entry.is_dir && (response.double_clicked() || response.clicked()) {
                        enter = Some(entry.name.clone());
                    } else if response.double_clicked() {
                        self.name = entry.name.clone();
                        choose = true;
                    } else if response.clicked() {
                        self.name = entry.name.clone();
                    }
                }
                if self.entries.is_empty() && self.listing_error.is_none() {
                    ui.weak("(no matching files here)");
                }
            });
        if let Some(name) = enter {
            self.enter(&name);
        }
        ui.separator();
        let typed = ui
            .horizontal(|ui| {
                let label = ui.label("File:");
                ui.add(
                    egui::TextEdit::singleline(&mut self.name)
                        .desired_width(380.0)
                        .hint_text("a name here, or a full path"),
                )
                .labelled_by(label.id)
                .on_hover_text("A name in the folder above, or any full path")
            })
            .inner;
        if typed.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
            choose = true;
        }
        ui.horizontal(|ui| {
            let kinds = self.purpose.extensions().join(", ");
            if ui
                .checkbox(&mut self.show_all, "All files")
                .on_hover_text(format!("List every file, not only {kinds}"))
                .changed()
            {
                self.refresh();
            }
        });
        if let Some(p) = &self.problem {
            ui.colored_label(ui.visuals().error_fg_color, p);
        }
        if let Some(existing) = self.confirm_overwrite.clone() {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!("{} exists. Replace it?", existing.display()),
            );
            ui.horizontal(|ui| {
                if ui.button("Replace").clicked() {
                    outcome = self.accept(true);
                }
                if ui.button("Keep it").clicked() {
                    self.confirm_overwrite = None;
                }
            });
            return outcome;
        }
        ui.horizontal(|ui| {
            let verb = match self.purpose.mode() {
                FileDialogMode::Open => "Open",
                FileDialogMode::Save => "Save",
            };
            if ui.button(verb).clicked() || choose {
                outcome = self.accept(false);
            }
            if ui.button("Cancel").clicked() {
                outcome = DialogOutcome::Cancelled;
            }
            if ui
                .button("System dialog…")
                .on_hover_text("The desktop's own file dialog (needs an XDG desktop portal)")
                .clicked()
            {
                outcome = match system_dialog(self) {
                    Some(path) => DialogOutcome::Chosen(path),
                    None => {
                        self.problem = Some(
                            "the system dialog returned no file (cancelled, or this desktop has no portal); choose here instead"
                                .into(),
                        );
                        DialogOutcome::Open
                    }
                };
            }
        });
        outcome
    }
}

/// A path as shown to the user: relative to the working folder when it is
/// inside it (short, and the same on every machine for the shipped files).
pub fn shown_path(path: &Path) -> String {
    std::env::current_dir()
        .ok()
        .and_then(|cwd| path.strip_prefix(&cwd).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf())
        .display()
        .to_string()
}

fn has_extension(name: &str, extensions: &[&str]) -> bool {
    Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| extensions.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("runs")).unwrap();
        std::fs::write(dir.path().join("b.ron"), "x").unwrap();
        std::fs::write(dir.path().join("a.RON"), "x").unwrap();
        std::fs::write(dir.path().join("notes.txt"), "x").unwrap();
        std::fs::write(dir.path().join(".hidden.ron"), "x").unwrap();
        dir
    }

    #[test]
    fn lists_folders_first_then_matching_files() {
        let dir = folder();
        let mut d = FileDialog::new(FilePurpose::OpenProject, dir.path().to_path_buf());
        assert_eq!(d.listing(), ["runs/", "a.RON", "b.ron"]);
        d.show_all = true;
        d.refresh();
        assert_eq!(d.listing(), ["runs/", "a.RON", "b.ron", "notes.txt"]);
    }

    #[test]
    fn open_needs_an_existing_file() {
        let dir = folder();
        let mut d = FileDialog::new(FilePurpose::OpenProject, dir.path().to_path_buf());
        d.name = "missing.ron".into();
        assert_eq!(d.accept(false), DialogOutcome::Open);
        assert!(d.problem.as_deref().unwrap().contains("no such file"));
        d.name = "b.ron".into();
        assert_eq!(
            d.accept(false),
            DialogOutcome::Chosen(dir.path().join("b.ron"))
        );
    }

    #[test]
    fn save_adds_the_extension_and_asks_before_replacing() {
        let dir = folder();
        let mut d = FileDialog::new(FilePurpose::SaveProjectAs, dir.path().to_path_buf());
        assert_eq!(d.name, "project.ron");
        d.name = "new".into();
        assert_eq!(
            d.accept(false),
            DialogOutcome::Chosen(dir.path().join("new.ron"))
        );
        d.name = "b.ron".into();
        assert_eq!(d.accept(false), DialogOutcome::Open);
        assert_eq!(d.confirm_overwrite, Some(dir.path().join("b.ron")));
        assert_eq!(
            d.accept(true),
            DialogOutcome::Chosen(dir.path().join("b.ron"))
        );
    }

    #[test]
    fn a_typed_folder_is_entered_and_a_missing_folder_refused() {
        let dir = folder();
        let mut d = FileDialog::new(FilePurpose::ExportRuns, dir.path().to_path_buf());
        d.name = "runs".into();
        assert_eq!(d.accept(false), DialogOutcome::Open);
        assert_eq!(d.dir, dir.path().join("runs"));
        assert_eq!(d.name, "runs.csv");
        d.name = dir.path().join("nope/out.csv").display().to_string();
        assert_eq!(d.accept(false), DialogOutcome::Open);
        assert!(d.problem.as_deref().unwrap().contains("no such folder"));
        d.enter("..");
        assert_eq!(d.dir, dir.path());
    }

    #[test]
    fn an_unreadable_folder_is_reported_not_a_panic() {
        let mut d = FileDialog::new(
            FilePurpose::OpenImage,
            PathBuf::from("/nonexistent/poselab/folder"),
        );
        assert!(d.listing().is_empty());
        assert!(d.listing_error.as_deref().unwrap().contains("cannot list"));
        d.name = String::new();
        assert_eq!(d.accept(false), DialogOutcome::Open);
        assert_eq!(d.problem.as_deref(), Some("type or pick a file name"));
    }
}
