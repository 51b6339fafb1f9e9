//! The seed's redundant translation estimates (its "means for
//! verification"), kept as a consistency residual of the exact inverse.
//!
//! Each translation component is seen by two screens (x by p and q, y by k
//! and q, z by k and p). As in the seed, the rotation is read off the line
//! tilts alone (a 3-parameter fit to the six tilts, which do not depend on
//! the translation); then the hit on screen i alone gives t = h_i − s_i R d_i
//! (s_i from the fitted pose); the difference of the two estimates of each
//! component of Δt is reported. It is zero to noise level on a correctly
//! described rig and grows with the rig errors (wrong l_i, beam
//! misalignment), which makes it the consistency check the seed intends.
//!
//! Why not use the full fit's rotation: the six hit coordinates determine
//! the six pose components by themselves (the tilts are ten times weaker),
//! so the full fit makes the hits agree almost whatever the rig error, and
//! the pairs would agree by construction. The price of the tilt rotation
//! is noise: each estimate carries l σ_tilt (≈ 10 µm at 300 mm and
//! 0.002°), so the check resolves rig errors of tens of µm, not single µm;
//! the full fit's whitened residuals (`*_residual_sigma`) are the sharper
//! test.

use nalgebra::{DVector, Rotation3, Vector3, Vector6};

use super::rig::RigGeometry;
use super::weighted_cross::{lm_options, screen_residuals, WeightedCross};
use super::{LaserCrossError, ScreenId};
use crate::pipeline::levenberg_marquardt::{minimize, LeastSquaresProblem, LmError};

struct TiltProblem<'a> {
    geometry: &'a RigGeometry,
    observed: &'a [WeightedCross; 3],
}

impl LeastSquaresProblem for TiltProblem<'_> {
    fn parameter_count(&self) -> usize {
        3
    }
    fn residual_count(&self) -> usize {
        6
    }
    fn residuals(&self, params: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        // The line directions n × R m do not depend on the translation.
        let r = *Rotation3::from_euler_angles(params[0], params[1], params[2]).matrix();
        for id in ScreenId::ALL {
            let i = id.index();
            let res = screen_residuals(self.geometry, id, &self.observed[i], &r, &Vector3::zeros())
                .map_err(|e| LmError::Model(e.to_string()))?;
            out[2 * i] = res[2];
            out[2 * i + 1] = res[3];
        }
        Ok(())
    }
}

/// The rotation (Euler rad) that best explains the six line tilts alone,
/// as the seed reads the angles off the crosses.
pub fn rotation_from_tilts(
    geometry: &RigGeometry,
    observed: &[WeightedCross; 3],
    start_rad: &Vector3<f64>,
) -> Result<Vector3<f64>, LaserCrossError> {
    let report = minimize(
        &TiltProblem { geometry, observed },
        &DVector::from_column_slice(start_rad.as_slice()),
        &lm_options(),
    )
    .map_err(|e| {
        LaserCrossError::PoseOutOfRange(format!("no rotation explains the line tilts ({e})"))
    })?;
    Ok(Vector3::new(
        report.params[0],
        report.params[1],
        report.params[2],
    ))
}

/// The seed's redundant translation estimates: the rotation from the line
/// tilts alone, then the translation from each screen's hit alone,
/// t = h − s R d with the lever s from the fitted pose (see the module
/// doc): `[x from p, x from q], [y from k, y from q], [z from k, z from p]`
/// (mm).
pub fn redundant_translations(
    geometry: &RigGeometry,
    observed: &[WeightedCross; 3],
    params: &Vector6<f64>,
) -> Result<[[f64; 2]; 3], LaserCrossError> {
    let euler = rotation_from_tilts(
        geometry,
        observed,
        &Vector3::new(params[3], params[4], params[5]),
    )?;
    let r = *Rotation3::from_euler_angles(euler.x, euler.y, euler.z).matrix();
    let t = Vector3::new(params[0], params[1], params[2]);
    let from_screen = |i: usize| {
        let s = &geometry.screens[i];
        let c = observed[i].cross.center_mm;
        let hit = s.origin + s.u * c[0] + s.v * c[1];
        let d = r * geometry.beams[i].direction;
        let lever = s.normal.dot(&(s.origin - t)) / s.normal.dot(&d);
        hit - d * lever
    };
    let (k, p, q) = (from_screen(0), from_screen(1), from_screen(2));
    Ok([[p.x, q.x], [k.y, q.y], [k.z, p.z]])
}

/// Which screens give the two estimates of x, y, z.
pub const REDUNDANT_SCREENS: [[ScreenId; 2]; 3] = [
    [ScreenId::P, ScreenId::Q],
    [ScreenId::K, ScreenId::Q],
    [ScreenId::K, ScreenId::P],
];

/// The two estimates of one translation component of the deviation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RedundantTranslation {
    /// The screens giving the two estimates.
    pub screens: [ScreenId; 2],
    /// The two estimates (mm).
    pub estimates_mm: [f64; 2],
    /// Their difference, first minus second (mm): the consistency residual.
    pub difference_mm: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use crate::pipeline::lasercross::forward::screen_crosses;
    use crate::pipeline::lasercross::rig::LaserCrossRig;

    #[test]
    fn exact_crosses_give_agreeing_pairs_and_a_wrong_distance_does_not() {
        let truth = LaserCrossRig::default_rig();
        let g = truth.geometry().unwrap();
        let t = Vector3::new(20.0, -10.0, 5.0);
        let e = Vector3::new(2.0f64, 1.0, -3.0);
        let crosses = screen_crosses(&g, &pose_from_xyz_abc(t, e)).unwrap();
        let w = crosses.map(|c| WeightedCross::isotropic(c, 1e-3, 1e-4));
        let params = Vector6::new(
            t.x,
            t.y,
            t.z,
            e.x.to_radians(),
            e.y.to_radians(),
            e.z.to_radians(),
        );
        let pairs = redundant_translations(&g, &w, &params).unwrap();
        for (k, pair) in pairs.iter().enumerate() {
            assert!(
                (pair[0] - t[k]).abs() < 1e-9 && (pair[1] - t[k]).abs() < 1e-9,
                "{k}: {pair:?}"
            );
        }
        // Screen k believed 1 mm nearer: its estimates of y and z move by
        // about 1 mm · tan(angle) (γ = −3°: 52 µm in y), screen q's do not.
        let mut wrong = truth.clone();
        wrong.screens[0].distance_mm = 299.0;
        let pairs = redundant_translations(&wrong.geometry().unwrap(), &w, &params).unwrap();
        let dy = pairs[1][0] - pairs[1][1];
        assert!(
            (dy.abs() - 1.0 * 3f64.to_radians().tan()).abs() < 5e-3,
            "{dy}"
        );
    }
}
