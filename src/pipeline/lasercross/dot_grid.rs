//! Screen calibration from a camera image of a dot grid (issue #7 item 4):
//! image → dots ([`crate::pipeline::targets`]) → grid indices
//! ([`ordering`]) → `image_from_screen` with lens distortion
//! ([`super::screen_calibration::calibrate_screen`]) with the RMS residual
//! in µm on the screen and the parameters' uncertainties.
//!
//! # The target
//!
//! Bright circular dots of diameter d on a dark screen (back-lit or
//! retro-reflective, as target localisation expects), a square grid of
//! pitch p, with three markers of a larger diameter m at the grid indices
//! (0, 0), (1, 0) and (0, 2) ([`MARKERS`], see [`ordering`] for why these).
//! The grid *defines* the screen's coordinates: the (0, 0) marker is the
//! screen origin, +u points to the (1, 0) marker and +v to the (0, 2)
//! marker, and dot (i, j) is at (i p, j p) mm. The plate may be larger than
//! the camera's field: dots cut by the image border are detected as
//! partial and left out, and the lattice grows around missing dots.
//!
//! # Steps
//!
//! 1. [`locate_targets`] with the chosen [`Method`] (default point-line,
//!    the most precise of the seed-001 methods); partial targets (at the
//!    border, merged) are dropped.
//! 2. [`ordering::index_dots`]: markers, then the lattice.
//! 3. The fit ([`calibrate_screen`]) on (i p, j p) ↔ measured centre.
//! 4. **Circle-centre correction**: a dot's image is an ellipse whose centre
//!    is not the image of the dot's centre ([`circle_image`]; Heikkilä
//!    2000, §3). Each measured centre is corrected by the bias its dot has
//!    under the fitted map, and the fit is repeated
//!    ([`DotGridOptions::bias_iterations`], default 2: the bias depends on
//!    the map only weakly, a second pass changes it by ≪ 0.001 px).
//! 5. **Outliers and garbled grids**: a dot whose residual exceeds 0.25 of
//!    the local pitch means the lattice gave it the wrong index: the grid
//!    is refused ([`DotGridError::GarbledGrid`]). Dots beyond
//!    [`DotGridOptions::outlier_sigma`] robust standard deviations (MAD of
//!    the residual distances) are left out once and the map refitted
//!    (a damaged or half-occluded dot); they are listed.
//!
//! The reported per-dot residuals are model minus corrected measurement,
//! in px and in µm on the screen.

pub mod circle_image;
pub mod ordering;

use std::time::Instant;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::screen_calibration::{
    calibrate_screen, DotCorrespondence, ScreenCalibration, ScreenCalibrationOptions, MIN_DOTS,
};
use super::LaserCrossError;
use crate::pipeline::image::GrayImage;
use crate::pipeline::targets::{locate_targets, Method, Params, TargetError, TargetReport};
use ordering::{index_dots, DetectedDot};

/// Grid indices of the three marker dots: origin, +i, +j (twice).
pub const MARKERS: [[i32; 2]; 3] = [[0, 0], [1, 0], [0, 2]];

/// Fewest indexed dots a calibration accepts: twice the screen
/// calibration's minimum, so that 12 parameters have some redundancy.
pub const MIN_GRID_DOTS: usize = 2 * MIN_DOTS;

/// The printed dot grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DotGridSpec {
    /// Distance between neighbouring dot centres (mm).
    pub pitch_mm: f64,
    /// Diameter of the ordinary dots (mm).
    pub dot_diameter_mm: f64,
    /// Diameter of the three markers (mm).
    pub marker_diameter_mm: f64,
}

impl DotGridSpec {
    /// A grid of `pitch_mm` with dots of 0.4 and markers of 0.6 pitches.
    pub fn with_pitch(pitch_mm: f64) -> Self {
        Self {
            pitch_mm,
            dot_diameter_mm: 0.4 * pitch_mm,
            marker_diameter_mm: 0.6 * pitch_mm,
        }
    }

