//! Robots: the [`Robot`] trait that the virtual arms and, later, the real
//! controller drivers implement, plus the virtual arms themselves.
//!
//! A robot here is what a metrology test sees of a controller: it accepts
//! absolute and relative flange pose commands at a path speed and reports
//! the flange pose it believes it has (its nominal kinematics of the
//! commanded joints). Where the flange really is only a measuring system
//! can tell; the virtual robots ([`virtual_robot`]) also expose that truth
//! so that the virtual measuring system ([`crate::sim::pose_meter`]) can
//! observe it.
//!
//! - [`dh`]: DH forward kinematics, Jacobian, numerical inverse;
//! - [`models`]: UR5e and ABB IRB 2600 from published parameters;
//! - [`virtual_robot`]: the perturbed "actual" twin with repeatability
//!   scatter and thermal drift;
//! - [`run`]: executes an ISO 9283 test plan on any [`Robot`].

pub mod dh;
pub mod models;
pub mod run;
pub mod virtual_robot;

use nalgebra::Isometry3;
use thiserror::Error;

/// Errors of robot commands.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RobotError {
    /// No joint solution reaches the pose.
    #[error("pose at ({x:.3}, {y:.3}, {z:.3}) mm is not reachable")]
    Unreachable {
        /// Target x (mm).
        x: f64,
        /// Target y (mm).
        y: f64,
        /// Target z (mm).
        z: f64,
    },
    /// A solution exists only outside the joint limits.
    #[error("the pose needs joints outside their limits")]
    OutOfLimits,
    /// The command itself is unusable (not finite, bad speed).
    #[error("bad command: {0}")]
    BadCommand(String),
    /// The controller is unavailable (real drivers).
    #[error("controller: {0}")]
    Controller(String),
}

/// A robot controller as a metrology test drives it.
pub trait Robot {
    /// Maker and model, for records and certificates.
    fn model_name(&self) -> &str;

    /// Moves the flange to `base_from_flange` at `speed_mm_s` and returns
    /// once it has arrived and settled.
    fn move_absolute(
        &mut self,
        base_from_flange: &Isometry3<f64>,
        speed_mm_s: f64,
    ) -> Result<(), RobotError>;

    /// Moves by `flange_from_new` expressed in the current flange frame:
    /// the new command is `flange_pose() * flange_from_new`.
    fn move_relative(
        &mut self,
        flange_from_new: &Isometry3<f64>,
        speed_mm_s: f64,
    ) -> Result<(), RobotError> {
        let target = self.flange_pose() * flange_from_new;
        self.move_absolute(&target, speed_mm_s)
    }

    /// The flange pose `base_from_flange` as the controller reports it.
    fn flange_pose(&self) -> Isometry3<f64>;
}
