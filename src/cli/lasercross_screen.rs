//! `poselab lasercross-screen RIG.ron --screen k|p|q IMAGE --pitch-mm P
//! [--write] --format json`: one screen's `image_from_screen` (homography
//! with lens distortion) from a camera image of a dot grid
//! ([`crate::pipeline::lasercross::dot_grid`]), through the same step as
//! the workbench's "Calibrate screens"
//! ([`crate::workflows::screen_calibration::calibrate_screen_image`]).
//!
//! The grid: bright dots of `--dot-diameter-mm` (default 0.4 pitches) at
//! `--pitch-mm`, with three markers of `--marker-diameter-mm` (default 0.6
//! pitches) at the grid indices (0,0), (1,0), (0,2); the (0,0) marker is
//! the screen origin, +u points to (1,0), +v to (0,2). `--method` is the
//! target localisation method (FORMATS.md names, default `point-line`);
//! `--fit-k3` fits k3 as well.
//!
//! With `--write` the calibrated map replaces the screen's
//! `image_from_screen` in RIG.ron, saved atomically (temporary file,
//! flushed, the previous file kept as `RIG.ron.bak`, renamed over). The
//! image must have the size of the screen's camera in the rig.
//!
//! Output (`--format json`):
//! ```json
//! {"format":1,"rig":"rig.ron","screen":"k","image":"k_grid.png","pitch_mm":5.0,
//!  "dots":{"detected":..,"partial":..,"used":..,"off_lattice":..,"outliers":..},
//!  "rms_px":..,"rms_um":..,"max_residual_um":..,
//!  "image_from_screen":{"width_px":..,"height_px":..,"homography":[[..],[..],[..]],
//!    "distortion_center_px":[..],"distortion_scale_px":..,
//!    "distortion":{"k1":..,"k2":..,"p1":..,"p2":..,"k3":..}},
//!  "parameter_sigma":{"h00":..,"h01":..,"h02":..,"h10":..,"h11":..,"h12":..,
//!    "h20":..,"h21":..,"k1":..,"k2":..,"p1":..,"p2":..[,"k3":..]},
//!  "residuals":[{"i":..,"j":..,"u_mm":..,"v_mm":..,"x_px":..,"y_px":..,
//!    "dx_px":..,"dy_px":..,"du_um":..,"dv_um":..,"outlier":false},..],
//!  "warnings":[..],"written":"rig.ron"|null,"elapsed_ms":..}
//! ```
//! `rms_px` is the RMS residual distance per dot, `rms_um` the same on the
//! screen; `residuals` are model minus (circle-centre corrected) measured
//! centre, in (j, i) order; `x_px`, `y_px` is the measured ellipse centre.
//! `parameter_sigma` is 1 sigma from the residual scatter (`null` when the
//! fit does not determine it). `--format csv` prints the residual table
//! with the header `i,j,u_mm,v_mm,x_px,y_px,dx_px,dy_px,du_um,dv_um,outlier`.
//!
//! Exit status 2 for an unreadable rig or image, an image without a usable
//! grid (no dots, too few, no markers, a garbled lattice) or an image whose
//! size differs from the rig's camera with `--write`; 1 if the rig cannot
//! be written.

use std::path::PathBuf;
use std::time::Instant;

use super::{CliError, OutputFormat};
use crate::formats::lasercross_rig::{parse_rig, write_rig};
use crate::pipeline::image::GrayImage;
use crate::pipeline::lasercross::dot_grid::{DotGridCalibration, DotGridOptions, DotGridSpec};
use crate::pipeline::lasercross::ScreenId;
use crate::pipeline::targets::Method;
use crate::project::save_text_atomically;
use crate::workflows::screen_calibration::{calibrate_screen_image, ScreenCalibrationError};

/// The screen argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ScreenArg {
    /// Screen k (X beam).
    K,
    /// Screen p (Y beam).
    P,
    /// Screen q (Z beam).
    Q,
}

