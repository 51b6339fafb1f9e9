//! Writes measurement runs in the `poselab repeatability` input layout
//! (FORMATS.md): `point,cycle,x,y,z,a,b,c`, point labels `P1`…, mm and deg,
//! with enough digits that a re-read is exact.

use crate::project::MeasurementRun;

/// The CSV text of every sample of every run, in order (header first).
pub fn write(runs: &[MeasurementRun]) -> String {
    let mut out = String::from("point,cycle,x,y,z,a,b,c\n");
    for run in runs {
        for s in &run.samples {
            // `{}` on f64 prints the shortest text that parses back exactly.
            out.push_str(&format!(
                "P{},{},{},{},{},{},{},{}\n",
                s.point, s.cycle, s.x_mm, s.y_mm, s.z_mm, s.a_deg, s.b_deg, s.c_deg
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::csv_table::CsvTable;
    use crate::project::PoseSample;

    #[test]
    fn written_samples_read_back_exactly() {
        let s = PoseSample {
            point: 3,
            cycle: 17,
            x_mm: 1_250.000_123_456_789,
            y_mm: -0.1 + 0.2,
            z_mm: 1e-17,
            a_deg: 179.999_999_9,
            b_deg: -0.0,
            c_deg: -90.5,
        };
        let run = MeasurementRun {
            name: "r".into(),
            kind: "k".into(),
            started: String::new(),
            samples: vec![s],
        };
        let text = write(&[run]);
        let cols = ["point", "cycle", "x", "y", "z", "a", "b", "c"];
        let t = CsvTable::parse(&text, "runs.csv", &cols, &[]).unwrap();
        let row = &t.rows[0];
        assert_eq!(t.text(row, "point").unwrap(), "P3");
        assert_eq!(t.integer(row, "cycle").unwrap(), 17);
        assert_eq!(t.number(row, "x").unwrap(), s.x_mm);
        assert_eq!(t.number(row, "y").unwrap(), s.y_mm);
        assert_eq!(t.number(row, "z").unwrap(), s.z_mm);
        assert_eq!(t.number(row, "a").unwrap(), s.a_deg);
        assert_eq!(t.number(row, "c").unwrap(), s.c_deg);
    }
}
