//! `refined`: nonlinear least squares over X and Y together on
//! SE(3) × SE(3), with a robust loss, started from [`super::li`].
//!
//! Model (FORMATS.md): meas_i = Y · robot_i · X. For station i with the
//! prediction P_i = Y robot_i X the residual is the 6-vector
//!
//! r_i = √w_i · [ (t_meas,i − t_P,i) / σ_t ;  log(R_meas,i R_P,iᵀ) / σ_r ],
//!
//! in the measurement frame: the translation error in mm and the rotation
//! error as a rotation vector in rad, each divided by its noise scale so
//! that mm and rad can share one sum of squares. That is the right model
//! when the measuring system's noise is isotropic in its own frame (a
//! tracker, a stereo system looking at targets on the flange). When the
//! measured pose is itself the inverse of what the sensor measured (a
//! camera on the flange looking at a fixed board: meas_from_target is then
//! board_from_camera), the noise is isotropic in the *target* frame and a
//! rotation error of the camera moves the target's position by the whole
//! viewing distance. [`NoiseFrame::Target`] compares the inverses instead,
//!
//! r_i = √w_i · [ (t(meas_i⁻¹) − t(P_i⁻¹)) / σ_t ;  log(R_meas,iᵀ R_P,i) / σ_r ].
//!
//! [`NoiseFrame::Auto`] fits both and keeps the more likely one: with 3n
//! translation and 3n rotation residuals of scales σ_t, σ_r the Gaussian
//! log-likelihood is −3n log(σ_t σ_r) + const, and inversion preserves the
//! Haar measure of SE(3), so the two models are compared on equal terms by
//! the product σ_t σ_r. The scales are not known
//! in advance: they are re-estimated robustly every round as
//! σ = 1.4826 · median |residual component| (MAD) of the current solution.
//! This is the maximum-likelihood problem when the measurement noise is
//! isotropic in the measurement frame; robot noise enters through the
//! lever arm of X and makes it only approximately so.
//!
//! Orientation noise of a stereo system or tracker is not isotropic: the
//! tilts of a target set across the line of sight are measured worse than
//! its roll about it. From the second round on, with at least 12 stations,
//! the rotation residual is therefore whitened by its own 3x3 sample
//! covariance instead of σ_r, log(R_meas,i R_P,iᵀ) / σ_r → W_r log(…) with
//! W_rᵀ W_r = Σ_r⁻¹ (the Gaussian likelihood with a full covariance); see
//! [`whitening`] for why the translation keeps its scalar σ_t.
//!
//! Robust loss: Huber on the station's normalised residual
//! u_i = |r_i| / √6 with k = 2, by iteratively reweighted least squares
//! (w_i = 1 for u_i ≤ k, k/u_i above). A station with a gross error thus
//! pulls linearly, not quadratically, and is reported as an outlier.
//!
//! Parameters: (t_X, φ_X, t_Y, φ_Y), φ the rotation vector. A step
//! δ = (δt_X, δφ_X, δt_Y, δφ_Y) is applied as t ← t + δt, R ← exp(δφ) R
//! (`LeastSquaresProblem::retract`), so the covariance at the optimum is
//! that of small translations along and rotations about the axes of the
//! parent frame: X in the flange frame, Y in the measurement frame —
//! directly the 1-sigma mm and degrees per axis reported by
//! [`super::uncertainty`]. The Jacobian is analytic
//! ([`super::refined_jacobian`], derived there for both noise frames and
//! tested against central differences through the same retraction).
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::noise_frame::raw_residual;
pub use super::noise_frame::NoiseFrame;
use super::refined_jacobian::station_jacobian;
use super::stations::Station;
use super::HandEyeError;
use crate::pipeline::levenberg_marquardt::{minimize, LeastSquaresProblem, LmError, LmOptions};
use crate::pipeline::robust_stats::mad_sigma_about_zero;

/// Huber threshold on the normalised station residual.
pub const HUBER_K: f64 = 2.0;
/// Smallest noise scales used for weighting (noise-free data would give 0).
const MIN_SIGMA_MM: f64 = 1e-9;
const MIN_SIGMA_RAD: f64 = 1e-12;
/// IRLS rounds at most.
const MAX_ROUNDS: usize = 8;

