//! Poses as parameter blocks of a least-squares problem: six numbers
//! (rotation vector ω, translation t) at an offset of the parameter vector,
//! updated on SO(3) by left multiplication, R ← exp(\[δ\]×) R(ω), so that the
//! Jacobian with respect to δ at δ = 0 is simply −[R X]× for a rotated
//! point R X (no derivative of the exponential map is needed). Shared by
//! `calibration.rs` and `stereo_calibration.rs`.

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};

/// The pose stored as (rotation vector, translation) at `p[o..o + 6]`.
pub fn pose_from_params(p: &DVector<f64>, o: usize) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[o + 3], p[o + 4], p[o + 5]),
        UnitQuaternion::from_scaled_axis(Vector3::new(p[o], p[o + 1], p[o + 2])),
    )
}

/// The SO(3) update of a rotation vector stored at `p[o..o + 3]`:
/// R ← exp(\[δ\]×) R, written into `out` (which holds `p + delta`).
pub fn retract_rotation(out: &mut DVector<f64>, p: &DVector<f64>, delta: &DVector<f64>, o: usize) {
    let old = UnitQuaternion::from_scaled_axis(Vector3::new(p[o], p[o + 1], p[o + 2]));
    let step = UnitQuaternion::from_scaled_axis(Vector3::new(delta[o], delta[o + 1], delta[o + 2]));
    out.fixed_rows_mut::<3>(o)
        .copy_from(&(step * old).scaled_axis());
}