    /// Checks that the dots fit between each other and the markers differ
    /// from the dots by at least 25 % in diameter.
    pub fn validate(&self) -> Result<(), DotGridError> {
        let bad = |m: &str| Err(DotGridError::InvalidSpec(m.into()));
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.pitch_mm) || !positive(self.dot_diameter_mm) {
            return bad("the pitch and the dot diameter must be positive");
        }
        if !(self.marker_diameter_mm.is_finite()
            && self.marker_diameter_mm >= 1.25 * self.dot_diameter_mm)
        {
            return bad("the markers must be at least 1.25 times the dot diameter");
        }
        if self.marker_diameter_mm >= 0.8 * self.pitch_mm {
            return bad("the markers must be smaller than 0.8 pitches (they would touch)");
        }
        Ok(())
    }

    /// Whether (i, j) is a marker.
    pub fn is_marker(index: [i32; 2]) -> bool {
        MARKERS.contains(&index)
    }

    /// The screen position of dot (i, j) (mm).
    pub fn screen_mm(&self, index: [i32; 2]) -> Vector2<f64> {
        Vector2::new(index[0] as f64, index[1] as f64) * self.pitch_mm
    }

    /// The radius of dot (i, j) (mm).
    pub fn radius_mm(&self, index: [i32; 2]) -> f64 {
        if Self::is_marker(index) {
            self.marker_diameter_mm / 2.0
        } else {
            self.dot_diameter_mm / 2.0
        }
    }
}

impl Default for DotGridSpec {
    /// 5 mm pitch, 2 mm dots, 3 mm markers: 100 px pitch and 20 px dot
    /// radius at the default rig's 20 px/mm, 25 x 21 dots in its field.
    fn default() -> Self {
        Self::with_pitch(5.0)
    }
}

/// Options of [`calibrate_screen_from_image`].
#[derive(Debug, Clone, PartialEq)]
pub struct DotGridOptions {
    /// Target localisation method.
    pub method: Method,
    /// Target detection and fitting parameters.
    pub targets: Params,
    /// Which distortion terms to fit.
    pub calibration: ScreenCalibrationOptions,
    /// Passes of the circle-centre correction (0 = none).
    pub bias_iterations: usize,
    /// Dots beyond this many robust sigmas are left out once.
    pub outlier_sigma: f64,
}

impl Default for DotGridOptions {
    fn default() -> Self {
        Self {
            method: Method::PointLine,
            targets: Params::default(),
            calibration: ScreenCalibrationOptions::default(),
            bias_iterations: 2,
            outlier_sigma: 5.0,
        }
    }
}

/// Errors of the dot-grid calibration.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DotGridError {
    /// The grid description is unusable.
    #[error("invalid dot grid: {0}")]
    InvalidSpec(String),
    /// Target localisation refused its parameters.
    #[error(transparent)]
    Targets(#[from] TargetError),
    /// The image shows no dots at all.
    #[error("no dots found in the image")]
    NoDots,
    /// Too few usable dots.
    #[error("{found} grid dots are too few (at least {needed})")]
    TooFewDots {
        /// Dots found (whole ones, or indexed).
        found: usize,
        /// Dots needed.
        needed: usize,
    },
    /// Not exactly three marker dots.
    #[error("found {found} marker dots; the grid needs exactly 3, at (0,0), (1,0) and (0,2)")]
    MarkerCount {
        /// Markers found.
        found: usize,
    },
    /// Three markers, but not in the expected pattern.
    #[error("marker dots: {0}")]
    MarkerLayout(String),
    /// The dots do not form one consistent lattice.
    #[error("garbled dot grid: {0}")]
    GarbledGrid(String),
    /// The fit failed.
    #[error(transparent)]
    Calibration(#[from] LaserCrossError),
}

/// One indexed dot with its residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GridDot {
    /// Grid index (i, j).
    pub index: [i32; 2],
    /// Position on the screen (mm).
    pub screen_mm: [f64; 2],
    /// The ellipse centre target localisation measured (px).
    pub measured_px: [f64; 2],
    /// The measured centre corrected to the image of the dot's centre (px).
    pub corrected_px: [f64; 2],
    /// Modelled minus corrected centre (px).
    pub residual_px: [f64; 2],
    /// The residual on the screen (µm along u, v).
    pub residual_um: [f64; 2],
    /// Left out of the final fit as an outlier.
    pub outlier: bool,
}

/// Time per step (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct DotGridTiming {
    /// Detection and localisation of the dots.
    pub locate_ms: f64,
    /// Ordering into grid indices.
    pub order_ms: f64,
    /// The fits with the circle-centre correction.
    pub fit_ms: f64,
}

/// The result of a dot-grid calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct DotGridCalibration {
    /// The fitted map with its residuals and covariance (the final fit,
    /// outliers excluded).
    pub calibration: ScreenCalibration,
    /// Every indexed dot, in (j, i) order.
    pub dots: Vec<GridDot>,
    /// Whole dots found by target localisation.
    pub detected: usize,
    /// Partial dots (at the border, merged) left out.
    pub partial: usize,
    /// Whole dots no grid index reached.
    pub off_lattice: usize,
    /// Things to look at (off-lattice dots, outliers, failed fits).
    pub warnings: Vec<String>,
    /// Time per step.
    pub timing: DotGridTiming,
}

