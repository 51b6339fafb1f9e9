//! The reference-instrument calibration tables of FORMATS.md
//! ("Reference-instrument calibration tables"): the session table
//! `axis,run,step,direction,reference,measured` (`direction` optional) and
//! the table to compensate, MEAS.csv, `axis,run,step,measured`.
//!
//! Columns in any order, found by name ([`super::csv_table`]). Refused
//! with the file, the 1-based line (header = line 1) and the column: an
//! axis other than `x`, `y`, `z`, `a`, `b`, `c`; a run or step that is not
//! an integer ≥ 1; a direction other than `forward`/`backward`; a value
//! that is not a finite number, beyond ±180° on an angle axis or beyond the
//! rig's ±50 mm on a displacement axis; a step repeated or missing within
//! a run (the line of the offending row); a table with no rows; and, for
//! the session table, an axis with only one run (nothing to hold out: its
//! first line, column `run`). Errors found later by the fit are placed by
//! [`locate_fit_error`].
//!
//! Where the session table has no `direction` column the direction follows
//! from the order of the steps within each run (FORMATS.md).
//!
//! [`write_table`] writes the session table with every column, numbers in
//! shortest round-trip form.

use super::csv_table::{CsvRow, CsvTable};
use super::FormatError;
use crate::pipeline::compensation::{
    directions_from_order, validate, validate_steps, Axis, AxisTable, CalibrationSample,
    CompensationError, Direction, MeasuredSample,
};

/// The session table's columns, in the order [`write_table`] writes them.
pub const COLUMNS: &[&str] = &["axis", "run", "step", "direction", "reference", "measured"];
/// The columns of MEAS.csv.
pub const MEAS_COLUMNS: &[&str] = &["axis", "run", "step", "measured"];

/// One axis of a parsed session table, with the line of each row.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedAxis {
    /// The rows of the axis, in file order.
    pub table: AxisTable,
    /// The line of each row.
    pub lines: Vec<u64>,
}

/// One axis of a parsed MEAS.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedMeasurements {
    /// The axis.
    pub axis: Axis,
    /// Its rows in file order.
    pub samples: Vec<MeasuredSample>,
    /// The line of each row.
    pub lines: Vec<u64>,
    /// Index of each row in the whole file's row order.
    pub file_rows: Vec<usize>,
}

fn axis_of(table: &CsvTable, row: &CsvRow) -> Result<Axis, FormatError> {
    let text = table.text(row, "axis")?;
    Axis::parse(text).ok_or_else(|| {
        table.error(
            row,
            Some("axis"),
            format!("'{text}' is not an axis (x, y, z in mm; a, b, c in deg)"),
        )
    })
}

fn counter(table: &CsvTable, row: &CsvRow, column: &str) -> Result<u32, FormatError> {
    let v = table.integer(row, column)?;
    u32::try_from(v).ok().filter(|v| *v >= 1).ok_or_else(|| {
        table.error(
            row,
            Some(column),
            format!("{column} {v} is not in 1..{}", u32::MAX),
        )
    })
}

fn value(table: &CsvTable, row: &CsvRow, column: &str, axis: Axis) -> Result<f64, FormatError> {
    let v = table.number(row, column)?;
    if v.abs() > axis.max_abs() {
        let what = if axis.is_angle() {
            "an angle"
        } else {
            "a displacement"
        };
        return Err(table.error(
            row,
            Some(column),
            format!(
                "{v} {} is beyond ±{} {}, the range of {what} axis",
                axis.unit(),
                axis.max_abs(),
                axis.unit()
            ),
        ));
    }
    Ok(v)
}

fn no_rows(file: &str) -> FormatError {
    FormatError::at(
        file,
        Some(1),
        None,
        "the table has a header and no rows: nothing to fit",
    )
}

