//! Fitting a named compensation model to one axis of a calibration table,
//! and applying it (seed 000: compensated = measured − ΔS(measured) − ESN
//! residual), with the fitted range enforced.
//!
//! # Models (FORMATS.md `--model`)
//!
//! - `polynomial`: [`super::polynomial`], degree by leave-one-run-out CV;
//! - `smoothing-spline`: [`super::smoothing_spline`], one per direction;
//! - `csf`: the robust direction-aware spline ([`super::csf`]) with fixed
//!   knots — P − 4 uniform interior knots for P distinct positions (as
//!   many coefficients per spline as positions), λ_m = 10⁻⁸ (nearly a
//!   regression spline), λ_h = 10⁻⁴ (the direction term nearly linear);
//! - `csf-ppso`: the same spline with the knots and both smoothing weights
//!   chosen by the Pareto swarm ([`super::ppso`]): a particle is
//!   (knot count ∈ 1 … min(P, 16), the gaps between the knots, log λ_m ∈
//!   [−12, −2], log λ_h ∈ [−10, 2]); gaps are 0.2 + g so no two knots come
//!   closer than a sixth of the mean gap; objectives are (1) the
//!   leave-one-run-out RMS and (2) the effective degrees of freedom (the
//!   hat matrix' trace), the robust weights of the fixed-knot fit held
//!   fixed while the swarm runs; the final pick is the simplest member
//!   within 2 % of the front's best validated RMS
//!   ([`super::ppso::pick_simplest_within`]), refitted robustly. The
//!   fixed-knot configuration is one of the starting particles;
//! - `csf-ppso-esn`: that spline plus the echo state network
//!   ([`super::esn`]) trained on its residuals in time order.
//!
//! # Fitted range
//!
//! The model is valid over the measured values it was fitted on, widened
//! by 0.2 % of their span on each side (0.14 mm on 70 mm, 0.02° on 10°) so
//! that a reading of an end position — scattered by the noise like the
//! calibration readings of it — is not refused. Anything beyond is refused
//! at apply time: a cubic's extrapolation is unbounded.
//!
//! # Cross-validation of the whole model
//!
//! `cv_rms` refits the coefficients (and the ESN's readout) without each
//! run and predicts it, with the knots and smoothing chosen on all runs: it
//! validates the coefficients, not the search.

use serde::{Deserialize, Serialize};

use super::csf::{self, DirectionalSpline, Rows, SplineSettings};
use super::esn::{EchoStateNetwork, EsnSettings, RunSequence};
use super::polynomial::{self, Polynomial};
use super::ppso::{self, SwarmSettings};
use super::{
    bspline, directions_from_order, smoothing_spline, time_order, validate, Axis, AxisTable,
    CompensationError, Direction, MeasuredSample,
};

/// Relative widening of the fitted range.
const RANGE_MARGIN: f64 = 0.002;
/// Most interior knots the swarm may place.
const MAX_SWARM_KNOTS: usize = 16;
/// Fewest distinct positions a spline model needs.
pub const MIN_SPLINE_POSITIONS: usize = 5;

/// The models of FORMATS.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModelKind {
    /// CSF with PPSO-chosen knots and smoothing, plus the ESN.
    CsfPpsoEsn,
    /// CSF with PPSO-chosen knots and smoothing.
    CsfPpso,
    /// CSF with fixed knots.
    Csf,
    /// Smoothing spline per direction of travel.
    SmoothingSpline,
    /// Polynomial with CV-chosen degree.
    Polynomial,
}

impl ModelKind {
    /// Every model, in FORMATS.md order.
    pub const ALL: [ModelKind; 5] = [
        ModelKind::CsfPpsoEsn,
        ModelKind::CsfPpso,
        ModelKind::Csf,
        ModelKind::SmoothingSpline,
        ModelKind::Polynomial,
    ];

    /// The name on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::CsfPpsoEsn => "csf-ppso-esn",
            ModelKind::CsfPpso => "csf-ppso",
            ModelKind::Csf => "csf",
            ModelKind::SmoothingSpline => "smoothing-spline",
            ModelKind::Polynomial => "polynomial",
        }
    }

    /// The model of a name.
    pub fn parse(name: &str) -> Option<ModelKind> {
        ModelKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The default model: the winner of the held-out ablation (README
    /// "compensation"; `ablation::tests` keeps it honest).
    pub fn default_model() -> ModelKind {
        ModelKind::CsfPpso
    }
}

/// The error model of an axis without its sequence part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Correction {
    /// A polynomial in the measured value.
    Polynomial(Polynomial),
    /// A spline with a direction term.
    Spline(DirectionalSpline),
}