/// Calibrates a screen's `image_from_screen` from an image of `spec`'s dot
/// grid (see the module doc).
pub fn calibrate_screen_from_image(
    image: &GrayImage,
    spec: &DotGridSpec,
    options: &DotGridOptions,
) -> Result<DotGridCalibration, DotGridError> {
    spec.validate()?;
    let start = Instant::now();
    let report = locate_targets(image, options.method, &options.targets)?;
    let located = Instant::now();
    let (dots, partial) = whole_dots(&report);
    if report.targets.is_empty() {
        return Err(DotGridError::NoDots);
    }
    if dots.len() < MIN_GRID_DOTS {
        return Err(DotGridError::TooFewDots {
            found: dots.len(),
            needed: MIN_GRID_DOTS,
        });
    }
    let mut result = calibrate_from_dots(&dots, image.width(), image.height(), spec, options)?;
    result.timing.locate_ms = (located - start).as_secs_f64() * 1e3;
    result.detected = dots.len();
    result.partial = partial;
    result.warnings.extend(report.warnings);
    Ok(result)
}

/// The whole dots of a target report (partial ones, at the border or
/// merged, are left out) and the number of partial ones.
pub fn whole_dots(report: &TargetReport) -> (Vec<DetectedDot>, usize) {
    let dots: Vec<DetectedDot> = report
        .targets
        .iter()
        .filter(|t| t.partial.is_none())
        .map(|t| DetectedDot {
            center_px: Vector2::new(t.x, t.y),
            area_px: t.area_px as f64,
        })
        .collect();
    let partial = report.targets.len() - dots.len();
    (dots, partial)
}

/// Steps 2–5 of the module doc on already located whole dots of an image
/// of `width` x `height`.
pub fn calibrate_from_dots(
    dots: &[DetectedDot],
    width: u32,
    height: u32,
    spec: &DotGridSpec,
    options: &DotGridOptions,
) -> Result<DotGridCalibration, DotGridError> {
    spec.validate()?;
    let start = Instant::now();
    let indexing = index_dots(dots, spec.marker_diameter_mm / spec.dot_diameter_mm)?;
    let ordered = Instant::now();
    let indexed = &indexing.indexed;
    if indexed.len() < MIN_GRID_DOTS {
        return Err(DotGridError::TooFewDots {
            found: indexed.len(),
            needed: MIN_GRID_DOTS,
        });
    }
    let mut warnings = Vec::new();
    if indexing.off_lattice > 0 {
        warnings.push(format!(
            "{} dot(s) lie off the grid lattice and were not used",
            indexing.off_lattice
        ));
    }
    let measured: Vec<Vector2<f64>> = indexed.iter().map(|&(k, _)| dots[k].center_px).collect();
    let screen: Vec<Vector2<f64>> = indexed.iter().map(|&(_, i)| spec.screen_mm(i)).collect();
    let radius: Vec<f64> = indexed.iter().map(|&(_, i)| spec.radius_mm(i)).collect();
    let fit = |corrected: &[Vector2<f64>], keep: &[bool]| {
        let correspondences: Vec<DotCorrespondence> = (0..corrected.len())
            .filter(|&k| keep[k])
            .map(|k| DotCorrespondence {
                screen_mm: screen[k].into(),
                image_px: corrected[k].into(),
            })
            .collect();
        calibrate_screen(&correspondences, width, height, &options.calibration)
    };
    let correct = |cal: &ScreenCalibration| -> Result<Vec<Vector2<f64>>, DotGridError> {
        (0..measured.len())
            .map(|k| {
                circle_image::centre_bias_px(&cal.image_from_screen, screen[k], radius[k])
                    .map(|b| measured[k] - b)
                    .ok_or_else(|| {
                        DotGridError::Calibration(LaserCrossError::Calibration(format!(
                            "dot ({}, {}) has no image ellipse under the fitted map",
                            indexed[k].1[0], indexed[k].1[1]
                        )))
                    })
            })
            .collect()
    };
    let mut keep = vec![true; measured.len()];
    let mut corrected = measured.clone();
    let mut cal = fit(&corrected, &keep)?;
    check_lattice(
        &cal,
        &screen,
        &corrected,
        &indexed.iter().map(|d| d.1).collect::<Vec<_>>(),
        spec,
    )?;
    for _ in 0..options.bias_iterations {
        corrected = correct(&cal)?;
        cal = fit(&corrected, &keep)?;
    }
    let outliers = outliers_of(&cal, &screen, &corrected, options.outlier_sigma);
    let outlier_count = outliers.iter().filter(|&&o| o).count();
    if outlier_count > 0 && measured.len() - outlier_count >= MIN_GRID_DOTS {
        keep = outliers.iter().map(|&o| !o).collect();
        cal = fit(&corrected, &keep)?;
        if options.bias_iterations > 0 {
            corrected = correct(&cal)?;
            cal = fit(&corrected, &keep)?;
        }
        let names: Vec<String> = indexed
            .iter()
            .zip(&keep)
            .filter(|(_, &k)| !k)
            .map(|((_, i), _)| format!("({}, {})", i[0], i[1]))
            .collect();
        warnings.push(format!(
            "{} outlier dot(s) left out: {}",
            names.len(),
            names.join(", ")
        ));
    }
    let map = &cal.image_from_screen;
    let mut grid_dots = Vec::with_capacity(measured.len());
    for k in 0..measured.len() {
        let (x, jac) = map
            .map_with_jacobian(screen[k])
            .ok_or_else(|| LaserCrossError::Calibration("a dot maps to infinity".into()))?;
        let r = x - corrected[k];
        let on_screen = jac
            .try_inverse()
            .ok_or_else(|| LaserCrossError::Calibration("the map folds at a dot".into()))?
            * r
            * 1000.0;
        grid_dots.push(GridDot {
            index: indexed[k].1,
            screen_mm: screen[k].into(),
            measured_px: measured[k].into(),
            corrected_px: corrected[k].into(),
            residual_px: r.into(),
            residual_um: on_screen.into(),
            outlier: !keep[k],
        });
    }
    let fitted = Instant::now();
    Ok(DotGridCalibration {
        calibration: cal,
        dots: grid_dots,
        detected: dots.len(),
        partial: 0,
        off_lattice: indexing.off_lattice,
        warnings,
        timing: DotGridTiming {
            locate_ms: 0.0,
            order_ms: (ordered - start).as_secs_f64() * 1e3,
            fit_ms: (fitted - ordered).as_secs_f64() * 1e3,
        },
    })
}

