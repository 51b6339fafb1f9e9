//! The block-arrow normal equations of [`super::eiv`]: one station's
//! whitened residual and Jacobian, the elimination of its true robot pose
//! (Schur complement), and the blocks of the inverse that give the
//! covariance of X and Y and the leverages of every observation.
//!
//! # One station
//!
//! The unknowns are θ = (X, Y) (12, the step of [`super::refined`]:
//! t ← t + δt, R ← exp(δφ) R) and u_i = the true robot pose T_i (6, the
//! same step in the base frame). Station i observes 12 numbers, in row
//! groups of three (the variance components of [`super::eiv_variance`]):
//!
//! ```text
//! rows 0..3   robot translation    t_A − t_T                 / σ_at
//! rows 3..6   robot rotation       log(R_A R_Tᵀ)             / σ_ar
//! rows 6..9   meas translation  ┐  raw_residual(M, Y T X)    / σ_mt
//! rows 9..12  meas rotation     ┘  (measurement or target frame) / σ_mr
//! ```
//!
//! each times √w_i (Huber weight). Jacobians: the robot rows depend on
//! u_i only, ∂/∂(δt, δφ) = diag(−I, −J_r⁻¹(e_A)) (log(exp(e) exp(−δ)) =
//! e − J_r⁻¹(e) δ, [`super::refined_jacobian`]). The measured rows depend
//! on θ through [`station_jacobian`] with the robot pose T_i, and on u_i
//! through the same Jacobian's Y columns: a step (δt, δφ) of T_i moves
//! Y T X exactly as the Y step (R_Y δt + R_Y [t_T]× δφ, R_Y δφ) does (to
//! first order, from exp([R_Y δφ]×) R_Y = R_Y exp([δφ]×)), so
//! ∂r_m/∂u_i = J_m,Y · K_i with K_i = [[R_Y, R_Y [t_T]×], [0, R_Y]].
//!
//! # Elimination
//!
//! With J_i = [J_θ,i  J_u,i] the normal matrix is block-arrow shaped:
//! a 12x12 θθ block, a 6x6 diagonal block per station and the 12x6
//! couplings. Eliminating every u_i (Triggs et al., "Bundle adjustment —
//! a modern synthesis", 2000, §6.1) leaves
//!
//! S = H_θθ − Σ H_θu,i H_uu,i⁻¹ H_uθ,i,   S δθ = −(g_θ − Σ H_θu,i H_uu,i⁻¹ g_u,i),
//!
//! and δu_i = −H_uu,i⁻¹ (g_u,i + H_uθ,i δθ): O(n) per iteration. Damping
//! (Marquardt, λ diag) is added to every diagonal block before
//! elimination, which is the damped full system exactly.
//!
//! # Inverse blocks
//!
//! With C = S⁻¹ and M_i = H_uu,i⁻¹ the inverse of the full normal matrix
//! has θθ block C (the covariance of X and Y, the residuals being
//! whitened by the noise's own σ), θu block −C (M_i H_uθ,i)ᵀ and uu
//! block M_i + M_i H_uθ,i C (M_i H_uθ,i)ᵀ. The station's block of the hat
//! matrix J (JᵀJ)⁻¹ Jᵀ is then G_i C G_iᵀ + J_u,i M_i J_u,iᵀ with
//! G_i = J_θ,i − J_u,i M_i H_uθ,i, which is what the variance components
//! need.
use nalgebra::{Isometry3, Matrix3, Matrix6, SMatrix, SVector, Translation3, UnitQuaternion};
use nalgebra::{Vector3, Vector6};

use super::noise_frame::{raw_residual, NoiseFrame};
use super::refined_jacobian::{inverse_right_jacobian, station_jacobian};
use super::stations::Station;

/// A 12-vector (one station's observations, or θ).
pub type Vector12 = SVector<f64, 12>;
/// A 12x12 matrix.
pub type Matrix12 = SMatrix<f64, 12, 12>;

/// One station's whitened, weighted residual and Jacobian blocks.
#[derive(Debug, Clone, Copy)]
pub struct StationBlocks {
    /// The 12 whitened residuals (module documentation for the rows).
    pub residual: Vector12,
    /// ∂(measured rows)/∂θ; the robot rows do not depend on θ.
    pub jac_theta: SMatrix<f64, 6, 12>,
    /// ∂(all 12 rows)/∂u_i.
    pub jac_pose: SMatrix<f64, 12, 6>,
}