/// What the fit says about itself (FORMATS.md output of `fit`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// Rows.
    pub n: usize,
    /// Largest |measured − reference| before compensation.
    pub raw_max_abs: f64,
    /// RMS of the residual after compensation (calibration rows).
    pub fit_rms: f64,
    /// Largest |residual| after compensation.
    pub fit_max_abs: f64,
    /// Leave-one-run-out RMS.
    pub cv_rms: f64,
    /// Rows (indices into the table as given) the robust fit down-weighted.
    pub downweighted: Vec<usize>,
    /// The Pareto front of the swarm as (cv_rms, edf), for the panel
    /// (empty for models without a swarm).
    pub front: Vec<[f64; 2]>,
}

/// A fitted model of one axis (one entry of MODEL.ron).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisModel {
    /// The axis.
    pub axis: Axis,
    /// Which model.
    pub kind: ModelKind,
    /// The range (measured values) it is valid on.
    pub range: [f64; 2],
    /// The position/direction part.
    pub correction: Correction,
    /// The sequence part.
    pub esn: Option<EchoStateNetwork>,
    /// Fit statistics.
    pub summary: FitSummary,
}

impl AxisModel {
    /// Interior knots of a spline model (empty for a polynomial).
    pub fn interior_knots(&self) -> Vec<f64> {
        match &self.correction {
            Correction::Spline(s) => s.knots[4..s.knots.len().saturating_sub(4).max(4)].to_vec(),
            Correction::Polynomial(_) => Vec::new(),
        }
    }

    /// Checks that the stored parts fit together.
    pub fn check(&self) -> Result<(), CompensationError> {
        let [lo, hi] = self.range;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(CompensationError::BadModel(format!("range [{lo}, {hi}]")));
        }
        match &self.correction {
            Correction::Polynomial(p) => p.check()?,
            Correction::Spline(s) => {
                s.basis()?;
            }
        }
        if let Some(esn) = &self.esn {
            esn.check()?;
        }
        Ok(())
    }
}

/// The time-ordered rows of a table.
struct Ordered {
    /// Index into the table of each ordered row.
    index: Vec<usize>,
    x: Vec<f64>,
    direction: Vec<Direction>,
    error: Vec<f64>,
    run: Vec<u32>,
}

impl Ordered {
    fn new(table: &AxisTable) -> Self {
        let index = time_order(table.samples.iter().map(|s| (s.run, s.step)));
        let s = |i: usize| table.samples[i];
        Self {
            x: index.iter().map(|&i| s(i).measured).collect(),
            direction: index.iter().map(|&i| s(i).direction).collect(),
            error: index.iter().map(|&i| s(i).error()).collect(),
            run: index.iter().map(|&i| s(i).run).collect(),
            index,
        }
    }

    fn rows(&self) -> Rows<'_> {
        Rows {
            x: &self.x,
            direction: &self.direction,
            error: &self.error,
            run: &self.run,
        }
    }

    /// Runs as (start, end) ranges of the ordered rows.
    fn runs(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut start = 0;
        for k in 1..=self.run.len() {
            if k == self.run.len() || self.run[k] != self.run[start] {
                out.push((start, k));
                start = k;
            }
        }
        out
    }
}

/// Distinct positions: sorted values merged where closer than 0.5 % of the
/// span (the readings of one stop scatter by µm, stops are mm apart).
pub fn distinct_positions(x: &[f64]) -> Vec<f64> {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let span = v.last().copied().unwrap_or(0.0) - v.first().copied().unwrap_or(0.0);
    let mut clusters: Vec<Vec<f64>> = Vec::new();
    for value in v {
        match clusters.last_mut() {
            Some(c) if value - c[c.len() - 1] <= 0.005 * span => c.push(value),
            _ => clusters.push(vec![value]),
        }
    }
    clusters
        .iter()
        .map(|c| c.iter().sum::<f64>() / c.len() as f64)
        .collect()
}

