//! The inverse: crosses → fixture pose → the 6-DoF deviation between a
//! reference and a current pose, with its uncertainty and the seed's
//! redundancy check.
//!
//! # Method
//!
//! For one set of crosses the pose p = (t_x, t_y, t_z, α, θ, γ) minimises
//!
//! Σ_screens ‖J_i (c_i(p) − c_i^obs)‖² / σ_px² + ((h_i(p) − h_i^obs)² +
//! (v_i(p) − v_i^obs)²) / σ_tilt²,
//!
//! with c_i, h_i, v_i the exact forward model ([`super::forward`]), J_i the
//! camera's ∂px/∂mm at the cross (so a centre residual is measured in
//! image pixels, where the noise σ_px lives) and σ_tilt the line-angle
//! noise. That is 12 residuals (the seed's nine observations, with both
//! line angles of each cross kept instead of their mean) for six unknowns,
//! solved by Levenberg–Marquardt ([`crate::pipeline::levenberg_marquardt`])
//! from the corrected first-order estimate ([`super::first_order`]).
//! Noise-free crosses of a correctly described rig are reproduced to
//! rounding: the exact model inverts exactly.
//!
//! The deviation is that of the seed (rotation about the reference fixture
//! origin, then translation, both in {Om}): ΔR = R₁ R₀ᵀ with Euler angles
//! (Δα, Δθ, Δγ) and Δt = t₁ − t₀.
//!
//! # Uncertainty
//!
//! With whitened residuals the pose covariance is Σ = (JᵀJ)⁻¹ (Gauss–Markov,
//! first order); the two poses are independent, so the deviation's
//! covariance is G₀ Σ₀ G₀ᵀ + G₁ Σ₁ G₁ᵀ with G the Jacobians of the deviation
//! with respect to each pose. The condition number is that of the
//! column-equilibrated normal matrix (independent of the mm/rad units);
//! above 1e12 the pose is refused as undetermined.
//!
//! # Redundancy
//!
//! The seed's redundant pair of estimates of every translation ("means for
//! verification") is computed by [`super::redundancy`] and reported with
//! the deviation.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6, Rotation3, Translation3, UnitQuaternion,
    Vector3, Vector6,
};

use super::first_order::first_order_deviation;
use super::forward::{check_on_screen, check_range, screen_cross_unchecked};
use super::image_from_screen::{ImageCross, ScreenCross};
use super::redundancy::{redundant_translations, RedundantTranslation, REDUNDANT_SCREENS};
use super::rig::{LaserCrossRig, RigGeometry};
use super::weighted_cross::lm_options;
pub use super::weighted_cross::{screen_residuals, WeightedCross};
use super::{LaserCrossError, ScreenId};
use crate::pipeline::levenberg_marquardt::{minimize, LeastSquaresProblem, LmError};

/// The uncertainty of a measured cross (1 sigma, in the image).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CrossNoise {
    /// Cross centre, per coordinate (px).
    pub center_sigma_px: f64,
    /// Each line angle (deg).
    pub tilt_sigma_deg: f64,
}

impl Default for CrossNoise {
    /// 0.01 px and 0.002°: a bisquare line fit through ~1000 stripe centres
    /// of ~0.1 px scatter each.
    fn default() -> Self {
        Self {
            center_sigma_px: 0.01,
            tilt_sigma_deg: 0.002,
        }
    }
}