/// Parses a session table into its axes (in order of first appearance),
/// validated for the fit (steps, values, at least two runs per axis).
pub fn parse_table(text: &str, file: &str) -> Result<Vec<ParsedAxis>, FormatError> {
    let table = CsvTable::parse(
        text,
        file,
        &["axis", "run", "step", "reference", "measured"],
        &["direction"],
    )?;
    if table.rows.is_empty() {
        return Err(no_rows(file));
    }
    let has_direction = table.has_column("direction");
    let mut axes: Vec<ParsedAxis> = Vec::new();
    for row in &table.rows {
        let axis = axis_of(&table, row)?;
        let run = counter(&table, row, "run")?;
        let step = counter(&table, row, "step")?;
        let direction = if has_direction {
            match table.text(row, "direction")? {
                "forward" => Direction::Forward,
                "backward" => Direction::Backward,
                other => {
                    return Err(table.error(
                        row,
                        Some("direction"),
                        format!("'{other}' is not a direction (forward, backward)"),
                    ))
                }
            }
        } else {
            Direction::Forward
        };
        let reference = value(&table, row, "reference", axis)?;
        let measured = value(&table, row, "measured", axis)?;
        let index = match axes.iter().position(|a| a.table.axis == axis) {
            Some(i) => i,
            None => {
                axes.push(ParsedAxis {
                    table: AxisTable {
                        axis,
                        samples: Vec::new(),
                    },
                    lines: Vec::new(),
                });
                axes.len() - 1
            }
        };
        axes[index].table.samples.push(CalibrationSample {
            run,
            step,
            direction,
            reference,
            measured,
        });
        axes[index].lines.push(row.line);
    }
    for a in &mut axes {
        validate(&a.table).map_err(|e| locate_fit_error(&e, a, file))?;
        if !has_direction {
            let m: Vec<MeasuredSample> = a
                .table
                .samples
                .iter()
                .map(|s| MeasuredSample {
                    run: s.run,
                    step: s.step,
                    measured: s.measured,
                })
                .collect();
            for (s, d) in a.table.samples.iter_mut().zip(directions_from_order(&m)) {
                s.direction = d;
            }
        }
    }
    Ok(axes)
}

/// Places a pipeline error about an axis on its line and column.
pub fn locate_fit_error(e: &CompensationError, axis: &ParsedAxis, file: &str) -> FormatError {
    let line_of = |row: usize| axis.lines.get(row).copied();
    let first = axis.lines.first().copied();
    match e {
        CompensationError::BadStep { row, .. } => {
            FormatError::at(file, line_of(*row), Some("step"), e.to_string())
        }
        CompensationError::BadValue { row, what, .. } => {
            FormatError::at(file, line_of(*row), Some(what), e.to_string())
        }
        CompensationError::OutOfRange { row, .. } => {
            FormatError::at(file, line_of(*row), Some("measured"), e.to_string())
        }
        CompensationError::OneRun { .. } => {
            FormatError::at(file, first, Some("run"), e.to_string())
        }
        CompensationError::TooFewRows { .. } => {
            FormatError::at(file, first, Some("measured"), e.to_string())
        }
        _ => FormatError::at(file, first, Some("axis"), e.to_string()),
    }
}

/// Parses MEAS.csv into its axes (in order of first appearance); steps
/// within each run must be 1…n.
pub fn parse_measurements(text: &str, file: &str) -> Result<Vec<ParsedMeasurements>, FormatError> {
    let table = CsvTable::parse(text, file, MEAS_COLUMNS, &[])?;
    if table.rows.is_empty() {
        return Err(FormatError::at(
            file,
            Some(1),
            None,
            "the table has a header and no rows: nothing to compensate",
        ));
    }
    let mut axes: Vec<ParsedMeasurements> = Vec::new();
    for (k, row) in table.rows.iter().enumerate() {
        let axis = axis_of(&table, row)?;
        let run = counter(&table, row, "run")?;
        let step = counter(&table, row, "step")?;
        let measured = value(&table, row, "measured", axis)?;
        let index = match axes.iter().position(|a| a.axis == axis) {
            Some(i) => i,
            None => {
                axes.push(ParsedMeasurements {
                    axis,
                    samples: Vec::new(),
                    lines: Vec::new(),
                    file_rows: Vec::new(),
                });
                axes.len() - 1
            }
        };
        axes[index].samples.push(MeasuredSample {
            run,
            step,
            measured,
        });
        axes[index].lines.push(row.line);
        axes[index].file_rows.push(k);
    }
    for a in &axes {
        let keys: Vec<(u32, u32)> = a.samples.iter().map(|s| (s.run, s.step)).collect();
        if let Err(e) = validate_steps(a.axis, &keys) {
            let line = match &e {
                CompensationError::BadStep { row, .. } => a.lines.get(*row).copied(),
                _ => a.lines.first().copied(),
            };
            return Err(FormatError::at(file, line, Some("step"), e.to_string()));
        }
    }
    Ok(axes)
}

