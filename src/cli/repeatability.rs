//! `poselab repeatability MEAS.csv --format json|csv` (FORMATS.md).
//!
//! Input: header `point,cycle,x,y,z,a,b,c` in any column order; `point` a
//! label (P1..P5), `cycle` 1..n, position in mm, ZYX angles in degrees.
//! Output: the ISO 9283 repeatability per point
//! ([`crate::pipeline::iso9283::repeatability`]) and the largest RP.
//!
//! Every malformation is refused with exit status 2 and one message naming
//! the file, the 1-based line (header = line 1) and the column: unknown,
//! missing or duplicate columns, malformed or non-finite numbers, an empty
//! label, a cycle below 1 or repeated at a point, fewer than 2 cycles at a
//! point (the line of its only row), angles spread beyond ±90° (the first
//! line of that point). A file with a header and no rows is valid and has
//! nothing to evaluate: `"points":[]`, `"rp_max_mm":null`.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Vector3;
use serde::Serialize;

use super::{CliError, OutputFormat};
use crate::formats::csv_table::CsvTable;
use crate::formats::FormatError;
use crate::pipeline::iso9283::{
    repeatability, Attained, Iso9283Error, PointRepeatability, PointSamples,
};
use crate::project::PoseSample;

const COLUMNS: &[&str] = &["point", "cycle", "x", "y", "z", "a", "b", "c"];

/// Parses a measurement table into the samples of each point, points in
/// order of first appearance. Also returns, per point, the line of its
/// first row (for messages about the point as a whole).
pub fn parse_measurements(text: &str, file: &str) -> Result<Vec<(PointSamples, u64)>, FormatError> {
    let table = CsvTable::parse(text, file, COLUMNS, &[])?;
    let mut points: Vec<(PointSamples, u64)> = Vec::new();
    // Hash maps keep the parse linear in the number of rows.
    let mut index_of: HashMap<String, usize> = HashMap::new();
    // (point index, cycle) → line of its row, for duplicate messages.
    let mut seen: HashMap<(usize, u32), u64> = HashMap::new();
    for row in &table.rows {
        let label = table.text(row, "point")?;
        if label.is_empty() {
            return Err(table.error(row, Some("point"), "empty point label"));
        }
        let cycle = table.integer(row, "cycle")?;
        let cycle = u32::try_from(cycle)
            .ok()
            .filter(|c| *c >= 1)
            .ok_or_else(|| {
                table.error(
                    row,
                    Some("cycle"),
                    format!("cycle {cycle} is not in 1..{}", u32::MAX),
                )
            })?;
        let mut v = [0.0; 6];
        for (k, column) in ["x", "y", "z", "a", "b", "c"].iter().enumerate() {
            v[k] = table.number(row, column)?;
        }
        let index = *index_of.entry(label.to_string()).or_insert_with(|| {
            points.push((
                PointSamples {
                    point: label.to_string(),
                    samples: Vec::new(),
                },
                row.line,
            ));
            points.len() - 1
        });
        if let Some(first) = seen.insert((index, cycle), row.line) {
            return Err(table.error(
                row,
                Some("cycle"),
                format!("point {label} cycle {cycle} already given on line {first}"),
            ));
        }
        points[index].0.samples.push(Attained {
            cycle,
            position_mm: Vector3::new(v[0], v[1], v[2]),
            abc_deg: Vector3::new(v[3], v[4], v[5]),
        });
    }
    if let Some((p, line)) = points.iter().find(|(p, _)| p.samples.len() < 2) {
        return Err(FormatError::at(
            file,
            Some(*line),
            Some("cycle"),
            format!(
                "point {} has {} cycle; at least 2 are needed for a repeatability",
                p.point,
                p.samples.len()
            ),
        ));
    }
    Ok(points)
}

#[derive(Serialize)]
struct Barycenter {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct PointJson<'a> {
    point: &'a str,
    n: usize,
    barycenter: Barycenter,
    l_mean_mm: f64,
    s_l_mm: f64,
    rp_mm: f64,
    rpa_deg: f64,
    rpb_deg: f64,
    rpc_deg: f64,
}

#[derive(Serialize)]
struct ReportJson<'a> {
    format: u32,
    points: Vec<PointJson<'a>>,
    rp_max_mm: Option<f64>,
}

fn point_json(p: &PointRepeatability) -> PointJson<'_> {
    PointJson {
        point: &p.point,
        n: p.n,
        barycenter: Barycenter {
            x: p.barycenter_mm.x,
            y: p.barycenter_mm.y,
            z: p.barycenter_mm.z,
        },
        l_mean_mm: p.l_mean_mm,
        s_l_mm: p.s_l_mm,
        rp_mm: p.rp_mm,
        rpa_deg: p.rp_abc_deg.x,
        rpb_deg: p.rp_abc_deg.y,
        rpc_deg: p.rp_abc_deg.z,
    }
}

/// Quotes a CSV field if it holds a comma, quote or line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The CSV header of `--format csv`.
pub const CSV_HEADER: &str =
    "point,n,barycenter_x,barycenter_y,barycenter_z,l_mean_mm,s_l_mm,rp_mm,rpa_deg,rpb_deg,rpc_deg";

