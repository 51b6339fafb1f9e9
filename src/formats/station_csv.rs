//! The hand-eye station table of FORMATS.md (`poselab handeye` input), one
//! row per station:
//!
//! ```text
//! robot_x,robot_y,robot_z,robot_qw,robot_qx,robot_qy,robot_qz,meas_x,meas_y,meas_z,meas_qw,meas_qx,meas_qy,meas_qz
//! ```
//!
//! `robot` is `T_base<-flange` as the controller reports it, `meas` is
//! `T_meas<-target` as the tracker measures it; positions in mm, unit
//! quaternions w first. Columns may come in any order ([`CsvTable`]).
//! Refused with the 1-based line (header = line 1) and the column: unknown,
//! missing or duplicate columns, malformed or non-finite numbers, and a
//! quaternion whose norm is off 1 by more than 1e-6 (named by its `_qw`
//! column; it is not silently normalised). How many stations and which
//! motions are needed is the solver's business
//! ([`crate::pipeline::handeye`]), not the reader's.
//!
//! The stations are [`Station`]s of the pipeline, each carrying its CSV
//! line as its `row`. [`write_stations`] prints numbers in shortest
//! round-trip form, so [`read_stations`] reads the poses back exactly.

use super::csv_table::{CsvRow, CsvTable};
use super::FormatError;
use crate::pipeline::geometry::pose::{PoseError, PoseRecord};
use crate::pipeline::handeye::Station;

/// The FORMATS.md columns, robot pose first.
pub const COLUMNS: [&str; 14] = [
    "robot_x", "robot_y", "robot_z", "robot_qw", "robot_qx", "robot_qy", "robot_qz", "meas_x",
    "meas_y", "meas_z", "meas_qw", "meas_qx", "meas_qy", "meas_qz",
];

/// A pose that does not make an isometry, placed at its row and column
/// (`prefix` is `robot` or `meas`).
fn pose_error(table: &CsvTable, row: &CsvRow, prefix: &str, e: PoseError) -> FormatError {
    match e {
        PoseError::NotFinite { name } => table.error(
            row,
            Some(&format!("{prefix}_{name}")),
            "not a finite number",
        ),
        PoseError::NotUnit { norm } => table.error(
            row,
            Some(&format!("{prefix}_qw")),
            format!(
                "quaternion {prefix}_qw..{prefix}_qz has norm {norm:.9}, not 1 (tolerance 1e-6)"
            ),
        ),
        other => table.error(row, None, other.to_string()),
    }
}

/// Writes stations as a FORMATS.md table (the inverse of [`read_stations`]).
pub fn write_stations(stations: &[Station]) -> String {
    let mut s = COLUMNS.join(",") + "\n";
    for st in stations {
        let r = PoseRecord::from_isometry(&st.base_from_flange);
        let m = PoseRecord::from_isometry(&st.meas_from_target);
        let v = [
            r.x, r.y, r.z, r.qw, r.qx, r.qy, r.qz, m.x, m.y, m.z, m.qw, m.qx, m.qy, m.qz,
        ];
        s += &v.map(|x| x.to_string()).join(",");
        s += "\n";
    }
    s
}