/// Fits model `kind` to an axis table (seeded: the same seed, the same
/// model).
pub fn fit_axis(
    table: &AxisTable,
    kind: ModelKind,
    seed: u64,
) -> Result<AxisModel, CompensationError> {
    validate(table)?;
    let axis = table.axis;
    let data = Ordered::new(table);
    let rows = data.rows();
    let positions = distinct_positions(&data.x);
    let needed = if kind == ModelKind::Polynomial {
        3
    } else {
        MIN_SPLINE_POSITIONS
    };
    if positions.len() < needed {
        return Err(CompensationError::TooFewRows {
            axis,
            rows: data.x.len(),
            positions: positions.len(),
            needed,
        });
    }
    let (lo, hi) = data
        .x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let margin = RANGE_MARGIN * (hi - lo);
    let range = (lo - margin, hi + margin);
    let direction_term = data.direction.contains(&Direction::Forward)
        && data.direction.contains(&Direction::Backward);
    let fixed = SplineSettings {
        lo: range.0,
        hi: range.1,
        interior: bspline::uniform_interior(range.0, range.1, (positions.len() - 4).max(1)),
        lambda_mean: 1e-8,
        lambda_diff: 1e-4,
        direction_term,
    };
    let mut front = Vec::new();
    let mut weights = vec![1.0; data.x.len()];
    let (correction, settings) = match kind {
        ModelKind::Polynomial => {
            let (p, _) = polynomial::fit_cv(
                axis,
                &data.x,
                &data.error,
                &data.run,
                range,
                positions.len(),
            )?;
            (Correction::Polynomial(p), None)
        }
        ModelKind::SmoothingSpline => {
            let (fit, _) = smoothing_spline::fit(axis, rows, range, &positions, direction_term)?;
            (Correction::Spline(fit.spline), None)
        }
        ModelKind::Csf => {
            let fit = csf::fit_robust(axis, rows, &fixed)?;
            weights = fit.weights.clone();
            (Correction::Spline(fit.spline), Some(fixed))
        }
        ModelKind::CsfPpso | ModelKind::CsfPpsoEsn => {
            let start = csf::fit_robust(axis, rows, &fixed)?;
            let (chosen, archive) =
                swarm_settings(axis, rows, &start.weights, &fixed, positions.len(), seed)?;
            front = archive;
            let fit = csf::fit_robust(axis, rows, &chosen)?;
            weights = fit.weights.clone();
            (Correction::Spline(fit.spline), Some(chosen))
        }
    };
    let esn = if kind == ModelKind::CsfPpsoEsn {
        let residual = spline_residuals(&correction, rows)?;
        Some(train_esn(axis, &data, &residual, range, seed)?)
    } else {
        None
    };
    let mut model = AxisModel {
        axis,
        kind,
        range: [range.0, range.1],
        correction,
        esn,
        summary: FitSummary {
            n: data.x.len(),
            raw_max_abs: super::max_abs(&data.error),
            fit_rms: 0.0,
            fit_max_abs: 0.0,
            cv_rms: 0.0,
            downweighted: Vec::new(),
            front,
        },
    };
    // Fit statistics of the whole model on the calibration rows.
    let residual: Vec<f64> = {
        let modelled = model_errors(&model, &data)?;
        (0..data.x.len())
            .map(|k| data.error[k] - modelled[k])
            .collect()
    };
    model.summary.fit_rms = csf::inlier_rms(&residual, &weights);
    model.summary.fit_max_abs = (0..residual.len())
        .filter(|&k| weights[k] >= csf::DOWNWEIGHT_REPORT)
        .map(|k| residual[k].abs())
        .fold(0.0, f64::max);
    let mut down: Vec<usize> = (0..weights.len())
        .filter(|&k| weights[k] < csf::DOWNWEIGHT_REPORT)
        .map(|k| data.index[k])
        .collect();
    down.sort_unstable();
    model.summary.downweighted = down;
    model.summary.cv_rms = cv_rms(&model, &data, settings.as_ref(), &weights, range, seed)?;
    Ok(model)
}

