//! The flange motion that carries the spindle to its desired pose: seed 001
//! eq. 15 made frame-consistent (DESIGN.md "Known problems").
//!
//! # Derivation
//!
//! The spindle's target frame is rigid on the flange, X =
//! `flange_from_spindle` (AX = XB, eq. 16), so base_from_spindle =
//! base_from_flange · X. The measurement gives the spindle motion S =
//! `measured_from_desired`, expressed in the spindle's current frame
//! ([`super::relative_error`]). The spindle should end at
//!
//! base_from_spindle' = base_from_spindle · S,
//!
//! hence base_from_flange' · X = base_from_flange · X · S and
//!
//! base_from_flange' = base_from_flange · (X · S · X⁻¹).
//!
//! A controller's relative move is given in the current flange frame
//! (`devices::Robot::move_relative`: new = flange_pose · flange_from_new),
//! so the command is
//!
//! flange_from_new = X · S · X⁻¹.                       (eq. 15, corrected)
//!
//! That is the seed's conjugation ˢT_f · E · ˢT_f⁻¹ — but only when the
//! error E is expressed in the *spindle* frame. The seed says it computes
//! ʷT_mea^des "with respect to the measurement frame". A motion W given in
//! the measurement frame (meas_from_spindle' = W · meas_from_spindle) is
//! S = meas_from_spindle⁻¹ · W · meas_from_spindle; with meas_from_spindle
//! = Y · base_from_flange · X (Y = `meas_from_base`, AX = YB, eq. 14):
//!
//! flange_from_new = X S X⁻¹ = (Y · base_from_flange)⁻¹ · W · (Y · base_from_flange),
//!
//! which needs the measuring system's pose in the base (Y) and the
//! controller's flange pose, and no X at all
//! ([`flange_command_from_meas_motion`]). Conjugating a measurement-frame W
//! by X alone (the seed's literal eq. 15) rotates the correction by the
//! rotation between the measuring frame and the flange: wrong by up to
//! twice the error whenever they are not aligned (tested below). The seed
//! also names both the flange and the fixture F_f; here they are `flange`
//! and `fixture`.
//!
//! An error in X (or Y) makes the applied correction differ from S by a
//! conjugation with the calibration error; for small errors the residual is
//! about |S| times the calibration's rotation error plus |rotation of S|
//! times its translation error, which the iteration removes (§4.4).

use nalgebra::Isometry3;

use super::{finite_pose, CorrectionError};

/// The relative flange command `flange_from_new` = X · S · X⁻¹ for the
/// spindle motion `spindle_motion` (in the spindle's current frame) and
/// X = `flange_from_spindle`.
pub fn flange_command(
    flange_from_spindle: &Isometry3<f64>,
    spindle_motion: &Isometry3<f64>,
) -> Result<Isometry3<f64>, CorrectionError> {
    finite_pose("flange_from_spindle", flange_from_spindle)?;
    finite_pose("spindle motion", spindle_motion)?;
    Ok(flange_from_spindle * spindle_motion * flange_from_spindle.inverse())
}