/// The cross-product matrix [v]×.
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The four raw residual groups of a station for the true robot pose
/// `pose` (mm, rad): robot translation, robot rotation, measured
/// translation, measured rotation.
pub fn raw_groups(
    s: &Station,
    pose: &Isometry3<f64>,
    x: &Isometry3<f64>,
    y: &Isometry3<f64>,
    frame: NoiseFrame,
) -> [Vector3<f64>; 4] {
    let a = &s.base_from_flange;
    let at = a.translation.vector - pose.translation.vector;
    let ar = (a.rotation * pose.rotation.inverse()).scaled_axis();
    let (mt, mr) = raw_residual(&with_pose(s, pose), x, y, frame);
    [at, ar, mt, mr]
}

/// The station with its robot pose replaced by `pose`.
fn with_pose(s: &Station, pose: &Isometry3<f64>) -> Station {
    Station {
        row: s.row,
        base_from_flange: *pose,
        meas_from_target: s.meas_from_target,
    }
}

/// The whitened squared residual of a station, Σ r², without weight.
pub fn whitened_norm_squared(groups: &[Vector3<f64>; 4], inv_sigma: &[f64; 4]) -> f64 {
    groups
        .iter()
        .zip(inv_sigma)
        .map(|(g, s)| (g * *s).norm_squared())
        .sum()
}

/// Linearises station `s` at (X, Y, T) with the whitening `inv_sigma`
/// (1/σ per group) and the Huber weight's square root `sqrt_w`.
pub fn linearize(
    s: &Station,
    pose: &Isometry3<f64>,
    x: &Isometry3<f64>,
    y: &Isometry3<f64>,
    frame: NoiseFrame,
    inv_sigma: &[f64; 4],
    sqrt_w: f64,
) -> StationBlocks {
    let groups = raw_groups(s, pose, x, y, frame);
    let scale: [f64; 4] = inv_sigma.map(|v| v * sqrt_w);
    let mut residual = Vector12::zeros();
    for (k, g) in groups.iter().enumerate() {
        residual
            .fixed_rows_mut::<3>(3 * k)
            .copy_from(&(g * scale[k]));
    }
    let jm = station_jacobian(&with_pose(s, pose), x, y, frame);
    let r_y = y.rotation.to_rotation_matrix().into_inner();
    let mut k_pose = Matrix6::zeros();
    k_pose.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_y);
    k_pose
        .fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(r_y * skew(&pose.translation.vector)));
    k_pose.fixed_view_mut::<3, 3>(3, 3).copy_from(&r_y);
    let jm_pose: SMatrix<f64, 6, 6> = jm.fixed_columns::<6>(6) * k_pose;
    let mut jac_pose = SMatrix::<f64, 12, 6>::zeros();
    jac_pose
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-Matrix3::identity() * scale[0]));
    jac_pose
        .fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(-inverse_right_jacobian(&groups[1]) * scale[1]));
    jac_pose
        .fixed_view_mut::<3, 6>(6, 0)
        .copy_from(&(jm_pose.fixed_rows::<3>(0) * scale[2]));
    jac_pose
        .fixed_view_mut::<3, 6>(9, 0)
        .copy_from(&(jm_pose.fixed_rows::<3>(3) * scale[3]));
    let mut jac_theta = SMatrix::<f64, 6, 12>::zeros();
    jac_theta
        .fixed_rows_mut::<3>(0)
        .copy_from(&(jm.fixed_rows::<3>(0) * scale[2]));
    jac_theta
        .fixed_rows_mut::<3>(3)
        .copy_from(&(jm.fixed_rows::<3>(3) * scale[3]));
    StationBlocks {
        residual,
        jac_theta,
        jac_pose,
    }
}

/// The full 12x12 Jacobian of a station's rows with respect to θ (the
/// robot rows zero).
fn full_theta(b: &StationBlocks) -> Matrix12 {
    let mut j = Matrix12::zeros();
    j.fixed_rows_mut::<6>(6).copy_from(&b.jac_theta);
    j
}

/// The eliminated normal equations at one linearisation.
#[derive(Debug, Clone)]
pub struct Reduced {
    /// The Schur complement S (damped as asked).
    pub schur: Matrix12,
    /// The reduced gradient g_θ − Σ H_θu M g_u.
    pub gradient: Vector12,
    /// The full gradient's θ part g_θ.
    gradient_theta: Vector12,
    /// Per station: M_i H_uθ,i, M_i g_u,i and g_u,i.
    stations: Vec<(SMatrix<f64, 6, 12>, Vector6<f64>, Vector6<f64>)>,
}

