//! Intents returned by the UI code and executed once per frame by the
//! shell (STYLE.md: panels return commands instead of reaching into state).

use std::path::PathBuf;

use super::tab::Tab;

/// Something the user asked for.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// File → New.
    NewProject,
    /// File → Open… (file dialog).
    OpenProjectDialog,
    /// Open this project file.
    OpenProject(PathBuf),
    /// File → Save (Save As… if the project has no file yet).
    Save,
    /// File → Save As… (file dialog).
    SaveAsDialog,
    /// Save to the project's file if it has one, without a status message
    /// (measurement runs save every sample as it arrives).
    SaveQuietly,
    /// Save to this file.
    SaveAs(PathBuf),
    /// File → Open image… (file dialog).
    OpenImageDialog,
    /// Load this image into the camera view (in the background).
    OpenImage(PathBuf),
    /// File → Export → measurement runs as CSV (file dialog).
    ExportRunsDialog,
    /// Write the measurement runs to this CSV file.
    ExportRuns(PathBuf),
    /// The Repeatability tab's export of its run as raw samples or results
    /// (file dialog).
    ExportRepeatabilityDialog {
        /// The results table rather than the raw samples.
        results: bool,
    },
    /// Write the Repeatability tab's run to this CSV file.
    ExportRepeatability {
        /// Where.
        path: PathBuf,
        /// The results table rather than the raw samples.
        results: bool,
    },
    /// Open a stored record (`run-N`, `cal-N`) in the tab that shows it.
    OpenRecord(String),
    /// Show or focus a tab.
    ShowTab(Tab),
    /// Switch between dark and light.
    SetDarkTheme(bool),
    /// Help → a page (`None` = quick start).
    ShowHelp(Option<Tab>),
    /// Help → About.
    ShowAbout,
    /// Open the "open by path" window (for machines without file dialogs).
    ShowOpenPath,
    /// Cancel the running background job.
    CancelJob,
    /// Close the window (asks to save unsaved changes).
    Quit,
}
