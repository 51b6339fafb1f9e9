//! The relative pose error of the spindle against its desired pose in the
//! fixture (seed 001 §4.2, Fig. 10; FORMATS.md: `error`).
//!
//! # Model
//!
//! The stereo system measures both target sets in its own frame, so their
//! relative pose does not depend on where the system stands (the seed's
//! reason for measuring against a fixture):
//!
//! fixture_from_spindle_mea = meas_from_fixture⁻¹ · meas_from_spindle.
//!
//! With the task's `fixture_from_spindle_desired` = D, the error is the
//! measured spindle frame expressed in the desired one,
//!
//! desired_from_measured = D⁻¹ · fixture_from_spindle_mea,
//!
//! the identity when the spindle is where it should be. Its 6-vector is the
//! translation (mm, desired spindle frame) and the ZYX Euler angles a, b, c
//! (deg, FORMATS.md conventions) of its rotation; the seed's e_i
//! (x, y, z, r_x, r_y, r_z) in eq. 20. For the errors the loop sees
//! (≤ a few degrees) the Euler angles equal the rotation vector's
//! components to second order, so the axes decouple.
//!
//! The correction the spindle needs, in its current (measured) frame, is
//! the inverse: measured_from_desired = desired_from_measured⁻¹.

use nalgebra::{Isometry3, Translation3, Vector3, Vector6};

use super::{finite_pose, finite_vector, CorrectionError};
use crate::pipeline::geometry::pose::{euler_deg_from_rotation, rotation_from_euler_deg};

/// The relative error of one measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeError {
    /// The measured spindle frame in the desired one.
    pub desired_from_measured: Isometry3<f64>,
    /// Its 6-vector: x, y, z (mm), a, b, c (deg).
    pub vector: Vector6<f64>,
}

impl RelativeError {
    /// Norm of the translation (mm).
    pub fn norm_mm(&self) -> f64 {
        self.desired_from_measured.translation.vector.norm()
    }

    /// Rotation angle (deg).
    pub fn norm_deg(&self) -> f64 {
        self.desired_from_measured.rotation.angle().to_degrees()
    }

    /// The spindle motion (in its measured frame) that removes the error.
    pub fn measured_from_desired(&self) -> Isometry3<f64> {
        self.desired_from_measured.inverse()
    }
}

/// The error of the measured spindle pose against the desired pose in the
/// fixture (all poses in mm).
pub fn relative_error(
    meas_from_spindle: &Isometry3<f64>,
    meas_from_fixture: &Isometry3<f64>,
    fixture_from_spindle_desired: &Isometry3<f64>,
) -> Result<RelativeError, CorrectionError> {
    finite_pose("meas_from_spindle", meas_from_spindle)?;
    finite_pose("meas_from_fixture", meas_from_fixture)?;
    finite_pose("fixture_from_spindle_desired", fixture_from_spindle_desired)?;
    let fixture_from_spindle = meas_from_fixture.inverse() * meas_from_spindle;
    let desired_from_measured = fixture_from_spindle_desired.inverse() * fixture_from_spindle;
    Ok(RelativeError {
        desired_from_measured,
        vector: error_vector(&desired_from_measured),
    })
}

/// The 6-vector (mm, deg) of a pose.
pub fn error_vector(pose: &Isometry3<f64>) -> Vector6<f64> {
    let t = pose.translation.vector;
    let (a, b, c) = euler_deg_from_rotation(&pose.rotation);
    Vector6::new(t.x, t.y, t.z, a, b, c)
}

/// The pose of a 6-vector (mm, deg): the inverse of [`error_vector`].
pub fn pose_from_error_vector(v: &Vector6<f64>) -> Result<Isometry3<f64>, CorrectionError> {
    finite_vector("error vector", v)?;
    Ok(Isometry3::from_parts(
        Translation3::from(Vector3::new(v[0], v[1], v[2])),
        rotation_from_euler_deg(v[3], v[4], v[5]),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use approx::assert_relative_eq;

    #[test]
    fn the_error_is_the_perturbation_in_the_desired_frame_wherever_the_system_stands() {
        let desired = pose_from_xyz_abc(
            Vector3::new(10.0, -40.0, 120.0),
            Vector3::new(3.0, -7.0, 40.0),
        );
        let perturbation =
            pose_from_xyz_abc(Vector3::new(0.6, -0.5, 0.62), Vector3::new(0.4, -0.7, 0.5));
        for meas_from_fixture in [
            Isometry3::identity(),
            pose_from_xyz_abc(
                Vector3::new(300.0, -20.0, 2000.0),
                Vector3::new(170.0, 20.0, -35.0),
            ),
        ] {
            let meas_from_spindle = meas_from_fixture * desired * perturbation;
            let e = relative_error(&meas_from_spindle, &meas_from_fixture, &desired).unwrap();
            let expected = error_vector(&perturbation);
            assert_relative_eq!(e.vector, expected, epsilon = 1e-9);
            assert_relative_eq!(
                e.norm_mm(),
                perturbation.translation.vector.norm(),
                epsilon = 1e-9
            );
            // Applying the correction in the measured frame lands on the desired pose.
            let corrected = meas_from_spindle * e.measured_from_desired();
            let back = relative_error(&corrected, &meas_from_fixture, &desired).unwrap();
            assert!(back.vector.norm() < 1e-9, "{:?}", back.vector);
        }
    }

    #[test]
    fn the_vector_round_trips_through_the_pose() {
        let v = Vector6::new(0.3, -1.2, 0.05, 0.9, -0.4, 1.1);
        let back = error_vector(&pose_from_error_vector(&v).unwrap());
        assert_relative_eq!(back, v, epsilon = 1e-10);
    }

    #[test]
    fn non_finite_input_is_refused() {
        let mut bad = Isometry3::identity();
        bad.translation.vector.x = f64::NAN;
        let id = Isometry3::identity();
        assert_eq!(
            relative_error(&bad, &id, &id),
            Err(CorrectionError::NotFinite("meas_from_spindle"))
        );
        assert!(pose_from_error_vector(&Vector6::from_element(f64::INFINITY)).is_err());
    }
}
