//! `poselab lasercross RIG.ron --reference K0 P0 Q0 --current K1 P1 Q1
//! --format json`: the 6-DoF deviation of the laser-cross fixture between a
//! reference and a current pose.
//!
//! The six cross inputs are the JSON outputs of `poselab cross` (FORMATS.md:
//! `center.x`, `center.y`, `h_line.angle_deg`, `v_line.angle_deg`; other
//! keys are ignored), one per screen in the order k (X beam), p (Y beam),
//! q (Z beam). A cross file without `center` (no cross found) is refused
//! with the screen named. An input ending in `.png`, `.tif`, `.tiff`,
//! `.bmp`, `.pgm`, `.pnm`, `.jpg` or `.jpeg` is a camera image instead: the cross is found in it as the image chain
//! does ([`ChainOptions::cross_params_for`]: the `poselab cross` defaults
//! with every second section and 32 scan lines), and an image without a
//! cross is refused (exit 2) with the screen and the stripe module's
//! reason named.
//! The two kinds may be mixed.
//!
//! When all six inputs are images they go through the image chain
//! ([`crate::pipeline::lasercross::chain`]): each stripe's section centres
//! are undistorted by its camera's lens model in the rig and the lines
//! fitted in the ideal image, and each cross is weighted by the
//! uncertainty of its own line fits (residual scatter, points used,
//! bisquare weights). `--center-sigma-px` and `--tilt-sigma-deg` override
//! those sigmas (both or either; the other stays from the fit). Cross
//! files carry no line data: their centre and tangents are mapped through
//! the lens model, at the given sigmas (default 0.01 px, 0.002°).
//!
//! `model_fit` is the χ² test of the whitened residuals of both pose fits
//! (12 residuals, 6 parameters each): `chi2_per_dof` and `"ok": false`
//! when the rig model does not explain the crosses within their sigmas
//! (p < 0.001), a wrong rig file or a disturbed screen.
//!
//! Output (`--format json`):
//! ```json
//! {"format":1,"rig":"rig.ron",
//!  "translation_mm":{"x":..,"y":..,"z":..},
//!  "translation_sigma_mm":{"x":..,"y":..,"z":..},
//!  "rotation_deg":{"a":..,"b":..,"c":..},
//!  "rotation_sigma_deg":{"a":..,"b":..,"c":..},
//!  "redundancy_mm":{"x":..,"y":..,"z":..},
//!  "condition_number":..,
//!  "residual_sigma":{"reference":[k,p,q],"current":[k,p,q]},
//!  "elapsed_ms":..,
//!  "model_fit":{"chi2_per_dof":..,"ok":true},
//!  "sigma_source":"fit"}
//! ```
//! `elapsed_ms` is the time after reading the inputs: the cross search in
//! any images plus the inverse.
//! a, b, c are Δα, Δθ, Δγ about X, Y, Z (R = Rz(c) Ry(b) Rx(a)); sigmas are
//! 1 sigma from the cross noise (`--center-sigma-px`, `--tilt-sigma-deg`);
//! `redundancy_mm` is the difference of the seed's two estimates of each
//! translation (x: p − q, y: k − q, z: k − p). `--format csv` prints the
//! header `dx_mm,dy_mm,dz_mm,da_deg,db_deg,dc_deg,sx_mm,sy_mm,sz_mm,sa_deg,sb_deg,sc_deg,rx_mm,ry_mm,rz_mm`
//! and one row.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::{CliError, OutputFormat};
use crate::formats::cross_json::parse_cross;
use crate::formats::lasercross_rig::parse_rig;
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::chain::{
    deviation_from_found, find_crosses, image_cross_of, ChainError, ChainOptions, CrossNoiseModel,
    FoundCrosses,
};
use crate::pipeline::lasercross::image_from_screen::ImageCross;
use crate::pipeline::lasercross::inverse::{
    measure_deviation, CrossNoise, InverseOptions, PoseDeviation,
};
use crate::pipeline::lasercross::rig::LaserCrossRig;
use crate::pipeline::lasercross::ScreenId;
use crate::pipeline::stripe::find_cross;

