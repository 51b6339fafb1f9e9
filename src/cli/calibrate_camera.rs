//! `poselab calibrate-camera OBS.json --format json` (FORMATS.md): one
//! camera from planar boards or one non-planar point set
//! (`pipeline::geometry::calibration`).
//!
//! The output is a camera file (its `pose` is `T_rig<-camera` with the rig
//! frame = the object frame of the first view, e.g. the laser tracker's
//! frame for the seed's 5x5x5 grid) plus `rms_px` and per-view extrinsics
//! `views[k].camera_from_object`. It adds what OpenCV does not report:
//! `std` (the standard deviation of every parameter) and `poorly_observed`
//! (the names of flagged parameters); readers of camera files ignore them.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::{read_input, CliError, OutputFormat};
use crate::formats::camera_file::{parse_calibration_input, CameraRecord};
use crate::pipeline::geometry::calibration::{calibrate_camera, CalibrationOptions};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::pipeline::geometry::pose::PoseRecord;

#[derive(Serialize)]
struct ViewOut {
    camera_from_object: PoseRecord,
    rms_px: f64,
}

#[derive(Serialize)]
struct Output {
    #[serde(flatten)]
    camera: CameraRecord,
    rms_px: f64,
    std: BTreeMap<&'static str, f64>,
    poorly_observed: Vec<&'static str>,
    views: Vec<ViewOut>,
}

/// The subcommand's JSON output for the given file text.
pub fn calibrate_camera_output(
    obs_text: &str,
    obs_name: &str,
    format: OutputFormat,
) -> Result<String, CliError> {
    if format != OutputFormat::Json {
        return Err(CliError::bad_input(
            "calibrate-camera writes a camera file: only --format json",
        ));
    }
    let input = parse_calibration_input(obs_text, obs_name).map_err(CliError::bad_input)?;
    let result = calibrate_camera(
        input.width,
        input.height,
        &input.views,
        &CalibrationOptions::default(),
    )
    .map_err(|e| CliError::bad_input(format!("{obs_name}: {e}")))?;
    let rig_from_camera = result.views[0].camera_from_object.inverse();
    let camera = CameraRecord::from_camera(&PosedCamera {
        model: result.camera,
        rig_from_camera,
    });
    let out = Output {
        camera,
        rms_px: result.rms_px,
        std: result.parameters.iter().map(|p| (p.name, p.std)).collect(),
        poorly_observed: result
            .parameters
            .iter()
            .filter(|p| p.poorly_observed)
            .map(|p| p.name)
            .collect(),
        views: result
            .views
            .iter()
            .map(|v| ViewOut {
                camera_from_object: PoseRecord::from_isometry(&v.camera_from_object),
                rms_px: v.rms_px,
            })
            .collect(),
    };
    serde_json::to_string(&out).map_err(CliError::failure)
}

/// Runs the subcommand on a file.
pub fn run(obs: &Path, format: OutputFormat) -> Result<(), CliError> {
    let text = read_input(obs)?;
    println!(
        "{}",
        calibrate_camera_output(&text, &obs.display().to_string(), format)?
    );
    Ok(())
}
