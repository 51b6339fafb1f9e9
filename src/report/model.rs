//! The certificate as plain data: what every writer (CSV, PDF, the
//! workbench's preview) prints, and what the laboratory's key signs.
//!
//! A [`Certificate`] holds text that is already formatted: every number of
//! a result table is a [`ResultRow`] whose value, expanded uncertainty and
//! coverage factor are formatted once ([`ResultRow::value_text`] and
//! friends), so the CSV and the PDF show the same digits by construction.

use serde::{Deserialize, Serialize};

use super::charts::Chart;
use super::uncertainty::Budget;

/// Version of the certificate data model (embedded in the PDF).
pub const CERTIFICATE_MODEL_VERSION: u32 = 1;

/// A label and its value, one line of a header or a list of conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Field {
    /// The label ("Customer").
    pub label: String,
    /// The value.
    pub value: String,
}

impl Field {
    /// A field.
    pub fn new(label: impl Into<String>, value: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            value: value.into(),
        }
    }
}

/// Horizontal alignment of a table column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Align {
    /// Text.
    Left,
    /// Numbers.
    Right,
}

/// A column of a table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Column {
    /// The heading.
    pub title: String,
    /// Alignment of its cells.
    pub align: Align,
    /// Relative width.
    pub weight: f32,
}

impl Column {
    /// A column.
    pub fn new(title: &str, align: Align, weight: f32) -> Self {
        Self {
            title: title.to_string(),
            align,
            weight,
        }
    }
}

/// A table: its header repeats on every page it spans.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// The columns.
    pub columns: Vec<Column>,
    /// The rows, one cell per column.
    pub rows: Vec<Vec<String>>,
}

/// One block of a section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Content {
    /// Label/value lines.
    Fields(Vec<Field>),
    /// Running text.
    Paragraph(String),
    /// A table.
    Table(Table),
    /// A vector chart.
    Chart(Chart),
}

/// A titled section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// The heading.
    pub title: String,
    /// Its blocks, in order.
    pub content: Vec<Content>,
}

/// One reported value: a row of the CSV (FORMATS.md "Test certificates")
/// and a cell of the PDF's result tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// The section ("pose characteristics", "drift").
    pub section: String,
    /// What it belongs to ("P1", "X flange_from_target").
    pub item: String,
    /// The quantity ("RP", "tx").
    pub quantity: String,
    /// The value.
    pub value: f64,
    /// Its unit.
    pub unit: String,
    /// Decimals printed (the same for value and U).
    pub decimals: usize,
    /// The expanded uncertainty U = k u_c, where the value has one.
    pub expanded: Option<f64>,
    /// The k used with U.
    pub coverage_factor: Option<f64>,
}

impl ResultRow {
    /// The value as printed.
    pub fn value_text(&self) -> String {
        format!("{:.*}", self.decimals, self.value)
    }

    /// U as printed (empty without one).
    pub fn expanded_text(&self) -> String {
        self.expanded
            .map(|u| format!("{:.*}", self.decimals, u))
            .unwrap_or_default()
    }

    /// k as printed (two decimals, GUM Table G.2's precision; empty
    /// without one).
    pub fn coverage_factor_text(&self) -> String {
        self.coverage_factor
            .map(|k| format!("{k:.2}"))
            .unwrap_or_default()
    }
}

/// The certificate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// [`CERTIFICATE_MODEL_VERSION`].
    pub format: u32,
    /// Its unique id, printed on every page.
    pub id: String,
    /// The id of the certificate this one replaces (a reissue).
    pub replaces: Option<String>,
    /// "Calibration certificate" or "Test certificate".
    pub title: String,
    /// The record certified.
    pub record_id: String,
    /// SHA-256 of the record's canonical serialisation (hex,
    /// [`super::canonical`]).
    pub record_sha256: String,
    /// Date of the measurement (ISO 8601 date).
    pub measured_on: String,
    /// Date of issue (ISO 8601 date).
    pub issued_on: String,
    /// The program that wrote it ("poselab 0.1.0").
    pub producer: String,
    /// Laboratory, customer, item and dates: the header block of page 1.
    pub header: Vec<Field>,
    /// The body, in order.
    pub sections: Vec<Section>,
    /// Every reported value (the CSV).
    pub results: Vec<ResultRow>,
    /// The uncertainty budgets of the values that have a U.
    pub budgets: Vec<Budget>,
    /// Deviations from the method (an expired instrument stated by
    /// override, a missing warm-up).
    pub deviations: Vec<String>,
    /// The conformity statement, where a specification is given.
    pub conformity: Option<String>,
    /// Who authorised it.
    pub authorised_by: String,
}

/// Text every certificate closes with (ISO/IEC 17025 §7.8.2.1).
pub const CLOSING_STATEMENTS: [&str; 2] = [
    "The results relate only to the item tested.",
    "This certificate shall not be reproduced except in full, without the written approval of the laboratory.",
];
