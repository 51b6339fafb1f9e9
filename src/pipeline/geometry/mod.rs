//! Geometry core: poses, rigid transforms, camera models, calibration and
//! triangulation (seed 001, §3.2–3.4 and §4).

pub mod bias_corrected_targets;
pub mod calibration;
pub mod calibration_init;
pub mod camera;
pub mod ellipse_bias;
pub mod pose;
pub mod rigid;
pub mod stereo_calibration;
pub mod target_set_pose;
pub mod triangulation;
