//! Camera, rig and observation JSON files (FORMATS.md "Cameras, rigs and
//! observations"): readers that check `"format": 1`, every number and
//! every quaternion and name the key path of a problem, and the output
//! documents of `poselab triangulate` and `poselab calibrate-camera`.
//!
//! A camera's `pose` is `T_rig<-camera`. Inside a rig file a camera may
//! omit its own `"format"` (the rig's applies); if present it must be 1.
//! Unknown keys are refused in observation files (a misspelt key would
//! otherwise silently drop data) but accepted in camera files, because the
//! output of `calibrate-camera` is a camera file with extra fields
//! (`rms_px`, `std`, `views`) and must be readable as one.

use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

use super::{json, FormatError};
use crate::pipeline::geometry::calibration::CalibrationView;
use crate::pipeline::geometry::camera::{CameraModel, Distortion, Intrinsics, PosedCamera};
use crate::pipeline::geometry::pose::PoseRecord;

/// A camera entry as stored (FORMATS.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraRecord {
    /// Format version (1); optional inside a rig.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<u32>,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// OpenCV distortion.
    pub distortion: Distortion,
    /// `T_rig<-camera`.
    pub pose: PoseRecord,
}

impl CameraRecord {
    /// The record of a posed camera (with `"format": 1`).
    pub fn from_camera(camera: &PosedCamera) -> Self {
        Self {
            format: Some(1),
            width: camera.model.width,
            height: camera.model.height,
            intrinsics: camera.model.intrinsics,
            distortion: camera.model.distortion,
            pose: PoseRecord::from_isometry(&camera.rig_from_camera),
        }
    }

