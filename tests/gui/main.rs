//! Headless snapshot tests of the workbench (egui_kittest, software wgpu):
//! one module per panel family, in one test binary so the GUI crate is
//! linked once. Reference images are in `tests/snapshots/`;
//! `UPDATE_SNAPSHOTS=1` rewrites them, `POSELAB_SCREENSHOTS=1` also writes
//! the README's `screenshots/`.

mod common;
mod daily;
mod handeye;
mod lasercross;
mod panels;
mod stereo;
