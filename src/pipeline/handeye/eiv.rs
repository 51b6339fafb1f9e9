//! `eiv`: hand-eye AX = YB as an errors-in-variables maximum-likelihood
//! problem over X, Y and the n true robot poses, with the noise levels
//! estimated from the data (seed 001 §4.1, §4.3; issue 22).
//!
//! # Why
//!
//! [`super::refined`] treats the robot's reported poses as exact and puts
//! all the noise on the measured side. Both are noisy: the controller
//! reports robot_i = T_i ⊕ noise, the measuring system meas_i =
//! (Y T_i X) ⊕ noise, with the true flange pose T_i unknown. Robot
//! rotation noise reaches the measured translation through the lever arm
//! of X and correlates it with the rotation residual; a fit that ignores
//! it weights the stations wrongly and is not efficient.
//!
//! # Model
//!
//! Unknowns θ = (X, Y) and T_1 … T_n (12 + 6n). Noise, Gaussian and
//! independent per station, with four variance components:
//!
//! - robot: t_A = t_T + e_at, R_A = exp([e_ar]×) R_T, e_at ~ N(0, v_at I)
//!   in the base frame (the parent), e_ar ~ N(0, v_ar I) (isotropic, so
//!   the same in the base and the flange frame);
//! - measured: the residual of [`super::noise_frame`] between meas_i and
//!   Y T_i X, e_mt ~ N(0, v_mt I), e_mr ~ N(0, v_mr I), in the frame
//!   `refined`'s likelihood test chooses: [`NoiseFrame::Measurement`]
//!   (translation in the measurement frame, independent of the rotation
//!   noise) or [`NoiseFrame::Target`] (the inverses compared, for a
//!   sensor whose measured pose is an inverse). `Auto` fits both and keeps
//!   the larger likelihood −½ χ² − (3 n / 2) Σ_k ln v_k (inversion keeps
//!   the Haar measure of SE(3), so the two are comparable, as in
//!   `refined`).
//!
//! The negative log-likelihood for given variances is ½ Σ_i |r_i|², r_i
//! the station's 12 whitened residuals ([`super::eiv_blocks`]); it is
//! minimised by Levenberg–Marquardt in which every iteration eliminates
//! the n robot poses (block-arrow normal equations, Schur complement):
//! O(n) per iteration, started from `li` (X, Y) and the reported poses.
//!
//! # Variances, uncertainty, outliers
//!
//! Given variances (the user's, or an instrument's certificate) are used
//! as they are. The others are estimated by REML, alternating a fit with
//! one Fisher-scoring step of the variances ([`super::eiv_variance`],
//! which also says which components the data cannot separate and then
//! uses a fixed 1:1 ratio) until they change by less than 1e-6 relative.
//! The covariance of X and Y is the θθ block of the inverse information
//! matrix, S⁻¹ of the eliminated system at the solution, with the
//! estimated variances (in mm and rad, X in the flange frame, Y in the
//! measurement frame, as [`super::uncertainty`] expects).
//!
//! Robust mode: Huber weights on the station's normalised residual
//! u_i = |r_i| / √6 (|r_i|² is χ² with 12 − 6 = 6 degrees of freedom at
//! the truth), k = 2 as in `refined`, re-computed every round; stations
//! below full weight are left out of the variance estimate so that a gross
//! error cannot inflate the noise it is judged against.
use nalgebra::{DMatrix, Isometry3};

use super::eiv_blocks::{
    linearize, predicted_decrease, projector_block, raw_groups, reduce, retract, step,
    theta_covariance, whitened_norm_squared, StationBlocks,
};
use super::eiv_variance::{
    equalize, floor_of, grouping, report, scoring_step, Grouping, NoiseEstimate, RemlSums,
    MIN_VARIANCE,
};
pub use super::noise_frame::NoiseFrame;
use super::refined::HUBER_K;
use super::stations::Station;
use super::HandEyeError;
use crate::pipeline::robust_stats::mad_sigma_about_zero;

/// Alternations of fit and variance step at most.
const MAX_ROUNDS: usize = 40;
/// LM iterations per fit at most.
const MAX_LM_ITERATIONS: usize = 60;
/// Converged when no Huber weight changes by more than this.
const WEIGHT_TOLERANCE: f64 = 1e-9;
/// Relative (predicted) cost decrease that ends a fit between variance
/// steps, and the last one: ½χ² ≈ 3n at the optimum, so 1e-14 is a
/// parameter change of ~1e-7 σ, small enough that the variance steps are
/// not driven by the fits' own stopping noise.
const ROUND_TOLERANCE: f64 = 1e-14;
const FINAL_TOLERANCE: f64 = 1e-16;
/// Converged when the variances change by less than this (relative).
/// 1e-6: the REML sums carry the leverages 1 − h of nearly exactly
/// fitted rows (a small component's), whose rounding makes the variances
/// jitter at about this level; X and Y move by ~1e-7 of their σ with it.
const VARIANCE_TOLERANCE: f64 = 1e-6;

