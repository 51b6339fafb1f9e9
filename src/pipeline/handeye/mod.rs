//! Hand-eye calibration: the flange-to-target transform X and the
//! measurement-to-base transform Y from robot and measured poses
//! (seed 001 §3.4, §4.1, §4.3; FORMATS.md `handeye`).
//!
//! # Model
//!
//! A station i pairs the robot's reported flange pose robot_i =
//! `base_from_flange` with the measured target pose meas_i =
//! `meas_from_target`. The unknowns are X = `flange_from_target` (the
//! target, e.g. the spindle's retro-reflective targets, on the flange) and
//! Y = `meas_from_base` (where the robot stands in the tracker or stereo
//! frame):
//!
//! meas_i = Y · robot_i · X          (AX = YB form, seed §4.1)
//!
//! and between two stations Y cancels (seed eq. 16–17, [`motions`]):
//!
//! A X = X B,  A = robot_j⁻¹ robot_i,  B = meas_j⁻¹ meas_i.
//!
//! # Methods
//!
//! | name | kind | file |
//! |---|---|---|
//! | `tsai` | AX=XB, separable, modified Rodrigues | [`tsai`] |
//! | `park` | AX=XB, separable, Lie algebra | [`park`] |
//! | `horaud` | AX=XB, separable, quaternion eigenproblem | [`horaud`] |
//! | `andreff` | AX=XB, Kronecker linear system | [`andreff`] |
//! | `daniilidis` | AX=XB, dual quaternions | [`daniilidis`] |
//! | `chou-kamel` | AX=XB, separable, quaternion SVD | [`chou_kamel`] |
//! | `lu-chou` | AX=XB, eight-space quaternion system | [`lu_chou`] |
//! | `li` | AX=YB, Kronecker, X and Y at once | [`li`] |
//! | `shah` | AX=YB, Kronecker singular vectors | [`shah`] |
//! | `refined` | AX=YB, nonlinear robust LS from `li` | [`refined`], [`refined_jacobian`] |
//! | `eiv` | AX=YB, errors-in-variables ML over X, Y and the true robot poses, noise levels by REML | [`eiv`], [`eiv_blocks`], [`eiv_variance`] |
//!
//! AX = XB methods find X from relative motions; Y then follows as the
//! SE(3) mean of meas_i X⁻¹ robot_i⁻¹ ([`separable`]). `refined` models
//! the measurement noise as isotropic either in the measurement or in the
//! target frame and picks the more likely one ([`refined::NoiseFrame`]);
//! its covariance gives the uncertainty of X and Y ([`uncertainty`]).
//! `eiv` also treats the reported robot poses as noisy (the n true poses
//! are unknowns, eliminated per station) and estimates the four noise
//! levels from the data unless they are given ([`EivOptions`]).
//!
//! # What is observable
//!
//! X's rotation needs two relative motions with non-parallel rotation
//! axes; pure translations determine nothing about it, and parallel axes
//! leave the rotation about them and the translation along them free. The
//! checks ([`stations`], [`diagnostics`]) refuse what cannot be determined
//! (fewer than 3 stations, repeated stations, no rotation, parallel axes)
//! naming the row, and warn about what is merely weak. Everything is linear
//! in the number of stations by default (consecutive pairs, streamed QR).
//!
//! # Seed corrections
//!
//! The seed's e_m (eq. 18–19) turns the matrix difference E_i into a
//! vector without saying how; [`residuals`] fixes it as FORMATS.md does.
//! The seed writes AX = XB with A the stereo and B the tracker pose; here A
//! is always the robot side so that X is `flange_from_target`.
use nalgebra::Isometry3;
use serde::Serialize;
use thiserror::Error;

pub mod andreff;
pub mod chou_kamel;
pub mod convergence;
pub mod daniilidis;
pub mod diagnostics;
pub mod eiv;
pub mod eiv_blocks;
pub mod eiv_variance;
pub mod horaud;
pub mod li;
pub mod lu_chou;
pub mod motions;
pub mod noise_frame;
pub mod park;
mod quaternion_matrices;
pub mod refined;
pub mod refined_jacobian;
pub mod residuals;
pub mod separable;
pub mod shah;
pub mod stations;
mod tall_system;
pub mod tsai;
pub mod uncertainty;