/// Decodes a particle into spline settings.
fn decode(p: &[f64], base: &SplineSettings, max_knots: usize) -> SplineSettings {
    let count = 1 + (p[0] * (max_knots - 1) as f64).round() as usize;
    let gaps: Vec<f64> = p[1..=count + 1].iter().map(|g| 0.2 + g).collect();
    let total: f64 = gaps.iter().sum();
    let span = base.hi - base.lo;
    let mut acc = 0.0;
    let interior = gaps[..count]
        .iter()
        .map(|g| {
            acc += g;
            base.lo + span * acc / total
        })
        .collect();
    let n = p.len();
    SplineSettings {
        interior,
        lambda_mean: 10f64.powf(-12.0 + 10.0 * p[n - 2]),
        lambda_diff: 10f64.powf(-10.0 + 12.0 * p[n - 1]),
        ..base.clone()
    }
}

/// The swarm over knots and smoothing; returns the picked settings and the
/// front as (cv_rms, edf).
fn swarm_settings(
    axis: Axis,
    rows: Rows<'_>,
    weights: &[f64],
    fixed: &SplineSettings,
    positions: usize,
    seed: u64,
) -> Result<(SplineSettings, Vec<[f64; 2]>), CompensationError> {
    let max_knots = positions.clamp(2, MAX_SWARM_KNOTS);
    let dim = 1 + (max_knots + 1) + 2;
    // The fixed-knot configuration as a starting particle.
    let mut start = vec![0.5; dim];
    start[0] =
        ((fixed.interior.len().min(max_knots) - 1) as f64 / (max_knots - 1) as f64).clamp(0.0, 1.0);
    start[dim - 2] = (fixed.lambda_mean.log10() + 12.0) / 10.0;
    start[dim - 1] = (fixed.lambda_diff.log10() + 10.0) / 12.0;
    let objective = |p: &[f64]| -> Option<[f64; 2]> {
        let s = decode(p, fixed, max_knots);
        let cv = csf::loro_residuals(axis, rows, weights, &s).ok()?;
        let full = csf::fit_weighted(axis, rows, weights, None, &s).ok()?;
        Some([csf::inlier_rms(&cv, weights), full.edf])
    };
    let swarm = SwarmSettings {
        seed,
        ..Default::default()
    };
    let archive = ppso::optimise(dim, swarm, &[start], objective);
    let pick =
        ppso::pick_simplest_within(&archive, 0.02).ok_or_else(|| CompensationError::Singular {
            axis,
            message: "the knot search found no feasible spline".into(),
        })?;
    let front = archive.iter().map(|e| e.objectives).collect();
    Ok((decode(&pick.position, fixed, max_knots), front))
}

/// Errors modelled by the correction alone at the rows.
fn spline_residuals(
    correction: &Correction,
    rows: Rows<'_>,
) -> Result<Vec<f64>, CompensationError> {
    let modelled = correction_errors(correction, rows.x, rows.direction)?;
    Ok((0..rows.x.len())
        .map(|k| rows.error[k] - modelled[k])
        .collect())
}

fn correction_errors(
    correction: &Correction,
    x: &[f64],
    direction: &[Direction],
) -> Result<Vec<f64>, CompensationError> {
    Ok(match correction {
        Correction::Polynomial(p) => x.iter().map(|&v| p.error(v)).collect(),
        Correction::Spline(s) => {
            let basis = s.basis()?;
            (0..x.len())
                .map(|k| s.error_with(&basis, x[k], direction[k]))
                .collect()
        }
    })
}

fn sequences(data: &Ordered, target: &[f64], keep: impl Fn(u32) -> bool) -> Vec<RunSequence> {
    data.runs()
        .into_iter()
        .filter(|&(a, _)| keep(data.run[a]))
        .map(|(a, b)| RunSequence {
            x: data.x[a..b].to_vec(),
            direction: data.direction[a..b].to_vec(),
            target: target[a..b].to_vec(),
        })
        .collect()
}

fn train_esn(
    axis: Axis,
    data: &Ordered,
    residual: &[f64],
    range: (f64, f64),
    seed: u64,
) -> Result<EchoStateNetwork, CompensationError> {
    let settings = EsnSettings {
        seed,
        ..Default::default()
    };
    EchoStateNetwork::train(axis, settings, range, &sequences(data, residual, |_| true))
}