/// The subcommand's output for a table's text (`file` names it in
/// messages): the JSON document of FORMATS.md or the CSV table.
pub fn repeatability_output(
    text: &str,
    file: &str,
    format: OutputFormat,
) -> Result<String, CliError> {
    let parsed = parse_measurements(text, file).map_err(CliError::bad_input)?;
    let points: Vec<PointSamples> = parsed.iter().map(|(p, _)| p.clone()).collect();
    let results = if points.is_empty() {
        Vec::new()
    } else {
        match repeatability(&points) {
            Ok(r) => r.points,
            Err(e) => return Err(CliError::bad_input(locate(&e, &parsed, file))),
        }
    };
    let rp_max_mm = results.iter().map(|p| p.rp_mm).reduce(f64::max);
    match format {
        OutputFormat::Json => {
            let doc = ReportJson {
                format: 1,
                points: results.iter().map(point_json).collect(),
                rp_max_mm,
            };
            serde_json::to_string(&doc).map_err(CliError::failure)
        }
        OutputFormat::Csv => {
            let mut out = String::from(CSV_HEADER);
            out.push('\n');
            for p in &results {
                let b = p.barycenter_mm;
                let r = p.rp_abc_deg;
                out.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{},{}\n",
                    csv_field(&p.point),
                    p.n,
                    b.x,
                    b.y,
                    b.z,
                    p.l_mean_mm,
                    p.s_l_mm,
                    p.rp_mm,
                    r.x,
                    r.y,
                    r.z
                ));
            }
            Ok(out)
        }
    }
}

/// A statistics error turned into a message with the first line of the
/// point it is about (the parser has already refused everything that has a
/// line of its own).
fn locate(error: &Iso9283Error, parsed: &[(PointSamples, u64)], file: &str) -> FormatError {
    let (point, column) = match error {
        Iso9283Error::AngleSpread { point, axis } => (Some(point), Some(*axis)),
        Iso9283Error::TooFewCycles { point, .. } | Iso9283Error::DuplicateCycle { point, .. } => {
            (Some(point), Some("cycle"))
        }
        Iso9283Error::NotFinite {
            point, quantity, ..
        } => (Some(point), Some(*quantity)),
        _ => (None, None),
    };
    let line = point.and_then(|name| {
        parsed
            .iter()
            .find(|(p, _)| &p.point == name)
            .map(|(_, line)| *line)
    });
    FormatError::at(file, line, column, error.to_string())
}

/// The raw samples of a run as a measurement table (`point,cycle,x,y,z,a,b,c`,
/// points labelled P1..Pk, numbers in shortest round-trip form), which
/// this subcommand and [`samples_from_csv`] read back exactly.
pub fn samples_to_csv(samples: &[PoseSample]) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for s in samples {
        out.push_str(&format!(
            "P{},{},{},{},{},{},{},{}\n",
            s.point, s.cycle, s.x_mm, s.y_mm, s.z_mm, s.a_deg, s.b_deg, s.c_deg
        ));
    }
    out
}

/// Imports a measurement table as project samples, validating all of it
/// first (the caller writes nothing to the project unless this succeeds).
/// Labels must be `P<n>` with n ≥ 1, because the project numbers points.
pub fn samples_from_csv(text: &str, file: &str) -> Result<Vec<PoseSample>, FormatError> {
    let points = parse_measurements(text, file)?;
    let mut out = Vec::new();
    for (p, line) in &points {
        let number = p
            .point
            .strip_prefix('P')
            .and_then(|n| n.parse::<u32>().ok())
            .filter(|n| *n >= 1)
            .ok_or_else(|| {
                FormatError::at(
                    file,
                    Some(*line),
                    Some("point"),
                    format!("'{}' is not a point label P1, P2, ...", p.point),
                )
            })?;
        out.extend(p.samples.iter().map(|s| PoseSample {
            point: number,
            cycle: s.cycle,
            x_mm: s.position_mm.x,
            y_mm: s.position_mm.y,
            z_mm: s.position_mm.z,
            a_deg: s.abc_deg.x,
            b_deg: s.abc_deg.y,
            c_deg: s.abc_deg.z,
            t_s: 0.0,
        }));
    }
    Ok(out)
}

