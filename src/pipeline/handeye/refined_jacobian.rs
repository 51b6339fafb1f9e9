//! The analytic Jacobian of [`super::refined`]'s station residual with
//! respect to the SE(3) × SE(3) step of X and Y.
//!
//! # Notation
//!
//! A = robot_i = (R_A, t_A), M = meas_i = (R_M, t_M), X = (R_X, t_X),
//! Y = (R_Y, t_Y), the prediction P = Y A X with
//!
//! R_P = R_Y R_A R_X,  t_P = R_Y (R_A t_X + t_A) + t_Y.
//!
//! The step δ = (δt_X, δφ_X, δt_Y, δφ_Y) acts as t ← t + δt,
//! R ← exp([δφ]×) R (the retraction of `refined`). [v]× is the cross-product
//! matrix, and J_r⁻¹ the inverse right Jacobian of SO(3), for which
//! log(exp(φ) exp(δ)) = φ + J_r⁻¹(φ) δ + O(|δ|²) (Barfoot, "State Estimation
//! for Robotics", 2017, eq. 7.76–7.77; Chirikjian 2011, §10.6):
//!
//! J_r⁻¹(φ) = I + ½ [φ]× + (1/θ² − (1 + cos θ) / (2 θ sin θ)) [φ]×²,  θ = |φ|
//!
//! (the last coefficient tends to 1/12 as θ → 0).
//!
//! Two facts do all the work: R exp([δ]×) Rᵀ = exp([Rδ]×), and to first
//! order exp([δ]×) v = v + δ × v = v − [v]× δ.
//!
//! # Measurement frame
//!
//! r_t = t_M − t_P,  r_r = log(R_M R_Pᵀ) =: e.
//!
//! - δt_X moves t_P by R_Y R_A δt_X: ∂r_t/∂δt_X = −R_Y R_A.
//! - δφ_X: R_P → R_Y R_A exp([δφ_X]×) R_X = exp([ω]×) R_P with
//!   ω = R_Y R_A δφ_X; t_P does not change. Then R_M R_Pᵀ → exp([e]×)
//!   exp(−[ω]×), so ∂r_r/∂δφ_X = −J_r⁻¹(e) R_Y R_A, ∂r_t/∂δφ_X = 0.
//! - δt_Y: ∂r_t/∂δt_Y = −I.
//! - δφ_Y: R_P → exp([δφ_Y]×) R_P and t_P − t_Y = q → exp([δφ_Y]×) q, so
//!   ∂r_t/∂δφ_Y = +[q]× (q = t_P − t_Y) and ∂r_r/∂δφ_Y = −J_r⁻¹(e).
//!
//! # Target frame
//!
//! The inverses are compared: t(P⁻¹) = −R_Pᵀ t_P, so with s = R_Pᵀ t_P
//!
//! r_t = −R_Mᵀ t_M + s,  r_r = log(R_Mᵀ R_P) =: e.
//!
//! - δt_X: s moves by R_Pᵀ R_Y R_A δt_X = R_Xᵀ δt_X: ∂r_t/∂δt_X = R_Xᵀ.
//! - δφ_X (ω as above): s → R_Pᵀ exp(−[ω]×) t_P ≈ s + R_Pᵀ [t_P]× ω
//!   = s + [s]× R_Pᵀ ω, and R_Pᵀ R_Y R_A = R_Xᵀ: ∂r_t/∂δφ_X = [s]× R_Xᵀ.
//!   R_Mᵀ exp([ω]×) R_P = exp([e]×) exp([R_Pᵀ ω]×):
//!   ∂r_r/∂δφ_X = J_r⁻¹(e) R_Xᵀ.
//! - δt_Y: ∂r_t/∂δt_Y = R_Pᵀ.
//! - δφ_Y: s → R_Pᵀ exp(−[δ]×) (exp([δ]×) q + t_Y) ≈ s + R_Pᵀ [t_Y]× δ:
//!   ∂r_t/∂δφ_Y = R_Pᵀ [t_Y]×, and ∂r_r/∂δφ_Y = J_r⁻¹(e) R_Pᵀ.
//!
//! Every other block is zero. One station costs a few 3x3 products where
//! the central differences it replaces evaluated all residuals 24 times.
use nalgebra::{Isometry3, Matrix3, SMatrix, Vector3};

use super::noise_frame::NoiseFrame;
use super::stations::Station;

/// ∂(translation residual; rotation residual)/∂(δt_X, δφ_X, δt_Y, δφ_Y).
pub type StationJacobian = SMatrix<f64, 6, 12>;

/// The cross-product matrix [v]×.
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// J_r⁻¹(φ), the inverse right Jacobian of SO(3) (module documentation).
pub fn inverse_right_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let k = skew(phi);
    // Below 1e-4 rad the series 1/12 + θ²/720 is exact to double precision;
    // the closed form would cancel catastrophically there.
    let c = if theta2 < 1e-8 {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        let theta = theta2.sqrt();
        1.0 / theta2 - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    Matrix3::identity() + 0.5 * k + c * k * k
}

