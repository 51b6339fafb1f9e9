//! Hand-eye calibration speed: every method on 40 stations (the seed's
//! calibration) and on 10,000 stations (FORMATS.md: large valid inputs
//! finish in seconds, nothing quadratic by default). `eiv` (issue 22:
//! 10,000 stations in at most 2 s on one core) solves 12 + 60,000
//! unknowns per fit by eliminating the robot poses, both noise frames.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use poselab::pipeline::handeye::{calibrate, HandEyeOptions, Method};
use poselab::sim::handeye_stations::{simulate_stations, StationPlan};

fn bench(c: &mut Criterion) {
    let options = HandEyeOptions::default();
    for count in [40usize, 10_000] {
        let sim = simulate_stations(&StationPlan {
            count,
            ..StationPlan::default()
        })
        .expect("valid plan");
        let mut group = c.benchmark_group(format!("handeye/{count} stations"));
        group.throughput(Throughput::Elements(count as u64));
        if count > 1000 {
            group.sample_size(10);
        }
        for method in Method::ALL {
            group.bench_with_input(
                BenchmarkId::from_parameter(method.name()),
                &sim,
                |b, sim| b.iter(|| calibrate(&sim.stations, method, &options).expect("solvable")),
            );
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
