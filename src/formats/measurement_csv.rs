//! The ISO 9283 measurement table of FORMATS.md (`poselab repeatability`
//! input): header `point,cycle,x,y,z,a,b,c` in any column order; `point` a
//! label (P1..P5), `cycle` 1..n, position in mm, ZYX angles in degrees.
//!
//! Every malformation is refused with one message naming the file, the
//! 1-based line (header = line 1) and the column: unknown, missing or
//! duplicate columns, malformed or non-finite numbers, an empty label, a
//! cycle below 1 or repeated at a point, fewer than 2 cycles at a point
//! (the line of its only row). A table with a header and no rows is refused
//! as well (line 1): unlike an image without targets, it holds nothing to
//! evaluate. Errors the statistics find later (angles spread beyond ±90°)
//! are placed on the first line of their point by [`locate`].
//!
//! The writer [`samples_to_csv`] prints numbers in shortest round-trip
//! form, so [`samples_from_csv`] reads a project's samples back exactly.

use std::collections::HashMap;

use nalgebra::Vector3;

use super::csv_table::CsvTable;
use super::FormatError;
use crate::pipeline::iso9283::{Attained, Iso9283Error, PointSamples};
use crate::project::PoseSample;

/// The FORMATS.md columns, in the order [`samples_to_csv`] writes them.
pub const COLUMNS: &[&str] = &["point", "cycle", "x", "y", "z", "a", "b", "c"];

/// Parses a measurement table into the samples of each point, points in
/// order of first appearance. Also returns, per point, the line of its
/// first row (for messages about the point as a whole).
pub fn parse_measurements(text: &str, file: &str) -> Result<Vec<(PointSamples, u64)>, FormatError> {
    let table = CsvTable::parse(text, file, COLUMNS, &[])?;
    if table.rows.is_empty() {
        return Err(FormatError::at(
            file,
            Some(1),
            None,
            "the table has a header and no rows: nothing to evaluate",
        ));
    }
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

/// A statistics error about a parsed table turned into a message with the
/// first line of the point it is about (the parser has already refused
/// everything that has a line of its own).
pub fn locate(error: &Iso9283Error, parsed: &[(PointSamples, u64)], file: &str) -> FormatError {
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
/// `poselab repeatability` and [`samples_from_csv`] read back exactly.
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
        parse_measurements(text, "m.csv").unwrap_err().to_string()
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
        let e = samples_from_csv(&zero, "r.csv").unwrap_err();
        assert_eq!(
            (e.line, e.place.as_deref()),
            (Some(2), Some("point")),
            "{e}"
        );
    }

    #[test]
    fn a_header_alone_is_refused_as_having_no_rows() {
        for text in [
            table(&[]),
            "point,cycle,x,y,z,a,b,c".into(),
            table(&["", ""]),
        ] {
            let e = parse_measurements(&text, "m.csv").unwrap_err();
            assert_eq!(
                e.to_string(),
                "m.csv:1: the table has a header and no rows: nothing to evaluate",
                "{text:?}"
            );
        }
        for text in [table(&[]), samples_to_csv(&[])] {
            let e = samples_from_csv(&text, "m.csv").unwrap_err();
            assert!(e.to_string().contains("no rows"), "{e}");
        }
    }

    #[test]
    fn points_keep_the_order_and_line_of_their_first_row() {
        let parsed = parse_measurements(
            &table(&[
                "P2,1,0,0,0,0,0,0",
                "P1,1,0,0,0,0,0,0",
                "P2,2,0,0,0,0,0,0",
                "P1,2,1,2,3,4,5,6",
            ]),
            "m.csv",
        )
        .unwrap();
        let order: Vec<(&str, u64)> = parsed.iter().map(|(p, l)| (p.point.as_str(), *l)).collect();
        assert_eq!(order, [("P2", 2), ("P1", 3)]);
        let last = &parsed[1].0.samples[1];
        assert_eq!(last.cycle, 2);
        assert_eq!(last.position_mm, Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(last.abc_deg, Vector3::new(4.0, 5.0, 6.0));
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
        assert!(err(&table(&["\"P1,1,0,0,0,0,0,0"])).contains("unterminated"));
    }

    #[test]
    fn a_statistics_error_is_placed_on_the_first_line_of_its_point() {
        let text = table(&[
            "P1,1,0,0,0,0,0,0",
            "P2,1,0,0,0,0,0,0",
            "P2,2,0,0,0,0,0,120",
            "P1,2,0,0,0,0,0,0",
        ]);
        let parsed = parse_measurements(&text, "m.csv").unwrap();
        let error = Iso9283Error::AngleSpread {
            point: "P2".into(),
            axis: "c",
        };
        let e = locate(&error, &parsed, "m.csv");
        assert_eq!((e.line, e.place.as_deref()), (Some(3), Some("c")));
        assert!(e.to_string().starts_with("m.csv:3: c: point P2"), "{e}");
    }
}
