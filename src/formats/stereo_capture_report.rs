//! The output of `poselab stereo-capture` (README "stereo-capture"): the
//! calibration of both cameras with 1σ per parameter and the triangulated
//! targets, plain and with the perspective bias removed.
//!
//! JSON keys, in order: `format` (1), `method`, `seed`, `grid_sigma_px`,
//! `cameras` (each: `camera`, `width`, `height`, `rms_px`, `points`,
//! `iterations`, `condition_number`, `located`, `parameters` [{`name`,
//! `value`, `std`, `fixed`, `poorly_observed`}], `warnings`),
//! `layout_targets`, `targets` (each: `id` (1-based layout id or null),
//! `detections` [index in camera 0, in camera 1], `x`, `y`, `z` (mm, rig
//! frame), `reproj_rms_px`, `sigma_mm`, `error_mm` (from the layout
//! target), `corrected` {`x`, `y`, `z`, `reproj_rms_px`, `correction_px`
//! [camera 0, camera 1], `shift_mm`, `error_mm`} or null),
//! `correction_error`, `elapsed_ms`. Lengths are in mm (FORMATS.md); a
//! value that is not a number is written as null.
//! CSV: one row per target, [`CSV_HEADER`], empty fields where a value is
//! missing.

use serde::Serialize;

use crate::pipeline::geometry::calibration::CameraCalibration;
use crate::pipeline::geometry::triangulation::TriangulatedPoint;

/// What the report says besides the numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureHeader<'a> {
    /// The target localisation method's name.
    pub method: &'a str,
    /// The rig's seed.
    pub seed: u64,
    /// The grid observations' noise (px).
    pub grid_sigma_px: f64,
    /// Targets in the fixture's layout.
    pub layout_targets: usize,
    /// Whole and partial targets located per camera.
    pub located: Vec<usize>,
    /// Why the bias correction failed, if it did.
    pub correction_error: Option<&'a str>,
    /// Processing time of the capture (ms).
    pub elapsed_ms: f64,
}

/// A target's bias-corrected triangulation.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectedRow<'a> {
    /// The triangulation of the corrected centres.
    pub triangulated: &'a TriangulatedPoint,
    /// The centre correction per camera (px).
    pub correction_px: [f64; 2],
    /// How far the correction moved the point (mm).
    pub shift_mm: f64,
    /// Distance from the layout target (mm).
    pub error_mm: f64,
}

/// One triangulated target.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetRow<'a> {
    /// The layout id (1-based), if identified.
    pub id: Option<usize>,
    /// Detection index in camera 0 and camera 1.
    pub detections: [usize; 2],
    /// The triangulation of the located centres.
    pub triangulated: &'a TriangulatedPoint,
    /// 3D 1σ (mm).
    pub sigma_mm: Option<f64>,
    /// Distance from the layout target (mm), if identified.
    pub error_mm: Option<f64>,
    /// The bias-corrected triangulation, if made.
    pub corrected: Option<CorrectedRow<'a>>,
}

#[derive(Serialize)]
struct ParameterJson {
    name: &'static str,
    value: f64,
    std: f64,
    fixed: bool,
    poorly_observed: bool,
}

#[derive(Serialize)]
struct CameraJson<'a> {
    camera: usize,
    width: u32,
    height: u32,
    rms_px: f64,
    points: usize,
    iterations: usize,
    condition_number: f64,
    located: Option<usize>,
    parameters: Vec<ParameterJson>,
    warnings: &'a [String],
}

#[derive(Serialize)]
struct CorrectedJson {
    x: f64,
    y: f64,
    z: f64,
    reproj_rms_px: f64,
    correction_px: [f64; 2],
    shift_mm: f64,
    error_mm: f64,
}

#[derive(Serialize)]
struct TargetJson {
    id: Option<usize>,
    detections: [usize; 2],
    x: f64,
    y: f64,
    z: f64,
    reproj_rms_px: f64,
    sigma_mm: Option<f64>,
    error_mm: Option<f64>,
    corrected: Option<CorrectedJson>,
}

#[derive(Serialize)]
struct CaptureJson<'a> {
    format: u32,
    method: &'a str,
    seed: u64,
    grid_sigma_px: f64,
    cameras: Vec<CameraJson<'a>>,
    layout_targets: usize,
    targets: Vec<TargetJson>,
    correction_error: Option<&'a str>,
    elapsed_ms: f64,
}