/// Maps the image crosses of the three screens to weighted screen crosses
/// (a missing cross is an error naming its screen).
pub fn weighted_crosses(
    rig: &LaserCrossRig,
    crosses: &[Option<ImageCross>; 3],
    noise: &CrossNoise,
) -> Result<[WeightedCross; 3], LaserCrossError> {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !positive(noise.center_sigma_px) || !positive(noise.tilt_sigma_deg) {
        return Err(LaserCrossError::InvalidRig(
            "cross noise must be positive".into(),
        ));
    }
    let mut out = [WeightedCross::isotropic(ScreenCross::ZERO, 1.0, 1.0); 3];
    for id in ScreenId::ALL {
        let i = id.index();
        let image = crosses[i]
            .as_ref()
            .ok_or(LaserCrossError::NoCross { screen: id })?;
        let camera = &rig.screens[i].image_from_screen;
        let cross = camera.screen_cross_from_image(id, image)?;
        let (_, jac) = camera.map_with_jacobian(cross.center_mm.into()).ok_or(
            LaserCrossError::CrossOffScreen {
                screen: id,
                u: image.center_px[0],
                v: image.center_px[1],
                unit: "px",
            },
        )?;
        out[i] = WeightedCross {
            cross,
            center_weight: jac / noise.center_sigma_px,
            tilt_weight: [1.0 / noise.tilt_sigma_deg.to_radians(); 2],
        };
    }
    Ok(out)
}

/// The rotation and translation of a parameter vector (t mm, Euler rad).
pub fn pose_of(params: &Vector6<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let r = Rotation3::from_euler_angles(params[3], params[4], params[5]);
    (*r.matrix(), Vector3::new(params[0], params[1], params[2]))
}

fn isometry_of(params: &Vector6<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(params[0], params[1], params[2]),
        UnitQuaternion::from_euler_angles(params[3], params[4], params[5]),
    )
}

fn params_of(rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> Vector6<f64> {
    let (a, b, c) = Rotation3::from_matrix_unchecked(*rotation).euler_angles();
    Vector6::new(translation.x, translation.y, translation.z, a, b, c)
}

struct PoseProblem<'a> {
    geometry: &'a RigGeometry,
    observed: &'a [WeightedCross; 3],
}

impl LeastSquaresProblem for PoseProblem<'_> {
    fn parameter_count(&self) -> usize {
        6
    }
    fn residual_count(&self) -> usize {
        12
    }
    fn residuals(&self, params: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        let p = Vector6::from_column_slice(params.as_slice());
        let (r, t) = pose_of(&p);
        for id in ScreenId::ALL {
            let i = id.index();
            let res = screen_residuals(self.geometry, id, &self.observed[i], &r, &t)
                .map_err(|e| LmError::Model(e.to_string()))?;
            for (k, v) in res.iter().enumerate() {
                out[4 * i + k] = *v;
            }
        }
        Ok(())
    }
}

/// One solved pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseFit {
    /// (t_x, t_y, t_z) mm and (α, θ, γ) rad.
    pub params: Vector6<f64>,
    /// The pose `meas_from_fixture`.
    pub meas_from_fixture: Isometry3<f64>,
    /// Covariance of `params` (mm, rad).
    pub covariance: Matrix6<f64>,
    /// Condition number of the column-equilibrated normal matrix.
    pub condition_number: f64,
    /// Largest whitened residual per screen (in sigma).
    pub residual_sigma: [f64; 3],
    /// Sum of the squared whitened residuals (χ², 12 − 6 = 6 degrees of
    /// freedom).
    pub chi2: f64,
    /// Solver iterations.
    pub iterations: usize,
}

/// Options of the inverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseOptions {
    /// A screen whose best-fit residual exceeds this many sigma makes the
    /// crosses inconsistent (a wrong or swapped cross, a wrong rig file).
    /// The default, 1000 sigma, is ~1 mm on the screen at the default
    /// noise: far above the raw systematic errors of an uncompensated rig
    /// (~100 µm), far below a cross from the wrong screen.
    pub max_residual_sigma: f64,
    /// Largest accepted condition number.
    pub max_condition: f64,
}

impl Default for InverseOptions {
    fn default() -> Self {
        Self {
            max_residual_sigma: 1000.0,
            max_condition: 1e12,
        }
    }
}

