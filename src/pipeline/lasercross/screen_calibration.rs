//! Screen calibration: the `image_from_screen` map of one screen's camera
//! from an image of a dot grid of known pitch on the screen.
//!
//! # Method
//!
//! Input: dot correspondences, each a dot centre in the image (px, from
//! target localization) and its known position on the screen (mm, from
//! the grid's pitch and the dot's row and column).
//!
//! 1. **Homography by normalised DLT** (Hartley & Zisserman, *Multiple View
//!    Geometry*, 2nd ed., Alg. 4.2): both point sets are moved to their
//!    centroid and scaled to mean distance √2; each correspondence gives
//!    two rows of A h = 0; h is the right singular vector of the smallest
//!    singular value; then de-normalised. A ratio of the two smallest
//!    singular values near 1 (a rank-deficient A) means collinear or
//!    repeated points and is refused.
//! 2. **Homography with lens distortion by Levenberg–Marquardt**
//!    ([`crate::pipeline::levenberg_marquardt`]): parameters the eight free
//!    entries of H (H₂₂ = 1) and the distortion coefficients
//!    (k1, k2, p1, p2; k3 optionally), with the distortion centre at the
//!    image centre and the normalising length the image width (see
//!    [`super::image_from_screen`] for why these are fixed). Residuals:
//!    modelled minus measured dot centre (px).
//!
//! Reported: the RMS residual in px and in µm on the screen (each residual
//! mapped back through the inverse of the local Jacobian), the largest
//! residual, every dot's residual, and the parameters' covariance
//! Σ = s² (JᵀJ)⁻¹ with s² from the residual scatter (see
//! [`crate::pipeline::levenberg_marquardt`]); from it,
//! [`ScreenCalibration::image_covariance_px2`] propagates the uncertainty
//! of the fitted map at any screen point, Σ_x = G Σ Gᵀ with G = ∂x/∂p
//! (central differences with a step of 10⁻³ σ per parameter).
//!
//! Observability: the distortion needs dots spread over the field
//! (radial terms grow with r²); the test grid covers the cross's working
//! field. A grid of at least 10 dots is required (12 parameters, 2
//! residuals per dot), and more is much better.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::image_from_screen::{ImageFromScreen, LensDistortion};
use super::LaserCrossError;
use crate::pipeline::levenberg_marquardt::{minimize, LeastSquaresProblem, LmError, LmOptions};

/// One dot of the calibration grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DotCorrespondence {
    /// Known position on the screen (mm).
    pub screen_mm: [f64; 2],
    /// Measured centre in the image (px).
    pub image_px: [f64; 2],
}

/// Which distortion terms to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScreenCalibrationOptions {
    /// Fit k3 as well as k1, k2, p1, p2.
    pub fit_k3: bool,
    /// Fit no distortion at all (homography only).
    pub homography_only: bool,
}

/// The fitted map and its quality.
#[derive(Debug, Clone, PartialEq)]
pub struct ScreenCalibration {
    /// The fitted map.
    pub image_from_screen: ImageFromScreen,
    /// RMS residual distance per dot (px).
    pub rms_px: f64,
    /// RMS residual distance per dot on the screen (µm).
    pub rms_um: f64,
    /// Largest residual on the screen (µm).
    pub max_residual_um: f64,
    /// Standard deviations of (h00, h01, h02, h10, h11, h12, h20, h21,
    /// k1, k2, p1, p2[, k3]) from the residual scatter.
    pub parameter_sigma: Vec<f64>,
    /// Covariance of the same parameters (empty if it is not determined).
    pub covariance: Option<DMatrix<f64>>,
    /// Dots used.
    pub dots: usize,
    /// Per dot, in input order: modelled minus measured centre (px).
    pub residuals_px: Vec<[f64; 2]>,
    /// Per dot: the residual on the screen (µm along u, v).
    pub residuals_um: Vec<[f64; 2]>,
}

/// The fitted parameter vector (h00 … h21, then the fitted distortion
/// terms) of a map.
fn parameters_of(map: &ImageFromScreen, distortion_terms: usize) -> DVector<f64> {
    let h = map.homography;
    let d = map.distortion;
    let all = [
        h[0][0], h[0][1], h[0][2], h[1][0], h[1][1], h[1][2], h[2][0], h[2][1], d.k1, d.k2, d.p1,
        d.p2, d.k3,
    ];
    DVector::from_iterator(
        8 + distortion_terms,
        all.into_iter().take(8 + distortion_terms),
    )
}