/// The raw (unweighted, unscaled) Jacobian of one station's residual, in
/// the layout of [`StationJacobian`].
pub fn station_jacobian(
    station: &Station,
    x: &Isometry3<f64>,
    y: &Isometry3<f64>,
    frame: NoiseFrame,
) -> StationJacobian {
    let a = &station.base_from_flange;
    let m = &station.meas_from_target;
    let r_x = x.rotation.to_rotation_matrix().into_inner();
    let r_y = y.rotation.to_rotation_matrix().into_inner();
    let r_ya = r_y * a.rotation.to_rotation_matrix().into_inner();
    let q_p = y.rotation * a.rotation * x.rotation;
    let r_p = q_p.to_rotation_matrix().into_inner();
    let t_y = y.translation.vector;
    let t_p = r_y * (a.rotation * x.translation.vector + a.translation.vector) + t_y;
    let mut jac = StationJacobian::zeros();
    let mut put = |row: usize, col: usize, block: &Matrix3<f64>| {
        jac.fixed_view_mut::<3, 3>(row, col).copy_from(block);
    };
    match frame {
        NoiseFrame::Target => {
            let e = (m.rotation.inverse() * q_p).scaled_axis();
            let j_inv = inverse_right_jacobian(&e);
            let r_pt = r_p.transpose();
            let s = r_pt * t_p;
            put(0, 0, &r_x.transpose());
            put(0, 3, &(skew(&s) * r_x.transpose()));
            put(0, 6, &r_pt);
            put(0, 9, &(r_pt * skew(&t_y)));
            put(3, 3, &(j_inv * r_x.transpose()));
            put(3, 9, &(j_inv * r_pt));
        }
        NoiseFrame::Measurement | NoiseFrame::Auto => {
            let e = (m.rotation * q_p.inverse()).scaled_axis();
            let j_inv = inverse_right_jacobian(&e);
            put(0, 0, &(-r_ya));
            put(0, 6, &(-Matrix3::identity()));
            put(0, 9, &skew(&(t_p - t_y)));
            put(3, 3, &(-j_inv * r_ya));
            put(3, 9, &(-j_inv));
        }
    }
    jac
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::handeye::noise_frame::raw_residual as residual;
    use nalgebra::{Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_pose(rng: &mut ChaCha8Rng, angle: f64, reach_mm: f64) -> Isometry3<f64> {
        let axis = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        Isometry3::from_parts(
            Translation3::from(Vector3::from_fn(|_, _| {
                rng.random_range(-reach_mm..reach_mm)
            })),
            UnitQuaternion::from_scaled_axis(axis.normalize() * rng.random_range(-angle..angle)),
        )
    }

    /// Central differences of the residual through the retraction, step h
    /// on parameter j.
    fn numeric(
        s: &Station,
        x: &Isometry3<f64>,
        y: &Isometry3<f64>,
        frame: NoiseFrame,
    ) -> StationJacobian {
        let mut jac = StationJacobian::zeros();
        for j in 0..12 {
            let h = if j % 6 < 3 { 1e-4 } else { 1e-7 };
            let step = |sign: f64| {
                let mut d = [0.0; 12];
                d[j] = sign * h;
                let moved = |p: &Isometry3<f64>, o: usize| {
                    Isometry3::from_parts(
                        Translation3::from(
                            p.translation.vector + Vector3::new(d[o], d[o + 1], d[o + 2]),
                        ),
                        UnitQuaternion::from_scaled_axis(Vector3::new(
                            d[o + 3],
                            d[o + 4],
                            d[o + 5],
                        )) * p.rotation,
                    )
                };
                let (t, r) = residual(s, &moved(x, 0), &moved(y, 6), frame);
                [t.x, t.y, t.z, r.x, r.y, r.z]
            };
            let (plus, minus) = (step(1.0), step(-1.0));
            for k in 0..6 {
                jac[(k, j)] = (plus[k] - minus[k]) / (2.0 * h);
            }
        }
        jac
    }

    #[test]
    fn analytic_jacobian_equals_central_differences() {
        // Poses of robot-cell size (metres, tens of degrees) and residuals
        // from small to 170° (near π the rotation log is steepest). The
        // truncation error of the differences is ~h² |r'''|: with h = 1e-4
        // mm and 1e-7 rad and lever arms of ~5e3 mm it stays below 1e-6 of
        // the entries (which are O(1) for mm/mm and O(1e3) for mm/rad).
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for case in 0..200 {
            let x = random_pose(&mut rng, 1.5, 300.0);
            let y = random_pose(&mut rng, 3.0, 3000.0);
            let robot = random_pose(&mut rng, 3.0, 1500.0);
            // The measurement: the model's prediction, off by a residual of
            // growing size (exact at case 0).
            let off_angle = 3.0 * case as f64 / 200.0;
            let meas =
                random_pose(&mut rng, off_angle.max(1e-12), 1.0 + case as f64) * (y * robot * x);
            let s = Station {
                row: 1,
                base_from_flange: robot,
                meas_from_target: meas,
            };
            for frame in [NoiseFrame::Measurement, NoiseFrame::Target] {
                let a = station_jacobian(&s, &x, &y, frame);
                let n = numeric(&s, &x, &y, frame);
                let scale = a.amax().max(1.0);
                let err = (a - n).amax() / scale;
                worst = worst.max(err);
                assert!(err < 1e-6, "case {case} {frame:?}: {err:e}\n{a}\n{n}");
            }
        }
        println!("analytic vs central-difference Jacobian: worst relative {worst:e}");
    }

    #[test]
    fn inverse_right_jacobian_inverts_the_right_jacobian() {
        // J_r(φ) = I − (1 − cos θ)/θ² [φ]× + (θ − sin θ)/θ³ [φ]×² (Barfoot
        // eq. 7.77); J_r J_r⁻¹ = I at small, moderate and large angles.
        for phi in [
            Vector3::new(1e-5, 3e-5, -2e-5),
            Vector3::new(0.3, -0.2, 0.1),
            Vector3::new(1.0, 2.0, -0.5),
        ] {
            let theta = phi.norm();
            let k = skew(&phi);
            let j_r = Matrix3::identity() - (1.0 - theta.cos()) / theta.powi(2) * k
                + (theta - theta.sin()) / theta.powi(3) * k * k;
            let err = (j_r * inverse_right_jacobian(&phi) - Matrix3::identity()).amax();
            assert!(err < 1e-9, "{phi}: {err:e}");
        }
    }
}
