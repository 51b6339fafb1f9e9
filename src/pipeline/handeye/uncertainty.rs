//! The uncertainty of X and Y from the refined problem's covariance.
//!
//! [`super::refined`] returns Σ = s² (JᵀJ)⁻¹ over
//! (δt_X, δφ_X, δt_Y, δφ_Y): translations in mm along, and small rotations
//! in rad about, the axes of the parent frame (flange for X, measurement
//! frame for Y). This splits Σ into the two 6x6 diagonal blocks and turns
//! their diagonals into 1-sigma values per axis in mm and degrees. It is a
//! first-order (linearised) estimate that assumes the residual scales σ_t,
//! σ_r are right; the test in `mod.rs` checks it against the spread of
//! 200 seeded repetitions.
use nalgebra::{DMatrix, Matrix6};
use serde::Serialize;

/// The uncertainty of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseUncertainty {
    /// 6x6 covariance of (δx, δy, δz mm, δrx, δry, δrz rad).
    pub covariance: Matrix6<f64>,
    /// 1-sigma translation per axis (mm).
    pub sigma_mm: [f64; 3],
    /// 1-sigma rotation about each axis (deg).
    pub sigma_deg: [f64; 3],
}

/// The uncertainties of X and Y.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Uncertainty {
    /// Of X = `flange_from_target`, in the flange frame.
    pub flange_from_target: PoseUncertainty,
    /// Of Y = `meas_from_base`, in the measurement frame.
    pub meas_from_base: PoseUncertainty,
}

fn block(cov: &DMatrix<f64>, offset: usize) -> PoseUncertainty {
    let c = Matrix6::from_fn(|i, j| cov[(offset + i, offset + j)]);
    PoseUncertainty {
        covariance: c,
        sigma_mm: [0, 1, 2].map(|k| c[(k, k)].sqrt()),
        sigma_deg: [3, 4, 5].map(|k| c[(k, k)].sqrt().to_degrees()),
    }
}

/// Splits the refined 12x12 covariance. `None` if it is not 12x12.
pub fn from_covariance(cov: &DMatrix<f64>) -> Option<Uncertainty> {
    (cov.nrows() == 12 && cov.ncols() == 12).then(|| Uncertainty {
        flange_from_target: block(cov, 0),
        meas_from_base: block(cov, 6),
    })
}
