//! Binary-level tests of the `poselab` subcommands, one module per
//! subcommand, in one test binary (each binary links the whole crate: one
//! link instead of twelve keeps CI short).

mod certificate;
mod compensation;
mod correction;
mod cross;
mod formats;
mod geometry;
mod handeye;
mod handeye_capture;
mod iso9283_run;
mod lasercross;
mod lasercross_screen;
mod repeatability;
mod seed_experiments;
mod stereo_capture;
mod targets;
