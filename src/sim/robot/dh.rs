//! Denavit–Hartenberg kinematics of a 6R arm: forward kinematics, the
//! geometric Jacobian and a numerical inverse.
//!
//! # Model (standard DH, Denavit & Hartenberg 1955; Craig uses modified DH)
//!
//! Joint i contributes `T_{i−1←i} = Rz(θ_i + θ0_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)`
//! (θ0_i the zero offset), and the flange pose is
//! `base_from_flange = T_{0←1} · … · T_{5←6}`. Rz and Tz commute, so each
//! factor is the isometry ([Rz(θ)], (0, 0, d)) · ([Rx(α)], (a, 0, 0)).
//!
//! # Jacobian
//!
//! For revolute joint i with axis z_{i−1} through origin o_{i−1} (both in
//! the base frame), the flange twist column is
//! J_i = [z_{i−1} × (o_6 − o_{i−1}); z_{i−1}] (linear mm/rad; angular).
//!
//! # Inverse kinematics
//!
//! Damped least squares (Levenberg–Marquardt, Wampler 1986 / Nakamura):
//! with the error e = [p_target − p; log(R_target Rᵀ)] (the rotation error
//! as a base-frame rotation vector, which is what the angular rows of J
//! produce), iterate Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ W e, W weighting rotation by
//! [`ROTATION_WEIGHT_MM_PER_RAD`] so that millimetres and radians are
//! commensurate. It converges quadratically near a solution; λ is adapted
//! (halved on success, grown on failure), which keeps it stable near
//! singularities. The solution found is the branch nearest the start
//! joints, which is what a controller moving continuously does. Joint
//! limits are enforced after convergence (angles are first brought into
//! the limits by ±2π where that is possible).

use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::devices::RobotError;

/// Scale of rotation errors against position errors in the inverse
/// kinematics (mm per rad): one milliradian weighs like one millimetre.
pub const ROTATION_WEIGHT_MM_PER_RAD: f64 = 1000.0;

/// Position tolerance of the inverse kinematics (mm).
pub const IK_POSITION_TOLERANCE_MM: f64 = 1e-9;

/// Rotation tolerance of the inverse kinematics (rad).
pub const IK_ROTATION_TOLERANCE_RAD: f64 = 1e-12;

/// One revolute joint in standard DH parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DhJoint {
    /// Joint angle at zero command, θ0 (rad).
    pub theta_offset_rad: f64,
    /// Offset along the previous z, d (mm).
    pub d_mm: f64,
    /// Length along the common normal, a (mm).
    pub a_mm: f64,
    /// Twist about the common normal, α (rad).
    pub alpha_rad: f64,
    /// Lower joint limit (rad).
    pub min_rad: f64,
    /// Upper joint limit (rad).
    pub max_rad: f64,
}

/// Joint angles of a 6R arm (rad).
pub type Joints = [f64; 6];

/// A 6R arm's DH model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DhModel {
    /// The six joints, base to flange.
    pub joints: [DhJoint; 6],
}