impl From<ScreenArg> for ScreenId {
    fn from(s: ScreenArg) -> Self {
        match s {
            ScreenArg::K => ScreenId::K,
            ScreenArg::P => ScreenId::P,
            ScreenArg::Q => ScreenId::Q,
        }
    }
}

/// Arguments of `poselab lasercross-screen`.
#[derive(Debug, clap::Args)]
pub struct LaserCrossScreenArgs {
    /// The rig description (RON).
    pub rig: PathBuf,
    /// The screen the image shows.
    #[arg(long, value_enum)]
    pub screen: ScreenArg,
    /// The camera image of the dot grid (PNG, TIFF or PGM, 8 or 16 bit;
    /// BMP; JPEG).
    pub image: PathBuf,
    /// Grid pitch (mm).
    #[arg(long)]
    pub pitch_mm: f64,
    /// Dot diameter (mm); default 0.4 pitches.
    #[arg(long)]
    pub dot_diameter_mm: Option<f64>,
    /// Marker diameter (mm); default 0.6 pitches.
    #[arg(long)]
    pub marker_diameter_mm: Option<f64>,
    /// Target localisation method (FORMATS.md names).
    #[arg(long, default_value = "point-line")]
    pub method: String,
    /// Fit k3 as well as k1, k2, p1, p2.
    #[arg(long)]
    pub fit_k3: bool,
    /// Store the calibration in RIG.ron (atomic save, RIG.ron.bak kept).
    #[arg(long)]
    pub write: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    pub format: OutputFormat,
}

fn screen_letter(id: ScreenId) -> &'static str {
    match id {
        ScreenId::K => "k",
        ScreenId::P => "p",
        ScreenId::Q => "q",
    }
}

const PARAMETER_NAMES: [&str; 13] = [
    "h00", "h01", "h02", "h10", "h11", "h12", "h20", "h21", "k1", "k2", "p1", "p2", "k3",
];

/// The JSON document (see the module doc).
pub fn json_of(
    cal: &DotGridCalibration,
    names: (&str, &str),
    screen: ScreenId,
    pitch_mm: f64,
    written: Option<&str>,
    elapsed_ms: f64,
) -> String {
    let c = &cal.calibration;
    let m = &c.image_from_screen;
    let sigma: serde_json::Map<String, serde_json::Value> = if c.parameter_sigma.is_empty() {
        serde_json::Map::new()
    } else {
        PARAMETER_NAMES
            .iter()
            .zip(&c.parameter_sigma)
            .map(|(n, s)| (n.to_string(), serde_json::json!(s)))
            .collect()
    };
    let residuals: Vec<serde_json::Value> = cal
        .dots
        .iter()
        .map(|d| {
            serde_json::json!({
                "i": d.index[0], "j": d.index[1],
                "u_mm": d.screen_mm[0], "v_mm": d.screen_mm[1],
                "x_px": d.measured_px[0], "y_px": d.measured_px[1],
                "dx_px": d.residual_px[0], "dy_px": d.residual_px[1],
                "du_um": d.residual_um[0], "dv_um": d.residual_um[1],
                "outlier": d.outlier,
            })
        })
        .collect();
    let d = m.distortion;
    serde_json::json!({
        "format": 1,
        "rig": names.0,
        "screen": screen_letter(screen),
        "image": names.1,
        "pitch_mm": pitch_mm,
        "dots": {
            "detected": cal.detected,
            "partial": cal.partial,
            "used": c.dots,
            "off_lattice": cal.off_lattice,
            "outliers": cal.dots.iter().filter(|d| d.outlier).count(),
        },
        "rms_px": c.rms_px,
        "rms_um": c.rms_um,
        "max_residual_um": c.max_residual_um,
        "image_from_screen": {
            "width_px": m.width_px,
            "height_px": m.height_px,
            "homography": m.homography,
            "distortion_center_px": m.distortion_center_px,
            "distortion_scale_px": m.distortion_scale_px,
            "distortion": {"k1": d.k1, "k2": d.k2, "p1": d.p1, "p2": d.p2, "k3": d.k3},
        },
        "parameter_sigma": if sigma.is_empty() { serde_json::Value::Null } else { sigma.into() },
        "residuals": residuals,
        "warnings": cal.warnings,
        "written": written,
        "elapsed_ms": elapsed_ms,
    })
    .to_string()
}