/// The session table as CSV (every column, header first).
pub fn write_table(axes: &[AxisTable]) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for a in axes {
        for s in &a.samples {
            out.push_str(&format!(
                "{},{},{},{},{},{}\n",
                a.axis.name(),
                s.run,
                s.step,
                s.direction.name(),
                s.reference,
                s.measured
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session(rows: &[&str]) -> String {
        let mut s = String::from("axis,run,step,direction,reference,measured\n");
        for r in rows {
            s.push_str(r);
            s.push('\n');
        }
        s
    }

    fn err(text: &str) -> String {
        parse_table(text, "t.csv").unwrap_err().to_string()
    }

    #[test]
    fn reads_reordered_columns_and_round_trips_through_the_writer() {
        let text = "\u{feff}measured,reference,step,run,axis\r\n0.01,0,1,1,x\r\n5.02,5,2,1,x\r\n4.98,4.99,3,1,x\r\n0.011,0,1,2,x\r\n-0.5,-0.5,1,1,a\r\n-0.4,-0.4,1,2,a";
        let axes = parse_table(text, "t.csv").unwrap();
        assert_eq!(axes.len(), 2);
        assert_eq!(axes[0].table.axis, Axis::X);
        assert_eq!(axes[0].lines, vec![2, 3, 4, 5]);
        // No direction column: from the order of the steps.
        let d: Vec<Direction> = axes[0].table.samples.iter().map(|s| s.direction).collect();
        assert_eq!(
            d,
            vec![
                Direction::Forward,
                Direction::Forward,
                Direction::Backward,
                Direction::Forward
            ]
        );
        let written = write_table(&[axes[0].table.clone(), axes[1].table.clone()]);
        let again = parse_table(&written, "w.csv").unwrap();
        assert_eq!(again[0].table, axes[0].table);
        assert_eq!(again[1].table, axes[1].table);
    }

    #[test]
    fn every_bad_input_names_its_line_and_column() {
        let ok1 = "x,1,1,forward,0,0.01";
        let ok2 = "x,2,1,forward,0,0.01";
        assert_eq!(
            err(&session(&[ok1, "w,2,1,forward,0,0"])),
            "t.csv:3: axis: 'w' is not an axis (x, y, z in mm; a, b, c in deg)"
        );
        assert_eq!(
            err(&session(&[ok1, "x,0,1,forward,0,0"])),
            "t.csv:3: run: run 0 is not in 1..4294967295"
        );
        assert!(
            err(&session(&[ok1, "x,2,1.5,forward,0,0"])).starts_with("t.csv:3: step: '1.5' is not")
        );
        assert!(err(&session(&[ok1, "x,2,1,up,0,0"])).starts_with("t.csv:3: direction: 'up'"));
        assert_eq!(
            err(&session(&[ok1, "x,2,1,forward,0,NaN"])),
            "t.csv:3: measured: 'NaN' is not a finite number"
        );
        assert!(err(&session(&[ok1, "a,2,1,forward,0,181"]))
            .starts_with("t.csv:3: measured: 181 deg is beyond ±180 deg"));
        assert!(err(&session(&[ok1, "x,2,1,forward,70,70"]))
            .starts_with("t.csv:3: reference: 70 mm is beyond ±50 mm"));
        // Repeated and missing steps: the offending row.
        assert_eq!(
            err(&session(&[ok1, ok2, "x,1,1,backward,1,1"])),
            "t.csv:4: step: axis x: run 1: step 1 is repeated"
        );
        assert_eq!(
            err(&session(&[ok1, ok2, "x,1,3,backward,1,1"])),
            "t.csv:4: step: axis x: run 1: step 2 is missing"
        );
        // One run only: nothing to hold out.
        assert!(err(&session(&[ok1, "x,1,2,forward,1,1"]))
            .starts_with("t.csv:2: run: axis x: only run 1"));
        assert_eq!(
            err(&session(&[])),
            "t.csv:1: the table has a header and no rows: nothing to fit"
        );
        assert!(err("axis,run,step,reference\n").starts_with("t.csv:1: measured: missing column"));
    }

    #[test]
    fn measurement_tables_keep_the_file_order_and_check_steps() {
        let axes = parse_measurements(
            "axis,run,step,measured\ny,1,2,3.5\nx,1,1,0\ny,1,1,0.5\n",
            "m.csv",
        )
        .unwrap();
        assert_eq!(axes[0].axis, Axis::Y);
        assert_eq!(axes[0].file_rows, vec![0, 2]);
        assert_eq!(axes[1].lines, vec![3]);
        let e =
            parse_measurements("axis,run,step,measured\nx,1,1,0\nx,1,1,1\n", "m.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.csv:3: step: axis x: run 1: step 1 is repeated"
        );
        let e = parse_measurements("axis,run,step,measured\n", "m.csv").unwrap_err();
        assert_eq!(e.line, Some(1));
    }
}