/// Runs the subcommand on a file, printing the output on stdout.
pub fn run(path: &Path, format: OutputFormat) -> Result<(), CliError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| CliError::bad_input(format!("cannot read the table: {e}: {name}")))?;
    let text = String::from_utf8(bytes)
        .map_err(|e| CliError::bad_input(format!("{name}: not UTF-8 text ({e})")))?;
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
    fn json_has_exactly_the_formats_md_keys_in_order() {
        let text = "\u{feff}cycle,point,x,y,z,a,b,c\r\n1,P1,9,19,30,180,0,0\r\n2,P1,11,19,30,-180,0,2\r\n3,P1,11,21,30,180,0,0\r\n4,P1,9,21,30,180,0,2";
        let out = repeatability_output(text, "m.csv", OutputFormat::Json).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["format"], 1);
        let p = &v["points"][0];
        assert_eq!(p["point"], "P1");
        assert_eq!(p["n"], 4);
        assert_eq!(p["barycenter"]["x"], 10.0);
        // Corners of a 2 × 2 square: l_j = √2, S_l = 0.
        assert!((p["rp_mm"].as_f64().unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(
            p["rpa_deg"].as_f64().unwrap(),
            0.0,
            "a = ±180° does not wrap"
        );
        assert!((v["rp_max_mm"].as_f64().unwrap() - 2f64.sqrt()).abs() < 1e-12);
        let key_order = [
            "\"point\"",
            "\"n\"",
            "\"barycenter\"",
            "\"l_mean_mm\"",
            "\"s_l_mm\"",
            "\"rp_mm\"",
            "\"rpa_deg\"",
            "\"rpb_deg\"",
            "\"rpc_deg\"",
            "\"rp_max_mm\"",
        ];
        let at: Vec<usize> = key_order.iter().map(|k| out.find(k).unwrap()).collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "{out}");
        assert!(out.starts_with("{\"format\":1,\"points\":["), "{out}");
        assert_eq!(p.as_object().unwrap().len(), 9);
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
    fn raw_samples_round_trip_exactly_and_bad_labels_are_refused() {
        let samples: Vec<PoseSample> = (1..=3u32)
            .flat_map(|p| {
                (1..=2u32).map(move |c| PoseSample {
                    point: p,
                    cycle: c,
                    x_mm: 1200.0 + 0.1 * f64::from(p) + 1e-5 / f64::from(c),
                    y_mm: -0.1 + 0.2,
                    z_mm: 1e-17,
                    a_deg: 179.99999999,
                    b_deg: -0.3,
                    c_deg: -90.0 / f64::from(c),
                    t_s: 0.0,
                })
            })
            .collect();
        let csv = samples_to_csv(&samples);
        assert_eq!(samples_from_csv(&csv, "r.csv").unwrap(), samples);
        let bad = table(&["Q1,1,0,0,0,0,0,0", "Q1,2,0,0,0,0,0,0"]);
        let e = samples_from_csv(&bad, "r.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "r.csv:2: point: 'Q1' is not a point label P1, P2, ..."
        );
        let zero = table(&["P0,1,0,0,0,0,0,0", "P0,2,0,0,0,0,0,0"]);
        assert!(samples_from_csv(&zero, "r.csv").is_err());
    }

    #[test]
    fn a_header_alone_has_nothing_to_evaluate() {
        let out = repeatability_output(&table(&[]), "m.csv", OutputFormat::Json).unwrap();
        assert_eq!(out, "{\"format\":1,\"points\":[],\"rp_max_mm\":null}");
    }

    #[test]
    fn every_malformation_names_line_and_column() {
        let ok = "P1,1,0,0,0,0,0,0";
        assert_eq!(
            err(&table(&[ok, "P1,2,0,0,NaN,0,0,0"])),
            "m.csv:3: z: 'NaN' is not a finite number"
        );
        assert_eq!(
            err(&table(&[ok, "P1,2,0,0,1x,0,0,0"])),
            "m.csv:3: z: '1x' is not a number"
        );
        assert!(err(&table(&[ok, "P1,2,0,0,0,0,0"])).starts_with("m.csv:3: "));
        assert!(err("point,cycle,x,y,z,a,b,c,d\n").starts_with("m.csv:1: d: unknown column"));
        assert!(err("point,cycle,x,y,z,a,b\n").starts_with("m.csv:1: c: missing column"));
        assert!(err("point,cycle,x,x,y,z,a,b,c\n").starts_with("m.csv:1: x: duplicate"));
        assert_eq!(
            err(&table(&[ok, "P1,1,0,0,0,0,0,0"])),
            "m.csv:3: cycle: point P1 cycle 1 already given on line 2"
        );
        assert!(err(&table(&[ok, "P1,0,0,0,0,0,0,0"])).starts_with("m.csv:3: cycle: cycle 0"));
        assert!(err(&table(&[ok, "P1,-2,0,0,0,0,0,0"])).starts_with("m.csv:3: cycle: '-2'"));
        assert!(err(&table(&[ok, ",2,0,0,0,0,0,0"])).starts_with("m.csv:3: point: empty"));
        assert_eq!(
            err(&table(&[ok, "P1,2,0,0,0,0,0,0", "P2,1,0,0,0,0,0,0"])),
            "m.csv:4: cycle: point P2 has 1 cycle; at least 2 are needed for a repeatability"
        );
        let spread = table(&[
            "P1,1,0,0,0,0,0,0",
            "P1,2,0,0,0,0,0,120",
            "P1,3,0,0,0,0,0,-120",
        ]);
        assert_eq!(
            err(&spread),
            "m.csv:2: c: point P1: angle c spreads over more than ±90° around its mean"
        );
        assert!(err(&table(&["\"P1,1,0,0,0,0,0,0"])).contains("unterminated"));
    }
}
