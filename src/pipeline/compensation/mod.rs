//! Error compensation of a measuring system against a reference instrument
//! (seed 000, "High-Fidelity Error Compensation using the CSF-PPSO-ESN
//! Algorithm" and "System Calibration").
//!
//! A calibration session moves a stage through a set of stops; at each stop
//! the reference (laser interferometer, theodolite) and the system under
//! calibration (the laser-cross fixture) read the same attained position.
//! The error `e = measured − reference` is modelled as a function of the
//! *measured* value — the only thing known when the model is applied — and,
//! where it matters, of the direction of travel and of the order of the
//! moves. Compensation subtracts the modelled error:
//! `compensated = measured − ΔS(measured, direction) − ESN residual`.
//!
//! The parts, one file each:
//! - [`bspline`]: the cubic B-spline basis (Cox–de Boor), its derivatives
//!   and the exact roughness (∫ s''²) Gram matrix;
//! - [`csf`]: the penalised, robust (bisquare) least-squares spline fit of
//!   the error with a direction-of-travel term (the seed's CSF);
//! - [`ppso`]: the Pareto particle swarm choosing knots and smoothing;
//! - [`esn`]: the leaky-integrator echo state network learning the
//!   sequence-dependent residual;
//! - [`polynomial`] and [`smoothing_spline`]: the baselines;
//! - [`model`]: fitting a named model to an axis table and applying it with
//!   the fitted range enforced;
//! - [`ablation`]: the held-out comparison that chooses the default model;
//! - [`air_refraction`]: the interferometer's environment corrections
//!   (Edlén refractive index, thermal expansion to 20 °C).
//!
//! Units: an axis `x`, `y`, `z` is in mm, `a`, `b`, `c` in degrees
//! (FORMATS.md), inside the pipeline as at the file edge.

pub mod ablation;
pub mod air_refraction;
pub mod bspline;
pub mod csf;
pub mod esn;
pub mod model;
pub mod polynomial;
pub mod ppso;
pub mod smoothing_spline;

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use model::{apply_axis, fit_axis, AxisModel, Correction, ModelKind};

/// Largest displacement (mm, relative to the calibration zero) the rig can
/// measure: the laser-cross screens see the fixture over ±50 mm around its
/// home (the seed's 0–70 mm stage travel centred on home is ±35 mm).
pub const MAX_DISPLACEMENT_MM: f64 = 50.0;

/// Largest angle (deg) an angle axis may hold.
pub const MAX_ANGLE_DEG: f64 = 180.0;

/// Errors of the compensation pipeline. `row` fields are indices into the
/// table's rows as given, so the file layer can name the line.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CompensationError {
    /// Too few rows or distinct positions for the model's unknowns.
    #[error("axis {axis}: {rows} rows at {positions} distinct positions, the model needs at least {needed} positions")]
    TooFewRows {
        /// The axis.
        axis: Axis,
        /// Rows given.
        rows: usize,
        /// Distinct positions (after merging those closer than a
        /// thousandth of the span).
        positions: usize,
        /// What the model needs.
        needed: usize,
    },
    /// Only one run: nothing to hold out, so no model can be validated.
    #[error("axis {axis}: only run {run}; at least two runs are needed (one is held out to validate the model)")]
    OneRun {
        /// The axis.
        axis: Axis,
        /// The only run.
        run: u32,
    },
    /// A run's step numbers are not 1, 2, … n.
    #[error("axis {axis}: run {run}: step {step} {problem}")]
    BadStep {
        /// The axis.
        axis: Axis,
        /// The run.
        run: u32,
        /// The offending step.
        step: u32,
        /// "is repeated" or "is missing".
        problem: &'static str,
        /// Index of the offending row (the first row after a gap).
        row: usize,
    },
    /// A value is not finite or outside what the axis can hold.
    #[error("axis {axis}: {what} {value} {problem}")]
    BadValue {
        /// The axis.
        axis: Axis,
        /// "measured" or "reference".
        what: &'static str,
        /// The value.
        value: f64,
        /// Why it is refused.
        problem: String,
        /// Index of the row.
        row: usize,
    },
    /// At apply time: a measured value outside the fitted range.
    #[error("axis {axis}: measured {value} is outside the fitted range [{min}, {max}] (the model does not extrapolate)")]
    OutOfRange {
        /// The axis.
        axis: Axis,
        /// The value.
        value: f64,
        /// Lower end of the fitted range.
        min: f64,
        /// Upper end.
        max: f64,
        /// Index of the row.
        row: usize,
    },
    /// A linear system had no unique solution.
    #[error("axis {axis}: {message}")]
    Singular {
        /// The axis.
        axis: Axis,
        /// What could not be solved.
        message: String,
    },
    /// A model file's parts do not fit together (wrong lengths, bad knots).
    #[error("inconsistent model: {0}")]
    BadModel(String),
}

