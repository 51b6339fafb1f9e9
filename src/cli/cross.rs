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
//!
//! Beyond the FORMATS.md keys the document carries the 1-sigmas of the
//! centre and the tilt from the line fits (`center_sigma`,
//! `angle_sigma_deg`). With `--camera CAM.json` (a FORMATS.md camera file
//! of the image's size) it adds `"camera"` and `"undistorted"`: the same
//! cross with the section centres undistorted by the camera's lens model
//! and the lines fitted in the ideal image, where a straight laser line is
//! straight ([`crate::pipeline::stripe::undistorted_cross`]); its
//! coordinates are ideal pixels (K applied to the undistorted normalised
//! point). A camera whose distortion cannot be inverted over the image, or
//! whose size differs from the image's, is refused (exit 2) with the camera
//! file named.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use super::{CliError, OutputFormat};
use crate::formats::camera_file::parse_camera;
use crate::pipeline::geometry::camera::CameraModel;
use crate::pipeline::image::GrayImage;
use crate::pipeline::stripe::undistorted_cross::{
    check_undistortion_over_image, undistort_cross, UndistortedCross,
};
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
    /// A FORMATS.md camera file: also report the cross fitted in the
    /// camera's undistorted (ideal) image.
    #[arg(long, value_name = "CAM.json")]
    pub camera: Option<PathBuf>,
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

/// The FORMATS.md document, fields in its order, then the additions.
#[derive(serde::Serialize)]
struct CrossJson<'a> {
    format: u32,
    image: &'a str,
    center: Point,
    angle_deg: f64,
    h_line: Line,
    v_line: Line,
    elapsed_ms: f64,
    center_sigma: Point,
    angle_sigma_deg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    camera: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    undistorted: Option<UndistortedJson>,
}

/// The cross in the ideal image (`--camera`).
#[derive(serde::Serialize)]
struct UndistortedJson {
    center: Point,
    center_sigma: Point,
    angle_deg: f64,
    angle_sigma_deg: f64,
    h_line: Line,
    v_line: Line,
}

/// The JSON document for a found cross (`image` as the user named it).
pub fn cross_json(image: &str, result: &CrossResult, elapsed_ms: f64) -> Result<String, CliError> {
    cross_json_with(image, result, None, elapsed_ms)
}

/// [`cross_json`] with the undistorted cross of `--camera` (and the
/// camera file's name).
pub fn cross_json_with(
    image: &str,
    result: &CrossResult,
    undistorted: Option<(&str, &UndistortedCross)>,
    elapsed_ms: f64,
) -> Result<String, CliError> {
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
        center_sigma: Point {
            x: g.sigma_center_x_px,
            y: g.sigma_center_y_px,
        },
        angle_sigma_deg: g.sigma_tilt_deg,
        camera: undistorted.map(|u| u.0),
        undistorted: undistorted.map(|(_, u)| UndistortedJson {
            center: Point {
                x: u.geometry.center_x_px,
                y: u.geometry.center_y_px,
            },
            center_sigma: Point {
                x: u.geometry.sigma_center_x_px,
                y: u.geometry.sigma_center_y_px,
            },
            angle_deg: u.geometry.tilt_deg,
            angle_sigma_deg: u.geometry.sigma_tilt_deg,
            h_line: Line {
                angle_deg: u.h_line.angle_deg,
                points_used: u.h_line.points_used,
            },
            v_line: Line {
                angle_deg: u.v_line.angle_deg,
                points_used: u.v_line.points_used,
            },
        }),
    };
    serde_json::to_string(&doc).map_err(CliError::failure)
}

/// A camera file's text and name, checked against the image: its size
/// must be the image's and its distortion invertible over it.
pub fn camera_for_image(
    text: &str,
    name: &str,
    image: &GrayImage,
) -> Result<CameraModel, CliError> {
    let camera = parse_camera(text, name).map_err(CliError::bad_input)?.model;
    camera
        .validate()
        .map_err(|e| CliError::bad_input(format!("camera: {e}: {name}")))?;
    if (camera.width, camera.height) != (image.width(), image.height()) {
        return Err(CliError::bad_input(format!(
            "the camera is {}x{} px, the image {}x{} px: {name}",
            camera.width,
            camera.height,
            image.width(),
            image.height()
        )));
    }
    check_undistortion_over_image(&camera, camera.width, camera.height).map_err(|(x, y)| {
        CliError::bad_input(format!(
            "the camera's lens distortion cannot be inverted over its image (the iterative undistortion does not converge at pixel ({x:.1}, {y:.1})): {name}"
        ))
    })?;
    Ok(camera)
}

/// Decoded image in, JSON out: the subcommand without file I/O.
pub fn cross_from_image(
    name: &str,
    image: &GrayImage,
    args: &CrossArgs,
) -> Result<String, CliError> {
    cross_from_image_with_camera(name, image, None, args)
}

/// [`cross_from_image`] with a checked camera (`--camera`) and its name.
pub fn cross_from_image_with_camera(
    name: &str,
    image: &GrayImage,
    camera: Option<(&str, &CameraModel)>,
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
    let result = result.map_err(|e| CliError::bad_input(format!("{e}: {name}")))?;
    let undistorted = match camera {
        Some((camera_name, model)) => Some((
            camera_name,
            undistort_cross(&result, model, params.bisquare_c)
                .map_err(|e| CliError::bad_input(format!("{e}: {name}")))?,
        )),
        None => None,
    };
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    cross_json_with(
        name,
        &result,
        undistorted.as_ref().map(|(n, u)| (*n, u)),
        elapsed_ms,
    )
}

