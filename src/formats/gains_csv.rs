//! GAINS.csv (FORMATS.md "Online pose correction"): the PID gains per axis,
//! header `axis,kp,ki,kd` with axes `x,y,z,a,b,c` each exactly once, and
//! the optional columns `output_limit` (mm or deg per step),
//! `integral_limit` and `derivative_filter_s` (an empty field: none / 0).
//! `ki` is in 1/s and `kd` in s.

use super::csv_table::CsvTable;
use super::FormatError;
use crate::pipeline::correction::{AxisGains, PidGains, AXES};

const REQUIRED: [&str; 4] = ["axis", "kp", "ki", "kd"];
const OPTIONAL: [&str; 3] = ["output_limit", "integral_limit", "derivative_filter_s"];

/// Parses a gains table.
pub fn parse_gains(text: &str, file: &str) -> Result<PidGains, FormatError> {
    let table = CsvTable::parse(text, file, &REQUIRED, &OPTIONAL)?;
    let mut axes: [Option<AxisGains>; 6] = [None; 6];
    let optional = |row, column: &str| -> Result<Option<f64>, FormatError> {
        if !table.has_column(column) || table.text(row, column)?.is_empty() {
            return Ok(None);
        }
        table.number(row, column).map(Some)
    };
    for row in &table.rows {
        let name = table.text(row, "axis")?;
        let i = AXES.iter().position(|a| *a == name).ok_or_else(|| {
            table.error(
                row,
                Some("axis"),
                format!("'{name}' is not one of x, y, z, a, b, c"),
            )
        })?;
        if axes[i].is_some() {
            return Err(table.error(row, Some("axis"), format!("axis {name} is given twice")));
        }
        let g = AxisGains {
            kp: table.number(row, "kp")?,
            ki: table.number(row, "ki")?,
            kd: table.number(row, "kd")?,
            output_limit: optional(row, "output_limit")?,
            integral_limit: optional(row, "integral_limit")?,
            derivative_filter_s: optional(row, "derivative_filter_s")?.unwrap_or(0.0),
        };
        let checked = PidGains { axes: [g; 6] }.check();
        if let Err(e) = checked {
            return Err(table.error(row, None, e.to_string()));
        }
        axes[i] = Some(g);
    }
    let missing: Vec<&str> = AXES
        .iter()
        .zip(&axes)
        .filter(|(_, g)| g.is_none())
        .map(|(a, _)| *a)
        .collect();
    if !missing.is_empty() {
        return Err(FormatError::at(
            file,
            None,
            Some("axis"),
            format!("no row for axis {}", missing.join(", ")),
        ));
    }
    Ok(PidGains {
        axes: axes.map(|g| g.unwrap_or(AxisGains::new(0.0, 0.0, 0.0))),
    })
}

/// The gains as a table [`parse_gains`] reads back (every column).
pub fn write_gains(gains: &PidGains) -> String {
    let mut out = String::from("axis,kp,ki,kd,output_limit,integral_limit,derivative_filter_s\n");
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for (name, g) in AXES.iter().zip(&gains.axes) {
        out.push_str(&format!(
            "{name},{},{},{},{},{},{}\n",
            g.kp,
            g.ki,
            g.kd,
            opt(g.output_limit),
            opt(g.integral_limit),
            g.derivative_filter_s
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_ii_round_trips_and_the_short_form_reads() {
        let mut g = PidGains::table_ii();
        g.axes[4].output_limit = Some(0.5);
        g.axes[1].derivative_filter_s = 0.02;
        assert_eq!(parse_gains(&write_gains(&g), "g.csv").unwrap(), g);
        let short = "axis,kp,ki,kd\nx,0.6,0.05,0.05\ny,0.6,0.05,0.05\nz,0.6,0.05,0.05\na,0.4,0.01,0.05\nb,0.4,0.01,0.05\nc,0.4,0.01,0.05\n";
        assert_eq!(parse_gains(short, "g.csv").unwrap(), PidGains::table_ii());
    }

    #[test]
    fn bad_tables_name_the_line_and_column() {
        let good = write_gains(&PidGains::table_ii());
        let e = parse_gains(&good.replacen("\nb,", "\nq,", 1), "g.csv").unwrap_err();
        assert_eq!((e.line, e.place.as_deref()), (Some(6), Some("axis")), "{e}");
        let e = parse_gains(&good.replacen("\nb,", "\na,", 1), "g.csv").unwrap_err();
        assert!(e.message.contains("twice"), "{e}");
        let e = parse_gains(&good.replacen("\nz,0.6", "\nz,-0.6", 1), "g.csv").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        let e = parse_gains(&good.replacen("\nz,0.6", "\nz,fast", 1), "g.csv").unwrap_err();
        assert_eq!((e.line, e.place.as_deref()), (Some(4), Some("kp")), "{e}");
        let lines: Vec<&str> = good.lines().filter(|l| !l.starts_with("c,")).collect();
        let e = parse_gains(&lines.join("\n"), "g.csv").unwrap_err();
        assert!(e.message.contains("axis c"), "{e}");
    }
}
