//! Seed 001 §3.2–3.4 reproduced on the virtual stereo rig at the image
//! level, as plain deterministic functions (the integration tests in
//! `tests/measurement/seed_experiments.rs` and `poselab seed-experiments` both call
//! these). Every target is rendered in both 2048x1536 cameras as the exact
//! perspective image of a 12 mm circle (blur σ 1 px, noise 1.5 gray levels
//! over 200, rendered by the virtual rig's stereo system
//! [`crate::sim::rig::stereo`]; only the patches around the targets are
//! rendered), located by each target method and triangulated.
//!
//! - [`calibration`] (§3.2): each camera calibrated from the 5x5x5 grid
//!   with the nine-target end effector, then the iterative refinement.
//! - [`distance`] (§3.3): 3D distance accuracy of pairs 100 mm apart.
//! - [`six_d`] (§3.4): 6D accuracy of a rigid target set.
//!
//! This module holds what they share: the errors, the progress callback,
//! and the imaging helpers (render, locate with every method, triangulate).

pub mod calibration;
pub mod distance;
pub mod six_d;

use nalgebra::{Point2, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use crate::pipeline::geometry::camera::{CameraError, PosedCamera};
use crate::pipeline::geometry::iterative_refinement::RefinementError;
use crate::pipeline::geometry::triangulation::triangulate_point;
use crate::pipeline::targets::{locate_all_methods, Method, Params, TargetError};
use crate::sim::rig::stereo::{render_target_patches, CircularTarget, Hidden, StereoImageError};
use crate::sim::rig::VirtualRig;

pub use calibration::{calibrate_rig, calibration_report, CalibratedRig, CalibrationReport};
pub use distance::{distance_accuracy, DistanceOptions, DistanceReport};
pub use six_d::{six_d_accuracy, SixDOptions, SixDReport};

/// Errors of the seed experiments.
#[derive(Debug, Error)]
pub enum SeedExperimentError {
    /// An option is out of its range.
    #[error("bad option {name}: {reason}")]
    BadOption {
        /// The option's name.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The progress callback asked to stop.
    #[error("cancelled")]
    Cancelled,
    /// Rendering failed.
    #[error("camera {camera}: rendering failed: {source}")]
    Render {
        /// The camera's index.
        camera: usize,
        /// The renderer's error.
        source: StereoImageError,
    },
    /// A target the experiment needs is not in a camera's image.
    #[error("camera {camera}: target {target} is not imaged ({reason:?})")]
    Hidden {
        /// The camera's index.
        camera: usize,
        /// The target's index.
        target: usize,
        /// Why.
        reason: Hidden,
    },
    /// The target locator refused its parameters.
    #[error("locating targets: {0}")]
    Targets(#[from] TargetError),
    /// The iterative calibration failed.
    #[error("camera {camera}: calibration failed: {source}")]
    Calibration {
        /// The camera's index.
        camera: usize,
        /// The refinement's error.
        source: RefinementError,
    },
    /// A true camera could not project a point of the volume.
    #[error("projecting the volume grid: {0}")]
    Projection(#[from] CameraError),
    /// A calibration came back without the view that poses its camera.
    #[error("camera {camera}: the calibration has no view to pose the camera in")]
    NoView {
        /// The camera's index.
        camera: usize,
    },
    /// A result came out non-finite (a diverged fit).
    #[error("{0} is not finite")]
    NotFinite(&'static str),
}

/// Progress callback: `(fraction done in [0, 1], what is running)`;
/// returning `false` cancels the experiment (`Err(Cancelled)`).
pub type Progress<'a> = dyn FnMut(f32, &str) -> bool + 'a;

/// Reports progress, turning a `false` from the callback into `Cancelled`.
pub(crate) fn report(
    progress: &mut Progress<'_>,
    fraction: f32,
    text: &str,
) -> Result<(), SeedExperimentError> {
    if progress(fraction.clamp(0.0, 1.0), text) {
        Ok(())
    } else {
        Err(SeedExperimentError::Cancelled)
    }
}

/// A callback that never cancels and ignores the progress.
pub fn no_progress(_fraction: f32, _text: &str) -> bool {
    true
}

/// The measurement volume's centre (rig frame, mm): on the rig's axis at
/// the default working distance.
pub fn volume_centre() -> Point3<f64> {
    VirtualRig::new(0).stereo_system().volume_centre_mm
}

/// Half the edge of the measurement volume (the seed's 400 mm cube, mm).
pub const VOLUME_HALF_EDGE_MM: f64 = 200.0;

/// Whether `p` is inside the 400 mm measurement cube.
pub(crate) fn in_volume(p: &Point3<f64>) -> bool {
    (p - volume_centre())
        .iter()
        .all(|d| d.abs() <= VOLUME_HALF_EDGE_MM)
}

/// A uniformly distributed unit vector (rejection sampling in the ball).
pub(crate) fn random_direction(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm() > 0.1 && v.norm() <= 1.0 {
            return v.normalize();
        }
    }
}

/// Checks a method list: non-empty, no repeats.
pub(crate) fn check_methods(methods: &[Method]) -> Result<(), SeedExperimentError> {
    if methods.is_empty() {
        return Err(SeedExperimentError::BadOption {
            name: "methods",
            reason: "at least one target method is needed".into(),
        });
    }
    for (i, m) in methods.iter().enumerate() {
        if methods[..i].contains(m) {
            return Err(SeedExperimentError::BadOption {
                name: "methods",
                reason: format!("{m} is listed twice"),
            });
        }
    }
    Ok(())
}

/// Each target's pixels in both cameras, per method in [`Method::ALL`]
/// order: `None` where the method found no whole target at its place.
pub type Observations = Vec<Vec<Option<[Point2<f64>; 2]>>>;

/// Renders `targets` in both true cameras (patches around each target,
/// sensor noise seeded by `seed`) and locates them with every method. A
/// located centre counts only if it is whole (not partial) and within half
/// the ellipse's semi-minor axis of the true ellipse centre.
pub fn observe(
    truth: &[PosedCamera],
    targets: &[CircularTarget],
    seed: u64,
) -> Result<Observations, SeedExperimentError> {
    let mut found: Vec<Vec<[Option<Point2<f64>>; 2]>> =
        vec![vec![[None, None]; targets.len()]; Method::ALL.len()];
    for (k, camera) in truth.iter().enumerate().take(2) {
        let drawn =
            render_target_patches(camera, targets, seed.wrapping_mul(2).wrapping_add(k as u64))
                .map_err(|source| SeedExperimentError::Render { camera: k, source })?;
        if let Some(&(target, reason)) = drawn.hidden.first() {
            return Err(SeedExperimentError::Hidden {
                camera: k,
                target,
                reason,
            });
        }
        for patch in &drawn.patches {
            let reports = locate_all_methods(&patch.patch.image, &Params::default())?;
            let (ox, oy) = (
                f64::from(patch.patch.origin_px.0),
                f64::from(patch.patch.origin_px.1),
            );
            let hint = patch.truth.ellipse_centre_px();
            for (m, report) in reports.iter().enumerate() {
                found[m][patch.truth.index][k] = report
                    .targets
                    .iter()
                    .filter(|t| t.partial.is_none())
                    .map(|t| Point2::new(t.x + ox, t.y + oy))
                    .filter(|p| p.x.is_finite() && p.y.is_finite())
                    .filter(|p| (p - hint).norm() < 0.5 * patch.truth.ellipse.semi_minor)
                    .min_by(|a, b| (a - hint).norm().total_cmp(&(b - hint).norm()));
            }
        }
    }
    Ok(found
        .iter()
        .map(|per_target| {
            per_target
                .iter()
                .map(|pair| match pair {
                    [Some(a), Some(b)] => Some([*a, *b]),
                    _ => None,
                })
                .collect()
        })
        .collect())
}

/// The index of `method` in [`Method::ALL`] (the rows of [`Observations`]).
pub(crate) fn method_index(method: Method) -> usize {
    Method::ALL
        .iter()
        .position(|&m| m == method)
        .unwrap_or_default()
}

/// Triangulates each observed target with `rig`; `None` where it was not
/// observed or the triangulation failed.
pub fn triangulate(
    rig: &[PosedCamera],
    pixels: &[Option<[Point2<f64>; 2]>],
) -> Vec<Option<Point3<f64>>> {
    pixels
        .iter()
        .map(|p| p.and_then(|uv| triangulate_point(rig, &uv).ok().map(|t| t.point_mm)))
        .collect()
}

/// The barycentre of points, `None` if any is missing.
pub fn barycentre(points: &[Option<Point3<f64>>]) -> Option<Point3<f64>> {
    let all: Option<Vec<Point3<f64>>> = points.iter().copied().collect();
    let all = all?;
    if all.is_empty() {
        return None;
    }
    Some(Point3::from(
        all.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / all.len() as f64,
    ))
}

/// Options of the whole report (`poselab seed-experiments`).
#[derive(Debug, Clone, PartialEq)]
pub struct SeedExperimentOptions {
    /// §3.3 point pairs (the seed: 100).
    pub pairs: usize,
    /// §3.4 poses (the seed: 100).
    pub poses: usize,
    /// The base seed: the calibration runs with `seed + 31`, §3.3 with
    /// `seed + 11`, §3.4 with `seed + 21` (the streams the integration
    /// tests use with seed 0).
    pub seed: u64,
    /// The target methods of §3.3 and §3.4.
    pub methods: Vec<Method>,
    /// §3.3 targets per end effector (1..=4).
    pub distance_target_counts: Vec<usize>,
    /// §3.4 target set sizes (even, 4..=30).
    pub six_d_target_counts: Vec<usize>,
}

impl Default for SeedExperimentOptions {
    fn default() -> Self {
        let (d, s) = (DistanceOptions::default(), SixDOptions::default());
        Self {
            pairs: d.pairs,
            poses: s.poses,
            seed: 0,
            methods: Method::ALL.to_vec(),
            distance_target_counts: d.target_counts,
            six_d_target_counts: s.target_counts,
        }
    }
}

/// The calibration seed offset from the base seed.
const CALIBRATION_SEED: u64 = 31;

/// §3.2, §3.3 and §3.4 together.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SeedExperimentReport {
    /// §3.2.
    pub calibration: CalibrationReport,
    /// §3.3.
    pub distance: DistanceReport,
    /// §3.4.
    pub six_d: SixDReport,
}

/// Calibrates the rig (§3.2), then runs §3.3 and §3.4 with it. Progress
/// runs over [0, 1]; the options are checked before any work.
pub fn run_seed_experiments(
    options: &SeedExperimentOptions,
    progress: &mut Progress<'_>,
) -> Result<SeedExperimentReport, SeedExperimentError> {
    let distance_options = DistanceOptions {
        pairs: options.pairs,
        seed: options.seed.wrapping_add(DistanceOptions::default().seed),
        methods: options.methods.clone(),
        target_counts: options.distance_target_counts.clone(),
        single_pass_point_line: options.methods.contains(&Method::PointLine),
    };
    let six_d_options = SixDOptions {
        poses: options.poses,
        seed: options.seed.wrapping_add(SixDOptions::default().seed),
        methods: options.methods.clone(),
        target_counts: options.six_d_target_counts.clone(),
    };
    distance::check(&distance_options)?;
    six_d::check(&six_d_options)?;
    // Rough shares of the run time (release, default counts).
    let (calibration_end, distance_end) = (0.05, 0.45);
    let rig = calibrate_rig(options.seed.wrapping_add(CALIBRATION_SEED), &mut |f, t| {
        progress(f * calibration_end, t)
    })?;
    let calibration = calibration::calibration_report(&rig)?;
    let distance = distance_accuracy(&rig, &distance_options, &mut |f, t| {
        progress(calibration_end + f * (distance_end - calibration_end), t)
    })?;
    let six_d = six_d_accuracy(&rig, &six_d_options, &mut |f, t| {
        progress(distance_end + f * (1.0 - distance_end), t)
    })?;
    Ok(SeedExperimentReport {
        calibration,
        distance,
        six_d,
    })
}

/// The JSON name of a method (FORMATS.md), for `serialize_with`.
pub(crate) fn serialize_method<S: serde::Serializer>(
    method: &Method,
    s: S,
) -> Result<S::Ok, S::Error> {
    s.serialize_str(method.name())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn true_cameras() -> Vec<PosedCamera> {
        VirtualRig::new(0).stereo_system().truth
    }

    #[test]
    fn a_target_at_the_centre_is_found_by_every_method_near_the_truth() {
        let cameras = true_cameras();
        let c = volume_centre();
        let target = CircularTarget {
            centre_mm: c,
            normal: -Vector3::z_axis(),
            radius_mm: 6.0,
        };
        let seen = observe(&cameras, &[target], 5).unwrap();
        assert_eq!(seen.len(), Method::ALL.len());
        // Binary centroid has the largest error, ~0.1 px; 0.5 px bounds
        // every method at this noise (1.5 levels over 200).
        for (m, per_target) in seen.iter().enumerate() {
            let uv = per_target[0].unwrap_or_else(|| panic!("{} missed", Method::ALL[m]));
            for (k, camera) in cameras.iter().enumerate() {
                let truth = camera.project(&c).unwrap();
                assert!((uv[k] - truth).norm() < 0.5, "{}: {:?}", Method::ALL[m], uv);
            }
        }
    }

    #[test]
    fn a_target_outside_the_image_is_an_error_not_a_panic() {
        let cameras = true_cameras();
        let target = CircularTarget {
            centre_mm: Point3::new(5000.0, 0.0, 2000.0),
            normal: -Vector3::z_axis(),
            radius_mm: 6.0,
        };
        assert!(matches!(
            observe(&cameras, &[target], 1),
            Err(SeedExperimentError::Hidden { target: 0, .. })
        ));
    }

    #[test]
    fn barycentre_needs_every_point() {
        let p = Some(Point3::new(1.0, 2.0, 3.0));
        let q = Some(Point3::new(3.0, 2.0, 1.0));
        assert_eq!(barycentre(&[p, q]), Some(Point3::new(2.0, 2.0, 2.0)));
        assert_eq!(barycentre(&[p, None]), None);
        assert_eq!(barycentre(&[]), None);
    }

    #[test]
    fn method_lists_are_checked() {
        assert!(check_methods(&Method::ALL).is_ok());
        assert!(matches!(
            check_methods(&[]),
            Err(SeedExperimentError::BadOption { name: "methods", reason }) if reason.contains("at least one")
        ));
        assert!(matches!(
            check_methods(&[Method::Line, Method::Line]),
            Err(SeedExperimentError::BadOption { name: "methods", reason }) if reason.contains("twice")
        ));
    }
}
