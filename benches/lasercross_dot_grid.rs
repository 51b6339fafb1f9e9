//! Speed of the screen calibration from a dot-grid image (issue #7 item
//! 4) on the default rig's 2448x2048 camera with the default 5 mm grid
//! (525 dots of 20 px radius): the whole calibration, and its parts —
//! target localisation (point-line) and ordering plus fit. Rendering is
//! outside the timing. Thread CPU time (`lasercross_common/cpu_time.rs`).
//!
//! Measured 2026-12-13 (shared 2-core machine under a load of ~10,
//! medians): whole calibration 59 ms, localisation 40 ms, ordering and
//! fit (four fits: first, two circle-centre passes, no outliers) 6.9 ms.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use poselab::pipeline::lasercross::dot_grid::{
    calibrate_from_dots, calibrate_screen_from_image, whole_dots, DotGridOptions, DotGridSpec,
};
use poselab::pipeline::lasercross::ScreenId;
use poselab::pipeline::targets::locate_targets;
use poselab::sim::lasercross_rig::VirtualLaserCrossRig;
use poselab::sim::screen_dot_grid::{default_look, render_screen_dot_grid};

#[path = "lasercross_common/cpu_time.rs"]
mod cpu_time;
use cpu_time::cpu_time_of;

fn dot_grid(c: &mut Criterion) {
    let sim = VirtualLaserCrossRig::typical(1).expect("virtual rig");
    let spec = DotGridSpec::default();
    let options = DotGridOptions::default();
    let grid = render_screen_dot_grid(&sim, ScreenId::K, &spec, &default_look(), 1)
        .expect("dot-grid image");
    let image = &grid.image;
    let report = locate_targets(image, options.method, &options.targets).expect("targets");
    let (dots, _) = whole_dots(&report);
    let mut group = c.benchmark_group("lasercross_dot_grid 2448x2048, 525 dots");
    group.sample_size(10);
    group.bench_function("whole calibration", |b| {
        b.iter_custom(|iters| {
            cpu_time_of(iters, || {
                black_box(
                    calibrate_screen_from_image(black_box(image), &spec, &options)
                        .expect("calibration"),
                );
            })
        })
    });
    group.bench_function("localisation (point-line)", |b| {
        b.iter_custom(|iters| {
            cpu_time_of(iters, || {
                black_box(
                    locate_targets(black_box(image), options.method, &options.targets)
                        .expect("targets"),
                );
            })
        })
    });
    group.bench_function("ordering and fit", |b| {
        b.iter_custom(|iters| {
            cpu_time_of(iters, || {
                black_box(
                    calibrate_from_dots(
                        black_box(&dots),
                        image.width(),
                        image.height(),
                        &spec,
                        &options,
                    )
                    .expect("fit"),
                );
            })
        })
    });
    group.finish();
}

criterion_group!(benches, dot_grid);
criterion_main!(benches);