impl DhModel {
    /// The pose of every joint frame in the base frame: `frames[0]` is the
    /// base (identity), `frames[6]` the flange.
    pub fn frames(&self, q: &Joints) -> [Isometry3<f64>; 7] {
        let mut frames = [Isometry3::identity(); 7];
        for (i, j) in self.joints.iter().enumerate() {
            let rz = Isometry3::from_parts(
                Translation3::new(0.0, 0.0, j.d_mm),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i] + j.theta_offset_rad),
            );
            let rx = Isometry3::from_parts(
                Translation3::new(j.a_mm, 0.0, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), j.alpha_rad),
            );
            frames[i + 1] = frames[i] * rz * rx;
        }
        frames
    }

    /// Forward kinematics: `base_from_flange`.
    pub fn forward(&self, q: &Joints) -> Isometry3<f64> {
        self.frames(q)[6]
    }

    /// The geometric Jacobian (rows: linear velocity mm/rad, then angular
    /// velocity, both in the base frame).
    pub fn jacobian(&self, q: &Joints) -> Matrix6<f64> {
        let frames = self.frames(q);
        let o6 = frames[6].translation.vector;
        let mut jac = Matrix6::zeros();
        for (i, frame) in frames.iter().take(6).enumerate() {
            let z = frame.rotation * Vector3::z();
            let o = frame.translation.vector;
            let lin = z.cross(&(o6 - o));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        jac
    }

    /// Whether every joint is within its limits.
    pub fn within_limits(&self, q: &Joints) -> bool {
        self.joints
            .iter()
            .zip(q)
            .all(|(j, v)| *v >= j.min_rad && *v <= j.max_rad)
    }

    /// Inverse kinematics from `start`: the joints that put the flange at
    /// `base_from_flange`, on the branch nearest `start`.
    pub fn inverse(
        &self,
        base_from_flange: &Isometry3<f64>,
        start: &Joints,
    ) -> Result<Joints, RobotError> {
        let target = base_from_flange;
        let t = target.translation.vector;
        let unreachable = || RobotError::Unreachable {
            x: t.x,
            y: t.y,
            z: t.z,
        };
        if t.iter().any(|v| !v.is_finite()) || !target.rotation.coords.iter().all(|v| v.is_finite())
        {
            return Err(RobotError::BadCommand(
                "the target pose is not finite".into(),
            ));
        }
        let error = |q: &Joints| -> Vector6<f64> {
            let p = self.forward(q);
            let dp = t - p.translation.vector;
            let dr = (target.rotation * p.rotation.inverse()).scaled_axis();
            Vector6::new(
                dp.x,
                dp.y,
                dp.z,
                ROTATION_WEIGHT_MM_PER_RAD * dr.x,
                ROTATION_WEIGHT_MM_PER_RAD * dr.y,
                ROTATION_WEIGHT_MM_PER_RAD * dr.z,
            )
        };
        let converged = |e: &Vector6<f64>| {
            e.fixed_rows::<3>(0).norm() < IK_POSITION_TOLERANCE_MM
                && e.fixed_rows::<3>(3).norm()
                    < IK_ROTATION_TOLERANCE_RAD * ROTATION_WEIGHT_MM_PER_RAD
        };
        let mut q = *start;
        let mut e = error(&q);
        let mut lambda = 1.0;
        for _ in 0..200 {
            if converged(&e) {
                return self.wrapped_into_limits(q).ok_or(RobotError::OutOfLimits);
            }
            let mut jac = self.jacobian(&q);
            for r in 3..6 {
                for c in 0..6 {
                    jac[(r, c)] *= ROTATION_WEIGHT_MM_PER_RAD;
                }
            }
            let jjt = jac * jac.transpose() + Matrix6::identity() * (lambda * lambda);
            let Some(step) = jjt.cholesky().map(|c| jac.transpose() * c.solve(&e)) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = q;
            for (v, s) in trial.iter_mut().zip(step.iter()) {
                *v += s;
            }
            let e_trial = error(&trial);
            if e_trial.norm() < e.norm() {
                q = trial;
                e = e_trial;
                lambda = (lambda * 0.3).max(1e-9);
            } else {
                lambda *= 10.0;
                if lambda > 1e9 {
                    break;
                }
            }
        }
        Err(unreachable())
    }

    /// The joints brought into the limits by whole turns, if possible.
    fn wrapped_into_limits(&self, mut q: Joints) -> Option<Joints> {
        let turn = std::f64::consts::TAU;
        for (v, j) in q.iter_mut().zip(&self.joints) {
            while *v > j.max_rad && *v - turn >= j.min_rad {
                *v -= turn;
            }
            while *v < j.min_rad && *v + turn <= j.max_rad {
                *v += turn;
            }
        }
        self.within_limits(&q).then_some(q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::robot::models::{irb2600, ur5e};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn irb2600_zero_pose_matches_the_product_drawing() {
        // At zero the upper arm is vertical and the forearm horizontal:
        // flange at x = 150 + 795 + 85, z = 445 + 700 + 115, pointing +x.
        let m = irb2600().model;
        let p = m.forward(&[0.0; 6]);
        let t = p.translation.vector;
        assert!((t - Vector3::new(1030.0, 0.0, 1260.0)).norm() < 1e-9, "{t}");
        let z = p.rotation * Vector3::z();
        assert!((z - Vector3::x()).norm() < 1e-12, "{z}");
    }

    #[test]
    fn ur5e_zero_pose_matches_the_published_parameters() {
        // UR zero: arm stretched along −x, x = −(425 + 392.2),
        // y = −(133.3 + 99.6), z = 162.5 − 99.7.
        let p = ur5e().model.forward(&[0.0; 6]);
        let t = p.translation.vector;
        assert!(
            (t - Vector3::new(-817.2, -232.9, 62.8)).norm() < 1e-9,
            "{t}"
        );
    }

    #[test]
    fn jacobian_equals_finite_differences() {
        let m = irb2600().model;
        let q = [0.3, -0.2, 0.4, 0.5, 1.1, -0.7];
        let jac = m.jacobian(&q);
        let h = 1e-7;
        for i in 0..6 {
            let mut qp = q;
            qp[i] += h;
            let (a, b) = (m.forward(&q), m.forward(&qp));
            let dp = (b.translation.vector - a.translation.vector) / h;
            let dr = (b.rotation * a.rotation.inverse()).scaled_axis() / h;
            // Central-difference-free: truncation error ~ h · |∂²p| ≈ 1e-7 · 1e3 mm.
            assert!(
                (dp - jac.fixed_view::<3, 1>(0, i)).norm() < 1e-3,
                "joint {i}"
            );
            assert!(
                (dr - jac.fixed_view::<3, 1>(3, i)).norm() < 1e-6,
                "joint {i}"
            );
        }
    }

    #[test]
    fn inverse_recovers_random_reachable_poses() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for spec in [irb2600(), ur5e()] {
            for _ in 0..100 {
                // A pose from joints near home, then IK from home.
                let mut q = spec.home_joints_rad;
                for v in q.iter_mut() {
                    *v += rng.random_range(-0.4..0.4);
                }
                let target = spec.model.forward(&q);
                let got = spec.model.inverse(&target, &spec.home_joints_rad).unwrap();
                let back = spec.model.forward(&got);
                let dp = (back.translation.vector - target.translation.vector).norm();
                assert!(dp < 1e-8, "{}: {dp} mm", spec.name);
                assert!(back.rotation.angle_to(&target.rotation) < 1e-11);
            }
        }
    }

    #[test]
    fn unreachable_and_bad_targets_are_refused() {
        let spec = irb2600();
        let far = Isometry3::translation(5000.0, 0.0, 0.0);
        assert!(matches!(
            spec.model.inverse(&far, &spec.home_joints_rad),
            Err(RobotError::Unreachable { .. })
        ));
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            spec.model.inverse(&nan, &spec.home_joints_rad),
            Err(RobotError::BadCommand(_))
        ));
    }
}
