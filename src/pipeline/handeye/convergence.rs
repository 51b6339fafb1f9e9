//! The convergence study of seed 001 Fig. 13: e_m against the number of
//! stations used, for every method.
//!
//! The seed solves with 5 to 100 measurements and plots e_m (eq. 19) of
//! each method. Here the solution from the first k stations is scored on
//! the relative motions of *all* given stations, a fixed evaluation set:
//! scored on its own k stations only, a method fitting few stations would
//! look better than it is (its residuals shrink with the degrees of freedom
//! it spends). The result is plain data for a plot or a table.
use serde::Serialize;

use super::{calibrate_all, motions, residuals, HandEyeOptions, Method, Station};

/// One point of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergencePoint {
    /// Stations used (the first k).
    pub stations: usize,
    /// e_m of each method on the full evaluation set (`None` if the
    /// method failed on these k stations).
    pub e_m: Vec<(Method, Option<f64>)>,
}

/// e_m against station count for every method (see the module
/// documentation). Counts below 3 or above the number of stations are
/// skipped; a count whose subset cannot be solved at all is reported with
/// every method `None`.
pub fn convergence_study(
    stations: &[Station],
    counts: &[usize],
    options: &HandEyeOptions,
) -> Vec<ConvergencePoint> {
    let evaluation = motions::relative_motions(
        stations,
        options.pairs,
        options.min_pair_rotation_deg.to_radians(),
    )
    .motions;
    counts
        .iter()
        .filter(|&&k| k >= 3 && k <= stations.len())
        .map(|&k| {
            let e_m = match calibrate_all(&stations[..k], options) {
                Ok(all) => all
                    .into_iter()
                    .map(|(m, r)| {
                        (
                            m,
                            r.ok()
                                .map(|s| residuals::e_m(&evaluation, &s.flange_from_target)),
                        )
                    })
                    .collect(),
                Err(_) => Method::ALL.into_iter().map(|m| (m, None)).collect(),
            };
            ConvergencePoint { stations: k, e_m }
        })
        .collect()
}
