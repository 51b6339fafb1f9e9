//! Compensation speed goals (issue 16): fitting one axis of 150 rows with
//! the swarm (and the ESN) ≤ 2 s on one core; applying a model to 10,000
//! rows ≤ 10 ms.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use poselab::pipeline::compensation::{
    apply_axis, fit_axis, Axis, AxisTable, CalibrationSample, Direction, MeasuredSample, ModelKind,
};

/// Five runs of 15 stops forward and 15 backward over −35…35 mm: 150 rows
/// with a ±80 µm error, ±1.5 µm hysteresis and a deterministic wiggle.
fn table() -> AxisTable {
    let mut samples = Vec::new();
    for run in 1..=5u32 {
        let mut step = 0;
        for (k, d) in (0..15)
            .map(|k| (k, Direction::Forward))
            .chain((0..15).rev().map(|k| (k, Direction::Backward)))
        {
            step += 1;
            let x = -35.0 + 5.0 * k as f64;
            let e = 0.08 * (x / 35.0).powi(3)
                + d.half_sign() * 3e-3
                + 2e-4 * ((step * run) as f64).sin();
            samples.push(CalibrationSample {
                run,
                step,
                direction: d,
                reference: x,
                measured: x + e,
            });
        }
    }
    AxisTable {
        axis: Axis::X,
        samples,
    }
}

fn bench(c: &mut Criterion) {
    let t = table();
    let mut g = c.benchmark_group("compensation");
    g.sample_size(10);
    for kind in [ModelKind::CsfPpso, ModelKind::CsfPpsoEsn] {
        g.bench_function(format!("fit 150 rows {}", kind.name()), |b| {
            b.iter(|| fit_axis(black_box(&t), kind, 1).unwrap())
        });
    }
    let rows: Vec<MeasuredSample> = (0..10_000)
        .map(|k| MeasuredSample {
            run: 1 + k / 100,
            step: 1 + k % 100,
            measured: -34.0 + 68.0 * ((k % 100) as f64 / 99.0),
        })
        .collect();
    for kind in [ModelKind::CsfPpso, ModelKind::CsfPpsoEsn] {
        let model = fit_axis(&t, kind, 1).unwrap();
        g.bench_function(format!("apply 10000 rows {}", kind.name()), |b| {
            b.iter(|| apply_axis(black_box(&model), black_box(&rows)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