/// The refined solution and its covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinedFit {
    /// X = `flange_from_target`.
    pub flange_from_target: Isometry3<f64>,
    /// Y = `meas_from_base`.
    pub meas_from_base: Isometry3<f64>,
    /// 12x12 covariance of (δt_X mm, δφ_X rad, δt_Y mm, δφ_Y rad); `None`
    /// when there are no spare degrees of freedom.
    pub covariance: Option<DMatrix<f64>>,
    /// Final Huber weight of every station (1 = full weight).
    pub weights: Vec<f64>,
    /// Translation noise scale σ_t estimated from the residuals (mm).
    pub sigma_mm: f64,
    /// Rotation noise scale σ_r estimated from the residuals (rad).
    pub sigma_rad: f64,
    /// The noise frame used (never `Auto`).
    pub frame: NoiseFrame,
}

/// The whitening of a station's raw residual: r = [dt / σ_t; W_r dr]
/// (see [`whitening`]).
#[derive(Debug, Clone, Copy)]
struct Whitening {
    /// 1 / σ_t (1/mm).
    translation: f64,
    /// W_r (1/rad).
    rotation: Matrix3<f64>,
}

struct Problem<'a> {
    stations: &'a [Station],
    sqrt_weights: Vec<f64>,
    whitening: Whitening,
    frame: NoiseFrame,
}

fn unpack(p: &DVector<f64>) -> (Isometry3<f64>, Isometry3<f64>) {
    let pose = |o: usize| {
        Isometry3::from_parts(
            Translation3::new(p[o], p[o + 1], p[o + 2]),
            UnitQuaternion::from_scaled_axis(Vector3::new(p[o + 3], p[o + 4], p[o + 5])),
        )
    };
    (pose(0), pose(6))
}

fn pack(x: &Isometry3<f64>, y: &Isometry3<f64>) -> DVector<f64> {
    let mut p = DVector::zeros(12);
    for (o, pose) in [(0, x), (6, y)] {
        let t = pose.translation.vector;
        let r = pose.rotation.scaled_axis();
        for k in 0..3 {
            p[o + k] = t[k];
            p[o + 3 + k] = r[k];
        }
    }
    p
}

impl LeastSquaresProblem for Problem<'_> {
    fn parameter_count(&self) -> usize {
        12
    }

    fn residual_count(&self) -> usize {
        6 * self.stations.len()
    }

    fn residuals(&self, params: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        let (x, y) = unpack(params);
        for (i, s) in self.stations.iter().enumerate() {
            let (dt, dr) = raw_residual(s, &x, &y, self.frame);
            let w = self.sqrt_weights[i];
            let (wt, wr) = (
                self.whitening.translation * dt,
                self.whitening.rotation * dr,
            );
            for k in 0..3 {
                out[6 * i + k] = w * wt[k];
                out[6 * i + 3 + k] = w * wr[k];
            }
        }
        Ok(())
    }

    fn jacobian(&self, params: &DVector<f64>, out: &mut DMatrix<f64>) -> Result<(), LmError> {
        let (x, y) = unpack(params);
        for (i, s) in self.stations.iter().enumerate() {
            let jac = station_jacobian(s, &x, &y, self.frame);
            let w = self.sqrt_weights[i];
            let top = self.whitening.translation * jac.fixed_rows::<3>(0) * w;
            let bottom = self.whitening.rotation * jac.fixed_rows::<3>(3) * w;
            out.fixed_view_mut::<3, 12>(6 * i, 0).copy_from(&top);
            out.fixed_view_mut::<3, 12>(6 * i + 3, 0).copy_from(&bottom);
        }
        Ok(())
    }

    fn retract(&self, params: &DVector<f64>, delta: &DVector<f64>) -> DVector<f64> {
        let mut p = params.clone();
        for o in [0, 6] {
            for k in 0..3 {
                p[o + k] += delta[o + k];
            }
            let r = UnitQuaternion::from_scaled_axis(Vector3::new(
                delta[o + 3],
                delta[o + 4],
                delta[o + 5],
            )) * UnitQuaternion::from_scaled_axis(Vector3::new(
                params[o + 3],
                params[o + 4],
                params[o + 5],
            ));
            let v = r.scaled_axis();
            for k in 0..3 {
                p[o + 3 + k] = v[k];
            }
        }
        p
    }
}

