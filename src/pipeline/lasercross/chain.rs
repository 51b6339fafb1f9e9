//! The end-to-end chain of the laser-cross measurement: the three camera
//! images of a reference and a current pose → the cross in each image
//! ([`crate::pipeline::stripe::find_cross`]) → the cross on each screen
//! ([`super::image_from_screen`]) → the 6-DoF deviation
//! ([`super::inverse`]), with the time spent in each step.
//!
//! # Uncertainty
//!
//! Every cross is first refitted where its lines are straight: the section
//! centres undistorted by the camera's lens model and the lines fitted in
//! the ideal image ([`crate::pipeline::stripe::undistorted_cross`]); the
//! ideal cross maps to the screen through H⁻¹ exactly.
//!
//! By default ([`CrossNoiseModel::FromFit`]) every cross is weighted by
//! the uncertainty its own line fits report (residual scatter, points used
//! and bisquare weights, with the correlation of neighbouring centres
//! taken from the residuals themselves: the batch-means sigma of
//! [`crate::pipeline::stripe::bisquare_line`]): the
//! centre's 2x2 covariance (σx, σy and their correlation, in ideal pixels)
//! whitens the centre residual exactly (W = L⁻¹ J_H with Σ_px = L Lᵀ and
//! J_H = ∂ideal px/∂mm), and each line's angle sigma, carried to the
//! screen through ∂(screen tilt)/∂(image angle), weights its own tilt
//! residual. On rendered distorted rigs the reported sigma tracks the real
//! scatter (RMS error / RMS sigma 0.67–1.35 on speckled, saturated and
//! noise-free images, `tests/measurement/lasercross_lens.rs`). The floors
//! (1e-6 px, 1e-7°) only keep a flawless synthetic image from claiming
//! zero. A fixed noise ([`CrossNoiseModel::Fixed`]) or fixed values for
//! either sigma ([`CrossNoiseModel::FitWithOverrides`]) replace them.
//!
//! # Cross search settings (speed)
//!
//! [`ChainOptions::default`] departs from the stripe module's defaults in
//! two ways, so that the default rig's three 2448x2048 images fit the
//! issue's 10 ms (`benches/lasercross_chain.rs`):
//!
//! - **Every second column/row is a section** (`section_step_px` = 2).
//!   Laser speckle (grain ~4 px on the virtual rig, a few px on real
//!   cameras) makes neighbouring section centres nearly equal in error, so
//!   adjacent sections add little information: on 48 rendered 2448x2048
//!   crosses the centre error was 0.0024/0.0022 px (x/y) and the angle
//!   error 0.00018°/0.00020° with every section and 0.0025/0.0023 px and
//!   0.00018°/0.00020° with every second one, at 55 % of the time. A step
//!   finer than half the speckle grain only costs time.
//! - **A fixed number of scan lines** ([`ChainOptions::scan_lines`] = 32
//!   across the shorter side, at least 4 px apart): the stripe module caps
//!   its scan step at 32 px, which on a 5 MP image makes the segmentation
//!   gather every cache line of the image (64 scan rows, 77 columns) for a
//!   coarse line that needs a few dozen candidates. 32 lines give a 64 px
//!   step at 2048 rows (and 30 px at 960, about the module's own choice).
//!
//! # Timing
//!
//! Each step is timed with a monotonic clock: the cross search per image,
//! the image-to-screen mapping of the six crosses, and the inverse (two
//! pose solves, covariance, redundancy). Image decoding and rendering are
//! not part of the chain.

use std::time::Instant;

use nalgebra::Matrix2;
use thiserror::Error;

use super::image_from_screen::ImageCross;
use super::inverse::{
    deviation_from_screen_crosses, CrossNoise, InverseOptions, PoseDeviation, WeightedCross,
};
use super::rig::LaserCrossRig;
use super::{LaserCrossError, ScreenId};
use crate::pipeline::image::GrayImage;
use crate::pipeline::stripe::undistorted_cross::{undistort_cross, UndistortedCross};
use crate::pipeline::stripe::{find_cross, CrossParams, CrossResult, StripeError};