/// Arguments of `poselab lasercross`.
#[derive(Debug, clap::Args)]
pub struct LaserCrossArgs {
    /// The rig description (RON, see `pipeline::lasercross::rig`).
    pub rig: PathBuf,
    /// Reference crosses of screens k, p, q: `poselab cross` JSON files or
    /// camera images (PNG, TIFF, BMP, PGM or JPEG).
    #[arg(long, num_args = 3, value_names = ["K0", "P0", "Q0"], required = true)]
    pub reference: Vec<PathBuf>,
    /// Current crosses of screens k, p, q: JSON files or images.
    #[arg(long, num_args = 3, value_names = ["K1", "P1", "Q1"], required = true)]
    pub current: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
    /// Cross-centre noise, 1 sigma per coordinate (px): overrides the
    /// images' own (default for cross files: 0.01).
    #[arg(long)]
    pub center_sigma_px: Option<f64>,
    /// Line-angle noise, 1 sigma (deg): overrides the images' own
    /// (default for cross files: 0.002).
    #[arg(long)]
    pub tilt_sigma_deg: Option<f64>,
}

/// The JSON (or CSV) output for a rig text and six cross texts, each with
/// the name to report.
pub fn deviation_output(
    rig: (&str, &str),
    reference: [(&str, &str); 3],
    current: [(&str, &str); 3],
    noise: &CrossNoise,
    format: OutputFormat,
) -> Result<String, CliError> {
    let (rig_text, rig_name) = rig;
    let rig = parse_rig(rig_text, rig_name).map_err(CliError::bad_input)?;
    let crosses = |files: [(&str, &str); 3]| -> Result<[Option<ImageCross>; 3], CliError> {
        let [a, b, c] = files;
        Ok([
            parse_cross(a.0, a.1).map_err(CliError::bad_input)?,
            parse_cross(b.0, b.1).map_err(CliError::bad_input)?,
            parse_cross(c.0, c.1).map_err(CliError::bad_input)?,
        ])
    };
    let reference = crosses(reference)?;
    let current = crosses(current)?;
    deviation_of_crosses(&rig, rig_name, &reference, &current, noise, format, 0.0)
}

/// The output for parsed crosses; `extra_ms` (time already spent on the
/// cross search) is added to `elapsed_ms`.
fn deviation_of_crosses(
    rig: &LaserCrossRig,
    rig_name: &str,
    reference: &[Option<ImageCross>; 3],
    current: &[Option<ImageCross>; 3],
    noise: &CrossNoise,
    format: OutputFormat,
    extra_ms: f64,
) -> Result<String, CliError> {
    let start = Instant::now();
    let d = measure_deviation(rig, reference, current, noise, &InverseOptions::default())
        .map_err(CliError::bad_input)?;
    let elapsed_ms = start.elapsed().as_secs_f64() * 1000.0 + extra_ms;
    Ok(match format {
        OutputFormat::Json => json_of(&d, rig_name, elapsed_ms, "fixed"),
        OutputFormat::Csv => csv_of(&d),
    })
}

/// The image chain on six images: undistorted line fits, sigmas from the
/// fits unless overridden.
fn deviation_of_images(
    rig: &LaserCrossRig,
    rig_name: &str,
    reference: &FoundCrosses,
    current: &FoundCrosses,
    overrides: (Option<f64>, Option<f64>),
    format: OutputFormat,
) -> Result<String, CliError> {
    let mut options = ChainOptions::default();
    let source = match overrides {
        (None, None) => "fit",
        (Some(c), Some(t)) => {
            options.noise = CrossNoiseModel::Fixed(CrossNoise {
                center_sigma_px: c,
                tilt_sigma_deg: t,
            });
            "fixed"
        }
        (c, t) => {
            options.noise = CrossNoiseModel::FitWithOverrides {
                center_sigma_px: c,
                tilt_sigma_deg: t,
            };
            "fit with overrides"
        }
    };
    let m = deviation_from_found(rig, reference, current, &options).map_err(CliError::bad_input)?;
    let elapsed_ms = m.timing.total_ms();
    Ok(match format {
        OutputFormat::Json => json_of(&m.deviation, rig_name, elapsed_ms, source),
        OutputFormat::Csv => csv_of(&m.deviation),
    })
}

/// Whether a path names a camera image (by extension).
pub fn is_image(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .is_some_and(|e| crate::pipeline::image::IMAGE_EXTENSIONS.contains(&e.as_str()))
}

/// The cross of one screen from a JSON file or an image, and the time of
/// the cross search (ms, 0 for JSON).
fn load_cross(path: &Path, screen: ScreenId) -> Result<(Option<ImageCross>, f64), CliError> {
    let name = path.display().to_string();
    if !is_image(path) {
        let text = super::read_text_or(path, |e| format!("cannot read {name}: {e}"))?;
        return Ok((parse_cross(&text, &name).map_err(CliError::bad_input)?, 0.0));
    }
    let image = GrayImage::load(path).map_err(|e| CliError::bad_input(format!("{name}: {e}")))?;
    let start = Instant::now();
    let params = ChainOptions::default().cross_params_for(image.width(), image.height());
    let found = find_cross(&image, &params).map_err(|e| {
        CliError::bad_input(format!("screen {screen}: no laser cross in {name}: {e}"))
    })?;
    Ok((
        Some(image_cross_of(&found)),
        start.elapsed().as_secs_f64() * 1000.0,
    ))
}