/// LM settings for the whitened residuals: the cost is ½χ² ≈ 3n at the
/// optimum, so a relative decrease of 1e-12 is a parameter change of about
/// 1e-6 σ — far below the noise — and stopping there saves the many
/// rejected trial steps the default 1e-16 makes at the floor of double
/// precision (each one a pass over all stations).
fn lm_options() -> LmOptions {
    LmOptions {
        cost_tolerance: 1e-12,
        step_tolerance: 1e-12,
        ..LmOptions::default()
    }
}

/// Robust noise scales (MAD of the residual components) of a solution.
pub fn robust_sigmas(
    stations: &[Station],
    x: &Isometry3<f64>,
    y: &Isometry3<f64>,
    frame: NoiseFrame,
) -> (f64, f64) {
    let mut t = Vec::with_capacity(3 * stations.len());
    let mut r = Vec::with_capacity(3 * stations.len());
    for s in stations {
        let (dt, dr) = raw_residual(s, x, y, frame);
        t.extend(dt.iter());
        r.extend(dr.iter());
    }
    // About zero: the residuals of a solution are centred by construction.
    // No stations or a NaN residual: the floors.
    let mut scratch = Vec::with_capacity(t.len());
    (
        mad_sigma_about_zero(&t, &mut scratch)
            .unwrap_or(0.0)
            .max(MIN_SIGMA_MM),
        mad_sigma_about_zero(&r, &mut scratch)
            .unwrap_or(0.0)
            .max(MIN_SIGMA_RAD),
    )
}

/// Fewest stations for a 3x3 rotation residual covariance; below, the
/// isotropic scale is used (a covariance from fewer 3-vectors is too
/// noisy to weight with).
const MIN_STATIONS_ANISOTROPIC: usize = 12;

/// The whitening of the residuals of (X, Y). Translation: the isotropic
/// scale σ_t. Rotation: the 3x3 covariance Σ_r of the rotation residuals
/// in the noise frame, over the stations within the Huber threshold of
/// the whitened residual when `robust` (a gross error would otherwise
/// inflate it), floored at 1e-6 σ_r² so that a direction without scatter
/// cannot take an unbounded weight; W_r = L⁻¹ with Σ_r = L Lᵀ.
///
/// Why the rotation: a stereo system or tracker measures the tilts of a
/// target set (rotations about axes across the line of sight, which need
/// depth differences) worse than its roll about the line of sight, by
/// about the distance over the baseline, and that shape is fixed in the
/// measuring frame. Σᵢ drᵢᵀ Σ_r⁻¹ drᵢ is then the Gaussian
/// maximum-likelihood cost (the isotropic model is Σ_r = σ_r² I). Why not
/// the translation: its residual is dominated by the robot's scatter and
/// error carried through the lever arm of X, which changes with the pose
/// and, for a robot with geometric errors, is systematic; whitening by its
/// sample covariance made X and Y worse on the virtual rig with the actual
/// robot (Y translation 0.57 → 0.61 mm, 50 sets of 15 stations), while
/// this rotation weighting improved every error there and without robot
/// errors (README, "Against OpenCV on independent data").
fn whitening(
    stations: &[Station],
    x: &Isometry3<f64>,
    y: &Isometry3<f64>,
    frame: NoiseFrame,
    robust: bool,
    sigma_mm: f64,
    sigma_rad: f64,
) -> Whitening {
    let isotropic = Whitening {
        translation: 1.0 / sigma_mm,
        rotation: Matrix3::identity() / sigma_rad,
    };
    let residuals: Vec<(Vector3<f64>, Vector3<f64>)> = stations
        .iter()
        .map(|s| raw_residual(s, x, y, frame))
        .collect();
    // The inliers are chosen by the whitened residual, so the selection is
    // refined with the estimate: the isotropic scale alone would cut the
    // tails of the noisier axes and bias their variance low (three passes
    // settle it; the Huber threshold in 6 dimensions trims 0.05 % of
    // Gaussian stations).
    let mut w = isotropic;
    for _ in 0..if robust { 3 } else { 1 } {
        let mut cr = Matrix3::zeros();
        let mut used = 0usize;
        for (dt, dr) in &residuals {
            let u = ((dt * w.translation).norm_squared() + (w.rotation * dr).norm_squared()).sqrt()
                / 6f64.sqrt();
            if !robust || u <= HUBER_K {
                cr += dr * dr.transpose();
                used += 1;
            }
        }
        if used < MIN_STATIONS_ANISOTROPIC {
            return isotropic;
        }
        let cr = cr / used as f64 + Matrix3::identity() * (1e-3 * sigma_rad).powi(2);
        match cr
            .cholesky()
            .and_then(|l| l.l().try_inverse())
            .filter(|r| r.iter().all(|v| v.is_finite()))
        {
            Some(rotation) => w.rotation = rotation,
            None => return isotropic,
        }
    }
    w
}