/// The local pitch in px at a screen point.
fn pitch_px(cal: &ScreenCalibration, s: Vector2<f64>, pitch_mm: f64) -> Option<f64> {
    let (_, jac) = cal.image_from_screen.map_with_jacobian(s)?;
    Some(jac.determinant().abs().sqrt() * pitch_mm)
}

/// Refuses a fit in which a dot is a quarter pitch or more from its model:
/// its index is wrong (see the module doc).
fn check_lattice(
    cal: &ScreenCalibration,
    screen: &[Vector2<f64>],
    image: &[Vector2<f64>],
    indices: &[[i32; 2]],
    spec: &DotGridSpec,
) -> Result<(), DotGridError> {
    for k in 0..screen.len() {
        let x = cal.image_from_screen.image_from_screen(screen[k]);
        let pitch = pitch_px(cal, screen[k], spec.pitch_mm);
        let (Some(x), Some(pitch)) = (x, pitch) else {
            return Err(DotGridError::GarbledGrid(format!(
                "dot ({}, {}) has no image under the fitted map",
                indices[k][0], indices[k][1]
            )));
        };
        let r = (x - image[k]).norm();
        if r > 0.25 * pitch {
            return Err(DotGridError::GarbledGrid(format!(
                "dot ({}, {}) at ({:.1}, {:.1}) px is {r:.1} px from where the grid puts it ({:.2} pitches)",
                indices[k][0],
                indices[k][1],
                image[k].x,
                image[k].y,
                r / pitch
            )));
        }
    }
    Ok(())
}

/// Which dots lie beyond `limit` robust sigmas from their model; σ per
/// coordinate from the median residual distance.
fn outliers_of(
    cal: &ScreenCalibration,
    screen: &[Vector2<f64>],
    image: &[Vector2<f64>],
    limit: f64,
) -> Vec<bool> {
    let distances: Vec<f64> = (0..screen.len())
        .map(|k| {
            cal.image_from_screen
                .image_from_screen(screen[k])
                .map_or(f64::INFINITY, |x| (x - image[k]).norm())
        })
        .collect();
    let mut sorted = distances.clone();
    sorted.sort_by(f64::total_cmp);
    // The distance of a 2D Gaussian residual is Rayleigh: its median is
    // σ √(2 ln 2) = 1.1774 σ.
    let sigma = sorted[sorted.len() / 2] / 1.1774;
    distances
        .iter()
        .map(|&d| d > limit * sigma.max(1e-6))
        .collect()
}

#[cfg(test)]
mod tests;
