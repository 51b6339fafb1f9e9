//! Tables whose generating model is known (issue 16): several shapes,
//! direction terms and drift levels. The floor is what the true model
//! itself leaves on the held-out runs — their drift and noise.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::*;
use crate::pipeline::compensation::{Axis, CalibrationSample, Direction};

/// A generating model: e = shape(x) + σ_d·hysteresis + settling(move) +
/// drift(run, time) + noise.
struct Truth {
    shape: fn(f64) -> f64,
    /// forward − backward (mm).
    hysteresis_mm: f64,
    /// Settling amplitude (mm): sign of the move · A (1 − e^{−|Δ|/2 mm}).
    settling_mm: f64,
    /// Largest drift over a run (mm): each run drifts linearly by U(−d, d).
    drift_mm: f64,
    noise_mm: f64,
}

/// Stops of a run: (position, direction, move).
fn sweep(positions: &[f64], turnaround: bool) -> Vec<(f64, Direction, f64)> {
    let mut out = Vec::new();
    let mut previous = positions[0] - 5.0;
    for &p in positions {
        out.push((p, Direction::Forward, p - previous));
        previous = p;
    }
    // Backward: from the top (approached from above after an overrun) or
    // from one step below it.
    let top = positions.len() - 1;
    let back: Vec<f64> = if turnaround {
        positions.iter().rev().copied().collect()
    } else {
        positions[..top].iter().rev().copied().collect()
    };
    for (k, &p) in back.iter().enumerate() {
        let mv = if k == 0 && turnaround {
            -5.0
        } else {
            p - previous
        };
        out.push((p, Direction::Backward, mv));
        previous = p;
    }
    out
}

fn random_order(positions: &[f64], rng: &mut ChaCha8Rng) -> Vec<(f64, Direction, f64)> {
    let mut p = positions.to_vec();
    for k in (1..p.len()).rev() {
        p.swap(k, rng.random_range(0..=k));
    }
    let mut previous = p[0] - 5.0;
    p.iter()
        .map(|&x| {
            let mv = x - previous;
            previous = x;
            let d = if mv >= 0.0 {
                Direction::Forward
            } else {
                Direction::Backward
            };
            (x, d, mv)
        })
        .collect()
}

/// The table of some runs, and the part of each held-out error that the
/// true model cannot know (drift + noise).
fn table(
    truth: &Truth,
    runs: &[Vec<(f64, Direction, f64)>],
    first_run: u32,
    rng: &mut ChaCha8Rng,
) -> (AxisTable, Vec<f64>) {
    let noise = Normal::new(0.0, truth.noise_mm).unwrap();
    let mut samples = Vec::new();
    let mut unknowable = Vec::new();
    for (r, stops) in runs.iter().enumerate() {
        let drift_rate = truth.drift_mm * (2.0 * rng.random::<f64>() - 1.0) / stops.len() as f64;
        for (k, &(x, d, mv)) in stops.iter().enumerate() {
            let settling = mv.signum() * truth.settling_mm * (1.0 - (-mv.abs() / 2.0).exp());
            let extra = drift_rate * k as f64 + noise.sample(rng);
            let e = (truth.shape)(x) + d.half_sign() * truth.hysteresis_mm + settling + extra;
            samples.push(CalibrationSample {
                run: first_run + r as u32,
                step: k as u32 + 1,
                direction: d,
                reference: x,
                measured: x + e,
            });
            unknowable.push(extra);
        }
    }
    (
        AxisTable {
            axis: Axis::X,
            samples,
        },
        unknowable,
    )
}

fn shapes() -> Vec<fn(f64) -> f64> {
    vec![
        |x| 0.08 * (x / 35.0).powi(3) - 0.02 * x / 35.0,
        |x| 0.06 * (x / 20.0).sin() + 0.0015 * (2.0 * std::f64::consts::PI * x / 20.0).cos(),
        |x| 0.05 * (x / 35.0) + 0.03 * ((x / 35.0).powi(2) - 0.3) + 0.001 * (x / 4.0).sin(),
    ]
}

struct Outcome {
    /// Per table: RMS / floor, by model name.
    ratios: Vec<Vec<(&'static str, f64)>>,
}

fn run_tables() -> Outcome {
    let calibration: Vec<f64> = (0..15).map(|k| -35.0 + 5.0 * k as f64).collect();
    let between: Vec<f64> = (0..14).map(|k| -32.5 + 5.0 * k as f64).collect();
    let mut ratios = Vec::new();
    let mut seed = 10;
    for shape in shapes() {
        for (hysteresis_mm, settling_mm) in [(0.0, 0.0), (3e-3, 1.2e-3)] {
            for drift_mm in [0.0, 0.3e-3] {
                seed += 1;
                let truth = Truth {
                    shape,
                    hysteresis_mm,
                    settling_mm,
                    drift_mm,
                    noise_mm: 0.2e-3,
                };
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let train_runs: Vec<_> = (0..5).map(|_| sweep(&calibration, true)).collect();
                let (train, _) = table(&truth, &train_runs, 1, &mut rng);
                let mut all: Vec<f64> = calibration.iter().chain(&between).copied().collect();
                all.retain(|x| x.abs() < 34.0);
                let held_runs = vec![
                    sweep(&between, false),
                    sweep(&between, false),
                    random_order(&all, &mut rng),
                ];
                let (held, unknowable) = table(&truth, &held_runs, 10, &mut rng);
                let floor = rms(&unknowable);
                let lines = ablation(&train, &held, seed).unwrap();
                ratios.push(lines.iter().map(|l| (l.name(), l.rms / floor)).collect());
            }
        }
    }
    Outcome { ratios }
}

fn mean_ratio(o: &Outcome, name: &str, filter: impl Fn(usize) -> bool) -> f64 {
    let v: Vec<f64> = o
        .ratios
        .iter()
        .enumerate()
        .filter(|(i, _)| filter(*i))
        .map(|(_, r)| r.iter().find(|(n, _)| *n == name).unwrap().1)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn on_known_model_tables_the_default_is_within_ten_percent_of_the_floor() {
    let o = run_tables();
    for (i, r) in o.ratios.iter().enumerate() {
        eprintln!("table {i}: {r:?}");
    }
    let default = ModelKind::default_model().name();
    let all = |_| true;
    let d = mean_ratio(&o, default, all);
    eprintln!("mean held-out rms / floor: default {d:.3}, smoothing spline {:.3}, polynomial {:.3}, csf {:.3}, csf-ppso {:.3}, csf-ppso-esn {:.3}",
        mean_ratio(&o, "smoothing-spline", all), mean_ratio(&o, "polynomial", all),
        mean_ratio(&o, "csf", all), mean_ratio(&o, "csf-ppso", all), mean_ratio(&o, "csf-ppso-esn", all));
    assert!(
        d <= 1.10,
        "default {default}: held-out rms {d:.3} × the floor"
    );
    // At least as good as the strongest simple baseline.
    let baseline = mean_ratio(&o, "smoothing-spline", all);
    assert!(
        d <= baseline,
        "default {d:.3} vs smoothing spline per direction {baseline:.3}"
    );
    // Where the error depends on the direction (tables with hysteresis:
    // index bit 1), a position-only polynomial stays at several times the
    // floor (1–3 µm RMS).
    let directional = |i: usize| i % 4 >= 2;
    let poly = mean_ratio(&o, "polynomial", directional);
    assert!(
        poly > 4.0,
        "polynomial on direction-dependent tables: {poly:.2} × floor"
    );
}