/// Errors of the chain: a screen without a cross names its screen and the
/// stripe module's reason; everything else is the inverse's error.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ChainError {
    /// No cross could be found in a screen's image.
    #[error("screen {screen}: no laser cross in the image: {source}")]
    NoCross {
        /// The screen.
        screen: ScreenId,
        /// Why the stripe module found none.
        source: StripeError,
    },
    /// A cross's section centres could not be undistorted by its camera's
    /// lens model.
    #[error("screen {screen}: {source}")]
    Undistortion {
        /// The screen.
        screen: ScreenId,
        /// The stripe module's reason.
        source: StripeError,
    },
    /// The measurement from the crosses failed.
    #[error(transparent)]
    Measurement(#[from] LaserCrossError),
}

/// How the crosses' uncertainties are obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CrossNoiseModel {
    /// From each cross's own line fits, with floors.
    FromFit {
        /// Smallest centre sigma per coordinate (px).
        min_center_sigma_px: f64,
        /// Smallest line-angle sigma (deg).
        min_tilt_sigma_deg: f64,
    },
    /// The same fixed noise for every cross.
    Fixed(CrossNoise),
    /// From the fits (with the default floors), with either sigma
    /// replaced by a fixed value where given.
    FitWithOverrides {
        /// Fixed centre sigma per coordinate (px), or the fit's.
        center_sigma_px: Option<f64>,
        /// Fixed line-angle sigma (deg), or the fit's.
        tilt_sigma_deg: Option<f64>,
    },
}

impl Default for CrossNoiseModel {
    /// From the fits, floored at 1e-6 px and 1e-7° (see the module doc).
    fn default() -> Self {
        CrossNoiseModel::FromFit {
            min_center_sigma_px: 1e-6,
            min_tilt_sigma_deg: 1e-7,
        }
    }
}

/// Options of the chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainOptions {
    /// The cross search in each image (its scan step is taken from
    /// [`ChainOptions::scan_lines`] when `cross.segment.scan_step_px` is
    /// `None`).
    pub cross: CrossParams,
    /// Segmentation scan lines across the shorter image side (see the
    /// module doc); the step is at least 4 px. 0 leaves the step to the
    /// stripe module.
    pub scan_lines: u32,
    /// The inverse.
    pub inverse: InverseOptions,
    /// Where the cross uncertainties come from.
    pub noise: CrossNoiseModel,
}

impl Default for ChainOptions {
    /// Every second section, 32 scan lines (see the module doc), the
    /// default inverse and noise model.
    fn default() -> Self {
        Self {
            cross: CrossParams {
                section_step_px: 2,
                ..CrossParams::default()
            },
            scan_lines: 32,
            inverse: InverseOptions::default(),
            noise: CrossNoiseModel::default(),
        }
    }
}

impl ChainOptions {
    /// The cross-search parameters for an image of `width` x `height`.
    pub fn cross_params_for(&self, width: u32, height: u32) -> CrossParams {
        let mut params = self.cross;
        if params.segment.scan_step_px.is_none() && self.scan_lines > 0 {
            let step = width.min(height) / self.scan_lines;
            params.segment.scan_step_px = Some(step.max(4));
        }
        params
    }
}

/// The crosses found in the three images of one pose (k, p, q).
#[derive(Debug, Clone, PartialEq)]
pub struct FoundCrosses {
    /// The stripe module's full result per screen (lines, section centres,
    /// uncertainties, warnings).
    pub results: [CrossResult; 3],
    /// Time of the cross search per image (ms).
    pub find_ms: [f64; 3],
}

impl FoundCrosses {
    /// The crosses as the inverse takes them.
    pub fn image_crosses(&self) -> [ImageCross; 3] {
        self.results.clone().map(|r| image_cross_of(&r))
    }

    /// The total search time of the three images (ms).
    pub fn total_find_ms(&self) -> f64 {
        self.find_ms.iter().sum()
    }
}

/// The [`ImageCross`] of a stripe-module result.
pub fn image_cross_of(result: &CrossResult) -> ImageCross {
    let g = &result.geometry;
    ImageCross {
        center_px: [g.center_x_px, g.center_y_px],
        h_angle_deg: g.h_angle_deg,
        v_angle_deg: g.v_angle_deg,
    }
}

/// Finds the cross in each of the three images (k, p, q).
pub fn find_crosses(
    images: [&GrayImage; 3],
    options: &ChainOptions,
) -> Result<FoundCrosses, ChainError> {
    let mut find_ms = [0.0; 3];
    let mut results = Vec::with_capacity(3);
    for id in ScreenId::ALL {
        let i = id.index();
        let start = Instant::now();
        let params = options.cross_params_for(images[i].width(), images[i].height());
        let found = find_cross(images[i], &params)
            .map_err(|source| ChainError::NoCross { screen: id, source })?;
        find_ms[i] = start.elapsed().as_secs_f64() * 1e3;
        results.push(found);
    }
    let results: [CrossResult; 3] = results
        .try_into()
        .map_err(|_| LaserCrossError::InvalidRig("three screens expected".into()))?;
    Ok(FoundCrosses { results, find_ms })
}