fn json_of(d: &PoseDeviation, rig_name: &str, elapsed_ms: f64, sigma_source: &str) -> String {
    let xyz = |v: [f64; 3]| serde_json::json!({"x": v[0], "y": v[1], "z": v[2]});
    let abc = |v: [f64; 3]| serde_json::json!({"a": v[0], "b": v[1], "c": v[2]});
    let red = d.redundancy.map(|r| r.difference_mm);
    serde_json::json!({
        "format": 1,
        "rig": rig_name,
        "translation_mm": xyz(d.translation_mm),
        "translation_sigma_mm": xyz(d.translation_sigma_mm),
        "rotation_deg": abc(d.rotation_deg),
        "rotation_sigma_deg": abc(d.rotation_sigma_deg),
        "redundancy_mm": xyz(red),
        "condition_number": d.condition_number,
        "residual_sigma": {"reference": d.reference_residual_sigma, "current": d.current_residual_sigma},
        "elapsed_ms": elapsed_ms,
        "model_fit": {"chi2_per_dof": d.model_fit.chi2_per_dof, "ok": d.model_fit.ok},
        "sigma_source": sigma_source,
    })
    .to_string()
}

fn csv_of(d: &PoseDeviation) -> String {
    let mut values: Vec<f64> = Vec::new();
    values.extend(d.translation_mm);
    values.extend(d.rotation_deg);
    values.extend(d.translation_sigma_mm);
    values.extend(d.rotation_sigma_deg);
    values.extend(d.redundancy.map(|r| r.difference_mm));
    let row: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
    format!(
        "dx_mm,dy_mm,dz_mm,da_deg,db_deg,dc_deg,sx_mm,sy_mm,sz_mm,sa_deg,sb_deg,sc_deg,rx_mm,ry_mm,rz_mm\n{}",
        row.join(",")
    )
}

