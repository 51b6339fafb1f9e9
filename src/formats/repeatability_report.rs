//! The report of `poselab repeatability` (FORMATS.md), rendered from the
//! evaluated statistics ([`RepeatabilityReport`] of
//! [`crate::pipeline::iso9283`]): the JSON document
//!
//! ```json
//! {"format":1,"points":[{"point":"P1","n":30,
//!   "barycenter":{"x":..,"y":..,"z":..},
//!   "l_mean_mm":..,"s_l_mm":..,"rp_mm":..,
//!   "rpa_deg":..,"rpb_deg":..,"rpc_deg":..}],
//!  "rp_max_mm":..}
//! ```
//!
//! (keys in this order, numbers in shortest round-trip form) or the CSV
//! table with the header [`CSV_HEADER`] and one row per point. Both list
//! the points in the report's order; `rp_max_mm` is the largest RP, `null`
//! for a report without points.

use serde::Serialize;

use crate::pipeline::iso9283::{PointRepeatability, RepeatabilityReport};

/// The CSV header of `--format csv`.
pub const CSV_HEADER: &str =
    "point,n,barycenter_x,barycenter_y,barycenter_z,l_mean_mm,s_l_mm,rp_mm,rpa_deg,rpb_deg,rpc_deg";

#[derive(Serialize)]
struct Barycenter {
    x: f64,
    y: f64,
    z: f64,
}

/// One point of the `repeatability` document (also the first keys of a
/// point of `iso9283-run`).
#[derive(Serialize)]
pub(crate) struct PointJson<'a> {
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

/// The JSON keys of one point's statistics.
pub(crate) fn point_json(p: &PointRepeatability) -> PointJson<'_> {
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
pub(crate) fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The FORMATS.md JSON document of a report (one line, no final newline).
pub fn report_json(report: &RepeatabilityReport) -> Result<String, serde_json::Error> {
    let doc = ReportJson {
        format: 1,
        points: report.points.iter().map(point_json).collect(),
        rp_max_mm: report.points.iter().map(|p| p.rp_mm).reduce(f64::max),
    };
    serde_json::to_string(&doc)
}

/// The CSV table of a report: [`CSV_HEADER`], then one line per point,
/// each ending in a newline.
pub fn report_csv(report: &RepeatabilityReport) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for p in &report.points {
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
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::iso9283::{repeatability, Attained, PointSamples};
    use nalgebra::Vector3;

    fn point(label: &str, positions_mm: &[[f64; 3]], abc_deg: &[[f64; 3]]) -> PointSamples {
        PointSamples {
            point: label.into(),
            samples: positions_mm
                .iter()
                .zip(abc_deg)
                .zip(1..)
                .map(|((p, a), cycle)| Attained {
                    cycle,
                    position_mm: Vector3::from(*p),
                    abc_deg: Vector3::from(*a),
                })
                .collect(),
        }
    }

    #[test]
    fn json_has_exactly_the_formats_md_keys_in_order() {
        // Corners of a 2 × 2 square: l_j = √2, S_l = 0; a = ±180° does not wrap.
        let square = point(
            "P1",
            &[
                [9.0, 19.0, 30.0],
                [11.0, 19.0, 30.0],
                [11.0, 21.0, 30.0],
                [9.0, 21.0, 30.0],
            ],
            &[
                [180.0, 0.0, 0.0],
                [-180.0, 0.0, 2.0],
                [180.0, 0.0, 0.0],
                [180.0, 0.0, 2.0],
            ],
        );
        let out = report_json(&repeatability(&[square]).unwrap()).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["format"], 1);
        let p = &v["points"][0];
        assert_eq!(p["point"], "P1");
        assert_eq!(p["n"], 4);
        assert_eq!(p["barycenter"]["x"], 10.0);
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
    fn csv_has_a_row_per_point_and_quotes_labels() {
        let zero = [[0.0; 3]; 2];
        let report = repeatability(&[
            point("P1", &[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], &zero),
            point("P,2", &[[0.0, 0.0, 0.0], [0.0, 4.0, 0.0]], &zero),
        ])
        .unwrap();
        let out = report_csv(&report);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines[1], "P1,2,1,0,0,1,0,1,0,0,0");
        assert_eq!(lines[2], "\"P,2\",2,0,2,0,2,0,2,0,0,0");
        assert!(out.ends_with('\n'));
    }

    #[test]
    fn a_report_without_points_has_no_largest_rp() {
        let empty = RepeatabilityReport {
            points: Vec::new(),
            rp_max_mm: 0.0,
        };
        assert_eq!(
            report_json(&empty).unwrap(),
            "{\"format\":1,\"points\":[],\"rp_max_mm\":null}"
        );
        assert_eq!(report_csv(&empty), format!("{CSV_HEADER}\n"));
    }
}
