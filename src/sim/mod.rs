//! The virtual rig: simulated robots, fixtures, cameras and reference
//! instruments, good enough physical models to show that the pipeline
//! reaches the accuracy the seed papers claim. Everything here is seeded
//! and deterministic; nothing here touches the GUI.

pub mod drilling_cell;
pub mod ellipse_render;
pub mod handeye_capture;
pub mod handeye_stations;
pub mod lasercross_images;
pub mod lasercross_meter;
pub mod lasercross_rig;
pub mod lens_stripe_render;
pub mod pose_meter;
pub mod rig;
pub mod robot;
pub mod screen_dot_grid;
pub mod stereo_camera;
pub mod stereo_images;
pub mod stereo_rig;
pub mod stripe_render;
