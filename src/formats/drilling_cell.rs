//! The drilling cell file (`projects/drilling_cell.ron`, FORMATS.md
//! "Online pose correction"): RON, the serde form of
//! [`DrillingCellSpec`]. A syntax or type error is reported at RON's line
//! and column; a value the cell cannot have (a negative latency, a zero
//! frame rate) at the line and column of its field name.

use super::FormatError;
use crate::sim::rig::DrillingCellSpec;

/// Parses a cell file.
pub fn parse_cell(text: &str, file: &str) -> Result<DrillingCellSpec, FormatError> {
    let spec: DrillingCellSpec = ron::from_str(text).map_err(|e| {
        FormatError::at_column(
            file,
            e.position.line as u64,
            e.position.col as u64,
            e.code.to_string(),
        )
    })?;
    spec.check().map_err(|message| {
        // The message starts with the field's name ("camera_fps = 0 …").
        let field = message
            .split([' ', '.'])
            .next()
            .unwrap_or_default()
            .to_string();
        match field_position(text, &field) {
            Some((line, column)) => FormatError::at_column(file, line, column, message),
            None => FormatError::at(file, None, None, message),
        }
    })?;
    Ok(spec)
}

/// The cell as pretty-printed RON, which [`parse_cell`] reads back.
pub fn write_cell(spec: &DrillingCellSpec) -> Result<String, ron::Error> {
    ron::ser::to_string_pretty(spec, ron::ser::PrettyConfig::default())
}

/// 1-based line and column of `name:` as a field in `text`.
fn field_position(text: &str, name: &str) -> Option<(u64, u64)> {
    if name.is_empty() {
        return None;
    }
    text.lines().enumerate().find_map(|(i, line)| {
        let trimmed = line.trim_start();
        let rest = trimmed.strip_prefix(name)?;
        rest.trim_start().starts_with(':').then(|| {
            let column = line.chars().count() - trimmed.chars().count() + 1;
            (i as u64 + 1, column as u64)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_cell_round_trips_and_the_shipped_file_is_it() {
        let spec = DrillingCellSpec::ur5e_default();
        let text = write_cell(&spec).unwrap();
        assert_eq!(parse_cell(&text, "cell.ron").unwrap(), spec);
        let shipped = include_str!("../../projects/drilling_cell.ron");
        assert_eq!(parse_cell(shipped, "drilling_cell.ron").unwrap(), spec);
    }

    #[test]
    fn a_syntax_error_has_its_line_and_column() {
        let text = write_cell(&DrillingCellSpec::ur5e_default()).unwrap();
        let broken = text.replacen("camera_fps: 30.0", "camera_fps: thirty", 1);
        let line = broken.lines().position(|l| l.contains("thirty")).unwrap() + 1;
        let e = parse_cell(&broken, "cell.ron").unwrap_err();
        assert_eq!(e.line, Some(line as u64), "{e}");
        assert!(e.column.is_some(), "{e}");
        assert!(
            e.to_string().starts_with(&format!("cell.ron:{line}:")),
            "{e}"
        );
    }

    #[test]
    fn an_impossible_value_is_reported_at_its_field() {
        let text = write_cell(&DrillingCellSpec::ur5e_default()).unwrap();
        let bad = text.replacen("robot_latency_s: 0.02", "robot_latency_s: -0.02", 1);
        let line = bad
            .lines()
            .position(|l| l.contains("robot_latency_s"))
            .unwrap()
            + 1;
        let e = parse_cell(&bad, "cell.ron").unwrap_err();
        assert_eq!(e.line, Some(line as u64), "{e}");
        assert_eq!(e.column, Some(5), "{e}");
        assert!(e.message.contains("robot_latency_s"), "{e}");
        let unknown = text.replacen("camera_fps", "camera_rate", 1);
        assert!(parse_cell(&unknown, "cell.ron").unwrap_err().line.is_some());
    }
}
