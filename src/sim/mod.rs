//! The virtual rig: simulated robots, fixtures, cameras and reference
//! instruments, good enough physical models to show that the pipeline
//! reaches the accuracy the seed papers claim. Everything here is seeded
//! and deterministic; nothing here touches the GUI.

pub mod stereo_rig;
