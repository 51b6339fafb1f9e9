//! Safety limits on every correction move, in both modes: the largest step
//! (mm of flange translation, degrees of flange rotation) and a workspace
//! box the flange must stay in (robot base frame).
//!
//! A step larger than allowed is scaled down along its own screw — the
//! translation and the rotation vector by the same factor, so the move
//! keeps its direction — and reported; a step that would leave the box is
//! refused and the loop stops. The seed states no limits; a correction from
//! 1 mm / 1° needs about that much, so the defaults of the cell file are
//! 2 mm and 2° per step.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::{finite_pose, positive, CorrectionError};

/// The limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafetyLimits {
    /// Largest flange translation per move (mm).
    pub max_step_mm: f64,
    /// Largest flange rotation per move (deg).
    pub max_step_deg: f64,
    /// Lower corner of the workspace box (mm, base frame).
    pub workspace_min_mm: Vector3<f64>,
    /// Upper corner of the workspace box (mm, base frame).
    pub workspace_max_mm: Vector3<f64>,
}

/// Why a move was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SafetyStop {
    /// The limits themselves are unusable.
    #[error(transparent)]
    Bad(#[from] CorrectionError),
    /// The move would leave the workspace box.
    #[error(
        "the move would put the flange at ({x:.3}, {y:.3}, {z:.3}) mm, outside the workspace box"
    )]
    OutsideWorkspace {
        /// Target x (mm, base).
        x: f64,
        /// Target y (mm, base).
        y: f64,
        /// Target z (mm, base).
        z: f64,
    },
}

/// A move after the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedStep {
    /// The relative flange command to send (`flange_from_new`).
    pub command: Isometry3<f64>,
    /// The factor the step was scaled by (1 when within the limits).
    pub scale: f64,
}

impl SafetyLimits {
    /// Limits of `max_step_mm`, `max_step_deg` around a box of half size
    /// `half_extent_mm` about `centre_mm`.
    pub fn around(
        centre_mm: Vector3<f64>,
        half_extent_mm: Vector3<f64>,
        max_step_mm: f64,
        max_step_deg: f64,
    ) -> Self {
        Self {
            max_step_mm,
            max_step_deg,
            workspace_min_mm: centre_mm - half_extent_mm,
            workspace_max_mm: centre_mm + half_extent_mm,
        }
    }

    fn check(&self) -> Result<(), CorrectionError> {
        positive("max_step_mm", self.max_step_mm)?;
        positive("max_step_deg", self.max_step_deg)?;
        let ok = (0..3).all(|i| {
            self.workspace_min_mm[i].is_finite()
                && self.workspace_max_mm[i].is_finite()
                && self.workspace_min_mm[i] < self.workspace_max_mm[i]
        });
        if ok {
            Ok(())
        } else {
            Err(CorrectionError::BadSetting {
                name: "workspace box",
                value: f64::NAN,
                expected: "finite corners with min < max on every axis",
            })
        }
    }

    /// The relative command `flange_from_new` from `base_from_flange`
    /// within the limits.
    pub fn limit(
        &self,
        base_from_flange: &Isometry3<f64>,
        flange_from_new: &Isometry3<f64>,
    ) -> Result<LimitedStep, SafetyStop> {
        self.check()?;
        finite_pose("base_from_flange", base_from_flange)?;
        finite_pose("flange command", flange_from_new)?;
        let t = flange_from_new.translation.vector;
        let r = flange_from_new.rotation.scaled_axis();
        let scale = [
            self.max_step_mm / t.norm(),
            self.max_step_deg.to_radians() / r.norm(),
            1.0,
        ]
        .into_iter()
        .filter(|s| s.is_finite())
        .fold(f64::INFINITY, f64::min);
        let command = if scale < 1.0 {
            Isometry3::from_parts(
                Translation3::from(t * scale),
                UnitQuaternion::from_scaled_axis(r * scale),
            )
        } else {
            *flange_from_new
        };
        let p = (base_from_flange * command).translation.vector;
        if (0..3).any(|i| p[i] < self.workspace_min_mm[i] || p[i] > self.workspace_max_mm[i]) {
            return Err(SafetyStop::OutsideWorkspace {
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
        Ok(LimitedStep {
            command,
            scale: scale.min(1.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn limits() -> SafetyLimits {
        SafetyLimits::around(
            Vector3::new(-450.0, -150.0, 350.0),
            Vector3::from_element(50.0),
            2.0,
            2.0,
        )
    }

    fn at_centre() -> Isometry3<f64> {
        Isometry3::translation(-450.0, -150.0, 350.0)
    }

    #[test]
    fn a_small_step_passes_unchanged() {
        let step = Isometry3::new(Vector3::new(0.5, -0.3, 0.2), Vector3::new(0.01, 0.0, 0.0));
        let out = limits().limit(&at_centre(), &step).unwrap();
        assert_eq!(out.command, step);
        assert_eq!(out.scale, 1.0);
    }

    #[test]
    fn a_large_step_is_scaled_along_its_screw() {
        // 10 mm and 1°: the translation limit (2 mm) scales by 0.2.
        let step = Isometry3::new(
            Vector3::new(6.0, 8.0, 0.0),
            Vector3::new(0.0, 0.0, 1f64.to_radians()),
        );
        let out = limits().limit(&at_centre(), &step).unwrap();
        assert_relative_eq!(out.scale, 0.2, epsilon = 1e-12);
        assert_relative_eq!(out.command.translation.vector.norm(), 2.0, epsilon = 1e-12);
        assert_relative_eq!(
            out.command.rotation.angle().to_degrees(),
            0.2,
            epsilon = 1e-9
        );
        // A 5° rotation alone is cut to 2°.
        let turn = Isometry3::new(Vector3::zeros(), Vector3::new(5f64.to_radians(), 0.0, 0.0));
        let out = limits().limit(&at_centre(), &turn).unwrap();
        assert_relative_eq!(
            out.command.rotation.angle().to_degrees(),
            2.0,
            epsilon = 1e-9
        );
    }

    #[test]
    fn leaving_the_box_is_refused() {
        let near_edge = Isometry3::translation(-401.0, -150.0, 350.0);
        let step = Isometry3::translation(1.5, 0.0, 0.0);
        assert!(matches!(
            limits().limit(&near_edge, &step),
            Err(SafetyStop::OutsideWorkspace { x, .. }) if (x + 399.5).abs() < 1e-9
        ));
    }

    #[test]
    fn bad_limits_and_commands_are_refused() {
        let mut l = limits();
        l.max_step_mm = 0.0;
        assert!(matches!(
            l.limit(&at_centre(), &Isometry3::identity()),
            Err(SafetyStop::Bad(_))
        ));
        let mut l = limits();
        l.workspace_min_mm.x = l.workspace_max_mm.x;
        assert!(l.limit(&at_centre(), &Isometry3::identity()).is_err());
        let mut bad = Isometry3::identity();
        bad.translation.vector.y = f64::NAN;
        assert!(limits().limit(&at_centre(), &bad).is_err());
    }
}
