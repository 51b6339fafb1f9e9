//! Rig-constant calibration: l_x, l_y, l_z and the beam non-orthogonality
//! (axis tips and fan rolls) from stations of known pose, as the seed's
//! "System Calibration" does with a translation stage read by a laser
//! interferometer and a rotary stage read by a theodolite.
//!
//! # Method
//!
//! Each station is a fixture pose known from the stage and its reference
//! instrument (`meas_from_fixture`; the stage home is the nominal pose
//! offset along the stage axis, the stage axes are those of {Om}) and the
//! three crosses seen there. The unknowns are the 15 constants
//!
//! c = (l_x, l_y, l_z, axis tips [u, v] of the three beams, fan rolls
//! [h, v] of the three beams),
//!
//! and c minimises the whitened residuals of [`super::inverse`] (centre in
//! px, both line tilts) of the exact forward model over all stations, by
//! Levenberg–Marquardt from the believed rig. The cameras
//! (`image_from_screen`, from [`super::screen_calibration`]) and the
//! screen mounting are kept as believed.
//!
//! # Observability
//!
//! - l_i from the rotations: a rotation by φ swings the beams' hits on the
//!   other two screens by l tan φ, so a ±5° sweep gives l_i to about
//!   σ_hit / tan 5° (a few µm) — limited in practice by the theodolite
//!   (±0.5″ over 5° is 3e-5 relative, ~8 µm at 300 mm).
//! - The axis tips from the translations: moving along a beam by s moves
//!   its own hit by s tan(tip) (the seed's first-order formula misses this
//!   term entirely).
//! - The fan rolls from the line tilts (the screen's in-plane rotation,
//!   held as believed, is confounded with them: the calibration yields the
//!   roll relative to the screen axes, which is what the measurement needs).
//!
//! The covariance is s² (JᵀJ)⁻¹ with s² the residual variance, so model
//! errors that are not parameters (distortion left over, stage wobble)
//! inflate the reported uncertainty instead of hiding in it.

use nalgebra::{DVector, Isometry3};

use super::forward::screen_cross_unchecked;
use super::image_from_screen::ImageCross;
use super::inverse::{
    equilibrated_condition, screen_residuals, weighted_crosses, CrossNoise, WeightedCross,
};
use super::rig::LaserCrossRig;
use super::{LaserCrossError, ScreenId};
use crate::pipeline::levenberg_marquardt::{minimize, LeastSquaresProblem, LmError, LmOptions};

/// One station of known pose.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownPoseStation {
    /// The fixture pose from the stage and the reference instrument.
    pub meas_from_fixture: Isometry3<f64>,
    /// The crosses the cameras saw (k, p, q).
    pub crosses: [Option<ImageCross>; 3],
}

/// The calibrated constants with their 1-sigma uncertainties.
#[derive(Debug, Clone, PartialEq)]
pub struct RigCalibration {
    /// The believed rig with the calibrated constants.
    pub rig: LaserCrossRig,
    /// (l_x, l_y, l_z) (mm).
    pub distances_mm: [f64; 3],
    /// Their 1-sigma (mm).
    pub distance_sigma_mm: [f64; 3],
    /// Axis tips [u, v] per beam (deg).
    pub beam_axis_tilt_deg: [[f64; 2]; 3],
    /// Their 1-sigma (deg).
    pub beam_axis_tilt_sigma_deg: [[f64; 2]; 3],
    /// Fan rolls [h, v] per beam (deg).
    pub fan_roll_deg: [[f64; 2]; 3],
    /// Their 1-sigma (deg).
    pub fan_roll_sigma_deg: [[f64; 2]; 3],
    /// RMS whitened residual (1 = the cross noise alone).
    pub rms_residual_sigma: f64,
    /// Condition number of the column-equilibrated normal matrix.
    pub condition_number: f64,
    /// Stations used.
    pub stations: usize,
}

/// Number of calibrated constants.
pub const CONSTANTS: usize = 15;

/// Writes the constant vector c into a copy of `rig`.
fn rig_with(rig: &LaserCrossRig, c: &DVector<f64>) -> LaserCrossRig {
    let mut out = rig.clone();
    for i in 0..3 {
        out.screens[i].distance_mm = c[i];
        out.beams[i].axis_tilt_deg = [c[3 + 2 * i], c[4 + 2 * i]];
        out.beams[i].h_fan_roll_deg = c[9 + 2 * i];
        out.beams[i].v_fan_roll_deg = c[10 + 2 * i];
    }
    out
}