/// The noise levels the user knows (1σ per axis); `None` = estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EivOptions {
    /// Robot translation noise (mm).
    pub robot_sigma_mm: Option<f64>,
    /// Robot rotation noise (deg).
    pub robot_sigma_deg: Option<f64>,
    /// Measured translation noise (mm).
    pub meas_sigma_mm: Option<f64>,
    /// Measured rotation noise (deg).
    pub meas_sigma_deg: Option<f64>,
}

impl EivOptions {
    /// The given variances (mm², rad²), checked.
    fn given(&self) -> Result<[Option<f64>; 4], HandEyeError> {
        let given = [
            (self.robot_sigma_mm, false, "robot translation"),
            (self.robot_sigma_deg, true, "robot rotation"),
            (self.meas_sigma_mm, false, "measurement translation"),
            (self.meas_sigma_deg, true, "measurement rotation"),
        ];
        let mut out = [None; 4];
        for (k, (s, rotation, which)) in given.into_iter().enumerate() {
            if let Some(s) = s {
                if !(s.is_finite() && s > 0.0) {
                    return Err(HandEyeError::BadNoiseSigma { which, value: s });
                }
                let s = if rotation { s.to_radians() } else { s };
                out[k] = Some((s * s).max(MIN_VARIANCE[k]));
            }
        }
        Ok(out)
    }
}

/// The `eiv` solution.
#[derive(Debug, Clone, PartialEq)]
pub struct EivFit {
    /// X = `flange_from_target`.
    pub flange_from_target: Isometry3<f64>,
    /// Y = `meas_from_base`.
    pub meas_from_base: Isometry3<f64>,
    /// The estimated true robot poses `base_from_flange`, per station.
    pub robot_poses: Vec<Isometry3<f64>>,
    /// 12x12 covariance of (δt_X mm, δφ_X rad, δt_Y mm, δφ_Y rad).
    pub covariance: Option<DMatrix<f64>>,
    /// Final Huber weight of every station (1 = full weight).
    pub weights: Vec<f64>,
    /// The noise components used, estimated or given, with their σ.
    pub noise: NoiseEstimate,
    /// The noise frame used (never `Auto`).
    pub frame: NoiseFrame,
    /// −Σ ρ(r_i) − (3 n / 2) Σ ln v_k over all stations, ρ the Huber
    /// loss in robust mode (½|r|² otherwise).
    pub log_likelihood: f64,
}

/// The state of a fit: X, Y and the true robot poses.
#[derive(Debug, Clone)]
struct State {
    x: Isometry3<f64>,
    y: Isometry3<f64>,
    poses: Vec<Isometry3<f64>>,
}

/// ½ Σ w_i |r_i|².
fn cost(stations: &[Station], st: &State, frame: NoiseFrame, inv: &[f64; 4], w: &[f64]) -> f64 {
    stations
        .iter()
        .zip(&st.poses)
        .zip(w)
        .map(|((s, p), w)| w * whitened_norm_squared(&raw_groups(s, p, &st.x, &st.y, frame), inv))
        .sum::<f64>()
        * 0.5
}

fn linearize_all(
    stations: &[Station],
    st: &State,
    frame: NoiseFrame,
    inv: &[f64; 4],
    w: &[f64],
) -> Vec<StationBlocks> {
    stations
        .iter()
        .zip(&st.poses)
        .zip(w)
        .map(|((s, p), w)| linearize(s, p, &st.x, &st.y, frame, inv, w.sqrt()))
        .collect()
}

