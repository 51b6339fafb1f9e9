//! A robot controller as a metrology session drives it.
//!
//! A robot here is what a test sees of a controller: it accepts absolute
//! and relative flange pose commands at a path speed and reports the flange
//! pose it believes it has (its nominal kinematics of the commanded joints),
//! its joint state and how long its last motion took. Where the flange
//! really is only a measuring system can tell.

use nalgebra::{Isometry3, Vector3};
use thiserror::Error;

/// A robot's data-sheet figures, which an ISO 9283 test plan is built from
/// (ISO 9283 §6: the test cube in the most used part of the workspace, the
/// rated load, 100 % of the rated speed).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotDataSheet {
    /// Maker and model.
    pub model: String,
    /// Centre of the frequently used part of the workspace (mm, base frame).
    pub working_centre_mm: Vector3<f64>,
    /// Test tool orientation a, b, c (deg).
    pub test_orientation_abc_deg: Vector3<f64>,
    /// Rated payload (kg).
    pub rated_payload_kg: f64,
    /// Maximum TCP speed (mm/s).
    pub max_speed_mm_s: f64,
    /// Stated pose repeatability RP (mm).
    pub datasheet_rp_mm: f64,
}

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
///
/// `Send` so that a session can run on a worker thread.
pub trait Robot: Send {
    /// Maker and model, for records and certificates.
    fn model_name(&self) -> &str;

    /// The data-sheet figures a test plan needs.
    fn data_sheet(&self) -> RobotDataSheet;

    /// Whether the controller can reach `base_from_flange` within its joint
    /// limits without a change of configuration (checked on its nominal
    /// kinematics; used to fit the ISO 9283 cube).
    fn reachable(&self, base_from_flange: &Isometry3<f64>) -> bool;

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

    /// The joint positions the controller reports (rad for revolute
    /// joints), base to flange.
    fn joint_positions_rad(&self) -> Vec<f64>;

    /// Duration of the last completed motion, including settling (s);
    /// 0 before the first move.
    fn last_motion_time_s(&self) -> f64;

    /// The controller's clock (s since the robot was opened).
    fn clock_s(&self) -> f64;
}
