//! Stereo matching: which detection in camera 1 is the same target as a
//! detection in camera 0, and which target of a known layout a
//! triangulated point is.
//!
//! # Correspondence by reprojection
//!
//! Two calibrated cameras see n₀ and n₁ circular targets. A pair (i, j) of
//! detections is the image of one 3D point exactly when their viewing rays
//! meet; with noise, when the point X̂ᵢⱼ that
//! [`triangulate_point`](super::triangulation::triangulate_point) finds
//! reprojects close to both pixels:
//!
//! ```text
//! rmsᵢⱼ = sqrt( (‖π₀(X̂ᵢⱼ) − u₀ᵢ‖² + ‖π₁(X̂ᵢⱼ) − u₁ⱼ‖²) / 2 )  ≤  τ_px
//! ```
//!
//! This is the epipolar constraint measured in pixels (Hartley & Zisserman,
//! "Multiple View Geometry", 2nd ed., §9.1 and §12.3: the reprojection
//! error of the optimal triangulation is the pair's distance from the
//! epipolar geometry). Every pair is triangulated (n₀·n₁ small solves; a
//! fixture has tens of targets), the consistent ones are sorted by rms and
//! accepted greedily, each detection at most once — the best-fitting pair
//! first, so a detection near two epipolar lines goes to the better one.
//!
//! τ_px is set from the localisation noise σ: a true pair's rms is about
//! σ (one redundant coordinate in two views), so τ ≈ 20σ passes every true
//! pair while a target whose image lies farther than τ from the other
//! camera's epipolar line cannot pair. What two cameras cannot resolve:
//! targets on one epipolar plane (the plane through both camera centres)
//! pair with each other's images too (their rays meet, at a "ghost"
//! point). The identification below catches those: the ghost is far from
//! every layout target.
//!
//! # Identification with the layout
//!
//! Where the target set's design layout is known in the measuring frame
//! (a fixture at its nominal place), a triangulated point is the layout
//! target nearest to it, if that is within `id_tolerance_mm` (a few mm for
//! targets ≥ 100 mm apart). Two points may name the same target; the
//! caller sees both distances.
//!
//! # Uncertainty of a matched point
//!
//! [`TriangulatedPoint::covariance_per_px2`] is (JᵀJ)⁻¹ for σ = 1 px. With
//! the detections' own centre uncertainties σ₀, σ₁ (px) the point's 3D
//! standard uncertainty is taken as `sqrt(tr((JᵀJ)⁻¹) · (σ₀² + σ₁²)/2)`
//! (mm): the isotropic model with the mean variance.
//!
//! # Refusals
//!
//! Anything but two cameras, and a tolerance that is not a positive finite
//! number, are errors. A detection without a usable centre (`None`: a
//! partial target) or a pair that cannot be triangulated (behind a camera,
//! parallel rays, a non-finite pixel) simply does not match.

use nalgebra::{Point2, Point3};
use thiserror::Error;

use super::camera::PosedCamera;
use super::triangulation::{triangulate_point, TriangulatedPoint};

/// Errors of stereo matching.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StereoMatchingError {
    /// Matching pairs detections of exactly two cameras.
    #[error("stereo matching needs exactly 2 cameras, got {0}")]
    CameraCount(usize),
    /// A tolerance is zero, negative or not finite.
    #[error("{name} = {value} is not a positive number")]
    BadTolerance {
        /// The tolerance's name.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

/// One pair of detections taken as the same target.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoMatch {
    /// Index of the detection in camera 0 and in camera 1.
    pub detections: [usize; 2],
    /// The pair's triangulation (rig frame, mm; reprojection errors in px).
    pub triangulated: TriangulatedPoint,
}

/// A triangulated point identified with a layout target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Identification {
    /// Index of the layout target (0-based).
    pub layout_index: usize,
    /// Distance of the point from it (mm).
    pub distance_mm: f64,
}

fn check_tolerance(name: &'static str, value: f64) -> Result<(), StereoMatchingError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(StereoMatchingError::BadTolerance { name, value })
    }
}