/// Refines (X, Y) from a start (usually `li`), with a Huber loss if
/// `robust`, modelling the noise in `frame`.
pub fn refine(
    stations: &[Station],
    start_x: &Isometry3<f64>,
    start_y: &Isometry3<f64>,
    robust: bool,
    frame: NoiseFrame,
) -> Result<RefinedFit, HandEyeError> {
    match frame {
        NoiseFrame::Auto => {
            let a = refine_in(stations, start_x, start_y, robust, NoiseFrame::Measurement)?;
            let b = refine_in(stations, start_x, start_y, robust, NoiseFrame::Target)?;
            Ok(if b.sigma_mm * b.sigma_rad < a.sigma_mm * a.sigma_rad {
                b
            } else {
                a
            })
        }
        f => refine_in(stations, start_x, start_y, robust, f),
    }
}

fn refine_in(
    stations: &[Station],
    start_x: &Isometry3<f64>,
    start_y: &Isometry3<f64>,
    robust: bool,
    frame: NoiseFrame,
) -> Result<RefinedFit, HandEyeError> {
    let mut x = *start_x;
    let mut y = *start_y;
    let mut weights = vec![1.0; stations.len()];
    let mut last = None;
    for round in 0..MAX_ROUNDS {
        let (sigma_mm, sigma_rad) = robust_sigmas(stations, &x, &y, frame);
        // The first round fits with the isotropic scales (the start may be
        // far off, its residuals say little about the noise's shape); later
        // rounds weight by the residual covariance of the previous fit.
        let whitening = whitening(
            if round == 0 { &[] } else { stations },
            &x,
            &y,
            frame,
            robust,
            sigma_mm,
            sigma_rad,
        );
        if robust && round > 0 {
            for (w, s) in weights.iter_mut().zip(stations) {
                let (dt, dr) = raw_residual(s, &x, &y, frame);
                let u = ((whitening.translation * dt).norm_squared()
                    + (whitening.rotation * dr).norm_squared())
                .sqrt()
                    / 6f64.sqrt();
                *w = if u <= HUBER_K { 1.0 } else { HUBER_K / u };
            }
        }
        let problem = Problem {
            stations,
            sqrt_weights: weights.iter().map(|w| w.sqrt()).collect(),
            whitening,
            frame,
        };
        let report =
            minimize(&problem, &pack(&x, &y), &lm_options()).map_err(HandEyeError::Refinement)?;
        let (nx, ny) = unpack(&report.params);
        let moved = (nx.translation.vector - x.translation.vector).norm() / sigma_mm
            + nx.rotation.angle_to(&x.rotation) / sigma_rad
            + (ny.translation.vector - y.translation.vector).norm() / sigma_mm
            + ny.rotation.angle_to(&y.rotation) / sigma_rad;
        x = nx;
        y = ny;
        // Residuals were divided by σ, the parameters are in mm and rad, so
        // s²(JᵀJ)⁻¹ is already in mm and rad.
        last = Some((report.covariance(None), sigma_mm, sigma_rad));
        // Converged once a round moves the solution by a small fraction of
        // the noise (and at once for a plain least-squares fit after the
        // first round has set the scales).
        if round > 0 && (moved < 1e-3 || !robust) {
            break;
        }
    }
    let (covariance, sigma_mm, sigma_rad) = last.ok_or(HandEyeError::NotFinite)?;
    if !(x
        .translation
        .vector
        .iter()
        .chain(y.translation.vector.iter()))
    .all(|v| v.is_finite())
    {
        return Err(HandEyeError::NotFinite);
    }
    Ok(RefinedFit {
        flange_from_target: x,
        meas_from_base: y,
        covariance,
        weights,
        sigma_mm,
        sigma_rad,
        frame,
    })
}

#[cfg(test)]
#[path = "refined_whitening_tests.rs"]
mod whitening_tests;
