//! Speed of target localisation (issue 3): every method on one target of
//! ~14 px radius (ROI gradient and edges included), and the whole
//! 2048x1536 demo frame (30 targets, noise 2) detected and fitted.
//!
//! Measured in *thread CPU time* (CLOCK_THREAD_CPUTIME_ID), not wall time:
//! the goals are single-core processing times, and on a shared machine
//! (CI, parallel builds) wall time mostly measures the other processes.

use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use poselab::pipeline::targets::threshold::automatic_threshold;
use poselab::pipeline::targets::{
    detect_targets, fit_blob, locate_targets_with, Method, Params, TargetWorkspace,
};
use poselab::sim::ellipse_render::{demo_target_frame, render_targets, EllipseSpec, RenderParams};

fn per_target(c: &mut Criterion<ThreadCpuTime>) {
    let spec = EllipseSpec {
        x: 40.3,
        y: 39.7,
        semi_major: 14.0,
        semi_minor: 12.5,
        angle_deg: 20.0,
    };
    let params = RenderParams {
        noise_sigma: 2.0,
        ..RenderParams::default()
    };
    let img = render_targets(80, 80, &[spec], &params, 1).expect("render");
    let p = Params::default();
    let blobs = detect_targets(&img, &p.detection).expect("detect");
    let blob = &blobs[0];
    let mut ws = TargetWorkspace::default();
    let mut group = c.benchmark_group("target_14px");
    group.throughput(Throughput::Elements(1));
    for m in Method::ALL {
        group.bench_with_input(BenchmarkId::from_parameter(m.name()), &m, |b, &m| {
            b.iter(|| fit_blob(&img, blob, m, &p.fit, &mut ws).expect("fit"))
        });
    }
    let mut fast = p.fit.clone();
    fast.centre_uncertainty = false;
    for m in [Method::Line, Method::PointLine] {
        let name = format!("{}_without_uncertainty", m.name());
        group.bench_function(name, |b| {
            b.iter(|| fit_blob(&img, blob, m, &fast, &mut ws).expect("fit"))
        });
    }
    // The SSE2 versions of the gradient fits' loops, which CPUs without
    // AVX2 run (`lanes.rs`).
    poselab::pipeline::targets::lanes::force_baseline(true);
    for m in [Method::Line, Method::PointLine] {
        group.bench_function(format!("{}_sse2", m.name()), |b| {
            b.iter(|| fit_blob(&img, blob, m, &p.fit, &mut ws).expect("fit"))
        });
    }
    poselab::pipeline::targets::lanes::force_baseline(false);
    group.finish();
}

fn whole_frame(c: &mut Criterion<ThreadCpuTime>) {
    let (img, truth) = demo_target_frame(1).expect("demo frame");
    let p = Params::default();
    let mut ws = TargetWorkspace::default();
    let mut group = c.benchmark_group("frame_2048x1536_30_targets");
    group.throughput(Throughput::Elements(truth.len() as u64));
    group.bench_function("detection", |b| {
        b.iter(|| detect_targets(&img, &p.detection).expect("detect"))
    });
    group.bench_function("automatic_threshold", |b| {
        b.iter(|| automatic_threshold(&img, p.detection.otsu_floor_sigmas))
    });
    let fixed = poselab::pipeline::targets::DetectionParams {
        threshold: poselab::pipeline::targets::Threshold::Fixed(100),
        ..p.detection.clone()
    };
    group.bench_function("detection_fixed_threshold", |b| {
        b.iter(|| detect_targets(&img, &fixed).expect("detect"))
    });
    for m in Method::ALL {
        group.bench_with_input(BenchmarkId::from_parameter(m.name()), &m, |b, &m| {
            b.iter(|| locate_targets_with(&img, m, &p, &mut ws).expect("locate"))
        });
    }
    group.finish();
}

/// Criterion measurement of the calling thread's CPU time.
struct ThreadCpuTime;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes a timespec through a valid pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = Duration;

    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> Duration {
        Duration::from_nanos(thread_cpu_ns().saturating_sub(start))
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        WallTime.formatter()
    }
}

fn config() -> Criterion<ThreadCpuTime> {
    Criterion::default().with_measurement(ThreadCpuTime)
}

criterion_group! {
    name = benches;
    config = config();
    targets = per_target, whole_frame
}
criterion_main!(benches);