/// Matches the detections of two cameras (raw pixels; `None` for a
/// detection that must not be used): every pair whose triangulation
/// reprojects within `max_reproj_rms_px`, accepted greedily by ascending
/// rms, each detection once. The matches come in acceptance order.
pub fn match_detections(
    cameras: &[PosedCamera],
    detections_px: [&[Option<Point2<f64>>]; 2],
    max_reproj_rms_px: f64,
) -> Result<Vec<StereoMatch>, StereoMatchingError> {
    if cameras.len() != 2 {
        return Err(StereoMatchingError::CameraCount(cameras.len()));
    }
    check_tolerance("max_reproj_rms_px", max_reproj_rms_px)?;
    let [first, second] = detections_px;
    let mut candidates = Vec::new();
    for (i, a) in first.iter().enumerate() {
        let Some(a) = a else { continue };
        for (j, b) in second.iter().enumerate() {
            let Some(b) = b else { continue };
            if let Ok(t) = triangulate_point(cameras, &[*a, *b]) {
                if t.reproj_rms_px <= max_reproj_rms_px {
                    candidates.push((i, j, t));
                }
            }
        }
    }
    candidates.sort_by(|x, y| x.2.reproj_rms_px.total_cmp(&y.2.reproj_rms_px));
    let (mut used0, mut used1) = (vec![false; first.len()], vec![false; second.len()]);
    let mut matches = Vec::new();
    for (i, j, triangulated) in candidates {
        if used0[i] || used1[j] {
            continue;
        }
        used0[i] = true;
        used1[j] = true;
        matches.push(StereoMatch {
            detections: [i, j],
            triangulated,
        });
    }
    Ok(matches)
}

/// The layout target nearest to `point_mm` if within `id_tolerance_mm`
/// (the first of equally near ones); `None` for a point that is not finite
/// or near no target.
pub fn identify(
    point_mm: &Point3<f64>,
    layout_mm: &[Point3<f64>],
    id_tolerance_mm: f64,
) -> Result<Option<Identification>, StereoMatchingError> {
    check_tolerance("id_tolerance_mm", id_tolerance_mm)?;
    if !point_mm.coords.iter().all(|c| c.is_finite()) {
        return Ok(None);
    }
    Ok(layout_mm
        .iter()
        .enumerate()
        .map(|(n, l)| (n, (l - point_mm).norm()))
        .filter(|(_, d)| d.is_finite())
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .filter(|(_, d)| *d <= id_tolerance_mm)
        .map(|(layout_index, distance_mm)| Identification {
            layout_index,
            distance_mm,
        }))
}