/// The map with parameters `p` (see [`parameters_of`]) in a template's
/// camera.
fn map_with_parameters(
    template: &ImageFromScreen,
    p: &DVector<f64>,
    distortion_terms: usize,
) -> ImageFromScreen {
    let mut m = template.clone();
    m.homography = [[p[0], p[1], p[2]], [p[3], p[4], p[5]], [p[6], p[7], 1.0]];
    let d = |k: usize| {
        if k < distortion_terms {
            p[8 + k]
        } else {
            0.0
        }
    };
    m.distortion = LensDistortion {
        k1: d(0),
        k2: d(1),
        p1: d(2),
        p2: d(3),
        k3: d(4),
    };
    m
}

impl ScreenCalibration {
    /// The covariance (px², 2x2) of the fitted map's image of a screen
    /// point, propagated from the parameter covariance (see the module
    /// doc). `None` without a covariance or where the map is undefined.
    pub fn image_covariance_px2(&self, screen_mm: Vector2<f64>) -> Option<Matrix2<f64>> {
        let cov = self.covariance.as_ref()?;
        let terms = cov.nrows().checked_sub(8)?;
        let p = parameters_of(&self.image_from_screen, terms);
        let mut g = DMatrix::zeros(2, p.len());
        for j in 0..p.len() {
            let sigma = cov[(j, j)].sqrt();
            if !(sigma.is_finite() && sigma > 0.0) {
                return None;
            }
            let h = 1e-3 * sigma;
            let mut plus = p.clone();
            let mut minus = p.clone();
            plus[j] += h;
            minus[j] -= h;
            let a = map_with_parameters(&self.image_from_screen, &plus, terms)
                .image_from_screen(screen_mm)?;
            let b = map_with_parameters(&self.image_from_screen, &minus, terms)
                .image_from_screen(screen_mm)?;
            let column = (a - b) / (2.0 * h);
            g[(0, j)] = column.x;
            g[(1, j)] = column.y;
        }
        let s = &g * cov * g.transpose();
        Some(Matrix2::new(s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]))
    }
}

/// Minimum number of dots.
pub const MIN_DOTS: usize = 10;

fn normaliser(points: &[Vector2<f64>]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector2::zeros(), |a, p| a + p) / n;
    let spread = points.iter().map(|p| (p - mean).norm()).sum::<f64>() / n;
    let s = if spread > 0.0 {
        std::f64::consts::SQRT_2 / spread
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * mean.x, 0.0, s, -s * mean.y, 0.0, 0.0, 1.0)
}

/// The normalised-DLT homography mapping `from` to `to` (see the module doc).
pub fn homography_dlt(
    from: &[Vector2<f64>],
    to: &[Vector2<f64>],
) -> Result<Matrix3<f64>, LaserCrossError> {
    if from.len() < 4 || from.len() != to.len() {
        return Err(LaserCrossError::Calibration(format!(
            "a homography needs at least 4 correspondences, got {}",
            from.len().min(to.len())
        )));
    }
    let tf = normaliser(from);
    let tt = normaliser(to);
    let mut a = DMatrix::zeros(2 * from.len(), 9);
    for (k, (p, q)) in from.iter().zip(to).enumerate() {
        let p = tf * Vector3::new(p.x, p.y, 1.0);
        let q = tt * Vector3::new(q.x, q.y, 1.0);
        let (x, y) = (p.x / p.z, p.y / p.z);
        let (u, v) = (q.x / q.z, q.y / q.z);
        let rows = [
            [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, -u],
            [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, -v],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                a[(2 * k + r, c)] = *value;
            }
        }
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let mut order: Vec<usize> = (0..9).collect();
    order.sort_by(|&i, &j| svd.eigenvalues[i].total_cmp(&svd.eigenvalues[j]));
    let (smallest, second, largest) = (
        svd.eigenvalues[order[0]],
        svd.eigenvalues[order[1]],
        svd.eigenvalues[order[8]],
    );
    // The null space must be one-dimensional: a second near-zero
    // eigenvalue means the points do not fix H (collinear, repeated).
    if second <= 1e-10 * largest || smallest.abs() > 0.5 * second {
        return Err(LaserCrossError::Calibration(
            "the dots do not determine a homography (collinear or repeated points)".into(),
        ));
    }
    let h = svd.eigenvectors.column(order[0]);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let tt_inv = tt
        .try_inverse()
        .ok_or_else(|| LaserCrossError::Calibration("degenerate image points".into()))?;
    let hm = tt_inv * hn * tf;
    if hm[(2, 2)].abs() < 1e-12 * hm.norm() {
        return Err(LaserCrossError::Calibration(
            "the screen origin maps to infinity (camera looks along the screen)".into(),
        ));
    }
    Ok(hm / hm[(2, 2)])
}

struct FitProblem<'a> {
    dots: &'a [DotCorrespondence],
    template: ImageFromScreen,
    distortion_terms: usize,
}

