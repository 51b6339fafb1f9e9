//! Measurement sessions: one file per session, shared by the workbench and
//! the command line.
//!
//! A workflow takes plain data (a plan, settings), its devices as
//! `crate::devices` trait objects (the virtual rig's from
//! `crate::sim::rig`, or real drivers) and a [`job::JobContext`] for
//! progress, cancel and warnings; it streams what it measures to the
//! caller's store as it arrives (the caller appends it to the project
//! record and saves, so a crash loses at most the move in flight) and
//! returns a plain result. The panels draw state and start a workflow in a
//! [`job::Job`]; the subcommands parse arguments, call the same workflow
//! and print. Nothing here imports `app` or `cli`.
//!
//! - [`job`]: background jobs and their context (progress, cancel,
//!   warnings);
//! - [`repeatability_run`]: the ISO 9283 pose test;
//! - [`handeye_capture`]: the hand-eye capture, station by station;
//! - [`stereo_capture`]: the IR stereo system's capture (calibrate,
//!   locate, match, triangulate, remove the perspective bias);
//! - [`seed_experiments`]: seed 001 §3.2–3.4 on the virtual stereo rig;
//! - [`project_store`]: a record of a project file, appended and saved
//!   atomically as samples arrive;
//! - [`lasercross_capture`]: poses of the laser-cross fixture, their
//!   crosses and their deviation from a reference;
//! - [`lasercross_stream`]: the live stream of such poses, binned for
//!   display;
//! - [`screen_calibration`]: the laser-cross screens' maps from dot-grid
//!   images;
//! - [`correction_run`]: online correction of the drilling spindle
//!   (iterative and PID) and the PID auto-tune;
//! - [`cross_measurement`]: the laser cross in one image;
//! - [`target_measurement`]: circular targets in one image;
//! - [`certificate_export`]: a record's signed certificate (PDF, CSV).

pub mod calibration_session;
pub mod certificate_export;
pub mod correction_run;
pub mod cross_measurement;
pub mod handeye_capture;
pub mod job;
pub mod lasercross_capture;
pub mod lasercross_stream;
pub mod project_store;
pub mod repeatability_run;
pub mod screen_calibration;
pub mod seed_experiments;
pub mod stereo_capture;
pub mod target_measurement;
