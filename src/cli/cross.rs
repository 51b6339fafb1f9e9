//! `poselab cross IMAGE --format json [--method M]` (FORMATS.md `cross`).
//!
//! Finds the laser cross in one 8- or 16-bit grayscale image and prints its
//! centre, tilt and per-line angles. `elapsed_ms` is the time of
//! [`crate::pipeline::stripe::find_cross`] alone (through
//! [`crate::workflows::cross_measurement::measure_cross`], the Laser cross
//! panel's step): decoding the image and printing are excluded, as
//! FORMATS.md requires. An undecodable image, or an image in which no cross
//! can be found (no stripe, one stripe, parallel stripes, no contrast), is
//! refused with exit status 2 and the reason on stderr.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use super::{CliError, OutputFormat};
use crate::pipeline::image::GrayImage;
use crate::pipeline::stripe::{CenterMethod, CrossParams, CrossResult};
use crate::workflows::cross_measurement::measure_cross;

/// The section-centre method on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// IGCF-W, LP-S and gray gravity fused by line-variance weights (default).
    IgcfFused,
    /// The seed's IGCF (saturation rule, 5-9 samples, Gaussian fit).
    Igcf,
    /// Gray-gravity centroid (baseline).
    GrayGravity,
    /// Plain Gaussian fit without the saturation rule (baseline).
    Gaussian,
    /// Three-point log-parabola (Gaussian interpolation) at the maximum (baseline).
    LogParabola,
    /// Steger's Hessian line detector (baseline).
    Steger,
}

impl From<MethodArg> for CenterMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::IgcfFused => CenterMethod::IgcfFused,
            MethodArg::Igcf => CenterMethod::Igcf,
            MethodArg::GrayGravity => CenterMethod::GrayGravity,
            MethodArg::Gaussian => CenterMethod::Gaussian,
            MethodArg::LogParabola => CenterMethod::LogParabola,
            MethodArg::Steger => CenterMethod::Steger,
        }
    }
}

/// Arguments of `poselab cross`.
#[derive(Debug, Clone, Args)]
pub struct CrossArgs {
    /// The grayscale image (8- or 16-bit PNG, TIFF or PGM; BMP; JPEG).
    pub image: PathBuf,
    /// Output format (only json).
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
    /// Section-centre method.
    #[arg(long, value_enum, default_value = "igcf-fused")]
    pub method: MethodArg,
    /// Fixed binary threshold in gray levels (default: Otsu).
    #[arg(long, value_name = "GRAY")]
    pub threshold: Option<u16>,
}

#[derive(serde::Serialize)]
struct Point {
    x: f64,
    y: f64,
}

#[derive(serde::Serialize)]
struct Line {
    angle_deg: f64,
    points_used: usize,
}

/// The FORMATS.md document, fields in its order.
#[derive(serde::Serialize)]
struct CrossJson<'a> {
    format: u32,
    image: &'a str,
    center: Point,
    angle_deg: f64,
    h_line: Line,
    v_line: Line,
    elapsed_ms: f64,
}

/// The JSON document for a found cross (`image` as the user named it).
pub fn cross_json(image: &str, result: &CrossResult, elapsed_ms: f64) -> Result<String, CliError> {
    let g = &result.geometry;
    let doc = CrossJson {
        format: 1,
        image,
        center: Point {
            x: g.center_x_px,
            y: g.center_y_px,
        },
        angle_deg: g.tilt_deg,
        h_line: Line {
            angle_deg: result.h_line.angle_deg,
            points_used: result.h_line.points_used,
        },
        v_line: Line {
            angle_deg: result.v_line.angle_deg,
            points_used: result.v_line.points_used,
        },
        elapsed_ms,
    };
    serde_json::to_string(&doc).map_err(CliError::failure)
}