/// Reads the station table; each station's row is its CSV line.
pub fn read_stations(text: &str, file: &str) -> Result<Vec<Station>, FormatError> {
    let table = CsvTable::parse(text, file, &COLUMNS, &[])?;
    let mut stations = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        let mut v = [0.0; 14];
        for (k, c) in COLUMNS.iter().enumerate() {
            v[k] = table.number(row, c)?;
        }
        let record = |o: usize| PoseRecord {
            x: v[o],
            y: v[o + 1],
            z: v[o + 2],
            qw: v[o + 3],
            qx: v[o + 4],
            qy: v[o + 5],
            qz: v[o + 6],
        };
        let robot = record(0)
            .to_isometry()
            .map_err(|e| pose_error(&table, row, "robot", e))?;
        let meas = record(7)
            .to_isometry()
            .map_err(|e| pose_error(&table, row, "meas", e))?;
        stations.push(Station {
            row: row.line,
            base_from_flange: robot,
            meas_from_target: meas,
        });
    }
    Ok(stations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    fn stations() -> Vec<Station> {
        (1..=3u32)
            .map(|k| {
                let k = f64::from(k);
                Station {
                    row: 0,
                    base_from_flange: Isometry3::from_parts(
                        Translation3::new(800.0 + k, -0.1 * k, 1200.0),
                        UnitQuaternion::from_euler_angles(0.1 * k, -0.2, 0.3 * k),
                    ),
                    meas_from_target: Isometry3::from_parts(
                        Translation3::new(1e-7 * k, 2500.0, -33.3),
                        UnitQuaternion::from_euler_angles(-0.4, 0.05 * k, 3.0),
                    ),
                }
            })
            .collect()
    }

    /// The table of [`stations`] with field `column` of data line `line`
    /// (1-based, header = 1) replaced.
    fn with_field(line: usize, column: &str, value: &str) -> String {
        let text = write_stations(&stations());
        let k = COLUMNS.iter().position(|c| *c == column).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut fields: Vec<String> = lines[line - 1].split(',').map(str::to_string).collect();
        fields[k] = value.to_string();
        lines[line - 1] = fields.join(",");
        lines.join("\n")
    }

    #[test]
    fn stations_round_trip_with_their_lines_as_rows() {
        let written = stations();
        let read = read_stations(&write_stations(&written), "s.csv").unwrap();
        assert_eq!(read.len(), 3);
        for (k, (r, w)) in read.iter().zip(&written).enumerate() {
            assert_eq!(r.row, k as u64 + 2, "row = CSV line");
            // Shortest round-trip printing: the poses come back to rounding.
            let dr = r.base_from_flange.inverse() * w.base_from_flange;
            let dm = r.meas_from_target.inverse() * w.meas_from_target;
            assert!(dr.translation.vector.norm() < 1e-9 && dr.rotation.angle() < 1e-12);
            assert!(dm.translation.vector.norm() < 1e-9 && dm.rotation.angle() < 1e-12);
        }
        // Columns in another order are found by name.
        let mut reordered = COLUMNS;
        reordered.reverse();
        let rows: Vec<String> = write_stations(&written)
            .lines()
            .skip(1)
            .map(|l| l.split(',').rev().collect::<Vec<_>>().join(","))
            .collect();
        let text = format!("{}\n{}\n", reordered.join(","), rows.join("\n"));
        let again = read_stations(&text, "s.csv").unwrap();
        assert_eq!(again, read);
    }

    #[test]
    fn a_missing_unknown_or_duplicate_column_is_named() {
        let header_only = COLUMNS[..13].join(",") + "\n";
        let e = read_stations(&header_only, "s.csv").unwrap_err();
        assert_eq!(e.to_string(), "s.csv:1: meas_qz: missing column");
        let text = write_stations(&stations()).replacen("robot_y", "robot_yy", 1);
        let e = read_stations(&text, "s.csv").unwrap_err();
        assert_eq!((e.line, e.place.as_deref()), (Some(1), Some("robot_yy")));
        assert!(e.message.starts_with("unknown column"), "{e}");
        let text = write_stations(&stations()).replacen("meas_x", "robot_x", 1);
        let e = read_stations(&text, "s.csv").unwrap_err();
        assert_eq!(e.to_string(), "s.csv:1: robot_x: duplicate column");
    }

    #[test]
    fn a_quaternion_off_unit_norm_names_line_and_column() {
        // Line 3 (the second station): robot_qw = 1 with the rest of a unit
        // quaternion, so the norm is well above 1 + 1e-6.
        let e = read_stations(&with_field(3, "robot_qw", "1"), "s.csv").unwrap_err();
        assert_eq!((e.line, e.place.as_deref()), (Some(3), Some("robot_qw")));
        assert!(
            e.to_string()
                .starts_with("s.csv:3: robot_qw: quaternion robot_qw..robot_qz has norm "),
            "{e}"
        );
        // The identity quaternion scaled by 1 + 2e-6 is refused, by 1 + 5e-7
        // accepted (FORMATS.md tolerance 1e-6).
        let identity = |qw: &str| {
            let mut text = with_field(4, "meas_qw", qw);
            for c in ["meas_qx", "meas_qy", "meas_qz"] {
                let k = COLUMNS.iter().position(|n| *n == c).unwrap();
                let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
                let mut f: Vec<String> = lines[3].split(',').map(str::to_string).collect();
                f[k] = "0".into();
                lines[3] = f.join(",");
                text = lines.join("\n");
            }
            read_stations(&text, "s.csv")
        };
        let e = identity("1.000002").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.csv:4: meas_qw: quaternion meas_qw..meas_qz has norm 1.000002000, not 1 (tolerance 1e-6)"
        );
        assert!(identity("1.0000005").is_ok());
    }

    #[test]
    fn bad_numbers_name_line_and_column() {
        let e = read_stations(&with_field(2, "meas_z", "NaN"), "s.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.csv:2: meas_z: 'NaN' is not a finite number"
        );
        let e = read_stations(&with_field(4, "robot_x", "12,5"), "s.csv").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        let e = read_stations(&with_field(2, "robot_qx", "x"), "s.csv").unwrap_err();
        assert_eq!(e.to_string(), "s.csv:2: robot_qx: 'x' is not a number");
    }
}