/// Levenberg–Marquardt on the block-arrow system (module documentation).
fn least_squares(
    stations: &[Station],
    st: &mut State,
    frame: NoiseFrame,
    inv: &[f64; 4],
    w: &[f64],
    tolerance: f64,
) -> Result<(), HandEyeError> {
    let mut lambda = 1e-6;
    for _ in 0..MAX_LM_ITERATIONS {
        let blocks = linearize_all(stations, st, frame, inv, w);
        let cost0 = 0.5
            * blocks
                .iter()
                .map(|b| b.residual.norm_squared())
                .sum::<f64>();
        if !cost0.is_finite() {
            return Err(HandEyeError::NotFinite);
        }
        let accepted = loop {
            if lambda > 1e12 {
                break None;
            }
            let Some(reduced) = reduce(&blocks, lambda) else {
                lambda *= 10.0;
                continue;
            };
            let Some((d_theta, d_pose)) = step(&reduced) else {
                lambda *= 10.0;
                continue;
            };
            if predicted_decrease(&reduced, &d_theta, &d_pose) <= tolerance * cost0 {
                // At the minimum to the tolerance: no trial point needed
                // (at the floor of double precision every trial would be
                // rejected and λ raised a dozen times, each a full pass).
                break None;
            }
            let trial = State {
                x: retract(&st.x, &d_theta.fixed_rows::<6>(0).into_owned()),
                y: retract(&st.y, &d_theta.fixed_rows::<6>(6).into_owned()),
                poses: st
                    .poses
                    .iter()
                    .zip(&d_pose)
                    .map(|(p, d)| retract(p, d))
                    .collect(),
            };
            let c = cost(stations, &trial, frame, inv, w);
            if c.is_finite() && c <= cost0 {
                lambda = (lambda / 3.0).max(1e-12);
                break Some((trial, c));
            }
            lambda *= 4.0;
        };
        let Some((trial, c)) = accepted else {
            // No step lowers the cost: a minimum to double precision.
            return Ok(());
        };
        *st = trial;
        if cost0 - c <= tolerance * cost0 + 1e-300 {
            return Ok(());
        }
    }
    Ok(())
}

/// Starting variances: the robust spread of the measured residuals at
/// the start, split 1:1 between robot and measurement where not given.
fn initial_variances(
    stations: &[Station],
    st: &State,
    frame: NoiseFrame,
    given: &[Option<f64>; 4],
) -> [f64; 4] {
    let mut t = Vec::with_capacity(3 * stations.len());
    let mut r = Vec::with_capacity(3 * stations.len());
    for (s, p) in stations.iter().zip(&st.poses) {
        let g = raw_groups(s, p, &st.x, &st.y, frame);
        t.extend(g[2].iter());
        r.extend(g[3].iter());
    }
    let mut scratch = Vec::new();
    let total_t = mad_sigma_about_zero(&t, &mut scratch)
        .unwrap_or(0.0)
        .powi(2);
    let total_r = mad_sigma_about_zero(&r, &mut scratch)
        .unwrap_or(0.0)
        .powi(2);
    let mut v = [0.0; 4];
    for (pair, total) in [((0, 2), total_t), ((1, 3), total_r)] {
        let (a, b) = pair;
        match (given[a], given[b]) {
            (Some(ga), Some(gb)) => (v[a], v[b]) = (ga, gb),
            (Some(ga), None) => (v[a], v[b]) = (ga, (total - ga).max(0.1 * total)),
            (None, Some(gb)) => (v[a], v[b]) = ((total - gb).max(0.1 * total), gb),
            (None, None) => (v[a], v[b]) = (0.5 * total, 0.5 * total),
        }
    }
    std::array::from_fn(|k| v[k].max(floor_of(k, &v)))
}

/// The (Huber) log-likelihood of a solution over every station: a frame
/// that fits badly must not win by down-weighting all its stations.
fn log_likelihood(
    stations: &[Station],
    st: &State,
    frame: NoiseFrame,
    v: &[f64; 4],
    robust: bool,
) -> f64 {
    let inv = v.map(|x| 1.0 / x.sqrt());
    let k = HUBER_K * 6f64.sqrt();
    let loss: f64 = stations
        .iter()
        .zip(&st.poses)
        .map(|(s, p)| {
            let r2 = whitened_norm_squared(&raw_groups(s, p, &st.x, &st.y, frame), &inv);
            let r = r2.sqrt();
            if !robust || r <= k {
                0.5 * r2
            } else {
                k * r - 0.5 * k * k
            }
        })
        .sum();
    -loss - 1.5 * stations.len() as f64 * v.iter().map(|x| x.ln()).sum::<f64>()
}

/// Huber weights of the current solution (1 for u ≤ k, k/u above).
fn huber_weights(stations: &[Station], st: &State, frame: NoiseFrame, inv: &[f64; 4]) -> Vec<f64> {
    stations
        .iter()
        .zip(&st.poses)
        .map(|(s, p)| {
            let u =
                (whitened_norm_squared(&raw_groups(s, p, &st.x, &st.y, frame), inv) / 6.0).sqrt();
            if u <= HUBER_K {
                1.0
            } else {
                HUBER_K / u
            }
        })
        .collect()
}