pub use diagnostics::{MotionDiagnostics, Warning};
pub use eiv::EivOptions;
pub use eiv_variance::NoiseEstimate;
pub use motions::{PairSelection, RelativeMotion};
pub use residuals::{ResidualSummary, StationResidual};
pub use stations::{stations_from_poses, validate_stations, Station};
pub use uncertainty::{PoseUncertainty, Uncertainty};

use crate::pipeline::levenberg_marquardt::LmError;

/// Errors of hand-eye calibration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum HandEyeError {
    /// Fewer than [`stations::MIN_STATIONS`] stations.
    #[error("{found} stations given; at least 3 with non-parallel rotation axes are needed")]
    TooFewStations {
        /// Stations given.
        found: usize,
    },
    /// Robot and measured pose lists of different lengths.
    #[error("{robot} robot poses but {meas} measured poses; every station needs both")]
    LengthMismatch {
        /// Robot poses given.
        robot: usize,
        /// Measured poses given.
        meas: usize,
    },
    /// A translation too large to be a pose in a robot cell.
    #[error(
        "row {row}: the {which} translation is {norm_mm:e} mm, not a plausible pose (limit 1e9 mm)"
    )]
    ImplausibleTranslation {
        /// The station's row.
        row: u64,
        /// "robot" or "meas".
        which: &'static str,
        /// Its length (mm).
        norm_mm: f64,
    },
    /// A pose with a NaN or infinite number.
    #[error("row {row}: the {which} pose has a component that is not a finite number")]
    NotFinitePose {
        /// The station's row.
        row: u64,
        /// "robot" or "meas".
        which: &'static str,
    },
    /// A quaternion whose norm is not 1 (within 1e-6).
    #[error("row {row}: the {which} quaternion has norm {norm:.9}, not 1")]
    NotUnitQuaternion {
        /// The station's row.
        row: u64,
        /// "robot" or "meas".
        which: &'static str,
        /// The norm found.
        norm: f64,
    },
    /// The same station twice.
    #[error(
        "row {row} repeats the station of row {first_row} (identical robot and measured poses)"
    )]
    DuplicateStation {
        /// The repeating row.
        row: u64,
        /// The row it repeats.
        first_row: u64,
    },
    /// No relative motion rotates enough (pure translations, or the same
    /// orientation at every station).
    #[error("no two stations differ in rotation by at least {min_rotation_deg}° (pure translations cannot determine X); rows {first_row}-{last_row}")]
    NoRotation {
        /// The minimum rotation (deg).
        min_rotation_deg: f64,
        /// First station row.
        first_row: u64,
        /// Last station row.
        last_row: u64,
    },
    /// Only one usable relative motion.
    #[error("only {kept} station pair rotates by at least {min_rotation_deg}° ({dropped} dropped); two motions with non-parallel axes are needed")]
    TooFewMotions {
        /// Motions kept.
        kept: usize,
        /// Motions dropped.
        dropped: usize,
        /// The minimum rotation (deg).
        min_rotation_deg: f64,
    },
    /// All rotation axes parallel.
    #[error("the rotation axes of all station pairs are parallel (spread {spread_deg:.4}°): X cannot be determined; rotate about a second axis")]
    ParallelAxes {
        /// Axis spread (deg).
        spread_deg: f64,
    },
    /// All-pairs motions requested for too many stations.
    #[error("all station pairs of {stations} stations would be {pairs} motions; use consecutive pairs above {max} stations")]
    TooManyPairs {
        /// Stations given.
        stations: usize,
        /// Pairs that would be built.
        pairs: usize,
        /// The largest station count allowed with all pairs.
        max: usize,
    },
    /// A linear system without a unique solution.
    #[error("{0}")]
    Singular(&'static str),
    /// A solver produced NaN or infinity.
    #[error("the solution is not finite")]
    NotFinite,
    /// A given noise level that is not a positive number.
    #[error("the given {which} noise sigma {value} must be a finite, positive number")]
    BadNoiseSigma {
        /// Which component.
        which: &'static str,
        /// The value given.
        value: f64,
    },
    /// The nonlinear refinement failed.
    #[error("refinement failed: {0}")]
    Refinement(LmError),
}

