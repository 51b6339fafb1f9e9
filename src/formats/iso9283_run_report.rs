//! The output of `poselab iso9283-run` (FORMATS.md): the `repeatability`
//! document, each point with its pose accuracy and drift, and the record id
//! when the run was saved into the project.
//!
//! JSON keys, in order: `format` (1), `robot`, `meter`, `seed`, `cycles`,
//! `cube_edge_mm`, `points` (each: the `repeatability` keys `point`, `n`,
//! `barycenter`, `l_mean_mm`, `s_l_mm`, `rp_mm`, `rpa_deg`, `rpb_deg`,
//! `rpc_deg`, then `ap_mm`, `ap_xyz_mm` {x,y,z}, `ap_abc_deg` {a,b,c} and
//! `drift` {`d_barycenter_mm`, `d_rp_mm`, `d_ap_mm`, `trend_over_run_mm`}),
//! `rp_max_mm`, `record` (the saved record's id or null), `elapsed_ms`.
//! CSV: one row per point, [`CSV_HEADER`].

use serde::Serialize;

use super::repeatability_report;
use crate::pipeline::iso9283::{
    PointAccuracy, PointDrift, PointRepeatability, RepeatabilityReport,
};

/// What the report says besides the statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct RunHeader<'a> {
    /// The robot under test.
    pub robot: &'a str,
    /// The measuring system.
    pub meter: &'a str,
    /// The virtual rig's seed.
    pub seed: u64,
    /// Cycles per point.
    pub cycles: u32,
    /// Cube edge (mm).
    pub cube_edge_mm: f64,
    /// The saved record's id, if saved.
    pub record: Option<&'a str>,
    /// Processing time of the run (ms).
    pub elapsed_ms: f64,
}

#[derive(Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Abc {
    a: f64,
    b: f64,
    c: f64,
}

#[derive(Serialize)]
struct DriftJson {
    d_barycenter_mm: f64,
    d_rp_mm: f64,
    d_ap_mm: Option<f64>,
    trend_over_run_mm: f64,
}

#[derive(Serialize)]
struct PointJson<'a> {
    /// The `repeatability` keys, first and in their order.
    #[serde(flatten)]
    statistics: repeatability_report::PointJson<'a>,
    ap_mm: Option<f64>,
    ap_xyz_mm: Option<Xyz>,
    ap_abc_deg: Option<Abc>,
    drift: Option<DriftJson>,
}

#[derive(Serialize)]
struct RunJson<'a> {
    format: u32,
    robot: &'a str,
    meter: &'a str,
    seed: u64,
    cycles: u32,
    cube_edge_mm: f64,
    points: Vec<PointJson<'a>>,
    rp_max_mm: f64,
    record: Option<&'a str>,
    elapsed_ms: f64,
}

struct PointRow<'a> {
    rp: &'a PointRepeatability,
    ap: Option<&'a PointAccuracy>,
    drift: Option<&'a PointDrift>,
}

fn rows<'a>(
    report: &'a RepeatabilityReport,
    accuracy: &'a [PointAccuracy],
    drift: &'a [PointDrift],
) -> Vec<PointRow<'a>> {
    report
        .points
        .iter()
        .map(|rp| PointRow {
            rp,
            ap: accuracy.iter().find(|a| a.point == rp.point),
            drift: drift.iter().find(|d| d.point == rp.point),
        })
        .collect()
}

/// The JSON document.
pub fn to_json(
    header: &RunHeader<'_>,
    report: &RepeatabilityReport,
    accuracy: &[PointAccuracy],
    drift: &[PointDrift],
) -> Result<String, serde_json::Error> {
    let points = rows(report, accuracy, drift)
        .into_iter()
        .map(|r| PointJson {
            statistics: repeatability_report::point_json(r.rp),
            ap_mm: r.ap.map(|a| a.ap_mm),
            ap_xyz_mm: r.ap.map(|a| Xyz {
                x: a.ap_xyz_mm.x,
                y: a.ap_xyz_mm.y,
                z: a.ap_xyz_mm.z,
            }),
            ap_abc_deg: r.ap.map(|a| Abc {
                a: a.ap_abc_deg.x,
                b: a.ap_abc_deg.y,
                c: a.ap_abc_deg.z,
            }),
            drift: r.drift.map(|d| DriftJson {
                d_barycenter_mm: d.d_barycenter_mm,
                d_rp_mm: d.d_rp_mm,
                d_ap_mm: d.d_ap_mm,
                trend_over_run_mm: d.trend_over_run_mm,
            }),
        })
        .collect();
    serde_json::to_string(&RunJson {
        format: 1,
        robot: header.robot,
        meter: header.meter,
        seed: header.seed,
        cycles: header.cycles,
        cube_edge_mm: header.cube_edge_mm,
        points,
        rp_max_mm: report.rp_max_mm,
        record: header.record,
        elapsed_ms: header.elapsed_ms,
    })
}

/// The header of the CSV table.
pub const CSV_HEADER: &str = "point,n,barycenter_x,barycenter_y,barycenter_z,l_mean_mm,s_l_mm,rp_mm,rpa_deg,rpb_deg,rpc_deg,ap_mm,d_barycenter_mm,d_rp_mm,d_ap_mm,trend_over_run_mm";

/// The CSV table: one row per point, empty fields where a value is missing.
pub fn to_csv(
    report: &RepeatabilityReport,
    accuracy: &[PointAccuracy],
    drift: &[PointDrift],
) -> String {
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in rows(report, accuracy, drift) {
        let p = r.rp;
        let (b, a) = (p.barycenter_mm, p.rp_abc_deg);
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            repeatability_report::csv_field(&p.point),
            p.n,
            b.x,
            b.y,
            b.z,
            p.l_mean_mm,
            p.s_l_mm,
            p.rp_mm,
            a.x,
            a.y,
            a.z,
            opt(r.ap.map(|a| a.ap_mm)),
            opt(r.drift.map(|d| d.d_barycenter_mm)),
            opt(r.drift.map(|d| d.d_rp_mm)),
            opt(r.drift.and_then(|d| d.d_ap_mm)),
            opt(r.drift.map(|d| d.trend_over_run_mm)),
        ));
    }
    out
}
