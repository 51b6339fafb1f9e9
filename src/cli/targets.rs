//! `poselab targets IMAGE --method M --format json|csv [--all-methods]`
//! (FORMATS.md): every circular target of a grayscale image.
//!
//! JSON keys follow FORMATS.md in its order; each target also carries
//! `sigma_px` (the method's 1-sigma centre uncertainty, `null` where the
//! method has none), `partial` (border or merged targets, reported with
//! their binary moments and not fitted) and `partial_reason` (`"border"`,
//! `"merged"` or `null`). `elapsed_ms` is the time of
//! detection and fitting only, measured after the image is decoded and
//! before anything is formatted. `--all-methods` runs every method on the
//! same detected blobs and prints their centres side by side.

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use super::{CliError, OutputFormat};
use crate::pipeline::image::{GrayImage, ImageError};
use crate::pipeline::targets::{Method, Params, PartialReason, Target, TargetReport, Threshold};
use crate::workflows::target_measurement::{measure_targets, TargetMeasurementError};

/// Arguments of `poselab targets`.
#[derive(Debug, Clone, clap::Args)]
pub struct TargetsArgs {
    /// The image: 8- or 16-bit grayscale PNG, TIFF or PGM, or BMP or JPEG
    /// (colour is converted to luma).
    pub image: PathBuf,
    /// centroid, binary-centroid, point, corrected-point, line or point-line.
    #[arg(long, default_value = "point-line", value_parser = parse_method)]
    pub method: Method,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
    /// Run every method and print their centres side by side.
    #[arg(long)]
    pub all_methods: bool,
    /// Fixed detection threshold (sample value) instead of Otsu's.
    #[arg(long, value_name = "VALUE")]
    pub threshold: Option<u16>,
}

fn parse_method(s: &str) -> Result<Method, String> {
    s.parse::<Method>().map_err(|e| e.to_string())
}

/// Runs the subcommand: loads the image and prints the output on stdout.
pub fn run(args: &TargetsArgs) -> Result<(), CliError> {
    let image = GrayImage::load(&args.image).map_err(|e| image_error(e, &args.image))?;
    let text = output(args, &image)?;
    print!("{text}");
    Ok(())
}

fn image_error(e: ImageError, path: &std::path::Path) -> CliError {
    match e {
        // The I/O error already ends with the path.
        ImageError::Io { .. } => CliError::bad_input(format!("cannot read image: {e}")),
        other => CliError::bad_input(format!("{other}: {}", path.display())),
    }
}

/// The subcommand's complete stdout for an already decoded image.
pub fn output(args: &TargetsArgs, image: &GrayImage) -> Result<String, CliError> {
    let mut params = Params::default();
    if let Some(t) = args.threshold {
        params.detection.threshold = Threshold::Fixed(t);
    }
    let name = args.image.display().to_string();
    let start = Instant::now();
    let method = (!args.all_methods).then_some(args.method);
    let reports = match measure_targets(image, method, &params, None) {
        Ok(m) => m.reports,
        Err(TargetMeasurementError::Locate(e)) => return Err(CliError::bad_input(e)),
        Err(e) => return Err(CliError::bad_input(e)),
    };
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    for r in &reports {
        for w in &r.warnings {
            eprintln!("poselab: warning: {w}: {name}");
        }
    }
    match (args.all_methods, args.format) {
        (false, OutputFormat::Json) => single_json(&name, image, &reports[0], elapsed_ms),
        (false, OutputFormat::Csv) => Ok(single_csv(&reports[0])),
        (true, OutputFormat::Json) => all_json(&name, image, &reports, elapsed_ms),
        (true, OutputFormat::Csv) => Ok(all_csv(&reports)),
    }
}

fn round(v: f64, decimals: i32) -> f64 {
    let k = 10f64.powi(decimals);
    (v * k).round() / k
}

#[derive(Serialize)]
struct TargetOut {
    x: f64,
    y: f64,
    semi_major: f64,
    semi_minor: f64,
    angle_deg: f64,
    area_px: u32,
    sigma_px: Option<f64>,
    partial: bool,
    partial_reason: Option<&'static str>,
}

impl From<&Target> for TargetOut {
    fn from(t: &Target) -> Self {
        Self {
            x: round(t.x, 4),
            y: round(t.y, 4),
            semi_major: round(t.semi_major, 4),
            semi_minor: round(t.semi_minor, 4),
            angle_deg: round(t.angle_deg, 3),
            area_px: t.area_px,
            sigma_px: t.sigma_px.map(|s| round(s, 5)),
            partial: t.partial.is_some(),
            partial_reason: t.partial.map(PartialReason::name),
        }
    }
}

#[derive(Serialize)]
struct SingleOut<'a> {
    format: u32,
    image: &'a str,
    width: u32,
    height: u32,
    method: String,
    targets: Vec<TargetOut>,
    elapsed_ms: f64,
}

