//! Geometry core: poses, rigid transforms, camera models, calibration and
//! triangulation (seed 001, §3.2–3.4 and §4).

pub mod pose;