fn constants_of(rig: &LaserCrossRig) -> DVector<f64> {
    let mut c = DVector::zeros(CONSTANTS);
    for i in 0..3 {
        c[i] = rig.screens[i].distance_mm;
        c[3 + 2 * i] = rig.beams[i].axis_tilt_deg[0];
        c[4 + 2 * i] = rig.beams[i].axis_tilt_deg[1];
        c[9 + 2 * i] = rig.beams[i].h_fan_roll_deg;
        c[10 + 2 * i] = rig.beams[i].v_fan_roll_deg;
    }
    c
}

struct ConstantsProblem<'a> {
    believed: &'a LaserCrossRig,
    poses: Vec<(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>)>,
    observed: Vec<[WeightedCross; 3]>,
}

impl LeastSquaresProblem for ConstantsProblem<'_> {
    fn parameter_count(&self) -> usize {
        CONSTANTS
    }
    fn residual_count(&self) -> usize {
        12 * self.observed.len()
    }
    fn residuals(&self, params: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        let geometry = rig_with(self.believed, params)
            .geometry()
            .map_err(|e| LmError::Model(e.to_string()))?;
        for (k, ((r, t), obs)) in self.poses.iter().zip(&self.observed).enumerate() {
            for id in ScreenId::ALL {
                let i = id.index();
                let res = screen_residuals(&geometry, id, &obs[i], r, t)
                    .map_err(|e| LmError::Model(e.to_string()))?;
                for (j, v) in res.iter().enumerate() {
                    out[12 * k + 4 * i + j] = *v;
                }
            }
        }
        Ok(())
    }
}

