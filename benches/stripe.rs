//! Speed of the laser-cross pipeline (issue #4): a 1280x960 8-bit cross,
//! all steps after decoding, should take ≤ 1.5 ms on one core, and an IGCF
//! section ≤ 1 µs.

use criterion::{criterion_group, Criterion, Throughput};
use poselab::pipeline::stripe::bisquare_line::{fit_line_bisquare, BISQUARE_C};
use poselab::pipeline::stripe::igcf::igcf_center;
use poselab::pipeline::stripe::profile::Profile;
use poselab::pipeline::stripe::sections::{section_points, SectionAxis};
use poselab::pipeline::stripe::segment::{segment_cross, SegmentParams};
use poselab::pipeline::stripe::{find_cross, CenterMethod, CrossParams};
use poselab::sim::stripe_render::{render_cross, CrossScene};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scene = CrossScene::typical(1);
    let img = render_cross(&scene).expect("render");
    let mut group = c.benchmark_group("cross_1280x960_8bit");
    group.throughput(Throughput::Elements(1));
    for method in CenterMethod::ALL {
        let params = CrossParams {
            method,
            ..Default::default()
        };
        group.bench_function(method.name(), |b| {
            b.iter(|| find_cross(black_box(&img), &params).expect("cross"))
        });
    }
    group.bench_function("segment_only", |b| {
        b.iter(|| segment_cross(black_box(&img), &SegmentParams::default()).expect("segment"))
    });
    group.finish();

    // One saturated section of the typical scene: the column at x = 200,
    // window of 23 samples (run width 8 + 3 px each side of the centre).
    let x = 200u32;
    let column: Vec<u16> = (0..img.height())
        .map(|y| img.get(x, y).unwrap_or(0))
        .collect();
    let yc = (scene.center_y_px
        + (x as f64 - scene.center_x_px) * scene.h_angle_deg.to_radians().tan())
    .round() as usize;
    let window = &column[yc - 11..=yc + 11];
    let profile = Profile {
        values: window,
        start_px: (yc - 11) as i64,
        saturation: 255,
    };
    let mut g = c.benchmark_group("igcf_section");
    g.throughput(Throughput::Elements(1));
    g.bench_function("saturated_23_samples", |b| {
        b.iter(|| igcf_center(black_box(&profile)).expect("fit"))
    });
    g.finish();
}

/// This thread's CPU time (ns) from /proc (Linux), `None` elsewhere. The
/// benchmark machine is shared, so wall-clock medians include time the
/// thread spent waiting for a core; CPU time does not.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Mean CPU time per call of `f` over `n` calls (µs).
fn cpu_us_per_call(n: u32, mut f: impl FnMut()) -> Option<f64> {
    f();
    let t0 = thread_cpu_ns()?;
    for _ in 0..n {
        f();
    }
    Some((thread_cpu_ns()? - t0) as f64 / n as f64 / 1e3)
}

fn cpu_time_report() {
    let scene = CrossScene::typical(1);
    let img = render_cross(&scene).expect("render");
    for method in CenterMethod::ALL {
        let params = CrossParams {
            method,
            ..Default::default()
        };
        let n = if matches!(method, CenterMethod::Gaussian | CenterMethod::Steger) {
            20
        } else {
            200
        };
        if let Some(us) = cpu_us_per_call(n, || {
            black_box(find_cross(black_box(&img), &params).expect("cross"));
        }) {
            println!(
                "cpu time cross_1280x960_8bit/{}: {:.3} ms",
                method.name(),
                us / 1e3
            );
        }
    }
    if let Some(us) = cpu_us_per_call(200, || {
        black_box(segment_cross(black_box(&img), &SegmentParams::default()).expect("segment"));
    }) {
        println!("cpu time segment_only: {us:.1} µs");
    }
    let seg = segment_cross(&img, &SegmentParams::default()).expect("segment");
    for method in [
        CenterMethod::Igcf,
        CenterMethod::IgcfFused,
        CenterMethod::GrayGravity,
    ] {
        let mut count = 0;
        if let Some(us) = cpu_us_per_call(200, || {
            let (p, _) = section_points(
                &img,
                &seg.h,
                &seg.v,
                SectionAxis::Column,
                method,
                1,
                seg.threshold_gray,
            );
            count = p.len();
            black_box(p);
        }) {
            println!(
                "cpu time h sections {}: {us:.1} µs for {count} sections ({:.3} µs each)",
                method.name(),
                us / count as f64
            );
        }
    }
    let (p, _) = section_points(
        &img,
        &seg.h,
        &seg.v,
        SectionAxis::Column,
        CenterMethod::Igcf,
        1,
        seg.threshold_gray,
    );
    let xy: Vec<(f64, f64)> = p.iter().map(|q| (q.x_px, q.y_px)).collect();
    let mut iters = 0;
    if let Some(us) = cpu_us_per_call(200, || {
        let f = fit_line_bisquare(black_box(&xy), BISQUARE_C).expect("fit");
        iters = f.iterations;
        black_box(f);
    }) {
        println!(
            "cpu time bisquare line fit of {} points: {us:.1} µs ({iters} iterations)",
            xy.len()
        );
    }
}

criterion_group!(benches, bench);

/// `POSELAB_STRIPE_PROFILE=METHOD[:N]` runs only `find_cross` N times
/// (default 20) on the typical image with that method and exits: a
/// deterministic workload for `valgrind --tool=callgrind`, whose
/// instruction counts do not depend on the load of a shared machine.
fn profile_only() -> bool {
    let Ok(spec) = std::env::var("POSELAB_STRIPE_PROFILE") else {
        return false;
    };
    let (name, n) = spec.split_once(':').unwrap_or((spec.as_str(), "20"));
    let n: u32 = n.parse().unwrap_or(20);
    let method = CenterMethod::ALL
        .into_iter()
        .find(|m| m.name() == name)
        .unwrap_or_default();
    let img = render_cross(&CrossScene::typical(1)).expect("render");
    let params = CrossParams {
        method,
        ..Default::default()
    };
    for _ in 0..n {
        black_box(find_cross(black_box(&img), &params).expect("cross"));
    }
    true
}

fn main() {
    if profile_only() {
        return;
    }
    cpu_time_report();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
