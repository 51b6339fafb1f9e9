//! poselab: a metrology workbench for industrial-robot pose measurement.
//!
//! The crate is layered (see `../shared/DESIGN.md`):
//! - [`pipeline`]: the GUI-free measurement core (plain data in, plain data out);
//! - [`sim`]: the virtual rig (robots, fixtures, cameras, reference instruments);
//! - [`formats`]: the interchange files of FORMATS.md;
//! - [`project`]: the session file;
//! - [`cli`]: the headless subcommands;
//! - `app` (feature `gui`): the egui/eframe workbench, the only GUI user.
#![deny(missing_docs)]

pub mod cli;
pub mod formats;
pub mod jobs;
pub mod pipeline;
pub mod project;
pub mod sim;

#[cfg(feature = "gui")]
pub mod app;

/// The program version, as shown by `poselab --version` and Help → About.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