fn to_json<T: Serialize>(value: &T) -> Result<String, CliError> {
    serde_json::to_string(value)
        .map(|s| s + "\n")
        .map_err(CliError::failure)
}

fn single_json(
    name: &str,
    image: &GrayImage,
    report: &TargetReport,
    elapsed_ms: f64,
) -> Result<String, CliError> {
    to_json(&SingleOut {
        format: 1,
        image: name,
        width: image.width(),
        height: image.height(),
        method: report.method.to_string(),
        targets: report.targets.iter().map(TargetOut::from).collect(),
        elapsed_ms: round(elapsed_ms, 3),
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

fn single_csv(report: &TargetReport) -> String {
    let mut s = String::from(
        "id,x,y,semi_major,semi_minor,angle_deg,area_px,sigma_px,partial,partial_reason\n",
    );
    for t in &report.targets {
        let o = TargetOut::from(t);
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            t.id,
            o.x,
            o.y,
            o.semi_major,
            o.semi_minor,
            o.angle_deg,
            o.area_px,
            opt(o.sigma_px),
            o.partial,
            o.partial_reason.unwrap_or("")
        ));
    }
    s
}

#[derive(Serialize)]
struct CentreOut {
    method: &'static str,
    x: Option<f64>,
    y: Option<f64>,
    sigma_px: Option<f64>,
}

#[derive(Serialize)]
struct ComparedTarget {
    id: usize,
    area_px: u32,
    partial: bool,
    partial_reason: Option<&'static str>,
    centres: Vec<CentreOut>,
}

#[derive(Serialize)]
struct AllOut<'a> {
    format: u32,
    image: &'a str,
    width: u32,
    height: u32,
    methods: Vec<&'static str>,
    targets: Vec<ComparedTarget>,
    elapsed_ms: f64,
}

/// Every blob id that any method reported, in order, with its area and
/// why it is partial, if it is.
fn blob_ids(reports: &[TargetReport]) -> Vec<(usize, u32, Option<PartialReason>)> {
    let mut ids: Vec<(usize, u32, Option<PartialReason>)> = reports
        .iter()
        .flat_map(|r| r.targets.iter().map(|t| (t.id, t.area_px, t.partial)))
        .collect();
    ids.sort_by_key(|t| t.0);
    ids.dedup_by_key(|t| t.0);
    ids
}

fn centre_of(report: &TargetReport, id: usize) -> CentreOut {
    let t = report.targets.iter().find(|t| t.id == id);
    CentreOut {
        method: report.method.name(),
        x: t.map(|t| round(t.x, 4)),
        y: t.map(|t| round(t.y, 4)),
        sigma_px: t.and_then(|t| t.sigma_px).map(|s| round(s, 5)),
    }
}

fn all_json(
    name: &str,
    image: &GrayImage,
    reports: &[TargetReport],
    elapsed_ms: f64,
) -> Result<String, CliError> {
    let targets = blob_ids(reports)
        .into_iter()
        .map(|(id, area_px, partial)| ComparedTarget {
            id,
            area_px,
            partial: partial.is_some(),
            partial_reason: partial.map(PartialReason::name),
            centres: reports.iter().map(|r| centre_of(r, id)).collect(),
        })
        .collect();
    to_json(&AllOut {
        format: 1,
        image: name,
        width: image.width(),
        height: image.height(),
        methods: reports.iter().map(|r| r.method.name()).collect(),
        targets,
        elapsed_ms: round(elapsed_ms, 3),
    })
}