/// The cross of one found result in its camera's ideal image: the section
/// centres undistorted and the lines refitted where they are straight
/// ([`undistort_cross`]).
pub fn ideal_cross_of(
    rig: &LaserCrossRig,
    screen: ScreenId,
    result: &CrossResult,
    options: &ChainOptions,
) -> Result<UndistortedCross, ChainError> {
    let camera = &rig.screens[screen.index()].image_from_screen;
    undistort_cross(result, camera, options.cross.bisquare_c)
        .map_err(|source| ChainError::Undistortion { screen, source })
}

/// The [`ImageCross`] of an undistorted cross (ideal pixels).
pub fn image_cross_of_ideal(cross: &UndistortedCross) -> ImageCross {
    let g = &cross.geometry;
    ImageCross {
        center_px: [g.center_x_px, g.center_y_px],
        h_angle_deg: g.h_angle_deg,
        v_angle_deg: g.v_angle_deg,
    }
}

/// The 1-sigmas of an ideal-image cross as the weights use them: centre
/// σx, σy (px) with their correlation, and the h and v line angles (deg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdealCrossSigma {
    /// Centre x (px).
    pub center_x_px: f64,
    /// Centre y (px).
    pub center_y_px: f64,
    /// Correlation of the centre's x and y errors.
    pub center_correlation: f64,
    /// The h line's angle (deg).
    pub h_angle_deg: f64,
    /// The v line's angle (deg).
    pub v_angle_deg: f64,
}

/// The sigmas of `cross` under a noise model (the fit's own with floors, or
/// fixed values).
pub fn cross_sigma(
    cross: &UndistortedCross,
    model: &CrossNoiseModel,
) -> Result<IdealCrossSigma, LaserCrossError> {
    let g = &cross.geometry;
    let finite_or = |s: f64, floor: f64| if s.is_finite() { s.max(floor) } else { floor };
    match model {
        CrossNoiseModel::Fixed(noise) => {
            let positive = |x: f64| x.is_finite() && x > 0.0;
            if !positive(noise.center_sigma_px) || !positive(noise.tilt_sigma_deg) {
                return Err(LaserCrossError::InvalidRig(
                    "cross noise must be positive".into(),
                ));
            }
            Ok(IdealCrossSigma {
                center_x_px: noise.center_sigma_px,
                center_y_px: noise.center_sigma_px,
                center_correlation: 0.0,
                h_angle_deg: noise.tilt_sigma_deg,
                v_angle_deg: noise.tilt_sigma_deg,
            })
        }
        CrossNoiseModel::FitWithOverrides {
            center_sigma_px,
            tilt_sigma_deg,
        } => {
            let mut sigma = cross_sigma(cross, &CrossNoiseModel::default())?;
            let positive = |x: f64| x.is_finite() && x > 0.0;
            if let Some(c) = center_sigma_px {
                if !positive(*c) {
                    return Err(LaserCrossError::InvalidRig(
                        "cross noise must be positive".into(),
                    ));
                }
                sigma.center_x_px = *c;
                sigma.center_y_px = *c;
                sigma.center_correlation = 0.0;
            }
            if let Some(t) = tilt_sigma_deg {
                if !positive(*t) {
                    return Err(LaserCrossError::InvalidRig(
                        "cross noise must be positive".into(),
                    ));
                }
                sigma.h_angle_deg = *t;
                sigma.v_angle_deg = *t;
            }
            Ok(sigma)
        }
        CrossNoiseModel::FromFit {
            min_center_sigma_px,
            min_tilt_sigma_deg,
        } => {
            let (min_c, min_t) = (*min_center_sigma_px, *min_tilt_sigma_deg);
            if !(min_c.is_finite() && min_c > 0.0 && min_t.is_finite() && min_t > 0.0) {
                return Err(LaserCrossError::InvalidRig(
                    "cross noise floors must be positive".into(),
                ));
            }
            Ok(IdealCrossSigma {
                center_x_px: finite_or(g.sigma_center_x_px, min_c),
                center_y_px: finite_or(g.sigma_center_y_px, min_c),
                // A correlation of ±1 would make the covariance singular.
                center_correlation: if g.center_correlation.is_finite() {
                    g.center_correlation.clamp(-0.99, 0.99)
                } else {
                    0.0
                },
                h_angle_deg: finite_or(g.sigma_h_angle_deg, min_t),
                v_angle_deg: finite_or(g.sigma_v_angle_deg, min_t),
            })
        }
    }
}