/// The residual table (see the module doc).
pub fn csv_of(cal: &DotGridCalibration) -> String {
    let mut out = String::from("i,j,u_mm,v_mm,x_px,y_px,dx_px,dy_px,du_um,dv_um,outlier");
    for d in &cal.dots {
        out.push_str(&format!(
            "\n{},{},{},{},{},{},{},{},{},{},{}",
            d.index[0],
            d.index[1],
            d.screen_mm[0],
            d.screen_mm[1],
            d.measured_px[0],
            d.measured_px[1],
            d.residual_px[0],
            d.residual_px[1],
            d.residual_um[0],
            d.residual_um[1],
            d.outlier
        ));
    }
    out
}

/// Runs the subcommand.
pub fn run(args: &LaserCrossScreenArgs) -> Result<(), CliError> {
    let rig_name = args.rig.display().to_string();
    let image_name = args.image.display().to_string();
    let rig_text = super::read_input(&args.rig)?;
    let mut rig = parse_rig(&rig_text, &rig_name).map_err(CliError::bad_input)?;
    rig.geometry()
        .map_err(|e| CliError::bad_input(format!("{rig_name}: {e}")))?;
    let screen = ScreenId::from(args.screen);
    let method: Method = args.method.parse().map_err(CliError::bad_input)?;
    let spec = DotGridSpec {
        pitch_mm: args.pitch_mm,
        dot_diameter_mm: args.dot_diameter_mm.unwrap_or(0.4 * args.pitch_mm),
        marker_diameter_mm: args.marker_diameter_mm.unwrap_or(0.6 * args.pitch_mm),
    };
    spec.validate().map_err(CliError::bad_input)?;
    let image = GrayImage::load(&args.image)
        .map_err(|e| CliError::bad_input(format!("{image_name}: {e}")))?;
    let start = Instant::now();
    let mut options = DotGridOptions {
        method,
        ..DotGridOptions::default()
    };
    options.calibration.fit_k3 = args.fit_k3;
    let mut cal = calibrate_screen_image(screen, &image, &spec, &options)
        .map_err(|e| match e {
            ScreenCalibrationError::Calibration { source, .. } => {
                CliError::bad_input(format!("screen {screen}: {image_name}: {source}"))
            }
            other => CliError::bad_input(format!("{image_name}: {other}")),
        })?
        .result;
    let elapsed_ms = start.elapsed().as_secs_f64() * 1e3;
    let camera = &rig.screens[screen.index()].image_from_screen;
    let size_differs = (camera.width_px, camera.height_px) != (image.width(), image.height());
    if size_differs {
        let note = format!(
            "the image is {}x{} px, screen {screen}'s camera in the rig {}x{} px",
            image.width(),
            image.height(),
            camera.width_px,
            camera.height_px
        );
        if args.write {
            return Err(CliError::bad_input(format!("{note}: not written")));
        }
        cal.warnings.push(note);
    }
    let mut written = None;
    if args.write {
        rig.screens[screen.index()].image_from_screen = cal.calibration.image_from_screen.clone();
        rig.geometry().map_err(|e| {
            CliError::bad_input(format!("{rig_name}: the calibrated rig is unusable: {e}"))
        })?;
        let text = write_rig(&rig).map_err(|e| CliError::failure(format!("{rig_name}: {e}")))?;
        save_text_atomically(&args.rig, &text).map_err(CliError::failure)?;
        written = Some(rig_name.as_str());
    }
    let out = match args.format {
        OutputFormat::Json => json_of(
            &cal,
            (&rig_name, &image_name),
            screen,
            args.pitch_mm,
            written,
            elapsed_ms,
        ),
        OutputFormat::Csv => csv_of(&cal),
    };
    println!("{out}");
    Ok(())
}