/// The 3D standard uncertainty (mm) of a triangulated point from its
/// detections' centre uncertainties (px): `sqrt(tr(cov/px²) · mean σ²)`.
/// `None` without uncertainties or with one that is negative or not finite.
pub fn point_sigma_mm(triangulated: &TriangulatedPoint, sigmas_px: &[f64]) -> Option<f64> {
    if sigmas_px.is_empty() || sigmas_px.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
        return None;
    }
    let var_px2 = sigmas_px.iter().map(|s| s * s).sum::<f64>() / sigmas_px.len() as f64;
    let sigma_mm = (triangulated.covariance_per_px2.trace() * var_px2).sqrt();
    sigma_mm.is_finite().then_some(sigma_mm)
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::sim::stereo_rig::{true_cameras, StereoRigConfig};

    fn cameras() -> Vec<PosedCamera> {
        true_cameras(&StereoRigConfig::default())
    }

    /// Targets 100 mm apart around the volume centre, none two on one
    /// epipolar plane (their heights y differ).
    fn layout() -> Vec<Point3<f64>> {
        vec![
            Point3::new(-100.0, -80.0, 2000.0),
            Point3::new(0.0, 10.0, 1950.0),
            Point3::new(110.0, 90.0, 2060.0),
            Point3::new(30.0, -150.0, 2100.0),
        ]
    }

    fn project(
        cameras: &[PosedCamera],
        points: &[Point3<f64>],
        k: usize,
    ) -> Vec<Option<Point2<f64>>> {
        points
            .iter()
            .map(|p| Some(cameras[k].project(p).unwrap()))
            .collect()
    }

    #[test]
    fn shuffled_detections_are_matched_to_their_own_targets() {
        let cams = cameras();
        let points = layout();
        let first = project(&cams, &points, 0);
        // Camera 1 lists the targets in reverse order.
        let mut second = project(&cams, &points, 1);
        second.reverse();
        let matches = match_detections(&cams, [&first, &second], 0.5).unwrap();
        assert_eq!(matches.len(), points.len(), "every target pairs once");
        let n = points.len();
        for m in &matches {
            let [i, j] = m.detections;
            assert_eq!(j, n - 1 - i, "detection {i} paired with {j}");
            let e = (m.triangulated.point_mm - points[i]).norm();
            assert!(e < 1e-6, "exact pixels triangulate to the truth: {e} mm");
            assert!(m.triangulated.reproj_rms_px < 1e-6);
        }
    }

    #[test]
    fn a_false_pair_is_rejected_by_its_reprojection() {
        let cams = cameras();
        let points = layout();
        // The cross pair (target 0 in camera 0, target 1 in camera 1) fits
        // badly: its rays miss each other by tens of pixels.
        let a = cams[0].project(&points[0]).unwrap();
        let b = cams[1].project(&points[1]).unwrap();
        let t = triangulate_point(&cams, &[a, b]).unwrap();
        assert!(t.reproj_rms_px > 10.0, "{} px", t.reproj_rms_px);
        let matches = match_detections(&cams, [&[Some(a)], &[Some(b)]], 0.5).unwrap();
        assert!(matches.is_empty(), "{matches:?}");
        // A spurious blob in camera 1 only stays unmatched.
        let first = project(&cams, &points, 0);
        let mut second = project(&cams, &points, 1);
        second.push(Some(Point2::new(1500.0, 300.0)));
        let matches = match_detections(&cams, [&first, &second], 0.5).unwrap();
        assert_eq!(matches.len(), points.len());
        assert!(matches.iter().all(|m| m.detections[0] == m.detections[1]));
    }

    #[test]
    fn a_ghost_on_the_epipolar_plane_is_not_identified() {
        let cams = cameras();
        // Two targets on one epipolar plane (y = 0 contains both camera
        // centres): the cross pairs meet too, at ghost points.
        let points = vec![
            Point3::new(-60.0, 0.0, 2000.0),
            Point3::new(60.0, 0.0, 2000.0),
        ];
        let first = project(&cams, &points, 0);
        let second = project(&cams, &points, 1);
        let cross = triangulate_point(&cams, &[first[0].unwrap(), second[1].unwrap()]).unwrap();
        assert!(cross.reproj_rms_px < 1e-6, "the ghost fits: {cross:?}");
        let ghost_distance = points
            .iter()
            .map(|p| (p - cross.point_mm).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(ghost_distance > 50.0, "{ghost_distance} mm");
        let matches = match_detections(&cams, [&first, &second], 0.5).unwrap();
        assert_eq!(matches.len(), 2);
        for m in &matches {
            let id = identify(&m.triangulated.point_mm, &points, 5.0).unwrap();
            match id {
                Some(id) => assert_eq!(
                    m.detections, [id.layout_index; 2],
                    "an identified point is a true pair"
                ),
                None => assert_ne!(m.detections[0], m.detections[1], "only ghosts go unnamed"),
            }
        }
    }

    #[test]
    fn noisy_points_are_identified_within_the_tolerance() {
        let points = layout();
        let offset: Vector3<f64> = Vector3::new(0.5, -0.3, 1.0);
        let near = points[2] + offset;
        let id = identify(&near, &points, 5.0).unwrap().unwrap();
        assert_eq!(id.layout_index, 2);
        assert!((id.distance_mm - offset.norm()).abs() < 1e-12);
        let far = points[2] + Vector3::new(0.0, 0.0, 6.0);
        assert_eq!(identify(&far, &points, 5.0).unwrap(), None);
        assert_eq!(identify(&near, &[], 5.0).unwrap(), None);
        let nan = Point3::new(f64::NAN, 0.0, 2000.0);
        assert_eq!(identify(&nan, &points, 5.0).unwrap(), None);
    }

    #[test]
    fn the_sigma_scales_with_the_localisation_noise() {
        let cams = cameras();
        let p = layout()[1];
        let uv = [cams[0].project(&p).unwrap(), cams[1].project(&p).unwrap()];
        let t = triangulate_point(&cams, &uv).unwrap();
        let one = point_sigma_mm(&t, &[0.02, 0.02]).unwrap();
        let two = point_sigma_mm(&t, &[0.04, 0.04]).unwrap();
        assert!((two / one - 2.0).abs() < 1e-12);
        // ~f/Z = 1.4 px/mm, depth worse by Z/B = 2.5: tens of µm at 0.02 px.
        assert!(one > 0.005 && one < 0.1, "{one} mm");
        assert_eq!(point_sigma_mm(&t, &[]), None);
        assert_eq!(point_sigma_mm(&t, &[0.02, f64::NAN]), None);
        assert_eq!(point_sigma_mm(&t, &[0.02, -1.0]), None);
    }

    #[test]
    fn bad_inputs_are_errors_or_no_match_never_a_panic() {
        let cams = cameras();
        let points = layout();
        let first = project(&cams, &points, 0);
        let second = project(&cams, &points, 1);
        assert_eq!(
            match_detections(&cams[..1], [&first, &second], 0.5),
            Err(StereoMatchingError::CameraCount(1))
        );
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                match_detections(&cams, [&first, &second], bad),
                Err(StereoMatchingError::BadTolerance { .. })
            ));
            assert!(matches!(
                identify(&points[0], &points, bad),
                Err(StereoMatchingError::BadTolerance { .. })
            ));
        }
        // Unusable detections and non-finite pixels match nothing.
        let none = vec![None; 4];
        assert!(match_detections(&cams, [&none, &second], 0.5)
            .unwrap()
            .is_empty());
        let nan = vec![Some(Point2::new(f64::NAN, 3.0))];
        assert!(match_detections(&cams, [&nan, &second], 0.5)
            .unwrap()
            .is_empty());
        let empty: Vec<Option<Point2<f64>>> = Vec::new();
        assert!(match_detections(&cams, [&empty, &empty], 0.5)
            .unwrap()
            .is_empty());
    }
}