/// The JSON document.
pub fn to_json(
    header: &CaptureHeader<'_>,
    calibrations: &[CameraCalibration],
    targets: &[TargetRow<'_>],
) -> Result<String, serde_json::Error> {
    let cameras = calibrations
        .iter()
        .enumerate()
        .map(|(k, cal)| CameraJson {
            camera: k,
            width: cal.camera.width,
            height: cal.camera.height,
            rms_px: cal.rms_px,
            points: cal.views.iter().map(|v| v.residuals_px.len()).sum(),
            iterations: cal.iterations,
            condition_number: cal.condition_number,
            located: header.located.get(k).copied(),
            parameters: cal
                .parameters
                .iter()
                .map(|p| ParameterJson {
                    name: p.name,
                    value: p.value,
                    std: p.std,
                    fixed: p.fixed,
                    poorly_observed: p.poorly_observed,
                })
                .collect(),
            warnings: &cal.warnings,
        })
        .collect();
    let targets = targets
        .iter()
        .map(|t| {
            let p = t.triangulated;
            TargetJson {
                id: t.id,
                detections: t.detections,
                x: p.point_mm.x,
                y: p.point_mm.y,
                z: p.point_mm.z,
                reproj_rms_px: p.reproj_rms_px,
                sigma_mm: t.sigma_mm,
                error_mm: t.error_mm,
                corrected: t.corrected.as_ref().map(|c| CorrectedJson {
                    x: c.triangulated.point_mm.x,
                    y: c.triangulated.point_mm.y,
                    z: c.triangulated.point_mm.z,
                    reproj_rms_px: c.triangulated.reproj_rms_px,
                    correction_px: c.correction_px,
                    shift_mm: c.shift_mm,
                    error_mm: c.error_mm,
                }),
            }
        })
        .collect();
    serde_json::to_string(&CaptureJson {
        format: 1,
        method: header.method,
        seed: header.seed,
        grid_sigma_px: header.grid_sigma_px,
        cameras,
        layout_targets: header.layout_targets,
        targets,
        correction_error: header.correction_error,
        elapsed_ms: header.elapsed_ms,
    })
}

/// The header of the CSV table.
pub const CSV_HEADER: &str = "id,detection_0,detection_1,x,y,z,reproj_rms_px,sigma_mm,error_mm,corrected_x,corrected_y,corrected_z,corrected_reproj_rms_px,correction_0_px,correction_1_px,shift_mm,corrected_error_mm";

/// The CSV table: one row per target, empty fields where a value is
/// missing or not a number.
pub fn to_csv(targets: &[TargetRow<'_>]) -> String {
    let num = |v: Option<f64>| match v {
        Some(v) if v.is_finite() => v.to_string(),
        _ => String::new(),
    };
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for t in targets {
        let p = &t.triangulated.point_mm;
        let c = t.corrected.as_ref();
        let cp = c.map(|c| c.triangulated.point_mm);
        let fields = [
            t.id.map_or(String::new(), |id| id.to_string()),
            t.detections[0].to_string(),
            t.detections[1].to_string(),
            num(Some(p.x)),
            num(Some(p.y)),
            num(Some(p.z)),
            num(Some(t.triangulated.reproj_rms_px)),
            num(t.sigma_mm),
            num(t.error_mm),
            num(cp.map(|p| p.x)),
            num(cp.map(|p| p.y)),
            num(cp.map(|p| p.z)),
            num(c.map(|c| c.triangulated.reproj_rms_px)),
            num(c.map(|c| c.correction_px[0])),
            num(c.map(|c| c.correction_px[1])),
            num(c.map(|c| c.shift_mm)),
            num(c.map(|c| c.error_mm)),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix3, Point3, Vector2};

    use super::*;

    fn point(z: f64) -> TriangulatedPoint {
        TriangulatedPoint {
            point_mm: Point3::new(1.5, -2.0, z),
            reprojection_errors_px: vec![Vector2::new(0.01, 0.0), Vector2::new(-0.01, 0.0)],
            reproj_rms_px: 0.01,
            covariance_per_px2: Matrix3::identity(),
        }
    }

    #[test]
    fn json_and_csv_hold_every_target() {
        let (plain, fixed) = (point(2000.0), point(2000.004));
        let rows = vec![
            TargetRow {
                id: Some(1),
                detections: [0, 2],
                triangulated: &plain,
                sigma_mm: Some(0.03),
                error_mm: Some(0.05),
                corrected: Some(CorrectedRow {
                    triangulated: &fixed,
                    correction_px: [0.002, 0.003],
                    shift_mm: 0.004,
                    error_mm: 0.049,
                }),
            },
            TargetRow {
                id: None,
                detections: [1, 1],
                triangulated: &plain,
                sigma_mm: None,
                error_mm: None,
                corrected: None,
            },
        ];
        let header = CaptureHeader {
            method: "point-line",
            seed: 3,
            grid_sigma_px: 0.02,
            layout_targets: 12,
            located: vec![12, 12],
            correction_error: None,
            elapsed_ms: f64::NAN,
        };
        let v: serde_json::Value =
            serde_json::from_str(&to_json(&header, &[], &rows).unwrap()).unwrap();
        assert_eq!(v["format"], 1);
        assert_eq!(v["targets"][0]["id"], 1);
        assert_eq!(v["targets"][0]["z"], 2000.0);
        assert_eq!(v["targets"][0]["corrected"]["z"], 2000.004);
        assert!(v["targets"][1]["id"].is_null());
        assert!(v["targets"][1]["corrected"].is_null());
        assert!(v["elapsed_ms"].is_null(), "NaN is written as null");
        let csv = to_csv(&rows);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        let columns = CSV_HEADER.split(',').count();
        for l in &lines {
            assert_eq!(l.split(',').count(), columns, "{l}");
        }
        assert!(lines[1].starts_with("1,0,2,1.5,-2,2000,0.01,0.03,0.05,1.5,-2,2000.004,"));
        assert!(lines[2].starts_with(",1,1,1.5,"));
    }
}
