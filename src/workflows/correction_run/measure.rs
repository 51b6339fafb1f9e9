//! One measurement of the loop: a frame pair → targets (point-line) →
//! identification by the predicted target images → triangulation → rigid
//! fit of each target set → the relative error. The benchmark's "one loop
//! step" is this plus the correction (`benches/correction.rs`).
//!
//! Identification tracks the sets: each target's image is predicted from
//! the last measured pose of its set (the first time from the hand-eye
//! estimate and the fixture's design pose), and a detection is that target
//! when it is the nearest to the prediction within [`TRACK_RADIUS_PX`] in
//! both cameras. Targets are ≥ 30 mm apart (≥ 40 px at 2 m) and a loop
//! step moves the spindle by at most the step limit (2 mm ≈ 3 px), so a
//! wrong assignment would need a prediction off by half the spacing.

use nalgebra::{Isometry3, Point2, Point3};

use crate::pipeline::correction::relative_error::{relative_error, RelativeError};
use crate::pipeline::geometry::camera::PosedCamera;
use crate::pipeline::geometry::target_set_pose::target_set_pose;
use crate::pipeline::geometry::triangulation::triangulate_point;
use crate::pipeline::image::GrayImage;
use crate::pipeline::targets::{locate_targets_with, Method, Params, Target, TargetWorkspace};
use crate::sim::rig::stereo::CircularTarget;

/// A detection belongs to a target within this distance of its predicted
/// image (px).
pub const TRACK_RADIUS_PX: f64 = 12.0;

/// Targets a set needs for a pose (of its eight).
pub const MIN_TARGETS: usize = 4;

/// What the stereo system knows: calibrated cameras and the two layouts.
#[derive(Debug, Clone)]
pub struct StereoPoseMeter {
    /// The calibrated cameras (measuring frame).
    pub cameras: Vec<PosedCamera>,
    /// The spindle's layout (spindle frame).
    pub spindle_layout: Vec<Point3<f64>>,
    /// The fixture's layout (fixture frame).
    pub fixture_layout: Vec<Point3<f64>>,
    /// Localisation method.
    pub method: Method,
    params: Params,
    workspace: TargetWorkspace,
}

/// One measured pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairMeasurement {
    /// The spindle's pose.
    pub meas_from_spindle: Isometry3<f64>,
    /// The fixture's pose.
    pub meas_from_fixture: Isometry3<f64>,
    /// Targets used per set (spindle, fixture).
    pub targets_used: [usize; 2],
    /// RMS of the two rigid fits (mm).
    pub fit_rms_mm: [f64; 2],
}

impl StereoPoseMeter {
    /// The meter of `cameras` for the two layouts.
    pub fn new(
        cameras: Vec<PosedCamera>,
        spindle: &[CircularTarget],
        fixture: &[CircularTarget],
    ) -> Self {
        Self {
            cameras,
            spindle_layout: spindle.iter().map(|t| t.centre_mm).collect(),
            fixture_layout: fixture.iter().map(|t| t.centre_mm).collect(),
            method: Method::PointLine,
            params: Params::default(),
            workspace: TargetWorkspace::default(),
        }
    }

    /// Locates, identifies, triangulates and fits both sets in `images`
    /// around the predicted poses; the error says which set failed.
    pub fn measure(
        &mut self,
        images: [&GrayImage; 2],
        predicted_spindle: &Isometry3<f64>,
        predicted_fixture: &Isometry3<f64>,
    ) -> Result<PairMeasurement, String> {
        if self.cameras.len() != 2 {
            return Err(format!(
                "{} cameras calibrated, 2 needed",
                self.cameras.len()
            ));
        }
        let mut detections: Vec<Vec<Target>> = Vec::with_capacity(2);
        for image in images {
            let report = locate_targets_with(image, self.method, &self.params, &mut self.workspace)
                .map_err(|e| format!("target localisation: {e}"))?;
            detections.push(
                report
                    .targets
                    .into_iter()
                    .filter(|t| t.partial.is_none())
                    .collect(),
            );
        }
        let spindle = self.fit_set(
            &detections,
            &self.spindle_layout,
            predicted_spindle,
            "spindle",
        )?;
        let fixture = self.fit_set(
            &detections,
            &self.fixture_layout,
            predicted_fixture,
            "fixture",
        )?;
        Ok(PairMeasurement {
            meas_from_spindle: spindle.0,
            meas_from_fixture: fixture.0,
            targets_used: [spindle.1, fixture.1],
            fit_rms_mm: [spindle.2, fixture.2],
        })
    }

    fn fit_set(
        &self,
        detections: &[Vec<Target>],
        layout: &[Point3<f64>],
        predicted: &Isometry3<f64>,
        name: &str,
    ) -> Result<(Isometry3<f64>, usize, f64), String> {
        let mut seen_layout = Vec::with_capacity(layout.len());
        let mut points = Vec::with_capacity(layout.len());
        for p in layout {
            let world = predicted * p;
            let mut pixels = [Point2::origin(); 2];
            let mut found = true;
            for (k, camera) in self.cameras.iter().enumerate() {
                let Ok(expected) = camera.project(&world) else {
                    found = false;
                    break;
                };
                let nearest = detections[k]
                    .iter()
                    .map(|t| {
                        (
                            Point2::new(t.x, t.y),
                            (Point2::new(t.x, t.y) - expected).norm(),
                        )
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                match nearest {
                    Some((uv, d)) if d <= TRACK_RADIUS_PX => pixels[k] = uv,
                    _ => {
                        found = false;
                        break;
                    }
                }
            }
            if !found {
                continue;
            }
            if let Ok(t) = triangulate_point(&self.cameras, &pixels) {
                seen_layout.push(*p);
                points.push(t.point_mm);
            }
        }
        if points.len() < MIN_TARGETS {
            return Err(format!(
                "{name}: {} of {} targets found in both cameras ({MIN_TARGETS} needed)",
                points.len(),
                layout.len()
            ));
        }
        let fit =
            target_set_pose(&seen_layout, &points, None).map_err(|e| format!("{name}: {e}"))?;
        Ok((fit.rig_from_target, points.len(), fit.fit.rms_mm))
    }
}

/// The relative error of a measurement against the task.
pub fn error_of(
    m: &PairMeasurement,
    fixture_from_spindle_desired: &Isometry3<f64>,
) -> Result<RelativeError, String> {
    relative_error(
        &m.meas_from_spindle,
        &m.meas_from_fixture,
        fixture_from_spindle_desired,
    )
    .map_err(|e| e.to_string())
}