/// The weighted screen cross of one ideal-image cross with its sigmas:
/// H⁻¹ of the cross, the centre covariance whitened through the
/// homography's Jacobian (W = L⁻¹ J_H, Σ_px = L Lᵀ), each line's angle
/// sigma carried to the screen through the derivative of the screen tilt
/// by the image angle.
pub fn weighted_screen_cross(
    rig: &LaserCrossRig,
    screen: ScreenId,
    ideal: &ImageCross,
    sigma: &IdealCrossSigma,
) -> Result<WeightedCross, LaserCrossError> {
    let camera = &rig.screens[screen.index()].image_from_screen;
    let cross = camera.screen_cross_from_ideal(screen, ideal)?;
    let off = LaserCrossError::CrossOffScreen {
        screen,
        u: ideal.center_px[0],
        v: ideal.center_px[1],
        unit: "px",
    };
    let (_, jac) = camera
        .ideal_with_jacobian(cross.center_mm.into())
        .ok_or(off.clone())?;
    let (sx, sy, rho) = (
        sigma.center_x_px,
        sigma.center_y_px,
        sigma.center_correlation,
    );
    let cov = Matrix2::new(sx * sx, rho * sx * sy, rho * sx * sy, sy * sy);
    let l_inv = cov
        .cholesky()
        .and_then(|c| c.l().try_inverse())
        .ok_or(off.clone())?;
    // d(screen tilt)/d(image angle), by central differences of the exact map.
    let eps_deg = 1e-4;
    let tilt_at = |dh: f64, dv: f64| {
        let mut c = *ideal;
        c.h_angle_deg += dh;
        c.v_angle_deg += dv;
        camera.screen_cross_from_ideal(screen, &c)
    };
    let (hp, hm) = (tilt_at(eps_deg, 0.0)?, tilt_at(-eps_deg, 0.0)?);
    let (vp, vm) = (tilt_at(0.0, eps_deg)?, tilt_at(0.0, -eps_deg)?);
    let eps = eps_deg.to_radians();
    let dh = ((hp.h_tilt_rad - hm.h_tilt_rad) / (2.0 * eps)).abs();
    let dv = ((vp.v_tilt_rad - vm.v_tilt_rad) / (2.0 * eps)).abs();
    let sh = sigma.h_angle_deg.to_radians() * dh;
    let sv = sigma.v_angle_deg.to_radians() * dv;
    if !(sh > 0.0 && sv > 0.0 && sh.is_finite() && sv.is_finite()) {
        return Err(off);
    }
    Ok(WeightedCross {
        cross,
        center_weight: l_inv * jac,
        tilt_weight: [1.0 / sh, 1.0 / sv],
    })
}

/// The weighted screen crosses of three found crosses (see the module
/// doc): each undistorted and refitted in its camera's ideal image, then
/// weighted by `model`.
pub fn weighted_screen_crosses(
    rig: &LaserCrossRig,
    found: &FoundCrosses,
    options: &ChainOptions,
) -> Result<[WeightedCross; 3], ChainError> {
    let mut out =
        [WeightedCross::isotropic(super::image_from_screen::ScreenCross::ZERO, 1.0, 1.0); 3];
    for id in ScreenId::ALL {
        let i = id.index();
        let ideal = ideal_cross_of(rig, id, &found.results[i], options)?;
        let sigma = cross_sigma(&ideal, &options.noise)?;
        out[i] = weighted_screen_cross(rig, id, &image_cross_of_ideal(&ideal), &sigma)?;
    }
    Ok(out)
}