/// The whole model's error at the ordered rows (correction + ESN per run).
fn model_errors(model: &AxisModel, data: &Ordered) -> Result<Vec<f64>, CompensationError> {
    let mut e = correction_errors(&model.correction, &data.x, &data.direction)?;
    if let Some(esn) = &model.esn {
        for (a, b) in data.runs() {
            let y = esn.predict(&data.x[a..b], &data.direction[a..b]);
            for (k, v) in y.into_iter().enumerate() {
                e[a + k] += v;
            }
        }
    }
    Ok(e)
}

fn cv_rms(
    model: &AxisModel,
    data: &Ordered,
    settings: Option<&SplineSettings>,
    weights: &[f64],
    range: (f64, f64),
    seed: u64,
) -> Result<f64, CompensationError> {
    let rows = data.rows();
    let axis = model.axis;
    let residual = match (model.kind, settings) {
        (ModelKind::Polynomial, _) => {
            let positions = distinct_positions(&data.x).len();
            polynomial::fit_cv(axis, &data.x, &data.error, &data.run, range, positions)?.1
        }
        (ModelKind::SmoothingSpline, _) => {
            let positions = distinct_positions(&data.x);
            let dt = matches!(&model.correction, Correction::Spline(s) if !s.diff.is_empty());
            smoothing_spline::fit(axis, rows, range, &positions, dt)?.1
        }
        (ModelKind::CsfPpsoEsn, Some(s)) => {
            let mut out = vec![0.0; data.x.len()];
            for (a, b) in data.runs() {
                let held = data.run[a];
                let keep = |i: usize| data.run[i] != held;
                let fit = csf::fit_weighted(axis, rows, weights, Some(&keep), s)?;
                let correction = Correction::Spline(fit.spline);
                let residual = spline_residuals(&correction, rows)?;
                let esn = EchoStateNetwork::train(
                    axis,
                    EsnSettings {
                        seed,
                        ..Default::default()
                    },
                    range,
                    &sequences(data, &residual, |r| r != held),
                )?;
                let y = esn.predict(&data.x[a..b], &data.direction[a..b]);
                for k in a..b {
                    out[k] = residual[k] - y[k - a];
                }
            }
            out
        }
        (_, Some(s)) => csf::loro_residuals(axis, rows, weights, s)?,
        (_, None) => {
            return Err(CompensationError::BadModel(
                "spline model without its settings".into(),
            ))
        }
    };
    Ok(csf::inlier_rms(&residual, weights))
}

/// Compensates readings (in any order; the time order is `run`, `step`):
/// returns `measured − modelled error` in the input's order. A value
/// outside the fitted range is refused with its row.
pub fn apply_axis(
    model: &AxisModel,
    samples: &[MeasuredSample],
) -> Result<Vec<f64>, CompensationError> {
    model.check()?;
    let [lo, hi] = model.range;
    for (row, s) in samples.iter().enumerate() {
        if !s.measured.is_finite() {
            return Err(CompensationError::BadValue {
                axis: model.axis,
                what: "measured",
                value: s.measured,
                problem: "is not a finite number".into(),
                row,
            });
        }
        if s.measured < lo || s.measured > hi {
            return Err(CompensationError::OutOfRange {
                axis: model.axis,
                value: s.measured,
                min: lo,
                max: hi,
                row,
            });
        }
    }
    let directions = directions_from_order(samples);
    let x: Vec<f64> = samples.iter().map(|s| s.measured).collect();
    let mut error = correction_errors(&model.correction, &x, &directions)?;
    if let Some(esn) = &model.esn {
        let order = time_order(samples.iter().map(|s| (s.run, s.step)));
        let mut start = 0;
        while start < order.len() {
            let run = samples[order[start]].run;
            let mut end = start;
            while end < order.len() && samples[order[end]].run == run {
                end += 1;
            }
            let idx = &order[start..end];
            let xs: Vec<f64> = idx.iter().map(|&i| x[i]).collect();
            let ds: Vec<Direction> = idx.iter().map(|&i| directions[i]).collect();
            for (k, y) in esn.predict(&xs, &ds).into_iter().enumerate() {
                error[idx[k]] += y;
            }
            start = end;
        }
    }
    Ok((0..samples.len()).map(|i| x[i] - error[i]).collect())
}
