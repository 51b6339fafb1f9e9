//! The devices a measurement session talks to, as traits: a robot
//! controller ([`Robot`]), a camera ([`CameraSource`]), a positioning stage
//! ([`Stage`]) and a reference instrument ([`ReferenceInstrument`]: laser
//! interferometer, theodolite, laser tracker).
//!
//! The workflows (`crate::workflows`) drive only these traits, so they never
//! know whether they are talking to the virtual rig (`crate::sim`, which
//! implements every one) or to real hardware (drivers behind cargo
//! features). This module imports nothing of the crate but `pipeline`
//! types: a driver depends on the traits, never the other way round.
//!
//! Conventions (FORMATS.md): lengths in mm, angles in degrees, poses as
//! `a_from_b` isometries (`p_a = R p_b + t`), time in seconds since the
//! device was opened.

pub mod camera;
pub mod reference_instrument;
pub mod robot;
pub mod stage;

pub use camera::{CameraError, CameraInfo, CameraSource, Frame};
pub use reference_instrument::{
    EnvironmentReading, InstrumentError, InstrumentInfo, InstrumentKind, Reading,
    ReferenceInstrument,
};
pub use robot::{Robot, RobotDataSheet, RobotError};
pub use stage::{Stage, StageError, StageInfo, StageKind};