/// The relative flange command for a motion `meas_motion` W given in the
/// measurement frame: (Y · B)⁻¹ · W · (Y · B) with Y = `meas_from_base` and
/// B = `base_from_flange` as the controller reports it.
pub fn flange_command_from_meas_motion(
    meas_from_base: &Isometry3<f64>,
    base_from_flange: &Isometry3<f64>,
    meas_motion: &Isometry3<f64>,
) -> Result<Isometry3<f64>, CorrectionError> {
    finite_pose("meas_from_base", meas_from_base)?;
    finite_pose("base_from_flange", base_from_flange)?;
    finite_pose("measurement-frame motion", meas_motion)?;
    let meas_from_flange = meas_from_base * base_from_flange;
    Ok(meas_from_flange.inverse() * meas_motion * meas_from_flange)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::correction::relative_error::relative_error;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use nalgebra::Vector3;

    fn cell() -> (
        Isometry3<f64>,
        Isometry3<f64>,
        Isometry3<f64>,
        Isometry3<f64>,
    ) {
        let y = pose_from_xyz_abc(
            Vector3::new(-300.0, 1900.0, 600.0),
            Vector3::new(100.0, 5.0, -160.0),
        );
        let x = pose_from_xyz_abc(
            Vector3::new(12.0, 60.0, 180.0),
            Vector3::new(-88.0, 2.0, 25.0),
        );
        let flange = pose_from_xyz_abc(
            Vector3::new(-450.0, -150.0, 350.0),
            Vector3::new(180.0, 0.0, 0.0),
        );
        let meas_from_fixture = pose_from_xyz_abc(
            Vector3::new(250.0, 10.0, 2010.0),
            Vector3::new(178.0, 3.0, 12.0),
        );
        (y, x, flange, meas_from_fixture)
    }

    /// Ground truth: the flange moved by the command puts the spindle at the
    /// desired pose, for both forms; the seed's literal form does not.
    #[test]
    fn the_command_puts_the_spindle_at_the_desired_pose() {
        let (y, x, flange, fixture) = cell();
        let spindle = y * flange * x;
        let offset = pose_from_xyz_abc(Vector3::new(0.7, -0.5, 0.5), Vector3::new(0.6, 0.5, -0.6));
        let desired = fixture.inverse() * spindle * offset;
        let e = relative_error(&spindle, &fixture, &desired).unwrap();
        let s = e.measured_from_desired();
        let command = flange_command(&x, &s).unwrap();
        let after = y * (flange * command) * x;
        let residual = relative_error(&after, &fixture, &desired).unwrap();
        assert!(residual.vector.norm() < 1e-9, "{:?}", residual.vector);

        let w = (fixture * desired) * spindle.inverse();
        let command_w = flange_command_from_meas_motion(&y, &flange, &w).unwrap();
        let after_w = y * (flange * command_w) * x;
        let residual_w = relative_error(&after_w, &fixture, &desired).unwrap();
        assert!(residual_w.vector.norm() < 1e-9, "{:?}", residual_w.vector);
        assert!((command_w.translation.vector - command.translation.vector).norm() < 1e-9);

        // The seed's eq. 15 read literally: X · W · X⁻¹ with W in the measuring frame.
        let literal = x * w * x.inverse();
        let after_literal = y * (flange * literal) * x;
        let wrong = relative_error(&after_literal, &fixture, &desired).unwrap();
        assert!(
            wrong.norm_mm() > 0.5,
            "the literal eq. 15 leaves {} mm",
            wrong.norm_mm()
        );
    }

    #[test]
    fn an_x_error_leaves_a_residual_of_its_order() {
        let (y, x, flange, fixture) = cell();
        let spindle = y * flange * x;
        let offset = pose_from_xyz_abc(Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 1.0));
        let desired = fixture.inverse() * spindle * offset;
        let e = relative_error(&spindle, &fixture, &desired).unwrap();
        // X off by 2 mm and 1°.
        let x_wrong =
            x * pose_from_xyz_abc(Vector3::new(2.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0));
        let command = flange_command(&x_wrong, &e.measured_from_desired()).unwrap();
        let after = y * (flange * command) * x;
        let residual = relative_error(&after, &fixture, &desired).unwrap();
        // |S| · 1° ≈ 0.017 mm + 1° · 2 mm ≈ 0.035 mm, and ≈ 0.017° in rotation.
        assert!(
            residual.norm_mm() < 0.08 && residual.norm_mm() > 0.005,
            "{}",
            residual.norm_mm()
        );
        assert!(residual.norm_deg() < 0.03, "{}", residual.norm_deg());
    }

    #[test]
    fn non_finite_poses_are_refused() {
        let mut bad = Isometry3::identity();
        bad.rotation = nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
            f64::NAN,
            0.0,
            0.0,
            0.0,
        ));
        assert!(flange_command(&bad, &Isometry3::identity()).is_err());
        let id = Isometry3::identity();
        assert!(flange_command_from_meas_motion(&id, &id, &bad).is_err());
    }
}