/// Adds λ·diag (floored) to a square block: Marquardt's scaling.
fn damp<const N: usize>(m: &mut SMatrix<f64, N, N>, lambda: f64) {
    for k in 0..N {
        m[(k, k)] += lambda * m[(k, k)].max(1e-12);
    }
}

/// Eliminates every station's pose with damping `lambda`; `None` when a
/// block is not positive definite.
pub fn reduce(blocks: &[StationBlocks], lambda: f64) -> Option<Reduced> {
    let mut h_tt = Matrix12::zeros();
    let mut eliminated = Matrix12::zeros();
    let mut gradient = Vector12::zeros();
    let mut gradient_theta = Vector12::zeros();
    let mut stations = Vec::with_capacity(blocks.len());
    for b in blocks {
        let meas_pose = b.jac_pose.fixed_rows::<6>(6);
        let r_meas = b.residual.fixed_rows::<6>(6);
        h_tt += b.jac_theta.transpose() * b.jac_theta;
        gradient_theta += b.jac_theta.transpose() * r_meas;
        let mut h_uu: Matrix6<f64> = b.jac_pose.transpose() * b.jac_pose;
        damp(&mut h_uu, lambda);
        let h_ut: SMatrix<f64, 6, 12> = meas_pose.transpose() * b.jac_theta;
        let g_u: Vector6<f64> = b.jac_pose.transpose() * b.residual;
        let chol = h_uu.cholesky()?;
        let mh = chol.solve(&h_ut);
        let mg = chol.solve(&g_u);
        eliminated += h_ut.transpose() * mh;
        gradient -= h_ut.transpose() * mg;
        stations.push((mh, mg, g_u));
    }
    // Damping belongs to H_θθ before the elimination (the damped full
    // system), not to the Schur complement.
    damp(&mut h_tt, lambda);
    let schur = h_tt - eliminated;
    Some(Reduced {
        schur,
        gradient: gradient + gradient_theta,
        gradient_theta,
        stations,
    })
}

/// The damped Gauss–Newton step: (δθ, δu_i per station).
pub fn step(reduced: &Reduced) -> Option<(Vector12, Vec<Vector6<f64>>)> {
    let d_theta = -reduced.schur.cholesky()?.solve(&reduced.gradient);
    let d_pose = reduced
        .stations
        .iter()
        .map(|(mh, mg, _)| -(mg + mh * d_theta))
        .collect();
    Some((d_theta, d_pose))
}

/// The decrease of ½|r|² the linear model predicts for a step, −½ gᵀδ
/// (exact for the undamped Gauss–Newton step, an upper bound's half for
/// a damped one): below a tolerance the fit has converged without
/// evaluating a trial point.
pub fn predicted_decrease(reduced: &Reduced, d_theta: &Vector12, d_pose: &[Vector6<f64>]) -> f64 {
    let poses: f64 = reduced
        .stations
        .iter()
        .zip(d_pose)
        .map(|((_, _, g_u), d)| g_u.dot(d))
        .sum();
    -0.5 * (reduced.gradient_theta.dot(d_theta) + poses)
}

/// Retracts a pose by a step (δt, δφ): t ← t + δt, R ← exp(δφ) R.
pub fn retract(pose: &Isometry3<f64>, d: &Vector6<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + d.fixed_rows::<3>(0)),
        UnitQuaternion::from_scaled_axis(d.fixed_rows::<3>(3).into_owned()) * pose.rotation,
    )
}

/// C = S⁻¹ of the undamped reduction, the covariance of (X, Y) in the
/// order (δt_X, δφ_X, δt_Y, δφ_Y); `None` when S is singular.
pub fn theta_covariance(reduced: &Reduced) -> Option<Matrix12> {
    let c = reduced.schur.cholesky()?.inverse();
    c.iter().all(|v| v.is_finite()).then_some(c)
}

/// The station's diagonal block of the projector I − J (JᵀJ)⁻¹ Jᵀ
/// (module documentation), from the undamped reduction.
pub fn projector_block(
    b: &StationBlocks,
    reduced_station: usize,
    reduced: &Reduced,
    c: &Matrix12,
) -> Option<Matrix12> {
    let (mh, _, _) = &reduced.stations[reduced_station];
    let h_uu: Matrix6<f64> = b.jac_pose.transpose() * b.jac_pose;
    let m = h_uu.cholesky()?.inverse();
    let g: Matrix12 = full_theta(b) - b.jac_pose * mh;
    let hat = g * c * g.transpose() + b.jac_pose * m * b.jac_pose.transpose();
    Some(Matrix12::identity() - hat)
}