/// Condition number of JᵀJ after scaling every column of J to unit norm.
pub fn equilibrated_condition(jacobian: &DMatrix<f64>) -> f64 {
    let mut j = jacobian.clone();
    for mut col in j.column_iter_mut() {
        let n = col.norm();
        if n > 0.0 {
            col /= n;
        }
    }
    let eig = (j.transpose() * &j).symmetric_eigen();
    let max = eig.eigenvalues.max();
    let min = eig.eigenvalues.min();
    if min > 0.0 {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Solves the fixture pose from three weighted crosses, starting at `start`
/// (t mm, Euler rad).
pub fn solve_pose(
    geometry: &RigGeometry,
    observed: &[WeightedCross; 3],
    start: &Vector6<f64>,
    options: &InverseOptions,
) -> Result<PoseFit, LaserCrossError> {
    for id in ScreenId::ALL {
        let c = &observed[id.index()].cross;
        if !(c.center_mm.iter().all(|v| v.is_finite())
            && c.h_tilt_rad.is_finite()
            && c.v_tilt_rad.is_finite())
        {
            return Err(LaserCrossError::NotFinite {
                screen: id,
                what: "screen cross",
            });
        }
        check_on_screen(geometry, id, c)?;
    }
    let problem = PoseProblem { geometry, observed };
    let report = minimize(
        &problem,
        &DVector::from_column_slice(start.as_slice()),
        &lm_options(),
    )
    .map_err(|e| match e {
        LmError::Model(m) => {
            LaserCrossError::PoseOutOfRange(format!("no pose explains the crosses ({m})"))
        }
        other => LaserCrossError::PoseOutOfRange(other.to_string()),
    })?;
    let params = Vector6::from_column_slice(report.params.as_slice());
    let condition = equilibrated_condition(&report.jacobian);
    // A NaN condition number is as singular as an infinite one.
    if condition.is_nan() || condition > options.max_condition {
        return Err(LaserCrossError::SingularGeometry { condition });
    }
    let pose = isometry_of(&params);
    check_range(geometry, &pose)?;
    let mut residual_sigma = [0.0; 3];
    for (i, r) in residual_sigma.iter_mut().enumerate() {
        *r = (0..4)
            .map(|k| report.residuals[4 * i + k].abs())
            .fold(0.0, f64::max);
    }
    let (worst, &worst_sigma) = residual_sigma
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap_or((0, &0.0));
    if worst_sigma > options.max_residual_sigma {
        return Err(LaserCrossError::Inconsistent {
            screen: ScreenId::ALL[worst],
            residual_sigma: worst_sigma,
        });
    }
    let cov = report
        .covariance(Some(1.0))
        .ok_or(LaserCrossError::SingularGeometry { condition })?;
    Ok(PoseFit {
        params,
        meas_from_fixture: pose,
        covariance: Matrix6::from_fn(|i, j| cov[(i, j)]),
        condition_number: condition,
        residual_sigma,
        chi2: report.residuals.norm_squared(),
        iterations: report.iterations,
    })
}

/// The nominal crosses (fixture at the nominal pose), ignoring the range
/// and area checks.
fn nominal_crosses(geometry: &RigGeometry) -> Result<[ScreenCross; 3], LaserCrossError> {
    let mut out = [ScreenCross::ZERO; 3];
    for id in ScreenId::ALL {
        out[id.index()] =
            screen_cross_unchecked(geometry, id, &Matrix3::identity(), &Vector3::zeros())?;
    }
    Ok(out)
}

/// Solves a pose from crosses alone, starting from the first-order
/// estimate relative to the nominal pose.
pub fn solve_pose_from_crosses(
    geometry: &RigGeometry,
    observed: &[WeightedCross; 3],
    options: &InverseOptions,
) -> Result<PoseFit, LaserCrossError> {
    let nominal = nominal_crosses(geometry)?;
    let crosses = observed.map(|w| w.cross);
    let distances = distances_of(geometry);
    let fo = first_order_deviation(distances, &nominal, &crosses);
    let t = fo.translation_mm();
    let start = Vector6::new(
        t.x,
        t.y,
        t.z,
        fo.euler_rad.x,
        fo.euler_rad.y,
        fo.euler_rad.z,
    );
    solve_pose(geometry, observed, &start, options)
}

fn distances_of(geometry: &RigGeometry) -> [f64; 3] {
    [0, 1, 2].map(|i| geometry.screens[i].origin[i])
}

/// The deviation (t mm, Euler rad) of pose 1 from pose 0: ΔR = R₁R₀ᵀ,
/// Δt = t₁ − t₀.
pub fn deviation_params(p0: &Vector6<f64>, p1: &Vector6<f64>) -> Vector6<f64> {
    let (r0, t0) = pose_of(p0);
    let (r1, t1) = pose_of(p1);
    params_of(&(r1 * r0.transpose()), &(t1 - t0))
}

/// The measured 6-DoF deviation between a reference and a current pose:
/// plain data for the GUI and the CLI.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseDeviation {
    /// (Δx, Δy, Δz) (mm).
    pub translation_mm: [f64; 3],
    /// Their 1-sigma uncertainties (mm).
    pub translation_sigma_mm: [f64; 3],
    /// (Δα, Δθ, Δγ) (deg), R = Rz(Δγ) Ry(Δθ) Rx(Δα).
    pub rotation_deg: [f64; 3],
    /// Their 1-sigma uncertainties (deg).
    pub rotation_sigma_deg: [f64; 3],
    /// The seed's redundant pairs for x, y, z.
    pub redundancy: [RedundantTranslation; 3],
    /// The corrected first-order estimate: translation (mm).
    pub first_order_translation_mm: [f64; 3],
    /// The corrected first-order estimate: rotation (deg).
    pub first_order_rotation_deg: [f64; 3],
    /// The larger condition number of the two pose solves.
    pub condition_number: f64,
    /// Largest whitened residual per screen (k, p, q) of the reference solve (sigma).
    pub reference_residual_sigma: [f64; 3],
    /// The same for the current solve.
    pub current_residual_sigma: [f64; 3],
    /// The reference crosses on the screens (k, p, q).
    pub reference_crosses: [ScreenCross; 3],
    /// The current crosses on the screens (k, p, q).
    pub current_crosses: [ScreenCross; 3],
    /// Solver iterations (reference, current).
    pub iterations: [usize; 2],
    /// Whether the whitened residuals of both pose fits are what the
    /// crosses' sigmas predict.
    pub model_fit: ModelFit,
}

/// The χ² test of the model: with honest sigmas the sum of the squared
/// whitened residuals of the two pose fits is χ² with 2 · (12 − 6) = 12
/// degrees of freedom; above its 99.9 % point (32.91) the rig model does
/// not explain the crosses within their uncertainty (a wrong rig file, a
/// moved screen, a disturbed image) and the deviation's sigma is not to be
/// trusted. The hard refusal ([`InverseOptions::max_residual_sigma`])
/// remains for crosses that no pose explains at all.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ModelFit {
    /// χ² of both fits.
    pub chi2: f64,
    /// Degrees of freedom (12).
    pub dof: u32,
    /// χ² / dof (1 on average for a model that fits).
    pub chi2_per_dof: f64,
    /// χ² below the 99.9 % point.
    pub ok: bool,
}