/// Runs the subcommand.
pub fn run(args: &LaserCrossArgs) -> Result<(), CliError> {
    let rig_name = args.rig.display().to_string();
    let rig_text = super::read_text_or(&args.rig, |e| format!("cannot read {rig_name}: {e}"))?;
    let rig = parse_rig(&rig_text, &rig_name).map_err(CliError::bad_input)?;
    if args.reference.len() != 3 || args.current.len() != 3 {
        return Err(CliError::bad_input(
            "--reference and --current take three cross files or images each (k, p, q)",
        ));
    }
    let all_images = args
        .reference
        .iter()
        .chain(&args.current)
        .all(|p| is_image(p));
    if all_images {
        let found = |paths: &[PathBuf]| -> Result<FoundCrosses, CliError> {
            let mut images = Vec::with_capacity(3);
            for path in paths {
                let name = path.display().to_string();
                images.push(
                    GrayImage::load(path)
                        .map_err(|e| CliError::bad_input(format!("{name}: {e}")))?,
                );
            }
            find_crosses(
                [&images[0], &images[1], &images[2]],
                &ChainOptions::default(),
            )
            .map_err(|e| {
                let ChainError::NoCross { screen, .. } = &e else {
                    return CliError::bad_input(e);
                };
                CliError::bad_input(format!("{e}: {}", paths[screen.index()].display()))
            })
        };
        let reference = found(&args.reference)?;
        let current = found(&args.current)?;
        let out = deviation_of_images(
            &rig,
            &rig_name,
            &reference,
            &current,
            (args.center_sigma_px, args.tilt_sigma_deg),
            args.format,
        )?;
        println!("{out}");
        return Ok(());
    }
    let mut search_ms = 0.0;
    let mut load = |paths: &[PathBuf]| -> Result<[Option<ImageCross>; 3], CliError> {
        let mut out = [None; 3];
        for id in ScreenId::ALL {
            let (cross, ms) = load_cross(&paths[id.index()], id)?;
            out[id.index()] = cross;
            search_ms += ms;
        }
        Ok(out)
    };
    let reference = load(&args.reference)?;
    let current = load(&args.current)?;
    let fixed = CrossNoise::default();
    let noise = CrossNoise {
        center_sigma_px: args.center_sigma_px.unwrap_or(fixed.center_sigma_px),
        tilt_sigma_deg: args.tilt_sigma_deg.unwrap_or(fixed.tilt_sigma_deg),
    };
    let out = deviation_of_crosses(
        &rig,
        &rig_name,
        &reference,
        &current,
        &noise,
        args.format,
        search_ms,
    )?;
    println!("{out}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use crate::sim::lasercross_rig::{RigErrors, VirtualLaserCrossRig};
    use nalgebra::Vector3;

    fn cross_json(c: &ImageCross, image: &str) -> String {
        format!(
            "{{\"format\":1,\"image\":\"{image}\",\"center\":{{\"x\":{},\"y\":{}}},\"angle_deg\":0.0,\
             \"h_line\":{{\"angle_deg\":{},\"points_used\":1000}},\"v_line\":{{\"angle_deg\":{},\"points_used\":900}},\"elapsed_ms\":0.5}}",
            c.center_px[0], c.center_px[1], c.h_angle_deg, c.v_angle_deg
        )
    }

    fn files() -> (String, Vec<String>, Vec<String>) {
        let sim = VirtualLaserCrossRig::new(
            LaserCrossRig::default_rig(),
            &RigErrors::none(),
            CrossNoise::default(),
            1,
        )
        .unwrap();
        let rig = ron::ser::to_string_pretty(&sim.nominal, Default::default()).unwrap();
        let c0 = sim
            .image_crosses_exact(&pose_from_xyz_abc(Vector3::zeros(), Vector3::zeros()))
            .unwrap();
        let c1 = sim
            .image_crosses_exact(&pose_from_xyz_abc(
                Vector3::new(10.0, 0.0, -5.0),
                Vector3::new(0.0, 1.0, 0.0),
            ))
            .unwrap();
        let r = c0.iter().map(|c| cross_json(c, "a.png")).collect();
        let c = c1.iter().map(|c| cross_json(c, "b.png")).collect();
        (rig, r, c)
    }

    fn run_on(
        rig: &str,
        r: &[String],
        c: &[String],
        format: OutputFormat,
    ) -> Result<String, CliError> {
        fn three(v: &[String]) -> [(&str, &'static str); 3] {
            let names = ["k.json", "p.json", "q.json"];
            [0, 1, 2].map(|i| (v[i].as_str(), names[i]))
        }
        deviation_output(
            (rig, "rig.ron"),
            three(r),
            three(c),
            &CrossNoise::default(),
            format,
        )
    }

    #[test]
    fn the_json_output_carries_the_deviation() {
        let (rig, r, c) = files();
        let out = run_on(&rig, &r, &c, OutputFormat::Json).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["format"], 1);
        assert!((v["translation_mm"]["x"].as_f64().unwrap() - 10.0).abs() < 1e-9);
        assert!((v["translation_mm"]["z"].as_f64().unwrap() + 5.0).abs() < 1e-9);
        assert!((v["rotation_deg"]["b"].as_f64().unwrap() - 1.0).abs() < 1e-9);
        assert!(v["translation_sigma_mm"]["y"].as_f64().unwrap() < 1e-3);
        assert!(v["redundancy_mm"]["x"].as_f64().unwrap().abs() < 1e-9);
        let csv = run_on(&rig, &r, &c, OutputFormat::Csv).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
    }

    #[test]
    fn bad_inputs_name_the_file_or_the_screen() {
        let (rig, r, c) = files();
        let mut no_cross = c.clone();
        no_cross[2] = "{\"format\":1,\"image\":\"q1.png\",\"center\":null}".into();
        let e = run_on(&rig, &r, &no_cross, OutputFormat::Json).unwrap_err();
        assert_eq!(e.status, 2);
        assert!(e.message.contains("q (Z beam)"), "{}", e.message);
        let mut broken = c.clone();
        broken[1] = "{\"format\":1,\"center\":{\"x\":\"a\",\"y\":1}}".into();
        let e = run_on(&rig, &r, &broken, OutputFormat::Json).unwrap_err();
        assert!(
            e.message.contains("p.json") && e.message.contains("center.x"),
            "{}",
            e.message
        );
        let e = run_on("(format: 1", &r, &c, OutputFormat::Json).unwrap_err();
        assert!(e.message.contains("rig.ron"), "{}", e.message);
        let mut v2 = c.clone();
        v2[0] = v2[0].replacen("\"format\":1", "\"format\":2", 1);
        assert!(run_on(&rig, &r, &v2, OutputFormat::Json)
            .unwrap_err()
            .message
            .contains("format"));
    }
}