/// Decoded image in, JSON out: the subcommand without file I/O.
pub fn cross_from_image(
    name: &str,
    image: &GrayImage,
    args: &CrossArgs,
) -> Result<String, CliError> {
    if args.format != OutputFormat::Json {
        return Err(CliError::bad_input(
            "cross: only --format json is supported",
        ));
    }
    let params = CrossParams {
        method: args.method.into(),
        segment: crate::pipeline::stripe::segment::SegmentParams {
            threshold_gray: args.threshold,
            ..Default::default()
        },
        ..Default::default()
    };
    let start = Instant::now();
    let result = measure_cross(image, &params, None).result;
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    let result = result.map_err(|e| CliError::bad_input(format!("{e}: {name}")))?;
    cross_json(name, &result, elapsed_ms)
}

/// Runs `poselab cross`.
pub fn run(args: &CrossArgs) -> Result<(), CliError> {
    let name = args.image.display().to_string();
    let image = GrayImage::load(&args.image)
        .map_err(|e| CliError::bad_input(format!("cannot read image: {e}: {name}")))?;
    let json = cross_from_image(&name, &image, args)?;
    println!("{json}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::image::BitDepth;
    use crate::sim::stripe_render::{render_cross, CrossScene};

    fn args(method: MethodArg) -> CrossArgs {
        CrossArgs {
            image: PathBuf::from("k0.png"),
            format: OutputFormat::Json,
            method,
            threshold: None,
        }
    }

    #[test]
    fn json_has_exactly_the_formats_md_keys_in_order() {
        let mut scene = CrossScene::typical(2);
        scene.sensor.width = 400;
        scene.sensor.height = 300;
        scene.center_x_px = 200.25;
        scene.center_y_px = 150.5;
        let img = render_cross(&scene).unwrap();
        let out = cross_from_image("k0.png", &img, &args(MethodArg::Igcf)).unwrap();
        let keys: Vec<&str> = [
            "\"format\":1",
            "\"image\":\"k0.png\"",
            "\"center\":{\"x\":",
            ",\"y\":",
            "\"angle_deg\":",
            "\"h_line\":{\"angle_deg\":",
            "\"points_used\":",
            "\"v_line\":{\"angle_deg\":",
            "\"elapsed_ms\":",
        ]
        .to_vec();
        let mut at = 0;
        for k in keys {
            let found = out[at..]
                .find(k)
                .unwrap_or_else(|| panic!("{k} missing after {at} in {out}"));
            at += found + k.len();
        }
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v.as_object().unwrap().len(), 7);
        // 0.01 px: five sigma of this 400x300 scene (see the stripe tests).
        assert!(
            (v["center"]["x"].as_f64().unwrap() - 200.25).abs() < 0.01,
            "{out}"
        );
        assert!(
            (v["center"]["y"].as_f64().unwrap() - 150.5).abs() < 0.01,
            "{out}"
        );
        assert!(
            (v["angle_deg"].as_f64().unwrap() - 0.8).abs() < 0.01,
            "{out}"
        );
        assert!(v["h_line"]["points_used"].as_u64().unwrap() > 300);
        assert!(v["elapsed_ms"].as_f64().unwrap() >= 0.0);
    }

    #[test]
    fn every_pipeline_method_has_its_cli_name() {
        use clap::ValueEnum;
        let cli: Vec<(String, CenterMethod)> = MethodArg::value_variants()
            .iter()
            .map(|&m| {
                (
                    m.to_possible_value().unwrap().get_name().to_string(),
                    m.into(),
                )
            })
            .collect();
        assert_eq!(cli.len(), CenterMethod::ALL.len());
        for (name, method) in &cli {
            assert_eq!(name, method.name());
        }
        for m in CenterMethod::ALL {
            assert!(cli.iter().any(|(_, c)| *c == m), "{m:?} has no CLI name");
        }
    }

    #[test]
    fn images_without_a_cross_are_bad_input() {
        let white = GrayImage::filled(64, 48, BitDepth::Eight, 255).unwrap();
        let e = cross_from_image("w.png", &white, &args(MethodArg::IgcfFused)).unwrap_err();
        assert_eq!(e.status, 2);
        assert!(
            e.message.contains("no contrast") && e.message.ends_with("w.png"),
            "{}",
            e.message
        );
        let mut csv = args(MethodArg::Igcf);
        csv.format = OutputFormat::Csv;
        assert_eq!(
            cross_from_image("w.png", &white, &csv).unwrap_err().status,
            2
        );
    }
}