/// The weighted screen crosses of a reference and a current pose with the
/// *same* sigmas per screen: each component the RMS of the two fits' own.
/// A rig model error (an uncalibrated beam tilt, a bowed screen) biases
/// the residuals of both poses alike and cancels in their deviation only
/// if both pose fits weight it alike; per-image sigmas, which scatter by
/// 10–20 % from image to image, would let it through (µm and arc-seconds
/// on the uncompensated virtual rig).
pub fn pooled_screen_crosses(
    rig: &LaserCrossRig,
    reference: &FoundCrosses,
    current: &FoundCrosses,
    options: &ChainOptions,
) -> Result<([WeightedCross; 3], [WeightedCross; 3]), ChainError> {
    let zero = WeightedCross::isotropic(super::image_from_screen::ScreenCross::ZERO, 1.0, 1.0);
    let (mut w0, mut w1) = ([zero; 3], [zero; 3]);
    for id in ScreenId::ALL {
        let i = id.index();
        let c0 = ideal_cross_of(rig, id, &reference.results[i], options)?;
        let c1 = ideal_cross_of(rig, id, &current.results[i], options)?;
        let s0 = cross_sigma(&c0, &options.noise)?;
        let s1 = cross_sigma(&c1, &options.noise)?;
        let pool = |a: f64, b: f64| (0.5 * (a * a + b * b)).sqrt();
        let sigma = IdealCrossSigma {
            center_x_px: pool(s0.center_x_px, s1.center_x_px),
            center_y_px: pool(s0.center_y_px, s1.center_y_px),
            center_correlation: 0.5 * (s0.center_correlation + s1.center_correlation),
            h_angle_deg: pool(s0.h_angle_deg, s1.h_angle_deg),
            v_angle_deg: pool(s0.v_angle_deg, s1.v_angle_deg),
        };
        w0[i] = weighted_screen_cross(rig, id, &image_cross_of_ideal(&c0), &sigma)?;
        w1[i] = weighted_screen_cross(rig, id, &image_cross_of_ideal(&c1), &sigma)?;
    }
    Ok((w0, w1))
}

/// Where the chain spent its time (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ChainTiming {
    /// Cross search per image of the reference pose (k, p, q).
    pub find_reference_ms: [f64; 3],
    /// Cross search per image of the current pose (k, p, q).
    pub find_current_ms: [f64; 3],
    /// Image-to-screen mapping and weighting of the six crosses.
    pub screen_map_ms: f64,
    /// The inverse: two pose solves, covariance, redundancy.
    pub inverse_ms: f64,
}

impl ChainTiming {
    /// The whole chain (ms).
    pub fn total_ms(&self) -> f64 {
        self.find_reference_ms.iter().sum::<f64>()
            + self.find_current_ms.iter().sum::<f64>()
            + self.screen_map_ms
            + self.inverse_ms
    }

    /// The part that runs per new pose once the reference is known: three
    /// cross searches, the mapping and the inverse (ms).
    pub fn per_pose_ms(&self) -> f64 {
        self.find_current_ms.iter().sum::<f64>() + self.screen_map_ms + self.inverse_ms
    }
}

/// A measured deviation with its timing.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainMeasurement {
    /// The 6-DoF deviation of the current pose from the reference.
    pub deviation: PoseDeviation,
    /// Time per step.
    pub timing: ChainTiming,
}

/// The deviation between two sets of found crosses.
pub fn deviation_from_found(
    rig: &LaserCrossRig,
    reference: &FoundCrosses,
    current: &FoundCrosses,
    options: &ChainOptions,
) -> Result<ChainMeasurement, ChainError> {
    let start = Instant::now();
    let geometry = rig.geometry()?;
    let (w0, w1) = pooled_screen_crosses(rig, reference, current, options)?;
    let mapped = Instant::now();
    let deviation = deviation_from_screen_crosses(&geometry, &w0, &w1, &options.inverse)?;
    let done = Instant::now();
    Ok(ChainMeasurement {
        deviation,
        timing: ChainTiming {
            find_reference_ms: reference.find_ms,
            find_current_ms: current.find_ms,
            screen_map_ms: (mapped - start).as_secs_f64() * 1e3,
            inverse_ms: (done - mapped).as_secs_f64() * 1e3,
        },
    })
}

/// The whole chain: three reference and three current images (k, p, q) to
/// the 6-DoF deviation.
pub fn deviation_from_images(
    rig: &LaserCrossRig,
    reference: [&GrayImage; 3],
    current: [&GrayImage; 3],
    options: &ChainOptions,
) -> Result<ChainMeasurement, ChainError> {
    let r = find_crosses(reference, options)?;
    let c = find_crosses(current, options)?;
    deviation_from_found(rig, &r, &c, options)
}