    /// Checks the record and builds the camera; `place` is the key path
    /// prefix for messages ("" for a top-level camera file).
    pub fn to_camera(&self, file: &str, place: &str) -> Result<PosedCamera, FormatError> {
        let at = |key: &str, message: String| {
            let path = if place.is_empty() {
                key.to_string()
            } else {
                format!("{place}.{key}")
            };
            FormatError::at(file, None, Some(&path), message)
        };
        if let Some(v) = self.format {
            json::check_format_version(v, file).map_err(|e| at("format", e.message))?;
        }
        if self.width == 0 || self.height == 0 {
            return Err(at(
                "width",
                format!("image size {}x{} is not valid", self.width, self.height),
            ));
        }
        let model = CameraModel {
            width: self.width,
            height: self.height,
            intrinsics: self.intrinsics,
            distortion: self.distortion,
        };
        model.validate().map_err(|e| {
            let key = match &e {
                crate::pipeline::geometry::camera::CameraError::InvalidParameter {
                    name, ..
                } if name.starts_with('f') || name.starts_with('c') => format!("intrinsics.{name}"),
                crate::pipeline::geometry::camera::CameraError::InvalidParameter {
                    name, ..
                } => format!("distortion.{name}"),
                _ => "intrinsics".to_string(),
            };
            at(&key, e.to_string())
        })?;
        let rig_from_camera = self
            .pose
            .to_isometry()
            .map_err(|e| at("pose", e.to_string()))?;
        Ok(PosedCamera {
            model,
            rig_from_camera,
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigRecord {
    format: u32,
    cameras: Vec<CameraRecord>,
}

/// Reads a camera file (one camera, `"format": 1` required).
pub fn parse_camera(text: &str, file: &str) -> Result<PosedCamera, FormatError> {
    let record: CameraRecord = json::parse(text, file)?;
    if record.format.is_none() {
        return Err(FormatError::at(
            file,
            None,
            Some("format"),
            "missing field `format`",
        ));
    }
    record.to_camera(file, "")
}

/// Reads a rig file: two or more cameras.
pub fn parse_rig(text: &str, file: &str) -> Result<Vec<PosedCamera>, FormatError> {
    let rig: RigRecord = json::parse(text, file)?;
    json::check_format_version(rig.format, file)?;
    if rig.cameras.len() < 2 {
        return Err(FormatError::at(
            file,
            None,
            Some("cameras"),
            format!(
                "a rig needs at least 2 cameras, found {}",
                rig.cameras.len()
            ),
        ));
    }
    rig.cameras
        .iter()
        .enumerate()
        .map(|(k, c)| c.to_camera(file, &format!("cameras[{k}]")))
        .collect()
}

/// Writes a rig file.
pub fn write_rig(cameras: &[PosedCamera]) -> String {
    #[derive(Serialize)]
    struct Out {
        format: u32,
        cameras: Vec<CameraRecord>,
    }
    let out = Out {
        format: 1,
        cameras: cameras.iter().map(CameraRecord::from_camera).collect(),
    };
    serde_json::to_string_pretty(&out).unwrap_or_default()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObservationRecord {
    id: String,
    uv: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObservationsRecord {
    format: u32,
    points: Vec<ObservationRecord>,
}

/// One observed target: its id and one raw pixel per camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// The target's id.
    pub id: String,
    /// Raw (distorted) pixel in each camera, in rig order.
    pub uv: Vec<Point2<f64>>,
}

/// Reads a triangulation observation file; every point must have exactly
/// `cameras` pixels.
pub fn parse_observations(
    text: &str,
    file: &str,
    cameras: usize,
) -> Result<Vec<Observation>, FormatError> {
    let obs: ObservationsRecord = json::parse(text, file)?;
    json::check_format_version(obs.format, file)?;
    obs.points
        .into_iter()
        .enumerate()
        .map(|(i, p)| {
            if p.uv.len() != cameras {
                return Err(FormatError::at(
                    file,
                    None,
                    Some(&format!("points[{i}].uv")),
                    format!("{} pixel(s) for a rig of {cameras} cameras", p.uv.len()),
                ));
            }
            Ok(Observation {
                id: p.id,
                uv: p.uv.iter().map(|&[u, v]| Point2::new(u, v)).collect(),
            })
        })
        .collect()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ViewRecord {
    object: Vec<[f64; 3]>,
    image: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationRecord {
    format: u32,
    width: u32,
    height: u32,
    views: Vec<ViewRecord>,
}

/// A calibration observation file: image size and views.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationInput {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// The views.
    pub views: Vec<CalibrationView>,
}

/// Reads a `calibrate-camera` observation file. Count mismatches are
/// reported here with their key path.
pub fn parse_calibration_input(text: &str, file: &str) -> Result<CalibrationInput, FormatError> {
    let rec: CalibrationRecord = json::parse(text, file)?;
    json::check_format_version(rec.format, file)?;
    if rec.width == 0 || rec.height == 0 {
        return Err(FormatError::at(
            file,
            None,
            Some("width"),
            format!("image size {}x{} is not valid", rec.width, rec.height),
        ));
    }
    if rec.views.is_empty() {
        return Err(FormatError::at(file, None, Some("views"), "no views"));
    }
    let mut views = Vec::with_capacity(rec.views.len());
    for (v, view) in rec.views.into_iter().enumerate() {
        if view.object.len() != view.image.len() {
            return Err(FormatError::at(
                file,
                None,
                Some(&format!("views[{v}].image")),
                format!(
                    "{} image points for {} object points",
                    view.image.len(),
                    view.object.len()
                ),
            ));
        }
        views.push(CalibrationView {
            object_mm: view
                .object
                .iter()
                .map(|&[x, y, z]| Point3::new(x, y, z))
                .collect(),
            image_px: view.image.iter().map(|&[u, v]| Point2::new(u, v)).collect(),
        });
    }
    Ok(CalibrationInput {
        width: rec.width,
        height: rec.height,
        views,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    fn camera() -> PosedCamera {
        PosedCamera {
            model: CameraModel {
                width: 2048,
                height: 1536,
                intrinsics: Intrinsics {
                    fx: 2800.0,
                    fy: 2800.0,
                    cx: 1024.0,
                    cy: 768.0,
                },
                distortion: Distortion {
                    k1: -0.1,
                    ..Distortion::default()
                },
            },
            rig_from_camera: Isometry3::from_parts(
                Translation3::new(1.0, 2.0, 3.0),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2),
            ),
        }
    }

    #[test]
    fn rigs_round_trip() {
        let cams = vec![camera(), camera()];
        let text = write_rig(&cams);
        let back = parse_rig(&text, "rig.json").unwrap();
        assert_eq!(back[1].model, cams[1].model);
        assert!(
            (back[1].rig_from_camera.translation.vector
                - cams[1].rig_from_camera.translation.vector)
                .norm()
                < 1e-12
        );
        let single = serde_json::to_string(&CameraRecord::from_camera(&cams[0])).unwrap();
        assert_eq!(
            parse_camera(&single, "cam.json").unwrap().model,
            cams[0].model
        );
    }

    #[test]
    fn errors_name_the_key_path() {
        let mut rec = CameraRecord::from_camera(&camera());
        rec.pose.qw = 0.9;
        let rig = format!(
            "{{\"format\":1,\"cameras\":[{},{}]}}",
            serde_json::to_string(&CameraRecord::from_camera(&camera())).unwrap(),
            serde_json::to_string(&rec).unwrap()
        );
        let e = parse_rig(&rig, "rig.json").unwrap_err();
        assert_eq!(e.place.as_deref(), Some("cameras[1].pose"));
        assert!(e.message.contains("not 1"), "{}", e.message);
        let e = parse_rig("{\"format\":2,\"cameras\":[]}", "rig.json").unwrap_err();
        assert_eq!(e.place.as_deref(), Some("format"));
        let e = parse_rig("{\"format\":1,\"cameras\":[{\"width\":1}]}", "rig.json").unwrap_err();
        assert!(
            e.place.as_deref().unwrap_or("").starts_with("cameras[0]"),
            "{e}"
        );
        let e = parse_observations(
            "{\"format\":1,\"points\":[{\"id\":\"a\",\"uv\":[[1,2]]}]}",
            "obs.json",
            2,
        )
        .unwrap_err();
        assert_eq!(e.place.as_deref(), Some("points[0].uv"));
        let e = parse_observations(
            "{\"format\":1,\"points\":[{\"id\":\"a\",\"uv\":[[1,\"x\"]]}]}",
            "obs.json",
            2,
        )
        .unwrap_err();
        assert!(
            e.place.as_deref().unwrap_or("").starts_with("points[0].uv"),
            "{e}"
        );
        let e = parse_calibration_input("{\"format\":1,\"width\":10,\"height\":10,\"views\":[{\"object\":[[0,0,0]],\"image\":[]}]}", "c.json").unwrap_err();
        assert_eq!(e.place.as_deref(), Some("views[0].image"));
        let e = parse_camera("{\"width\":1}", "cam.json").unwrap_err();
        assert!(e.message.contains("missing"), "{e}");
    }
}
