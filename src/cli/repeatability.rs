//! `poselab repeatability MEAS.csv --format json|csv` (FORMATS.md).
//!
//! Reads the measurement table ([`crate::formats::measurement_csv`]: header
//! `point,cycle,x,y,z,a,b,c`), evaluates the ISO 9283 repeatability per
//! point ([`crate::pipeline::iso9283::repeatability`]) and prints the
//! report ([`crate::formats::repeatability_report`]) with the largest RP.
//!
//! Every malformation is refused with exit status 2 and one message naming
//! the file, the 1-based line (header = line 1) and the column, including
//! a table with a header and no rows (nothing to evaluate) and text that is
//! not UTF-8 (line and column of the first bad byte). Statistics errors
//! (angles spread beyond ±90°) name the first line of their point.

use std::path::Path;

use super::{CliError, OutputFormat};
use crate::formats::measurement_csv::{locate, parse_measurements};
use crate::formats::repeatability_report::{report_csv, report_json};
use crate::pipeline::iso9283::{repeatability, PointSamples};

/// The subcommand's output for a table's text (`file` names it in
/// messages): the JSON document of FORMATS.md or the CSV table.
pub fn repeatability_output(
    text: &str,
    file: &str,
    format: OutputFormat,
) -> Result<String, CliError> {
    let parsed = parse_measurements(text, file).map_err(CliError::bad_input)?;
    let points: Vec<PointSamples> = parsed.iter().map(|(p, _)| p.clone()).collect();
    let report =
        repeatability(&points).map_err(|e| CliError::bad_input(locate(&e, &parsed, file)))?;
    match format {
        OutputFormat::Json => report_json(&report).map_err(CliError::failure),
        OutputFormat::Csv => Ok(report_csv(&report)),
    }
}

/// Runs the subcommand on a file, printing the output on stdout.
pub fn run(path: &Path, format: OutputFormat) -> Result<(), CliError> {
    let name = path.display().to_string();
    let text = super::read_text_or(path, |e| format!("cannot read the table: {e}: {name}"))?;
    let out = repeatability_output(&text, &name, format)?;
    if out.ends_with('\n') {
        print!("{out}");
    } else {
        println!("{out}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::repeatability_report::CSV_HEADER;

    fn table(rows: &[&str]) -> String {
        let mut s = String::from("point,cycle,x,y,z,a,b,c\n");
        for r in rows {
            s.push_str(r);
            s.push('\n');
        }
        s
    }

    fn err(text: &str) -> String {
        let e = repeatability_output(text, "m.csv", OutputFormat::Json).unwrap_err();
        assert_eq!(e.status, 2, "{}", e.message);
        e.message
    }

    #[test]
    fn json_of_a_bom_crlf_reordered_table() {
        let text = "\u{feff}cycle,point,x,y,z,a,b,c\r\n1,P1,9,19,30,180,0,0\r\n2,P1,11,19,30,-180,0,2\r\n3,P1,11,21,30,180,0,0\r\n4,P1,9,21,30,180,0,2";
        let out = repeatability_output(text, "m.csv", OutputFormat::Json).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["points"][0]["n"], 4);
        // Corners of a 2 × 2 square: l_j = √2, S_l = 0.
        assert!((v["rp_max_mm"].as_f64().unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert!(
            out.starts_with("{\"format\":1,\"points\":[{\"point\":\"P1\""),
            "{out}"
        );
    }

    #[test]
    fn csv_output_has_a_row_per_point() {
        let text = table(&[
            "P1,1,0,0,0,0,0,0",
            "P1,2,2,0,0,0,0,0",
            "\"P,2\",1,0,0,0,0,0,0",
            "\"P,2\",2,0,4,0,0,0,0",
        ]);
        let out = repeatability_output(&text, "m.csv", OutputFormat::Csv).unwrap();
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines[1], "P1,2,1,0,0,1,0,1,0,0,0");
        assert_eq!(lines[2], "\"P,2\",2,0,2,0,2,0,2,0,0,0");
    }

    #[test]
    fn a_header_alone_is_refused() {
        assert_eq!(
            err(&table(&[])),
            "m.csv:1: the table has a header and no rows: nothing to evaluate"
        );
    }

    #[test]
    fn parse_and_statistics_errors_name_line_and_column() {
        let ok = "P1,1,0,0,0,0,0,0";
        assert_eq!(
            err(&table(&[ok, "P1,2,0,0,NaN,0,0,0"])),
            "m.csv:3: z: 'NaN' is not a finite number"
        );
        assert!(err("point,cycle,x,y,z,a,b,c,d\n").starts_with("m.csv:1: d: unknown column"));
        let spread = table(&[
            "P1,1,0,0,0,0,0,0",
            "P1,2,0,0,0,0,0,120",
            "P1,3,0,0,0,0,0,-120",
        ]);
        assert_eq!(
            err(&spread),
            "m.csv:2: c: point P1: angle c spreads over more than ±90° around its mean"
        );
    }
}