fn all_csv(reports: &[TargetReport]) -> String {
    let mut s = String::from("id,area_px,partial,partial_reason");
    for r in reports {
        s.push_str(&format!(",{m}_x,{m}_y", m = r.method.name()));
    }
    s.push('\n');
    for (id, area, partial) in blob_ids(reports) {
        let reason = partial.map_or("", PartialReason::name);
        s.push_str(&format!("{id},{area},{},{reason}", partial.is_some()));
        for r in reports {
            let c = centre_of(r, id);
            s.push_str(&format!(",{},{}", opt(c.x), opt(c.y)));
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::ellipse_render::{render_targets, EllipseSpec, RenderParams};

    fn args(method: Method, format: OutputFormat, all: bool) -> TargetsArgs {
        TargetsArgs {
            image: PathBuf::from("a.png"),
            method,
            format,
            all_methods: all,
            threshold: None,
        }
    }

    fn image() -> GrayImage {
        let t = [
            EllipseSpec {
                x: 30.25,
                y: 28.5,
                semi_major: 9.0,
                semi_minor: 8.0,
                angle_deg: 12.5,
            },
            EllipseSpec {
                x: 80.0,
                y: 40.0,
                semi_major: 6.0,
                semi_minor: 6.0,
                angle_deg: 0.0,
            },
        ];
        render_targets(120, 70, &t, &RenderParams::default(), 0).unwrap()
    }

    #[test]
    fn json_has_the_formats_md_keys_in_order() {
        let out = output(
            &args(Method::PointLine, OutputFormat::Json, false),
            &image(),
        )
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["format"], 1);
        assert_eq!(v["image"], "a.png");
        assert_eq!(v["width"], 120);
        assert_eq!(v["method"], "point-line");
        let t = v["targets"].as_array().unwrap();
        assert_eq!(t.len(), 2);
        assert!((t[0]["x"].as_f64().unwrap() - 30.25).abs() < 0.01);
        assert!((t[0]["angle_deg"].as_f64().unwrap() - 12.5).abs() < 1.0);
        assert!(v["elapsed_ms"].as_f64().unwrap() >= 0.0);
        let order = [
            "\"format\"",
            "\"image\"",
            "\"width\"",
            "\"height\"",
            "\"method\"",
            "\"targets\"",
            "\"elapsed_ms\"",
        ];
        let pos: Vec<usize> = order.iter().map(|k| out.find(k).unwrap()).collect();
        assert!(pos.windows(2).all(|w| w[0] < w[1]), "{out}");
        let keys = [
            "\"x\"",
            "\"y\"",
            "\"semi_major\"",
            "\"semi_minor\"",
            "\"angle_deg\"",
            "\"area_px\"",
        ];
        let pos: Vec<usize> = keys.iter().map(|k| out.find(k).unwrap()).collect();
        assert!(pos.windows(2).all(|w| w[0] < w[1]), "{out}");
    }

    #[test]
    fn csv_and_all_methods() {
        let csv = output(&args(Method::Centroid, OutputFormat::Csv, false), &image()).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "id,x,y,semi_major,semi_minor,angle_deg,area_px,sigma_px,partial,partial_reason"
        );
        assert_eq!(lines.len(), 3);
        let all = output(&args(Method::Centroid, OutputFormat::Json, true), &image()).unwrap();
        let v: serde_json::Value = serde_json::from_str(&all).unwrap();
        assert_eq!(v["methods"].as_array().unwrap().len(), 6);
        let centres = v["targets"][0]["centres"].as_array().unwrap();
        assert_eq!(centres.len(), 6);
        for c in centres {
            assert!((c["x"].as_f64().unwrap() - 30.25).abs() < 0.1, "{c}");
        }
        let csv = output(&args(Method::Centroid, OutputFormat::Csv, true), &image()).unwrap();
        assert!(csv.starts_with(
            "id,area_px,partial,partial_reason,centroid_x,centroid_y,binary-centroid_x"
        ));
        assert_eq!(csv.lines().count(), 3);
    }

    /// A whole target, one cut by the left border and two merged ones.
    fn partial_image() -> GrayImage {
        let disc = |x: f64, y: f64, r: f64| EllipseSpec {
            x,
            y,
            semi_major: r,
            semi_minor: r,
            angle_deg: 0.0,
        };
        let t = [
            disc(60.0, 40.0, 8.0),
            disc(3.0, 40.0, 8.0),
            disc(120.0, 40.0, 8.0),
            disc(133.0, 40.0, 8.0),
        ];
        render_targets(170, 80, &t, &RenderParams::default(), 0).unwrap()
    }

    #[test]
    fn partial_targets_say_why() {
        let out = output(
            &args(Method::PointLine, OutputFormat::Json, false),
            &partial_image(),
        )
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let mut reasons: Vec<(i64, serde_json::Value)> = v["targets"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                (
                    t["x"].as_f64().unwrap().round() as i64,
                    t["partial_reason"].clone(),
                )
            })
            .collect();
        reasons.sort_by_key(|r| r.0);
        let names: Vec<String> = reasons.iter().map(|r| r.1.to_string()).collect();
        assert_eq!(names, ["\"border\"", "null", "\"merged\""], "{out}");
        let csv = output(
            &args(Method::PointLine, OutputFormat::Csv, false),
            &partial_image(),
        )
        .unwrap();
        assert!(csv.lines().any(|l| l.ends_with(",true,border")), "{csv}");
        assert!(csv.lines().any(|l| l.ends_with(",true,merged")), "{csv}");
        assert!(csv.lines().any(|l| l.ends_with(",false,")), "{csv}");
        let all = output(
            &args(Method::PointLine, OutputFormat::Json, true),
            &partial_image(),
        )
        .unwrap();
        assert!(all.contains("\"partial_reason\":\"merged\""), "{all}");
    }

    #[test]
    fn empty_image_gives_an_empty_list() {
        let img = GrayImage::filled(50, 40, crate::pipeline::image::BitDepth::Eight, 30).unwrap();
        let out = output(&args(Method::Line, OutputFormat::Json, false), &img).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["targets"].as_array().unwrap().len(), 0);
    }

    #[test]
    fn method_names_parse() {
        assert_eq!(parse_method("corrected-point"), Ok(Method::CorrectedPoint));
        assert!(parse_method("fitEllipse")
            .unwrap_err()
            .contains("unknown target method"));
    }
}
