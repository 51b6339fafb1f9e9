//! The 6D pose of a rigid set of targets from their triangulated positions
//! (seed 001 §4: "having the position of at least three noncolinear
//! targets, a coordinate frame F_s can be assigned to the drilling
//! spindle"; the pose itself is the SVD fit of `rigid.rs`, the seed's
//! ref. \[57\]).
//!
//! Two ways to define the target frame:
//! - a known layout (targets measured once, e.g. by a CMM, in the body
//!   frame): `rig_from_target` maps the layout onto the measurement;
//! - the seed's first-pose reference (§3.4, §4): the frame sits at the
//!   barycentre of the targets as first measured, parallel to the rig
//!   frame. [`first_pose_layout`] turns that first measurement into a
//!   layout, after which both cases are the same fit.
//!
//! Targets missing from a measurement are passed with weight 0
//! ([`target_set_pose`] takes optional weights); at least three
//! non-collinear targets must remain.

use nalgebra::{Isometry3, Point3, Vector3};

use super::rigid::{rigid_transform, RigidError, RigidFit};

/// The pose of a target set with its fit residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSetPose {
    /// `T_rig<-target`: the target frame's pose in the rig frame.
    pub rig_from_target: Isometry3<f64>,
    /// Per-target residual (measured − fitted, mm) and RMS.
    pub fit: RigidFit,
}

/// The layout of the seed's first-pose reference frame: the first
/// measurement minus its barycentre (frame parallel to the rig), and the
/// frame's pose in the rig at that first measurement.
pub fn first_pose_layout(
    first_rig_mm: &[Point3<f64>],
) -> Result<(Vec<Point3<f64>>, Isometry3<f64>), RigidError> {
    if first_rig_mm.len() < 3 {
        return Err(RigidError::TooFewPoints(first_rig_mm.len()));
    }
    if let Some(i) = first_rig_mm
        .iter()
        .position(|p| !p.coords.iter().all(|v| v.is_finite()))
    {
        return Err(RigidError::NotFinite(i));
    }
    let centre = first_rig_mm
        .iter()
        .fold(Vector3::zeros(), |a, p| a + p.coords)
        / first_rig_mm.len() as f64;
    let layout = first_rig_mm.iter().map(|p| p - centre).collect();
    Ok((layout, Isometry3::translation(centre.x, centre.y, centre.z)))
}

/// The pose of a target set: the rigid fit of `layout_mm` (target frame)
/// onto `measured_rig_mm` (rig frame), optionally weighted.
pub fn target_set_pose(
    layout_mm: &[Point3<f64>],
    measured_rig_mm: &[Point3<f64>],
    weights: Option<&[f64]>,
) -> Result<TargetSetPose, RigidError> {
    let fit = rigid_transform(layout_mm, measured_rig_mm, weights)?;
    Ok(TargetSetPose {
        rig_from_target: fit.a_from_b,
        fit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn ring() -> Vec<Point3<f64>> {
        (0..8)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 8.0;
                Point3::new(
                    80.0 * a.cos(),
                    80.0 * a.sin(),
                    if k % 2 == 0 { -40.0 } else { 40.0 },
                )
            })
            .collect()
    }

    #[test]
    fn first_pose_reference_gives_relative_motions() {
        let body = ring();
        let pose0 = Isometry3::from_parts(
            Translation3::new(10.0, 20.0, 2000.0),
            UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
        );
        let first: Vec<Point3<f64>> = body.iter().map(|p| pose0 * p).collect();
        let (layout, rig_from_s0) = first_pose_layout(&first).unwrap();
        let at0 = target_set_pose(&layout, &first, None).unwrap();
        assert!(
            (at0.rig_from_target.translation.vector - rig_from_s0.translation.vector).norm() < 1e-9
        );
        assert!(at0.rig_from_target.rotation.angle() < 1e-12);
        // A motion of the body moves the frame by the same motion.
        let motion = Isometry3::from_parts(
            Translation3::new(-50.0, 30.0, 70.0),
            UnitQuaternion::from_euler_angles(0.05, -0.2, 0.1),
        );
        let moved: Vec<Point3<f64>> = first.iter().map(|p| motion * p).collect();
        let at1 = target_set_pose(&layout, &moved, None).unwrap();
        let expected = motion * rig_from_s0;
        assert!(
            (at1.rig_from_target.translation.vector - expected.translation.vector).norm() < 1e-9
        );
        assert!(at1.rig_from_target.rotation.angle_to(&expected.rotation) < 1e-12);
        assert!(at1.fit.rms_mm < 1e-9);
    }

    #[test]
    fn a_missing_target_is_weighted_out_and_too_few_are_refused() {
        let body = ring();
        let mut measured = body.clone();
        measured[3] = Point3::new(1e6, 0.0, 0.0);
        let mut w = vec![1.0; 8];
        w[3] = 0.0;
        let pose = target_set_pose(&body, &measured, Some(&w)).unwrap();
        assert!(pose.rig_from_target.translation.vector.norm() < 1e-9);
        assert_eq!(
            first_pose_layout(&body[..2]),
            Err(RigidError::TooFewPoints(2))
        );
        let line: Vec<Point3<f64>> = (0..4).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert!(matches!(
            target_set_pose(&line, &line, None),
            Err(RigidError::Degenerate { .. })
        ));
    }
}