/// Fits l_x, l_y, l_z, the beam axis tips and the fan rolls to stations of
/// known pose, starting from (and otherwise keeping) the believed rig.
pub fn calibrate_rig(
    believed: &LaserCrossRig,
    stations: &[KnownPoseStation],
    noise: &CrossNoise,
) -> Result<RigCalibration, LaserCrossError> {
    // 15 constants from 12 residuals per station; in practice the sweeps
    // need both translations (tips) and rotations (l_i) about every axis.
    if stations.len() < 6 {
        return Err(LaserCrossError::Calibration(format!(
            "{} stations are too few (at least 6: translations and rotations about every axis)",
            stations.len()
        )));
    }
    let geometry = believed.geometry()?;
    let mut poses = Vec::with_capacity(stations.len());
    let mut observed = Vec::with_capacity(stations.len());
    for (k, s) in stations.iter().enumerate() {
        let r = *s.meas_from_fixture.rotation.to_rotation_matrix().matrix();
        let t = s.meas_from_fixture.translation.vector;
        if !(r.iter().chain(t.iter()).all(|v| v.is_finite())) {
            return Err(LaserCrossError::Calibration(format!(
                "station {k}: the pose is not finite"
            )));
        }
        // The known pose must put every cross on its screen.
        for id in ScreenId::ALL {
            screen_cross_unchecked(&geometry, id, &r, &t)
                .map_err(|e| LaserCrossError::Calibration(format!("station {k}: {e}")))?;
        }
        let w = weighted_crosses(believed, &s.crosses, noise)
            .map_err(|e| LaserCrossError::Calibration(format!("station {k}: {e}")))?;
        poses.push((r, t));
        observed.push(w);
    }
    let problem = ConstantsProblem {
        believed,
        poses,
        observed,
    };
    let report = minimize(&problem, &constants_of(believed), &LmOptions::default())
        .map_err(|e| LaserCrossError::Calibration(e.to_string()))?;
    let condition = equilibrated_condition(&report.jacobian);
    if condition.is_nan() || condition > 1e12 {
        return Err(LaserCrossError::Calibration(format!(
            "the stations do not determine the constants (condition number {condition:.3e}): \
             sweep translations and rotations about all three axes"
        )));
    }
    let sd = report
        .standard_deviations(None)
        .ok_or_else(|| LaserCrossError::Calibration("no residual degrees of freedom".into()))?;
    let c = &report.params;
    let pair = |v: &DVector<f64>, start: usize| {
        [0, 1, 2].map(|i| [v[start + 2 * i], v[start + 1 + 2 * i]])
    };
    let rig = rig_with(believed, c);
    rig.geometry()?;
    Ok(RigCalibration {
        rig,
        distances_mm: [c[0], c[1], c[2]],
        distance_sigma_mm: [sd[0], sd[1], sd[2]],
        beam_axis_tilt_deg: pair(c, 3),
        beam_axis_tilt_sigma_deg: pair(&sd, 3),
        fan_roll_deg: pair(c, 9),
        fan_roll_sigma_deg: pair(&sd, 9),
        rms_residual_sigma: report.rms(),
        condition_number: condition,
        stations: stations.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use crate::pipeline::lasercross::forward::screen_crosses;
    use nalgebra::Vector3;

    fn true_rig() -> LaserCrossRig {
        let mut rig = LaserCrossRig::default_rig();
        rig.screens[0].distance_mm = 300.7;
        rig.screens[1].distance_mm = 299.4;
        rig.screens[2].distance_mm = 300.5;
        rig.beams[0].axis_tilt_deg = [0.02, -0.03];
        rig.beams[1].axis_tilt_deg = [-0.025, 0.015];
        rig.beams[2].axis_tilt_deg = [0.03, 0.02];
        rig.beams[1].h_fan_roll_deg = 0.04;
        rig.beams[2].v_fan_roll_deg = -0.03;
        rig
    }

    fn stations(truth: &LaserCrossRig) -> Vec<KnownPoseStation> {
        let g = truth.geometry().unwrap();
        let mut poses = Vec::new();
        for axis in 0..3 {
            for k in 0..=7 {
                let mut t = Vector3::zeros();
                t[axis] = -35.0 + 10.0 * k as f64;
                poses.push(pose_from_xyz_abc(t, Vector3::zeros()));
            }
            for k in -5..=5 {
                let mut e = Vector3::zeros();
                e[axis] = k as f64;
                poses.push(pose_from_xyz_abc(Vector3::zeros(), e));
            }
        }
        poses
            .into_iter()
            .map(|pose| {
                let c = screen_crosses(&g, &pose).unwrap();
                let crosses = ScreenId::ALL.map(|id| {
                    Some(
                        truth.screens[id.index()]
                            .image_from_screen
                            .image_cross_from_screen(id, &c[id.index()])
                            .unwrap(),
                    )
                });
                KnownPoseStation {
                    meas_from_fixture: pose,
                    crosses,
                }
            })
            .collect()
    }

    #[test]
    fn exact_stations_recover_the_constants_exactly() {
        let truth = true_rig();
        let cal = calibrate_rig(
            &LaserCrossRig::default_rig(),
            &stations(&truth),
            &CrossNoise::default(),
        )
        .unwrap();
        for i in 0..3 {
            assert!(
                (cal.distances_mm[i] - truth.screens[i].distance_mm).abs() < 1e-8,
                "{:?}",
                cal.distances_mm
            );
            for j in 0..2 {
                assert!(
                    (cal.beam_axis_tilt_deg[i][j] - truth.beams[i].axis_tilt_deg[j]).abs() < 1e-9
                );
            }
            assert!((cal.fan_roll_deg[i][0] - truth.beams[i].h_fan_roll_deg).abs() < 1e-9);
            assert!((cal.fan_roll_deg[i][1] - truth.beams[i].v_fan_roll_deg).abs() < 1e-9);
        }
        assert!(cal.condition_number < 1e8, "{}", cal.condition_number);
    }

    #[test]
    fn too_few_or_one_sided_stations_are_refused() {
        let truth = true_rig();
        let all = stations(&truth);
        assert!(calibrate_rig(&truth, &all[..3], &CrossNoise::default())
            .unwrap_err()
            .to_string()
            .contains("too few"));
        // The same pose over and over: each hit fixes only l_i tan(tip).
        let same = vec![all[3].clone(); 8];
        let err = calibrate_rig(&truth, &same, &CrossNoise::default()).unwrap_err();
        assert!(err.to_string().contains("do not determine"), "{err}");
        let mut missing = all.clone();
        missing[4].crosses[2] = None;
        let err = calibrate_rig(&truth, &missing, &CrossNoise::default()).unwrap_err();
        assert!(
            err.to_string().contains("station 4") && err.to_string().contains("q (Z beam)"),
            "{err}"
        );
    }
}