/// An axis of a calibration table (FORMATS.md): displacement along X, Y, Z
/// (mm) or rotation about X, Y, Z (deg).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Axis {
    /// Displacement along X (mm).
    X,
    /// Displacement along Y (mm).
    Y,
    /// Displacement along Z (mm).
    Z,
    /// Rotation about X (deg).
    A,
    /// Rotation about Y (deg).
    B,
    /// Rotation about Z (deg).
    C,
}

impl Axis {
    /// Every axis in file order.
    pub const ALL: [Axis; 6] = [Axis::X, Axis::Y, Axis::Z, Axis::A, Axis::B, Axis::C];

    /// The name in files (`x` … `c`).
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
            Axis::A => "a",
            Axis::B => "b",
            Axis::C => "c",
        }
    }

    /// The axis of a file name.
    pub fn parse(name: &str) -> Option<Axis> {
        Axis::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Whether values are angles (deg) rather than displacements (mm).
    pub fn is_angle(self) -> bool {
        matches!(self, Axis::A | Axis::B | Axis::C)
    }

    /// The unit of values ("mm" or "deg").
    pub fn unit(self) -> &'static str {
        if self.is_angle() {
            "deg"
        } else {
            "mm"
        }
    }

    /// The largest |value| the axis may hold.
    pub fn max_abs(self) -> f64 {
        if self.is_angle() {
            MAX_ANGLE_DEG
        } else {
            MAX_DISPLACEMENT_MM
        }
    }
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The stage's direction of travel on arriving at a stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Direction {
    /// Arrived moving up (a run's first stop counts as forward).
    Forward,
    /// Arrived moving down.
    Backward,
}

impl Direction {
    /// The name in files.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Forward => "forward",
            Direction::Backward => "backward",
        }
    }

    /// +½ forward, −½ backward: the weight of the direction term, so that
    /// the forward error is `mean + diff/2` and the backward one
    /// `mean − diff/2`.
    pub fn half_sign(self) -> f64 {
        match self {
            Direction::Forward => 0.5,
            Direction::Backward => -0.5,
        }
    }
}

/// One stop of a calibration run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSample {
    /// Run number (1, 2, …).
    pub run: u32,
    /// Step within the run (1, 2, …: the time order).
    pub step: u32,
    /// Direction of travel on arrival.
    pub direction: Direction,
    /// The reference instrument's reading.
    pub reference: f64,
    /// The system's reading.
    pub measured: f64,
}

impl CalibrationSample {
    /// The error `measured − reference`.
    pub fn error(&self) -> f64 {
        self.measured - self.reference
    }
}

/// One axis of a calibration table, in the order the rows were given.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisTable {
    /// The axis.
    pub axis: Axis,
    /// The stops.
    pub samples: Vec<CalibrationSample>,
}

/// One reading to compensate (MEAS.csv): no reference, no direction (it
/// follows from the order of the steps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredSample {
    /// Run number.
    pub run: u32,
    /// Step within the run.
    pub step: u32,
    /// The system's reading.
    pub measured: f64,
}

/// The directions of travel of readings from their order: within each run
/// (in step order) a stop reached from a lower value is forward, from a
/// higher one backward, the first stop forward (FORMATS.md). Returned in
/// the input's order.
pub fn directions_from_order(samples: &[MeasuredSample]) -> Vec<Direction> {
    let order = time_order(samples.iter().map(|s| (s.run, s.step)));
    let mut out = vec![Direction::Forward; samples.len()];
    let mut previous: Option<(u32, f64)> = None;
    for &i in &order {
        let s = samples[i];
        out[i] = match previous {
            Some((run, value)) if run == s.run && s.measured < value => Direction::Backward,
            _ => Direction::Forward,
        };
        previous = Some((s.run, s.measured));
    }
    out
}

/// Indices of rows sorted by (run, step): the time order of a session.
pub fn time_order(keys: impl Iterator<Item = (u32, u32)>) -> Vec<usize> {
    let keys: Vec<(u32, u32)> = keys.collect();
    let mut order: Vec<usize> = (0..keys.len()).collect();
    order.sort_by_key(|&i| keys[i]);
    order
}