impl FitProblem<'_> {
    fn map_of(&self, p: &DVector<f64>) -> ImageFromScreen {
        map_with_parameters(&self.template, p, self.distortion_terms)
    }
}

impl LeastSquaresProblem for FitProblem<'_> {
    fn parameter_count(&self) -> usize {
        8 + self.distortion_terms
    }
    fn residual_count(&self) -> usize {
        2 * self.dots.len()
    }
    fn residuals(&self, params: &DVector<f64>, out: &mut DVector<f64>) -> Result<(), LmError> {
        let m = self.map_of(params);
        for (k, dot) in self.dots.iter().enumerate() {
            let x = m
                .image_from_screen(Vector2::from(dot.screen_mm))
                .ok_or_else(|| LmError::Model("a dot maps to infinity".into()))?;
            out[2 * k] = x.x - dot.image_px[0];
            out[2 * k + 1] = x.y - dot.image_px[1];
        }
        Ok(())
    }
}

/// Fits `image_from_screen` for a camera of `width_px` x `height_px` from
/// dot-grid correspondences.
pub fn calibrate_screen(
    dots: &[DotCorrespondence],
    width_px: u32,
    height_px: u32,
    options: &ScreenCalibrationOptions,
) -> Result<ScreenCalibration, LaserCrossError> {
    if dots.len() < MIN_DOTS {
        return Err(LaserCrossError::Calibration(format!(
            "{} dots are too few (at least {MIN_DOTS})",
            dots.len()
        )));
    }
    if let Some(k) = dots
        .iter()
        .position(|d| !(d.screen_mm.iter().chain(&d.image_px).all(|v| v.is_finite())))
    {
        return Err(LaserCrossError::Calibration(format!(
            "dot {k} is not a finite number"
        )));
    }
    let from: Vec<Vector2<f64>> = dots.iter().map(|d| Vector2::from(d.screen_mm)).collect();
    let to: Vec<Vector2<f64>> = dots.iter().map(|d| Vector2::from(d.image_px)).collect();
    let h = homography_dlt(&from, &to)?;
    let mut template = ImageFromScreen::square_on(width_px, height_px, 1.0);
    template.homography = [
        [h[(0, 0)], h[(0, 1)], h[(0, 2)]],
        [h[(1, 0)], h[(1, 1)], h[(1, 2)]],
        [h[(2, 0)], h[(2, 1)], 1.0],
    ];
    let distortion_terms = if options.homography_only {
        0
    } else if options.fit_k3 {
        5
    } else {
        4
    };
    let problem = FitProblem {
        dots,
        template,
        distortion_terms,
    };
    let mut start = DVector::zeros(8 + distortion_terms);
    for k in 0..8 {
        start[k] = h[(k / 3, k % 3)];
    }
    let report = minimize(&problem, &start, &LmOptions::default())
        .map_err(|e| LaserCrossError::Calibration(e.to_string()))?;
    let map = problem.map_of(&report.params);
    map.validate().map_err(LaserCrossError::Calibration)?;
    let mut sum_um2 = 0.0;
    let mut max_um = 0.0f64;
    let mut residuals_px = Vec::with_capacity(dots.len());
    let mut residuals_um = Vec::with_capacity(dots.len());
    for (k, dot) in dots.iter().enumerate() {
        let r = Vector2::new(report.residuals[2 * k], report.residuals[2 * k + 1]);
        residuals_px.push([r.x, r.y]);
        let (_, jac) = map
            .map_with_jacobian(Vector2::from(dot.screen_mm))
            .ok_or_else(|| LaserCrossError::Calibration("a dot maps to infinity".into()))?;
        let on_screen = jac
            .try_inverse()
            .ok_or_else(|| LaserCrossError::Calibration("the map folds at a dot".into()))?
            * r;
        residuals_um.push([on_screen.x * 1000.0, on_screen.y * 1000.0]);
        let um = on_screen.norm() * 1000.0;
        sum_um2 += um * um;
        max_um = max_um.max(um);
    }
    let covariance = report
        .covariance(None)
        .filter(|c| c.iter().all(|v| v.is_finite()));
    let parameter_sigma = covariance
        .as_ref()
        .map(|c| (0..c.nrows()).map(|i| c[(i, i)].sqrt()).collect())
        .unwrap_or_default();
    Ok(ScreenCalibration {
        image_from_screen: map,
        rms_px: report.rms() * std::f64::consts::SQRT_2,
        rms_um: (sum_um2 / dots.len() as f64).sqrt(),
        max_residual_um: max_um,
        parameter_sigma,
        covariance,
        dots: dots.len(),
        residuals_px,
        residuals_um,
    })
}

#[cfg(test)]
mod tests;
