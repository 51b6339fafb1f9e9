//! The frame in which the refined fit (`refined.rs`) models the
//! measurement noise as isotropic, and the raw station residual in that
//! frame, shared by the fit and its analytic Jacobian
//! (`refined_jacobian.rs`).
//!
//! For station i with the prediction P_i = Y robot_i X the raw residual is
//!
//! ```text
//! Measurement: (t_meas,i − t_P,i,  log(R_meas,i R_P,iᵀ))
//! Target:      (t(meas_i⁻¹) − t(P_i⁻¹),  log(R_meas,iᵀ R_P,i))
//! ```
//!
//! in mm and as a rotation vector in rad (the Target form is the
//! Measurement form of the inverses).

use nalgebra::{Isometry3, Vector3};

use super::stations::Station;

/// In which frame the measurement noise is modelled as isotropic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoiseFrame {
    /// Fit both and keep the more likely (see the module documentation).
    #[default]
    Auto,
    /// Isotropic in the measurement frame (tracker, stereo on targets).
    Measurement,
    /// Isotropic in the target frame (the measured pose is an inverse).
    Target,
}

/// Raw residual of one station: (translation mm, rotation vector rad).
pub(super) fn raw_residual(
    s: &Station,
    x: &Isometry3<f64>,
    y: &Isometry3<f64>,
    frame: NoiseFrame,
) -> (Vector3<f64>, Vector3<f64>) {
    let p = y * s.base_from_flange * x;
    let (m, p) = match frame {
        NoiseFrame::Target => (s.meas_from_target.inverse(), p.inverse()),
        NoiseFrame::Measurement | NoiseFrame::Auto => (s.meas_from_target, p),
    };
    (
        m.translation.vector - p.translation.vector,
        (m.rotation * p.rotation.inverse()).scaled_axis(),
    )
}