/// A hand-eye method (FORMATS.md names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Method {
    /// Tsai–Lenz 1989.
    Tsai,
    /// Park–Martin 1994.
    Park,
    /// Horaud–Dornaika 1995.
    Horaud,
    /// Andreff–Horaud–Espiau 1999.
    Andreff,
    /// Daniilidis 1999.
    Daniilidis,
    /// Chou–Kamel 1991.
    ChouKamel,
    /// Lu–Chou 1995.
    LuChou,
    /// Li–Wang–Wu 2010 (Kronecker, X and Y).
    Li,
    /// Shah 2013 (Kronecker, X and Y).
    Shah,
    /// Nonlinear robust least squares over X and Y from `li`.
    Refined,
    /// Errors-in-variables maximum likelihood over X, Y and the true
    /// robot poses, the noise levels estimated (REML) or given.
    Eiv,
}

impl Method {
    /// Every method, in FORMATS.md order.
    pub const ALL: [Method; 11] = [
        Method::Tsai,
        Method::Park,
        Method::Horaud,
        Method::Andreff,
        Method::Daniilidis,
        Method::ChouKamel,
        Method::LuChou,
        Method::Li,
        Method::Shah,
        Method::Refined,
        Method::Eiv,
    ];

    /// The FORMATS.md name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Tsai => "tsai",
            Method::Park => "park",
            Method::Horaud => "horaud",
            Method::Andreff => "andreff",
            Method::Daniilidis => "daniilidis",
            Method::ChouKamel => "chou-kamel",
            Method::LuChou => "lu-chou",
            Method::Li => "li",
            Method::Shah => "shah",
            Method::Refined => "refined",
            Method::Eiv => "eiv",
        }
    }

    /// The method of a FORMATS.md name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether the method solves X and Y together from absolute poses.
    pub fn is_simultaneous(self) -> bool {
        matches!(
            self,
            Method::Li | Method::Shah | Method::Refined | Method::Eiv
        )
    }
}

/// Settings of a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEyeOptions {
    /// Which station pairs become relative motions.
    pub pairs: PairSelection,
    /// Pairs whose robot rotation is below this are dropped (deg).
    pub min_pair_rotation_deg: f64,
    /// Huber loss in `refined` (otherwise plain least squares).
    pub robust: bool,
    /// Where `refined` and `eiv` model the measurement noise as isotropic.
    pub noise_frame: refined::NoiseFrame,
    /// The noise levels `eiv` takes as given (the rest it estimates).
    pub eiv: EivOptions,
}

impl Default for HandEyeOptions {
    fn default() -> Self {
        Self {
            pairs: PairSelection::Consecutive,
            min_pair_rotation_deg: 1.0,
            robust: true,
            noise_frame: refined::NoiseFrame::Auto,
            eiv: EivOptions::default(),
        }
    }
}

/// A calibration result, plain data for the CLI and the wizard.
#[derive(Debug, Clone, PartialEq)]
pub struct HandEyeSolution {
    /// The method used.
    pub method: Method,
    /// X = `flange_from_target`.
    pub flange_from_target: Isometry3<f64>,
    /// Y = `meas_from_base`.
    pub meas_from_base: Isometry3<f64>,
    /// e_m, RMS mm, RMS deg.
    pub residual: ResidualSummary,
    /// Every station's residual (outliers flagged).
    pub stations: Vec<StationResidual>,
    /// The motion diagnostics (before solving).
    pub diagnostics: MotionDiagnostics,
    /// Warnings (degenerate but solvable sets, outliers).
    pub warnings: Vec<Warning>,
    /// The uncertainty of X and Y (`refined` and `eiv`).
    pub uncertainty: Option<Uncertainty>,
    /// The noise frame `refined` or `eiv` chose (`None` for the others).
    pub noise_frame: Option<refined::NoiseFrame>,
    /// The noise levels `eiv` estimated or was given, with their σ.
    pub noise: Option<NoiseEstimate>,
}