/// The REML sums, the covariance of θ and χ² of the full-weight stations
/// at the current solution.
fn evaluate(
    stations: &[Station],
    st: &State,
    frame: NoiseFrame,
    inv: &[f64; 4],
    w: &[f64],
) -> Result<(RemlSums, DMatrix<f64>, f64, usize), HandEyeError> {
    let blocks = linearize_all(stations, st, frame, inv, w);
    let reduced = reduce(&blocks, 0.0).ok_or(HandEyeError::Singular(
        "eiv: the normal equations of a station are singular",
    ))?;
    let c = theta_covariance(&reduced).ok_or(HandEyeError::Singular(
        "eiv: the information matrix is singular (X and Y not determined, or a noise level estimated as zero)",
    ))?;
    let mut sums = RemlSums::default();
    let mut chi2 = 0.0;
    let mut used = 0;
    for (i, b) in blocks.iter().enumerate() {
        if w[i] < 1.0 {
            continue;
        }
        let p = projector_block(b, i, &reduced, &c).ok_or(HandEyeError::NotFinite)?;
        sums.add(&b.residual, &p);
        chi2 += b.residual.norm_squared();
        used += 1;
    }
    Ok((sums, DMatrix::from_fn(12, 12, |i, j| c[(i, j)]), chi2, used))
}

/// Fits X, Y and the true robot poses from a start (usually `li`), with a
/// Huber loss if `robust`, in the noise frame `frame`.
pub fn fit(
    stations: &[Station],
    start_x: &Isometry3<f64>,
    start_y: &Isometry3<f64>,
    robust: bool,
    frame: NoiseFrame,
    options: &EivOptions,
) -> Result<EivFit, HandEyeError> {
    match frame {
        NoiseFrame::Auto => {
            // A frame whose fit fails (its information singular where the
            // other's is not) loses; both failing is the first's error.
            let a = fit_in(
                stations,
                start_x,
                start_y,
                robust,
                NoiseFrame::Measurement,
                options,
            );
            let b = fit_in(
                stations,
                start_x,
                start_y,
                robust,
                NoiseFrame::Target,
                options,
            );
            match (a, b) {
                (Ok(a), Ok(b)) => Ok(if b.log_likelihood > a.log_likelihood {
                    b
                } else {
                    a
                }),
                (Ok(a), Err(_)) => Ok(a),
                (Err(_), Ok(b)) => Ok(b),
                (Err(e), Err(_)) => Err(e),
            }
        }
        f => fit_in(stations, start_x, start_y, robust, f, options),
    }
}

fn fit_in(
    stations: &[Station],
    start_x: &Isometry3<f64>,
    start_y: &Isometry3<f64>,
    robust: bool,
    frame: NoiseFrame,
    options: &EivOptions,
) -> Result<EivFit, HandEyeError> {
    let given = options.given()?;
    let known = given.map(|g| g.is_some());
    let mut st = State {
        x: *start_x,
        y: *start_y,
        poses: stations.iter().map(|s| s.base_from_flange).collect(),
    };
    let mut v = initial_variances(stations, &st, frame, &given);
    let mut w = vec![1.0; stations.len()];
    let mut groups: Option<Grouping> = None;
    let inv_of = |v: &[f64; 4]| v.map(|x| 1.0 / x.sqrt());
    for _ in 0..MAX_ROUNDS {
        least_squares(stations, &mut st, frame, &inv_of(&v), &w, ROUND_TOLERANCE)?;
        let mut weights_moved = 0.0f64;
        if robust {
            let next = huber_weights(stations, &st, frame, &inv_of(&v));
            for (a, b) in w.iter().zip(&next) {
                weights_moved = weights_moved.max((a - b).abs());
            }
            w = next;
        }
        if known.iter().all(|k| *k) {
            if weights_moved < WEIGHT_TOLERANCE {
                break;
            }
            continue;
        }
        let (sums, _, _, _) = evaluate(stations, &st, frame, &inv_of(&v), &w)?;
        let g = groups.get_or_insert_with(|| {
            let g = grouping(&sums, known);
            equalize(&mut v, &g);
            g
        });
        let (next, change) = scoring_step(&v, &sums, g);
        v = next;
        if change < VARIANCE_TOLERANCE && weights_moved < WEIGHT_TOLERANCE {
            break;
        }
    }
    // The last fit to the floor of double precision, so that X and Y are a
    // smooth function of the data (a rounding-level change of the poses
    // moves them by rounding only).
    least_squares(stations, &mut st, frame, &inv_of(&v), &w, FINAL_TOLERANCE)?;
    let (sums, covariance, _, _) = evaluate(stations, &st, frame, &inv_of(&v), &w)?;
    let g = groups.unwrap_or_else(|| grouping(&sums, known));
    let noise = report(&v, &sums, &g);
    let log_likelihood = log_likelihood(stations, &st, frame, &v, robust);
    let finite = [&st.x, &st.y]
        .iter()
        .all(|p| p.translation.vector.iter().all(|c| c.is_finite()));
    if !finite {
        return Err(HandEyeError::NotFinite);
    }
    Ok(EivFit {
        flange_from_target: st.x,
        meas_from_base: st.y,
        robot_poses: st.poses,
        covariance: Some(covariance),
        weights: w,
        noise,
        frame,
        log_likelihood,
    })
}