/// Checks a table for the bad inputs of issue 16: values not finite or
/// beyond the axis' range, runs whose steps are not 1…n, a single run.
pub fn validate(table: &AxisTable) -> Result<(), CompensationError> {
    let axis = table.axis;
    for (row, s) in table.samples.iter().enumerate() {
        for (what, value) in [("measured", s.measured), ("reference", s.reference)] {
            if !value.is_finite() {
                return Err(CompensationError::BadValue {
                    axis,
                    what,
                    value,
                    problem: "is not a finite number".into(),
                    row,
                });
            }
            if value.abs() > axis.max_abs() {
                return Err(CompensationError::BadValue {
                    axis,
                    what,
                    value,
                    problem: format!(
                        "is beyond the rig's range ±{} {}",
                        axis.max_abs(),
                        axis.unit()
                    ),
                    row,
                });
            }
        }
    }
    validate_steps(
        axis,
        &table
            .samples
            .iter()
            .map(|s| (s.run, s.step))
            .collect::<Vec<_>>(),
    )?;
    let first_run = table.samples.first().map(|s| s.run).unwrap_or(1);
    if table.samples.iter().all(|s| s.run == first_run) {
        return Err(CompensationError::OneRun {
            axis,
            run: first_run,
        });
    }
    Ok(())
}

/// Every run's steps are exactly 1, 2, … n (each once).
pub fn validate_steps(axis: Axis, keys: &[(u32, u32)]) -> Result<(), CompensationError> {
    let order = time_order(keys.iter().copied());
    let mut k = 0;
    while k < order.len() {
        let run = keys[order[k]].0;
        let mut expected = 1u32;
        while k < order.len() && keys[order[k]].0 == run {
            let (_, step) = keys[order[k]];
            if step != expected {
                let (step, problem) = if step < expected {
                    (step, "is repeated")
                } else {
                    (expected, "is missing")
                };
                return Err(CompensationError::BadStep {
                    axis,
                    run,
                    step,
                    problem,
                    row: order[k],
                });
            }
            expected += 1;
            k += 1;
        }
    }
    Ok(())
}

/// RMS of a slice (0 for an empty one).
pub fn rms(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt()
}

/// Largest |value| of a slice (0 for an empty one).
pub fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(run: u32, step: u32, measured: f64) -> CalibrationSample {
        CalibrationSample {
            run,
            step,
            direction: Direction::Forward,
            reference: measured,
            measured,
        }
    }

    #[test]
    fn directions_follow_the_order_of_the_steps_within_each_run() {
        let s = |run, step, measured| MeasuredSample {
            run,
            step,
            measured,
        };
        // Given out of order: run 1 goes 0, 5, 3; run 2 starts high.
        let rows = [
            s(1, 2, 5.0),
            s(1, 1, 0.0),
            s(2, 1, 9.0),
            s(1, 3, 3.0),
            s(2, 2, 1.0),
        ];
        use Direction::*;
        assert_eq!(
            directions_from_order(&rows),
            vec![Forward, Forward, Forward, Backward, Backward]
        );
    }

    #[test]
    fn bad_tables_are_refused_with_the_row() {
        let mut t = AxisTable {
            axis: Axis::X,
            samples: vec![sample(1, 1, 0.0), sample(1, 2, 1.0), sample(2, 1, 0.0)],
        };
        assert!(validate(&t).is_ok());
        t.samples[1].step = 1;
        assert!(matches!(
            validate(&t),
            Err(CompensationError::BadStep {
                run: 1,
                step: 1,
                problem: "is repeated",
                row: 1,
                ..
            })
        ));
        t.samples[1].step = 3;
        assert!(matches!(
            validate(&t),
            Err(CompensationError::BadStep {
                step: 2,
                problem: "is missing",
                row: 1,
                ..
            })
        ));
        t.samples[1].step = 2;
        t.samples[2].measured = 60.0;
        assert!(matches!(
            validate(&t),
            Err(CompensationError::BadValue {
                what: "measured",
                row: 2,
                ..
            })
        ));
        t.samples[2].measured = f64::NAN;
        assert!(matches!(
            validate(&t),
            Err(CompensationError::BadValue { row: 2, .. })
        ));
        t.samples.truncate(2);
        assert!(matches!(
            validate(&t),
            Err(CompensationError::OneRun { run: 1, .. })
        ));
        let angles = AxisTable {
            axis: Axis::A,
            samples: vec![sample(1, 1, 179.0), sample(2, 1, -181.0)],
        };
        assert!(matches!(
            validate(&angles),
            Err(CompensationError::BadValue { row: 1, .. })
        ));
    }
}
