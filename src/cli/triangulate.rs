//! `poselab triangulate RIG.json OBS.json --format json` (FORMATS.md):
//! triangulates every observed target with the rig's calibrated cameras
//! (DLT, then reprojection-error minimisation, `pipeline::geometry::triangulation`).

use std::path::Path;

use serde::Serialize;

use super::{read_input, CliError, OutputFormat};
use crate::formats::camera_file::{parse_observations, parse_rig};
use crate::pipeline::geometry::triangulation::triangulate_point;

#[derive(Serialize)]
struct PointOut {
    id: String,
    x: f64,
    y: f64,
    z: f64,
    reproj_rms_px: f64,
}

#[derive(Serialize)]
struct Output {
    format: u32,
    points: Vec<PointOut>,
}

/// The subcommand's output for the given file texts (names are used in
/// messages). Any unusable observation (a point behind a camera, parallel
/// rays, a pixel beyond the lens's invertible region) is bad input naming
/// its key path.
pub fn triangulate_output(
    rig_text: &str,
    rig_name: &str,
    obs_text: &str,
    obs_name: &str,
    format: OutputFormat,
) -> Result<String, CliError> {
    let cameras = parse_rig(rig_text, rig_name).map_err(CliError::bad_input)?;
    let observations =
        parse_observations(obs_text, obs_name, cameras.len()).map_err(CliError::bad_input)?;
    let mut points = Vec::with_capacity(observations.len());
    for (i, obs) in observations.iter().enumerate() {
        let t = triangulate_point(&cameras, &obs.uv).map_err(|e| {
            CliError::bad_input(format!("{obs_name}: points[{i}] (id {}): {e}", obs.id))
        })?;
        points.push(PointOut {
            id: obs.id.clone(),
            x: t.point_mm.x,
            y: t.point_mm.y,
            z: t.point_mm.z,
            reproj_rms_px: t.reproj_rms_px,
        });
    }
    match format {
        OutputFormat::Json => {
            serde_json::to_string(&Output { format: 1, points }).map_err(CliError::failure)
        }
        OutputFormat::Csv => {
            let mut s = String::from("id,x,y,z,reproj_rms_px\n");
            for p in &points {
                s.push_str(&format!(
                    "{},{},{},{},{}\n",
                    p.id, p.x, p.y, p.z, p.reproj_rms_px
                ));
            }
            Ok(s)
        }
    }
}

/// Runs the subcommand on files.
pub fn run(rig: &Path, obs: &Path, format: OutputFormat) -> Result<(), CliError> {
    let rig_text = read_input(rig)?;
    let obs_text = read_input(obs)?;
    let out = triangulate_output(
        &rig_text,
        &rig.display().to_string(),
        &obs_text,
        &obs.display().to_string(),
        format,
    )?;
    println!("{}", out.trim_end());
    Ok(())
}