/// The 99.9 % point of χ² with 12 degrees of freedom.
pub const CHI2_12_999: f64 = 32.909;

impl ModelFit {
    /// The test of a total χ² over 12 degrees of freedom.
    pub fn of_chi2(chi2: f64) -> Self {
        Self {
            chi2,
            dof: 12,
            chi2_per_dof: chi2 / 12.0,
            ok: chi2.is_finite() && chi2 <= CHI2_12_999,
        }
    }
}

/// The deviation from weighted reference and current screen crosses.
pub fn deviation_from_screen_crosses(
    geometry: &RigGeometry,
    reference: &[WeightedCross; 3],
    current: &[WeightedCross; 3],
    options: &InverseOptions,
) -> Result<PoseDeviation, LaserCrossError> {
    let fit0 = solve_pose_from_crosses(geometry, reference, options)?;
    let crosses0 = reference.map(|w| w.cross);
    let crosses1 = current.map(|w| w.cross);
    let fo = first_order_deviation(distances_of(geometry), &crosses0, &crosses1);
    let (r0, t0) = pose_of(&fit0.params);
    let r_fo = Rotation3::from_euler_angles(fo.euler_rad.x, fo.euler_rad.y, fo.euler_rad.z);
    let start1 = params_of(&(r_fo.matrix() * r0), &(t0 + fo.translation_mm()));
    let fit1 = solve_pose(geometry, current, &start1, options)?;
    let dev = deviation_params(&fit0.params, &fit1.params);

    // G₀, G₁ by central differences of the deviation map (smooth, small).
    let mut g0 = Matrix6::zeros();
    let mut g1 = Matrix6::zeros();
    for j in 0..6 {
        let h = 1e-7 * (1.0 + fit0.params[j].abs().max(fit1.params[j].abs()));
        let mut e = Vector6::zeros();
        e[j] = h;
        let d0 = (deviation_params(&(fit0.params + e), &fit1.params)
            - deviation_params(&(fit0.params - e), &fit1.params))
            / (2.0 * h);
        let d1 = (deviation_params(&fit0.params, &(fit1.params + e))
            - deviation_params(&fit0.params, &(fit1.params - e)))
            / (2.0 * h);
        g0.set_column(j, &d0);
        g1.set_column(j, &d1);
    }
    let cov = g0 * fit0.covariance * g0.transpose() + g1 * fit1.covariance * g1.transpose();
    let sd = Vector6::from_fn(|i, _| cov[(i, i)].max(0.0).sqrt());

    let red0 = redundant_translations(geometry, reference, &fit0.params)?;
    let red1 = redundant_translations(geometry, current, &fit1.params)?;
    let redundancy = [0, 1, 2].map(|k| {
        let estimates_mm = [red1[k][0] - red0[k][0], red1[k][1] - red0[k][1]];
        RedundantTranslation {
            screens: REDUNDANT_SCREENS[k],
            estimates_mm,
            difference_mm: estimates_mm[0] - estimates_mm[1],
        }
    });
    let fo_t = fo.translation_mm();
    Ok(PoseDeviation {
        translation_mm: [dev[0], dev[1], dev[2]],
        translation_sigma_mm: [sd[0], sd[1], sd[2]],
        rotation_deg: [
            dev[3].to_degrees(),
            dev[4].to_degrees(),
            dev[5].to_degrees(),
        ],
        rotation_sigma_deg: [sd[3].to_degrees(), sd[4].to_degrees(), sd[5].to_degrees()],
        redundancy,
        first_order_translation_mm: [fo_t.x, fo_t.y, fo_t.z],
        first_order_rotation_deg: [
            fo.euler_rad.x.to_degrees(),
            fo.euler_rad.y.to_degrees(),
            fo.euler_rad.z.to_degrees(),
        ],
        condition_number: fit0.condition_number.max(fit1.condition_number),
        reference_residual_sigma: fit0.residual_sigma,
        current_residual_sigma: fit1.residual_sigma,
        reference_crosses: crosses0,
        current_crosses: crosses1,
        iterations: [fit0.iterations, fit1.iterations],
        model_fit: ModelFit::of_chi2(fit0.chi2 + fit1.chi2),
    })
}

/// The deviation from the crosses the three cameras see (reference k0, p0,
/// q0 and current k1, p1, q1; `None` where a screen shows no cross).
pub fn measure_deviation(
    rig: &LaserCrossRig,
    reference: &[Option<ImageCross>; 3],
    current: &[Option<ImageCross>; 3],
    noise: &CrossNoise,
    options: &InverseOptions,
) -> Result<PoseDeviation, LaserCrossError> {
    let geometry = rig.geometry()?;
    let w0 = weighted_crosses(rig, reference, noise)?;
    let w1 = weighted_crosses(rig, current, noise)?;
    deviation_from_screen_crosses(&geometry, &w0, &w1, options)
}

#[cfg(test)]
mod tests;