/// Runs `poselab cross`.
pub fn run(args: &CrossArgs) -> Result<(), CliError> {
    let name = args.image.display().to_string();
    let image = GrayImage::load(&args.image)
        .map_err(|e| CliError::bad_input(format!("cannot read image: {e}: {name}")))?;
    let camera = match &args.camera {
        Some(path) => {
            let camera_name = path.display().to_string();
            let text = super::read_text_or(path, |e| format!("cannot read {camera_name}: {e}"))?;
            Some((
                camera_name.clone(),
                camera_for_image(&text, &camera_name, &image)?,
            ))
        }
        None => None,
    };
    let json = cross_from_image_with_camera(
        &name,
        &image,
        camera.as_ref().map(|(n, c)| (n.as_str(), c)),
        args,
    )?;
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
            camera: None,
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
        // The FORMATS.md keys and the two sigmas.
        assert_eq!(v.as_object().unwrap().len(), 9);
        assert!(v["center_sigma"]["x"].as_f64().unwrap() > 0.0);
        assert!(v["angle_sigma_deg"].as_f64().unwrap() > 0.0);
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

    fn camera_text(k1: f64) -> String {
        format!(
            "{{\"format\":1,\"width\":800,\"height\":600,\
             \"intrinsics\":{{\"fx\":800.0,\"fy\":800.0,\"cx\":399.5,\"cy\":299.5}},\
             \"distortion\":{{\"k1\":{k1},\"k2\":0.0,\"p1\":0.0005,\"p2\":-0.0003,\"k3\":0.0}},\
             \"pose\":{{\"x\":0,\"y\":0,\"z\":0,\"qw\":1,\"qx\":0,\"qy\":0,\"qz\":0}}}}"
        )
    }

    #[test]
    fn a_camera_gives_the_undistorted_cross_beside_the_raw_one() {
        use crate::pipeline::lasercross::image_from_screen::LensDistortion;
        use crate::sim::lens_stripe_render::render_cross_through_lens;
        use crate::sim::lens_stripe_render::RenderLens;
        // The ideal cross off-centre, through a lens with k1 = −0.08 on a
        // normalising length of 800 px: the stripes are visibly curved.
        let mut scene = CrossScene::typical(4);
        scene.sensor.width = 800;
        scene.sensor.height = 600;
        scene.sensor.noise_gray = 1.0;
        scene.center_x_px = 250.3;
        scene.center_y_px = 180.6;
        scene.h_angle_deg = 1.5;
        scene.v_angle_deg = 2.0;
        let lens = RenderLens {
            center_px: [399.5, 299.5],
            scale_px: 800.0,
            distortion: LensDistortion {
                k1: -0.08,
                k2: 0.0,
                p1: 0.0005,
                p2: -0.0003,
                k3: 0.0,
            },
        };
        let img = render_cross_through_lens(&scene, &lens).unwrap();
        let camera = camera_for_image(&camera_text(-0.08), "cam.json", &img).unwrap();
        let out = cross_from_image_with_camera(
            "k0.png",
            &img,
            Some(("cam.json", &camera)),
            &args(MethodArg::IgcfFused),
        )
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["camera"], "cam.json");
        let u = &v["undistorted"];
        let (ux, uy) = (
            u["center"]["x"].as_f64().unwrap(),
            u["center"]["y"].as_f64().unwrap(),
        );
        let su = u["center_sigma"]["x"].as_f64().unwrap();
        // Within 5 of its own sigmas (a few thousandths of a pixel) of the
        // ideal cross, the tilt within 5 sigma of 1.75°.
        assert!(
            (ux - 250.3).abs() < 5.0 * su.max(1e-3) && (uy - 180.6).abs() < 5.0 * su.max(1e-3),
            "{out}"
        );
        let tilt = u["angle_deg"].as_f64().unwrap();
        let st = u["angle_sigma_deg"].as_f64().unwrap();
        assert!((tilt - 1.75).abs() < 5.0 * st.max(1e-4), "{out}");
        // The raw cross is where the lens put it, a pixel away.
        let raw_x = v["center"]["x"].as_f64().unwrap();
        let raw_y = v["center"]["y"].as_f64().unwrap();
        assert!((raw_x - ux).hypot(raw_y - uy) > 0.5, "{out}");
    }

    #[test]
    fn a_camera_that_cannot_be_inverted_or_of_another_size_is_refused() {
        let img = GrayImage::filled(800, 600, BitDepth::Eight, 10).unwrap();
        // k1 = −1.5 folds the radial map inside the image's corners.
        let e = camera_for_image(&camera_text(-1.5), "bad.json", &img).unwrap_err();
        assert_eq!(e.status, 2);
        assert!(
            e.message.contains("cannot be inverted") && e.message.ends_with("bad.json"),
            "{}",
            e.message
        );
        let small = GrayImage::filled(400, 300, BitDepth::Eight, 10).unwrap();
        let e = camera_for_image(&camera_text(-0.08), "cam.json", &small).unwrap_err();
        assert!(
            e.message.contains("800x600") && e.message.ends_with("cam.json"),
            "{}",
            e.message
        );
    }
}