/// Validated stations and their motions, shared by all methods.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared<'a> {
    /// The stations.
    pub stations: &'a [Station],
    /// The relative motions used.
    pub motions: Vec<RelativeMotion>,
    /// Motion diagnostics.
    pub diagnostics: MotionDiagnostics,
    /// Warnings found before solving.
    pub warnings: Vec<Warning>,
}

/// Validates the stations, builds the motions and refuses sets that cannot
/// determine X (see the module documentation).
pub fn prepare<'a>(
    stations: &'a [Station],
    options: &HandEyeOptions,
) -> Result<Prepared<'a>, HandEyeError> {
    validate_stations(stations)?;
    if options.pairs == PairSelection::AllPairs && stations.len() > motions::MAX_ALL_PAIRS_STATIONS
    {
        return Err(HandEyeError::TooManyPairs {
            stations: stations.len(),
            pairs: stations.len() * (stations.len() - 1) / 2,
            max: motions::MAX_ALL_PAIRS_STATIONS,
        });
    }
    let min_rad = options.min_pair_rotation_deg.to_radians();
    let set = motions::relative_motions(stations, options.pairs, min_rad);
    let first_row = stations.first().map_or(0, |s| s.row);
    let last_row = stations.last().map_or(0, |s| s.row);
    if set.motions.is_empty() {
        return Err(HandEyeError::NoRotation {
            min_rotation_deg: options.min_pair_rotation_deg,
            first_row,
            last_row,
        });
    }
    if set.motions.len() < 2 {
        return Err(HandEyeError::TooFewMotions {
            kept: set.motions.len(),
            dropped: set.dropped,
            min_rotation_deg: options.min_pair_rotation_deg,
        });
    }
    let (diagnostics, mut warnings) = diagnostics::diagnose_motions(&set.motions);
    if diagnostics.axis_spread_deg < diagnostics::PARALLEL_AXES_ERROR_DEG {
        return Err(HandEyeError::ParallelAxes {
            spread_deg: diagnostics.axis_spread_deg,
        });
    }
    if stations.len() < diagnostics::FEW_STATIONS_WARNING {
        warnings.insert(
            0,
            Warning::FewStations {
                count: stations.len(),
            },
        );
    }
    if set.dropped > 0 {
        warnings.push(Warning::PairsDropped {
            dropped: set.dropped,
            kept: set.motions.len(),
            min_rotation_deg: options.min_pair_rotation_deg,
        });
    }
    Ok(Prepared {
        stations,
        motions: set.motions,
        diagnostics,
        warnings,
    })
}

/// X, Y and (for `refined` and `eiv`) their uncertainty, noise frame and
/// (`eiv`) noise levels.
type Solved = (
    Isometry3<f64>,
    Isometry3<f64>,
    Option<Uncertainty>,
    Option<refined::NoiseFrame>,
    Option<NoiseEstimate>,
);

/// Each method with its solution or its error, in [`Method::ALL`] order.
pub type MethodResults = Vec<(Method, Result<HandEyeSolution, HandEyeError>)>;

