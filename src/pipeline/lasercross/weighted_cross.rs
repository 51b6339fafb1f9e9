//! A measured screen cross with the weights of its residuals, and the
//! whitened residuals of one screen at a pose — the terms of the pose fit
//! of `inverse.rs` and of the tilt-only fit of `redundancy.rs`.
//!
//! For screen i at pose (R, t) the four residuals are
//!
//! ```text
//! W_c (c_i(R, t) − c_i^obs),   (h_i − h_i^obs)/σ_h,   (v_i − v_i^obs)/σ_v
//! ```
//!
//! with W_c = J/σ_px (J the camera's ∂px/∂mm at the cross, so the centre
//! residual is measured in image pixels) and the tilt differences wrapped
//! into [−π, π).

use nalgebra::{Matrix2, Matrix3, Vector3};

use super::forward::screen_cross_unchecked;
use super::image_from_screen::ScreenCross;
use super::rig::RigGeometry;
use super::{LaserCrossError, ScreenId};
use crate::pipeline::levenberg_marquardt::LmOptions;

/// A screen cross with the weights of its residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightedCross {
    /// The cross on the screen.
    pub cross: ScreenCross,
    /// W with residual = W (c_model − c_obs): J/σ_px (1/mm).
    pub center_weight: Matrix2<f64>,
    /// 1/σ of the h and the v tilt on the screen (1/rad).
    pub tilt_weight: [f64; 2],
}

impl WeightedCross {
    /// A cross with isotropic screen-plane uncertainties.
    pub fn isotropic(cross: ScreenCross, center_sigma_mm: f64, tilt_sigma_rad: f64) -> Self {
        Self {
            cross,
            center_weight: Matrix2::identity() / center_sigma_mm,
            tilt_weight: [1.0 / tilt_sigma_rad; 2],
        }
    }
}

/// An angle difference wrapped into [−π, π) (rad).
fn wrap(angle: f64) -> f64 {
    (angle + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// The whitened residuals of one screen (4 values) at a pose.
pub fn screen_residuals(
    geometry: &RigGeometry,
    screen: ScreenId,
    observed: &WeightedCross,
    rotation: &Matrix3<f64>,
    translation_mm: &Vector3<f64>,
) -> Result<[f64; 4], LaserCrossError> {
    let model = screen_cross_unchecked(geometry, screen, rotation, translation_mm)?;
    let dc = nalgebra::Vector2::new(
        model.center_mm[0] - observed.cross.center_mm[0],
        model.center_mm[1] - observed.cross.center_mm[1],
    );
    let rc = observed.center_weight * dc;
    Ok([
        rc.x,
        rc.y,
        wrap(model.h_tilt_rad - observed.cross.h_tilt_rad) * observed.tilt_weight[0],
        wrap(model.v_tilt_rad - observed.cross.v_tilt_rad) * observed.tilt_weight[1],
    ])
}

/// The Levenberg–Marquardt settings of the pose fits (the full fit of
/// `inverse.rs` and the tilt-only fit of `redundancy.rs`): tight
/// tolerances, since noise-free crosses must invert to rounding.
pub(crate) fn lm_options() -> LmOptions {
    LmOptions {
        max_iterations: 50,
        gradient_tolerance: 1e-12,
        step_tolerance: 1e-15,
        cost_tolerance: 1e-20,
        initial_damping: 1e-6,
    }
}
