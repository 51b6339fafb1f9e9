//! poselab: a metrology workbench for industrial-robot pose measurement.
//!
//! The crate is layered (see `../shared/DESIGN.md`):
//! - [`pipeline`]: the GUI-free measurement core (plain data in, plain data out);
//! - [`devices`]: the traits the sessions talk to (robot, camera, stage,
//!   reference instrument);
//! - [`sim`]: the virtual rig, which implements every device trait;
//! - [`workflows`]: the measurement sessions, shared by the workbench and
//!   the command line;
//! - [`formats`]: the interchange files of FORMATS.md;
//! - [`project`]: the session file;
//! - [`report`]: test and calibration certificates (CSV, signed PDF);
//! - [`cli`]: the headless subcommands;
//! - `app` (feature `gui`): the egui/eframe workbench, the only GUI user.
//!
//! Imports flow one way: app, cli → workflows → devices ← sim, and
//! everything → pipeline (`tests/layering.rs` enforces it).
#![deny(missing_docs)]

pub mod cli;
pub mod devices;
pub mod formats;
pub mod pipeline;
pub mod project;
pub mod report;
pub mod sim;
pub mod workflows;

#[cfg(feature = "gui")]
pub mod app;

/// The program version, as shown by `poselab --version` and Help → About.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
