//! The laser-cross 6-DoF measurement of seed 000 ("Theoretical Foundation: A
//! Direction Cosine-Based Pose Repeatability Model" and the system
//! description): a fixture on the robot flange emits three crossed-line
//! laser beams along its +X, +Y, +Z axes; each beam paints a cross on a
//! screen perpendicular to it at distance l_x, l_y, l_z; a camera per screen
//! sees the cross.
//!
//! # Frames
//!
//! - The *measurement frame* {Om} is fixed to the screens. It is the nominal
//!   fixture frame: at the nominal pose the fixture origin is at the origin
//!   of {Om} and its axes are those of {Om}.
//! - The *fixture frame* {A} moves with the robot; its pose in {Om} is
//!   `meas_from_fixture` = (R, t) with R = Rz(γ) Ry(θ) Rx(α) (seed 000, ZYX
//!   Euler angles Δα, Δθ, Δγ about X, Y, Z).
//! - Each screen has an in-plane frame (u, v) in mm. The screens are named
//!   after the seed's cross points: `k` sees the X beam, `p` the Y beam, `q`
//!   the Z beam. The in-plane axes are cyclic, (u, v) = (Y, Z) on k,
//!   (Z, X) on p and (X, Y) on q, so that the beam's first ("horizontal")
//!   fan spreads along u and its second ("vertical") fan along v on every
//!   screen.
//!
//! # The chain
//!
//! image cross (centre px, stripe angles) → [`image_from_screen`] inverse →
//! screen cross (centre mm, tilts) → [`inverse`] (Gauss–Newton/LM on the
//! exact [`forward`] model, started from the corrected [`first_order`]
//! formulas) → the 6-DoF deviation between a reference and a current pose.
//!
//! The seed's first-order formulas are wrong in detail (see
//! [`first_order`]); the measurement uses the exact ray–plane model and
//! keeps the seed's redundant pair of estimates of every translation as a
//! consistency residual.
//!
//! Rig constants come from [`screen_calibration`] (the homography with lens
//! distortion of each screen, from dot correspondences; [`dot_grid`] gets
//! them from a camera image of a dot grid) and [`rig_calibration`]
//! (l_x, l_y, l_z and the beam non-orthogonality, from known stage moves).

pub mod chain;
pub mod dot_grid;
pub mod first_order;
pub mod forward;
pub mod image_from_screen;
pub mod inverse;
pub mod redundancy;
pub mod rig;
pub mod rig_calibration;
pub mod screen_calibration;
pub mod weighted_cross;

use std::fmt;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One of the three screens, named after the seed's cross points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ScreenId {
    /// The screen perpendicular to the X beam (cross points k0, k1).
    K,
    /// The screen perpendicular to the Y beam (cross points p0, p1).
    P,
    /// The screen perpendicular to the Z beam (cross points q0, q1).
    Q,
}

impl ScreenId {
    /// The three screens in beam order X, Y, Z.
    pub const ALL: [ScreenId; 3] = [ScreenId::K, ScreenId::P, ScreenId::Q];

    /// The index 0, 1, 2 of the beam axis (X, Y, Z) this screen sees.
    pub fn index(self) -> usize {
        match self {
            ScreenId::K => 0,
            ScreenId::P => 1,
            ScreenId::Q => 2,
        }
    }
}

impl fmt::Display for ScreenId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            ScreenId::K => "k (X beam)",
            ScreenId::P => "p (Y beam)",
            ScreenId::Q => "q (Z beam)",
        };
        f.write_str(name)
    }
}

/// Errors of the laser-cross measurement.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LaserCrossError {
    /// The rig description is unusable (a non-positive distance, a
    /// non-finite number, a singular homography, ...).
    #[error("invalid laser-cross rig: {0}")]
    InvalidRig(String),
    /// No cross was found on a screen.
    #[error("screen {screen}: no laser cross")]
    NoCross {
        /// The screen.
        screen: ScreenId,
    },
    /// A cross (measured or predicted) lies outside a screen's active area
    /// or outside its camera image.
    #[error("screen {screen}: the cross at ({u:.3}, {v:.3}) {unit} is off the screen")]
    CrossOffScreen {
        /// The screen.
        screen: ScreenId,
        /// First coordinate.
        u: f64,
        /// Second coordinate.
        v: f64,
        /// "mm" on the screen or "px" in the image.
        unit: &'static str,
    },
    /// A beam meets its screen at grazing incidence (or runs away from it):
    /// the hit point is not determined.
    #[error("screen {screen}: the beam meets the screen at {angle_deg:.2}° from its normal (singular geometry)")]
    GrazingBeam {
        /// The screen.
        screen: ScreenId,
        /// Angle between beam and screen normal.
        angle_deg: f64,
    },
    /// A fan plane is (nearly) parallel to its screen: its line is not
    /// defined.
    #[error("screen {screen}: the {line} fan plane is parallel to the screen (singular geometry)")]
    FanParallel {
        /// The screen.
        screen: ScreenId,
        /// "horizontal" or "vertical".
        line: &'static str,
    },
    /// A measured value is NaN or infinite.
    #[error("screen {screen}: the cross {what} is not a finite number")]
    NotFinite {
        /// The screen.
        screen: ScreenId,
        /// Which value.
        what: &'static str,
    },
    /// The six pose components are not determined by the observations.
    #[error("singular geometry: the observations do not determine the pose (condition number {condition:.3e})")]
    SingularGeometry {
        /// Condition number of the column-scaled normal matrix.
        condition: f64,
    },
    /// A pose (given or solved) is outside the rig's measurement range.
    #[error("pose out of range: {0}")]
    PoseOutOfRange(String),
    /// The solver did not reach a pose that explains the crosses.
    #[error("the crosses are inconsistent: screen {screen} is {residual_sigma:.1} sigma from the best pose")]
    Inconsistent {
        /// The screen with the largest residual.
        screen: ScreenId,
        /// Its residual in units of the cross uncertainty.
        residual_sigma: f64,
    },
    /// A calibration could not be computed.
    #[error("calibration failed: {0}")]
    Calibration(String),
}