/// X (and Y where the method gives it) of one method on prepared data.
/// `li_start` lets `refined` reuse an already computed `li` solution.
fn solve_method(
    prepared: &Prepared<'_>,
    method: Method,
    options: &HandEyeOptions,
    li_start: Option<(Isometry3<f64>, Isometry3<f64>)>,
) -> Result<Solved, HandEyeError> {
    let motions = &prepared.motions;
    let stations = prepared.stations;
    let x_only = |x: Isometry3<f64>| -> Result<_, HandEyeError> {
        let y = separable::meas_from_base_given_x(stations, &x)?;
        Ok((x, y, None, None, None))
    };
    match method {
        Method::Tsai => x_only(tsai::solve(motions)?),
        Method::Park => x_only(park::solve(motions)?),
        Method::Horaud => x_only(horaud::solve(motions)?),
        Method::Andreff => x_only(andreff::solve(motions)?),
        Method::Daniilidis => x_only(daniilidis::solve(motions)?),
        Method::ChouKamel => x_only(chou_kamel::solve(motions)?),
        Method::LuChou => x_only(lu_chou::solve(motions)?),
        Method::Li => {
            let (x, y) = li::solve(stations)?;
            Ok((x, y, None, None, None))
        }
        Method::Shah => {
            let (x, y) = shah::solve(stations)?;
            Ok((x, y, None, None, None))
        }
        Method::Refined => {
            let (x0, y0) = match li_start {
                Some(start) => start,
                None => li::solve(stations)?,
            };
            let fit = refined::refine(stations, &x0, &y0, options.robust, options.noise_frame)?;
            let uncertainty = fit
                .covariance
                .as_ref()
                .and_then(uncertainty::from_covariance);
            Ok((
                fit.flange_from_target,
                fit.meas_from_base,
                uncertainty,
                Some(fit.frame),
                None,
            ))
        }
        Method::Eiv => {
            let (x0, y0) = match li_start {
                Some(start) => start,
                None => li::solve(stations)?,
            };
            let fit = eiv::fit(
                stations,
                &x0,
                &y0,
                options.robust,
                options.noise_frame,
                &options.eiv,
            )?;
            let uncertainty = fit
                .covariance
                .as_ref()
                .and_then(uncertainty::from_covariance);
            Ok((
                fit.flange_from_target,
                fit.meas_from_base,
                uncertainty,
                Some(fit.frame),
                Some(fit.noise),
            ))
        }
    }
}

fn finish(prepared: &Prepared<'_>, method: Method, solved: Solved) -> HandEyeSolution {
    let (x, y, uncertainty, noise_frame, noise) = solved;
    let (residual, mut per_station) =
        residuals::evaluate(prepared.stations, &prepared.motions, &x, &y);
    let mut warnings = prepared.warnings.clone();
    warnings.extend(diagnostics::flag_outliers(&mut per_station));
    if let Some(n) = &noise {
        warnings.extend(n.inseparable.iter().map(|set| Warning::InseparableNoise {
            components: set.join(" and "),
        }));
    }
    HandEyeSolution {
        method,
        flange_from_target: x,
        meas_from_base: y,
        residual,
        stations: per_station,
        diagnostics: prepared.diagnostics.clone(),
        warnings,
        uncertainty,
        noise_frame,
        noise,
    }
}

/// Calibrates X and Y from `stations` with one method.
pub fn calibrate(
    stations: &[Station],
    method: Method,
    options: &HandEyeOptions,
) -> Result<HandEyeSolution, HandEyeError> {
    let prepared = prepare(stations, options)?;
    let solved = solve_method(&prepared, method, options, None)?;
    Ok(finish(&prepared, method, solved))
}

/// Every method on the same stations (for the comparison table). A method
/// that fails on this data gives its error in its slot; the set itself
/// being unusable is the outer error.
pub fn calibrate_all(
    stations: &[Station],
    options: &HandEyeOptions,
) -> Result<MethodResults, HandEyeError> {
    let prepared = prepare(stations, options)?;
    let mut li_start = None;
    let mut out = Vec::with_capacity(Method::ALL.len());
    for method in Method::ALL {
        let solved = solve_method(&prepared, method, options, li_start);
        if let (Method::Li, Ok((x, y, _, _, _))) = (method, &solved) {
            li_start = Some((*x, *y));
        }
        out.push((method, solved.map(|s| finish(&prepared, method, s))));
    }
    Ok(out)
}

#[cfg(test)]
mod degenerate_tests;
#[cfg(test)]
mod eiv_tests;
#[cfg(test)]
mod exact_tests;
#[cfg(test)]
mod opencv_tests;
#[cfg(test)]
mod rig_comparison_tests;
#[cfg(test)]
mod test_support;
#[cfg(test)]
mod uncertainty_tests;
