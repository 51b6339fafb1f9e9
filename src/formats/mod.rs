//! The interchange files of FORMATS.md: readers that name the file and the
//! place of every problem (CSV: 1-based line with the header as line 1 and
//! the column name; JSON: the key path), and writers.
//!
//! Every file reader and writer of poselab lives here; `cli/` and `app/`
//! only call them. Inputs are read as text with [`read_text`], which
//! refuses a file that is not UTF-8 at the line and column of its first
//! invalid byte.

pub mod camera_file;
pub mod correction_report;
pub mod cross_json;
pub mod csv_table;
pub mod drilling_cell;
pub mod gains_csv;
pub mod iso9283_run_report;
pub mod json;
pub mod lasercross_rig;
pub mod measurement_csv;
pub mod repeatability_report;
pub mod station_csv;
pub mod stereo_capture_report;
pub mod text;

pub use text::{read_text, ReadError};

use thiserror::Error;

/// A problem in an input file, with where it is.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{}", self.describe())]
pub struct FormatError {
    /// The file (as the user named it).
    pub file: String,
    /// 1-based line (CSV, JSON), if known.
    pub line: Option<u64>,
    /// 1-based column (characters from the start of the line), if known.
    pub column: Option<u64>,
    /// The CSV column name or the JSON key path, if known.
    pub place: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl FormatError {
    /// An error at a line and place of a file.
    pub fn at(
        file: &str,
        line: Option<u64>,
        place: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.to_string(),
            line,
            column: None,
            place: place.map(str::to_string),
            message: message.into(),
        }
    }

    /// An error at a line and column of a file (`FILE:LINE:COLUMN: message`).
    pub fn at_column(file: &str, line: u64, column: u64, message: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            line: Some(line),
            column: Some(column),
            place: None,
            message: message.into(),
        }
    }

    fn describe(&self) -> String {
        let mut s = self.file.clone();
        if let Some(line) = self.line {
            s.push_str(&format!(":{line}"));
            if let Some(column) = self.column {
                s.push_str(&format!(":{column}"));
            }
        }
        if let Some(place) = &self.place {
            s.push_str(&format!(": {place}"));
        }
        s.push_str(": ");
        s.push_str(&self.message);
        s
    }
}
