//! The interchange files of FORMATS.md: readers that name the file and the
//! place of every problem (CSV: 1-based line with the header as line 1 and
//! the column name; JSON: the key path), and writers.

pub mod camera_file;
pub mod csv_table;
pub mod iso9283_run_report;
pub mod json;
pub mod stereo_capture_report;

use thiserror::Error;

/// A problem in an input file, with where it is.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{}", self.describe())]
pub struct FormatError {
    /// The file (as the user named it).
    pub file: String,
    /// 1-based line (CSV, JSON), if known.
    pub line: Option<u64>,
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
            place: place.map(str::to_string),
            message: message.into(),
        }
    }

    fn describe(&self) -> String {
        let mut s = self.file.clone();
        if let Some(line) = self.line {
            s.push_str(&format!(":{line}"));
        }
        if let Some(place) = &self.place {
            s.push_str(&format!(": {place}"));
        }
        s.push_str(": ");
        s.push_str(&self.message);
        s
    }
}
