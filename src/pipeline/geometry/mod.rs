//! Geometry core: poses, rigid transforms, camera models, calibration and
//! triangulation (seed 001, §3.2–3.4 and §4).
//!
//! One algorithm per file:
//!
//! | file | computes | entry point |
//! |---|---|---|
//! | `pose` | pose records, Euler ZYX, rotation vectors, mean pose | [`pose::PoseRecord`] |
//! | `rigid` | weighted SVD rigid transform with residuals | [`rigid::rigid_transform`] |
//! | `target_set_pose` | 6D pose of a rigid target set | [`target_set_pose::target_set_pose`] |
//! | `camera` | pinhole + OpenCV distortion, Jacobians, undistortion | [`camera::CameraModel`], [`camera::PosedCamera`] |
//! | `calibration_init` | DLT + RQ, homographies, Zhang's closed form | (used by `calibration`) |
//! | `calibration` | bundle adjustment with std of every parameter | [`calibration::calibrate_camera`] |
//! | `stereo_calibration` | camera 1 relative to camera 0, intrinsics fixed | [`stereo_calibration::calibrate_stereo`] |
//! | `triangulation` | DLT + reprojection minimisation, N ≥ 2 cameras | [`triangulation::triangulate_point`] |
//! | `pose_parameters`, `equilibrated_covariance` | shared pieces of the fits | |
//! | `ellipse_bias` | perspective bias of ellipse centres | [`ellipse_bias::perspective_bias_px`] |
//! | `bias_corrected_targets` | triangulation with the bias removed | [`bias_corrected_targets::triangulate_bias_corrected`] |
//! | `fronto_parallel` | a target re-located in a rectified view of its plane | [`fronto_parallel::relocate_target`] |
//! | `iterative_refinement` | calibration with re-located target centres (ref. \[55\]) | [`iterative_refinement::calibrate_iteratively`] |
//!
//! Every result is plain data a panel can show directly: parameters with
//! their standard deviations and "poorly observed" flags
//! ([`calibration::ParameterEstimate`]), per-point reprojection errors
//! ([`triangulation::TriangulatedPoint`], [`calibration::ViewResult`]) and
//! triangulated points in the rig frame (mm).

pub mod bias_corrected_targets;
pub mod calibration;
pub mod calibration_error;
pub mod calibration_init;
pub mod camera;
pub mod ellipse_bias;
pub mod equilibrated_covariance;
pub mod fronto_parallel;
pub mod iterative_refinement;
pub mod pose;
pub mod pose_parameters;
pub mod rigid;
pub mod stereo_calibration;
pub mod stereo_matching;
pub mod target_set_pose;
pub mod triangulation;
